//! Analysis end to end with the real binary: `analyze`, `add-person`, `crossval`, `plot`, on the
//! built-in demo data in temporary folders. One test on the ICT data (baked into
//! `target/bench-data/ict_npy` on first use, or `FACEGEN_ICT_NPY`; about 60 s in a debug build)
//! is `#[ignore]`d while it fails (see its reason):
//! `cargo test -p facegen-cli --test it -- ict_crossval --ignored --nocapture`.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use serde_json::Value;

use crate::common::{fails, json, ok, s};

const TYPES: [&str; 3] = ["soft_affection", "coy_flirtation", "devious_smirk"];

/// A dataset folder of some persons of `data` (links to their folders).
fn subset(data: &Path, dir: &Path, persons: &[&str]) {
    std::fs::create_dir_all(dir).unwrap();
    std::fs::copy(data.join("topology.obj"), dir.join("topology.obj")).unwrap();
    for p in persons {
        let to = dir.join(p);
        std::fs::create_dir_all(&to).unwrap();
        for t in TYPES {
            std::fs::copy(
                data.join(p).join(format!("{t}.npy")),
                to.join(format!("{t}.npy")),
            )
            .unwrap();
        }
    }
}

struct Fixture {
    dir: tempfile::TempDir,
    data: PathBuf,
    /// Trained on alice and bruno: chen is new to it.
    two: PathBuf,
    two_data: PathBuf,
}

fn fixture() -> &'static Fixture {
    static FIXTURE: OnceLock<Fixture> = OnceLock::new();
    FIXTURE.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let data = dir.path().join("data");
        ok(&["demo-data", s(&data)]);
        let two_data = dir.path().join("alice_bruno");
        subset(&data, &two_data, &["alice", "bruno"]);
        let two = dir.path().join("two.facegen");
        ok(&["train", s(&two_data), "-o", s(&two)]);
        Fixture {
            dir,
            data,
            two,
            two_data,
        }
    })
}

fn weights_are_convex(v: &Value, names: &[&str]) {
    let obj = v
        .as_object()
        .unwrap_or_else(|| panic!("not an object: {v}"));
    assert_eq!(obj.len(), names.len(), "{v}");
    let mut sum = 0.0;
    for n in names {
        let w = obj[*n].as_f64().unwrap();
        assert!(w >= 0.0, "{n}: {w}");
        sum += w;
    }
    assert!((sum - 1.0).abs() < 1e-6, "weights sum to {sum}: {v}");
}

#[test]
fn analyze_reports_the_type_and_convex_weights_of_a_new_persons_sequence() {
    let f = fixture();
    for t in TYPES {
        let seq = f.data.join("chen").join(format!("{t}.npy"));
        let a = json(&ok(&["analyze", s(&f.two), s(&seq), "--json"]));
        assert_eq!(a["expression"], t, "{a:#}");
        weights_are_convex(&a["expression_weights"], &TYPES);
        weights_are_convex(&a["style_weights"], &["alice", "bruno"]);
        let residuals = a["residuals"].as_object().unwrap();
        let own = residuals[t].as_f64().unwrap();
        for (name, r) in residuals {
            if name != t {
                assert!(r.as_f64().unwrap() > own, "{t}: residuals {residuals:?}");
            }
        }
        assert_eq!(
            a["style_vector"].as_array().unwrap().len(),
            2,
            "two persons, full rank"
        );
        assert_eq!(a["expression_vector"].as_array().unwrap().len(), 3);
        assert!(
            a["residual"].as_f64().unwrap() < 0.75 * a["motion_rms"].as_f64().unwrap(),
            "{a:#}"
        );
    }
    let text = ok(&[
        "analyze",
        s(&f.two),
        s(&f.data.join("chen/devious_smirk.npy")),
    ]);
    assert!(text.contains("expression type: devious_smirk"), "{text}");
    assert!(
        text.contains("alice") && text.contains("style vector"),
        "{text}"
    );
}

/// The crossval transfer error of `observed -> predicted` for `person`, and the person's mean.
fn crossval_figures(cv: &Value, person: &str, observed: &str, predicted: &str) -> (f64, f64) {
    let fold = cv["folds"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f["person"] == person)
        .unwrap();
    let seq = fold["sequences"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["expression"] == observed)
        .unwrap();
    let t = seq["transfers"]
        .as_array()
        .unwrap()
        .iter()
        .find(|t| t["expression"] == predicted)
        .unwrap();
    (
        t["model"].as_f64().unwrap(),
        fold["errors"]["model"].as_f64().unwrap(),
    )
}

#[test]
fn add_person_then_export_of_unseen_types_is_as_close_as_crossval_predicts() {
    export_is_as_close_as_crossval_predicts("offset");
}

#[test]
fn add_person_with_the_habit_estimate_exports_as_crossval_predicts() {
    export_is_as_close_as_crossval_predicts("habit");
}

/// The export's error against each other real take (`errors`) is larger than `err`, its error
/// against the take of the type it was asked to be.
fn nearest_its_own_type(
    errors: &serde_json::Map<String, Value>,
    err: f64,
    others: &[PathBuf],
    predicted: &str,
) {
    for o in others {
        assert!(
            errors[s(o)].as_f64().unwrap() > err,
            "{predicted} export is nearer another type: {errors:?}"
        );
    }
}

/// Habit carries an asymmetry gain, the one `crossval` estimated from the same take; the other
/// estimates none.
fn asymmetry_is_crossval_s(
    summary: &serde_json::Value,
    cv: &serde_json::Value,
    observed: &str,
    style: &str,
) {
    let seen = cv["folds"][0]["sequences"]
        .as_array()
        .unwrap()
        .iter()
        .find(|q| q["expression"] == observed)
        .unwrap();
    match summary["asymmetry_gain"].as_f64() {
        Some(gain) => {
            assert_eq!(style, "habit", "{summary}");
            let crossval = seen["asymmetry_gain"].as_f64().unwrap();
            assert!((gain - crossval).abs() < 1e-6, "{gain} against {crossval}");
        }
        None => assert_ne!(style, "habit", "{summary}"),
    }
}

/// `add-person --style STYLE` from each of chen's takes, then each unseen type exported and
/// compared with chen's real take, beside `crossval --style STYLE`'s figure for that pair.
fn export_is_as_close_as_crossval_predicts(style: &str) {
    let f = fixture();
    let dir = f.dir.path().join(format!("add_{style}"));
    std::fs::create_dir_all(&dir).unwrap();
    let cv = json(&ok(&[
        "crossval",
        s(&f.data),
        "--hold-out",
        "chen",
        "--style",
        style,
        "--json",
    ]));
    assert_eq!(
        cv["folds"][0]["trained_on"],
        serde_json::json!(["alice", "bruno"])
    );
    let real = |t: &str| f.data.join("chen").join(format!("{t}.npy"));
    let mut export_errors = Vec::new();
    let mut crossval_mean = 0.0;
    for observed in TYPES {
        let added = dir.join(format!("from_{observed}.facegen"));
        let summary = json(&ok(&[
            "add-person",
            s(&f.two),
            "--name",
            "chen",
            s(&real(observed)),
            "--style",
            style,
            "-o",
            s(&added),
            "--json",
        ]));
        assert_eq!(summary["sequences"][0]["expression"], observed);
        assert_eq!(summary["sequences"][0]["classified"], true);
        weights_are_convex(&summary["convex_style_weights"], &["alice", "bruno"]);
        asymmetry_is_crossval_s(&summary, &cv, observed, style);
        let info = json(&ok(&["info", s(&added), "--json"]));
        assert_eq!(
            info["persons"],
            serde_json::json!(["alice", "bruno", "chen"])
        );
        for predicted in TYPES.iter().filter(|&&t| t != observed) {
            let out = dir.join(format!("{observed}_to_{predicted}"));
            ok(&[
                "export",
                s(&added),
                "--style",
                "chen=1",
                "--expression",
                &format!("{predicted}=1"),
                "-o",
                s(&out),
            ]);
            // Compared as crossval compares: against chen's real sequences observed together.
            let others: Vec<PathBuf> = TYPES
                .iter()
                .filter(|t| *t != predicted)
                .map(|t| real(t))
                .collect();
            let a = json(&ok(&[
                "analyze",
                s(&added),
                s(&out),
                "--reference",
                s(&real(predicted)),
                s(&others[0]),
                s(&others[1]),
                "--json",
            ]));
            assert_eq!(
                a["expression"], *predicted,
                "the export is recognised as what it was asked to be"
            );
            let errors = a["reference_errors"].as_object().unwrap();
            let err = errors[s(&real(predicted))].as_f64().unwrap();
            nearest_its_own_type(errors, err, &others, predicted);
            let (pair, mean) = crossval_figures(&cv, "chen", observed, predicted);
            crossval_mean = mean;
            println!(
                "{style}: chen {observed} -> {predicted}: export {err:.5}, crossval {pair:.5} ({:+.1}%)",
                100.0 * (err / pair - 1.0)
            );
            // Synthesis, then head-motion removal, embedding and mapping again cost a little
            // (measured: +0.8% to +2.8% per pair on this data).
            assert!(
                err <= 1.05 * pair,
                "{observed} -> {predicted}: export {err} vs crossval {pair}"
            );
            export_errors.push(err);
        }
    }
    let mean = export_errors.iter().sum::<f64>() / export_errors.len() as f64;
    println!(
        "chen mean: export {mean:.5}, crossval {crossval_mean:.5} ({:+.1}%)",
        100.0 * (mean / crossval_mean - 1.0)
    );
    assert!(
        mean <= 1.02 * crossval_mean,
        "mean export error {mean} vs crossval {crossval_mean}"
    );
}

#[test]
fn analysis_of_unusable_input_is_a_clear_error() {
    let f = fixture();
    let dir = f.dir.path().join("bad");
    std::fs::create_dir_all(&dir).unwrap();

    // A sequence tracked on another mesh: 4 vertices.
    let small = dir.join("small");
    std::fs::create_dir_all(&small).unwrap();
    for t in 0..3 {
        let z = f32::from(u8::try_from(t).unwrap()) * 0.1;
        let text = format!("v 0 0 {z}\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n");
        std::fs::write(small.join(format!("frame_{t}.obj")), text).unwrap();
    }
    let vertices = json(&ok(&["info", s(&f.two), "--json"]))["vertices"]
        .as_u64()
        .unwrap()
        .to_string();
    fails(
        &["analyze", s(&f.two), s(&small)],
        &[s(&small), "4 vertices", &vertices],
    );
    let out = dir.join("never.facegen");
    fails(
        &[
            "add-person",
            s(&f.two),
            "--name",
            "zoe",
            s(&small),
            "-o",
            s(&out),
        ],
        &[s(&small), "4 vertices"],
    );
    assert!(!out.exists());

    // A model with one person has no style to estimate.
    let one_data = dir.join("alice_only");
    subset(&f.data, &one_data, &["alice"]);
    let one = dir.join("one.facegen");
    ok(&["train", s(&one_data), "-o", s(&one)]);
    let chen = f.data.join("chen/coy_flirtation.npy");
    fails(&["analyze", s(&one), s(&chen)], &["one person", "alice"]);
    fails(
        &[
            "add-person",
            s(&one),
            "--name",
            "chen",
            s(&chen),
            "-o",
            s(&out),
        ],
        &["one person"],
    );

    // Cross-validation with two persons would train on one.
    fails(
        &["crossval", s(&f.two_data)],
        &["at least 3 persons", "alice, bruno"],
    );
    fails(&["crossval", s(&f.data), "--hold-out", "zoe"], &["zoe"]);

    // A name the model already has; a label that is neither a type nor a file.
    fails(
        &[
            "add-person",
            s(&f.two),
            "--name",
            "alice",
            s(&chen),
            "-o",
            s(&out),
        ],
        &["alice", "already"],
    );
    fails(
        &[
            "add-person",
            s(&f.two),
            "--name",
            "chen",
            "smile=nowhere.npy",
            "-o",
            s(&out),
        ],
        &["smile", "not an expression type"],
    );
    let coy = f.data.join("chen/coy_flirtation.npy");
    let labelled = format!("devious_smirk={}", s(&coy));
    let also = format!(
        "devious_smirk={}",
        s(&f.data.join("chen/devious_smirk.npy"))
    );
    fails(
        &[
            "add-person",
            s(&f.two),
            "--name",
            "chen",
            &labelled,
            &also,
            "-o",
            s(&out),
        ],
        &["at most once"],
    );
    assert!(!out.exists(), "nothing is written on failure");
}

#[test]
fn plot_writes_png_and_svg_figures() {
    let font = std::env::var_os("FACEGEN_FONT").map_or_else(
        || PathBuf::from("/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf"),
        PathBuf::from,
    );
    if !font.is_file() {
        facegen_testing::skip(format!(
            "no font at {} (scripts/setup.sh installs fonts-dejavu-core)",
            font.display()
        ));
        return;
    }
    let f = fixture();
    for (name, extra) in [("figures_model", None), ("figures_data", Some(&f.two_data))] {
        let out = f.dir.path().join(name);
        let mut args = vec!["plot", s(&f.two), "--out", s(&out)];
        if let Some(d) = extra {
            args.extend(["--data", s(d)]);
        }
        ok(&args);
        for (figure, width) in [
            ("displacement", 1600),
            ("timing", 900),
            ("style_vectors", 900),
            ("expression_vectors", 900),
        ] {
            let png = std::fs::read(out.join(format!("{figure}.png"))).unwrap();
            assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{figure}.png is not a PNG");
            let w = u32::from_be_bytes(png[16..20].try_into().unwrap());
            assert_eq!(w, width, "{figure}.png width");
            assert!(
                png.len() > 20_000,
                "{figure}.png is nearly empty ({} bytes)",
                png.len()
            );
            let svg = std::fs::read_to_string(out.join(format!("{figure}.svg"))).unwrap();
            assert!(
                svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"),
                "{figure}.svg"
            );
            let label = if figure == "expression_vectors" {
                "coy_flirtation"
            } else {
                "alice"
            };
            assert!(svg.contains(label), "{figure}.svg has no '{label}' legend");
        }
        let left: Vec<_> = std::fs::read_dir(&out)
            .unwrap()
            .filter_map(Result::ok)
            .filter(|e| e.file_name().to_string_lossy().starts_with('.'))
            .collect();
        assert!(left.is_empty(), "temporary files left behind: {left:?}");
    }
}

/// The ICT smiles (4 persons x 3 types, 0.1 mm noise): every sequence classified, every held-out
/// person's transfer below both baselines, and add-person + export as close as crossval says.
#[test]
fn ict_crossval_and_add_person() {
    let Some(data) = facegen_testing::needs(facegen_testing::ict_npy()) else {
        return;
    };
    let cv = json(&ok(&["crossval", s(&data), "--json"]));
    assert_eq!(cv["accuracy"]["model"], 12, "{:#}", cv["accuracy"]);
    assert_eq!(cv["accuracy"]["sequences"], 12);
    for fold in cv["folds"].as_array().unwrap() {
        let e = &fold["errors"];
        let (model, mean, linear) = (
            e["model"].as_f64().unwrap(),
            e["mean"].as_f64().unwrap(),
            e["linear"].as_f64().unwrap(),
        );
        println!(
            "{}: model {model:.5} mean {mean:.5} linear {linear:.5}",
            fold["person"]
        );
        assert!(model < mean && model < linear, "{}: {e}", fold["person"]);
    }

    let dir = tempfile::tempdir().unwrap();
    let three = dir.path().join("DKM");
    std::fs::create_dir_all(&three).unwrap();
    std::fs::copy(data.join("topology.obj"), three.join("topology.obj")).unwrap();
    for p in ["D", "K", "M"] {
        std::fs::create_dir_all(three.join(p)).unwrap();
        for t in TYPES {
            std::fs::copy(
                data.join(p).join(format!("{t}.npy")),
                three.join(p).join(format!("{t}.npy")),
            )
            .unwrap();
        }
    }
    let model = dir.path().join("DKM.facegen");
    ok(&["train", s(&three), "-o", s(&model)]);
    let added = dir.path().join("DKM+S.facegen");
    let real = |t: &str| data.join("S").join(format!("{t}.npy"));
    ok(&[
        "add-person",
        s(&model),
        "--name",
        "S",
        s(&real("coy_flirtation")),
        "-o",
        s(&added),
    ]);
    for predicted in ["soft_affection", "devious_smirk"] {
        let out = dir.path().join(predicted);
        ok(&[
            "export",
            s(&added),
            "--style",
            "S=1",
            "--expression",
            &format!("{predicted}=1"),
            "-o",
            s(&out),
        ]);
        let others: Vec<PathBuf> = TYPES
            .iter()
            .filter(|t| **t != predicted)
            .map(|t| real(t))
            .collect();
        let a = json(&ok(&[
            "analyze",
            s(&added),
            s(&out),
            "--reference",
            s(&real(predicted)),
            s(&others[0]),
            s(&others[1]),
            "--json",
        ]));
        let err = a["reference_errors"][s(&real(predicted))].as_f64().unwrap();
        let (pair, mean) = crossval_figures(&cv, "S", "coy_flirtation", predicted);
        println!(
            "S coy_flirtation -> {predicted}: export {err:.5}, crossval {pair:.5} (S mean {mean:.5})"
        );
        // As on the demo data: synthesis, then head-motion removal, embedding and mapping again
        // cost a little (measured here: +3.2 % and below).
        assert!(err <= 1.05 * pair, "export {err} vs crossval {pair}");
    }
}
