//! `facegen info`: what a model file contains.

use anyhow::Result;
use serde_json::json;

use crate::cli::InfoArgs;

pub fn run(args: &InfoArgs) -> Result<()> {
    let model = super::load_model(&args.model)?;
    let info = model.info();
    let ranks = json!({
        "style": info.motion_ranks[0], "expression": info.motion_ranks[1], "coefficients": info.motion_ranks[2],
        "head": info.head_ranks, "geometry": info.geometry_ranks,
    });
    let energy = json!({
        "target": info.config.energy, "motion": info.motion_energy, "head": info.head_energy,
        "geometry": info.geometry_energy,
    });
    let x = info.expressions.len();
    let cells: Vec<serde_json::Value> = (0..info.persons.len() * x)
        .map(|c| {
            json!({
                "person": info.persons[c / x],
                "expression": info.expressions[c % x],
                "observed": model.observed(c / x, c % x),
                "frames": info.frame_counts[c],
            })
        })
        .collect();
    let filled: Vec<String> = (0..info.persons.len() * x)
        .filter(|&c| !model.observed(c / x, c % x))
        .map(|c| format!("{}/{}", info.persons[c / x], info.expressions[c % x]))
        .collect();
    if args.json {
        return super::print_json(&json!({
            "persons": info.persons,
            "expressions": info.expressions,
            "vertices": info.vertices,
            "faces": info.faces,
            "centers": info.centers,
            "kernel": info.kernel.kernel.to_string(),
            "ranks": ranks,
            "energy": energy,
            "fps": info.fps,
            "cell_fps": info.cell_fps,
            "units": super::units_json(info.units),
            "pivot": info.pivot,
            "frame_counts": info.frame_counts,
            "cells": cells,
            "config": info.config,
        }));
    }
    println!("{}", args.model.display());
    println!("  persons:     {}", info.persons.join(", "));
    println!("  expressions: {}", info.expressions.join(", "));
    println!("  vertices:    {}", info.vertices);
    println!("  faces:       {}", info.faces);
    println!(
        "  centres:     {} ({} kernel, smoothing {})",
        info.centers, info.kernel.kernel, info.config.smoothing
    );
    println!(
        "  ranks:       style {}, expression {}, coefficients {} (head {:?}, geometry {:?})",
        info.motion_ranks[0],
        info.motion_ranks[1],
        info.motion_ranks[2],
        info.head_ranks,
        info.geometry_ranks
    );
    println!(
        "  energy:      motion {}, head {} (style / expression / coefficients)",
        super::train::energies(info.motion_energy),
        super::train::energies(info.head_energy)
    );
    if model.has_stated_fps() {
        println!(
            "  fps:         {}",
            super::rates_summary(info.cell_fps.iter().copied())
        );
    } else {
        println!("  fps:         {} (the data stated none)", info.fps);
    }
    println!(
        "  units:       {}",
        info.units.map_or("not stated (data units)", |u| u.symbol())
    );
    if !filled.is_empty() {
        println!(
            "  filled:      {} ({} fill; no sequence was trained on)",
            filled.join(", "),
            info.config.fill
        );
    }
    Ok(())
}
