//! Replays the fuzz corpus on stable: every committed input of every fuzz target
//! (`fuzz/seeds/<target>/`, the minimized `fuzz/corpus/<target>/` and the crash inputs of
//! `fuzz/crashes/<target>/`) goes through the same harness the fuzz targets call
//! (`fuzz/src/lib.rs`, included here by path), and none may panic; errors are the right answer to
//! most of them. How the corpus was made: docs/fuzzing.md.

use std::fs;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::PathBuf;

#[path = "../../../../fuzz/src/lib.rs"]
mod harness;

fn inputs(folder: &str, target: &str) -> Vec<PathBuf> {
    let dir = facegen_testing::repo_root()
        .join("fuzz")
        .join(folder)
        .join(target);
    let Ok(entries) = fs::read_dir(&dir) else {
        return Vec::new();
    };
    let mut files: Vec<PathBuf> = entries
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    files
}

#[test]
fn fuzz_corpus_replays_without_panics() {
    let mut panicked = Vec::new();
    for &(target, run) in harness::TARGETS {
        let seeds = inputs("seeds", target);
        let corpus = inputs("corpus", target);
        assert!(
            !seeds.is_empty() && !corpus.is_empty(),
            "fuzz/seeds/{target} and fuzz/corpus/{target} must not be empty"
        );
        let crashes = inputs("crashes", target);
        let count = seeds.len() + corpus.len() + crashes.len();
        for path in seeds.iter().chain(&corpus).chain(&crashes) {
            let bytes = fs::read(path).unwrap();
            if catch_unwind(AssertUnwindSafe(|| run(&bytes))).is_err() {
                panicked.push(path.display().to_string());
            }
        }
        println!("fuzz target {target}: {count} inputs replayed");
    }
    harness::remove_scratch();
    assert!(panicked.is_empty(), "inputs that panicked: {panicked:#?}");
}

/// The glTF inputs fuzzing found (and the sibling case beside it): animation channels the gltf
/// crate's validation lets through and its accessors then unwrap. Each is an error that names the
/// file, the animation channel and what is wrong.
#[test]
fn gltf_channels_with_bad_targets_are_errors_naming_the_channel() {
    let crashes = facegen_testing::repo_root().join("fuzz/crashes/gltf");
    let cases = [
        (
            "channel_path_invalid.glb",
            "animation 0 channel 0: the target path is not one of",
        ),
        (
            "channel_node_missing.glb",
            "animation 0 channel 0: targets node 99, but the file has",
        ),
    ];
    let dir = tempfile::tempdir().unwrap();
    for (name, expected) in cases {
        let path = dir.path().join(name);
        fs::copy(crashes.join(name), &path).unwrap();
        let err = facegen_core::read::read_sequence(&path)
            .expect_err("a channel with a bad target must be refused")
            .to_string();
        assert!(err.contains(name), "{name}: {err}");
        assert!(err.contains(expected), "{name}: {err}");
    }
}
