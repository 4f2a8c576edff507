//! Driving a blendshape rig with the model's synthesis (`facegen_core::rig`).

use std::fmt::Write as _;
use std::path::Path;

use facegen_core::rig::{Placement, Rig, RigDriver, RigOptions};
use facegen_core::{Face, Mix, Model, TrainConfig};
use nalgebra::{UnitQuaternion, Vector3};

/// The frames of `face` without head motion, relative to its neutral (frames x 3V).
fn motion(face: &Face, frames: usize) -> Vec<f32> {
    let v3 = face.frame_len();
    let mut out = vec![0.0; frames * v3];
    for (t, m) in out.chunks_exact_mut(v3).enumerate() {
        face.positions_into(t as f64 / (frames - 1) as f64, m);
        for (x, n) in m.iter_mut().zip(&face.neutral[..v3]) {
            *x -= n;
        }
    }
    out
}

/// A rig whose shapes are the motion of `shapes` (each a face and the normalized time of one
/// of its frames), on the model's mean neutral moved by `rotation`, shifted and given in
/// millimetres (the demo model is in centimetres).
fn rig_of_frames(model: &Model, shapes: &[(&Face, f64)], rotation: UnitQuaternion<f64>) -> Rig {
    let to_rig = |p: &[f32], shift: f64| -> Vec<f32> {
        p.chunks_exact(3)
            .flat_map(|v| {
                let x = rotation * Vector3::new(f64::from(v[0]), f64::from(v[1]), f64::from(v[2]));
                [x.x + shift, x.y - shift, x.z].map(|a| (a * 10.0) as f32)
            })
            .collect()
    };
    let mut deltas = Vec::new();
    for (face, tau) in shapes {
        let v3 = face.frame_len();
        let mut m = vec![0.0; v3];
        face.positions_into(*tau, &mut m);
        for (x, n) in m.iter_mut().zip(&face.neutral[..v3]) {
            *x -= n;
        }
        deltas.extend(to_rig(&m, 0.0));
    }
    Rig {
        source: "rig-of-frames".into(),
        names: (0..shapes.len()).map(|k| format!("shape{k}")).collect(),
        neutral: to_rig(&facegen_core::estimate::mean_neutral(model), 3.0),
        deltas,
        topology: model.topology().clone(),
    }
}

/// The apex frames (normalized time ½) of four cells: distinct shapes.
fn four_cells(model: &Model) -> Vec<Face> {
    [(0, 0), (1, 1), (2, 2), (0, 2)]
        .into_iter()
        .map(|(p, e)| model.face(&Mix::cell(model, p, e)))
        .collect()
}

#[test]
fn a_rig_made_of_the_models_own_frames_is_placed_and_fitted_exactly() {
    let model = facegen_demo::trained();
    let faces = four_cells(model);
    let shapes: Vec<(&Face, f64)> = faces.iter().map(|f| (f, 0.5)).collect();
    let turn = UnitQuaternion::from_euler_angles(0.3, -0.2, 0.1);
    let rig = rig_of_frames(model, &shapes, turn);
    let driver = RigDriver::new(rig, model, RigOptions::default()).unwrap();
    let p = driver.placement;
    println!(
        "placement: scale {} (size ratio {:.4}), rotation {:.4} rad, residual {:.2e}",
        p.scale,
        p.size_ratio,
        p.rigid.rotation.angle(),
        p.residual_rms
    );
    assert!(
        (p.scale - 0.1).abs() < 1e-12,
        "the rig is in mm, the model in cm: {}",
        p.scale
    );
    assert!(
        p.rigid.rotation.angle_to(&turn.inverse()) < 1e-5,
        "{:?}",
        p.rigid.rotation
    );
    assert!(p.residual_rms < 1e-5, "{}", p.residual_rms);

    // Each cell's middle frame (of 3: τ = ½) is its own shape, alone.
    for (k, face) in faces.iter().enumerate() {
        let track = driver.fit_face(face, 3, true);
        let w = track.weights_at(1);
        for (j, &x) in w.iter().enumerate() {
            let want = if j == k { 1.0 } else { 0.0 };
            assert!((x - want).abs() < 2e-3, "cell {k}: weights {w:?}");
        }
        assert!(
            track.residual[1] < 1e-4,
            "cell {k}: residual {}",
            track.residual[1]
        );
        assert!(track.weights.iter().all(|w| (0.0..=1.0).contains(w)));
    }
    // A whole take given as explicit motion fits to the same weights as from the face.
    let face = &faces[1];
    let frames = model.frame_count(1, 1);
    let track = driver.fit_face(face, frames, false);
    let explicit = driver.fit_motion(&face.neutral, &motion(face, frames), frames);
    let worst = track
        .weights
        .iter()
        .zip(&explicit.weights)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f32::max);
    println!("fit_face vs fit_motion: largest weight difference {worst:.2e}");
    assert!(worst < 1e-4, "{worst}");
    for (a, b) in track.residual.iter().zip(&explicit.residual) {
        assert!((a - b).abs() < 1e-4, "residuals {a} vs {b}");
    }
}

#[test]
fn smoothing_and_sparsity_change_the_fit_the_way_they_say() {
    let model = facegen_demo::trained();
    let faces = four_cells(model);
    let shapes: Vec<(&Face, f64)> = faces.iter().map(|f| (f, 0.5)).collect();
    let rig = rig_of_frames(model, &shapes, UnitQuaternion::identity());
    let face = model.face(&Mix::cell(model, 1, 2));
    let frames = model.frame_count(1, 2);
    let s = shapes.len();
    let fit = |smoothing, sparsity| {
        RigDriver::new(
            rig.clone(),
            model,
            RigOptions {
                smoothing,
                sparsity,
            },
        )
        .unwrap()
        .fit_face(&face, frames, false)
    };
    let roughness = |w: &[f32]| {
        (1..frames)
            .map(|t| {
                (0..s)
                    .map(|i| (w[t * s + i] - w[(t - 1) * s + i]).powi(2))
                    .sum::<f32>()
            })
            .sum::<f32>()
    };
    let (plain, smooth, sparse) = (fit(0.0, 0.0), fit(2.0, 0.0), fit(0.0, 0.5));
    let total = |w: &[f32]| w.iter().sum::<f32>();
    println!(
        "roughness {:.4} -> {:.4} with smoothing; total weight {:.2} -> {:.2} with sparsity; residual {:.2e} / {:.2e} / {:.2e}",
        roughness(&plain.weights),
        roughness(&smooth.weights),
        total(&plain.weights),
        total(&sparse.weights),
        plain.residual_rms(),
        smooth.residual_rms(),
        sparse.residual_rms()
    );
    assert!(roughness(&smooth.weights) < 0.7 * roughness(&plain.weights));
    assert!(total(&sparse.weights) < 0.9 * total(&plain.weights));
    assert!(smooth.residual_rms() > plain.residual_rms());
    assert!(sparse.residual_rms() > plain.residual_rms());
}

fn write_obj(path: &Path, positions: &[f32], faces: &str) {
    let mut text = String::new();
    for v in positions.chunks_exact(3) {
        writeln!(text, "v {} {} {}", v[0], v[1], v[2]).unwrap();
    }
    std::fs::write(path, text + faces).unwrap();
}

#[test]
fn rig_folders_are_read_and_bad_ones_are_errors_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let neutral = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0];
    let faces = "f 1 2 3\n";
    write_obj(&dir.path().join("neutral.obj"), &neutral, faces);
    write_obj(
        &dir.path().join("smile_L.obj"),
        &[0.0, 0.1, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0],
        faces,
    );
    write_obj(
        &dir.path().join("blink.obj"),
        &[0.0, 0.0, 0.2, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0],
        faces,
    );
    std::fs::write(dir.path().join("README.txt"), "not a shape").unwrap();
    let rig = Rig::read(dir.path()).unwrap();
    assert_eq!(
        rig.names,
        ["blink", "smile_L"],
        "shapes in natural order, by stem"
    );
    assert_eq!(rig.delta(1), &[0.0, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    assert!((rig.delta(0)[2] - 0.2).abs() < 1e-7);

    // A rig on another mesh than the model's: both counts named.
    let err = RigDriver::new(rig, facegen_demo::trained(), RigOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("3 vertices")
            && err.contains(&facegen_demo::trained().vertex_count().to_string()),
        "{err}"
    );

    // Two neutrals: which one is meant is not guessed.
    let ply = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n";
    std::fs::write(dir.path().join("neutral.ply"), ply).unwrap();
    let err = Rig::read(dir.path()).unwrap_err().to_string();
    assert!(err.contains("both neutral.obj and neutral.ply"), "{err}");
    std::fs::remove_file(dir.path().join("neutral.ply")).unwrap();
    write_obj(&dir.path().join("frown.obj"), &neutral[..6], "f 1 2 2\n");
    let err = Rig::read(dir.path()).unwrap_err().to_string();
    assert!(
        err.contains("frown.obj") && err.contains("2 vertices"),
        "{err}"
    );
    std::fs::remove_file(dir.path().join("frown.obj")).unwrap();
    std::fs::remove_file(dir.path().join("neutral.obj")).unwrap();
    let err = Rig::read(dir.path()).unwrap_err().to_string();
    assert!(err.contains("neutral.obj"), "{err}");
    let err = Rig::read(&dir.path().join("smile_L.obj"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("smile_L.obj"), "{err}");
}

#[test]
fn placement_rounds_the_scale_to_a_power_of_ten() {
    let square: Vec<f32> = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0, 0.5].to_vec();
    let metres: Vec<f32> = square.iter().map(|x| x * 0.012).collect(); // a bigger face, in m
    let p = Placement::fit(&metres, &square);
    assert!((p.scale - 100.0).abs() < 1e-9, "{}", p.scale);
    assert!((p.size_ratio - 1.0 / 0.012).abs() < 1e-3);
    assert!(
        p.residual_rms > 0.0,
        "the sizes differ, so the residual shows it"
    );
}

/// The ICT-FaceKit smiles: every training cell exported through the ICT rig, against the rig
/// weights it was baked with (`ground_truth.json`).
#[test]
fn ict_rig_weights_of_every_training_cell_match_the_truth() {
    let Some(root) = facegen_testing::needs(facegen_testing::ict_npy()) else {
        return;
    };
    let Some(shared) = facegen_testing::needs(facegen_testing::shared()) else {
        return;
    };
    let truth: serde_json::Value =
        serde_json::from_slice(&std::fs::read(root.join("ground_truth.json")).unwrap()).unwrap();
    let model = facegen_core::train(
        &facegen_core::read::read_dataset(&root).unwrap(),
        &TrainConfig::default(),
    )
    .unwrap();
    let rig = Rig::read(&shared.join("data/ict-face")).unwrap();
    assert_eq!(rig.shape_count(), 53);
    let names = rig.names.clone();
    let driver = RigDriver::new(rig, &model, RigOptions::default()).unwrap();
    let mut per_shape = vec![0.0_f64; names.len()];
    let (mut count, mut residual2) = (0_usize, 0.0_f64);
    for seq in truth["sequences"].as_array().unwrap() {
        let p = model.person_index(seq["person"].as_str().unwrap()).unwrap();
        let e = model
            .expression_index(seq["expression"].as_str().unwrap())
            .unwrap();
        let frames = model.frame_count(p, e);
        let face = model.face(&Mix::cell(&model, p, e));
        let track = driver.fit_face(&face, frames, true);
        let want = seq["weights"].as_array().unwrap();
        assert_eq!(want.len(), frames);
        for (t, row) in want.iter().enumerate() {
            for (i, w) in row.as_array().unwrap().iter().enumerate() {
                per_shape[i] += (f64::from(track.weights_at(t)[i]) - w.as_f64().unwrap()).abs();
            }
        }
        count += frames;
        residual2 += track.residual.iter().map(|r| r * r).sum::<f64>();
    }
    let per_shape: Vec<f64> = per_shape.iter().map(|x| x / count as f64).collect();
    let mean = per_shape.iter().sum::<f64>() / per_shape.len() as f64;
    let (worst, name) =
        per_shape.iter().zip(&names).fold(
            (0.0, ""),
            |a, (x, n)| if *x > a.0 { (*x, n.as_str()) } else { a },
        );
    println!(
        "ICT rig fit: mean |w - w_true| {mean:.4} over {count} frames x 53 shapes; worst shape {name} {worst:.4}; \
         residual {:.4} cm RMS; placement residual {:.4} cm RMS",
        (residual2 / count as f64).sqrt(),
        driver.placement.residual_rms
    );
    assert!(mean <= 0.03, "mean |w - w_true| {mean}");
    assert!(worst <= 0.1, "{name}: {worst}");
}

/// A rig's glb (`write_rig`) read back as a rig: the same names, neutral and shapes (the demo
/// model states no units, so nothing is rescaled), and the weights it plays.
#[test]
fn a_rigs_glb_reads_back_as_the_same_rig() {
    use facegen_core::export::{RigExportOptions, write_rig};
    use facegen_core::rig::arkit::ArkitMap;

    let model = facegen_demo::trained();
    let faces = four_cells(model);
    let shapes: Vec<(&Face, f64)> = faces.iter().map(|f| (f, 0.5)).collect();
    let rig = rig_of_frames(model, &shapes, UnitQuaternion::identity());
    let arkit = ArkitMap::new(&rig.names, &std::collections::BTreeMap::new()).unwrap();
    let driver = RigDriver::new(rig.clone(), model, RigOptions::default()).unwrap();
    let request = facegen_core::Synthesis {
        from: Mix::cell(model, 1, 1),
        to: None,
        frames: 9,
        timing: None,
        head_motion: true,
    };
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("rig.glb");
    let options = RigExportOptions {
        format: None,
        fps: 30.0,
        normals: true,
    };
    let summary = write_rig(&path, model, &request, &driver, &arkit, &options).unwrap();
    println!("{summary}");
    let back = Rig::read(&path).unwrap();
    assert_eq!(back.names, rig.names);
    assert_eq!(back.vertex_count(), rig.vertex_count());
    let worst = |a: &[f32], b: &[f32]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f32::max)
    };
    assert!(worst(&back.neutral, &rig.neutral) < 1e-5);
    assert!(worst(&back.deltas, &rig.deltas) < 1e-5);
    // Frame 4 of 9 is the cell's middle frame: shape 1 alone.
    let (_, frames) = facegen_core::read::read_sequence(&path).unwrap();
    assert_eq!(frames.count, 9);
    let track = driver.fit_face(&model.face_of(&request), 9, true);
    let w = track.weights_at(4);
    assert!(
        (w[1] - 1.0).abs() < 2e-3 && w[0] < 2e-3 && w[2] < 2e-3,
        "{w:?}"
    );
}
