//! The window: an eframe app with the control panel on the left and the face on the right.

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use facegen_core::Model;

use crate::gpu::context;
use crate::gpu::renderer::FaceRenderer;
use crate::headless::Timing;
use crate::state::{ViewOptions, ViewerState};
use crate::ui::FrameStats;
use crate::ui::panel::{ExportUi, panel_ui};
use crate::ui::rig::RigUi;
use crate::ui::viewport::{ViewerResources, viewport_ui};
use crate::{Error, Result};

/// The viewer app.
pub struct ViewerApp {
    pub state: ViewerState,
    pub export: ExportUi,
    pub rig: RigUi,
    /// Where the face was drawn in the last frame (points).
    pub viewport: Option<egui::Rect>,
    stats: FrameStats,
    last_frame: Option<Instant>,
    adapter: String,
    render_state: egui_wgpu::RenderState,
    /// Close after this many frames (scripted checks), logging the time between frames.
    exit_after: Option<usize>,
    frame_log: Arc<Mutex<Vec<Duration>>>,
}

impl ViewerApp {
    /// Builds the GPU side in `render_state` (eframe's, or a test's) and the state.
    pub fn new(
        render_state: &egui_wgpu::RenderState,
        model: Arc<Model>,
        options: ViewOptions,
    ) -> Result<Self> {
        let renderer = FaceRenderer::new(
            &render_state.device,
            &model,
            context::live_samples(&render_state.adapter, options.samples),
        )?;
        let resources =
            ViewerResources::new(&render_state.device, renderer, render_state.target_format)?;
        render_state
            .renderer
            .write()
            .callback_resources
            .insert(resources);
        Ok(Self {
            state: ViewerState::new(model, options),
            export: ExportUi::default(),
            rig: RigUi::default(),
            viewport: None,
            stats: FrameStats::default(),
            last_frame: None,
            adapter: context::adapter_summary(&render_state.adapter),
            render_state: render_state.clone(),
            exit_after: None,
            frame_log: Arc::default(),
        })
    }

    /// One frame of the whole UI (what `eframe::App::ui` runs; tests call it directly).
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        let now = Instant::now();
        if let Some(last) = self.last_frame {
            let dt = now.duration_since(last).as_secs_f64();
            self.stats.record(dt);
            if let Some(n) = self.exit_after {
                let mut log = self
                    .frame_log
                    .lock()
                    .unwrap_or_else(std::sync::PoisonError::into_inner);
                log.push(now.duration_since(last));
                if log.len() >= n {
                    ui.ctx().send_viewport_cmd(egui::ViewportCommand::Close);
                }
            }
            // A stalled frame (window moved, breakpoint) does not jump the animation.
            self.state
                .playback
                .advance(dt.min(0.1), self.state.animation.duration_secs());
        }
        self.last_frame = Some(now);
        if self.state.update_rig() {
            // A fit runs (or waits its turn) on another thread: look again soon.
            ui.ctx().request_repaint_after(Duration::from_millis(50));
        }

        egui::Panel::left("controls")
            .default_size(320.0)
            .resizable(true)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| {
                    panel_ui(
                        ui,
                        &mut self.state,
                        &mut self.export,
                        &mut self.rig,
                        &self.stats,
                        &self.adapter,
                    );
                });
            });
        egui::CentralPanel::no_frame().show(ui, |ui| {
            self.viewport = Some(viewport_ui(ui, &mut self.state));
            let (error, fallback) = self
                .render_state
                .renderer
                .read()
                .callback_resources
                .get::<ViewerResources>()
                .map_or((None, None), |r| {
                    (
                        r.error.clone(),
                        r.renderer.cpu_fallback().map(str::to_owned),
                    )
                });
            if let Some(e) = error {
                ui.colored_label(ui.visuals().error_fg_color, e);
            }
            if let Some(note) = fallback {
                ui.colored_label(ui.visuals().warn_fg_color, note);
            }
        });
        if self.state.playback.playing {
            ui.ctx().request_repaint();
        } else {
            // Frame time stays meaningful when nothing moves.
            self.last_frame = None;
        }
    }
}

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
            let mut app = ViewerApp::new(render_state, model, options)?;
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
