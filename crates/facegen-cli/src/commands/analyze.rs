//! `facegen analyze`: the expression type and style of a new performance (Eq. 17).

use std::path::Path;

use anyhow::{Context, Result};
use facegen_core::Sequence;
use facegen_core::estimate::{Analysis, Estimator, error_at_equal_phase, observe};
use serde_json::{Map, Value, json};

use crate::cli::AnalyzeArgs;

pub fn run(args: &AnalyzeArgs) -> Result<()> {
    let model = super::load_model(&args.model)?;
    let estimator = Estimator::new(&model)
        .with_context(|| format!("cannot analyze with {}", args.model.display()))?;
    let sequence = read_sequence(&args.sequence, "", "")?;
    let observed = observe(&model, &[&sequence])
        .with_context(|| format!("cannot analyze {}", args.sequence.display()))?;
    let analysis = estimator.analyze(&observed.sequences[0]);
    let references = if args.reference.is_empty() {
        Vec::new()
    } else {
        let sequences = args
            .reference
            .iter()
            .map(|p| read_sequence(p, "", ""))
            .collect::<Result<Vec<_>>>()?;
        let refs: Vec<&Sequence> = sequences.iter().collect();
        let observed_refs =
            observe(&model, &refs).context("cannot process the reference sequences")?;
        observed_refs
            .sequences
            .iter()
            .map(|r| error_at_equal_phase(&model, &observed.sequences[0], r))
            .collect()
    };
    if args.json {
        let mut v = analysis_json(&model, &analysis);
        if !references.is_empty() {
            let errors: Map<String, Value> = args
                .reference
                .iter()
                .zip(&references)
                .map(|(p, e)| (p.display().to_string(), json!(e)))
                .collect();
            v["reference_errors"] = Value::Object(errors);
        }
        return super::print_json(&v);
    }
    let persons = model.persons();
    let expressions = model.expressions();
    println!(
        "{}: {} frames",
        args.sequence.display(),
        sequence.frames.count
    );
    println!("expression type: {}", expressions[analysis.expression]);
    println!();
    println!(
        "{:<24} {:>10} {:>14}",
        "expression type", "weight", "residual"
    );
    for (j, name) in expressions.iter().enumerate() {
        let mark = if j == analysis.expression { " <" } else { "" };
        println!(
            "{name:<24} {:>10.4} {:>14.6}{mark}",
            analysis.expression_weights[j], analysis.residuals[j]
        );
    }
    println!();
    println!("{:<24} {:>10}", "style", "weight");
    for (p, name) in persons.iter().enumerate() {
        println!("{name:<24} {:>10.4}", analysis.style_weights[p]);
    }
    println!();
    println!("style vector:      {}", vector_text(&analysis.style_vector));
    println!(
        "expression vector: {}",
        vector_text(&analysis.expression_vector)
    );
    println!(
        "joint residual {:.6}, the sequence's own motion {:.6} (RMS per vertex over the cycle, data units)",
        analysis.residual, analysis.motion_rms
    );
    if !references.is_empty() {
        println!();
        println!(
            "error at equal phase (mean per-vertex distance of the facial motion, data units):"
        );
        for (path, e) in args.reference.iter().zip(&references) {
            println!("  against {}: {e:.6}", path.display());
        }
    }
    Ok(())
}

/// Reads one sequence given on the command line (obj folder, or npy with a topology.obj).
pub fn read_sequence(path: &Path, person: &str, expression: &str) -> Result<Sequence> {
    let (_, frames) = facegen_core::read::read_sequence(path)
        .with_context(|| format!("cannot read sequence {}", path.display()))?;
    Ok(Sequence {
        person: person.to_owned(),
        expression: expression.to_owned(),
        fps: None,
        source: path.to_path_buf(),
        frames,
    })
}

/// `{name: weight}` in the given order.
pub fn named(names: &[String], values: &[f64]) -> Value {
    Value::Object(
        names
            .iter()
            .cloned()
            .zip(values.iter().map(|&v| json!(v)))
            .collect::<Map<_, _>>(),
    )
}

fn analysis_json(model: &facegen_core::Model, a: &Analysis) -> Value {
    let candidates: Map<String, Value> = model
        .expressions()
        .iter()
        .enumerate()
        .map(|(j, name)| (name.clone(), json!({"residual": a.residuals[j], "style_weights": named(model.persons(), &a.candidate_styles[j])})))
        .collect();
    json!({
        "expression": model.expressions()[a.expression],
        "expression_weights": named(model.expressions(), &a.expression_weights),
        "style_weights": named(model.persons(), &a.style_weights),
        "style_vector": a.style_vector,
        "expression_vector": a.expression_vector,
        "residuals": named(model.expressions(), &a.residuals),
        "candidates": candidates,
        "residual": a.residual,
        "motion_rms": a.motion_rms,
    })
}

fn vector_text(v: &[f64]) -> String {
    let items: Vec<String> = v.iter().map(|x| format!("{x:.4}")).collect();
    format!("[{}]", items.join(", "))
}
