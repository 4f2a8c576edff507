//! Properties of the rig and of the dataset it bakes: a closed, outward-wound head of the stated
//! size, sequences that start and end at the neutral face, distinct persons and smile types,
//! exact ground truth, bit-identical output on every platform.

use std::path::PathBuf;

use facegen_core::{Dataset, Sequence};

use crate::det::{add, dot, scale, sub};
use crate::head::{
    EYE_RINGS, EYE_ROWS_FIRST, EYE_SEGMENTS, FACE_ROWS_Y, LOWER_LIP_ROW_Y, REF_CHIN_Y, Rig, Y_EYE,
    Y_MOUTH, topology,
};
use crate::performances::PERSONS;
use crate::{
    DEMO_EXPRESSIONS, DEMO_PERSONS, DemoConfig, DemoTruth, demo_dataset, demo_ground_truth,
};

fn at(positions: &[f32], i: usize) -> [f64; 3] {
    [0, 1, 2].map(|k| f64::from(positions[3 * i + k]))
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    dot(sub(a, b), sub(a, b)).sqrt()
}

/// Frame `t` of `sequence` with the head motion removed by the ground truth.
fn local_frame(sequence: &Sequence, truth: &DemoTruth, t: usize) -> Vec<f32> {
    sequence
        .frames
        .frame(t)
        .chunks_exact(3)
        .flat_map(|p| truth.local_from_world(t, [p[0], p[1], p[2]]))
        .collect()
}

/// The local frame farthest (mean vertex distance) from the neutral, minus the neutral.
fn apex_displacement(sequence: &Sequence, truth: &DemoTruth) -> Vec<[f64; 3]> {
    let v = sequence.frames.vertex_count;
    let mean = |f: &[f32]| {
        (0..v)
            .map(|i| dist(at(f, i), at(&truth.neutral, i)))
            .sum::<f64>()
    };
    let apex = (0..sequence.frames.count)
        .map(|t| local_frame(sequence, truth, t))
        .max_by(|a, b| mean(a).total_cmp(&mean(b)))
        .unwrap();
    (0..v)
        .map(|i| sub(at(&apex, i), at(&truth.neutral, i)))
        .collect()
}

fn rms(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    let sum: f64 = a
        .iter()
        .zip(b)
        .map(|(p, q)| dot(sub(*p, *q), sub(*p, *q)))
        .sum();
    (sum / a.len() as f64).sqrt()
}

#[test]
fn mesh_is_closed_consistently_wound_and_sized() {
    let topo = topology();
    let v = topo.vertex_count;
    assert_eq!(v, 2278);
    assert!((2000..=2600).contains(&v));
    assert_eq!(topo.faces.len(), 2352);
    let mut used = vec![false; v];
    let mut edges = std::collections::BTreeSet::new();
    for face in &topo.faces {
        assert!(face.len() == 3 || face.len() == 4, "face {face:?}");
        for (k, &i) in face.iter().enumerate() {
            assert!((i as usize) < v, "face {face:?} indexes past {v} vertices");
            assert!(!face[..k].contains(&i), "face {face:?} repeats a vertex");
            used[i as usize] = true;
            let j = face[(k + 1) % face.len()];
            assert!(edges.insert((i, j)), "directed edge {i}->{j} used twice");
        }
    }
    assert!(used.iter().all(|&u| u), "unused vertex");
    // Closed and consistently oriented: every directed edge has its reverse.
    for &(i, j) in &edges {
        assert!(edges.contains(&(j, i)), "edge {i}->{j} has no twin");
    }
    let data = demo_dataset(&DemoConfig::default());
    assert_eq!(data.topology, topo);
    assert!(data.sequences.iter().all(|s| s.frames.vertex_count == v));
}

#[test]
fn faces_wind_outward() {
    let truth = demo_ground_truth(&DemoConfig::default());
    let topo = topology();
    for t in truth.iter().step_by(3) {
        let p = |i: u32| at(&t.neutral, i as usize);
        let (mut volume, mut outward, mut total) = (0.0, 0, 0);
        let eye_start = topo.vertex_count - 2 * (2 + EYE_RINGS.len() * EYE_SEGMENTS);
        let eye_centers = Rig::new(PERSONS[0].shape).eye_centers;
        for [a, b, c] in topo.triangles() {
            let (pa, pb, pc) = (p(a), p(b), p(c));
            let n = {
                let (u, w) = (sub(pb, pa), sub(pc, pa));
                [
                    u[1] * w[2] - u[2] * w[1],
                    u[2] * w[0] - u[0] * w[2],
                    u[0] * w[1] - u[1] * w[0],
                ]
            };
            volume += dot(pa, n) / 6.0;
            let centroid = scale(add(add(pa, pb), pc), 1.0 / 3.0);
            // Reference inside: the eyeball centre, or a point on the head's axis.
            let inside = if a as usize >= eye_start {
                let e = usize::from(centroid[0] < 0.0);
                [
                    eye_centers[e][0].signum() * centroid[0].abs().min(4.0),
                    Y_EYE,
                    eye_centers[e][2],
                ]
            } else {
                [0.0, centroid[1].clamp(-12.0, 2.0), -1.0]
            };
            if dot(n, sub(centroid, inside)) > 0.0 {
                outward += 1;
            }
            total += 1;
        }
        // A closed head of about 20 x 15 x 19 cm: 2,500 to 5,000 cm^3, positive when outward.
        assert!(
            (2500.0..5000.0).contains(&volume),
            "{}: volume {volume}",
            t.person
        );
        let share = f64::from(outward) / f64::from(total);
        assert!(
            share > 0.95,
            "{}: only {share} of triangles face outward",
            t.person
        );
    }
}

#[test]
fn head_is_about_20_cm_tall_and_looks_along_z() {
    for t in demo_ground_truth(&DemoConfig::default()).iter().step_by(3) {
        let v = t.neutral.len() / 3;
        let points: Vec<[f64; 3]> = (0..v).map(|i| at(&t.neutral, i)).collect();
        let crown = points.iter().map(|p| p[1]).fold(f64::MIN, f64::max);
        let chin = points
            .iter()
            .filter(|p| p[2] > 5.0)
            .map(|p| p[1])
            .fold(f64::MAX, f64::min);
        let tall = crown - chin;
        assert!((19.0..22.5).contains(&tall), "{}: {tall} cm tall", t.person);
        let nose = points.iter().max_by(|a, b| a[2].total_cmp(&b[2])).unwrap();
        assert!(
            nose[0].abs() < 1e-9 && (-3.0..-1.0).contains(&nose[1]),
            "nose tip {nose:?}"
        );
        assert!(
            nose[2] > 10.0,
            "nose tip {nose:?} should stand out along +z"
        );
        let back = points.iter().map(|p| p[2]).fold(f64::MAX, f64::min);
        assert!(
            (-11.0..-9.0).contains(&back),
            "back of the head at z = {back}"
        );
    }
}

#[test]
fn sequences_start_and_end_at_the_neutral_face() {
    let data = demo_dataset(&DemoConfig::default());
    let truth = demo_ground_truth(&DemoConfig::default());
    for (s, t) in data.sequences.iter().zip(&truth) {
        let last = s.frames.count - 1;
        for frame in [0, last] {
            let err = s
                .frames
                .frame(frame)
                .iter()
                .zip(&t.neutral)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0_f32, f32::max);
            // Asked: within 1e-6 cm; in fact exact (identity pose, zero weights).
            assert!(
                err <= 0.0,
                "{}: frame {frame} is {err} cm off the neutral",
                s.source.display()
            );
            let pose = t.poses[frame];
            assert_eq!(
                pose.rotation_xyzw.map(f32::to_bits),
                [0.0, 0.0, 0.0, 1.0_f32].map(f32::to_bits)
            );
            assert!(
                pose.translation_cm.iter().all(|c| c.abs() <= 0.0),
                "{pose:?}"
            );
        }
        // And the expression does happen in between.
        let mid = s.frames.frame(s.frames.count / 2);
        let moved = (0..t.neutral.len() / 3)
            .map(|i| dist(at(mid, i), at(&t.neutral, i)))
            .fold(0.0, f64::max);
        assert!(moved > 1.0, "{}: moves only {moved} cm", s.source.display());
    }
}

#[test]
fn persons_have_different_neutral_faces() {
    let truth = demo_ground_truth(&DemoConfig::default());
    let neutral = |p: usize| -> Vec<[f64; 3]> {
        let n = &truth[3 * p].neutral;
        (0..n.len() / 3).map(|i| at(n, i)).collect()
    };
    for (a, b) in [(0, 1), (0, 2), (1, 2)] {
        let (na, nb) = (neutral(a), neutral(b));
        let max = na
            .iter()
            .zip(&nb)
            .map(|(p, q)| dist(*p, *q))
            .fold(0.0, f64::max);
        let rms = rms(&na, &nb);
        // Stated: shape modes move vertices by more than 0.2 cm on average (rms), 0.5 cm somewhere.
        assert!(
            rms > 0.2 && max > 0.5,
            "{a} vs {b}: rms {rms} cm, max {max} cm"
        );
    }
    // All sequences of one person share that person's neutral.
    for t in &truth {
        assert_eq!(
            t.neutral,
            truth[3 * DEMO_PERSONS.iter().position(|&p| p == t.person).unwrap()].neutral
        );
    }
}

#[test]
fn smile_types_have_different_apex_shapes() {
    let data = demo_dataset(&DemoConfig::default());
    let truth = demo_ground_truth(&DemoConfig::default());
    let neutral = &truth[0].neutral;
    let v = neutral.len() / 3;
    // The mesh is mirror-symmetric (x -> -x) for every person: find each vertex's mirror.
    let points: Vec<[f64; 3]> = (0..v).map(|i| at(neutral, i)).collect();
    let mirror: Vec<usize> = points
        .iter()
        .map(|p| {
            let m = [-p[0], p[1], p[2]];
            (0..v)
                .min_by(|&a, &b| dist(points[a], m).total_cmp(&dist(points[b], m)))
                .unwrap()
        })
        .collect();
    assert!((0..v).all(|i| dist(
        points[mirror[i]],
        [-points[i][0], points[i][1], points[i][2]]
    ) < 1e-5));
    // Antisymmetric share of a displacement field: 0 symmetric, 1 one-sided or worse.
    let asymmetry = |d: &[[f64; 3]]| {
        let anti: Vec<[f64; 3]> = (0..v)
            .map(|i| {
                let m = d[mirror[i]];
                scale(sub(d[i], [-m[0], m[1], m[2]]), 0.5)
            })
            .collect();
        rms(&anti, &vec![[0.0; 3]; v]) / rms(d, &vec![[0.0; 3]; v])
    };
    for p in 0..3 {
        let apex: Vec<Vec<[f64; 3]>> = (0..3)
            .map(|e| apex_displacement(&data.sequences[3 * p + e], &truth[3 * p + e]))
            .collect();
        let zero = vec![[0.0; 3]; v];
        for (a, b) in [(0, 1), (0, 2), (1, 2)] {
            let diff = rms(&apex[a], &apex[b]);
            let size = rms(&apex[a], &zero).min(rms(&apex[b], &zero));
            assert!(
                diff > 0.35 * size && diff > 0.05,
                "person {p}: apex {a} vs {b} differ by rms {diff} cm (size {size})"
            );
        }
        let (soft, smirk) = (asymmetry(&apex[0]), asymmetry(&apex[2]));
        assert!(
            soft < 0.15 && smirk > 0.25,
            "person {p}: asymmetry soft {soft}, smirk {smirk}"
        );
    }
}

#[test]
fn ground_truth_pose_explains_the_head_motion() {
    let data = demo_dataset(&DemoConfig::default());
    let truth = demo_ground_truth(&DemoConfig::default());
    for (s, t) in data.sequences.iter().zip(&truth) {
        // The back of the head and neck is never moved by an expression channel.
        let back: Vec<usize> = (0..s.frames.vertex_count)
            .filter(|&i| at(&t.neutral, i)[2] < -5.0)
            .collect();
        assert!(back.len() > 200, "{} vertices behind z = -5 cm", back.len());
        let mut world_motion: f64 = 0.0;
        for frame in 0..s.frames.count {
            let local = local_frame(s, t, frame);
            for &i in &back {
                let err = dist(at(&local, i), at(&t.neutral, i));
                assert!(
                    err < 1e-4,
                    "{} frame {frame} vertex {i}: {err} cm",
                    s.source.display()
                );
                world_motion =
                    world_motion.max(dist(at(s.frames.frame(frame), i), at(&t.neutral, i)));
            }
        }
        assert!(
            world_motion > 0.5,
            "{}: head moves only {world_motion} cm",
            s.source.display()
        );
    }
}

fn fnv1a(data: &Dataset) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325_u64;
    let mut eat = |bytes: [u8; 4]| {
        for b in bytes {
            h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
        }
    };
    for f in &data.topology.faces {
        for i in f {
            eat(i.to_le_bytes());
        }
    }
    for s in &data.sequences {
        for p in &s.frames.positions {
            eat(p.to_bits().to_le_bytes());
        }
    }
    h
}

#[test]
fn dataset_is_deterministic() {
    let config = DemoConfig {
        noise_cm: 0.02,
        seed: 11,
    };
    let (a, b) = (demo_dataset(&config), demo_dataset(&config));
    assert_eq!(a.topology, b.topology);
    for (s, t) in a.sequences.iter().zip(&b.sequences) {
        assert!(
            s.frames
                .positions
                .iter()
                .zip(&t.frames.positions)
                .all(|(p, q)| p.to_bits() == q.to_bits())
        );
    }
    assert_eq!(
        demo_ground_truth(&config),
        demo_ground_truth(&DemoConfig::default())
    );
}

/// The same bits on every platform: this hash of the default dataset was computed on
/// `x86_64` Linux (rustc 1.95) when the rig was written; a change means the rig changed
/// (update it deliberately) or the platform computes differently (a bug).
#[test]
fn dataset_matches_reference_bits() {
    assert_eq!(fnv1a(&demo_dataset(&DemoConfig::default())), REFERENCE_HASH);
}
const REFERENCE_HASH: u64 = 16_711_622_671_527_932_687;

#[test]
fn noise_has_the_requested_standard_deviation() {
    let clean = demo_dataset(&DemoConfig::default());
    let config = DemoConfig {
        noise_cm: 0.05,
        seed: 3,
    };
    let noisy = demo_dataset(&config);
    let (mut n, mut sum, mut sum2) = (0.0, 0.0, 0.0);
    for (c, d) in clean.sequences.iter().zip(&noisy.sequences) {
        for (a, b) in c.frames.positions.iter().zip(&d.frames.positions) {
            let e = f64::from(*b) - f64::from(*a);
            n += 1.0;
            sum += e;
            sum2 += e * e;
        }
    }
    let mean = sum / n;
    let std = (sum2 / n - mean * mean).sqrt();
    assert!((std / 0.05 - 1.0).abs() < 0.1, "std {std} cm, asked 0.05");
    assert!(mean.abs() < 0.005, "mean {mean} cm");
    let other = demo_dataset(&DemoConfig { seed: 4, ..config });
    assert_ne!(
        other.sequences[0].frames.positions,
        noisy.sequences[0].frames.positions
    );
}

#[test]
fn labels_order_and_size() {
    let data = demo_dataset(&DemoConfig::default());
    assert_eq!(data.root, PathBuf::from("<demo>"));
    assert_eq!(data.persons(), DEMO_PERSONS);
    assert_eq!(data.expressions(), DEMO_EXPRESSIONS);
    let mut bytes = 0;
    for (k, s) in data.sequences.iter().enumerate() {
        let (person, expression) = (DEMO_PERSONS[k / 3], DEMO_EXPRESSIONS[k % 3]);
        assert_eq!(
            (s.person.as_str(), s.expression.as_str()),
            (person, expression)
        );
        assert_eq!(
            s.source,
            PathBuf::from(format!("<demo>/{person}/{expression}"))
        );
        assert_eq!(s.fps, Some(30.0));
        assert_eq!(s.frames.count, [32, 36, 40][k / 3]);
        assert_eq!(
            s.frames.positions.len(),
            s.frames.count * s.frames.vertex_count * 3
        );
        bytes += 128 + 4 * s.frames.positions.len();
    }
    // As float32 npy files (128-byte header each): stated in the module docs, at most 9 MB.
    assert_eq!(bytes, 8_858_016);
    assert!(bytes <= 9_000_000);
}

#[test]
#[allow(clippy::float_cmp, reason = "the rows are these exact table entries")]
fn eye_rows_are_the_rows_around_the_eye_centre() {
    assert_eq!(
        &FACE_ROWS_Y[EYE_ROWS_FIRST..EYE_ROWS_FIRST + 5],
        &[0.7, 1.15, 1.5, 1.85, 2.3]
    );
    assert_eq!(FACE_ROWS_Y[EYE_ROWS_FIRST + 2], Y_EYE);
    assert_eq!(FACE_ROWS_Y[8], Y_MOUTH);
    assert_eq!(FACE_ROWS_Y[0], REF_CHIN_Y);
    assert_eq!(FACE_ROWS_Y[6], LOWER_LIP_ROW_Y);
}
