//! `facegen crossval`: leave-one-person-out style transfer against two baselines.

use anyhow::{Context, Result};
use facegen_core::Units;
use facegen_core::crossval::{
    CellsConfig, CellsCrossval, Crossval, CrossvalConfig, Errors, Ratios, Shape, Shapes, crossval,
    crossval_cells,
};
use facegen_core::estimate::Metric;
use serde_json::{Value, json};

use super::analyze::named;
use crate::cli::{CrossvalArgs, MetricArg};

pub fn run(args: &CrossvalArgs) -> Result<()> {
    if args.cells {
        return cells(args);
    }
    let dataset = super::read_dataset_in(&args.data, args.units)?;
    let units = dataset.units;
    let metric = match args.metric {
        MetricArg::Motion => Metric::Motion,
        MetricArg::Coefficients => Metric::Coefficients,
    };
    let config = CrossvalConfig {
        train: super::train::config(&args.train)?,
        linear_samples: args.linear_samples,
        hold_out: args.hold_out.clone(),
        together: args.together,
        metric,
        style: args.style,
        curve: args.curve,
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

fn ratios_json(r: &Ratios) -> Value {
    json!({"median": r.median, "worst": r.worst, "average": r.average, "wins": r.wins, "pairs": r.pairs})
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
                "convex_weights": named(&f.trained_on, &s.convex_weights),
                "ridge": s.ridge,
                "offset": s.offset,
                "asymmetry_gain": s.asymmetry_gain,
                "residuals": named(&f.expressions, &s.residuals),
                "transfers": s.transfers.iter().map(|t| {
                    let mut v = errors_json(&t.errors);
                    v["expression"] = json!(t.expression);
                    let shape = |s: &Shape| json!({"amplitude": s.amplitude, "asymmetry": s.asymmetry});
                    v["shapes"] = json!({
                        "real": shape(&t.shapes.real), "model": shape(&t.shapes.model),
                        "mean": shape(&t.shapes.mean), "linear": shape(&t.shapes.linear),
                    });
                    v
                }).collect::<Vec<_>>(),
            })).collect::<Vec<_>>(),
            "curve": f.curve.iter().map(|c| json!({
                "takes": c.takes, "sets": c.sets, "errors": errors_json(&c.errors),
                "wins_over_mean": c.wins, "pairs": c.pairs,
            })).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
        "overall": errors_json(&r.errors()),
        "units": super::units_json(units),
        "accuracy": {"model": model, "linear": linear, "sequences": total},
        "ratios": {"mean": ratios_json(&r.ratios(|e| e.mean)), "linear": ratios_json(&r.ratios(|e| e.linear))},
        "style": r.style.name(),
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
    print_shapes(r);
    print_curve(r);
    println!();
    for (name, r) in [
        ("mean", r.ratios(|e| e.mean)),
        ("linear", r.ratios(|e| e.linear)),
    ] {
        println!(
            "model / {name} baseline: median {:.3}, worst {:.3}, average {:.3}; the model is better in {}/{} pairs",
            r.median, r.worst, r.average, r.wins, r.pairs
        );
    }
    println!(
        "classification: model {model}/{total}, linear baseline {linear}/{total} (linear baseline: {} phase samples)",
        r.linear_samples
    );
}

/// Whether amplitude and asymmetry carry over: per fold, over every (seen, predicted) pair, the
/// mean relative amplitude error of each prediction and its mean asymmetry error.
fn print_shapes(r: &Crossval) {
    println!();
    println!(
        "amplitude error |predicted / real - 1| in % and asymmetry error |predicted - real|, means over pairs:"
    );
    println!(
        "{:<12} {:>10} {:>10} {:>10}   {:>10} {:>10} {:>10} {:>10}",
        "person", "model", "mean", "linear", "asym real", "model", "mean", "linear"
    );
    for f in &r.folds {
        let pairs: Vec<&Shapes> = f
            .sequences
            .iter()
            .flat_map(|s| s.transfers.iter().map(|t| &t.shapes))
            .collect();
        let n = pairs.len().max(1) as f64;
        let mean = |g: &dyn Fn(&Shapes) -> f64| pairs.iter().map(|s| g(s)).sum::<f64>() / n;
        let ratio = |p: fn(&Shapes) -> Shape| {
            mean(&|s: &Shapes| {
                100.0 * (p(s).amplitude / s.real.amplitude.max(f64::MIN_POSITIVE) - 1.0).abs()
            })
        };
        let asym =
            |p: fn(&Shapes) -> Shape| mean(&|s: &Shapes| (p(s).asymmetry - s.real.asymmetry).abs());
        println!(
            "{:<12} {:>10.1} {:>10.1} {:>10.1}   {:>10.3} {:>10.3} {:>10.3} {:>10.3}",
            f.person,
            ratio(|s| s.model),
            ratio(|s| s.mean),
            ratio(|s| s.linear),
            mean(&|s: &Shapes| s.real.asymmetry),
            asym(|s| s.model),
            asym(|s| s.mean),
            asym(|s| s.linear),
        );
    }
}

/// The k-takes curve of each fold, where it was asked for.
fn print_curve(r: &Crossval) {
    for f in r.folds.iter().filter(|f| !f.curve.is_empty()) {
        println!();
        println!("{}: predicted from k takes together", f.person);
        println!(
            "{:>6} {:>6} {:>10} {:>10} {:>10} {:>10} {:>14}",
            "k", "sets", "model", "mean", "linear", "floor", "model < mean"
        );
        for c in &f.curve {
            let e = c.errors;
            println!(
                "{:>6} {:>6} {:>10.5} {:>10.5} {:>10.5} {:>10.5} {:>14}",
                c.takes,
                c.sets,
                e.model,
                e.mean,
                e.linear,
                e.floor,
                format!("{}/{}", c.wins, c.pairs)
            );
        }
    }
}

/// `crossval --cells`: leave-one-cell-out of the missing-cell fill.
fn cells(args: &CrossvalArgs) -> Result<()> {
    let hold_out = args
        .hold_out
        .as_ref()
        .map(|names| {
            names
                .iter()
                .map(|n| {
                    n.split_once('/')
                        .map(|(p, e)| (p.to_owned(), e.to_owned()))
                        .with_context(|| {
                            format!(
                                "--hold-out with --cells takes PERSON/EXPRESSION cells, got '{n}'"
                            )
                        })
                })
                .collect::<Result<Vec<_>>>()
        })
        .transpose()?;
    let dataset = super::read_dataset_in(&args.data, args.units)?;
    let units = dataset.units;
    let config = CellsConfig {
        train: super::train::config(&args.train)?,
        samples: args.linear_samples,
        hold_out,
        together: args.together,
        ..CellsConfig::default()
    };
    let result = crossval_cells(&dataset, &config, &|line| eprintln!("{line}"))
        .with_context(|| format!("leave-one-cell-out on {} failed", args.data.display()))?;
    if args.json {
        return super::print_json(&cells_json(&result, units));
    }
    print_cells(&result, units);
    Ok(())
}

fn cells_json(r: &CellsCrossval, units: Option<Units>) -> Value {
    let (fills, mean, floor) = r.average();
    let mm = |x: f64| super::mm_json(x, units);
    let named = |fills: &[(facegen_core::Fill, f64)]| -> serde_json::Map<String, Value> {
        fills
            .iter()
            .map(|(m, e)| (m.to_string(), json!(e)))
            .collect()
    };
    json!({
        "cells": r.cells.iter().map(|c| json!({
            "person": c.person, "expression": c.expression, "frames": c.frames,
            "fills": named(&c.fills), "mean": c.mean, "floor": c.floor,
            "low_rank_ranks": c.low_rank_ranks,
        })).collect::<Vec<_>>(),
        "average": {
            "fills": named(&fills), "mean": mean, "floor": floor,
            "fills_mm": fills.iter().map(|(m, e)| (m.to_string(), mm(*e))).collect::<serde_json::Map<_, _>>(),
            "mean_mm": mm(mean), "floor_mm": mm(floor),
        },
        "units": super::units_json(units),
        "beats_mean": r.methods.iter().map(|&m| (m.to_string(), json!(r.wins(m)))).collect::<serde_json::Map<_, _>>(),
        "kept": r.kept,
        "samples": r.samples,
    })
}

fn print_cells(r: &CellsCrossval, units: Option<Units>) {
    println!(
        "Leave-one-cell-out: each cell filled from the others, against the real take at equal phase \
         (facial motion, head motion removed): mean per-vertex distance, {}.",
        units.map_or("data units".to_owned(), |u| u.to_string())
    );
    let methods: Vec<String> = r.methods.iter().map(ToString::to_string).collect();
    print!("{:<32} {:>6}", "cell", "frames");
    for m in &methods {
        print!(" {m:>15}");
    }
    println!(" {:>10} {:>10} {:>6}", "mean", "floor", "ranks");
    for c in &r.cells {
        print!(
            "{:<32} {:>6}",
            format!("{}/{}", c.person, c.expression),
            c.frames
        );
        for (_, e) in &c.fills {
            print!(" {e:>15.5}");
        }
        println!(
            " {:>10.5} {:>10.5} {:>6}",
            c.mean,
            c.floor,
            c.low_rank_ranks
                .map_or_else(String::new, |[a, b]| format!("{a}x{b}"))
        );
    }
    let (fills, mean, floor) = r.average();
    print!("{:<32} {:>6}", "average", "");
    for (_, e) in &fills {
        print!(" {e:>15.5}");
    }
    println!(" {mean:>10.5} {floor:>10.5}");
    if let Some(mm) = units
        .filter(|&u| u != Units::Millimetres)
        .map(Units::millimetres_per_unit)
    {
        print!("{:<32} {:>6}", "average (mm)", "");
        for (_, e) in &fills {
            print!(" {:>15.5}", e * mm);
        }
        println!(" {:>10.5} {:>10.5}", mean * mm, floor * mm);
    }
    println!();
    let wins: Vec<String> = r
        .methods
        .iter()
        .map(|&m| format!("{m} {}/{}", r.wins(m), r.cells.len()))
        .collect();
    println!(
        "cells where the fill beats the mean baseline: {} (mean baseline: {} phase samples)",
        wins.join(", "),
        r.samples
    );
    if !r.kept.is_empty() {
        println!(
            "not held out (the grid needs them to train): {}",
            r.kept.join(", ")
        );
    }
}
