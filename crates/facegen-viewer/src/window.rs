//! The viewer window: [`ViewerApp`] in an eframe window (feature `window`).

use std::sync::{Arc, Mutex};
use std::time::Duration;

use facegen_core::Model;

use crate::app::ViewerApp;
use crate::gpu::context;
use crate::headless::Timing;
use crate::state::ViewOptions;
use crate::{Error, Result};

impl eframe::App for ViewerApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        ViewerApp::ui(self, ui);
    }
}

/// Opens the viewer window (blocks until it is closed). With `exit_after`, the window closes
/// itself after that many frames and the time between frames is returned.
pub fn run_window(
    model: Arc<Model>,
    options: ViewOptions,
    exit_after: Option<usize>,
) -> Result<Option<Timing>> {
    let frame_log: Arc<Mutex<Vec<Duration>>> = Arc::default();
    let log = Arc::clone(&frame_log);
    let mut setup = egui_wgpu::WgpuSetupCreateNew::without_display_handle();
    setup.device_descriptor = Arc::new(context::device_descriptor);
    let native = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("facegen viewer")
            .with_inner_size([1280.0, 800.0]),
        renderer: eframe::Renderer::Wgpu,
        multisampling: 0,
        depth_buffer: 0,
        wgpu_options: egui_wgpu::WgpuConfiguration {
            wgpu_setup: egui_wgpu::WgpuSetup::CreateNew(setup),
            ..Default::default()
        },
        ..Default::default()
    };
    eframe::run_native(
        "facegen viewer",
        native,
        Box::new(move |cc| {
            let render_state = cc
                .wgpu_render_state
                .as_ref()
                .ok_or("eframe started without wgpu")?;
            let mut app = ViewerApp::new(render_state, model, options);
            if exit_after.is_some() {
                // Keep the frames coming (and timed) even when paused.
                app.state.playback.playing = true;
            }
            app.exit_after = exit_after;
            app.frame_log = log;
            Ok(Box::new(app))
        }),
    )
    .map_err(|e| Error::Window(e.to_string()))?;
    let log = frame_log
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    Ok(exit_after.map(|_| Timing::of(&log)))
}
