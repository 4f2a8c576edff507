//! `facegen eval`: per-sequence reconstruction error of a model against a dataset.

use anyhow::{Result, bail};
use facegen_core::evaluate::reconstruction_error;
use serde_json::json;

use crate::cli::EvalArgs;

pub fn run(args: &EvalArgs) -> Result<()> {
    let model = super::load_model(&args.model)?;
    let data = super::read_dataset(&args.data)?;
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
    for s in &data.sequences {
        match (
            model.person_index(&s.person),
            model.expression_index(&s.expression),
        ) {
            (Some(p), Some(e)) => rows.push((s, reconstruction_error(&model, p, e, s)?)),
            _ => skipped.push(format!("{}/{}", s.person, s.expression)),
        }
    }
    if args.json {
        return super::print_json(&json!({
            "sequences": rows.iter().map(|(s, err)| json!({
                "person": s.person, "expression": s.expression, "frames": s.frames.count,
                "mean_error": err.mean, "max_error": err.max,
            })).collect::<Vec<_>>(),
            "skipped": skipped,
        }));
    }
    println!(
        "{:<12} {:<20} {:>6} {:>12} {:>12}",
        "person", "expression", "frames", "mean_error", "max_error"
    );
    for (s, err) in &rows {
        println!(
            "{:<12} {:<20} {:>6} {:>12.6} {:>12.6}",
            s.person, s.expression, s.frames.count, err.mean, err.max
        );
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
