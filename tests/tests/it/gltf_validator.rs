//! The Khronos glTF-Validator on exports from the demo model: a fixed mix, a time-varying
//! expression transition (Fig. 6) and a time-varying geometry (Eq. 18), as `.glb` and `.gltf`;
//! with normal deltas and with at most 8 targets (`facegen export`'s default and
//! `--max-targets 8`); and a rig's glb (`facegen export --rig`).
//! Each must have 0 errors and 0 warnings (`tools/validate-gltf.mjs` exits non-zero otherwise).
//!
//! Needs node and `tools/node_modules/gltf-validator` (`scripts/setup.sh` installs it; CI runs
//! that first). Without them the test prints a loud SKIPPED message and passes, or fails under
//! `FACEGEN_REQUIRE_ALL` (as in CI).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use facegen_core::export::gltf::{GltfFormat, GltfOptions, write_gltf};
use facegen_core::export::{ExportOptions, RigExportOptions, write_rig};
use facegen_core::rig::arkit::ArkitMap;
use facegen_core::rig::{Rig, RigDriver, RigOptions};
use facegen_core::{Mix, Model, Synthesis};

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

/// A rig on the demo model's mesh: the apex motion of three cells as shapes.
fn demo_rig(model: &Model) -> Rig {
    let mut deltas = Vec::new();
    let mut neutral = Vec::new();
    for (p, e) in [(0, 0), (1, 1), (2, 2)] {
        let face = model.face(&Mix::cell(model, p, e));
        let v3 = face.frame_len();
        let mut m = vec![0.0; v3];
        face.positions_into(0.5, &mut m);
        deltas.extend(m.iter().zip(&face.neutral[..v3]).map(|(x, n)| x - n));
        neutral = face.neutral[..v3].to_vec();
    }
    Rig {
        source: "demo-rig".into(),
        names: ["mouthSmile_L", "jawOpen", "browDown_R"]
            .map(str::to_owned)
            .to_vec(),
        neutral,
        deltas,
        topology: model.topology().clone(),
    }
}

/// What `facegen export` writes by default (normal deltas), with --max-targets 8, and a rig's
/// glb (the rig made of three cells' apex frames on the model's mesh), into `dir`.
fn engine_exports(model: &Model, from: &Mix, style: &[(String, f32)], dir: &Path) -> Vec<PathBuf> {
    let frames = model.default_frames(from);
    let mut files = Vec::new();
    let request = Synthesis {
        from: from.clone(),
        to: Some(Mix::from_names(model, style, &names(&[("devious_smirk", 1.0)]), None).unwrap()),
        frames,
        timing: None,
        head_motion: true,
    };
    for (name, max_targets) in [("normals.glb", None), ("eight.gltf", Some(8))] {
        let path = dir.join(name);
        let options = ExportOptions {
            max_targets,
            ..ExportOptions::default()
        };
        facegen_core::export::write(&path, model, &request, &options).unwrap();
        files.push(path);
    }
    let rig = demo_rig(model);
    let arkit = ArkitMap::new(&rig.names, &BTreeMap::new()).unwrap();
    let driver = RigDriver::new(rig, model, RigOptions::default()).unwrap();
    let path = dir.join("rig.glb");
    let options = RigExportOptions {
        format: None,
        fps: 30.0,
        normals: true,
    };
    write_rig(&path, model, &request, &driver, &arkit, &options).unwrap();
    files.push(path);

    files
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
    files.extend(engine_exports(model, &from, &style, dir.path()));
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
