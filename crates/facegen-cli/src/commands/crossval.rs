//! `facegen crossval`: leave-one-person-out style transfer against two baselines.

use anyhow::{Context, Result};
use facegen_core::crossval::{Crossval, CrossvalConfig, Errors, crossval};
use facegen_core::estimate::Metric;
use serde_json::{Value, json};

use super::analyze::named;
use crate::cli::{CrossvalArgs, MetricArg};

pub fn run(args: &CrossvalArgs) -> Result<()> {
    let dataset = super::read_dataset(&args.data)?;
    let metric = match args.metric {
        MetricArg::Motion => Metric::Motion,
        MetricArg::Coefficients => Metric::Coefficients,
    };
    let config = CrossvalConfig {
        train: super::train::config(&args.train),
        linear_samples: args.linear_samples,
        hold_out: args.hold_out.clone(),
        metric,
    };
    let result = crossval(&dataset, &config, &|line| eprintln!("{line}"))
        .with_context(|| format!("cross-validation on {} failed", args.data.display()))?;
    if args.json {
        return super::print_json(&result_json(&result));
    }
    print_tables(&result);
    Ok(())
}

fn errors_json(e: &Errors) -> Value {
    json!({"model": e.model, "mean": e.mean, "linear": e.linear, "floor": e.floor})
}

fn result_json(r: &Crossval) -> Value {
    let (model, linear, total) = r.accuracy();
    json!({
        "folds": r.folds.iter().map(|f| json!({
            "person": f.person,
            "trained_on": f.trained_on,
            "errors": errors_json(&f.errors()),
            "sequences": f.sequences.iter().map(|s| json!({
                "expression": s.expression,
                "classified": s.classified,
                "linear_classified": s.linear_classified,
                "style_weights": named(&f.trained_on, &s.style_weights),
                "residuals": named(&f.expressions, &s.residuals),
                "transfers": s.transfers.iter().map(|t| {
                    let mut v = errors_json(&t.errors);
                    v["expression"] = json!(t.expression);
                    v
                }).collect::<Vec<_>>(),
            })).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
        "overall": errors_json(&r.errors()),
        "accuracy": {"model": model, "linear": linear, "sequences": total},
        "linear_samples": r.linear_samples,
    })
}

fn print_tables(r: &Crossval) {
    println!(
        "Transfer error at equal phase: mean per-vertex distance of the facial motion, data units."
    );
    for f in &r.folds {
        println!();
        println!(
            "held out {} (trained on {})",
            f.person,
            f.trained_on.join(", ")
        );
        println!(
            "{:<18} {:<18} {:<18} {:>10} {:>10} {:>10} {:>10}",
            "observed", "classified as", "predicted", "model", "mean", "linear", "floor"
        );
        for s in &f.sequences {
            for t in &s.transfers {
                let e = t.errors;
                println!(
                    "{:<18} {:<18} {:<18} {:>10.5} {:>10.5} {:>10.5} {:>10.5}",
                    s.expression, s.classified, t.expression, e.model, e.mean, e.linear, e.floor
                );
            }
        }
    }
    println!();
    println!(
        "{:<12} {:>10} {:>10} {:>10} {:>10} {:>12}",
        "person", "model", "mean", "linear", "floor", "classified"
    );
    for f in &r.folds {
        let e = f.errors();
        let right = f
            .sequences
            .iter()
            .filter(|s| s.classified == s.expression)
            .count();
        println!(
            "{:<12} {:>10.5} {:>10.5} {:>10.5} {:>10.5} {:>12}",
            f.person,
            e.model,
            e.mean,
            e.linear,
            e.floor,
            format!("{right}/{}", f.sequences.len())
        );
    }
    let e = r.errors();
    let (model, linear, total) = r.accuracy();
    println!(
        "{:<12} {:>10.5} {:>10.5} {:>10.5} {:>10.5} {:>12}",
        "overall",
        e.model,
        e.mean,
        e.linear,
        e.floor,
        format!("{model}/{total}")
    );
    println!();
    println!(
        "classification: model {model}/{total}, linear baseline {linear}/{total} (linear baseline: {} phase samples)",
        r.linear_samples
    );
}
