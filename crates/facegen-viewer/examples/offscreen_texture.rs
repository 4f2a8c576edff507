//! Frames of a face rendered into your own wgpu texture, with no window: the way a renderer or a
//! video tool would use the viewer's GPU path. Your device, your texture; facegen's
//! [`FaceRenderer`] runs the deform and normal compute passes and draws the face into it.
//!
//! ```text
//! cargo run --release -p facegen-viewer --example offscreen_texture [-- OUT.png]
//! ```
//!
//! It trains a model on the built-in demo data, renders one cycle of a mix at 30 frames per
//! second into a 512 x 512 texture, reads the middle frame back and writes it to `OUT.png`
//! (default `offscreen.png`). Any Vulkan, Metal, DX12 or GL adapter will do, a software one
//! (lavapipe) included.

use std::path::PathBuf;
use std::sync::Arc;

use facegen_core::{Mix, TrainConfig, train};
use facegen_viewer::animation::Animation;
use facegen_viewer::gpu::context::GpuContext;
use facegen_viewer::gpu::pipelines::COLOR_FORMAT;
use facegen_viewer::gpu::renderer::FaceRenderer;
use facegen_viewer::gpu::target::RenderTarget;
use facegen_viewer::{Camera, Frame, Shading};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args()
        .nth(1)
        .map_or_else(|| PathBuf::from("offscreen.png"), PathBuf::from);
    let demo = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets/demo");
    let model = Arc::new(train(
        &facegen_core::read::read_dataset(&demo)?,
        &TrainConfig::default(),
    )?);

    // Your device and your texture. (Here a headless device; an app passes its own.)
    let gpu = GpuContext::headless()?;
    let (device, queue) = (&gpu.device, &gpu.queue);
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("my face texture"),
        size: wgpu::Extent3d {
            width: 512,
            height: 512,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: COLOR_FORMAT,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT
            | wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    });

    // Once: the model's buffers and pipelines, and the depth buffer beside your texture.
    let samples = 4;
    let mut renderer = FaceRenderer::new(device, &model, samples)?;
    let target = RenderTarget::for_texture(device, &texture, samples)?;

    // The mix (a half-and-half person smiling), specialised once on the CPU.
    let w = |n: &str, x: f32| (n.to_owned(), x);
    let mix = Mix::from_names(
        &model,
        &[w("alice", 0.5), w("bruno", 0.5)],
        &[w("soft_affection", 1.0)],
        None,
    )?;
    let animation = Animation::new(Arc::clone(&model), mix, None);
    let camera = Camera::framing(&animation);
    let shading = Shading::default();

    // One cycle at 30 fps: per frame only a few hundred floats go to the GPU.
    let frames = (animation.duration_secs() * 30.0).round() as usize + 1;
    for t in 0..frames {
        let tau = t as f64 / (frames - 1) as f64;
        let frame = Frame::of(&animation, tau, camera, &shading);
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor::default());
        renderer.encode_frame(device, queue, &mut encoder, &target, &frame)?;
        queue.submit([encoder.finish()]);
        // ... your app samples `texture` here (a video encoder, a material, a compositor).
        if t == frames / 2 {
            let image = target.read_image(device, queue)?;
            image.save(&out)?;
            println!(
                "rendered {frames} frames of {} vertices into a 512x512 texture; frame {t} is {}",
                model.vertex_count(),
                out.display()
            );
        }
    }
    gpu.wait()?;
    Ok(())
}
