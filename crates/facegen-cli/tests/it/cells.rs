//! Missing cells end to end: the demo data without one take trains, lists the filled cell,
//! `info --json` flags it, it exports like any other; grids that cannot train say why;
//! `crossval --cells` prints its table.

use std::fs;
use std::path::{Path, PathBuf};

use facegen_testing::files_under;

use crate::common::{demo, fails, json, ok, s};

/// A copy of the demo data (npy sequences and topology.obj) without `removed` (`person/type`).
fn demo_without(dir: &Path, name: &str, removed: &[&str]) -> PathBuf {
    let data = dir.join(name);
    for entry in files_under(&demo().data) {
        let relative = entry.strip_prefix(&demo().data).unwrap();
        let label = relative.with_extension("");
        if removed.iter().any(|r| Path::new(r) == label) {
            continue;
        }
        let to = data.join(relative);
        fs::create_dir_all(to.parent().unwrap()).unwrap();
        fs::copy(&entry, &to).unwrap();
    }
    data
}

#[test]
fn a_dataset_with_a_missing_cell_trains_and_info_flags_the_filled_cell() {
    let dir = tempfile::tempdir().unwrap();
    let data = demo_without(dir.path(), "holey", &["chen/devious_smirk"]);
    let model = dir.path().join("holey.facegen");
    let out = ok(&["train", s(&data), "-o", s(&model)]);
    assert!(
        out.contains("filled 1 missing cell: chen/devious_smirk") && out.contains("low-rank fill"),
        "{out}"
    );
    assert!(out.contains("filled cells have no sequence"), "{out}");
    assert!(!out.contains("chen         devious_smirk"), "{out}");

    let info = json(&ok(&["info", s(&model), "--json"]));
    let cells = info["cells"].as_array().unwrap();
    assert_eq!(cells.len(), 9);
    for c in cells {
        let filled = c["person"] == "chen" && c["expression"] == "devious_smirk";
        assert_eq!(c["observed"], !filled, "{c}");
        assert!(c["frames"].as_u64().unwrap() >= 3);
    }
    let text = ok(&["info", s(&model)]);
    assert!(text.contains("filled:      chen/devious_smirk"), "{text}");

    // Exported like any other cell, at its frame count.
    let out_dir = dir.path().join("chen_smirk");
    let summary = ok(&[
        "export",
        s(&model),
        "--style",
        "chen=1",
        "--expression",
        "devious_smirk=1",
        "-o",
        s(&out_dir),
    ]);
    let frames = cells
        .iter()
        .find(|c| !c["observed"].as_bool().unwrap())
        .unwrap()["frames"]
        .as_u64()
        .unwrap();
    let written = fs::read_dir(&out_dir)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "obj")
        })
        .count();
    assert_eq!(written as u64, frames, "{summary}");

    let trained = json(&ok(&["train", s(&data), "-o", s(&model), "--json"]));
    assert_eq!(trained["filled"]["cells"][0]["person"], "chen");
    assert_eq!(trained["filled"]["motion"]["method"], "low-rank");
    assert_eq!(trained["sequences"].as_array().unwrap().len(), 8);
}

#[test]
fn datasets_that_cannot_train_say_which_groups_nothing_links() {
    let dir = tempfile::tempdir().unwrap();
    // chen performed only soft_affection, and nobody else did.
    let data = demo_without(
        dir.path(),
        "split",
        &[
            "alice/soft_affection",
            "bruno/soft_affection",
            "chen/coy_flirtation",
            "chen/devious_smirk",
        ],
    );
    fails(
        &["train", s(&data), "-o", s(&dir.path().join("m.facegen"))],
        &[
            "2 groups",
            "{alice, bruno} x {coy_flirtation, devious_smirk}",
            "{chen} x {soft_affection}",
        ],
    );
    assert!(!dir.path().join("m.facegen").exists());
    fails(
        &[
            "train",
            s(&demo().data),
            "-o",
            s(&dir.path().join("m.facegen")),
            "--fill-ranks",
            "1,2,3",
        ],
        &["--fill-ranks takes two numbers"],
    );
}

#[test]
fn crossval_cells_prints_the_fills_beside_the_mean_baseline() {
    let dir = tempfile::tempdir().unwrap();
    let data = demo_without(dir.path(), "holey", &["chen/devious_smirk"]);
    let out = ok(&["crossval", s(&data), "--cells"]);
    for needle in [
        "low-rank",
        "additive",
        "expression-mean",
        "alice/coy_flirtation",
        "average",
        "beats the mean baseline",
    ] {
        assert!(out.contains(needle), "no '{needle}' in:\n{out}");
    }
    assert!(!out.contains("chen/devious_smirk "), "{out}");
    let r = json(&ok(&[
        "crossval",
        s(&data),
        "--cells",
        "--hold-out",
        "alice/coy_flirtation,bruno/soft_affection",
        "--together",
        "--json",
    ]));
    let cells = r["cells"].as_array().unwrap();
    assert_eq!(cells.len(), 2);
    for c in cells {
        assert!(c["fills"]["low-rank"].as_f64().unwrap() > c["floor"].as_f64().unwrap());
        assert!(c["mean"].as_f64().unwrap() > 0.0);
    }
    fails(
        &["crossval", s(&data), "--cells", "--hold-out", "zoe/smile"],
        &["no sequence zoe/smile to hold out"],
    );
    fails(
        &["crossval", s(&data), "--cells", "--hold-out", "chen"],
        &["PERSON/EXPRESSION"],
    );
}
