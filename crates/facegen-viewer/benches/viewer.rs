//! `cargo bench -p facegen-viewer`: the viewer's frame, compute and mix-change timings on the
//! demo model at 1280x720, offscreen, next to their baselines measured in the same run (the CPU
//! synthesis of a frame; the GPU contraction as the alternative mix change). The same numbers
//! as `facegen view MODEL --bench --size 1280x720`, without a model file.

use std::sync::Arc;

use facegen_core::{TrainConfig, train};
use facegen_demo::{DemoConfig, demo_dataset};
use facegen_viewer::{ViewOptions, bench};

fn main() {
    let dataset = demo_dataset(&DemoConfig::default());
    let model = Arc::new(train(&dataset, &TrainConfig::default()).expect("the demo data trains"));
    let options = ViewOptions::new(&model);
    match bench(model, options, [1280, 720], 300) {
        Ok(report) => println!("demo model:\n{report}"),
        Err(e) => eprintln!("SKIPPED: {e}"),
    }
}
