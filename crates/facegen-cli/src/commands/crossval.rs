//! `facegen crossval`: leave-one-person-out style transfer against two baselines.

use anyhow::{Context, Result};
use facegen_core::Units;
use facegen_core::crossval::{Crossval, CrossvalConfig, Errors, crossval};
use facegen_core::estimate::Metric;
use serde_json::{Value, json};

use super::analyze::named;
use crate::cli::{CrossvalArgs, MetricArg};

pub fn run(args: &CrossvalArgs) -> Result<()> {
    let dataset = super::read_dataset_in(&args.data, args.units)?;
    let units = dataset.units;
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
        return super::print_json(&result_json(&result, units));
    }
    print_tables(&result, units);
    Ok(())
}

/// The errors in data units, and in mm (`null` when the units are unknown).
fn errors_json(e: &Errors, units: Option<Units>) -> Value {
    let mm = |x: f64| super::mm_json(x, units);
    json!({
        "model": e.model, "mean": e.mean, "linear": e.linear, "floor": e.floor,
        "model_mm": mm(e.model), "mean_mm": mm(e.mean), "linear_mm": mm(e.linear),
        "floor_mm": mm(e.floor),
    })
}

fn result_json(r: &Crossval, units: Option<Units>) -> Value {
    let errors_json = |e: &Errors| errors_json(e, units);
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
        "units": super::units_json(units),
        "accuracy": {"model": model, "linear": linear, "sequences": total},
        "linear_samples": r.linear_samples,
    })
}

fn print_tables(r: &Crossval, units: Option<Units>) {
    println!(
        "Transfer error at equal phase: mean per-vertex distance of the facial motion, {}.",
        units.map_or("data units".to_owned(), |u| u.to_string())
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
    // The summary once more in millimetres, where the units are known and are not mm already.
    let in_mm = units
        .filter(|&u| u != Units::Millimetres)
        .map(Units::millimetres_per_unit);
    let summaries: Vec<(&str, f64)> =
        std::iter::once((units.map_or("data units", Units::symbol), 1.0))
            .chain(in_mm.map(|mm| ("mm", mm)))
            .collect();
    let (model, linear, total) = r.accuracy();
    for (unit, scale) in summaries {
        println!();
        println!(
            "{:<12} {:>10} {:>10} {:>10} {:>10} {:>12}   ({unit})",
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
                e.model * scale,
                e.mean * scale,
                e.linear * scale,
                e.floor * scale,
                format!("{right}/{}", f.sequences.len())
            );
        }
        let e = r.errors();
        println!(
            "{:<12} {:>10.5} {:>10.5} {:>10.5} {:>10.5} {:>12}",
            "overall",
            e.model * scale,
            e.mean * scale,
            e.linear * scale,
            e.floor * scale,
            format!("{model}/{total}")
        );
    }
    println!();
    println!(
        "classification: model {model}/{total}, linear baseline {linear}/{total} (linear baseline: {} phase samples)",
        r.linear_samples
    );
}
