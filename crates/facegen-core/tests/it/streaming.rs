//! Training that streams: [`DatasetFiles`] opens a dataset folder with only its headers read,
//! and training reads one person's sequences at a time. The result must not depend on where the
//! frames come from, and a file that goes bad after opening is an error naming it.

use std::path::{Path, PathBuf};

use facegen_core::read::{DatasetFiles, read_dataset};
use facegen_core::{Sequences, TrainConfig, train_with};
use facegen_testing::files_under;

fn demo_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/demo")
}

#[test]
fn streamed_training_equals_training_in_memory() {
    let files = DatasetFiles::open(&demo_dir()).unwrap();
    let takes = files.takes().into_owned();
    assert_eq!(takes.len(), 9);
    assert!(
        takes
            .iter()
            .all(|t| t.vertices == files.topology.vertex_count)
    );
    let in_memory = read_dataset(&demo_dir()).unwrap();
    assert_eq!(files.summary(), in_memory.summary());

    let config = TrainConfig::default();
    let (streamed, streamed_report) = train_with(&files, &config, &|_| {}).unwrap();
    let (held, held_report) = train_with(&in_memory, &config, &|_| {}).unwrap();
    assert!(
        streamed == held,
        "the model must not depend on where the frames come from"
    );
    for (a, b) in streamed_report.sequences.iter().zip(&held_report.sequences) {
        assert_eq!(a, b);
    }
    // Streamed training read every take twice (fit, then evaluate); in memory nothing is read.
    let (read, borrowed) = (streamed_report.times.read_cpu, held_report.times.read_cpu);
    assert!(read > 10 * borrowed, "read {read:?}, borrowed {borrowed:?}");
    if cfg!(target_os = "linux") {
        assert!(streamed_report.times.peak_rss_bytes.is_some_and(|b| b > 0));
    }
}

#[test]
fn a_take_that_goes_bad_after_opening_is_an_error_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    for entry in files_under(&demo_dir()) {
        let to = dir.path().join(entry.strip_prefix(demo_dir()).unwrap());
        std::fs::create_dir_all(to.parent().unwrap()).unwrap();
        std::fs::copy(&entry, &to).unwrap();
    }
    let files = DatasetFiles::open(dir.path()).unwrap();
    let bad = dir.path().join("chen/devious_smirk.npy");
    let bytes = std::fs::read(&bad).unwrap();
    std::fs::write(&bad, &bytes[..bytes.len() / 2]).unwrap();
    let err = train_with(&files, &TrainConfig::default(), &|_| {})
        .expect_err("a truncated take cannot train")
        .to_string();
    assert!(err.contains("devious_smirk.npy"), "{err}");
}
