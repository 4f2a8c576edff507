//! `facegen view`: the live viewer window, or offscreen `--screenshot` / `--bench`.

use std::io::IsTerminal as _;
use std::sync::Arc;

use anyhow::{Context, Result, bail};
use facegen_core::Model;
use facegen_viewer::headless::Timing;
use facegen_viewer::{ViewOptions, ViewerRig};

use crate::cli::ViewArgs;

pub fn run(args: &ViewArgs) -> Result<()> {
    let model = Arc::new(super::load_model(&args.model)?);
    let offscreen = args.screenshot.is_some() || args.bench;
    let mut options = options(&model, args, offscreen)?;
    if args.frames == Some(0) {
        bail!("--frames must be at least 1");
    }
    // A bad rig is an error before any window or device opens.
    if let Some(path) = &args.rig.path {
        let (driver, arkit) = super::rig::load(path, &args.rig, &model)?;
        if offscreen {
            // Its curves are drawn in the window's panel; offscreen images show the face.
            println!(
                "(--screenshot and --bench draw the face only: the rig's curves are in the window's panel)"
            );
        } else {
            options.rig = Some(ViewerRig::new(driver, arkit));
        }
    }
    if let Some(path) = &args.screenshot {
        let size = facegen_viewer::parse_size(&args.size)?;
        let adapter = facegen_viewer::screenshot(model, options, size, path)
            .with_context(|| format!("cannot render the screenshot {}", path.display()))?;
        println!(
            "wrote {} ({}x{}, {adapter})",
            path.display(),
            size[0],
            size[1]
        );
    } else if args.bench {
        let size = facegen_viewer::parse_size(&args.size)?;
        let frames = args.frames.unwrap_or(300);
        let report =
            facegen_viewer::bench(model, options, size, frames).context("benchmark failed")?;
        println!("{report}");
    } else if let Some(timing) = open_window(model, options, args.frames)? {
        println!(
            "window: {} frames, mean {:.3} ms, p95 {:.3} ms between frames, {:.1} fps",
            timing.count,
            timing.mean_ms,
            timing.p95_ms,
            1e3 / timing.mean_ms
        );
    }
    Ok(())
}

/// The viewer's start-up settings from the options (defaults: the first person performing the
/// first expression; offscreen at phase 0.5, in the window playing from 0).
fn options(model: &Model, args: &ViewArgs, offscreen: bool) -> Result<ViewOptions> {
    let mut options = ViewOptions::new(model);
    (options.mix, options.to) = args.mix.mixes(model)?;
    if let Some(p) = args.phase {
        if !(0.0..=1.0).contains(&p) {
            bail!("--phase must be in [0, 1] (normalized time, neutral 0 to neutral 1), got {p}");
        }
        options.phase = p;
        options.playing = false;
    } else if offscreen {
        options.phase = 0.5;
    }
    options.head_motion = !args.no_head_motion;
    options.colormap = args.colormap;
    options.wireframe = args.wireframe;
    if let Some(n) = args.samples.filter(|n| ![1, 4].contains(n)) {
        bail!("--samples must be 1 or 4, got {n}");
    }
    options.samples = args.samples;
    if !(args.zoom.is_finite() && args.zoom > 0.0) {
        bail!("--zoom must be a positive number, got {}", args.zoom);
    }
    options.zoom = args.zoom;
    Ok(options)
}

/// Opens the viewer window (blocks until it is closed).
pub fn open_window(
    model: Arc<Model>,
    options: ViewOptions,
    frames: Option<usize>,
) -> Result<Option<Timing>> {
    facegen_viewer::run_window(model, options, frames).context("the viewer failed")
}

/// The end of `facegen demo`: open the viewer when there is a display (and a person at a
/// terminal, not CI); the demo has already printed how to open it later.
pub fn after_demo(model: Model) {
    let has = |var: &str| std::env::var_os(var).is_some_and(|v| !v.is_empty());
    let display = has("DISPLAY") || has("WAYLAND_DISPLAY");
    let interactive = !has("CI") && std::io::stdout().is_terminal();
    // The commands to open it later are in the demo's "next:" block.
    if display && interactive {
        println!("opening the viewer (close the window to finish)");
        let options = ViewOptions::new(&model);
        if let Err(e) = open_window(Arc::new(model), options, None) {
            eprintln!(
                "the viewer could not open: {e:#} (open it later with the view command above)"
            );
        }
    }
}
