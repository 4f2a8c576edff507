//! `facegen add-person`: a new person's style, geometry and timing from their sequences.

use anyhow::{Context, Result, bail};
use facegen_core::estimate::{StyleEstimate, StyleFit, add_person};
use facegen_core::format_length;
use serde_json::json;

use super::analyze::{named, read_sequence};
use crate::cli::AddPersonArgs;

pub fn run(args: &AddPersonArgs) -> Result<()> {
    let model = super::load_model(&args.model)?;
    if let Some(f) = args.fps
        && !(f.is_finite() && f > 0.0)
    {
        bail!("--fps must be a positive number, got {f}");
    }
    let mut sequences = Vec::with_capacity(args.sequences.len());
    let mut labels = Vec::with_capacity(args.sequences.len());
    for item in &args.sequences {
        let (label, path) = split_label(&model, item)?;
        let mut sequence = read_sequence(
            std::path::Path::new(path),
            &args.name,
            label.map_or("", |j| model.expressions()[j].as_str()),
        )?;
        sequence.fps = args.fps;
        sequences.push(sequence);
        labels.push(label);
    }
    let refs: Vec<&facegen_core::Sequence> = sequences.iter().collect();
    let (added_model, added) = add_person(&model, &args.name, &refs, &labels, args.style)
        .with_context(|| format!("cannot add {} to {}", args.name, args.model.display()))?;
    added_model
        .save(&args.output)
        .with_context(|| format!("cannot write model {}", args.output.display()))?;
    let expressions = model.expressions();
    if args.json {
        return super::print_json(&json!({
            "name": args.name,
            "sequences": sequences.iter().zip(&added.expressions).zip(&added.classified).zip(&added.fit).map(|(((s, &j), &c), f)| json!({
                "path": s.source, "expression": expressions[j], "classified": c, "mean_error": f.mean, "max_error": f.max,
            })).collect::<Vec<_>>(),
            "style": args.style.name(),
            "style_weights": named(model.persons(), &added.style.weights),
            "convex_style_weights": named(model.persons(), &added.style.convex),
            "ridge": added.style.ridge,
            "asymmetry_gain": added.style.asymmetry.as_ref().map(|a| a.gain),
            "head_style_weights": named(model.persons(), &added.head_style.weights),
            "convex_head_style_weights": named(model.persons(), &added.head_style.convex),
            "residual": added.residual,
            "output": args.output,
        }));
    }
    for (((s, &j), &classified), fit) in sequences
        .iter()
        .zip(&added.expressions)
        .zip(&added.classified)
        .zip(&added.fit)
    {
        println!(
            "{}: {} ({}), reconstruction error mean {} max {}",
            s.source.display(),
            expressions[j],
            if classified { "classified" } else { "given" },
            format_length(fit.mean, model.units(), 6),
            format_length(fit.max, model.units(), 6)
        );
    }
    let weights = |w: &[f64]| {
        model
            .persons()
            .iter()
            .zip(w)
            .map(|(n, w)| format!("{n}={w:.4}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    println!(
        "{} is most like: {} (convex weights)",
        args.name,
        most_like(model.persons(), &added.style.convex)
    );
    if args.style != StyleEstimate::Convex {
        println!(
            "style of {} ({}, ridge {}): {}",
            args.name,
            args.style.name(),
            added.style.ridge,
            weights(&added.style.weights)
        );
    }
    if let Some(line) = asymmetry_line(&added.style) {
        println!("{line}");
    }
    println!("convex style weights: {}", weights(&added.style.convex));
    println!("head-motion style: {}", weights(&added.head_style.weights));
    println!(
        "style residual {:.6} (RMS per vertex over the cycle, data units)",
        added.residual
    );
    println!(
        "wrote {} with persons {}",
        args.output.display(),
        added_model.persons().join(", ")
    );
    Ok(())
}

/// What `style` carries of the person's left-right asymmetry, where it was estimated.
fn asymmetry_line(style: &StyleFit) -> Option<String> {
    let a = style.asymmetry.as_ref()?;
    Some(if a.gain == 0.0 {
        "left-right asymmetry: none carried (its leave-one-person-out share is 0)".to_owned()
    } else {
        format!(
            "left-right asymmetry carried to the other types: gain {:+.4} on the +x side",
            a.gain
        )
    })
}

/// The persons with the largest convex weights, largest first, down to 90 % of the weight.
fn most_like(persons: &[String], weights: &[f64]) -> String {
    let mut order: Vec<usize> = (0..weights.len()).collect();
    order.sort_by(|&a, &b| weights[b].total_cmp(&weights[a]));
    let mut total = 0.0;
    let mut out = Vec::new();
    for p in order {
        if total >= 0.9 || weights[p] <= 0.0 {
            break;
        }
        total += weights[p];
        out.push(format!("{} ({:.0} %)", persons[p], 100.0 * weights[p]));
    }
    out.join(", ")
}

/// `TYPE=PATH` (TYPE one of the model's expressions) or `PATH`.
fn split_label<'a>(model: &facegen_core::Model, item: &'a str) -> Result<(Option<usize>, &'a str)> {
    if let Some((label, path)) = item.split_once('=') {
        if let Some(j) = model.expression_index(label) {
            return Ok((Some(j), path));
        }
        if !std::path::Path::new(item).exists() {
            bail!(
                "'{item}': '{label}' is not an expression type of the model ({}), and no file or folder has that name",
                model.expressions().join(", ")
            );
        }
    }
    Ok((None, item))
}
