//! `facegen export`: synthesize a sequence for a mix and write it.

use anyhow::{Context, Result, bail};
use facegen_core::export::{ExportOptions, Format, RigExportOptions, RigFormat, write_rig};
use facegen_core::{Model, Synthesis, frames_for};

use crate::cli::ExportArgs;

pub fn run(args: &ExportArgs) -> Result<()> {
    let model = super::load_model(&args.model)?;
    let (request, fps) = request(&model, args)?;
    if let Some(rig) = &args.rig.path {
        return run_rig(args, rig, &model, &request, fps);
    }
    let format = match args.format.as_deref() {
        Some(name @ ("csv" | "json")) => bail!("--format {name} is a rig export: give --rig RIG"),
        Some(name) => name.parse::<Format>().map_err(anyhow::Error::msg)?,
        None => Format::of_path(&args.output),
    };
    let options = ExportOptions {
        format: Some(format),
        fps,
        units: args.units,
        normals: !args.no_normals,
        max_targets: args.max_targets.map(|n| n as usize),
    };
    // One dispatch for every format (core's, as the viewer's export button uses it).
    let summary = facegen_core::export::write(&args.output, &model, &request, &options)
        .with_context(|| format!("cannot write {}", args.output.display()))?;
    println!("{summary}");
    Ok(())
}

/// `--rig`: fit the rig's weights to the synthesized motion and write them.
fn run_rig(
    args: &ExportArgs,
    rig_path: &std::path::Path,
    model: &Model,
    request: &Synthesis,
    fps: f32,
) -> Result<()> {
    let format = match args.format.as_deref() {
        Some(name) => RigFormat::from_name(name).with_context(|| {
            format!("--format {name} is not a rig export: with --rig write csv, json, glb or gltf")
        })?,
        None => RigFormat::of_path(&args.output).with_context(|| {
            format!(
                "{}: with --rig the output is .csv (Live Link Face), .json, .glb or .gltf",
                args.output.display()
            )
        })?,
    };
    if args.units.is_some() {
        bail!(
            "--units does not apply to rig exports: glTF is written in metres where the units are known, json in the rig's units"
        );
    }
    let (driver, arkit) = super::rig::load(rig_path, &args.rig, model)?;
    if format == RigFormat::Csv && !arkit.unmapped.is_empty() {
        println!(
            "{} rig shapes make no ARKit column (left out of the csv): {}",
            arkit.unmapped.len(),
            arkit.unmapped.join(", ")
        );
    }
    let options = RigExportOptions {
        format: Some(format),
        fps,
        normals: !args.no_normals,
    };
    let summary = write_rig(&args.output, model, request, &driver, &arkit, &options)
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
