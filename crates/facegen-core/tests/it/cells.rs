//! Missing cells on the demo data: a grid with a hole trains, marks and fills the cell, which
//! exports like any other and survives the model file; older model files read as all observed;
//! leave-one-cell-out scores the fills.

use std::collections::HashMap;

use facegen_core::crossval::{CellsConfig, crossval_cells};
use facegen_core::export::{ExportOptions, write, write_topology_obj};
use facegen_core::read::read_sequence;
use facegen_core::{Dataset, Fill, Mix, Model, Synthesis, TrainConfig, train_with};
use facegen_demo::{DemoConfig, demo_dataset};

fn without_chen_smirk() -> Dataset {
    let mut data = demo_dataset(&DemoConfig::default());
    data.sequences
        .retain(|s| !(s.person == "chen" && s.expression == "devious_smirk"));
    data
}

/// Mean per-vertex distance between two frames.
fn distance(a: &[f32], b: &[f32]) -> f64 {
    let n = a.len() / 3;
    a.chunks_exact(3)
        .zip(b.chunks_exact(3))
        .map(|(p, q)| {
            f64::from((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
        })
        .sum::<f64>()
        / n as f64
}

#[test]
fn a_demo_grid_with_a_hole_trains_and_exports_the_filled_cell() {
    let data = without_chen_smirk();
    let (model, report) = train_with(&data, &TrainConfig::default(), &|_| {}).unwrap();
    let filled = report.filled.expect("one cell was filled");
    assert_eq!(
        filled.cells,
        [("chen".to_owned(), "devious_smirk".to_owned())]
    );
    assert_eq!(filled.motion.filled.len(), 1);
    assert_eq!(filled.head.filled, filled.motion.filled);
    assert_eq!(report.sequences.len(), 8);
    let (p, e) = (
        model.person_index("chen").unwrap(),
        model.expression_index("devious_smirk").unwrap(),
    );
    let x = model.expressions().len();
    for c in 0..model.persons().len() * x {
        assert_eq!(model.observed(c / x, c % x), c != p * x + e, "cell {c}");
    }
    assert_eq!(model.info().observed.iter().filter(|&&o| !o).count(), 1);
    let back = Model::from_bytes(&model.to_bytes().unwrap()).unwrap();
    assert_eq!(back, model, "the observed flags survive the model file");

    // Exported like any other cell, at its frame count: it starts at chen's neutral face (in
    // the world, as chen's takes do) and moves in between.
    let frames = model.frame_count(p, e);
    assert_eq!(frames, 40, "chen's takes are all 40 frames long");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("chen_smirk.npy");
    let request = Synthesis {
        from: Mix::cell(&model, p, e),
        to: None,
        frames,
        timing: None,
        head_motion: true,
    };
    let summary = write(&path, &model, &request, &ExportOptions::default()).unwrap();
    assert!(summary.to_string().contains("40"), "{summary}");
    let synthesized = model.synthesize(&request).unwrap();
    write_topology_obj(
        &dir.path().join("topology.obj"),
        model.topology(),
        synthesized.frame(0),
    )
    .unwrap();
    let (_, out) = read_sequence(&path).unwrap();
    assert_eq!(out, synthesized, "the export is the synthesis");
    let chen = data
        .sequences
        .iter()
        .find(|s| s.person == "chen" && s.expression == "soft_affection")
        .unwrap();
    let start = distance(out.frame(0), chen.frames.frame(0));
    let apex = distance(out.frame(frames / 2), out.frame(0));
    assert!(
        start < 0.05,
        "first frame {start} cm from chen's neutral face"
    );
    assert!(
        apex > 10.0 * start,
        "the filled cell hardly moves: {apex} cm at mid-take"
    );
}

#[test]
fn model_files_without_observed_flags_read_as_all_observed() {
    let model = facegen_demo::trained();
    let bytes = model.to_bytes().unwrap();
    let (_, header) = safetensors::SafeTensors::read_metadata(&bytes).unwrap();
    let mut meta: HashMap<String, String> = header.metadata().clone().unwrap();
    let mut info: serde_json::Value = serde_json::from_str(&meta["model"]).unwrap();
    assert!(info.as_object_mut().unwrap().remove("observed").is_some());
    meta.insert("model".into(), info.to_string());
    let st = safetensors::SafeTensors::deserialize(&bytes).unwrap();
    let older = safetensors::serialize(st.tensors(), Some(meta)).unwrap();
    let back = Model::from_bytes(&older).unwrap();
    assert_eq!(&back, model);
    assert!(back.info().observed.iter().all(|&o| o));
}

#[test]
fn leave_one_cell_out_on_the_demo_scores_every_cell() {
    let data = demo_dataset(&DemoConfig::default());
    let lines = std::sync::Mutex::new(Vec::new());
    let r = crossval_cells(&data, &CellsConfig::default(), &|l| {
        lines.lock().unwrap().push(l.to_owned());
    })
    .unwrap();
    assert_eq!(r.cells.len(), 9);
    assert!(r.kept.is_empty());
    assert!(
        lines
            .lock()
            .unwrap()
            .iter()
            .any(|l| l.contains("holding out chen/devious_smirk"))
    );
    let (fills, mean, floor) = r.average();
    let of = |m: Fill| fills.iter().find(|f| f.0 == m).unwrap().1;
    for c in &r.cells {
        for (m, e) in &c.fills {
            assert!(e.is_finite() && *e > c.floor, "{m} on {c:?}");
        }
    }
    assert!(
        of(Fill::LowRank) < mean,
        "low-rank {} vs mean {mean}",
        of(Fill::LowRank)
    );
    assert!(floor < 0.1 * mean);
    // The expression-mean fill and the mean baseline are both the other persons' mean (of
    // GRBF coefficients, of phase-aligned frames): nearly the same.
    let by_mean = of(Fill::ExpressionMean);
    assert!(
        (by_mean - mean).abs() < 0.05 * mean,
        "expression mean {by_mean} vs mean baseline {mean}"
    );
    assert_eq!(r.wins(Fill::LowRank), 9, "{r:#?}");
}
