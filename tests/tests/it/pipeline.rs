//! End-to-end properties of the library on the built-in demo data: train, synthesize, save,
//! load. Tolerances are in centimetres (the demo rig's unit).

use facegen_core::mesh::vertex_errors;
use facegen_core::{Dataset, Error, Mix, Model, Synthesis, TrainConfig, train_with};
use facegen_demo::{DemoConfig, demo_dataset};

/// The demo data and the model trained on it (once per test binary, [`facegen_demo::trained`]).
fn demo() -> (Dataset, Model) {
    (
        demo_dataset(&DemoConfig::default()),
        facegen_demo::trained().clone(),
    )
}

fn cell_request(model: &Model, p: usize, e: usize, frames: usize) -> Synthesis {
    Synthesis {
        from: Mix::cell(model, p, e),
        to: None,
        frames,
        timing: None,
        head_motion: true,
    }
}

/// Largest per-vertex displacement from the first frame over a sequence: the motion's scale.
fn motion_scale(data: &Dataset) -> f64 {
    let s = &data.sequences[0];
    (0..s.frames.count)
        .map(|t| vertex_errors(s.frames.frame(0), s.frames.frame(t)).1)
        .fold(0.0, f64::max)
}

#[test]
fn synthesis_at_a_training_cell_returns_that_training_sequence() {
    let (data, model) = demo();
    let scale = motion_scale(&data);
    for s in &data.sequences {
        let p = model.person_index(&s.person).unwrap();
        let e = model.expression_index(&s.expression).unwrap();
        let synth = model
            .synthesize(&cell_request(&model, p, e, s.frames.count))
            .unwrap();
        let n = 3 * model.vertex_count();
        let (mut mean, mut max) = (0.0, 0.0_f64);
        for t in 0..s.frames.count {
            let (m, x) = vertex_errors(&synth.positions[t * n..(t + 1) * n], s.frames.frame(t));
            mean += m / s.frames.count as f64;
            max = max.max(x);
        }
        // World coordinates, head motion included: within 1% (mean) and 5% (max) of the motion.
        assert!(
            mean < 0.01 * scale,
            "{}/{}: mean error {mean:.5} cm, motion scale {scale:.3} cm",
            s.person,
            s.expression
        );
        assert!(
            max < 0.05 * scale,
            "{}/{}: max error {max:.5} cm, motion scale {scale:.3} cm",
            s.person,
            s.expression
        );
        // The model's own record of its training fit agrees.
        assert!((model.fit_error(p, e).mean - mean).abs() < 1e-6);
    }
}

#[test]
fn save_and_load_round_trip_exactly() {
    let (_, model) = demo();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("demo.facegen");
    model.save(&path).unwrap();
    let loaded = Model::load(&path).unwrap();
    assert!(
        loaded == model,
        "the loaded model differs from the saved one"
    );
    let a = model.synthesize(&cell_request(&model, 1, 2, 20)).unwrap();
    let b = loaded.synthesize(&cell_request(&loaded, 1, 2, 20)).unwrap();
    assert_eq!(
        a.positions, b.positions,
        "a loaded model synthesizes different frames"
    );
    // No temporary file is left beside it.
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 1, "unexpected files: {names:?}");
}

#[test]
fn damaged_and_newer_model_files_are_clear_errors() {
    let (_, model) = demo();
    let dir = tempfile::tempdir().unwrap();
    let bytes = model.to_bytes().unwrap();

    let truncated = dir.path().join("truncated.facegen");
    std::fs::write(&truncated, &bytes[..bytes.len() / 2]).unwrap();
    let err = Model::load(&truncated).unwrap_err();
    assert!(matches!(err, Error::Format { .. }), "{err}");
    assert!(err.to_string().contains("truncated.facegen"), "{err}");

    let garbage = dir.path().join("garbage.facegen");
    std::fs::write(&garbage, b"not a model at all").unwrap();
    assert!(matches!(
        Model::load(&garbage).unwrap_err(),
        Error::Format { .. }
    ));

    // Same file with its format version raised.
    let text = String::from_utf8_lossy(&bytes[8..8 + 4096.min(bytes.len() - 8)]).into_owned();
    assert!(
        text.contains("\"version\":\"1\""),
        "header layout changed: {text:.200}"
    );
    let newer_bytes: Vec<u8> = {
        let header_len = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
        let header = String::from_utf8(bytes[8..8 + header_len].to_vec()).unwrap();
        let header = header.replacen("\"version\":\"1\"", "\"version\":\"9\"", 1);
        let mut out = (header.len() as u64).to_le_bytes().to_vec();
        out.extend(header.as_bytes());
        out.extend(&bytes[8 + header_len..]);
        out
    };
    let newer = dir.path().join("newer.facegen");
    std::fs::write(&newer, newer_bytes).unwrap();
    let err = Model::load(&newer).unwrap_err();
    assert!(matches!(err, Error::ModelVersion { found: 9, .. }), "{err}");
    assert!(
        err.to_string().contains("newer.facegen") && err.to_string().contains("upgrade"),
        "{err}"
    );
}

#[test]
fn missing_cells_are_filled_and_listed() {
    let mut data = demo_dataset(&DemoConfig::default());
    data.sequences
        .retain(|s| !(s.person == "bruno" && s.expression == "coy_flirtation"));
    data.sequences
        .retain(|s| !(s.person == "chen" && s.expression == "devious_smirk"));
    let (model, report) = train_with(&data, &TrainConfig::default(), &|_| {}).unwrap();
    let filled = report.filled.expect("two cells were missing");
    let named = |p: &str, e: &str| (p.to_owned(), e.to_owned());
    assert_eq!(
        filled.cells,
        [
            named("bruno", "coy_flirtation"),
            named("chen", "devious_smirk")
        ]
    );
    assert_eq!(report.sequences.len(), 7, "only observed cells have a fit");
    for (p, person) in model.persons().iter().enumerate() {
        for (e, expression) in model.expressions().iter().enumerate() {
            let missing = filled.cells.contains(&named(person, expression));
            assert_eq!(model.observed(p, e), !missing, "{person}/{expression}");
        }
    }
}

#[test]
fn transitions_start_and_end_at_their_mixes() {
    let (_, model) = demo();
    let frames = 30;
    let from = Mix::cell(&model, 0, 0);
    let to = Mix::cell(&model, 0, 2);
    let timing = Some(model.default_timing(&from, frames));
    let blend = Synthesis {
        from: from.clone(),
        to: Some(to.clone()),
        frames,
        timing: timing.clone(),
        head_motion: false,
    };
    // Every frame, the interior included, against a direct evaluation: the mix lerped to
    // frame t's normalized time, specialised on its own, with the transition's timing.
    let synthesized = model.synthesize(&blend).unwrap();
    let mut direct = vec![0.0_f32; 3 * model.vertex_count()];
    let mut worst = 0.0_f64;
    for t in 0..frames {
        let tau = t as f64 / (frames - 1) as f64;
        let mut face = model.face(&from.lerp(&to, tau as f32));
        face.timing = timing.clone().unwrap();
        face.frame_into(tau, false, &mut direct);
        worst = worst.max(vertex_errors(synthesized.frame(t), &direct).1);
    }
    assert!(
        worst < 5e-5,
        "a transition frame is off its direct evaluation by {worst} cm"
    );
    let a = Synthesis {
        from,
        to: None,
        frames,
        timing: timing.clone(),
        head_motion: false,
    };
    let b = Synthesis {
        from: to,
        to: None,
        frames,
        timing,
        head_motion: false,
    };
    let (blend, a, b) = (
        model.synthesize(&blend).unwrap(),
        model.synthesize(&a).unwrap(),
        model.synthesize(&b).unwrap(),
    );
    let n = 3 * model.vertex_count();
    let first = vertex_errors(&blend.positions[..n], &a.positions[..n]).1;
    let last = vertex_errors(
        &blend.positions[(frames - 1) * n..],
        &b.positions[(frames - 1) * n..],
    )
    .1;
    assert!(
        first < 1e-5 && last < 1e-5,
        "transition ends off by {first} / {last}"
    );
    let middle = 14 * n..15 * n;
    assert!(
        vertex_errors(&blend.positions[middle.clone()], &a.positions[middle]).1 > 1e-3,
        "transition never left its start"
    );
}

#[test]
fn geometry_weights_mix_the_neutral_faces() {
    let (data, model) = demo();
    let n0 = model.face(&Mix::cell(&model, 0, 0)).neutral;
    let n1 = model.face(&Mix::cell(&model, 1, 0)).neutral;
    let mix = Mix::new(
        &model,
        &[1.0, 0.0, 0.0],
        &[1.0, 0.0, 0.0],
        &[0.25, 0.75, 0.0],
    )
    .unwrap();
    let mixed = model.face(&mix).neutral;
    for ((m, a), b) in mixed.iter().zip(&n0).zip(&n1) {
        assert!((m - (0.25 * a + 0.75 * b)).abs() < 1e-4);
    }
    // And the persons' neutral faces differ (geometry is not shared).
    assert!(
        vertex_errors(&n0, &n1).1 > 0.05,
        "neutral faces of alice and bruno are nearly equal"
    );
    assert_eq!(data.topology.vertex_count, model.vertex_count());
}

#[test]
fn bad_weights_are_rejected_with_the_names() {
    let (_, model) = demo();
    let w = |s: &str| vec![(s.to_owned(), 1.0_f32)];
    let err = Mix::from_names(&model, &w("nobody"), &w("soft_affection"), None).unwrap_err();
    assert!(
        err.to_string().contains("nobody") && err.to_string().contains("alice"),
        "{err}"
    );
    let neg = vec![("alice".to_owned(), -1.0_f32)];
    assert!(Mix::from_names(&model, &neg, &w("soft_affection"), None).is_err());
    let zero = vec![("alice".to_owned(), 0.0_f32)];
    assert!(Mix::from_names(&model, &zero, &w("soft_affection"), None).is_err());
    let mix = Mix::from_names(
        &model,
        &[("alice".into(), 2.0), ("bruno".into(), 2.0)],
        &w("soft_affection"),
        None,
    )
    .unwrap();
    assert_eq!(mix.style, vec![0.5, 0.5, 0.0]);
}

#[test]
fn model_is_send_and_sync() {
    fn check<T: Send + Sync>() {}
    check::<Model>();
}

#[test]
fn committed_demo_assets_are_what_the_generator_makes() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/demo");
    let committed = facegen_core::read::read_dataset(&dir).unwrap();
    let generated = demo_dataset(&DemoConfig::default());
    assert_eq!(
        committed.topology, generated.topology,
        "assets/demo/topology.obj is stale: run `facegen demo-data assets/demo`"
    );
    assert_eq!(committed.sequences.len(), generated.sequences.len());
    for g in &generated.sequences {
        let c = committed.sequence(&g.person, &g.expression).unwrap();
        assert!(
            c.frames == g.frames,
            "assets/demo/{}/{}.npy is stale: run `facegen demo-data assets/demo`",
            g.person,
            g.expression
        );
    }
}
