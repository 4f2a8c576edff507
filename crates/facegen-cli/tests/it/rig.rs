//! `facegen export --rig`: a rig folder made of the model's own frames, driven by the model and
//! written as Live Link Face CSV, JSON and glb.

use std::path::Path;

use crate::common::{demo, fails, json, ok, s};

/// A rig on the demo model's mesh: `neutral.obj` and two shapes, each the middle frame (τ = ½)
/// of a cell exported without head motion, named as ICT-FaceKit names them.
pub(crate) fn demo_rig(dir: &Path) -> std::path::PathBuf {
    let model = s(&demo().model);
    let rig = dir.join("rig");
    std::fs::create_dir(&rig).unwrap();
    for (shape, expression) in [
        ("mouthSmile_L", "soft_affection"),
        ("jawOpen", "devious_smirk"),
    ] {
        let frames = dir.join(expression);
        ok(&[
            "export",
            model,
            "--style",
            "alice=1",
            "--expression",
            &format!("{expression}=1"),
            "--frames",
            "3",
            "--no-head-motion",
            "-o",
            s(&frames),
        ]);
        std::fs::copy(
            frames.join("frame_0001.obj"),
            rig.join(format!("{shape}.obj")),
        )
        .unwrap();
        std::fs::copy(frames.join("frame_0000.obj"), rig.join("neutral.obj")).unwrap();
    }
    rig
}

#[test]
fn rig_exports_write_live_link_face_csv_json_and_glb() {
    let dir = tempfile::tempdir().unwrap();
    let rig = demo_rig(dir.path());
    let model = s(&demo().model);
    let mix = [
        "--style",
        "alice=1",
        "--expression",
        "soft_affection=1",
        "--frames",
        "3",
    ];
    let export = |out: &Path, extra: &[&str]| {
        let mut args = vec!["export", model];
        args.extend(mix);
        args.extend(["--rig", s(&rig), "-o", s(out)]);
        args.extend(extra);
        ok(&args)
    };

    let csv = dir.path().join("take.csv");
    let printed = export(&csv, &[]);
    assert!(
        printed.contains("2 shapes") && printed.contains("frames/s"),
        "{printed}"
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    let rows: Vec<Vec<&str>> = text.lines().map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 4, "a header and 3 frames");
    assert_eq!(rows[0].len(), 63);
    assert_eq!(
        &rows[0][..3],
        ["Timecode", "BlendShapeCount", "EyeBlinkLeft"]
    );
    assert_eq!(rows[0][62], "RightEyeRoll");
    let col = |name: &str| rows[0].iter().position(|c| *c == name).unwrap();
    let value = |t: usize, name: &str| rows[t + 1][col(name)].parse::<f32>().unwrap();
    assert_eq!(rows[1][0], "00:00:00:00.000");
    assert!(rows[1..].iter().all(|r| r[1] == "61" && r.len() == 63));
    assert!(
        value(1, "MouthSmileLeft") > 0.97,
        "the middle frame is the smile shape: {text}"
    );
    assert!(value(1, "JawOpen") < 0.03, "{text}");
    assert!(
        value(0, "MouthSmileLeft") < 0.03,
        "the first frame is neutral: {text}"
    );
    assert!(
        value(1, "TongueOut").abs() < f32::EPSILON,
        "a shape the rig lacks is 0"
    );

    let out = dir.path().join("take.json");
    export(&out, &["--rig-smoothing", "0.5"]);
    let doc = json(&std::fs::read_to_string(&out).unwrap());
    assert_eq!(doc["names"], serde_json::json!(["jawOpen", "mouthSmile_L"]));
    assert_eq!(doc["weights"].as_array().unwrap().len(), 3);
    assert_eq!(doc["head"].as_array().unwrap().len(), 3);
    assert_eq!(doc["head"][0]["rotation"].as_array().unwrap().len(), 4);
    // The demo data states no units: residuals in its own units, none in mm.
    assert!(doc["residual_mm"].is_null(), "{doc}");
    assert_eq!(doc["residual"].as_array().unwrap().len(), 3);
    // alice's neutral against the mean of the three persons' neutrals.
    let placed = doc["rig"]["placement"]["residual_rms"].as_f64().unwrap();
    assert!(placed > 0.0 && placed < 1.0, "{placed}");

    let glb = dir.path().join("take.glb");
    export(&glb, &[]);
    let (topology, frames) = facegen_core::read::read_sequence(&glb).unwrap();
    assert_eq!(frames.count, 3);
    assert_eq!(topology.vertex_count, frames.vertex_count);
}

#[test]
fn rig_export_problems_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let model = s(&demo().model);
    let mix = ["--style", "alice=1", "--expression", "soft_affection=1"];
    let out = dir.path().join("w.csv");
    let mut args = vec!["export", model];
    args.extend(mix);
    args.extend(["-o", s(&out)]);
    let mut csv = args.clone();
    csv.extend(["--format", "csv"]);
    fails(&csv, &["rig export", "--rig"]);

    let rig = demo_rig(dir.path());
    let npy = dir.path().join("w.npy");
    let mut wrong = vec!["export", model];
    wrong.extend(mix);
    wrong.extend(["--rig", s(&rig), "-o", s(&npy)]);
    fails(&wrong, &["w.npy", ".csv"]);
    assert!(!npy.exists());

    // A rig on another mesh: both vertex counts named.
    let small = dir.path().join("small");
    std::fs::create_dir(&small).unwrap();
    std::fs::write(
        small.join("neutral.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    )
    .unwrap();
    std::fs::write(
        small.join("smile.obj"),
        "v 0 0 1\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    )
    .unwrap();
    let mut other = vec!["export", model];
    other.extend(mix);
    other.extend(["--rig", s(&small), "-o", s(&out)]);
    fails(&other, &["3 vertices", "model"]);
    assert!(!out.exists(), "nothing written");
}
