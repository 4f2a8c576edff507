//! The world pose as the render pass applies it, checked in numbers: after the viewer has drawn
//! a frame (`Headless::draw`, the path of `--screenshot`), every vertex goes through the vertex
//! stage's own function once more and what it computed is read back, to be compared with core's
//! `Face::frame_into(tau, true, ..)` (world positions), its normals, and the camera's
//! `clip_from_world` applied on the CPU. Needs an adapter; says SKIPPED without one.
//!
//! How it is read back: the render pass writes only colours, and a vertex shader writing to a
//! storage buffer needs a feature (`VERTEX_WRITABLE_STORAGE`) that not every adapter has. So the
//! probe is a second render pipeline on the same module: `shade.wgsl` as the viewer builds it,
//! plus [`PROBE`], whose vertex stage calls `surface_vertex` (the whole body of `vs_surface`)
//! on the same vertex buffers, through the same [`VERTEX_BUFFERS`] layout, with the frame
//! uniforms the viewer's own draw wrote (the renderer's buffer, not a copy); it draws each
//! vertex as one point on its own pixel of float images. A compute pass would have skipped the
//! vertex fetch; recomputing the uniforms in the test would have skipped what the renderer
//! writes.

mod common;

use std::sync::Arc;

use common::{demo_model, gpu, relative_error};
use facegen_core::{Mix, Model};
use facegen_viewer::gpu::buffers::Vec4;
use facegen_viewer::gpu::context::{self, GpuContext};
use facegen_viewer::gpu::pipelines::VERTEX_BUFFERS;
use facegen_viewer::gpu::renderer::FaceRenderer;
use facegen_viewer::gpu::shaders;
use facegen_viewer::headless::Headless;
use facegen_viewer::{ViewOptions, ViewerState};
use glam::Vec4 as G4;

const TOLERANCE: f64 = 1e-4;

/// Appended to `shade.wgsl`: each vertex through `surface_vertex`, drawn as a point at pixel
/// `(i mod WIDTH, i div WIDTH)`; the fragment writes the vertex stage's world position, normal
/// and clip position (flat: a point has one vertex, nothing is interpolated).
const PROBE: &str = r"
override PROBE_WIDTH: u32;
override PROBE_HEIGHT: u32;

struct Probe {
    @builtin(position) pixel: vec4<f32>,
    @location(0) @interpolate(flat) world: vec3<f32>,
    @location(1) @interpolate(flat) normal: vec3<f32>,
    @location(2) @interpolate(flat) clip: vec4<f32>,
}

struct Probed {
    @location(0) world: vec4<f32>,
    @location(1) normal: vec4<f32>,
}

@vertex
fn vs_probe(v: VertexIn, @builtin(vertex_index) i: u32) -> Probe {
    let s = surface_vertex(v);
    let size = vec2<f32>(f32(PROBE_WIDTH), f32(PROBE_HEIGHT));
    let at = vec2<f32>(f32(i % PROBE_WIDTH), f32(i / PROBE_WIDTH)) + 0.5;
    var out: Probe;
    out.pixel = vec4<f32>(at.x / size.x * 2.0 - 1.0, 1.0 - at.y / size.y * 2.0, 0.5, 1.0);
    out.world = s.world;
    out.normal = s.normal;
    out.clip = s.clip;
    return out;
}

// Two float images per pass at most (32 bytes per sample): the clip position in a second pass.
@fragment
fn fs_probe(p: Probe) -> Probed {
    return Probed(vec4<f32>(p.world, 1.0), vec4<f32>(p.normal, 0.0));
}

@fragment
fn fs_probe_clip(p: Probe) -> @location(0) vec4<f32> {
    return p.clip;
}
";

const PROBE_WIDTH: u32 = 64;
const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;

/// What the vertex stage computed for every vertex: world position, normal, clip position.
struct Probed {
    world: Vec<f32>,
    normals: Vec<f32>,
    clip: Vec<f32>,
}

/// The probe's image size for `v` vertices.
fn image_size(v: u32) -> [u32; 2] {
    [PROBE_WIDTH, v.div_ceil(PROBE_WIDTH)]
}

/// The frame uniforms' bind group layout, and the renderer's own buffer bound to it.
fn frame_group(
    device: &wgpu::Device,
    renderer: &FaceRenderer,
) -> (wgpu::BindGroupLayout, wgpu::BindGroup) {
    let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("frame"),
        entries: &[wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        }],
    });
    let (_, frame) = renderer.render_inputs();
    let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("frame"),
        layout: &layout,
        entries: &[wgpu::BindGroupEntry {
            binding: 0,
            resource: frame.as_entire_binding(),
        }],
    });
    (layout, group)
}

/// The probe's pipeline: `vs_probe` on the viewer's vertex buffer layout, points, `fragment`
/// writing `images` float images of `size`.
fn probe_pipeline(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    size: [u32; 2],
    fragment: &str,
    images: usize,
) -> wgpu::RenderPipeline {
    let source = format!("{}\n{PROBE}", shaders::source("shade.wgsl"));
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("shade.wgsl + probe"),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    });
    let constants = [
        ("PROBE_WIDTH", f64::from(size[0])),
        ("PROBE_HEIGHT", f64::from(size[1])),
    ];
    let target = wgpu::ColorTargetState {
        format: FORMAT,
        blend: None,
        write_mask: wgpu::ColorWrites::ALL,
    };
    let targets = vec![Some(target); images];
    let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("probe"),
        bind_group_layouts: &[Some(layout)],
        immediate_size: 0,
    });
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("probe"),
        layout: Some(&pipeline_layout),
        vertex: wgpu::VertexState {
            module: &module,
            entry_point: Some("vs_probe"),
            compilation_options: wgpu::PipelineCompilationOptions {
                constants: &constants,
                ..Default::default()
            },
            buffers: &VERTEX_BUFFERS,
        },
        primitive: wgpu::PrimitiveState {
            topology: wgpu::PrimitiveTopology::PointList,
            ..Default::default()
        },
        depth_stencil: None,
        multisample: wgpu::MultisampleState::default(),
        fragment: Some(wgpu::FragmentState {
            module: &module,
            entry_point: Some(fragment),
            compilation_options: wgpu::PipelineCompilationOptions::default(),
            targets: &targets,
        }),
        multiview_mask: None,
        cache: None,
    })
}

/// Float textures of `size` to draw into and copy from.
fn float_images(device: &wgpu::Device, size: [u32; 2], count: usize) -> Vec<wgpu::Texture> {
    (0..count)
        .map(|_| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some("probe image"),
                size: extent(size),
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: FORMAT,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
                view_formats: &[],
            })
        })
        .collect()
}

fn extent([width, height]: [u32; 2]) -> wgpu::Extent3d {
    wgpu::Extent3d {
        width,
        height,
        depth_or_array_layers: 1,
    }
}

/// One pass of `pipeline` over every vertex of the renderer's buffers, into `count` images;
/// their first V texels read back.
fn draw_points(
    ctx: &GpuContext,
    renderer: &FaceRenderer,
    pipeline: &wgpu::RenderPipeline,
    group: &wgpu::BindGroup,
    count: usize,
) -> Vec<Vec<Vec4>> {
    let device = &ctx.device;
    let v = renderer.vertex_count();
    let size = image_size(v);
    let ([deformed, normals], _) = renderer.render_inputs();
    let images = float_images(device, size, count);
    let views: Vec<wgpu::TextureView> = images
        .iter()
        .map(|t| t.create_view(&wgpu::TextureViewDescriptor::default()))
        .collect();
    let attachments: Vec<Option<wgpu::RenderPassColorAttachment<'_>>> = views
        .iter()
        .map(|view| {
            Some(wgpu::RenderPassColorAttachment {
                view,
                resolve_target: None,
                depth_slice: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                    store: wgpu::StoreOp::Store,
                },
            })
        })
        .collect();
    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor::default());
    {
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("probe"),
            color_attachments: &attachments,
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, group, &[]);
        pass.set_vertex_buffer(0, deformed.slice(..));
        pass.set_vertex_buffer(1, normals.slice(..));
        pass.draw(0..v, 0..1);
    }
    let row = 16 * size[0];
    assert_eq!(row % wgpu::COPY_BYTES_PER_ROW_ALIGNMENT, 0);
    let staging: Vec<wgpu::Buffer> = images
        .iter()
        .map(|image| {
            let buffer = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("probe readback"),
                size: u64::from(row * size[1]),
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            encoder.copy_texture_to_buffer(
                image.as_image_copy(),
                wgpu::TexelCopyBufferInfo {
                    buffer: &buffer,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset: 0,
                        bytes_per_row: Some(row),
                        rows_per_image: None,
                    },
                },
                extent(size),
            );
            buffer
        })
        .collect();
    ctx.queue.submit([encoder.finish()]);
    staging
        .iter()
        .map(|b| {
            let texels: Vec<Vec4> =
                bytemuck::pod_collect_to_vec(&context::map_read(device, b).unwrap());
            texels[..v as usize].to_vec()
        })
        .collect()
}

/// Runs the probe on the renderer's vertex buffers and frame uniforms (as the last draw left
/// them) and reads what the vertex stage computed back.
fn probe(ctx: &GpuContext, renderer: &FaceRenderer) -> Probed {
    let device = &ctx.device;
    let size = image_size(renderer.vertex_count());
    let (layout, group) = frame_group(device, renderer);
    let pass = |fragment, count| {
        let pipeline = probe_pipeline(device, &layout, size, fragment, count);
        draw_points(ctx, renderer, &pipeline, &group, count)
    };
    let [world, normals] = <[Vec<Vec4>; 2]>::try_from(pass("fs_probe", 2)).unwrap();
    let [clip] = <[Vec<Vec4>; 1]>::try_from(pass("fs_probe_clip", 1)).unwrap();
    // Every vertex was drawn (w = 1 where the world image was written, 0 where it was cleared).
    assert!(
        world.iter().all(|p| p[3] > 0.5),
        "a vertex missed its pixel"
    );
    Probed {
        world: world.iter().flat_map(|p| [p[0], p[1], p[2]]).collect(),
        normals: normals.iter().flat_map(|n| [n[0], n[1], n[2]]).collect(),
        clip: clip.into_iter().flatten().collect(),
    }
}

fn cases(model: &Model) -> Vec<(&'static str, Mix, Option<Mix>)> {
    let from = Mix::new(model, &[1.0, 0.0, 0.0], &[0.0, 0.0, 1.0], &[1.0, 0.0, 0.0]).unwrap();
    let to = Mix::new(model, &[0.0, 0.5, 0.5], &[0.5, 0.5, 0.0], &[0.0, 0.0, 1.0]).unwrap();
    vec![
        ("bruno soft_affection", Mix::cell(model, 1, 0), None),
        (
            "transition (style, expression and geometry)",
            from,
            Some(to),
        ),
    ]
}

#[test]
fn the_vertex_stage_applies_the_head_pose_of_core() {
    if gpu().is_none() {
        return;
    }
    let model = demo_model();
    let size = [320, 240];
    let mut headless = Headless::new(&model, size, Some(1)).unwrap();
    let topology = model.topology();
    let mut world = vec![0.0_f32; 3 * model.vertex_count()];
    let mut canonical = world.clone();
    let mut worst = [0.0_f64; 3];
    for (name, from, to) in cases(&model) {
        let mut options = ViewOptions::new(&model);
        options.mix = from;
        options.to = to;
        options.playing = false;
        let mut state = ViewerState::new(Arc::clone(&model), options);
        // Core's own evaluation of what is shown (the request `facegen export` would write).
        let face = model.face_of(&state.animation.synthesis(true));
        for tau in [0.2, 0.55, 0.9] {
            state.playback.tau = tau;
            headless.draw(&state).unwrap();
            let gpu = probe(&headless.ctx, &headless.renderer);

            face.frame_into(tau, true, &mut world);
            face.frame_into(tau, false, &mut canonical);
            // The pose moves the face by far more than the tolerance: a shader that ignored
            // it (or applied it transposed) could not pass.
            let pose = relative_error(&canonical, &world);
            let mut transposed = canonical.clone();
            let m = glam::Mat4::from_cols_array_2d(&face.pose_at(tau).matrix()).transpose();
            for p in transposed.chunks_exact_mut(3) {
                let q = m * G4::new(p[0], p[1], p[2], 1.0);
                p.copy_from_slice(&[q.x / q.w, q.y / q.w, q.z / q.w]);
            }
            let swapped = relative_error(&transposed, &world);
            assert!(
                pose > 10.0 * TOLERANCE && swapped > 10.0 * TOLERANCE,
                "{name}, tau {tau}: the head pose moves the face by only {pose:e} ({swapped:e} transposed)"
            );

            let e_world = relative_error(&gpu.world, &world);
            assert!(
                e_world <= TOLERANCE,
                "{name}, tau {tau}: world positions off core's by {e_world:e} relative"
            );
            // Normals: those of core's world frame (the pose turns them; the shader does not
            // renormalize, and a rotation keeps them unit).
            let cpu_normals = topology.vertex_normals(&world);
            let e_normal = gpu
                .normals
                .iter()
                .zip(&cpu_normals)
                .map(|(a, b)| f64::from((a - b).abs()))
                .fold(0.0, f64::max);
            assert!(
                e_normal <= 1e-3,
                "{name}, tau {tau}: a world normal component is off by {e_normal}"
            );
            // Clip positions: the camera of this frame applied on the CPU to core's world frame.
            let view = state.frame().camera.view(size[0] as f32 / size[1] as f32);
            let cpu_clip: Vec<f32> = world
                .chunks_exact(3)
                .flat_map(|p| (view.clip_from_world * G4::new(p[0], p[1], p[2], 1.0)).to_array())
                .collect();
            let e_clip = relative_error(&gpu.clip, &cpu_clip);
            assert!(
                e_clip <= TOLERANCE,
                "{name}, tau {tau}: clip positions off by {e_clip:e} relative"
            );
            eprintln!(
                "{name}, tau {tau}: pose moves the face {pose:.1e} relative ({swapped:.1e} if \
                 transposed); vertex stage vs core: world {e_world:.1e}, normals {e_normal:.1e}, \
                 clip {e_clip:.1e}"
            );
            for (w, e) in worst.iter_mut().zip([e_world, e_normal, e_clip]) {
                *w = w.max(e);
            }
        }
    }
    eprintln!(
        "worst: world {:.1e} relative, normal component {:.1e}, clip {:.1e} relative",
        worst[0], worst[1], worst[2]
    );
}
