//! glTF in: exports read back as a dataset, and the round trip export -> train -> synthesize.
//!
//! The demo model's nine training cells are exported as `<root>/<person>/<expression>.glb`
//! (head motion included), read with [`read_dataset`] and trained on again with the same
//! configuration. The frames read must equal the synthesized ones (1e-4 cm), and the model
//! trained on them must synthesize the same frames: for every cell, and for a mix of styles and
//! expressions that is no training cell, within [`ROUND_TRIP_CM`].

use std::path::Path;

use facegen_core::export::gltf::{GltfFormat, GltfOptions, write_gltf};
use facegen_core::mesh::vertex_errors;
use facegen_core::read::{read_dataset, read_sequence};
use facegen_core::{Mix, Model, Synthesis, TrainConfig};
use facegen_demo::trained;

/// Largest vertex distance (cm) allowed between what the model trained on its own exports
/// synthesizes and what the original synthesizes. Retraining re-estimates the phase (Eq. 3), the
/// head motion and the pivot from the exported frames, which is where the difference comes from.
/// Measured here: at most 0.014 cm (mean 1e-3 cm), against 0.055 cm for the original model's own
/// largest training fit error on the demo data; the bound is about half of the latter.
const ROUND_TRIP_CM: f64 = 0.03;

fn cell_request(model: &Model, p: usize, e: usize) -> Synthesis {
    Synthesis {
        from: Mix::cell(model, p, e),
        to: None,
        frames: model.frame_count(p, e),
        timing: None,
        head_motion: true,
    }
}

/// Exports every training cell of `model` under `root` as `<person>/<expression>.<ext>`.
fn export_cells(model: &Model, root: &Path, format: GltfFormat) {
    let ext = if format == GltfFormat::Glb {
        "glb"
    } else {
        "gltf"
    };
    for (p, person) in model.persons().iter().enumerate() {
        std::fs::create_dir_all(root.join(person)).unwrap();
        for (e, expression) in model.expressions().iter().enumerate() {
            let path = root.join(person).join(format!("{expression}.{ext}"));
            write_gltf(
                &path,
                model,
                &cell_request(model, p, e),
                &GltfOptions { format, fps: 30.0 },
            )
            .unwrap();
        }
    }
}

#[test]
fn exports_read_back_as_the_frames_they_were_made_from() {
    let model = trained();
    for format in [GltfFormat::Glb, GltfFormat::Gltf] {
        let dir = tempfile::tempdir().unwrap();
        export_cells(model, dir.path(), format);
        let data = read_dataset(dir.path()).unwrap();
        // The folder layout sorts by name.
        assert_eq!(data.persons(), model.persons());
        assert_eq!(
            data.expressions(),
            ["coy_flirtation", "devious_smirk", "soft_affection"]
        );
        let triangles: Vec<Vec<u32>> = model
            .topology()
            .triangles()
            .iter()
            .map(|t| t.to_vec())
            .collect();
        assert_eq!(data.topology.faces, triangles);
        let mut worst = 0.0_f64;
        for s in &data.sequences {
            let p = model.person_index(&s.person).unwrap();
            let e = model.expression_index(&s.expression).unwrap();
            assert_eq!(s.fps, Some(30.0), "{}", s.source.display());
            let want = model.synthesize(&cell_request(model, p, e)).unwrap();
            assert_eq!(s.frames.count, want.count);
            for t in 0..want.count {
                worst = worst.max(vertex_errors(s.frames.frame(t), want.frame(t)).1);
            }
        }
        println!("{format:?}: frames read back within {worst:.3e} cm of the synthesized ones");
        assert!(worst < 1e-4, "{format:?}: {worst}");
    }
}

#[test]
fn training_on_exports_gives_back_a_model_that_synthesizes_the_same_frames() {
    let model = trained();
    let dir = tempfile::tempdir().unwrap();
    export_cells(model, dir.path(), GltfFormat::Glb);
    // Full rank: the exports are the model's own cells, which a truncated retraining would
    // truncate a second time (99.9 % of the energy of the exports' coefficients, not all).
    let full = TrainConfig::default().with_energy(1.0);
    let again = facegen_core::train(&read_dataset(dir.path()).unwrap(), &full).unwrap();
    assert_eq!(again.persons(), model.persons());
    assert!((again.fps() - 30.0).abs() < 1e-4, "fps {}", again.fps());
    // The same mix for the retrained model, by names (its expressions are sorted by name).
    let translate = |mix: &Mix| {
        let named = |names: &[String], w: &[f32]| {
            names
                .iter()
                .cloned()
                .zip(w.iter().copied())
                .collect::<Vec<_>>()
        };
        let geometry = named(model.persons(), &mix.geometry);
        Mix::from_names(
            &again,
            &named(model.persons(), &mix.style),
            &named(model.expressions(), &mix.expression),
            Some(&geometry),
        )
        .unwrap()
    };

    let mut requests: Vec<(String, Synthesis)> = Vec::new();
    for p in 0..model.persons().len() {
        for e in 0..model.expressions().len() {
            requests.push((format!("cell {p},{e}"), cell_request(model, p, e)));
        }
    }
    let mix = Mix::new(model, &[0.5, 0.3, 0.2], &[0.2, 0.3, 0.5], &[0.1, 0.6, 0.3]).unwrap();
    requests.push((
        "mix".into(),
        Synthesis {
            from: mix.clone(),
            to: None,
            frames: 40,
            timing: None,
            head_motion: true,
        },
    ));
    let mut lines = Vec::new();
    for (name, request) in &requests {
        let a = model.synthesize(request).unwrap();
        let b = again
            .synthesize(&Synthesis {
                from: translate(&request.from),
                ..request.clone()
            })
            .unwrap();
        let (mut mean, mut max) = (0.0_f64, 0.0_f64);
        for t in 0..a.count {
            let (m, x) = vertex_errors(a.frame(t), b.frame(t));
            mean += m / a.count as f64;
            max = max.max(x);
        }
        lines.push(format!("{name}: mean {mean:.2e} cm, max {max:.2e} cm"));
        assert!(
            max < ROUND_TRIP_CM,
            "{name}: the retrained model is off by up to {max} cm"
        );
    }
    let fit = (0..model.persons().len())
        .flat_map(|p| (0..model.expressions().len()).map(move |e| (p, e)))
        .map(|(p, e)| model.fit_error(p, e).max)
        .fold(0.0, f64::max);
    println!(
        "{}\noriginal model's largest training fit error: {fit:.2e} cm",
        lines.join("\n")
    );
}

#[test]
fn truncated_or_corrupted_exports_are_errors_not_panics() {
    let model = trained();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("smile.glb");
    let options = GltfOptions {
        format: GltfFormat::Glb,
        fps: 30.0,
    };
    let request = Synthesis {
        frames: 6,
        ..cell_request(model, 0, 0)
    };
    write_gltf(&path, model, &request, &options).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let cut = dir.path().join("cut.glb");
    let step = (bytes.len() / 97).max(1);
    for len in (0..bytes.len())
        .step_by(step)
        .chain([1, 11, 12, 13, 19, 20, 21])
    {
        std::fs::write(&cut, &bytes[..len]).unwrap();
        let e = read_sequence(&cut)
            .expect_err("a truncated file reads")
            .to_string();
        assert!(e.contains("cut.glb"), "{len} bytes: {e}");
    }
    // Flipped bytes anywhere: an error or (in the binary chunk) other numbers, never a panic.
    for i in (0..bytes.len()).step_by(step) {
        let mut damaged = bytes.clone();
        damaged[i] ^= 0x5a;
        std::fs::write(&cut, &damaged).unwrap();
        let _ = read_sequence(&cut);
    }
}

#[test]
fn sequences_with_other_vertex_counts_are_refused() {
    let model = trained();
    let dir = tempfile::tempdir().unwrap();
    export_cells(model, dir.path(), GltfFormat::Glb);
    // An obj frame folder of another size for one more person.
    let other = dir.path().join("zoe/soft_affection");
    std::fs::create_dir_all(&other).unwrap();
    for t in 0..3 {
        std::fs::write(
            other.join(format!("frame_{t}.obj")),
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
        )
        .unwrap();
    }
    let e = read_dataset(dir.path()).unwrap_err().to_string();
    assert!(
        e.contains("frame_0.obj") && e.contains("has 3 vertices"),
        "{e}"
    );
}
