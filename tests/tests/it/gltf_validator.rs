//! The Khronos glTF-Validator on exports from the demo model: a fixed mix, a time-varying
//! expression transition (Fig. 6) and a time-varying geometry (Eq. 18), as `.glb` and `.gltf`.
//! Each must have 0 errors and 0 warnings (`tools/validate-gltf.mjs` exits non-zero otherwise).
//!
//! Needs node and `tools/node_modules/gltf-validator` (`scripts/setup.sh` installs it; CI runs
//! that first). Without them the test prints a loud SKIPPED message and passes, or fails under
//! `FACEGEN_REQUIRE_ALL` (as in CI).

use std::path::{Path, PathBuf};
use std::process::Command;

use facegen_core::export::gltf::{GltfFormat, GltfOptions, write_gltf};
use facegen_core::{Mix, Synthesis};

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Why the validator cannot run here, if it cannot.
fn validator_missing(root: &Path) -> Option<String> {
    if !root
        .join("tools/node_modules/gltf-validator/package.json")
        .is_file()
    {
        return Some(
            "tools/node_modules/gltf-validator is not installed (run scripts/setup.sh)".into(),
        );
    }
    match Command::new("node").arg("--version").output() {
        Ok(out) if out.status.success() => None,
        _ => Some("node is not installed".into()),
    }
}

fn names(pairs: &[(&str, f32)]) -> Vec<(String, f32)> {
    pairs.iter().map(|(n, w)| ((*n).to_owned(), *w)).collect()
}

#[test]
fn demo_exports_have_no_validator_errors_or_warnings() {
    let root = repo_root();
    if let Some(why) = validator_missing(&root) {
        facegen_testing::skip(why);
        return;
    }
    let model = facegen_demo::trained();
    let style = names(&[("alice", 0.6), ("bruno", 0.4)]);
    let from = Mix::from_names(model, &style, &names(&[("soft_affection", 1.0)]), None).unwrap();
    let smirk = Mix::from_names(model, &style, &names(&[("devious_smirk", 1.0)]), None).unwrap();
    let chen_geometry = Mix::from_names(
        model,
        &style,
        &names(&[("soft_affection", 1.0)]),
        Some(&names(&[("chen", 1.0)])),
    )
    .unwrap();
    let frames = model.default_frames(&from);
    let cases = [
        ("fixed", None),
        ("expression_transition", Some(smirk)),
        ("geometry_transition", Some(chen_geometry)),
    ];

    let dir = tempfile::tempdir().unwrap();
    let mut files = Vec::new();
    for (name, to) in cases {
        let request = Synthesis {
            from: from.clone(),
            to,
            frames,
            timing: None,
            head_motion: true,
        };
        for (format, ext) in [(GltfFormat::Glb, "glb"), (GltfFormat::Gltf, "gltf")] {
            let path = dir.path().join(format!("{name}.{ext}"));
            write_gltf(&path, model, &request, &GltfOptions { format, fps: 30.0 }).unwrap();
            files.push(path);
        }
    }
    let out = Command::new("node")
        .arg(root.join("tools/validate-gltf.mjs"))
        .args(&files)
        .output()
        .unwrap();
    let report = String::from_utf8_lossy(&out.stdout);
    println!("{report}{}", String::from_utf8_lossy(&out.stderr));
    assert!(
        out.status.success(),
        "the validator found errors or warnings:\n{report}"
    );
    // One summary line per file, each with 0 errors and 0 warnings.
    let clean = report
        .lines()
        .filter(|l| l.ends_with("hints") && l.contains(": 0 errors, 0 warnings,"))
        .count();
    assert_eq!(clean, files.len(), "{report}");

    // The check can fail: the same file without the POSITION bounds glTF requires is refused.
    let text = std::fs::read_to_string(dir.path().join("fixed.gltf")).unwrap();
    let mut doc: serde_json::Value = serde_json::from_str(&text).unwrap();
    let position = doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"]
        .as_u64()
        .unwrap() as usize;
    doc["accessors"][position]
        .as_object_mut()
        .unwrap()
        .remove("min");
    let broken = dir.path().join("broken.gltf");
    std::fs::write(&broken, serde_json::to_vec(&doc).unwrap()).unwrap();
    let out = Command::new("node")
        .arg(root.join("tools/validate-gltf.mjs"))
        .arg(&broken)
        .output()
        .unwrap();
    let report = String::from_utf8_lossy(&out.stdout);
    assert!(
        !out.status.success() && report.contains("1 errors"),
        "{report}"
    );
}
