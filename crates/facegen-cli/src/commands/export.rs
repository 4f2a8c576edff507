//! `facegen export`: synthesize a sequence for a mix and write it.

use std::path::Path;

use anyhow::{Context, Result};
use facegen_core::{Frames, Mix, Model, Synthesis};

use crate::cli::{ExportArgs, FormatArg};
use crate::weights;

pub fn run(args: &ExportArgs) -> Result<()> {
    let model = super::load_model(&args.model)?;
    let request = request(&model, args)?;
    let format = format(args.format, &args.output);
    let frames = model.synthesize(&request).context("synthesis failed")?;
    write(&model, &frames, format, &args.output)?;
    println!(
        "wrote {} frames of {} vertices ({}) to {}",
        frames.count,
        frames.vertex_count,
        format_name(format),
        args.output.display()
    );
    Ok(())
}

/// The synthesis request the options describe.
pub fn request(model: &Model, args: &ExportArgs) -> Result<Synthesis> {
    let style = weights::parse("--style", &args.style)?;
    let expression = weights::parse("--expression", &args.expression)?;
    let geometry = args.geometry.as_deref().map(|g| weights::parse("--geometry", g)).transpose()?;
    let from = Mix::from_names(model, &style, &expression, geometry.as_deref())?;
    let to = if args.to_style.is_some() || args.to_expression.is_some() || args.to_geometry.is_some() {
        let to_style = args.to_style.as_deref().map(|s| weights::parse("--to-style", s)).transpose()?;
        let to_expression = args.to_expression.as_deref().map(|s| weights::parse("--to-expression", s)).transpose()?;
        let to_geometry = args.to_geometry.as_deref().map(|s| weights::parse("--to-geometry", s)).transpose()?;
        // Unchanged parts keep the starting mix; geometry follows the style unless given.
        let target_style = to_style.unwrap_or(style);
        let target_geometry = to_geometry.or(if args.to_style.is_some() { None } else { geometry });
        Some(Mix::from_names(model, &target_style, &to_expression.unwrap_or(expression), target_geometry.as_deref())?)
    } else {
        None
    };
    let frames = match args.frames {
        Some(n) if n < 2 => anyhow::bail!("--frames must be at least 2, got {n}"),
        Some(n) => n,
        None => model.default_frames(&from),
    };
    Ok(Synthesis { from, to, frames, timing: None, head_motion: !args.no_head_motion })
}

/// The format named, or the one the output's extension implies (a folder: obj).
pub fn format(given: Option<FormatArg>, output: &Path) -> FormatArg {
    given.unwrap_or_else(|| match output.extension().and_then(|e| e.to_str()) {
        Some(e) if e.eq_ignore_ascii_case("npy") => FormatArg::Npy,
        _ => FormatArg::Obj,
    })
}

fn format_name(format: FormatArg) -> &'static str {
    match format {
        FormatArg::Obj => "obj frames",
        FormatArg::Npy => "npy",
    }
}

/// Writes synthesized frames in `format`.
pub fn write(model: &Model, frames: &Frames, format: FormatArg, output: &Path) -> Result<()> {
    match format {
        FormatArg::Obj => facegen_core::export::write_obj_frames(output, model.topology(), frames),
        FormatArg::Npy => facegen_core::export::write_npy(output, frames),
    }
    .with_context(|| format!("cannot write {}", output.display()))
}
