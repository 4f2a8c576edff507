//! `facegen demo-data --rig`: capture-like data baked from the ICT-FaceKit rig in `../shared`
//! (skipped loudly without it), read back by `facegen train`.

use std::path::{Path, PathBuf};

use crate::common::{fails, json, ok, s};

/// Vertices of the ICT-FaceKit rig.
const ICT_VERTICES: u64 = 11_248;

fn ict() -> Option<PathBuf> {
    facegen_testing::needs(facegen_testing::shared()).map(|s| s.join("data/ict-face"))
}

/// 3 persons x 2 types of 0.5 s takes into `out`; returns what it printed.
fn bake(rig: &Path, out: &Path, seed: &str) -> String {
    ok(&[
        "demo-data",
        "--rig",
        s(rig),
        "--persons",
        "3",
        "--expressions",
        "2",
        "--seconds",
        "0.5",
        "--seed",
        seed,
        s(out),
    ])
}

/// Every file of a bake, by path relative to it, sorted.
fn files(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else {
                let rel = path.strip_prefix(dir).unwrap().to_path_buf();
                out.push((rel, std::fs::read(&path).unwrap()));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn a_small_capture_bake_has_the_planned_files_is_seeded_and_trains() {
    let Some(rig) = ict() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let a = tmp.path().join("a");
    let printed = bake(&rig, &a, "5");
    assert!(
        printed.contains("6 takes") && printed.contains("GB/s"),
        "{printed}"
    );

    let truth = json(&std::fs::read_to_string(a.join("truth.json")).unwrap());
    let takes = truth["takes"].as_array().unwrap();
    assert_eq!(takes.len(), 6);
    assert_eq!(truth["persons"].as_array().unwrap().len(), 3);
    assert_eq!(
        truth["persons"][0]["identity_weights"]
            .as_array()
            .unwrap()
            .len(),
        30
    );
    let written = files(&a);
    // 6 takes, topology.obj, dataset.toml, truth.json.
    assert_eq!(
        written.len(),
        9,
        "{:?}",
        written.iter().map(|f| &f.0).collect::<Vec<_>>()
    );
    let mut frames_total = 0;
    for take in takes {
        let frames = take["frames"].as_u64().unwrap();
        // 0.5 s x pace (0.8-1.25) x jitter (0.95-1.05) at 30 fps.
        assert!((11..=20).contains(&frames), "{take}");
        frames_total += frames;
        let path = a.join(take["path"].as_str().unwrap());
        let len = std::fs::metadata(&path).unwrap().len();
        assert_eq!(
            len,
            128 + frames * ICT_VERTICES * 3 * 4,
            "{}",
            path.display()
        );
    }
    assert!(
        printed.contains(&format!("{frames_total} frames")),
        "{printed}"
    );
    let manifest = std::fs::read_to_string(a.join("dataset.toml")).unwrap();
    assert!(
        manifest.contains("units = \"cm\"") && manifest.contains("fps = 30"),
        "{manifest}"
    );

    let same = tmp.path().join("same");
    bake(&rig, &same, "5");
    assert!(files(&a) == files(&same), "the same seed gave other bytes");
    let other = tmp.path().join("other");
    bake(&rig, &other, "6");
    let npy = |dir: &Path| std::fs::read(dir.join("p000/e00_happiness.npy")).unwrap();
    assert_ne!(npy(&a), npy(&other));

    let model = tmp.path().join("capture.facegen");
    ok(&["train", s(&a), "-o", s(&model)]);
    let info = json(&ok(&["info", s(&model), "--json"]));
    assert_eq!(info["persons"].as_array().unwrap().len(), 3, "{info}");
    assert_eq!(info["expressions"].as_array().unwrap().len(), 2, "{info}");
}

#[test]
fn capture_options_need_a_rig_and_a_new_folder() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    fails(
        &["demo-data", "--persons", "95", s(&out)],
        &["--persons needs --rig"],
    );
    fails(
        &["demo-data", "--seconds", "2", s(&out)],
        &["--seconds needs --rig"],
    );
    let Some(rig) = ict() else { return };
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("old.npy"), "x").unwrap();
    fails(
        &["demo-data", "--rig", s(&rig), "--persons", "2", s(&out)],
        &["not empty", s(&out)],
    );
    fails(
        &[
            "demo-data",
            "--rig",
            s(&rig),
            "--expressions",
            "40",
            s(&tmp.path().join("new")),
        ],
        &["expressions must be 1 to 28", "found 40"],
    );
    let plan = ok(&[
        "demo-data",
        "--rig",
        s(&rig),
        "--persons",
        "95",
        "--expressions",
        "28",
        "--seconds",
        "2.4",
        "--dry-run",
        s(&tmp.path().join("dry")),
    ]);
    assert!(plan.contains("2660 takes"), "{plan}");
    assert!(!tmp.path().join("dry").exists(), "a dry run wrote");
}
