//! `facegen train`: dataset folder in, model file out.

use std::time::Instant;

use anyhow::{Context, Result};
use facegen_core::dataset::format_length;
use facegen_core::{Kernel, Model, Progress, Stage, TrainConfig, TrainReport, train_with};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;

use crate::cli::{KernelArg, TrainArgs, TrainOptions};

pub fn run(args: &TrainArgs) -> Result<()> {
    let config = config(&args.train);
    let started = Instant::now();
    let dataset = super::read_dataset_in(&args.data, args.units)?;
    let read_secs = started.elapsed().as_secs_f64();
    if !args.json {
        println!("read {}: {}", args.data.display(), dataset.summary());
        println!(
            "units: {}; frame rates: {}",
            dataset
                .units
                .map_or("not stated (data units)", |u| u.symbol()),
            super::rates_summary(dataset.sequences.iter().map(|s| s.fps))
        );
    }
    let (model, report) = train_with_bar(&dataset, &config)?;
    model
        .save(&args.output)
        .with_context(|| format!("cannot write model {}", args.output.display()))?;
    if args.json {
        super::print_json(&summary_json(&model, &report, read_secs))?;
    } else {
        print_summary(&model, &report, read_secs);
        println!("wrote {}", args.output.display());
    }
    Ok(())
}

/// The core's configuration from the command line (unset options keep the core's defaults).
pub fn config(options: &TrainOptions) -> TrainConfig {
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
    c.with_drift(!options.periodic).with_ranks(
        options.style_rank,
        options.expression_rank,
        options.coefficient_rank,
    )
}

/// Trains with a progress bar on a terminal (hidden otherwise).
pub fn train_with_bar(
    dataset: &facegen_core::Dataset,
    config: &TrainConfig,
) -> Result<(Model, TrainReport)> {
    let bar = ProgressBar::new(dataset.sequences.len() as u64);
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
        .with_context(|| format!("training on {} failed", dataset.root.display()));
    bar.finish_and_clear();
    result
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
    let units = model.units();
    println!(
        "reconstruction error per sequence (world coordinates, {}):",
        super::units_heading(units)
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
        "time: read {:.3} s, train {:.3} s (align {:.3}, embed {:.3}, map {:.3} thread-s; decompose {:.3} s; evaluate {:.3} s)",
        read_secs,
        t.total.as_secs_f64(),
        t.align_cpu.as_secs_f64(),
        t.embed_cpu.as_secs_f64(),
        t.map_cpu.as_secs_f64(),
        t.decompose.as_secs_f64(),
        t.evaluate.as_secs_f64()
    );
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
        "vertices": info.vertices,
        "centers": info.centers,
        "ranks": {"style": info.motion_ranks[0], "expression": info.motion_ranks[1], "coefficients": info.motion_ranks[2]},
        "seconds": {
            "read": read_secs, "train": t.total.as_secs_f64(), "align_cpu": t.align_cpu.as_secs_f64(),
            "embed_cpu": t.embed_cpu.as_secs_f64(), "map_cpu": t.map_cpu.as_secs_f64(),
            "decompose": t.decompose.as_secs_f64(), "evaluate": t.evaluate.as_secs_f64(),
        },
    })
}
