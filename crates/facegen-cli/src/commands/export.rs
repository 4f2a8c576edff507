//! `facegen export`: synthesize a sequence for a mix and write it.

use anyhow::{Context, Result};
use facegen_core::export::{ExportOptions, Format};
use facegen_core::synthesize::frames_for;
use facegen_core::{Model, Synthesis};

use crate::cli::ExportArgs;

pub fn run(args: &ExportArgs) -> Result<()> {
    let model = super::load_model(&args.model)?;
    let (request, fps) = request(&model, args)?;
    let format = args.format.unwrap_or_else(|| Format::of_path(&args.output));
    let options = ExportOptions {
        format: Some(format),
        fps,
        units: args.units,
    };
    // One dispatch for every format (core's, as the viewer's export button uses it).
    let summary = facegen_core::export::write(&args.output, &model, &request, &options)
        .with_context(|| format!("cannot write {}", args.output.display()))?;
    println!("{summary}");
    Ok(())
}

/// The synthesis request the options describe, and the rate its frames play at: `--fps`, or
/// the mix's own ([`Model::default_fps`]). The frame count is `--frames`, or `--seconds` at
/// that rate, or the mix's length at that rate ([`Model::frames_at`]).
pub fn request(model: &Model, args: &ExportArgs) -> Result<(Synthesis, f32)> {
    let (from, to) = args.mix.mixes(model)?;
    let fps = match args.fps {
        Some(f) if !(f.is_finite() && f > 0.0) => {
            anyhow::bail!("--fps must be a positive number, got {f}")
        }
        Some(f) => f,
        None => model.default_fps(&from),
    };
    let frames = match (args.frames, args.seconds) {
        (Some(n), _) if n < 2 => anyhow::bail!("--frames must be at least 2, got {n}"),
        (Some(n), _) => n,
        (None, Some(s)) if !(s.is_finite() && s > 0.0) => {
            anyhow::bail!("--seconds must be a positive number, got {s}")
        }
        (None, Some(s)) => frames_for(s, fps),
        (None, None) => model.frames_at(&from, fps),
    };
    let request = Synthesis {
        from,
        to,
        frames,
        timing: None,
        head_motion: !args.no_head_motion,
    };
    Ok((request, fps))
}
