//! The whole viewer window (panel and face) rendered offscreen to a PNG, through
//! `egui_kittest` and wgpu (lavapipe will do): the pictures in `docs/`.
//!
//! ```text
//! cargo run -p facegen-viewer --example window_picture -- MODEL OUT.png \
//!     [--rig RIG] [--cell PERSON,EXPRESSION] [--phase TAU] [--size WxH] [--hide SECTION]... \
//!     [--export PATH]
//! ```
//!
//! `--hide` folds a panel section by its header (e.g. `Timings`); `--export` fills the export
//! box's path (it writes nothing).

use std::path::PathBuf;
use std::sync::Arc;

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable as _;
use egui_kittest::wgpu::WgpuTestRenderer;
use facegen_core::rig::arkit::ArkitMap;
use facegen_core::rig::{Rig, RigDriver, RigOptions};
use facegen_core::{Mix, Model};
use facegen_viewer::gpu::context::GpuContext;
use facegen_viewer::{ViewOptions, ViewerApp, ViewerRig, parse_size};

struct Args {
    model: PathBuf,
    out: PathBuf,
    rig: Option<PathBuf>,
    cell: Option<(String, String)>,
    phase: f64,
    size: [u32; 2],
    hide: Vec<String>,
    export: Option<String>,
}

fn parse() -> Result<Args, String> {
    let usage = "usage: window_picture MODEL OUT.png [--rig RIG] [--cell PERSON,EXPRESSION] \
                 [--phase TAU] [--size WxH] [--hide SECTION]... [--export PATH]";
    let mut positional = Vec::new();
    let mut args = Args {
        model: PathBuf::new(),
        out: PathBuf::new(),
        rig: None,
        cell: None,
        phase: 0.45,
        size: [1280, 800],
        hide: Vec::new(),
        export: None,
    };
    let mut it = std::env::args().skip(1);
    while let Some(a) = it.next() {
        let mut value = || {
            it.next()
                .ok_or_else(|| format!("{a} needs a value; {usage}"))
        };
        match a.as_str() {
            "--rig" => args.rig = Some(value()?.into()),
            "--cell" => {
                let v = value()?;
                let (p, e) = v.split_once(',').ok_or(format!("--cell {v}: {usage}"))?;
                args.cell = Some((p.to_owned(), e.to_owned()));
            }
            "--phase" => {
                let v = value()?;
                args.phase = v
                    .parse()
                    .map_err(|_| format!("--phase {v}: not a number"))?;
            }
            "--size" => args.size = parse_size(&value()?).map_err(|e| e.to_string())?,
            "--hide" => args.hide.push(value()?),
            "--export" => args.export = Some(value()?),
            _ if a.starts_with("--") => return Err(format!("unknown option {a}; {usage}")),
            _ => positional.push(PathBuf::from(a)),
        }
    }
    let [model, out] = <[PathBuf; 2]>::try_from(positional).map_err(|_| usage.to_owned())?;
    (args.model, args.out) = (model, out);
    Ok(args)
}

fn run() -> Result<String, Box<dyn std::error::Error>> {
    let args = parse()?;
    let model = Arc::new(Model::load(&args.model)?);
    let mut options = ViewOptions::new(&model);
    options.playing = false;
    options.phase = args.phase;
    if let Some((person, expression)) = &args.cell {
        let find = |names: &[String], name: &str| {
            names
                .iter()
                .position(|n| n == name)
                .ok_or_else(|| format!("no {name} in the model (it has {})", names.join(", ")))
        };
        let p = find(model.persons(), person)?;
        let e = find(model.expressions(), expression)?;
        options.mix = Mix::cell(&model, p, e);
    }
    if let Some(path) = &args.rig {
        let driver = RigDriver::new(Rig::read(path)?, &model, RigOptions::default())?;
        let arkit = ArkitMap::new(&driver.rig.names, &std::collections::BTreeMap::new())?;
        options.rig = Some(ViewerRig::new(driver, arkit));
    }
    let ctx = GpuContext::headless()?;
    let adapter = ctx.adapter_summary();
    let state = ctx.into_render_state(wgpu::TextureFormat::Rgba8Unorm);
    let app = ViewerApp::new(&state, Arc::clone(&model), options);
    let [w, h] = args.size.map(|x| x as f32);
    let mut harness = Harness::builder()
        .with_size(egui::Vec2::new(w, h))
        .with_pixels_per_point(1.0)
        .renderer(WgpuTestRenderer::from_render_state(state))
        .build_ui_state(|ui, app: &mut ViewerApp| app.ui(ui), app);
    harness.state_mut().state.wait_for_rig();
    harness.run();
    if let Some(path) = &args.export {
        harness.state_mut().export.path.clone_from(path);
        harness.run();
    }
    for section in &args.hide {
        harness.get_by_label(section).click();
        harness.run();
    }
    // No pointer in the picture.
    harness.event(egui::Event::PointerGone);
    harness.run();
    let image = harness.render()?;
    let mut png = Vec::new();
    // The smallest file the encoder makes: these go into the repository.
    let encoder = image::codecs::png::PngEncoder::new_with_quality(
        &mut png,
        image::codecs::png::CompressionType::Best,
        image::codecs::png::FilterType::Adaptive,
    );
    image::ImageEncoder::write_image(
        encoder,
        image.as_raw(),
        image.width(),
        image.height(),
        image::ExtendedColorType::Rgba8,
    )?;
    facegen_core::fs::write_atomically(&args.out, |w| w.write_all(&png))?;
    Ok(format!(
        "wrote {} ({}x{}, {adapter})",
        args.out.display(),
        image.width(),
        image.height()
    ))
}

fn main() -> std::process::ExitCode {
    match run() {
        Ok(line) => {
            println!("{line}");
            std::process::ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("Error: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}
