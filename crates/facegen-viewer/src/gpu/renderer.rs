//! The face renderer: GPU buffers of one model and the three passes of a frame.
//!
//! 1. `deform.wgsl` (compute): positions of every vertex from the coefficient blocks and this
//!    frame's weights (`p = n + B psi`, see [`crate::animation`]), plus the displacement `|B psi|`.
//! 2. `normals.wgsl` (compute): vertex normals of the deformed mesh.
//! 3. `shade.wgsl` (render): the lit surface (and optionally the wireframe), head pose as the
//!    model matrix, into a [`RenderTarget`].
//!
//! Per frame only the weights (J + J K floats) and the [`FrameUniforms`] (240 bytes) are
//! written; vertex data never leaves the GPU. Coefficients are written once per mix change.
//!
//! Coefficients larger than the device binds in one storage buffer (`J K 3V` floats: a
//! transition has up to three times a mix's) are not uploaded: the CPU does pass 1 with the same
//! weights ([`Coefficients::deform_into`]) and writes the positions each frame (16 bytes a
//! vertex), and [`FaceRenderer::cpu_fallback`] says so. Device work runs in error scopes
//! ([`context::checked`]): what wgpu rejects comes back as an [`Error::Gpu`].

use std::sync::Arc;

use bytemuck::cast_slice;
use facegen_core::Model;
use wgpu::util::DeviceExt as _;

use super::buffers::{DeformParams, FrameUniforms, NormalParams, Vec4};
use super::context;
use super::mesh::MeshIndices;
use super::pipelines::{Pipelines, VERTEX_GROUP, bind_buffers, workgroups};
use super::target::RenderTarget;
use crate::animation::Coefficients;
use crate::scene::Frame;
use crate::{Error, Result};

struct CoefficientBuffers {
    blocks: usize,
    neutral: wgpu::Buffer,
    motion: wgpu::Buffer,
    weights: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
}

/// Where pass 1 (positions) runs for the coefficients uploaded last.
enum Deform {
    /// On the GPU, `deform.wgsl` over these buffers.
    Gpu(CoefficientBuffers),
    /// On the CPU: the coefficients are larger than the device binds (`reason`).
    Cpu {
        coefficients: Arc<Coefficients>,
        reason: String,
        motion: Vec<f32>,
        positions: Vec<Vec4>,
    },
}

/// GPU buffers and pipelines of one model.
pub struct FaceRenderer {
    pipelines: Pipelines,
    vertex_count: u32,
    terms: usize,
    triangle_indices: u32,
    edge_indices: u32,
    triangles: wgpu::Buffer,
    edges: wgpu::Buffer,
    deformed: wgpu::Buffer,
    normals: wgpu::Buffer,
    deform_params: wgpu::Buffer,
    frame: wgpu::Buffer,
    frame_group: wgpu::BindGroup,
    normals_group: wgpu::BindGroup,
    deform: Option<Deform>,
    uploaded: u64,
}

fn buffer(
    device: &wgpu::Device,
    label: &str,
    bytes: &[u8],
    usage: wgpu::BufferUsages,
) -> wgpu::Buffer {
    // Bindings may not be empty: pad to 16 bytes.
    let mut padded = bytes.to_vec();
    padded.resize(bytes.len().max(16).next_multiple_of(4), 0);
    device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some(label),
        contents: &padded,
        usage,
    })
}

fn empty(device: &wgpu::Device, label: &str, size: u64, usage: wgpu::BufferUsages) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: size.max(16),
        usage,
        mapped_at_creation: false,
    })
}

/// The most bytes one storage buffer of this device may hold and bind.
fn binding_limit(device: &wgpu::Device) -> u64 {
    let limits = device.limits();
    limits
        .max_storage_buffer_binding_size
        .min(limits.max_buffer_size)
}

fn mib(bytes: u64) -> f64 {
    bytes as f64 / 1_048_576.0
}

fn check_size(device: &wgpu::Device, what: &str, bytes: u64) -> Result<()> {
    let max = binding_limit(device);
    if bytes > max {
        return Err(Error::TooLarge(format!(
            "{what} needs {:.1} MiB, the device binds at most {:.1} MiB",
            mib(bytes),
            mib(max)
        )));
    }
    Ok(())
}

impl FaceRenderer {
    /// Buffers for `model`'s mesh and pipelines drawing with `samples` samples per pixel.
    pub fn new(device: &wgpu::Device, model: &Model, samples: u32) -> Result<Self> {
        if ![1, 4].contains(&samples) {
            return Err(Error::Settings(format!(
                "{samples} samples per pixel: 1 or 4 are supported"
            )));
        }
        let v = model.vertex_count();
        let vertex_count =
            u32::try_from(v).map_err(|_| Error::TooLarge(format!("{v} vertices")))?;
        let mesh = MeshIndices::new(model.topology());
        check_size(device, "the vertex positions", 16 * v as u64)?;
        check_size(device, "the triangles", 4 * mesh.triangles.len() as u64)?;
        check_size(
            device,
            "the triangles around each vertex",
            4 * mesh.incident.len() as u64,
        )?;
        let pipelines = Pipelines::new(device, samples)?;
        context::checked(device, "creating the face's GPU buffers", || {
            Ok(Self::with_buffers(
                device,
                model,
                pipelines,
                &mesh,
                vertex_count,
            ))
        })
    }

    fn with_buffers(
        device: &wgpu::Device,
        model: &Model,
        pipelines: Pipelines,
        mesh: &MeshIndices,
        vertex_count: u32,
    ) -> Self {
        use wgpu::BufferUsages as U;
        let v = vertex_count as usize;
        let triangles = buffer(
            device,
            "triangles",
            cast_slice(&mesh.triangles),
            U::STORAGE | U::INDEX,
        );
        let offsets = buffer(
            device,
            "incident offsets",
            cast_slice(&mesh.offsets),
            U::STORAGE,
        );
        let incident = buffer(
            device,
            "incident triangles",
            cast_slice(&mesh.incident),
            U::STORAGE,
        );
        let edges = buffer(device, "edges", cast_slice(&mesh.edges), U::INDEX);
        // COPY_DST: the CPU writes the positions when it does pass 1.
        let per_vertex = U::STORAGE | U::VERTEX | U::COPY_SRC | U::COPY_DST;
        let deformed = empty(device, "deformed", 16 * v as u64, per_vertex);
        let normals = empty(device, "normals", 16 * v as u64, per_vertex);
        let deform_params = empty(
            device,
            "deform params",
            std::mem::size_of::<DeformParams>() as u64,
            U::UNIFORM | U::COPY_DST,
        );
        let normal_params = buffer(
            device,
            "normal params",
            bytemuck::bytes_of(&NormalParams {
                vertex_count,
                pad: [0; 3],
            }),
            U::UNIFORM,
        );
        let frame = empty(
            device,
            "frame",
            std::mem::size_of::<FrameUniforms>() as u64,
            U::UNIFORM | U::COPY_DST,
        );
        let frame_group = bind_buffers(device, "frame", &pipelines.frame_layout, &[&frame]);
        let normals_group = bind_buffers(
            device,
            "normals",
            &pipelines.normals_layout,
            &[
                &normal_params,
                &deformed,
                &triangles,
                &offsets,
                &incident,
                &normals,
            ],
        );
        Self {
            pipelines,
            vertex_count,
            terms: model.kernel_len(),
            triangle_indices: mesh.triangles.len() as u32,
            edge_indices: mesh.edges.len() as u32,
            triangles,
            edges,
            deformed,
            normals,
            deform_params,
            frame,
            frame_group,
            normals_group,
            deform: None,
            uploaded: 0,
        }
    }

    /// V: vertices of the mesh.
    #[must_use]
    pub fn vertex_count(&self) -> u32 {
        self.vertex_count
    }

    /// What the render pass reads: the vertex buffers ([`super::pipelines::VERTEX_BUFFERS`],
    /// the compute passes' output) and the frame uniforms (`shade.wgsl`'s `frame`, as the last
    /// [`FaceRenderer::encode_frame`] wrote them). For tests that check the vertex stage.
    #[must_use]
    pub fn render_inputs(&self) -> ([&wgpu::Buffer; 2], &wgpu::Buffer) {
        ([&self.deformed, &self.normals], &self.frame)
    }

    /// Samples per pixel the render pipelines draw with.
    #[must_use]
    pub fn samples(&self) -> u32 {
        self.pipelines.samples
    }

    /// Why pass 1 runs on the CPU for the coefficients uploaded last (they are larger than the
    /// device binds), or `None` when it runs on the GPU.
    #[must_use]
    pub fn cpu_fallback(&self) -> Option<&str> {
        match &self.deform {
            Some(Deform::Cpu { reason, .. }) => Some(reason),
            _ => None,
        }
    }

    /// Writes the coefficient blocks to the GPU (new buffers only when the block count changes),
    /// or, when they are larger than the device binds, keeps them for pass 1 on the CPU.
    pub fn upload(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        c: &Arc<Coefficients>,
    ) -> Result<()> {
        let f = &c.face;
        if c.vertex_count() != self.vertex_count as usize || c.terms() != self.terms {
            return Err(Error::Gpu(format!(
                "coefficients for {} vertices x {} terms given to a renderer of {} x {}",
                c.vertex_count(),
                c.terms(),
                self.vertex_count,
                self.terms
            )));
        }
        let needed = 4 * f.motion.len().max(f.neutral.len()) as u64;
        let limit = binding_limit(device);
        if needed > limit {
            let what = if f.blocks > 1 { "transition" } else { "mix" };
            let reason = format!(
                "positions computed on the CPU: the {what}'s coefficients ({} block{}, {:.1} MiB) \
                 are more than this GPU binds in one buffer ({:.1} MiB)",
                f.blocks,
                if f.blocks == 1 { "" } else { "s" },
                mib(needed),
                mib(limit)
            );
            self.deform = Some(Deform::Cpu {
                coefficients: Arc::clone(c),
                reason,
                motion: vec![0.0; f.frame_len()],
                positions: vec![[0.0; 4]; self.vertex_count as usize],
            });
            self.uploaded = c.generation;
            return Ok(());
        }
        context::checked(device, "uploading the coefficients", || {
            self.upload_to_gpu(device, queue, c);
            Ok(())
        })
    }

    fn upload_to_gpu(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, c: &Coefficients) {
        use wgpu::BufferUsages as U;
        let f = &c.face;
        if !matches!(&self.deform, Some(Deform::Gpu(b)) if b.blocks == f.blocks) {
            let neutral = empty(
                device,
                "neutral",
                4 * f.neutral.len() as u64,
                U::STORAGE | U::COPY_DST,
            );
            let motion = empty(
                device,
                "motion",
                4 * f.motion.len() as u64,
                U::STORAGE | U::COPY_DST,
            );
            let weights = empty(
                device,
                "weights",
                4 * f.weights_len() as u64,
                U::STORAGE | U::COPY_DST,
            );
            let bind_group = bind_buffers(
                device,
                "deform",
                &self.pipelines.deform_layout,
                &[
                    &self.deform_params,
                    &weights,
                    &neutral,
                    &motion,
                    &self.deformed,
                ],
            );
            self.deform = Some(Deform::Gpu(CoefficientBuffers {
                blocks: f.blocks,
                neutral,
                motion,
                weights,
                bind_group,
            }));
        }
        let Some(Deform::Gpu(b)) = &self.deform else {
            unreachable!("just made")
        };
        queue.write_buffer(&b.neutral, 0, cast_slice(&f.neutral));
        queue.write_buffer(&b.motion, 0, cast_slice(&f.motion));
        let params = DeformParams {
            vertex_count: self.vertex_count,
            blocks: f.blocks as u32,
            terms: c.terms() as u32,
            row_len: 3 * self.vertex_count,
        };
        queue.write_buffer(&self.deform_params, 0, bytemuck::bytes_of(&params));
        self.uploaded = c.generation;
    }

    /// Records the compute passes (positions, then normals) for `weights`; with
    /// [`FaceRenderer::cpu_fallback`], computes the positions here and writes them instead of
    /// the first pass.
    pub fn encode_compute(
        &mut self,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        weights: &[f32],
    ) -> Result<()> {
        let blocks = match &self.deform {
            None => return Err(Error::Gpu("no coefficients uploaded".into())),
            Some(Deform::Gpu(b)) => b.blocks,
            Some(Deform::Cpu { coefficients, .. }) => coefficients.face.blocks,
        };
        if weights.len() != blocks * (1 + self.terms) {
            return Err(Error::Gpu(format!(
                "{} frame weights for {blocks} blocks of {} terms",
                weights.len(),
                self.terms
            )));
        }
        match &mut self.deform {
            Some(Deform::Gpu(b)) => queue.write_buffer(&b.weights, 0, cast_slice(weights)),
            Some(Deform::Cpu {
                coefficients,
                motion,
                positions,
                ..
            }) => {
                coefficients.deform_into(weights, motion, positions);
                queue.write_buffer(&self.deformed, 0, cast_slice(positions));
            }
            None => {}
        }
        let (x, y) = workgroups(self.vertex_count, VERTEX_GROUP);
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("deform + normals"),
            timestamp_writes: None,
        });
        if let Some(Deform::Gpu(b)) = &self.deform {
            pass.set_pipeline(&self.pipelines.deform);
            pass.set_bind_group(0, &b.bind_group, &[]);
            pass.dispatch_workgroups(x, y, 1);
        }
        pass.set_pipeline(&self.pipelines.normals);
        pass.set_bind_group(0, &self.normals_group, &[]);
        pass.dispatch_workgroups(x, y, 1);
        Ok(())
    }

    /// Records drawing the deformed face into an open render pass whose attachments match
    /// [`Pipelines`] (the frame uniforms must have been written).
    pub fn draw(&self, pass: &mut wgpu::RenderPass<'_>, wireframe: bool) {
        pass.set_bind_group(0, &self.frame_group, &[]);
        pass.set_vertex_buffer(0, self.deformed.slice(..));
        pass.set_vertex_buffer(1, self.normals.slice(..));
        pass.set_pipeline(&self.pipelines.surface);
        pass.set_index_buffer(self.triangles.slice(..), wgpu::IndexFormat::Uint32);
        pass.draw_indexed(0..self.triangle_indices, 0, 0..1);
        if wireframe && self.edge_indices > 0 {
            pass.set_pipeline(&self.pipelines.wire);
            pass.set_index_buffer(self.edges.slice(..), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(0..self.edge_indices, 0, 0..1);
        }
    }

    /// One whole frame into `target`: uploads new coefficients, writes the frame's weights and
    /// uniforms (the camera at the target's aspect ratio), records the compute passes and the
    /// render pass. The window (egui callback) and the headless modes both draw through this.
    pub fn encode_frame(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        target: &RenderTarget,
        frame: &Frame,
    ) -> Result<()> {
        if target.samples != self.pipelines.samples {
            return Err(Error::Gpu(format!(
                "target has {} samples per pixel, the pipelines {}",
                target.samples, self.pipelines.samples
            )));
        }
        if self.uploaded != frame.coefficients.generation {
            self.upload(device, queue, &frame.coefficients)?;
        }
        let [w, h] = target.size;
        let view = frame.camera.view(w as f32 / h as f32);
        let uniforms = FrameUniforms::new(&view, &frame.pose, frame.look);
        queue.write_buffer(&self.frame, 0, bytemuck::bytes_of(&uniforms));
        self.encode_compute(queue, encoder, &frame.weights)?;
        let mut pass = target.begin_pass(encoder, frame.clear);
        self.draw(&mut pass, frame.wireframe);
        Ok(())
    }

    /// The compute output, `[x, y, z, displacement]` and `[nx, ny, nz, 0]` per vertex (blocks
    /// until the GPU is done; for tests and inspection).
    pub fn read_vertices(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
    ) -> Result<(Vec<Vec4>, Vec<Vec4>)> {
        let len = 16 * u64::from(self.vertex_count);
        let read = |b: &wgpu::Buffer| -> Result<Vec<Vec4>> {
            let bytes = context::read_buffer(device, queue, b, len)?;
            Ok(bytemuck::pod_collect_to_vec(&bytes))
        };
        Ok((read(&self.deformed)?, read(&self.normals)?))
    }
}
