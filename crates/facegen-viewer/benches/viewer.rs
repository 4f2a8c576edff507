//! `cargo bench -p facegen-viewer`: the viewer's frame, compute and mix-change timings on the
//! demo model at 1280x720, offscreen, next to their baselines measured in the same run (the CPU
//! synthesis of a frame; the GPU contraction of the motion basis as the alternative mix change,
//! [`contract`]). The same numbers as `facegen view MODEL --bench --size 1280x720`, plus that
//! alternative, without a model file.

#[allow(
    dead_code,
    reason = "the test reads the contraction back; the benchmark only times it"
)]
mod contract;

use std::sync::Arc;
use std::time::{Duration, Instant};

use contract::GpuContraction;
use facegen_core::{Model, TrainConfig, train};
use facegen_demo::{DemoConfig, demo_dataset};
use facegen_viewer::gpu::context::GpuContext;
use facegen_viewer::headless::{MIX_CHANGES, Timing, bench_mixes};
use facegen_viewer::{ViewOptions, bench};

fn main() {
    let dataset = demo_dataset(&DemoConfig::default());
    let model = Arc::new(train(&dataset, &TrainConfig::default()).expect("the demo data trains"));
    let options = ViewOptions::new(&model);
    let report = match bench(Arc::clone(&model), options, [1280, 720], 300) {
        Ok(report) => report,
        Err(e) => {
            eprintln!("SKIPPED: {e}");
            return;
        }
    };
    println!("demo model:\n{report}");
    match contraction(&model) {
        Ok(t) => println!(
            "mix change, GPU contraction of the resident {:.1} MB basis (alternative): mean {:.3} ms, p95 {:.3} ms ({} runs)",
            4.0 * model.motion_decomposition().basis.len() as f64 / 1e6,
            t.mean_ms,
            t.p95_ms,
            t.count
        ),
        Err(e) => eprintln!("GPU contraction SKIPPED: {e}"),
    }
}

/// The alternative mix change, on the mixes and count the report's mix changes use.
fn contraction(model: &Model) -> facegen_viewer::Result<Timing> {
    let ctx = GpuContext::headless()?;
    let (device, queue) = (&ctx.device, &ctx.queue);
    let contraction = GpuContraction::new(device, model)?;
    let mixes = bench_mixes(model);
    let mut times: Vec<Duration> = Vec::with_capacity(MIX_CHANGES);
    // Index 0 is a warm-up (first use of buffers and pipeline), not timed.
    for i in 0..=MIX_CHANGES {
        let start = Instant::now();
        contraction.run(device, queue, model, &mixes[i % 2])?;
        if i > 0 {
            times.push(start.elapsed());
        }
    }
    Ok(Timing::of(&times))
}
