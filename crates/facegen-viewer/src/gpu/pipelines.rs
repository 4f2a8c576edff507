//! Every bind group layout and pipeline of the viewer, built once per device (and, for the
//! render pipelines, per target format and sample count). A pipeline the device cannot build
//! (a workgroup over its limits, say) is an [`crate::Error::Gpu`] naming it
//! ([`super::context::checked`]).

use super::{context, shaders};
use crate::Result;

/// Formats of the offscreen face image.
pub const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
/// The depth buffer's format.
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// Threads per workgroup of `deform.wgsl` and `normals.wgsl` (one thread per vertex). The one
/// place this number is written: the shaders declare `override GROUP: u32;` without a value,
/// [`compute`] sets it, and [`workgroups`] dispatches with it.
pub const VERTEX_GROUP: u32 = 64;

/// The name of the pipeline-overridable constant that sizes a compute shader's workgroup
/// (`override GROUP: u32;` ... `@workgroup_size(GROUP)`).
pub const GROUP_OVERRIDE: &str = "GROUP";

/// The pipeline constants that make a compute shader's workgroup `threads` wide.
#[must_use]
pub fn group_constants(threads: u32) -> [(&'static str, f64); 1] {
    [(GROUP_OVERRIDE, f64::from(threads))]
}

/// Workgroup grid for `n` threads of `per_group` each: one row while it fits in the 65,535
/// groups a dimension allows, more rows beyond (the shaders read the row from `id.y`).
#[must_use]
pub fn workgroups(n: u32, per_group: u32) -> (u32, u32) {
    const MAX: u32 = 65_535;
    let groups = n.div_ceil(per_group).max(1);
    if groups <= MAX {
        (groups, 1)
    } else {
        (MAX, groups.div_ceil(MAX))
    }
}

const POSITION_ATTRIBUTES: [wgpu::VertexAttribute; 1] = wgpu::vertex_attr_array![0 => Float32x4];
const NORMAL_ATTRIBUTES: [wgpu::VertexAttribute; 1] = wgpu::vertex_attr_array![1 => Float32x4];

/// The vertex buffers of `shade.wgsl`'s `VertexIn`: slot 0 the compute pass's
/// `[x, y, z, displacement]`, slot 1 its `[nx, ny, nz, 0]` ([`super::buffers::Vec4`] each).
pub const VERTEX_BUFFERS: [Option<wgpu::VertexBufferLayout<'static>>; 2] = [
    Some(wgpu::VertexBufferLayout {
        array_stride: 16,
        step_mode: wgpu::VertexStepMode::Vertex,
        attributes: &POSITION_ATTRIBUTES,
    }),
    Some(wgpu::VertexBufferLayout {
        array_stride: 16,
        step_mode: wgpu::VertexStepMode::Vertex,
        attributes: &NORMAL_ATTRIBUTES,
    }),
];

/// The compute and render pipelines that draw a face.
pub struct Pipelines {
    /// Bind group layout of `deform.wgsl`.
    pub deform_layout: wgpu::BindGroupLayout,
    /// Bind group layout of `normals.wgsl`.
    pub normals_layout: wgpu::BindGroupLayout,
    /// Bind group layout of the per-frame uniforms and vertex data (`shade.wgsl`).
    pub frame_layout: wgpu::BindGroupLayout,
    /// Pass 1: positions and displacements.
    pub deform: wgpu::ComputePipeline,
    /// Pass 2: vertex normals.
    pub normals: wgpu::ComputePipeline,
    /// Pass 3: the lit surface.
    pub surface: wgpu::RenderPipeline,
    /// Pass 3, optional: the wireframe over the surface.
    pub wire: wgpu::RenderPipeline,
    /// Samples per pixel the render pipelines draw with.
    pub samples: u32,
}

fn entry(
    binding: u32,
    visibility: wgpu::ShaderStages,
    ty: wgpu::BufferBindingType,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Buffer {
            ty,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

fn uniform(binding: u32, visibility: wgpu::ShaderStages) -> wgpu::BindGroupLayoutEntry {
    entry(binding, visibility, wgpu::BufferBindingType::Uniform)
}

fn storage(binding: u32, read_only: bool) -> wgpu::BindGroupLayoutEntry {
    entry(
        binding,
        wgpu::ShaderStages::COMPUTE,
        wgpu::BufferBindingType::Storage { read_only },
    )
}

fn layout(
    device: &wgpu::Device,
    label: &str,
    entries: &[wgpu::BindGroupLayoutEntry],
) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some(label),
        entries,
    })
}

fn module(device: &wgpu::Device, name: &str, source: &str) -> wgpu::ShaderModule {
    device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(name),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    })
}

/// A bind group of whole buffers, buffer i at binding i.
#[must_use]
pub fn bind_buffers(
    device: &wgpu::Device,
    label: &str,
    layout: &wgpu::BindGroupLayout,
    buffers: &[&wgpu::Buffer],
) -> wgpu::BindGroup {
    let entries: Vec<wgpu::BindGroupEntry<'_>> = buffers
        .iter()
        .enumerate()
        .map(|(i, b)| wgpu::BindGroupEntry {
            binding: i as u32,
            resource: b.as_entire_binding(),
        })
        .collect();
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(label),
        layout,
        entries: &entries,
    })
}

/// A compute pipeline of WGSL `source` (entry point `main`) with one bind group, whose
/// workgroups are `threads` wide (see [`group_constants`]).
#[must_use]
pub fn compute(
    device: &wgpu::Device,
    name: &str,
    source: &str,
    group: &wgpu::BindGroupLayout,
    threads: u32,
) -> wgpu::ComputePipeline {
    let module = module(device, name, source);
    let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(name),
        bind_group_layouts: &[Some(group)],
        immediate_size: 0,
    });
    device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(name),
        layout: Some(&layout),
        module: &module,
        entry_point: Some("main"),
        compilation_options: wgpu::PipelineCompilationOptions {
            constants: &group_constants(threads),
            ..Default::default()
        },
        cache: None,
    })
}

impl Pipelines {
    /// Pipelines drawing into [`COLOR_FORMAT`] + [`DEPTH_FORMAT`] targets of `samples` samples.
    pub fn new(device: &wgpu::Device, samples: u32) -> Result<Self> {
        // wgpu checks a workgroup size against the limits only where the WGSL writes a number,
        // not where a pipeline constant sets it (wgpu-core 30): check it here.
        let limits = device.limits();
        let most = limits
            .max_compute_workgroup_size_x
            .min(limits.max_compute_invocations_per_workgroup);
        if VERTEX_GROUP > most {
            return Err(crate::Error::Gpu(format!(
                "building the face pipelines: the device runs at most {most} threads per \
                 workgroup, the viewer's compute passes {VERTEX_GROUP}"
            )));
        }
        context::checked(device, "building the face pipelines", || {
            Ok(Self::build(device, samples))
        })
    }

    fn build(device: &wgpu::Device, samples: u32) -> Self {
        let [deform_layout, normals_layout, frame_layout] = layouts(device);
        let compute_shader =
            |name, layout| compute(device, name, shaders::source(name), layout, VERTEX_GROUP);
        let deform = compute_shader("deform.wgsl", &deform_layout);
        let normals = compute_shader("normals.wgsl", &normals_layout);

        let shade = module(device, "shade.wgsl", shaders::source("shade.wgsl"));
        let render_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("shade"),
            bind_group_layouts: &[Some(&frame_layout)],
            immediate_size: 0,
        });
        let vertex_buffers = VERTEX_BUFFERS;
        let render =
            |label: &str, vs: &str, fs: &str, topology, depth: wgpu::DepthStencilState, blend| {
                device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                    label: Some(label),
                    layout: Some(&render_layout),
                    vertex: wgpu::VertexState {
                        module: &shade,
                        entry_point: Some(vs),
                        compilation_options: wgpu::PipelineCompilationOptions::default(),
                        buffers: &vertex_buffers,
                    },
                    primitive: wgpu::PrimitiveState {
                        topology,
                        cull_mode: None,
                        ..Default::default()
                    },
                    depth_stencil: Some(depth),
                    multisample: wgpu::MultisampleState {
                        count: samples,
                        ..Default::default()
                    },
                    fragment: Some(wgpu::FragmentState {
                        module: &shade,
                        entry_point: Some(fs),
                        compilation_options: wgpu::PipelineCompilationOptions::default(),
                        targets: &[Some(wgpu::ColorTargetState {
                            format: COLOR_FORMAT,
                            blend,
                            write_mask: wgpu::ColorWrites::ALL,
                        })],
                    }),
                    multiview_mask: None,
                    cache: None,
                })
            };
        // The surface is pushed back a little so that the wireframe drawn over it wins the depth test.
        let surface = render(
            "surface",
            "vs_surface",
            "fs_surface",
            wgpu::PrimitiveTopology::TriangleList,
            wgpu::DepthStencilState {
                format: DEPTH_FORMAT,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: wgpu::StencilState::default(),
                bias: wgpu::DepthBiasState {
                    constant: 2,
                    slope_scale: 1.5,
                    clamp: 0.0,
                },
            },
            None,
        );
        let wire = render(
            "wire",
            "vs_wire",
            "fs_wire",
            wgpu::PrimitiveTopology::LineList,
            wgpu::DepthStencilState {
                format: DEPTH_FORMAT,
                depth_write_enabled: Some(false),
                depth_compare: Some(wgpu::CompareFunction::LessEqual),
                stencil: wgpu::StencilState::default(),
                bias: wgpu::DepthBiasState::default(),
            },
            Some(wgpu::BlendState::ALPHA_BLENDING),
        );
        Self {
            deform_layout,
            normals_layout,
            frame_layout,
            deform,
            normals,
            surface,
            wire,
            samples,
        }
    }
}

/// The bind group layout of a compute shader: a uniform at binding 0, then one storage buffer
/// per entry of `read_only` (bindings 1, 2, ...).
#[must_use]
pub fn compute_layout(
    device: &wgpu::Device,
    label: &str,
    read_only: &[bool],
) -> wgpu::BindGroupLayout {
    let entries: Vec<wgpu::BindGroupLayoutEntry> =
        std::iter::once(uniform(0, wgpu::ShaderStages::COMPUTE))
            .chain((1..).zip(read_only).map(|(b, &r)| storage(b, r)))
            .collect();
    layout(device, label, &entries)
}

/// Bind group layouts of `deform.wgsl`, `normals.wgsl` and `shade.wgsl`.
fn layouts(device: &wgpu::Device) -> [wgpu::BindGroupLayout; 3] {
    let deform = compute_layout(device, "deform", &[true, true, true, false]);
    let normals = compute_layout(device, "normals", &[true, true, true, true, false]);
    let frame = layout(
        device,
        "frame",
        &[uniform(0, wgpu::ShaderStages::VERTEX_FRAGMENT)],
    );
    [deform, normals, frame]
}

/// The pipeline that shows the face image in egui's render pass (`target_format`, 1 sample).
pub struct BlitPipeline {
    /// Bind group layout: the face image, its sampler, the blit parameters.
    pub layout: wgpu::BindGroupLayout,
    /// The full-screen triangle that draws the image.
    pub pipeline: wgpu::RenderPipeline,
    /// Linear sampler of the face image.
    pub sampler: wgpu::Sampler,
}

impl BlitPipeline {
    /// The blit into targets of `target_format`; an error when the device cannot build it.
    pub fn new(device: &wgpu::Device, target_format: wgpu::TextureFormat) -> Result<Self> {
        context::checked(device, "building the blit pipeline", || {
            Ok(Self::build(device, target_format))
        })
    }

    fn build(device: &wgpu::Device, target_format: wgpu::TextureFormat) -> Self {
        let layout = layout(
            device,
            "blit",
            &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
                uniform(2, wgpu::ShaderStages::FRAGMENT),
            ],
        );
        let module = module(device, "blit.wgsl", shaders::source("blit.wgsl"));
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("blit"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("blit"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_main"),
                compilation_options: wgpu::PipelineCompilationOptions::default(),
                buffers: &[],
            },
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: None,
            multisample: wgpu::MultisampleState::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs_main"),
                compilation_options: wgpu::PipelineCompilationOptions::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: target_format,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("blit"),
            mag_filter: wgpu::FilterMode::Nearest,
            min_filter: wgpu::FilterMode::Nearest,
            ..Default::default()
        });
        Self {
            layout,
            pipeline,
            sampler,
        }
    }
}
