//! The 3D view: mouse orbit / pan / zoom, and the egui paint callback that draws the face.
//!
//! The callback's `prepare` (before egui's render pass) uploads new coefficients, runs the two
//! compute passes and draws the face into an offscreen image, all through
//! [`FaceRenderer::encode_frame`], the same call the headless modes make; `paint` (inside
//! egui's render pass) shows the image in the view's rectangle.

use egui::{PointerButton, Sense, Ui};
use egui_wgpu::{CallbackResources, CallbackTrait, ScreenDescriptor};

use crate::gpu::buffers::BlitParams;
use crate::gpu::context;
use crate::gpu::pipelines::BlitPipeline;
use crate::gpu::renderer::FaceRenderer;
use crate::gpu::target::RenderTarget;
use crate::scene::Frame;
use crate::state::ViewerState;

/// GPU state of the window, kept in egui-wgpu's callback resources.
pub struct ViewerResources {
    pub renderer: FaceRenderer,
    blit: BlitPipeline,
    blit_params: wgpu::Buffer,
    target: Option<(RenderTarget, wgpu::BindGroup)>,
    /// The last GPU error, shown in the view.
    pub error: Option<String>,
}

impl ViewerResources {
    /// `target_format`: the format of egui's render pass.
    pub fn new(
        device: &wgpu::Device,
        renderer: FaceRenderer,
        target_format: wgpu::TextureFormat,
    ) -> crate::Result<Self> {
        use wgpu::util::DeviceExt as _;
        let blit_params = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("blit params"),
            contents: bytemuck::bytes_of(&BlitParams {
                decode_srgb: u32::from(target_format.is_srgb()),
                pad: [0; 3],
            }),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        Ok(Self {
            renderer,
            blit: BlitPipeline::new(device, target_format)?,
            blit_params,
            target: None,
            error: None,
        })
    }

    fn prepare(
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

/// One frame of the face, handed to egui-wgpu.
struct FaceCallback {
    frame: Frame,
    size: [u32; 2],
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
        if let Some(r) = resources.get_mut::<ViewerResources>() {
            r.error = context::checked(device, "drawing the face", || {
                r.prepare(device, queue, encoder, self.size, &self.frame)
            })
            .err()
            .map(|e| e.to_string());
        }
        Vec::new()
    }

    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        pass: &mut wgpu::RenderPass<'static>,
        resources: &CallbackResources,
    ) {
        let Some(r) = resources.get::<ViewerResources>() else {
            return;
        };
        if let (Some((_, group)), None) = (&r.target, &r.error) {
            pass.set_pipeline(&r.blit.pipeline);
            pass.set_bind_group(0, group, &[]);
            pass.draw(0..3, 0..1);
        }
    }
}

/// The face view over the rest of `ui`: mouse input moves the camera, then the face is drawn.
/// Returns the view's rectangle (points).
pub fn viewport_ui(ui: &mut Ui, state: &mut ViewerState) -> egui::Rect {
    let (rect, response) = ui.allocate_exact_size(ui.available_size(), Sense::click_and_drag());
    let shift = ui.input(|i| i.modifiers.shift);
    let delta = response.drag_delta();
    if response.dragged_by(PointerButton::Secondary)
        || response.dragged_by(PointerButton::Middle)
        || (shift && response.dragged_by(PointerButton::Primary))
    {
        state
            .camera
            .pan(delta.x, delta.y, rect.width(), rect.height());
    } else if response.dragged_by(PointerButton::Primary) {
        state.camera.orbit(delta.x, delta.y);
    }
    if response.hovered() {
        let (scroll, pinch) = ui.input(|i| (i.smooth_scroll_delta.y, i.zoom_delta()));
        if scroll != 0.0 {
            state.camera.zoom((-scroll * 0.002).exp());
        }
        if (pinch - 1.0).abs() > f32::EPSILON {
            state.camera.zoom(1.0 / pinch);
        }
    }
    if response.double_clicked() {
        state.camera.reset();
    }

    let ppp = ui.ctx().pixels_per_point();
    let size = [
        ((rect.width() * ppp).round() as u32).max(1),
        ((rect.height() * ppp).round() as u32).max(1),
    ];
    ui.painter().add(egui_wgpu::Callback::new_paint_callback(
        rect,
        FaceCallback {
            frame: state.frame(),
            size,
        },
    ));
    rect
}
