//! The capture generator on the ICT-FaceKit rig in `../shared` (skipped loudly without it).

use std::path::PathBuf;

use facegen_core::Frames;

use super::{Capture, CaptureConfig, CaptureRig, EXPRESSION_TYPES};

fn ict() -> Option<PathBuf> {
    facegen_testing::needs(facegen_testing::shared()).map(|s| s.join("data/ict-face"))
}

fn small(seed: u64) -> CaptureConfig {
    CaptureConfig {
        persons: 2,
        expressions: 3,
        seconds: 0.5,
        seed,
        ..CaptureConfig::default()
    }
}

fn empty() -> Frames {
    Frames {
        count: 0,
        vertex_count: 0,
        positions: Vec::new(),
    }
}

fn rms(a: &[f32], b: &[f32]) -> f64 {
    let ss: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| f64::from(x - y) * f64::from(x - y))
        .sum();
    (ss / a.len() as f64).sqrt()
}

fn max_abs(a: &[f32], b: &[f32]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

#[test]
fn every_type_names_shapes_the_ict_rig_has_and_the_plan_is_seeded() {
    let Some(dir) = ict() else { return };
    let rig = CaptureRig::read(&dir).unwrap();
    let all = CaptureConfig {
        persons: 3,
        ..CaptureConfig::default()
    };
    let capture = Capture::new(rig.clone(), all).unwrap();
    assert_eq!(capture.takes().len(), 3 * EXPRESSION_TYPES.len());
    assert_eq!(
        capture.takes()[1].path,
        PathBuf::from("p000/e01_high_smile.npy")
    );
    // 2.4 s x pace (0.8-1.25) x jitter (0.95-1.05) at 30 fps.
    for take in capture.takes() {
        assert!((54..=76).contains(&take.frames), "{take:?}");
    }
    let again = Capture::new(rig.clone(), capture.config().clone()).unwrap();
    assert_eq!(again.takes(), capture.takes());
    let other = CaptureConfig {
        seed: 2,
        ..capture.config().clone()
    };
    assert_ne!(Capture::new(rig, other).unwrap().takes(), capture.takes());
}

#[test]
fn a_take_starts_at_the_persons_neutral_and_moves_at_its_apex() {
    let Some(dir) = ict() else { return };
    let rig = CaptureRig::read(&dir).unwrap();
    let ict_neutral = rig.rig.neutral.clone();
    let capture = Capture::new(rig, small(7)).unwrap();
    let mut frames = empty();
    for (i, take) in capture.takes().iter().enumerate() {
        capture.bake_take(i, &mut frames);
        assert_eq!(frames.count, take.frames);
        let place = capture.place_cm(take.person);
        let start: Vec<f32> = capture
            .person_neutral(take.person)
            .iter()
            .enumerate()
            .map(|(k, &x)| x + place[k % 3])
            .collect();
        let first = frames.frame(0);
        // White noise 0.008 cm per coordinate plus 0.006 cm RMS of smooth noise.
        let error = rms(first, &start);
        assert!(error < 0.015, "{take:?}: first frame {error} cm RMS off");
        assert!(max_abs(first, &start) < 0.1, "{take:?}");
        // The identity modes moved the neutral face well beyond the noise.
        assert!(rms(&start, &ict_neutral) > 0.2, "{take:?}");
        let apex = frames.frame(take.frames / 2);
        assert!(max_abs(apex, first) > 0.3, "{take:?}: no expression");
    }
}

#[test]
fn bakes_are_the_same_bytes_for_any_thread_count_and_differ_by_seed() {
    let Some(dir) = ict() else { return };
    let rig = CaptureRig::read(&dir).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let bake = |config: CaptureConfig, name: &str| {
        let out = tmp.path().join(name);
        let capture = Capture::new(rig.clone(), config).unwrap();
        let summary = capture.write(&out, &|_| {}).unwrap();
        assert_eq!(summary.takes, capture.takes().len());
        let files: Vec<Vec<u8>> = capture
            .takes()
            .iter()
            .map(|t| std::fs::read(out.join(&t.path)).unwrap())
            .collect();
        let bytes: usize = files.iter().map(Vec::len).sum();
        assert_eq!(summary.bytes, bytes as u64);
        files
    };
    let one = bake(
        CaptureConfig {
            threads: 1,
            ..small(3)
        },
        "one",
    );
    let three = bake(
        CaptureConfig {
            threads: 3,
            ..small(3)
        },
        "three",
    );
    assert!(one == three, "thread count changed the bytes");
    let other = bake(
        CaptureConfig {
            threads: 2,
            ..small(4)
        },
        "other",
    );
    assert!(one.iter().zip(&other).all(|(a, b)| a != b));
}

#[test]
fn bad_rigs_and_configs_are_errors_that_say_what_is_wrong() {
    let Some(dir) = ict() else { return };
    let tmp = tempfile::tempdir().unwrap();
    for f in ["neutral.obj", "expressions.npy", "expressions.txt"] {
        std::fs::copy(dir.join(f), tmp.path().join(f)).unwrap();
    }
    let err = CaptureRig::read(tmp.path()).unwrap_err().to_string();
    assert!(
        err.contains("identities.npy") && err.contains("not found"),
        "{err}"
    );

    let rig = CaptureRig::read(&dir).unwrap();
    let too_many = CaptureConfig {
        expressions: 29,
        ..CaptureConfig::default()
    };
    let err = Capture::new(rig.clone(), too_many).unwrap_err().to_string();
    assert!(err.contains("1 to 28") && err.contains("29"), "{err}");
    let no_time = CaptureConfig {
        seconds: 0.0,
        ..CaptureConfig::default()
    };
    assert!(Capture::new(rig.clone(), no_time).is_err());

    let full = tmp.path().join("full");
    std::fs::create_dir(&full).unwrap();
    std::fs::write(full.join("old.txt"), "x").unwrap();
    let capture = Capture::new(rig, small(1)).unwrap();
    let err = capture.write(&full, &|_| {}).unwrap_err().to_string();
    assert!(err.contains("not empty") && err.contains("full"), "{err}");
}
