//! [`FaceView`]: the face in any egui `Ui`, drawn by the GPU through egui-wgpu's paint
//! callback. The viewer window is built on it; an app shows a face with its own controls the same
//! way.
//!
//! ```no_run
//! # use std::sync::Arc;
//! use facegen_core::{Mix, Model};
//! use facegen_viewer::FaceView;
//!
//! // Once, when the app starts (eframe: `CreationContext::wgpu_render_state`): the views keep
//! // their GPU resources with egui-wgpu's renderer.
//! fn start(render_state: &egui_wgpu::RenderState) {
//!     FaceView::install(render_state);
//! }
//!
//! // Every frame, in any Ui: the first person's first expression, playing on the view's clock.
//! fn show(ui: &mut egui::Ui, model: &Arc<Model>) {
//!     let mix = Mix::cell(model, 0, 0);
//!     ui.add(FaceView::of_mix(model, &mix, None));
//! }
//! ```
//!
//! **Per frame** the CPU computes the kernel weights and the head pose of the phase shown (a few
//! hundred floats, [`Animation::frame`]); `prepare` (before egui's render pass) runs the compute
//! passes and draws the face into the view's offscreen image ([`FaceRenderer::encode_frame`],
//! the same call the headless modes make), and `paint` (inside egui's render pass) shows that
//! image in the view's rectangle. **When the mix changes** the view specialises the model to it
//! once on the CPU ([`Animation::new`]) and uploads the coefficients once.
//!
//! Each view keeps its GPU resources (buffers, pipelines, the image) under its egui `Id` in
//! egui-wgpu's callback resources, so any number of views can show different models or mixes.
//! They are built on the view's first frame and rebuilt when its model or sample count changes.
//! [`FaceView::release`] frees them for a view that is gone.

use std::collections::HashMap;
use std::sync::{Arc, Mutex, PoisonError};

use egui::{Id, IdSalt, PointerButton, Response, Sense, Ui, Widget};
use egui_wgpu::{CallbackResources, CallbackTrait, ScreenDescriptor};
use facegen_core::{Mix, Model};

use crate::animation::Animation;
use crate::gpu::buffers::BlitParams;
use crate::gpu::context;
use crate::gpu::pipelines::BlitPipeline;
use crate::gpu::renderer::FaceRenderer;
use crate::gpu::target::RenderTarget;
use crate::scene::{Camera, Frame, Shading};
use crate::state::Playback;

/// What the view shows: a mix (or a transition) it specialises itself, or an [`Animation`] the
/// app keeps.
enum Source<'a> {
    Mix {
        model: &'a Arc<Model>,
        from: &'a Mix,
        to: Option<&'a Mix>,
    },
    Animation(&'a Animation),
}

/// When in the cycle the face is shown.
enum Time<'a> {
    /// A fixed normalized time `tau` in [0, 1].
    Phase(f64),
    /// The app's clock, advanced by the view by the frame's time.
    Clock(&'a mut Playback),
    /// The view's own clock: playing, looping, at the training frame rate.
    Own,
}

/// A face shown in a `Ui`: a mix or a transition at a phase or on a clock, with an orbit camera
/// (drag to turn, right- or shift-drag to pan, scroll or pinch to zoom, double-click to reset)
/// and [`Shading`] options. Build one per frame and `Ui::add` it; see the
/// [module docs](self) for the one-time [`FaceView::install`].
pub struct FaceView<'a> {
    source: Source<'a>,
    time: Time<'a>,
    camera: Option<&'a mut Camera>,
    shading: Shading,
    size: Option<egui::Vec2>,
    id_salt: IdSalt,
}

impl<'a> FaceView<'a> {
    /// Registers the views' GPU resources with egui-wgpu's renderer (eframe's
    /// `CreationContext::wgpu_render_state`, or a test's). Call it once; calling it again does
    /// nothing.
    pub fn install(render_state: &egui_wgpu::RenderState) {
        let mut renderer = render_state.renderer.write();
        if renderer.callback_resources.get::<Views>().is_none() {
            renderer.callback_resources.insert(Views {
                target_format: render_state.target_format,
                default_samples: context::live_samples(&render_state.adapter, None),
                by_id: HashMap::new(),
            });
        }
    }

    /// Frees the GPU resources of the view with `id` (the `Response::id` it returned), when the
    /// app will not show it again.
    pub fn release(render_state: &egui_wgpu::RenderState, id: Id) {
        if let Some(views) = render_state
            .renderer
            .write()
            .callback_resources
            .get_mut::<Views>()
        {
            views.by_id.remove(&id);
        }
    }

    /// `model` performing the mix `from`, moving to `to` over one cycle (a transition, Fig. 6,
    /// or a geometry morph, Eq. 18) when given. The view specialises the model to the mix when it
    /// first sees it or it changes.
    #[must_use]
    pub fn of_mix(model: &'a Arc<Model>, from: &'a Mix, to: Option<&'a Mix>) -> Self {
        Self::with_source(Source::Mix { model, from, to })
    }

    /// The animation the app keeps (its mix already specialised, as the viewer app does).
    #[must_use]
    pub fn of_animation(animation: &'a Animation) -> Self {
        Self::with_source(Source::Animation(animation))
    }

    fn with_source(source: Source<'a>) -> Self {
        Self {
            source,
            time: Time::Own,
            camera: None,
            shading: Shading::default(),
            size: None,
            id_salt: IdSalt::new("facegen face view"),
        }
    }

    /// Shows normalized time `tau` in [0, 1] of the cycle (clamped).
    #[must_use]
    pub fn phase(mut self, tau: f64) -> Self {
        self.time = Time::Phase(tau.clamp(0.0, 1.0));
        self
    }

    /// Plays on the app's clock: the view advances `playback` by the frame's time and keeps
    /// repainting while it plays.
    #[must_use]
    pub fn clock(mut self, playback: &'a mut Playback) -> Self {
        self.time = Time::Clock(playback);
        self
    }

    /// Uses the app's camera (mouse input moves it). Without one the view frames the face
    /// itself on its first frame and keeps its own camera.
    #[must_use]
    pub fn camera(mut self, camera: &'a mut Camera) -> Self {
        self.camera = Some(camera);
        self
    }

    /// How the face is drawn.
    #[must_use]
    pub fn shading(mut self, shading: Shading) -> Self {
        self.shading = shading;
        self
    }

    /// The view's size in points (default: all the space the `Ui` has left).
    #[must_use]
    pub fn size(mut self, size: egui::Vec2) -> Self {
        self.size = Some(size);
        self
    }

    /// Tells views in the same `Ui` apart (each keeps its camera, clock and GPU resources).
    #[must_use]
    pub fn id_salt(mut self, salt: impl egui::AsIdSalt) -> Self {
        self.id_salt = IdSalt::new(salt);
        self
    }
}

/// What a view keeps between frames (egui's memory, under its id).
#[derive(Clone, Default)]
struct Memory {
    /// The mix of [`Source::Mix`], specialised.
    animation: Option<Animation>,
    camera: Option<Camera>,
    playback: Option<Playback>,
    /// (coefficient generation, largest displacement over the cycle).
    colormap_max: Option<(u64, f32)>,
    /// What the GPU side said about the last frame.
    status: Arc<Mutex<Status>>,
}

#[derive(Default)]
struct Status {
    error: Option<String>,
    cpu_fallback: Option<String>,
}

impl Widget for FaceView<'_> {
    fn ui(self, ui: &mut Ui) -> Response {
        let size = self.size.unwrap_or_else(|| ui.available_size());
        let (rect, response) = ui.allocate_exact_size(size, Sense::click_and_drag());
        let id = ui.make_persistent_id(self.id_salt);
        let mut memory: Memory = ui.data(|d| d.get_temp(id)).unwrap_or_default();

        let animation = match self.source {
            Source::Animation(a) => a,
            Source::Mix { model, from, to } => {
                let to = to.filter(|t| *t != from);
                let current = memory.animation.as_ref().is_some_and(|a| {
                    Arc::ptr_eq(a.model(), model) && a.from() == from && a.to() == to
                });
                if !current {
                    memory.animation =
                        Some(Animation::new(Arc::clone(model), from.clone(), to.cloned()));
                }
                memory.animation.as_ref().expect("just set")
            }
        };

        let camera = match self.camera {
            Some(camera) => camera,
            None => memory
                .camera
                .get_or_insert_with(|| Camera::framing(animation)),
        };
        camera_input(ui, &response, rect, camera);

        let dt = f64::from(ui.input(|i| i.stable_dt));
        let tau = match self.time {
            Time::Phase(tau) => tau,
            Time::Clock(playback) => advance(ui, playback, dt, animation),
            Time::Own => {
                let playback = memory.playback.get_or_insert(Playback {
                    tau: 0.0,
                    playing: true,
                    speed: 1.0,
                    looping: true,
                });
                advance(ui, playback, dt, animation)
            }
        };

        let generation = animation.coefficients().generation;
        let colormap_max = match (self.shading.colormap_max, memory.colormap_max) {
            (Some(max), _) => max,
            (None, Some((g, max))) if g == generation => max,
            (None, _) => {
                let max = animation.max_displacement().max(1e-6);
                memory.colormap_max = Some((generation, max));
                max
            }
        };
        let shading = Shading {
            colormap_max: Some(colormap_max),
            ..self.shading
        };
        let frame = Frame::of(animation, tau, *camera, &shading);
        let ppp = ui.ctx().pixels_per_point();
        let pixels = [
            ((rect.width() * ppp).round() as u32).max(1),
            ((rect.height() * ppp).round() as u32).max(1),
        ];
        ui.painter().add(egui_wgpu::Callback::new_paint_callback(
            rect,
            FaceCallback {
                id,
                model: Arc::clone(animation.model()),
                samples: self.shading.samples,
                frame,
                size: pixels,
                status: Arc::clone(&memory.status),
            },
        ));

        // What the GPU side said about the last frame, over the view.
        let notes = {
            let s = memory.status.lock().unwrap_or_else(PoisonError::into_inner);
            [
                s.error.clone().map(|e| (e, ui.visuals().error_fg_color)),
                s.cpu_fallback
                    .clone()
                    .map(|n| (n, ui.visuals().warn_fg_color)),
            ]
        };
        if notes.iter().any(Option::is_some) {
            ui.scope_builder(egui::UiBuilder::new().max_rect(rect.shrink(6.0)), |ui| {
                for (text, color) in notes.into_iter().flatten() {
                    ui.colored_label(color, text);
                }
            });
        }

        ui.data_mut(|d| d.insert_temp(id, memory));
        response
    }
}

/// Mouse and touch input over the view moves the camera.
fn camera_input(ui: &Ui, response: &Response, rect: egui::Rect, camera: &mut Camera) {
    let shift = ui.input(|i| i.modifiers.shift);
    let delta = response.drag_delta();
    if response.dragged_by(PointerButton::Secondary)
        || response.dragged_by(PointerButton::Middle)
        || (shift && response.dragged_by(PointerButton::Primary))
    {
        camera.pan(delta.x, delta.y, rect.width(), rect.height());
    } else if response.dragged_by(PointerButton::Primary) {
        camera.orbit(delta.x, delta.y);
    }
    if response.hovered() {
        let (scroll, pinch) = ui.input(|i| (i.smooth_scroll_delta.y, i.zoom_delta()));
        if scroll != 0.0 {
            camera.zoom((-scroll * 0.002).exp());
        }
        if (pinch - 1.0).abs() > f32::EPSILON {
            camera.zoom(1.0 / pinch);
        }
    }
    if response.double_clicked() {
        camera.reset();
    }
}

/// Advances `playback` by `dt` seconds through `animation`'s cycle; keeps frames coming while it
/// plays. Returns the time to show.
fn advance(ui: &Ui, playback: &mut Playback, dt: f64, animation: &Animation) -> f64 {
    // A stalled frame (window moved, breakpoint) does not jump the animation.
    playback.advance(dt.min(0.1), animation.duration_secs());
    if playback.playing {
        ui.ctx().request_repaint();
    }
    playback.tau
}

/// Every view's GPU resources, by view id, in egui-wgpu's callback resources.
struct Views {
    target_format: wgpu::TextureFormat,
    default_samples: u32,
    by_id: HashMap<Id, ViewResources>,
}

/// One view's GPU resources: the face renderer of its model and the image it draws into.
struct ViewResources {
    model: Arc<Model>,
    renderer: FaceRenderer,
    blit: BlitPipeline,
    blit_params: wgpu::Buffer,
    target: Option<(RenderTarget, wgpu::BindGroup)>,
    /// Whether the last frame drew (the image is shown only then).
    drawn: bool,
}

impl ViewResources {
    fn new(
        device: &wgpu::Device,
        model: Arc<Model>,
        samples: u32,
        target_format: wgpu::TextureFormat,
    ) -> crate::Result<Self> {
        use wgpu::util::DeviceExt as _;
        let renderer = FaceRenderer::new(device, &model, samples)?;
        let blit_params = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("blit params"),
            contents: bytemuck::bytes_of(&BlitParams {
                decode_srgb: u32::from(target_format.is_srgb()),
                pad: [0; 3],
            }),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        Ok(Self {
            model,
            renderer,
            blit: BlitPipeline::new(device, target_format)?,
            blit_params,
            target: None,
            drawn: false,
        })
    }

    fn draw(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        size: [u32; 2],
        frame: &Frame,
    ) -> crate::Result<()> {
        if self.target.as_ref().is_none_or(|(t, _)| t.size != size) {
            let target = RenderTarget::new(device, size, self.renderer.samples())?;
            let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("blit"),
                layout: &self.blit.layout,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: wgpu::BindingResource::TextureView(&target.color_view),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: wgpu::BindingResource::Sampler(&self.blit.sampler),
                    },
                    wgpu::BindGroupEntry {
                        binding: 2,
                        resource: self.blit_params.as_entire_binding(),
                    },
                ],
            });
            self.target = Some((target, group));
        }
        let (target, _) = self.target.as_ref().expect("just created");
        self.renderer
            .encode_frame(device, queue, encoder, target, frame)
    }
}

/// One frame of one view, handed to egui-wgpu.
struct FaceCallback {
    id: Id,
    model: Arc<Model>,
    samples: Option<u32>,
    frame: Frame,
    size: [u32; 2],
    status: Arc<Mutex<Status>>,
}

impl FaceCallback {
    /// The view's resources, built (or rebuilt for another model or sample count) as needed,
    /// and this frame drawn into its image.
    fn draw(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        views: &mut Views,
    ) -> crate::Result<Option<String>> {
        let samples = self.samples.unwrap_or(views.default_samples);
        let stale = views
            .by_id
            .get(&self.id)
            .is_none_or(|v| !Arc::ptr_eq(&v.model, &self.model) || v.renderer.samples() != samples);
        if stale {
            views.by_id.remove(&self.id);
            let view = ViewResources::new(
                device,
                Arc::clone(&self.model),
                samples,
                views.target_format,
            )?;
            views.by_id.insert(self.id, view);
        }
        let view = views.by_id.get_mut(&self.id).expect("just inserted");
        view.drawn = false;
        view.draw(device, queue, encoder, self.size, &self.frame)?;
        view.drawn = true;
        Ok(view.renderer.cpu_fallback().map(str::to_owned))
    }
}

impl CallbackTrait for FaceCallback {
    fn prepare(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        _screen: &ScreenDescriptor,
        encoder: &mut wgpu::CommandEncoder,
        resources: &mut CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        let result = match resources.get_mut::<Views>() {
            Some(views) => context::checked(device, "drawing the face", || {
                self.draw(device, queue, encoder, views)
            })
            .map_err(|e| e.to_string()),
            None => {
                Err("FaceView::install was not called: the face view has no GPU resources".into())
            }
        };
        let mut status = self.status.lock().unwrap_or_else(PoisonError::into_inner);
        (status.error, status.cpu_fallback) = match result {
            Ok(fallback) => (None, fallback),
            Err(e) => (Some(e), None),
        };
        Vec::new()
    }

    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        pass: &mut wgpu::RenderPass<'static>,
        resources: &CallbackResources,
    ) {
        let view = resources
            .get::<Views>()
            .and_then(|views| views.by_id.get(&self.id));
        if let Some(ViewResources {
            target: Some((_, group)),
            blit,
            drawn: true,
            ..
        }) = view
        {
            pass.set_pipeline(&blit.pipeline);
            pass.set_bind_group(0, group, &[]);
            pass.draw(0..3, 0..1);
        }
    }
}
