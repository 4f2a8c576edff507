//! `facegen export`: synthesize a sequence for a mix and write it.

use std::path::Path;

use anyhow::{Context, Result};
use facegen_core::export::{GltfFormat, GltfOptions};
use facegen_core::{Frames, Model, Synthesis};

use crate::cli::{ExportArgs, FormatArg};

pub fn run(args: &ExportArgs) -> Result<()> {
    let model = super::load_model(&args.model)?;
    let request = request(&model, args)?;
    let format = format(args.format, &args.output);
    let written = write_request(&model, &request, format, args.fps, &args.output)?;
    println!("{written}");
    Ok(())
}

/// Writes the sequence `request` describes to `output` in `format`, and says what was written:
/// the one place the command dispatches on formats. glTF is written from the model and the
/// request (morph targets and their weights' animation), obj and npy from synthesized frames.
fn write_request(
    model: &Model,
    request: &Synthesis,
    format: FormatArg,
    fps: f32,
    output: &Path,
) -> Result<String> {
    let gltf_format = match format {
        FormatArg::Glb => GltfFormat::Glb,
        FormatArg::Gltf => GltfFormat::Gltf,
        FormatArg::Obj | FormatArg::Npy => {
            let frames = model.synthesize(request).context("synthesis failed")?;
            write(model, &frames, format, output)?;
            return Ok(format!(
                "wrote {} frames of {} vertices ({}) to {}",
                frames.count,
                frames.vertex_count,
                format_name(format),
                output.display()
            ));
        }
    };
    if !(fps.is_finite() && fps > 0.0) {
        anyhow::bail!("--fps must be a positive number, got {fps}");
    }
    let options = GltfOptions {
        format: gltf_format,
        fps,
    };
    let summary = facegen_core::export::write_gltf(output, model, request, &options)
        .with_context(|| format!("cannot write {}", output.display()))?;
    Ok(format!(
        "wrote {} keyframes at {fps} fps, {} vertices, {} morph targets ({}, {} bytes) to {}",
        summary.frames,
        summary.vertices,
        summary.targets,
        format_name(format),
        summary.bytes,
        output.display()
    ))
}

/// The synthesis request the options describe.
pub fn request(model: &Model, args: &ExportArgs) -> Result<Synthesis> {
    let (from, to) = args.mix.mixes(model)?;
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

/// Writes synthesized frames in a frame format (obj or npy; glTF is written from the model by
/// [`write_request`]).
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
