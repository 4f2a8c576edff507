//! Units and frame rates with the real binary: `train --units` and `dataset.toml`'s `units` /
//! `fps` / `[person.X]`, errors printed in mm, and `export --fps / --seconds / --units`.
//!
//! The data is the demo data (`facegen demo-data`, centimetres) with a `dataset.toml` that names
//! no sequences: `units = "cm"`, `fps = 30` and bruno at 60 fps. alice's takes have 32 frames
//! (31/30 s), bruno's 36 (35/60 s).

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use facegen_core::frames_for;
use facegen_core::read::read_sequence;

use crate::common::{demo, facegen, fails, json, ok, s};

const MANIFEST: &str = "units = \"cm\"\nfps = 30\n\n[person.bruno]\nfps = 60\n";

struct Rated {
    _dir: tempfile::TempDir,
    data: PathBuf,
    model: PathBuf,
    /// What `train` printed.
    said: String,
}

/// The demo data with [`MANIFEST`], and a model trained on it; made once.
fn rated() -> &'static Rated {
    static RATED: OnceLock<Rated> = OnceLock::new();
    RATED.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let data = dir.path().join("data");
        ok(&["demo-data", s(&data)]);
        std::fs::write(data.join("dataset.toml"), MANIFEST).unwrap();
        let model = dir.path().join("rated.facegen");
        let said = ok(&["train", s(&data), "-o", s(&model)]);
        Rated {
            _dir: dir,
            data,
            model,
            said,
        }
    })
}

/// `facegen export MODEL ARGS -o OUT`; returns what it printed.
fn export(model: &Path, args: &[&str], out: &Path) -> String {
    let mut all = vec!["export", s(model)];
    all.extend_from_slice(args);
    all.extend_from_slice(&["-o", s(out)]);
    ok(&all)
}

/// The frames of an npy export (a `topology.obj` is written beside it for the reader).
fn npy_frames(model: &Path, npy: &Path) -> facegen_core::Frames {
    let topology = npy.with_file_name("topology.obj");
    if !topology.exists() {
        let m = facegen_core::Model::load(model).unwrap();
        facegen_core::export::write_topology_obj(
            &topology,
            m.topology(),
            &vec![0.0; 3 * m.vertex_count()],
        )
        .unwrap();
    }
    read_sequence(npy).unwrap().1
}

#[test]
fn train_reads_units_and_rates_from_the_manifest_and_prints_errors_in_mm() {
    let r = rated();
    assert!(
        r.said.contains("units: cm")
            && r.said
                .contains("30 fps (6 sequences), 60 fps (3 sequences)"),
        "{}",
        r.said
    );
    // Each sequence's error in cm and, in brackets, mm: `mean 0.00497 cm (0.0497 mm)`.
    let line = r
        .said
        .lines()
        .find(|l| l.trim_start().starts_with("bruno"))
        .unwrap();
    let cm: f64 = line
        .split("mean ")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    let mm: f64 = line
        .split(" cm (")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!((mm - 10.0 * cm).abs() < 1e-4, "{line}");
    assert!(
        r.said.contains("(world coordinates, cm, and mm)"),
        "{}",
        r.said
    );

    let info = json(&ok(&["info", s(&r.model), "--json"]));
    assert_eq!(info["units"], "cm");
    let rates: Vec<f64> = info["cell_fps"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_f64().unwrap())
        .collect();
    assert_eq!(
        rates,
        [30.0, 30.0, 30.0, 60.0, 60.0, 60.0, 30.0, 30.0, 30.0]
    );
    let text = ok(&["info", s(&r.model)]);
    assert!(text.contains("units:       cm"), "{text}");
    assert!(text.contains("60 fps (3 sequences)"), "{text}");

    // `train --json`: the errors in mm beside those in data units.
    let again = r.model.with_file_name("again.facegen");
    let report = json(&ok(&["train", s(&r.data), "-o", s(&again), "--json"]));
    assert_eq!(report["units"], "cm");
    for row in report["sequences"].as_array().unwrap() {
        let (cm, mm) = (
            row["mean_error"].as_f64().unwrap(),
            row["mean_error_mm"].as_f64().unwrap(),
        );
        assert!((mm - 10.0 * cm).abs() < 1e-12, "{row}");
    }
}

#[test]
fn train_units_flag_gives_units_to_data_without_a_manifest_and_must_agree_with_one() {
    let r = rated();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("m.facegen");
    // The manifest says cm: --units m is refused, naming both; --units cm agrees.
    fails(
        &["train", s(&r.data), "--units", "m", "-o", s(&out)],
        &["--units m", "\"cm\"", "dataset.toml"],
    );
    assert!(!out.exists());
    let inch = facegen(&["train", s(&r.data), "--units", "inch", "-o", s(&out)]);
    let stderr = String::from_utf8_lossy(&inch.stderr);
    assert!(
        !inch.status.success() && stderr.contains("inch") && stderr.contains("cm"),
        "{stderr}"
    );

    // The plain demo data has no manifest: --units gives the model its units.
    let plain = &demo().data;
    let said = ok(&["train", s(plain), "--units", "cm", "-o", s(&out)]);
    assert!(
        said.contains("units: cm") && said.contains(" mm)"),
        "{said}"
    );
    assert_eq!(json(&ok(&["info", s(&out), "--json"]))["units"], "cm");
    // Without it, units are unknown and errors stay in data units, as before.
    let info = json(&ok(&["info", s(&demo().model), "--json"]));
    assert!(info["units"].is_null(), "{info}");
    let text = ok(&["info", s(&demo().model)]);
    assert!(text.contains("not stated"), "{text}");
}

#[test]
fn eval_and_crossval_print_errors_in_mm_too() {
    let r = rated();
    let report = json(&ok(&["eval", s(&r.model), s(&r.data), "--json"]));
    assert_eq!(report["units"], "cm");
    for row in report["sequences"].as_array().unwrap() {
        let (cm, mm) = (
            row["max_error"].as_f64().unwrap(),
            row["max_error_mm"].as_f64().unwrap(),
        );
        assert!((mm - 10.0 * cm).abs() < 1e-12, "{row}");
    }
    let text = ok(&["eval", s(&r.model), s(&r.data)]);
    assert!(
        text.contains("mean_mm") && text.contains("cm, and mm"),
        "{text}"
    );
    // Unknown units: no mm columns.
    let text = ok(&["eval", s(&demo().model), s(&demo().data)]);
    assert!(
        !text.contains("mean_mm") && text.contains("data units"),
        "{text}"
    );

    // Data in other units than the model's is refused.
    let dir = tempfile::tempdir().unwrap();
    let metres = dir.path().join("metres");
    ok(&["demo-data", s(&metres)]);
    std::fs::write(metres.join("dataset.toml"), "units = \"m\"\n").unwrap();
    fails(
        &["eval", s(&r.model), s(&metres)],
        &["metres", "in m", "in cm"],
    );

    let cv = ok(&["crossval", s(&r.data), "--hold-out", "alice"]);
    assert!(cv.contains("(cm)") && cv.contains("(mm)"), "{cv}");
    let overall = |unit: &str| -> f64 {
        let table = cv.split(&format!("({unit})")).nth(1).unwrap();
        let row = table.lines().find(|l| l.starts_with("overall")).unwrap();
        row.split_whitespace().nth(1).unwrap().parse().unwrap()
    };
    let (cm, mm) = (overall("cm"), overall("mm"));
    assert!((mm - 10.0 * cm).abs() < 1e-4 * mm.max(1.0), "{cv}");
}

#[test]
fn add_person_takes_the_rate_of_its_sequences() {
    let r = rated();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("zed.facegen");
    let take = r.data.join("bruno").join("soft_affection.npy");
    let said = ok(&[
        "add-person",
        s(&r.model),
        "--name",
        "zed",
        "--fps",
        "60",
        &format!("soft_affection={}", s(&take)),
        "-o",
        s(&out),
    ]);
    assert!(said.contains(" cm (") && said.contains(" mm)"), "{said}");
    let info = json(&ok(&["info", s(&out), "--json"]));
    let rates = info["cell_fps"].as_array().unwrap();
    assert_eq!(rates.len(), 12);
    assert!(rates[9..].iter().all(|f| f == 60.0), "{rates:?}");
    // The types zed did not perform last the training persons' mean in seconds, at 60 fps.
    let counts = info["frame_counts"].as_array().unwrap();
    let rate = |c: usize| rates[c].as_f64().unwrap();
    let count = |c: usize| counts[c].as_f64().unwrap();
    let mean = (0..3)
        .map(|p| (count(3 * p) - 1.0) / rate(3 * p))
        .sum::<f64>()
        / 3.0;
    assert_eq!(counts[9].as_u64().unwrap() as usize, frames_for(mean, 60.0));
    // The performed type keeps its own 36 frames.
    assert_eq!(counts[11], 36);
}

#[test]
fn each_cell_exports_at_its_own_frame_count_and_a_mix_lasts_the_blend_in_seconds() {
    let r = rated();
    let dir = tempfile::tempdir().unwrap();
    let e = ["--expression", "soft_affection=1"];
    let count = |style: &str, more: &[&str], name: &str| -> usize {
        let out = dir.path().join(name);
        let mut args = vec!["--style", style];
        args.extend_from_slice(&e);
        args.extend_from_slice(more);
        export(&r.model, &args, &out);
        npy_frames(&r.model, &out).count
    };
    // Pure cells: their own frame counts (and, in a glb, their own rate).
    assert_eq!(count("alice=1", &[], "alice.npy"), 32);
    assert_eq!(count("bruno=1", &[], "bruno.npy"), 36);
    let glb = dir.path().join("bruno.glb");
    let said = export(&r.model, &["--style", "bruno=1", e[0], e[1]], &glb);
    assert!(said.contains("36 keyframes at 60 fps"), "{said}");

    // 50/50: the blend of 31/30 s and 35/60 s, at alice's 30 fps (the first of two equal
    // weights); not the blend of 32 and 36 frames.
    let seconds = 0.5 * 31.0 / 30.0 + 0.5 * 35.0 / 60.0;
    let half = count("alice=1,bruno=1", &[], "half.npy");
    assert_eq!(half, frames_for(seconds, 30.0));
    assert_ne!(half, 34);
    // bruno heavier: 60 fps.
    let seconds = 0.25 * 31.0 / 30.0 + 0.75 * 35.0 / 60.0;
    assert_eq!(
        count("alice=1,bruno=3", &[], "bruno_heavy.npy"),
        frames_for(seconds, 60.0)
    );

    // --fps resamples to the same length; --seconds sets it; --frames stays.
    assert_eq!(count("alice=1", &["--fps", "60"], "alice60.npy"), 63);
    assert_eq!(
        count("alice=1", &["--fps", "24", "--seconds", "2"], "two.npy"),
        49
    );
    assert_eq!(count("bruno=1", &["--seconds", "0.5"], "half_s.npy"), 31);
    assert_eq!(
        count("bruno=1", &["--frames", "25", "--fps", "24"], "frames.npy"),
        25
    );
    // At equal times the motion is the same: 1 s at 30 and at 60 fps.
    let a = dir.path().join("one30.npy");
    let b = dir.path().join("one60.npy");
    let style = ["--style", "alice=0.3,bruno=0.7"];
    export(
        &r.model,
        &[&style[..], &e[..], &["--seconds", "1", "--fps", "30"]].concat(),
        &a,
    );
    export(
        &r.model,
        &[&style[..], &e[..], &["--seconds", "1", "--fps", "60"]].concat(),
        &b,
    );
    let (a, b) = (npy_frames(&r.model, &a), npy_frames(&r.model, &b));
    assert_eq!((a.count, b.count), (31, 61));
    for t in [3, 10, 27] {
        assert_eq!(a.frame(t), b.frame(2 * t), "frame at {t}/30 s");
    }

    // --seconds with --frames, or not positive: errors.
    let both = facegen(&[
        "export",
        s(&r.model),
        "--style",
        "alice=1",
        e[0],
        e[1],
        "--frames",
        "9",
        "--seconds",
        "1",
        "-o",
        s(&dir.path().join("x.npy")),
    ]);
    let stderr = String::from_utf8_lossy(&both.stderr);
    assert!(
        !both.status.success() && stderr.contains("--seconds"),
        "{stderr}"
    );
    let out = dir.path().join("never.npy");
    fails(
        &[
            "export",
            s(&r.model),
            "--style",
            "alice=1",
            e[0],
            e[1],
            "--seconds",
            "0",
            "-o",
            s(&out),
        ],
        &["--seconds"],
    );
    assert!(!out.exists());
}

#[test]
fn export_units_converts_positions_by_the_exact_ratio() {
    let r = rated();
    let dir = tempfile::tempdir().unwrap();
    let mix = [
        "--style",
        "alice=0.5,chen=0.5",
        "--expression",
        "devious_smirk=1",
    ];
    let write = |name: &str, units: &[&str]| {
        let out = dir.path().join(name);
        let said = export(&r.model, &[&mix[..], units].concat(), &out);
        (out, said)
    };
    let (cm, said) = write("cm.npy", &[]);
    assert!(said.contains("in cm"), "{said}");
    let (m, said) = write("m.npy", &["--units", "m"]);
    assert!(said.contains("in m "), "{said}");
    let (mm, _) = write("mm.npy", &["--units", "mm"]);
    let (cm, m, mm) = (
        npy_frames(&r.model, &cm),
        npy_frames(&r.model, &m),
        npy_frames(&r.model, &mm),
    );
    assert_eq!(cm.count, m.count);
    for ((&c, &x), &y) in cm.positions.iter().zip(&m.positions).zip(&mm.positions) {
        assert_eq!(x.to_bits(), ((f64::from(c) * 0.01) as f32).to_bits());
        assert_eq!(y.to_bits(), ((f64::from(c) * 10.0) as f32).to_bits());
    }
    // glb: in metres by default (glTF's unit: true size in engines and viewers), recording
    // the source units; every keyframe is the cm one scaled, and both match the npy export.
    let (glb_cm, _) = write("cm.glb", &["--units", "cm"]);
    let (glb_m, said) = write("m.glb", &[]);
    assert!(said.contains("vertices in m,"), "{said}");
    let (a, b) = (
        read_sequence(&glb_cm).unwrap().1,
        read_sequence(&glb_m).unwrap().1,
    );
    let worst = a
        .positions
        .iter()
        .zip(&b.positions)
        .map(|(c, x)| (f64::from(*c) * 0.01 - f64::from(*x)).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-7, "{worst} m");
    let from_npy = cm
        .positions
        .iter()
        .zip(&b.positions)
        .map(|(c, x)| (f64::from(*c) * 0.01 - f64::from(*x)).abs())
        .fold(0.0, f64::max);
    println!("metre glb against the cm npy x 0.01: {from_npy:.2e} m at worst");
    assert!(from_npy < 1e-6, "{from_npy} m");
    let doc = gltf::Gltf::open(&glb_m).unwrap();
    let extras: serde_json::Value =
        serde_json::from_str(doc.document.as_json().asset.extras.as_ref().unwrap().get()).unwrap();
    assert_eq!(extras["facegen"]["units"], "m");
    assert_eq!(extras["facegen"]["source_units"], "cm");

    // A model without units cannot convert.
    let out = dir.path().join("never.npy");
    fails(
        &[
            "export",
            s(&demo().model),
            "--style",
            "alice=1",
            "--expression",
            "soft_affection=1",
            "--units",
            "m",
            "-o",
            s(&out),
        ],
        &["does not know the units"],
    );
    assert!(!out.exists());
}
