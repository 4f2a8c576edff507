//! `facegen train`: dataset folder in, model file out.

use std::time::Instant;

use anyhow::{Context, Result};
use facegen_core::decompose::{FillReport, RankChoice};
use facegen_core::{
    Fill, FilledCells, Kernel, MemoryBudget, Model, Progress, Sequences, Stage, TrainConfig,
    TrainReport, format_length, train_with,
};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;

use crate::cli::{FillArg, KernelArg, TrainArgs, TrainOptions};

pub fn run(args: &TrainArgs) -> Result<()> {
    let mut config = config(&args.train)?;
    if config.memory.spill_dir.is_none() {
        // The model's folder has room for a model; a system temporary folder may be in memory.
        let folder = args.output.parent().filter(|p| !p.as_os_str().is_empty());
        config.memory.spill_dir = Some(folder.map_or_else(|| ".".into(), Into::into));
    }
    let started = Instant::now();
    // Headers only: training reads the frames one person at a time.
    let (dataset, imported) = super::open_dataset_gltf(&args.data, &args.gltf)?;
    let dataset = match args.units {
        None => dataset,
        Some(u) => dataset
            .with_units(u)
            .with_context(|| format!("--units {u} for dataset {}", args.data.display()))?,
    };
    let read_secs = started.elapsed().as_secs_f64();
    if !args.json {
        println!("read {}: {}", args.data.display(), dataset.summary());
        for line in super::gltf_summary(&imported) {
            println!("{line}");
        }
        println!(
            "units: {}; frame rates: {}",
            dataset
                .units
                .map_or("not stated (data units)", |u| u.symbol()),
            super::rates_summary(dataset.takes().iter().map(|s| s.fps))
        );
    }
    let (model, report) = train_with_bar(&dataset, &config)?;
    for warning in &report.warnings {
        eprintln!("warning: {warning}");
    }
    model
        .save(&args.output)
        .with_context(|| format!("cannot write model {}", args.output.display()))?;
    let model_bytes = std::fs::metadata(&args.output).map_or(0, |m| m.len());
    if args.json {
        let mut summary = summary_json(&model, &report, read_secs);
        summary["gltf"] = gltf_json(&imported);
        summary["model_bytes"] = json!(model_bytes);
        super::print_json(&summary)?;
    } else {
        print_summary(&model, &report, read_secs);
        println!(
            "wrote {} ({:.1} MB)",
            args.output.display(),
            model_bytes as f64 / 1e6
        );
    }
    Ok(())
}

/// The core's configuration from the command line (unset options keep the core's defaults).
pub fn config(options: &TrainOptions) -> Result<TrainConfig> {
    let mut c = TrainConfig::default();
    if let Some(n) = options.centers {
        c = c.with_centers(n);
    }
    if let Some(k) = options.kernel {
        c = c.with_kernel(match k {
            KernelArg::Gaussian => Kernel::Gaussian,
            KernelArg::ThinPlate => Kernel::ThinPlate,
        });
    }
    if let Some(s) = options.smoothing {
        c = c.with_smoothing(s);
    }
    c = c.with_fill(
        match options.fill {
            FillArg::LowRank => Fill::LowRank,
            FillArg::Additive => Fill::Additive,
            FillArg::ExpressionMean => Fill::ExpressionMean,
        },
        match options.fill_ranks.as_deref() {
            None => None,
            Some(&[style, expression]) => Some([style, expression]),
            Some(other) => anyhow::bail!(
                "--fill-ranks takes two numbers, STYLE,EXPRESSION (e.g. 2,3); got {}",
                other.len()
            ),
        },
    );
    if let Some(e) = options.energy {
        c = c.with_energy(e);
    }
    c = c.with_noise_floor(!options.keep_noise);
    if options.full_rank {
        c = c.with_energy(1.0);
    }
    c = c.with_memory(MemoryBudget {
        bytes: options.memory,
        spill_dir: options.spill_dir.clone(),
    });
    Ok(c.with_drift(!options.periodic).with_ranks(
        options.style_rank,
        options.expression_rank,
        options.coefficient_rank,
    ))
}

/// Trains with a progress bar on a terminal (hidden otherwise).
pub fn train_with_bar(
    dataset: &dyn Sequences,
    config: &TrainConfig,
) -> Result<(Model, TrainReport)> {
    let bar = ProgressBar::new(dataset.takes().len() as u64);
    bar.set_style(
        ProgressStyle::with_template("{spinner} {msg:<22} [{bar:30}] {pos}/{len} {elapsed}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    let progress = |p: Progress| {
        let msg = match p.stage {
            Stage::Align => "aligning head motion",
            Stage::Map => "embedding and mapping",
            Stage::Decompose => "decomposing (HOSVD)",
            Stage::Evaluate => "evaluating",
        };
        bar.set_message(msg);
        if p.stage == Stage::Map {
            bar.set_position(p.done as u64);
        }
    };
    let result = train_with(dataset, config, &progress)
        .with_context(|| format!("training on {} failed", dataset.root().display()));
    bar.finish_and_clear();
    result
}

/// Whether the coefficient rank stopped short of the energy target, at the noise floor.
fn stopped_at_noise_floor(model: &Model) -> bool {
    let target = model.config().energy;
    target < 1.0 && model.info().motion_energy[2] < target
}

fn print_summary(model: &Model, report: &TrainReport, read_secs: f64) {
    let info = model.info();
    println!(
        "trained on {} sequences, {} vertices, {} centres ({} kernel); ranks: style {}, expression {}, coefficients {}",
        report.sequences.len(),
        info.vertices,
        info.centers,
        info.kernel.kernel,
        info.motion_ranks[0],
        info.motion_ranks[1],
        info.motion_ranks[2]
    );
    let target = model.config().energy;
    println!(
        "retained energy ({}): motion {}, head {}",
        if target < 1.0 {
            format!(
                "at least {} per mode{}",
                percent(target),
                if stopped_at_noise_floor(model) {
                    ", except the coefficients: they stop at the noise floor (--keep-noise keeps it)"
                } else {
                    ""
                }
            )
        } else {
            "full rank".to_owned()
        },
        energies(info.motion_energy),
        energies(info.head_energy)
    );
    let units = model.units();
    if let Some(filled) = &report.filled {
        print_filled(filled, model.expressions());
    }
    println!(
        "reconstruction error per sequence (world coordinates, {}{}):",
        super::units_heading(units),
        if report.filled.is_some() {
            "; filled cells have no sequence to compare with"
        } else {
            ""
        }
    );
    for s in &report.sequences {
        let glitches = match s.glitches {
            0 => String::new(),
            n => format!("  ({n} glitch vertex values put back)"),
        };
        println!(
            "  {:<12} {:<20} {:>4} frames  mean {}  max {}{glitches}",
            s.person,
            s.expression,
            s.frames,
            format_length(s.error.mean, units, 5),
            format_length(s.error.max, units, 5)
        );
    }
    let t = &report.times;
    println!(
        "time: open {:.3} s (headers), train {:.3} s (read {:.3}, align {:.3}, embed {:.3}, map {:.3} thread-s; decompose {:.3} s; evaluate {:.3} s)",
        read_secs,
        t.total.as_secs_f64(),
        t.read_cpu.as_secs_f64(),
        t.align_cpu.as_secs_f64(),
        t.embed_cpu.as_secs_f64(),
        t.map_cpu.as_secs_f64(),
        t.decompose.as_secs_f64(),
        t.evaluate.as_secs_f64()
    );
    if let Some(bytes) = t.peak_rss_bytes {
        println!(
            "peak memory: {:.2} GB resident (VmHWM at the end of training)",
            bytes as f64 / 1e9
        );
    }
    if let Some(dir) = &report.spilled_to {
        println!(
            "the motion coefficients took more than half of the memory budget: they were spilled to a temporary file in {}",
            dir.display()
        );
    }
}

/// `99.95 %`: a fraction as a percentage, with enough digits to tell 99.9 % from 100 %.
pub fn percent(fraction: f64) -> String {
    format!("{:.3} %", 100.0 * fraction)
}

/// `99.950 % / 100.000 % / 99.921 %` (style / expression / coefficients).
pub fn energies(per_mode: [f64; 3]) -> String {
    per_mode.map(percent).join(" / ")
}

/// `filled 2 missing cells: D/surprise, K/coy` and how each tensor was filled.
pub fn print_filled(filled: &FilledCells, expressions: &[String]) {
    let names: Vec<String> = filled
        .cells
        .iter()
        .map(|(p, e)| format!("{p}/{e}"))
        .collect();
    println!(
        "filled {} missing cell{}: {}",
        names.len(),
        if names.len() == 1 { "" } else { "s" },
        names.join(", ")
    );
    println!(
        "  motion:      {}",
        describe_fill(&filled.motion, expressions)
    );
    println!(
        "  head motion: {}",
        describe_fill(&filled.head, expressions)
    );
}

/// `low-rank fill at ranks 2 x 3 (style x expression; chosen by leave-one-cell-out over 5
/// cells, relative error 0.0123), 57 iterations`, one such clause per filled expression type
/// (`smile: ranks ...; frown: ranks ...`) where their ranks differ.
fn describe_fill(r: &FillReport, expressions: &[String]) -> String {
    match r.method {
        Fill::LowRank if !r.ranks.is_empty() => {
            let clause = |&(_, [r1, r2], choice): &(usize, [usize; 2], RankChoice)| {
                format!(
                    "ranks {r1} x {r2} (style x expression{}; {})",
                    match (r1, r2) {
                        (0, _) | (_, 0) => ": the expression mean",
                        _ if r.is_additive([r1, r2]) => ": the additive fill",
                        _ => "",
                    },
                    match choice {
                        RankChoice::Given => "as given".to_owned(),
                        RankChoice::HeldOut {
                            relative_error,
                            cells,
                        } => format!(
                            "chosen by leave-one-cell-out over {cells} cells, relative error {relative_error:.4}"
                        ),
                        RankChoice::NothingToHoldOut => {
                            "no observed cell can be held out".to_owned()
                        }
                    }
                )
            };
            let same = r
                .ranks
                .iter()
                .all(|x| x.1 == r.ranks[0].1 && x.2 == r.ranks[0].2);
            let ranks = if same {
                clause(&r.ranks[0])
            } else {
                r.ranks
                    .iter()
                    .map(|x| format!("{}: {}", expressions[x.0], clause(x)))
                    .collect::<Vec<_>>()
                    .join("; ")
            };
            format!(
                "low-rank fill at {ranks}, {} iteration{}{}",
                r.iterations,
                if r.iterations == 1 { "" } else { "s" },
                if r.converged { "" } else { " (not converged)" }
            )
        }
        Fill::Additive => format!(
            "additive fill (person + expression), {} sweeps",
            r.iterations
        ),
        method => format!("{method} fill"),
    }
}

fn fill_json(r: &FillReport, expressions: &[String]) -> serde_json::Value {
    let ranks: Vec<serde_json::Value> = r
        .ranks
        .iter()
        .map(|&(e, ranks, choice)| {
            let from = match choice {
                RankChoice::Given => json!("given"),
                RankChoice::NothingToHoldOut => json!("nothing to hold out"),
                RankChoice::HeldOut {
                    relative_error,
                    cells,
                } => json!({"leave_one_cell_out": {"relative_error": relative_error, "cells": cells}}),
            };
            json!({"expression": expressions[e], "ranks": ranks, "ranks_from": from})
        })
        .collect();
    json!({
        "method": r.method.to_string(), "ranks": ranks,
        "iterations": r.iterations, "converged": r.converged,
    })
}

/// Each glTF take: its file, the animations used and its vertex counts.
fn gltf_json(imported: &facegen_core::read::ReadReport) -> serde_json::Value {
    imported
        .gltf
        .iter()
        .map(|(path, import)| {
            json!({
                "path": path.display().to_string(), "animations": import.animations,
                "file_vertices": import.file_vertices, "vertices": import.vertices,
                "welded": import.welded,
            })
        })
        .collect()
}

fn summary_json(model: &Model, report: &TrainReport, read_secs: f64) -> serde_json::Value {
    let info = model.info();
    let t = &report.times;
    let units = model.units();
    json!({
        "units": super::units_json(units),
        "sequences": report.sequences.iter().map(|s| json!({
            "person": s.person, "expression": s.expression, "frames": s.frames,
            "mean_error": s.error.mean, "max_error": s.error.max, "glitches": s.glitches,
            "mean_error_mm": super::mm_json(s.error.mean, units),
            "max_error_mm": super::mm_json(s.error.max, units),
        })).collect::<Vec<_>>(),
        "filled": report.filled.as_ref().map(|f| json!({
            "cells": f.cells.iter().map(|(p, e)| json!({"person": p, "expression": e})).collect::<Vec<_>>(),
            "motion": fill_json(&f.motion, model.expressions()),
            "head": fill_json(&f.head, model.expressions()),
        })),
        "warnings": report.warnings,
        "peak_rss_bytes": t.peak_rss_bytes,
        "spilled_to": report.spilled_to,
        "vertices": info.vertices,
        "centers": info.centers,
        "ranks": {"style": info.motion_ranks[0], "expression": info.motion_ranks[1], "coefficients": info.motion_ranks[2],
                  "head": info.head_ranks},
        "energy": {"target": model.config().energy, "motion": info.motion_energy, "head": info.head_energy,
                   "noise_floor": stopped_at_noise_floor(model)},
        "seconds": {
            "open": read_secs, "train": t.total.as_secs_f64(), "read_cpu": t.read_cpu.as_secs_f64(),
            "align_cpu": t.align_cpu.as_secs_f64(),
            "embed_cpu": t.embed_cpu.as_secs_f64(), "map_cpu": t.map_cpu.as_secs_f64(),
            "decompose": t.decompose.as_secs_f64(), "evaluate": t.evaluate.as_secs_f64(),
        },
    })
}
