//! Units and frame rates through the model: recorded in the file, used for the length of a
//! performance in seconds, and for exports in other units.
//!
//! The model here is the demo data with bruno's takes stated at 60 fps and everyone else's at
//! 30, in centimetres: bruno's 36-frame takes last 35/60 s, alice's 32-frame ones 31/30 s.

#![allow(
    clippy::float_cmp,
    reason = "frame rates are the exact values given; scaled positions are compared with the same f64 product"
)]

use std::collections::HashMap;
use std::path::Path;
use std::sync::OnceLock;

use facegen_core::export::{ExportOptions, Format, MorphAnimation};
use facegen_core::read::read_sequence;
use facegen_core::{Mix, Model, Synthesis, TrainConfig, Units, frames_for, train};
use facegen_demo::{DemoConfig, demo_dataset, trained};
use safetensors::SafeTensors;

const ALICE: usize = 0;
const BRUNO: usize = 1;

/// The demo model with bruno at 60 fps, everyone else at 30, units cm; trained once.
fn mixed_rates() -> &'static Model {
    static MODEL: OnceLock<Model> = OnceLock::new();
    MODEL.get_or_init(|| {
        let mut data = demo_dataset(&DemoConfig::default())
            .with_units(Units::Centimetres)
            .unwrap();
        for s in &mut data.sequences {
            s.fps = Some(if s.person == "bruno" { 60.0 } else { 30.0 });
        }
        train(&data, &TrainConfig::default()).unwrap()
    })
}

fn request(from: Mix, frames: usize) -> Synthesis {
    Synthesis {
        from,
        to: None,
        frames,
        timing: None,
        head_motion: true,
    }
}

/// The model file's bytes with `edit` applied to its `model` description (the JSON header).
fn with_header(
    model: &Model,
    edit: impl Fn(&mut serde_json::Map<String, serde_json::Value>),
) -> Vec<u8> {
    let bytes = model.to_bytes().unwrap();
    let (_, header) = SafeTensors::read_metadata(&bytes).unwrap();
    let mut metadata: HashMap<String, String> = header.metadata().clone().unwrap();
    let mut info: serde_json::Value = serde_json::from_str(&metadata["model"]).unwrap();
    edit(info.as_object_mut().unwrap());
    metadata.insert("model".to_owned(), info.to_string());
    let tensors = SafeTensors::deserialize(&bytes).unwrap();
    safetensors::serialize(tensors.tensors(), Some(metadata)).unwrap()
}

#[test]
fn a_model_file_keeps_units_and_stated_rates() {
    let model = mixed_rates();
    let info = model.info();
    assert_eq!(info.units, Some(Units::Centimetres));
    let x = model.expressions().len();
    let want: Vec<Option<f32>> = (0..model.persons().len() * x)
        .map(|c| Some(if c / x == BRUNO { 60.0 } else { 30.0 }))
        .collect();
    assert_eq!(info.cell_fps, want);
    assert!(model.has_stated_fps());
    let again = Model::from_bytes(&model.to_bytes().unwrap()).unwrap();
    assert_eq!(&again, model);
    assert_eq!(again.units(), Some(Units::Centimetres));
    assert_eq!(again.cell_fps(BRUNO, 2), 60.0);

    // The header spells them for other readers: "cm", one rate per cell.
    let bytes = model.to_bytes().unwrap();
    let (_, header) = SafeTensors::read_metadata(&bytes).unwrap();
    let json: serde_json::Value =
        serde_json::from_str(&header.metadata().as_ref().unwrap()["model"]).unwrap();
    assert_eq!(json["units"], "cm");
    assert_eq!(json["cell_fps"][3], 60.0);
}

#[test]
fn an_older_model_file_without_units_or_rates_loads_as_unknown() {
    let model = mixed_rates();
    let old = with_header(model, |info| {
        info.remove("units");
        info.remove("cell_fps");
    });
    let loaded = Model::from_bytes(&old).unwrap();
    assert_eq!(loaded.units(), None);
    assert!(!loaded.has_stated_fps());
    // Every cell plays at the one rate the file has.
    assert_eq!(loaded.fps(), model.fps());
    assert_eq!(loaded.cell_fps(BRUNO, 0), model.fps());
    assert_eq!(loaded.motion_decomposition(), model.motion_decomposition());

    // Damaged rates are errors, not panics.
    let short = with_header(model, |info| {
        info.insert("cell_fps".to_owned(), serde_json::json!([30.0]));
    });
    let e = Model::from_bytes(&short).unwrap_err().to_string();
    assert!(e.contains("do not match"), "{e}");
    let zero = with_header(model, |info| {
        let cells = info["frame_counts"].as_array().unwrap().len();
        info.insert("cell_fps".to_owned(), serde_json::json!(vec![0.0; cells]));
    });
    let e = Model::from_bytes(&zero).unwrap_err().to_string();
    assert!(e.contains("positive"), "{e}");
    let inch = with_header(model, |info| {
        info.insert("units".to_owned(), serde_json::json!("inch"));
    });
    assert!(Model::from_bytes(&inch).is_err());
}

#[test]
fn each_training_cell_comes_out_at_its_own_frame_count_and_rate() {
    let model = mixed_rates();
    for p in 0..model.persons().len() {
        for e in 0..model.expressions().len() {
            let cell = Mix::cell(model, p, e);
            let fps = if p == BRUNO { 60.0 } else { 30.0 };
            assert_eq!(model.default_fps(&cell), fps);
            assert_eq!(model.default_frames(&cell), model.frame_count(p, e));
            assert_eq!(model.frames_at(&cell, fps), model.frame_count(p, e));
            let seconds = (model.frame_count(p, e) - 1) as f64 / f64::from(fps);
            assert!((model.default_seconds(&cell) - seconds).abs() < 1e-12);
        }
    }
    // Bruno's 60 fps takes are shorter in seconds than alice's 30 fps ones, with more frames.
    assert!(model.frame_count(BRUNO, 0) > model.frame_count(ALICE, 0));
    assert!(model.cell_seconds(BRUNO, 0) < model.cell_seconds(ALICE, 0));
}

#[test]
fn a_mix_of_a_30_and_a_60_fps_person_lasts_the_blend_of_their_seconds() {
    let model = mixed_rates();
    let w = |n: &str, x: f32| (n.to_owned(), x);
    let half = Mix::from_names(
        model,
        &[w("alice", 0.5), w("bruno", 0.5)],
        &[w("soft_affection", 1.0)],
        None,
    )
    .unwrap();
    let (a, b) = (model.frame_count(ALICE, 0), model.frame_count(BRUNO, 0));
    let seconds = 0.5 * (a - 1) as f64 / 30.0 + 0.5 * (b - 1) as f64 / 60.0;
    assert!((model.default_seconds(&half) - seconds).abs() < 1e-9);
    // A tie: the first cell in order (alice, 30 fps) sets the rate.
    assert_eq!(model.default_fps(&half), 30.0);
    let frames = model.default_frames(&half);
    assert_eq!(frames, frames_for(seconds, 30.0));
    let played = (frames - 1) as f64 / 30.0;
    assert!(
        (played - seconds).abs() <= 0.5 / 30.0,
        "{played} s vs {seconds} s"
    );
    // Blending frame counts instead would play (a + b) / 2 frames at 30 fps: far too long.
    let by_counts = ((a + b) as f64 / 2.0 - 1.0) / 30.0;
    assert!(by_counts - seconds > 0.2, "{by_counts} vs {seconds}");

    // The heavier person sets the rate; the length stays the blend in seconds.
    let more_bruno = Mix::from_names(
        model,
        &[w("alice", 0.25), w("bruno", 0.75)],
        &[w("soft_affection", 1.0)],
        None,
    )
    .unwrap();
    assert_eq!(model.default_fps(&more_bruno), 60.0);
    let seconds = 0.25 * (a - 1) as f64 / 30.0 + 0.75 * (b - 1) as f64 / 60.0;
    assert_eq!(model.default_frames(&more_bruno), frames_for(seconds, 60.0));

    // A glTF export of the mix: its last keyframe is at the blended length.
    let animation = MorphAnimation::new(model, &request(half, frames), 30.0).unwrap();
    let last = f64::from(*animation.times_secs.last().unwrap());
    assert!((last - played).abs() < 1e-6, "{last} vs {played}");
}

#[test]
fn resampling_shows_the_same_motion_at_equal_times() {
    let model = mixed_rates();
    let w = |n: &str, x: f32| (n.to_owned(), x);
    let mixes = [
        Mix::cell(model, BRUNO, 1),
        Mix::from_names(
            model,
            &[w("alice", 0.3), w("bruno", 0.7)],
            &[w("coy_flirtation", 0.6), w("devious_smirk", 0.4)],
            None,
        )
        .unwrap(),
    ];
    let v3 = 3 * model.vertex_count();
    for mix in mixes {
        // One second at 30 and at 60 fps: 31 and 61 frames, frame t at t / fps seconds.
        let at30 = model
            .synthesize(&request(mix.clone(), frames_for(1.0, 30.0)))
            .unwrap();
        let at60 = model
            .synthesize(&request(mix.clone(), frames_for(1.0, 60.0)))
            .unwrap();
        assert_eq!((at30.count, at60.count), (31, 61));
        for t in [0, 4, 13, 22, 30] {
            let a = &at30.positions[t * v3..(t + 1) * v3];
            let b = &at60.positions[2 * t * v3..(2 * t + 1) * v3];
            let worst = a
                .iter()
                .zip(b)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f32::max);
            // Measured: bit-identical (frame t at 30 fps and 2t at 60 fps have the same τ, and
            // a resampled timing curve passes through its samples); the bound is rounding.
            assert!(worst < 1e-6, "{} s: {worst} cm apart", t as f64 / 30.0);
        }
        // The mix's own length, resampled: seconds x fps + 1 frames at either rate.
        let seconds = model.default_seconds(&mix);
        for fps in [24.0, 30.0, 60.0, 120.0] {
            assert_eq!(model.frames_at(&mix, fps), frames_for(seconds, fps));
        }
    }
    // Without stated rates the length in seconds is unknown: the frame count stays the
    // training counts blended by the mix, whatever rate it is played at.
    let demo = trained();
    let cell = Mix::cell(demo, 2, 0);
    assert!(
        demo.has_stated_fps(),
        "the in-memory demo data states 30 fps"
    );
    let unstated = Model::from_bytes(&with_header(demo, |info| {
        info.remove("cell_fps");
    }))
    .unwrap();
    assert_eq!(unstated.frames_at(&cell, 60.0), demo.frame_count(2, 0));
    assert_eq!(demo.frames_at(&cell, 60.0), 2 * demo.frame_count(2, 0) - 1);
}

#[test]
fn exports_in_other_units_scale_positions_by_the_exact_ratio() {
    let model = mixed_rates();
    let dir = tempfile::tempdir().unwrap();
    let req = request(Mix::cell(model, 2, 1), 12);
    let export = |name: &str, units: Option<Units>| {
        let path = dir.path().join(name);
        let options = ExportOptions {
            units,
            ..ExportOptions::default()
        };
        let summary = facegen_core::export::write(&path, model, &req, &options).unwrap();
        (path, summary)
    };
    let (cm, said) = export("cm.npy", None);
    assert!(said.to_string().contains("in cm"), "{said}");
    let (m, said) = export("m.npy", Some(Units::Metres));
    assert_eq!(said.units, Some(Units::Metres));
    let (mm, _) = export("mm.npy", Some(Units::Millimetres));
    let (same, _) = export("same.npy", Some(Units::Centimetres));
    facegen_core::export::write_topology_obj(
        &dir.path().join("topology.obj"),
        model.topology(),
        &vec![0.0; 3 * model.vertex_count()],
    )
    .unwrap();
    let read = |p: &Path| read_sequence(p).unwrap().1.positions;
    let (cm, m, mm, same) = (read(&cm), read(&m), read(&mm), read(&same));
    assert_eq!(same, cm, "asking for the model's own units changes nothing");
    for ((&c, &x), &y) in cm.iter().zip(&m).zip(&mm) {
        assert_eq!(x, (f64::from(c) * 0.01) as f32);
        assert_eq!(y, (f64::from(c) * 10.0) as f32);
    }

    // glTF: in metres unless asked otherwise; every keyframe, head motion included, is the
    // centimetre one times the ratio.
    let (glb_cm, _) = export("cm.glb", Some(Units::Centimetres));
    let (glb_m, said) = export("m.glb", None);
    assert!(said.to_string().contains("in m,"), "{said}");
    let (a, b) = (read(&glb_cm), read(&glb_m));
    let worst = a
        .iter()
        .zip(&b)
        .map(|(c, x)| (f64::from(*c) * 0.01 - f64::from(*x)).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-7, "glb in m is {worst} m from the cm one scaled");
    let bytes = std::fs::read(&glb_m).unwrap();
    let glb = gltf::Glb::from_slice(&bytes).unwrap();
    let json: serde_json::Value = serde_json::from_slice(&glb.json).unwrap();
    assert_eq!(json["asset"]["extras"]["facegen"]["units"], "m");
    assert_eq!(json["asset"]["extras"]["facegen"]["source_units"], "cm");

    // A model that does not know its units cannot convert them.
    let options = ExportOptions {
        format: Some(Format::Npy),
        units: Some(Units::Metres),
        ..ExportOptions::default()
    };
    let out = dir.path().join("unknown.npy");
    let unknown = Model::from_bytes(&with_header(model, |info| {
        info.remove("units");
    }))
    .unwrap();
    let e = facegen_core::export::write(&out, &unknown, &req, &options)
        .unwrap_err()
        .to_string();
    assert!(e.contains("does not know the units"), "{e}");
    assert!(!out.exists());
}
