//! Training warns about what trains but teaches nothing (issue 12, item 8): a sequence without
//! motion, named by person and expression in the training report.

use facegen_core::train_with;
use facegen_core::{Dataset, TrainConfig};
use facegen_demo::{DemoConfig, demo_dataset};

/// The demo data with bruno's devious smirk replaced by its first frame held still, moved
/// rigidly from frame to frame (a head that turns while the face does not move).
fn with_a_still_sequence() -> Dataset {
    let mut data = demo_dataset(&DemoConfig::default());
    let s = data
        .sequences
        .iter_mut()
        .find(|s| s.person == "bruno" && s.expression == "devious_smirk")
        .unwrap();
    let first = s.frames.frame(0).to_vec();
    let n = first.len();
    let count = s.frames.count;
    for t in 0..count {
        let angle = 0.2 * t as f32 / count as f32;
        let (sin, cos) = angle.sin_cos();
        let out = &mut s.frames.positions[t * n..(t + 1) * n];
        for (o, p) in out.chunks_exact_mut(3).zip(first.chunks_exact(3)) {
            o[0] = cos * p[0] + sin * p[2] + 0.3 * t as f32 / count as f32;
            o[1] = p[1];
            o[2] = -sin * p[0] + cos * p[2];
        }
    }
    data
}

#[test]
fn a_sequence_without_motion_trains_with_a_warning_naming_it() {
    let (_, report) =
        train_with(&with_a_still_sequence(), &TrainConfig::default(), &|_| {}).unwrap();
    assert_eq!(report.warnings.len(), 1, "{:?}", report.warnings);
    let w = &report.warnings[0];
    assert!(
        w.contains("bruno/devious_smirk") && w.contains("no motion"),
        "{w}"
    );
}

#[test]
fn the_demo_data_trains_without_warnings() {
    let data = demo_dataset(&DemoConfig::default());
    let (_, report) = train_with(&data, &TrainConfig::default(), &|_| {}).unwrap();
    assert!(report.warnings.is_empty(), "{:?}", report.warnings);
}
