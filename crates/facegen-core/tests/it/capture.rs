//! Takes as captures have them: the head drifts during a take and does not come back, and one
//! frame has a few vertices thrown off. The demo data with both added trains; every cell's
//! synthesis reproduces its take at the first and the last frame (which the paper's periodic
//! mapping cannot), and the glitch does not bend the model.

use facegen_core::{Dataset, Mix, Model, Synthesis, TrainConfig, mesh::vertex_errors, train_with};
use facegen_demo::{DemoConfig, demo_dataset};
use nalgebra::{Rotation3, Vector3};

/// The sequence, frame and vertices of the glitch, and how far they are thrown (cm).
const GLITCH_SEQUENCE: usize = 4;
const GLITCH_VERTICES: [usize; 5] = [101, 640, 1203, 1577, 2004];
const GLITCH_CM: f32 = 1.5;

/// The demo takes with a head that drifts by up to 4 degrees and 0.5 cm over each take (a
/// different direction per take), without and with the glitch.
fn drifting() -> (Dataset, Dataset) {
    let mut data = demo_dataset(&DemoConfig::default());
    let pivot = Vector3::new(0.0_f32, -12.0, -3.0);
    for (i, s) in data.sequences.iter_mut().enumerate() {
        let n = s.frames.count;
        let d = 3 * s.frames.vertex_count;
        let a = i as f32 * 0.7;
        let axis = Vector3::new(a.cos(), 1.0, a.sin()).normalize();
        let shift = Vector3::new(0.3 * a.sin(), 0.2, 0.4 * a.cos());
        for t in 0..n {
            let tau = t as f32 / (n - 1) as f32;
            let r = Rotation3::from_scaled_axis(axis * (4.0_f32.to_radians() * tau * tau));
            for p in s.frames.positions[t * d..(t + 1) * d].chunks_exact_mut(3) {
                let x = r * (Vector3::new(p[0], p[1], p[2]) - pivot) + pivot + shift * tau;
                p.copy_from_slice(x.as_slice());
            }
        }
    }
    let mut glitched = data.clone();
    let s = &mut glitched.sequences[GLITCH_SEQUENCE];
    let at = s.frames.count / 2 * 3 * s.frames.vertex_count;
    for (k, v) in GLITCH_VERTICES.iter().enumerate() {
        s.frames.positions[at + 3 * v + k % 3] += GLITCH_CM;
    }
    (data, glitched)
}

/// World-coordinate mean error of each frame of cell `(p, e)`'s synthesis against `data`.
fn frame_errors(model: &Model, data: &Dataset, p: usize, e: usize) -> Vec<f64> {
    let take = &data.sequences[p * model.expressions().len() + e];
    let frames = model
        .synthesize(&Synthesis {
            from: Mix::cell(model, p, e),
            to: None,
            frames: take.frames.count,
            timing: None,
            head_motion: true,
        })
        .unwrap();
    (0..frames.count)
        .map(|t| vertex_errors(frames.frame(t), take.frames.frame(t)).0)
        .collect()
}

#[test]
fn a_drifting_take_is_reproduced_at_its_ends_and_a_glitch_does_not_bend_it() {
    let (clean, glitched) = drifting();
    // Full rank: the drift terms are what this measures, not the 0.01 cm a 99.9 % energy
    // truncation costs at the ends.
    let full = TrainConfig::default().with_energy(1.0);
    let (model, report) = train_with(&glitched, &full, &|_| {}).unwrap();
    let periodic = facegen_core::train(&clean, &full.clone().with_drift(false)).unwrap();

    let mut lines = Vec::new();
    for p in 0..model.persons().len() {
        for e in 0..model.expressions().len() {
            let ours = frame_errors(&model, &clean, p, e);
            let paper = frame_errors(&periodic, &clean, p, e);
            let (first, last) = (ours[0], ours[ours.len() - 1]);
            let paper_last = paper[paper.len() - 1];
            lines.push(format!(
                "cell {p},{e}: first {first:.4} last {last:.4} cm; periodic mapping: first {:.4} last {paper_last:.4} cm",
                paper[0]
            ));
            assert!(
                first < 0.01 && last < 0.01,
                "cell {p},{e}: ends off by {first} / {last} cm"
            );
            // The head ends up to 0.5 cm and 4 degrees from where it began: the periodic
            // mapping cannot be near both ends.
            assert!(
                paper[0].max(paper_last) > 10.0 * first.max(last),
                "cell {p},{e}: periodic {} / {paper_last} vs {first} / {last}",
                paper[0]
            );
        }
    }
    println!("{}", lines.join("\n"));

    // The glitch was found and put back, and nothing else was touched.
    for (i, s) in report.sequences.iter().enumerate() {
        let want = if i == GLITCH_SEQUENCE {
            GLITCH_VERTICES.len()
        } else {
            0
        };
        assert_eq!(s.glitches, want, "{}/{}", s.person, s.expression);
    }
    // The model trained with the glitch synthesizes those vertices where the clean take has them.
    let e_count = model.expressions().len();
    let (p, e) = (GLITCH_SEQUENCE / e_count, GLITCH_SEQUENCE % e_count);
    let take = &clean.sequences[GLITCH_SEQUENCE];
    let t = take.frames.count / 2;
    let frames = model
        .synthesize(&Synthesis {
            from: Mix::cell(&model, p, e),
            to: None,
            frames: take.frames.count,
            timing: None,
            head_motion: true,
        })
        .unwrap();
    for &v in &GLITCH_VERTICES {
        let got = &frames.frame(t)[3 * v..3 * v + 3];
        let want = &take.frames.frame(t)[3 * v..3 * v + 3];
        let (off, _) = vertex_errors(got, want);
        assert!(
            off < 0.02 * f64::from(GLITCH_CM),
            "vertex {v}: {off} cm from the clean take (the glitch threw it {GLITCH_CM} cm)"
        );
    }
}
