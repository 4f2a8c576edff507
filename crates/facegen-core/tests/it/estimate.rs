//! Eq. 17 on the demo data: training sequences are classified and attributed to their person,
//! and a person added from one sequence carries the estimated style.

use facegen_core::estimate::{Estimator, StyleEstimate, add_person, observe};
use facegen_core::{Dataset, Mix, Model, Sequence, TrainConfig, train};
use facegen_demo::{DemoConfig, demo_dataset};

fn demo_subset(keep: &[&str]) -> Dataset {
    let mut d = demo_dataset(&DemoConfig::default());
    d.sequences.retain(|s| keep.contains(&s.person.as_str()));
    d
}

#[test]
fn training_sequences_are_classified_and_attributed_to_their_person() {
    let data = demo_dataset(&DemoConfig::default());
    let model = facegen_demo::trained();
    let estimator = Estimator::new(model).unwrap();
    for (p, person) in model.persons().iter().enumerate() {
        let row: Vec<&Sequence> = data
            .sequences
            .iter()
            .filter(|s| &s.person == person)
            .collect();
        let observed = observe(model, &row).unwrap();
        for (s, o) in row.iter().zip(&observed.sequences) {
            let a = estimator.analyze(o);
            assert_eq!(
                model.expressions()[a.expression],
                s.expression,
                "{person}/{}",
                s.expression
            );
            assert!(
                a.style_weights[p] > 0.95,
                "{person}/{}: style weights {:?}",
                s.expression,
                a.style_weights
            );
            let sum: f64 = a.style_weights.iter().sum::<f64>();
            assert!((sum - 1.0).abs() < 1e-9 && a.style_weights.iter().all(|&w| w >= 0.0));
            assert!((a.expression_weights.iter().sum::<f64>() - 1.0).abs() < 1e-9);
            // The right type fits far better than the others.
            for (j, r) in a.residuals.iter().enumerate() {
                if j != a.expression {
                    assert!(
                        *r > 3.0 * a.residuals[a.expression],
                        "{person}/{}: residuals {:?}",
                        s.expression,
                        a.residuals
                    );
                }
            }
        }
    }
}

#[test]
fn added_person_carries_the_estimated_style_and_survives_the_model_file() {
    let data = demo_dataset(&DemoConfig::default());
    let model = train(&demo_subset(&["alice", "bruno"]), &TrainConfig::default()).unwrap();
    let coy = data.sequence("chen", "coy_flirtation").unwrap();
    let (added_model, added) =
        add_person(&model, "chen", &[coy], &[None], StyleEstimate::Convex).unwrap();
    let j = model.expression_index("coy_flirtation").unwrap();
    let k = model.expression_index("devious_smirk").unwrap();
    assert_eq!(added.expressions, vec![j]);
    assert_eq!(added.classified, vec![true]);
    assert_eq!(added_model.persons(), ["alice", "bruno", "chen"]);

    // Its style is Eq. 17's estimate: its cell of an unseen type is the prediction from it.
    let estimator = Estimator::new(&model).unwrap();
    let observed = observe(&model, &[coy]).unwrap();
    let analysis = estimator.analyze(&observed.sequences[0]);
    let alpha = &analysis.candidate_styles[j];
    for (a, b) in alpha.iter().zip(&added.style.weights) {
        assert!(
            (a - b).abs() < 1e-9,
            "{alpha:?} vs {:?}",
            added.style.weights
        );
    }
    let predicted = estimator.predict(alpha, k);
    let cell = added_model.motion_decomposition().cell(2, k);
    let scale = predicted.iter().fold(0.0_f32, |m, v| m.max(v.abs()));
    let diff = predicted
        .iter()
        .zip(&cell)
        .fold(0.0_f32, |m, (a, b)| m.max((a - b).abs()));
    assert!(
        diff < 1e-5 * scale,
        "new cell differs from the prediction by {diff} (scale {scale})"
    );

    // Neutral geometry, timing and frame count of the performed type are the person's own;
    // the training persons are unchanged.
    let face = added_model.face(&Mix::cell(&added_model, 2, k));
    let neutral_err = face
        .neutral
        .iter()
        .zip(&observed.neutral)
        .fold(0.0_f32, |m, (a, b)| m.max((a - b).abs()));
    assert!(neutral_err < 1e-4, "neutral differs by {neutral_err} cm");
    assert_eq!(added_model.timing(2, j), &observed.sequences[0].timing());
    assert_eq!(added_model.frame_count(2, j), coy.frames.count);
    for p in 0..2 {
        let before = model.face(&Mix::cell(&model, p, k));
        let after = added_model.face(&Mix::cell(&added_model, p, k));
        let d = before
            .motion
            .iter()
            .zip(&after.motion)
            .fold(0.0_f32, |m, (a, b)| m.max((a - b).abs()));
        let n = before
            .neutral
            .iter()
            .zip(&after.neutral)
            .fold(0.0_f32, |m, (a, b)| m.max((a - b).abs()));
        assert!(
            d < 1e-6 && n < 1e-4,
            "person {p} changed: motion {d}, neutral {n}"
        );
    }
    assert!(added.fit[0].mean > 0.0 && added.fit[0].mean.is_finite());

    let reread = Model::from_bytes(&added_model.to_bytes().unwrap()).unwrap();
    assert_eq!(reread, added_model);
}

#[test]
fn unusable_inputs_are_clear_errors() {
    let data = demo_dataset(&DemoConfig::default());
    let one = train(&demo_subset(&["alice"]), &TrainConfig::default()).unwrap();
    let coy = data.sequence("chen", "coy_flirtation").unwrap();
    let err = add_person(&one, "chen", &[coy], &[None], StyleEstimate::default())
        .unwrap_err()
        .to_string();
    assert!(err.contains("one person") && err.contains("alice"), "{err}");
    assert!(Estimator::new(&one).is_err());

    let two = train(&demo_subset(&["alice", "bruno"]), &TrainConfig::default()).unwrap();
    let err = add_person(&two, "bruno", &[coy], &[None], StyleEstimate::default())
        .unwrap_err()
        .to_string();
    assert!(err.contains("already") && err.contains("bruno"), "{err}");

    let mut short = coy.clone();
    short.source = "elsewhere/smile.npy".into();
    short.frames.vertex_count = 100;
    short.frames.positions = vec![0.0; short.frames.count * 300];
    let err = add_person(&two, "chen", &[&short], &[None], StyleEstimate::default())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("elsewhere/smile.npy")
            && err.contains("100")
            && err.contains(&two.vertex_count().to_string()),
        "{err}"
    );

    let smirk = data.sequence("chen", "devious_smirk").unwrap();
    let err = add_person(
        &two,
        "chen",
        &[coy, smirk],
        &[Some(0), Some(0)],
        StyleEstimate::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("at most once"), "{err}");
}

/// Item 3 of style transfer: after add-person, a type the person performed is their take, as
/// accurately as a training cell reproduces its take (world coordinates, head motion included),
/// whatever the style estimate; the prediction of the other types comes from the estimate.
#[test]
fn added_persons_performed_types_reproduce_their_takes_like_training_cells() {
    let data = demo_dataset(&DemoConfig::default());
    // Full rank for both: a take is reproduced as a training cell is only where neither model
    // truncates (at 99.9 % energy the two-person model and the three-person one drop different
    // components, and the comparison would measure that instead).
    let full = TrainConfig::default().with_energy(1.0);
    let two = train(&demo_subset(&["alice", "bruno"]), &full).unwrap();
    let all = &train(&data, &full).unwrap();
    let coy = data.sequence("chen", "coy_flirtation").unwrap();
    let smirk = data.sequence("chen", "devious_smirk").unwrap();
    let c = all.person_index("chen").unwrap();
    for (method, _) in StyleEstimate::ALL {
        let (added_model, added) =
            add_person(&two, "chen", &[coy, smirk], &[None, None], method).unwrap();
        for (i, &j) in added.expressions.iter().enumerate() {
            let trained = all.fit_error(c, all.expression_index(&two.expressions()[j]).unwrap());
            let fit = added.fit[i];
            println!(
                "{method:?} {}: add-person {fit:?}, training cell {trained:?}",
                two.expressions()[j]
            );
            assert!(
                fit.mean <= 1.01 * trained.mean + 1e-5 && fit.max <= 1.05 * trained.max + 1e-4,
                "{method:?}: chen's {} reproduced to {fit:?}, a training cell to {trained:?}",
                two.expressions()[j]
            );
        }
        // The convex weights are reported whatever synthesizes.
        let sum: f64 = added.style.convex.iter().sum();
        assert!((sum - 1.0).abs() < 1e-9 && added.style.convex.iter().all(|&w| w >= 0.0));
        assert!(added_model.observed(2, added.expressions[0]));
        let unseen = (0..two.expressions().len())
            .find(|j| !added.expressions.contains(j))
            .unwrap();
        assert!(!added_model.observed(2, unseen));
    }
}

/// A take's neutral face is its first frame, tracking noise and all; that noise is then in all of
/// the take's motion. The habit estimate measures it, and add-person moves it into the person's
/// neutral face, which comes out nearer the noise-free one than the first frame is.
#[test]
fn add_person_takes_the_first_frame_s_noise_out_of_the_neutral_face() {
    let two = &train(&demo_subset(&["alice", "bruno"]), &TrainConfig::default()).unwrap();
    let data = demo_dataset(&DemoConfig::default());
    let clean = data.sequence("chen", "coy_flirtation").unwrap();
    let mut noisy = clean.clone();
    // A smooth, non-rigid field on the first frame only, 0.02 data units RMS per coordinate.
    let n = 3 * noisy.frames.vertex_count;
    let first = &mut noisy.frames.positions[..n];
    let mut sum2 = 0.0_f64;
    for (i, v) in first.chunks_exact_mut(3).enumerate() {
        let a = i as f32 * 0.37;
        let d = [
            0.02 * a.sin(),
            0.02 * (1.3 * a).cos(),
            0.02 * (0.7 * a).sin(),
        ];
        for (x, e) in v.iter_mut().zip(d) {
            *x += e;
            sum2 += f64::from(e * e);
        }
    }
    let field = (sum2 / n as f64 * 3.0).sqrt();
    let neutral = |take: &Sequence, method| {
        let (model, _) = add_person(two, "chen", &[take], &[None], method).unwrap();
        model.geometry_decomposition().cell(2, 0)
    };
    let truth = neutral(clean, StyleEstimate::Habit);
    let distance = |face: &[f32]| -> f64 {
        let d2: f64 = face
            .iter()
            .zip(&truth)
            .map(|(a, b)| f64::from(a - b).powi(2))
            .sum();
        (d2 / (face.len() / 3) as f64).sqrt()
    };
    let habit = distance(&neutral(&noisy, StyleEstimate::Habit));
    let convex = distance(&neutral(&noisy, StyleEstimate::Convex));
    println!(
        "field {field:.5}: neutral face off by {habit:.5} with habit, {convex:.5} with convex"
    );
    assert!(
        convex > 0.7 * field,
        "the first frame's noise did not reach the neutral face"
    );
    assert!(
        habit < 0.3 * convex,
        "habit left {habit} of the first frame's {convex}"
    );
}
