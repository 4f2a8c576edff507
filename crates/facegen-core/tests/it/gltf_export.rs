//! glTF export against the frames `facegen export --format npy` writes.
//!
//! Each export is loaded with the `gltf` crate and evaluated here, independently of facegen's
//! own glTF reader: at keyframe `t`, `POSITION + Σ_i w_{t,i} target_i` (morph targets and the
//! `weights` channel), then the node transforms of the mesh's ancestors (translation / rotation
//! channels at key `t`, static TRS otherwise). The result is compared with
//! [`Model::synthesize`] written as npy by [`facegen_core::export::write_npy`] and read back.
//! Tolerance: 1e-4 data units (centimetres for the demo data) at every vertex of every frame.

use std::path::Path;
use std::sync::OnceLock;

use facegen_core::export::MorphAnimation;
use facegen_core::export::gltf::{GltfFormat, GltfOptions, write_gltf};
use facegen_core::{Kernel, Mix, Model, Synthesis, TrainConfig};
use facegen_demo::{DemoConfig, demo_dataset, trained};
use ndarray::Array3;
use ndarray_npy::ReadNpyExt;

const TOLERANCE: f32 = 1e-4;

fn thin_plate_model() -> &'static Model {
    static MODEL: OnceLock<Model> = OnceLock::new();
    MODEL.get_or_init(|| {
        let config = TrainConfig::default()
            .with_kernel(Kernel::ThinPlate)
            .with_centers(8);
        facegen_core::train(&demo_dataset(&DemoConfig::default()), &config).unwrap()
    })
}

fn mix(
    model: &Model,
    style: &[(&str, f32)],
    expression: &[(&str, f32)],
    geometry: Option<&[(&str, f32)]>,
) -> Mix {
    let own = |w: &[(&str, f32)]| {
        w.iter()
            .map(|(n, x)| ((*n).to_owned(), *x))
            .collect::<Vec<_>>()
    };
    let geometry = geometry.map(own);
    Mix::from_names(model, &own(style), &own(expression), geometry.as_deref()).unwrap()
}

/// The requests of the issue: a fixed mix, an expression transition (Fig. 6), a geometry
/// transition (Eq. 18), and a style + expression transition (quadratic in lambda).
fn requests(model: &Model) -> Vec<(&'static str, Synthesis)> {
    let fixed = mix(
        model,
        &[("alice", 0.7), ("chen", 0.3)],
        &[("soft_affection", 0.6), ("devious_smirk", 0.4)],
        None,
    );
    let smirk = mix(
        model,
        &[("alice", 0.7), ("chen", 0.3)],
        &[("devious_smirk", 1.0)],
        None,
    );
    let bruno_geometry = mix(
        model,
        &[("alice", 0.7), ("chen", 0.3)],
        &[("soft_affection", 0.6), ("devious_smirk", 0.4)],
        Some(&[("bruno", 1.0)]),
    );
    let chen_smirk = mix(model, &[("chen", 1.0)], &[("devious_smirk", 1.0)], None);
    let request = |from: &Mix, to: Option<&Mix>, frames: usize, head_motion: bool| Synthesis {
        from: from.clone(),
        to: to.cloned(),
        frames,
        timing: None,
        head_motion,
    };
    vec![
        ("fixed", request(&fixed, None, 37, true)),
        ("fixed_no_head", request(&fixed, None, 12, false)),
        (
            "expression_transition",
            request(&fixed, Some(&smirk), 41, true),
        ),
        (
            "geometry_transition",
            request(&fixed, Some(&bruno_geometry), 30, true),
        ),
        (
            "style_and_expression_transition",
            request(&fixed, Some(&chen_smirk), 45, true),
        ),
    ]
}

/// Column-major 4x4 product `a b`.
fn mul(a: &[[f32; 4]; 4], b: &[[f32; 4]; 4]) -> [[f32; 4]; 4] {
    let mut out = [[0.0_f32; 4]; 4];
    for (c, col) in out.iter_mut().enumerate() {
        for (r, x) in col.iter_mut().enumerate() {
            *x = (0..4).map(|k| a[k][r] * b[c][k]).sum();
        }
    }
    out
}

/// Evaluates every keyframe of a facegen export with the `gltf` crate (see the module docs).
fn evaluate(path: &Path) -> (Vec<Vec<f32>>, Vec<f32>, gltf::Document) {
    let (doc, buffers, _) = gltf::import(path).unwrap();
    let data = |b: gltf::Buffer| Some(&*buffers[b.index()]);
    let mesh_node = doc.nodes().find(|n| n.mesh().is_some()).unwrap();
    let primitive = mesh_node.mesh().unwrap().primitives().next().unwrap();
    let reader = primitive.reader(data);
    let base: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
    let targets: Vec<Vec<[f32; 3]>> = reader
        .read_morph_targets()
        .map(|(positions, _, _)| positions.unwrap().collect())
        .collect();

    let animation = doc.animations().next().unwrap();
    let mut times = Vec::new();
    let mut weights = Vec::new();
    let mut translations: Vec<(usize, Vec<[f32; 3]>)> = Vec::new();
    let mut rotations: Vec<(usize, Vec<[f32; 4]>)> = Vec::new();
    for channel in animation.channels() {
        assert_eq!(
            channel.sampler().interpolation(),
            gltf::animation::Interpolation::Linear
        );
        let r = channel.reader(data);
        times = r.read_inputs().unwrap().collect();
        let node = channel.target().node().index();
        match r.read_outputs().unwrap() {
            gltf::animation::util::ReadOutputs::MorphTargetWeights(w) => {
                assert_eq!(node, mesh_node.index());
                weights = w.into_f32().collect();
            }
            gltf::animation::util::ReadOutputs::Translations(t) => {
                translations.push((node, t.collect()));
            }
            gltf::animation::util::ReadOutputs::Rotations(q) => {
                rotations.push((node, q.into_f32().collect()));
            }
            gltf::animation::util::ReadOutputs::Scales(_) => {
                panic!("facegen writes no scale channel")
            }
        }
    }
    assert_eq!(weights.len(), times.len() * targets.len());

    // Ancestors of the mesh node, root first.
    let parent_of = |i: usize| doc.nodes().find(|n| n.children().any(|c| c.index() == i));
    let mut chain = vec![mesh_node.clone()];
    while let Some(p) = parent_of(chain[0].index()) {
        chain.insert(0, p);
    }

    let frames = (0..times.len())
        .map(|t| {
            let mut world = [
                [1.0, 0.0, 0.0, 0.0],
                [0.0, 1.0, 0.0, 0.0],
                [0.0, 0.0, 1.0, 0.0],
                [0.0, 0.0, 0.0, 1.0],
            ];
            for node in &chain {
                let (mut translation, mut rotation, scale) = node.transform().decomposed();
                if let Some((_, keys)) = translations.iter().find(|(n, _)| *n == node.index()) {
                    translation = keys[t];
                }
                if let Some((_, keys)) = rotations.iter().find(|(n, _)| *n == node.index()) {
                    rotation = keys[t];
                }
                let local = gltf::scene::Transform::Decomposed {
                    translation,
                    rotation,
                    scale,
                }
                .matrix();
                world = mul(&world, &local);
            }
            let w = &weights[t * targets.len()..(t + 1) * targets.len()];
            base.iter()
                .enumerate()
                .flat_map(|(v, p)| {
                    let mut q = *p;
                    for (target, &wi) in targets.iter().zip(w) {
                        for k in 0..3 {
                            q[k] += wi * target[v][k];
                        }
                    }
                    (0..3).map(move |r| {
                        world[0][r] * q[0] + world[1][r] * q[1] + world[2][r] * q[2] + world[3][r]
                    })
                })
                .collect()
        })
        .collect();
    (frames, times, doc)
}

/// The frames `write_npy` writes for `request`, read back from the file.
fn npy_frames(model: &Model, request: &Synthesis, dir: &Path) -> Array3<f32> {
    let path = dir.join("frames.npy");
    facegen_core::export::write_npy(&path, &model.synthesize(request).unwrap()).unwrap();
    Array3::<f32>::read_npy(std::fs::File::open(&path).unwrap()).unwrap()
}

fn max_deviation(frames: &[Vec<f32>], npy: &Array3<f32>) -> f32 {
    let (t, v, _) = npy.dim();
    assert_eq!(frames.len(), t, "keyframes vs npy frames");
    let mut worst = 0.0_f32;
    for (i, frame) in frames.iter().enumerate() {
        assert_eq!(frame.len(), 3 * v);
        for (j, p) in frame.chunks_exact(3).enumerate() {
            let d = (0..3)
                .map(|k| (p[k] - npy[[i, j, k]]).powi(2))
                .sum::<f32>()
                .sqrt();
            worst = worst.max(d);
        }
    }
    worst
}

#[test]
fn glb_and_gltf_reproduce_the_npy_export_at_every_keyframe() {
    let dir = tempfile::tempdir().unwrap();
    let mut report = Vec::new();
    for (model_name, model) in [("gaussian", trained()), ("thin-plate", thin_plate_model())] {
        for (name, request) in requests(model) {
            let npy = npy_frames(model, &request, dir.path());
            for format in [GltfFormat::Glb, GltfFormat::Gltf] {
                let ext = if format == GltfFormat::Glb {
                    "glb"
                } else {
                    "gltf"
                };
                let path = dir.path().join(format!("{name}.{ext}"));
                let options = GltfOptions { format, fps: 24.0 };
                let summary = write_gltf(&path, model, &request, &options).unwrap();
                assert_eq!(summary.frames, request.frames);
                assert_eq!(
                    std::fs::metadata(&path).unwrap().len() as usize,
                    summary.bytes
                );
                let (frames, times, doc) = evaluate(&path);
                let worst = max_deviation(&frames, &npy);
                report.push(format!(
                    "{model_name} {name}.{ext}: {} targets, max deviation {worst:.3e}",
                    summary.targets
                ));
                assert!(
                    worst < TOLERANCE,
                    "{model_name} {name}.{ext}: max deviation {worst} from the npy export"
                );

                // Keyframe times t / fps; names and metadata present.
                for (t, &time) in times.iter().enumerate() {
                    assert!(
                        (time - t as f32 / 24.0).abs() < 1e-6,
                        "{name}: key {t} at {time} s"
                    );
                }
                let json = doc.as_json();
                let names = json.meshes[0].extras.as_ref().unwrap().get();
                let names: serde_json::Value = serde_json::from_str(names).unwrap();
                assert_eq!(
                    names["targetNames"].as_array().unwrap().len(),
                    summary.targets
                );
                let extras: serde_json::Value =
                    serde_json::from_str(json.asset.extras.as_ref().unwrap().get()).unwrap();
                assert_eq!(
                    extras["facegen"]["persons"],
                    serde_json::json!(["alice", "bruno", "chen"])
                );
                assert_eq!(extras["facegen"]["frames"], request.frames);
                assert_eq!(extras["facegen"]["from"]["style"]["alice"], 0.7_f32);
            }
        }
    }
    println!("{}", report.join("\n"));
}

#[test]
fn every_weight_lies_in_the_unit_interval_and_keyframes_match_synthesis() {
    for model in [trained(), thin_plate_model()] {
        for (name, request) in requests(model) {
            let animation = MorphAnimation::new(model, &request, 30.0).unwrap();
            assert!(
                animation.weights.iter().all(|w| (0.0..=1.0).contains(w)),
                "{name}: a weight outside [0, 1]"
            );
            assert_eq!(
                animation.weights.len(),
                request.frames * animation.targets.len()
            );
            let frames = model.synthesize(&request).unwrap();
            let mut out = vec![0.0_f32; 3 * model.vertex_count()];
            for t in 0..request.frames {
                animation.frame_into(t, &mut out);
                let (_, max) = facegen_core::mesh::vertex_errors(&out, frames.frame(t));
                assert!(max < f64::from(TOLERANCE), "{name} frame {t}: {max}");
                assert!((animation.times_secs[t] - t as f32 / 30.0).abs() < 1e-6);
            }
        }
    }
}

#[test]
fn target_count_follows_what_moves() {
    let model = trained();
    let k = model.kernel_len();
    let counts: Vec<(&str, usize)> = requests(model)
        .iter()
        .map(|(n, r)| {
            (
                *n,
                MorphAnimation::new(model, r, 30.0).unwrap().targets.len(),
            )
        })
        .collect();
    // K - 1 terms (the constant folds into the base) per power of lambda, plus one offset per
    // power >= 1.
    assert_eq!(
        counts,
        [
            ("fixed", k - 1),
            ("fixed_no_head", k - 1),
            ("expression_transition", 2 * (k - 1) + 1),
            ("geometry_transition", k - 1 + 1),
            ("style_and_expression_transition", 3 * (k - 1) + 2),
        ]
    );
}

#[test]
fn bad_requests_and_paths_are_errors_that_leave_nothing() {
    let model = trained();
    let dir = tempfile::tempdir().unwrap();
    let (_, request) = requests(model).remove(0);
    let options = GltfOptions {
        format: GltfFormat::Glb,
        fps: 0.0,
    };
    let e = write_gltf(&dir.path().join("a.glb"), model, &request, &options)
        .unwrap_err()
        .to_string();
    assert!(e.contains("fps"), "{e}");
    let short = Synthesis {
        frames: 1,
        ..request.clone()
    };
    assert!(
        write_gltf(
            &dir.path().join("a.glb"),
            model,
            &short,
            &GltfOptions::default()
        )
        .is_err()
    );
    let missing = dir.path().join("no/such/folder/a.glb");
    let e = write_gltf(&missing, model, &request, &GltfOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("a.glb"), "{e}");
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        0,
        "nothing is left behind"
    );
}

/// On the ICT-FaceKit smiles (`../shared/tools/ict_smiles.json`, baked as npy into
/// `target/bench-data/ict_npy` on first use, or `FACEGEN_ICT_NPY`).
#[test]
fn ict_exports_of_100_frames_reproduce_the_npy_export_and_stay_small() {
    let Some(root) = facegen_testing::needs(facegen_testing::ict_npy()) else {
        return;
    };
    let model = facegen_core::train(
        &facegen_core::read::read_dataset(&root).unwrap(),
        &TrainConfig::default(),
    )
    .unwrap();
    let m = |e: &[(&str, f32)], g: Option<&[(&str, f32)]>| mix(&model, &[("M", 1.0)], e, g);
    let soft = m(&[("soft_affection", 1.0)], None);
    let cases = [
        ("fixed", None),
        (
            "expression_transition",
            Some(m(&[("devious_smirk", 1.0)], None)),
        ),
        (
            "geometry_transition",
            Some(m(&[("soft_affection", 1.0)], Some(&[("S", 1.0)]))),
        ),
    ];
    let dir = tempfile::tempdir().unwrap();
    for (name, to) in cases {
        let request = Synthesis {
            from: soft.clone(),
            to,
            frames: 100,
            timing: None,
            head_motion: true,
        };
        let npy = npy_frames(&model, &request, dir.path());
        let path = dir.path().join(format!("{name}.glb"));
        let summary = write_gltf(&path, &model, &request, &GltfOptions::default()).unwrap();
        let (frames, _, _) = evaluate(&path);
        let worst = max_deviation(&frames, &npy);
        println!(
            "ICT {name}: {} vertices, 100 frames, {} targets, {} bytes, max deviation from npy {worst:.3e} cm",
            summary.vertices, summary.targets, summary.bytes
        );
        assert!(worst < TOLERANCE, "ICT {name}: {worst}");
        if name == "fixed" {
            assert!(
                summary.bytes < 5_000_000,
                "a 100-frame fixed-mix export is {} bytes",
                summary.bytes
            );
        }
    }
}

/// Normal deltas fitted over the keyframes bring what an engine shades close to each
/// keyframe's true normals; without them every frame has the first frame's.
#[test]
fn normal_deltas_bring_the_shading_to_each_keyframes_true_normals() {
    let model = trained();
    let (_, mut request) = requests(model)
        .into_iter()
        .find(|(name, _)| *name == "expression_transition")
        .unwrap();
    // More keyframes than targets, so that the deltas are a fit, not an interpolation.
    request.frames = 150;
    let mut animation = MorphAnimation::new(model, &request, 30.0).unwrap();
    assert!(animation.targets.len() < 100);
    let before = animation.shading_error();
    assert!(before.with_deltas.is_none());
    animation.fit_normal_deltas();
    let after = animation.shading_error();
    let with = after.with_deltas.unwrap();
    println!(
        "demo expression transition, normals: {with} with deltas, {} without",
        after.without_deltas
    );
    assert_eq!(
        before.without_deltas, after.without_deltas,
        "'without' is the first frame's normals either way"
    );
    assert!(
        with.p95 < 0.25 * after.without_deltas.p95,
        "{with} vs {}",
        after.without_deltas
    );
    assert!(
        with.max < 0.5 * after.without_deltas.max,
        "{with} vs {}",
        after.without_deltas
    );
    assert!(animation.targets.iter().all(|t| {
        t.normals
            .as_ref()
            .is_some_and(|n| n.len() == animation.base.len())
    }));

    // The file carries them: one NORMAL accessor per target.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("normals.glb");
    facegen_core::export::write_animation(&path, &animation, GltfFormat::Glb).unwrap();
    let (doc, _, _) = gltf::import(&path).unwrap();
    let primitive = doc.meshes().next().unwrap().primitives().next().unwrap();
    assert!(primitive.morph_targets().all(|t| t.normals().is_some()));
}

/// `max_targets`: the principal components of the motion, exact where its rank allows, with
/// the error it reports matching an independent evaluation of the file.
#[test]
fn fewer_targets_are_exact_where_the_rank_allows_and_report_their_error() {
    let model = trained();
    let (_, mut request) = requests(model)
        .into_iter()
        .find(|(name, _)| *name == "expression_transition")
        .unwrap();
    let dir = tempfile::tempdir().unwrap();
    // 6 keyframes: the motion about its mean has rank at most 5.
    request.frames = 6;
    let mut animation = MorphAnimation::new(model, &request, 30.0).unwrap();
    let full = animation.targets.len();
    let exact = animation.reduce_targets(5);
    println!(
        "6 keyframes, {full} targets -> 5: {}",
        exact.describe(model.units())
    );
    assert_eq!((exact.from, exact.to), (full, 5));
    assert!(exact.max_error < 1e-4, "{exact:?}");
    assert!(animation.weights.iter().all(|w| (0.0..=1.0).contains(w)));

    request.frames = 60;
    let npy = npy_frames(model, &request, dir.path());
    let mut animation = MorphAnimation::new(model, &request, 30.0).unwrap();
    let reduced = animation.reduce_targets(3);
    let path = dir.path().join("three.glb");
    facegen_core::export::write_animation(&path, &animation, GltfFormat::Glb).unwrap();
    let (frames, _, _) = evaluate(&path);
    let measured = max_deviation(&frames, &npy);
    println!(
        "60 keyframes -> 3 targets: {}; evaluated file {measured:.4e}",
        reduced.describe(model.units())
    );
    assert_eq!(animation.targets.len(), 3);
    assert!(
        reduced.max_error > 1e-3,
        "3 components do not hold this transition exactly"
    );
    assert!(
        (f64::from(measured) - reduced.max_error).abs() < 1e-4 + 1e-3 * reduced.max_error,
        "reported {} vs evaluated {measured}",
        reduced.max_error
    );
    assert!(
        reduced.retained > 0.9 && reduced.retained < 1.0,
        "{reduced:?}"
    );
}
