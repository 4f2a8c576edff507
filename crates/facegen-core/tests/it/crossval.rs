//! Leave-one-person-out cross-validation (Eq. 17 and style transfer) on the demo data.

use facegen_core::crossval::{CrossvalConfig, crossval};
use facegen_demo::{DemoConfig, demo_dataset};

#[test]
fn leave_one_out_on_the_demo_data_classifies_everything_and_beats_the_mean() {
    let data = demo_dataset(&DemoConfig::default());
    let lines = std::sync::Mutex::new(Vec::new());
    let r = crossval(&data, &CrossvalConfig::default(), &|l| {
        lines.lock().unwrap().push(l.to_owned());
    })
    .unwrap();
    assert_eq!(r.folds.len(), 3);
    assert!(
        lines
            .lock()
            .unwrap()
            .iter()
            .any(|l| l.contains("holding out chen"))
    );
    let (model, linear, total) = r.accuracy();
    assert_eq!((model, linear, total), (9, 9, 9), "{r:#?}");
    for f in &r.folds {
        assert_eq!(f.trained_on.len(), 2);
        assert!(!f.trained_on.contains(&f.person));
        assert_eq!(
            f.sequences.iter().map(|s| s.transfers.len()).sum::<usize>(),
            6
        );
        let e = f.errors();
        assert!(
            e.model < e.mean,
            "{}: model {} vs mean {}",
            f.person,
            e.model,
            e.mean
        );
        assert!(
            e.floor < 0.1 * e.model,
            "{}: floor {} vs model {}",
            f.person,
            e.floor,
            e.model
        );
        for s in &f.sequences {
            assert!((s.convex_weights.iter().sum::<f64>() - 1.0).abs() < 1e-9);
        }
    }
    let o = r.errors();
    assert!(o.model > 0.0 && o.model < o.mean);
}

/// `--curve`: the k = 1 point is the one-take transfers; k = 2 predicts the one remaining type
/// from each pair of takes. Amplitude and asymmetry are measured for every prediction.
#[test]
fn the_k_takes_curve_and_the_shapes_of_each_prediction() {
    let data = demo_dataset(&DemoConfig::default());
    let config = CrossvalConfig {
        hold_out: Some(vec!["chen".into()]),
        curve: true,
        ..CrossvalConfig::default()
    };
    let r = crossval(&data, &config, &|_| {}).unwrap();
    let f = &r.folds[0];
    assert_eq!(f.curve.len(), 2, "{:?}", f.curve);
    let (one, two) = (&f.curve[0], &f.curve[1]);
    assert_eq!((one.takes, one.sets, one.pairs), (1, 3, 6));
    assert_eq!((two.takes, two.sets, two.pairs), (2, 3, 3));
    assert_eq!(one.errors, f.errors());
    for e in [one.errors, two.errors] {
        assert!(e.model > 0.0 && e.model < e.mean, "{e:?}");
    }
    for t in f.sequences.iter().flat_map(|s| &s.transfers) {
        let (real, model) = (t.shapes.real, t.shapes.model);
        assert!(real.amplitude > 0.0 && (-1.0..=1.0).contains(&real.asymmetry));
        assert!(
            (model.amplitude / real.amplitude - 1.0).abs() < 0.5,
            "{}: {model:?} vs {real:?}",
            t.expression
        );
    }
}

#[test]
fn crossval_needs_three_persons_and_two_types() {
    let mut data = demo_dataset(&DemoConfig::default());
    data.sequences.retain(|s| s.person != "chen");
    let err = crossval(&data, &CrossvalConfig::default(), &|_| {})
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("at least 3 persons") && err.contains("alice, bruno"),
        "{err}"
    );
    let mut data = demo_dataset(&DemoConfig::default());
    data.sequences.retain(|s| s.expression == "coy_flirtation");
    let err = crossval(&data, &CrossvalConfig::default(), &|_| {})
        .unwrap_err()
        .to_string();
    assert!(err.contains("only one"), "{err}");
    let data = demo_dataset(&DemoConfig::default());
    let config = CrossvalConfig {
        hold_out: Some(vec!["zoe".into()]),
        ..CrossvalConfig::default()
    };
    let err = crossval(&data, &config, &|_| {}).unwrap_err().to_string();
    assert!(err.contains("'zoe'"), "{err}");
}
