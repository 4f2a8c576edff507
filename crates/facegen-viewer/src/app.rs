//! The viewer app: the control panel on the left and the face ([`FaceView`]) on the right, in
//! any egui `Ui` (eframe's window, [`crate::window`], or a test's harness).

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use facegen_core::Model;

use crate::gpu::context;
use crate::state::{ViewOptions, ViewerState};
use crate::ui::FrameStats;
use crate::ui::panel::{ExportUi, panel_ui};
use crate::ui::rig::RigUi;
use crate::widget::FaceView;

/// The viewer app.
pub struct ViewerApp {
    /// What the panel edits and the face view shows.
    pub state: ViewerState,
    /// The panel's export box.
    pub export: ExportUi,
    /// The panel's rig section.
    pub rig: RigUi,
    /// Where the face was drawn in the last frame (points).
    pub viewport: Option<egui::Rect>,
    stats: FrameStats,
    last_frame: Option<Instant>,
    adapter: String,
    /// Samples per pixel of the face image (`facegen view --samples`).
    samples: Option<u32>,
    /// Close after this many frames (scripted checks), logging the time between frames.
    pub(crate) exit_after: Option<usize>,
    pub(crate) frame_log: Arc<Mutex<Vec<Duration>>>,
}

impl ViewerApp {
    /// The app on `render_state` (eframe's, or a test's): the face view's GPU resources live
    /// there ([`FaceView::install`]).
    #[must_use]
    pub fn new(
        render_state: &egui_wgpu::RenderState,
        model: Arc<Model>,
        options: ViewOptions,
    ) -> Self {
        FaceView::install(render_state);
        let samples = options.samples;
        Self {
            state: ViewerState::new(model, options),
            export: ExportUi::default(),
            rig: RigUi::default(),
            viewport: None,
            stats: FrameStats::default(),
            last_frame: None,
            adapter: context::adapter_summary(&render_state.adapter),
            samples,
            exit_after: None,
            frame_log: Arc::default(),
        }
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
            let state = &mut self.state;
            let view = FaceView::of_animation(&state.animation)
                .phase(state.playback.tau)
                .shading(state.shading(self.samples))
                .camera(&mut state.camera);
            self.viewport = Some(ui.add(view).rect);
        });
        if self.state.playback.playing {
            ui.ctx().request_repaint();
        } else {
            // Frame time stays meaningful when nothing moves.
            self.last_frame = None;
        }
    }
}
