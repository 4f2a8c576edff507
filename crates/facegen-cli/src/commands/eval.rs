//! `facegen eval`: per-sequence reconstruction error of a model against a dataset.

use std::fmt::Write as _;

use anyhow::{Result, bail};
use facegen_core::{Sequences, Units};
use serde_json::json;

use crate::cli::EvalArgs;

pub fn run(args: &EvalArgs) -> Result<()> {
    let model = super::load_model(&args.model)?;
    // One sequence in memory at a time.
    let (data, _) = super::open_dataset_gltf(&args.data, &args.gltf)?;
    if let (Some(own), Some(theirs)) = (model.units(), data.units)
        && own != theirs
    {
        bail!(
            "{}: the dataset is in {theirs}, the model {} in {own}; positions are not rescaled, \
             so the errors would mean nothing",
            args.data.display(),
            args.model.display()
        );
    }
    let units = model.units().or(data.units);
    if data.topology.vertex_count != model.vertex_count() {
        bail!(
            "{}: sequences have {} vertices, the model {} has {}",
            args.data.display(),
            data.topology.vertex_count,
            args.model.display(),
            model.vertex_count()
        );
    }
    let mut rows = Vec::new();
    let mut skipped = Vec::new();
    for (i, s) in data.takes().iter().enumerate() {
        match (
            model.person_index(&s.person),
            model.expression_index(&s.expression),
        ) {
            (Some(p), Some(e)) => {
                let sequence = data.sequence(i)?;
                rows.push((s.clone(), model.reconstruction_error(p, e, &sequence)?));
            }
            _ => skipped.push(format!("{}/{}", s.person, s.expression)),
        }
    }
    if args.json {
        return super::print_json(&json!({
            "units": super::units_json(units),
            "sequences": rows.iter().map(|(s, err)| json!({
                "person": s.person, "expression": s.expression, "frames": s.frames,
                "mean_error": err.mean, "max_error": err.max,
                "mean_error_mm": super::mm_json(err.mean, units),
                "max_error_mm": super::mm_json(err.max, units),
            })).collect::<Vec<_>>(),
            "skipped": skipped,
        }));
    }
    println!(
        "per-vertex error in world coordinates, {}:",
        super::units_heading(units)
    );
    let mm_columns = units.is_some_and(|u| u != Units::Millimetres);
    let mut heading = format!(
        "{:<12} {:<20} {:>6} {:>12} {:>12}",
        "person", "expression", "frames", "mean_error", "max_error"
    );
    if mm_columns {
        let _ = write!(heading, " {:>10} {:>10}", "mean_mm", "max_mm");
    }
    println!("{heading}");
    for (s, err) in &rows {
        let mut line = format!(
            "{:<12} {:<20} {:>6} {:>12.6} {:>12.6}",
            s.person, s.expression, s.frames, err.mean, err.max
        );
        if let Some(u) = units.filter(|_| mm_columns) {
            let mm = u.millimetres_per_unit();
            let _ = write!(line, " {:>10.4} {:>10.4}", err.mean * mm, err.max * mm);
        }
        println!("{line}");
    }
    if !skipped.is_empty() {
        eprintln!(
            "skipped {} sequence(s) whose person or expression the model does not know: {}",
            skipped.len(),
            skipped.join(", ")
        );
    }
    Ok(())
}
