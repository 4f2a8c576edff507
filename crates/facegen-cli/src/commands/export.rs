//! `facegen export`: synthesize a sequence for a mix and write it.

use anyhow::{Context, Result};
use facegen_core::export::{ExportOptions, Format};
use facegen_core::{Model, Synthesis};

use crate::cli::ExportArgs;

pub fn run(args: &ExportArgs) -> Result<()> {
    let model = super::load_model(&args.model)?;
    let request = request(&model, args)?;
    let format = args.format.unwrap_or_else(|| Format::of_path(&args.output));
    if matches!(format, Format::Glb | Format::Gltf) && !(args.fps.is_finite() && args.fps > 0.0) {
        anyhow::bail!("--fps must be a positive number, got {}", args.fps);
    }
    let options = ExportOptions {
        format: Some(format),
        fps: args.fps,
    };
    // One dispatch for every format (core's, as the viewer's export button uses it).
    let summary = facegen_core::export::write(&args.output, &model, &request, &options)
        .with_context(|| format!("cannot write {}", args.output.display()))?;
    println!("{summary}");
    Ok(())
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
