//! How much tracking noise moves the embedding's phase (Eq. 3), with and without facegen's
//! noise handling (both after head-motion removal). Compares the phases of each sequence of a noisy dataset with those of the
//! same sequences baked without noise.
//!
//! `cargo run --release -p facegen-core --example phase_noise -- NOISY_DIR CLEAN_DIR`
//! (`scripts/ict_accuracy.sh` bakes both into `target/bench-data/ict_npy`, `ict_clean_npy`).

use std::path::Path;

use facegen_core::align::{Rigid, robust_fit};
use facegen_core::embed::raw_phases;
use facegen_core::read::read_dataset;
use facegen_core::{TrainConfig, train};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let [_, noisy, clean] = args.as_slice() else {
        eprintln!("usage: phase_noise NOISY_DIR CLEAN_DIR");
        std::process::exit(2);
    };
    let noisy = read_dataset(Path::new(noisy)).unwrap_or_else(|e| panic!("{e}"));
    let clean = read_dataset(Path::new(clean)).unwrap_or_else(|e| panic!("{e}"));
    let config = TrainConfig::default();
    let noisy_model = train(&noisy, &config).unwrap_or_else(|e| panic!("{e}"));
    let clean_model = train(&clean, &config).unwrap_or_else(|e| panic!("{e}"));
    println!("| sequence | raw Eq. 3 phase, max deviation | facegen phase, max deviation |");
    println!("|---|---|---|");
    let (mut worst_raw, mut worst_robust) = (0.0_f64, 0.0_f64);
    for s in &noisy.sequences {
        let c = clean
            .sequence(&s.person, &s.expression)
            .expect("same sequences in both folders");
        let deviation = |a: &[f64], b: &[f64]| {
            a.iter()
                .zip(b)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max)
        };
        let raw = deviation(&raw_aligned(&s.frames), &raw_aligned(&c.frames));
        let p = noisy_model.person_index(&s.person).unwrap();
        let e = noisy_model.expression_index(&s.expression).unwrap();
        let a: Vec<f64> = noisy_model
            .timing(p, e)
            .samples
            .iter()
            .map(|&u| f64::from(u))
            .collect();
        let b: Vec<f64> = clean_model
            .timing(p, e)
            .samples
            .iter()
            .map(|&u| f64::from(u))
            .collect();
        let robust = deviation(&a, &b);
        worst_raw = worst_raw.max(raw);
        worst_robust = worst_robust.max(robust);
        println!(
            "| {} / {} | {raw:.3} | {robust:.3} |",
            s.person, s.expression
        );
    }
    println!("\nworst: raw {worst_raw:.3}, facegen {worst_robust:.3}");
}

/// Eq. 3 as written on frames with head motion removed (each frame robustly aligned onto the
/// first), without any noise handling.
fn raw_aligned(frames: &facegen_core::Frames) -> Vec<f64> {
    let reference = frames.frame(0);
    let mut aligned = vec![0.0_f32; frames.positions.len()];
    let n = reference.len();
    let mut pose = Rigid::identity();
    for t in 0..frames.count {
        pose = robust_fit(frames.frame(t), reference, 1, 6, &pose);
        pose.apply_into(frames.frame(t), &mut aligned[t * n..(t + 1) * n]);
    }
    raw_phases(&aligned, frames.count, n)
}
