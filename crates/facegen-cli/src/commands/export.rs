//! `facegen export`: synthesize a sequence for a mix and write it.

use std::path::Path;

use anyhow::{Context, Result};
use facegen_core::export::{GltfFormat, GltfOptions};
use facegen_core::{Frames, Mix, Model, Synthesis};

use crate::cli::{ExportArgs, FormatArg};
use crate::weights;

pub fn run(args: &ExportArgs) -> Result<()> {
    let model = super::load_model(&args.model)?;
    let request = request(&model, args)?;
    let format = format(args.format, &args.output);
    if let Some(gltf_format) = gltf_format(format) {
        // glTF is written from the model and the request (morph targets), not from frames.
        if !(args.fps.is_finite() && args.fps > 0.0) {
            anyhow::bail!("--fps must be a positive number, got {}", args.fps);
        }
        let options = GltfOptions {
            format: gltf_format,
            fps: args.fps,
        };
        let summary = facegen_core::export::write_gltf(&args.output, &model, &request, &options)
            .with_context(|| format!("cannot write {}", args.output.display()))?;
        println!(
            "wrote {} keyframes at {} fps, {} vertices, {} morph targets ({}, {} bytes) to {}",
            summary.frames,
            args.fps,
            summary.vertices,
            summary.targets,
            format_name(format),
            summary.bytes,
            args.output.display()
        );
        return Ok(());
    }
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
    let geometry = args
        .geometry
        .as_deref()
        .map(|g| weights::parse("--geometry", g))
        .transpose()?;
    let from = Mix::from_names(model, &style, &expression, geometry.as_deref())?;
    let to =
        if args.to_style.is_some() || args.to_expression.is_some() || args.to_geometry.is_some() {
            let to_style = args
                .to_style
                .as_deref()
                .map(|s| weights::parse("--to-style", s))
                .transpose()?;
            let to_expression = args
                .to_expression
                .as_deref()
                .map(|s| weights::parse("--to-expression", s))
                .transpose()?;
            let to_geometry = args
                .to_geometry
                .as_deref()
                .map(|s| weights::parse("--to-geometry", s))
                .transpose()?;
            // Unchanged parts keep the starting mix; geometry follows the style unless given.
            let target_style = to_style.unwrap_or(style);
            let target_geometry = to_geometry.or(if args.to_style.is_some() {
                None
            } else {
                geometry
            });
            Some(Mix::from_names(
                model,
                &target_style,
                &to_expression.unwrap_or(expression),
                target_geometry.as_deref(),
            )?)
        } else {
            None
        };
    let frames = match args.frames {
        Some(n) if n < 2 => anyhow::bail!("--frames must be at least 2, got {n}"),
        Some(n) => n,
        None => model.default_frames(&from),
    };
    Ok(Synthesis {
        from,
        to,
        frames,
        timing: None,
        head_motion: !args.no_head_motion,
    })
}

/// The format named, or the one the output's extension implies (a folder: obj).
pub fn format(given: Option<FormatArg>, output: &Path) -> FormatArg {
    given.unwrap_or_else(|| match output.extension().and_then(|e| e.to_str()) {
        Some(e) if e.eq_ignore_ascii_case("npy") => FormatArg::Npy,
        Some(e) if e.eq_ignore_ascii_case("glb") => FormatArg::Glb,
        Some(e) if e.eq_ignore_ascii_case("gltf") => FormatArg::Gltf,
        _ => FormatArg::Obj,
    })
}

fn format_name(format: FormatArg) -> &'static str {
    match format {
        FormatArg::Obj => "obj frames",
        FormatArg::Npy => "npy",
        FormatArg::Glb => "glb",
        FormatArg::Gltf => "gltf",
    }
}

/// The glTF container of a glTF format.
fn gltf_format(format: FormatArg) -> Option<GltfFormat> {
    match format {
        FormatArg::Glb => Some(GltfFormat::Glb),
        FormatArg::Gltf => Some(GltfFormat::Gltf),
        FormatArg::Obj | FormatArg::Npy => None,
    }
}

/// Writes synthesized frames in a frame format (obj or npy; glTF is written from the model by
/// [`run`]).
pub fn write(model: &Model, frames: &Frames, format: FormatArg, output: &Path) -> Result<()> {
    match format {
        FormatArg::Obj => facegen_core::export::write_obj_frames(output, model.topology(), frames),
        FormatArg::Npy => facegen_core::export::write_npy(output, frames),
        FormatArg::Glb | FormatArg::Gltf => {
            anyhow::bail!(
                "{} is written from the model and the request, not from frames",
                format_name(format)
            )
        }
    }
    .with_context(|| format!("cannot write {}", output.display()))
}
