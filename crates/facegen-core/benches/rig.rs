//! Benchmark of the rig fit (`facegen export --rig`) at ICT size: 11,248 vertices, 53 shapes.
//! Not a test: it prints frames per second, best of 3, for the fit from the face's coefficient
//! rows (what exports and the viewer use) beside the direct fit of explicit frames (`Dᵀm` from
//! 3V floats per frame) in the same run, and their ratio.
//!
//! Data: the ICT-FaceKit smiles in `target/bench-data/ict_npy` (`scripts/bench.sh` bakes them)
//! and the ICT rig in `../shared/data/ict-face`.

use std::path::Path;
use std::time::Instant;

use facegen_core::read::read_dataset;
use facegen_core::rig::{Rig, RigDriver, RigOptions};
use facegen_core::{Mix, TrainConfig, train};

fn best_of_3(mut run: impl FnMut()) -> f64 {
    (0..3)
        .map(|_| {
            let start = Instant::now();
            run();
            start.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let data = root.join("target/bench-data/ict_npy");
    let rig_dir = root.join("../shared/data/ict-face");
    if !data.exists() || !rig_dir.exists() {
        println!(
            "SKIPPED: needs {} (scripts/bench.sh bakes it) and {}",
            data.display(),
            rig_dir.display()
        );
        return;
    }
    let model = train(&read_dataset(&data).unwrap(), &TrainConfig::default()).unwrap();
    let rig = Rig::read(&rig_dir).unwrap();
    let shapes = rig.shape_count();
    println!(
        "rig: {shapes} shapes on {} vertices; model {} persons x {} types",
        rig.vertex_count(),
        model.persons().len(),
        model.expressions().len()
    );
    for smoothing in [0.0, 0.5] {
        let driver = RigDriver::new(
            rig.clone(),
            &model,
            RigOptions {
                smoothing,
                sparsity: 0.0,
            },
        )
        .unwrap();
        let face = model.face(&Mix::cell(&model, 0, 0));
        let prepare = best_of_3(|| {
            let _ = driver.prepare(&face);
        });
        let prepared = driver.prepare(&face);
        let frames = 20_000;
        let fast = best_of_3(|| {
            let _ = prepared.fit(frames, true);
        });
        // The direct fit: explicit frames, Dᵀm per frame.
        let direct_frames = 500;
        let v3 = face.frame_len();
        let mut motion = vec![0.0; direct_frames * v3];
        for (t, m) in motion.chunks_exact_mut(v3).enumerate() {
            face.positions_into(t as f64 / (direct_frames - 1) as f64, m);
            for (x, n) in m.iter_mut().zip(&face.neutral[..v3]) {
                *x -= n;
            }
        }
        let direct = best_of_3(|| {
            let _ = driver.fit_motion(&face.neutral, &motion, direct_frames);
        });
        let (fast_rate, direct_rate) = (frames as f64 / fast, direct_frames as f64 / direct);
        println!(
            "smoothing {smoothing}: set-up {:.1} ms per face; fit from the face {fast_rate:.0} frames/s \
             ({frames} frames, head poses included); direct fit of explicit frames {direct_rate:.0} frames/s \
             ({direct_frames} frames); ratio {:.1}x",
            prepare * 1e3,
            fast_rate / direct_rate
        );
    }
}
