//! The whole viewer window (panel and face) of a model file rendered offscreen to a PNG, with the
//! time each step took: how the panel looks and how soon it opens on a large model.
//!
//! ```text
//! cargo run --release -p facegen-viewer --example panel_screenshot -- MODEL OUT.png [SEARCH]
//! ```
//!
//! Loads `MODEL`, builds the viewer's app (the camera framing included) and lays out and renders
//! one 1280 x 900 frame of it (at the apex of the cycle, phase 0.5) through egui's test harness on a headless wgpu device (lavapipe
//! will do). `SEARCH` is typed into the style list's search box first (lists longer than a dozen
//! names have one).

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable as _;
use egui_kittest::wgpu::WgpuTestRenderer;
use facegen_core::Model;
use facegen_viewer::gpu::context::GpuContext;
use facegen_viewer::ui::weights::LONG_LIST;
use facegen_viewer::{ViewOptions, ViewerApp};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let (Some(model), Some(out)) = (args.next(), args.next()) else {
        return Err("usage: panel_screenshot MODEL OUT.png [SEARCH]".into());
    };
    let search = args.next();
    let start = Instant::now();
    let model = Arc::new(Model::load(&PathBuf::from(model))?);
    let loaded = start.elapsed();
    let gpu = GpuContext::headless()?;
    let adapter = gpu.adapter_summary();
    let state = gpu.into_render_state(wgpu::TextureFormat::Rgba8Unorm);
    let app_start = Instant::now();
    let mut options = ViewOptions::new(&model);
    options.playing = false;
    options.phase = 0.5;
    let app = ViewerApp::new(&state, Arc::clone(&model), options);
    let built = app_start.elapsed();
    let mut harness = Harness::builder()
        .with_size(egui::Vec2::new(1280.0, 900.0))
        .with_pixels_per_point(1.0)
        .renderer(WgpuTestRenderer::from_render_state(state))
        .build_ui_state(|ui, app: &mut ViewerApp| app.ui(ui), app);
    harness.run();
    if let Some(text) = search {
        let persons = model.persons().len();
        if persons <= LONG_LIST {
            return Err(format!(
                "the style list has no search box ({persons} names; lists longer than {LONG_LIST} have one)"
            )
            .into());
        }
        // The style search is the panel's first text field.
        let input = harness.get_all_by_role(Role::TextInput).next();
        let input = input.ok_or("no text field in the panel")?;
        input.focus();
        input.type_text(&text);
        harness.run();
    }
    let image = harness.render()?;
    let first = start.elapsed();
    image.save(&out)?;
    println!(
        "{} vertices, {} persons x {} expressions; load {:.2} s, app (framing) {:.2} s, first frame after {:.2} s in all; adapter {adapter}; wrote {out}",
        model.vertex_count(),
        model.persons().len(),
        model.expressions().len(),
        loaded.as_secs_f64(),
        built.as_secs_f64(),
        first.as_secs_f64()
    );
    Ok(())
}
