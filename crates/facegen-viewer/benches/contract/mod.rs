//! The alternative to recomputing `B(s, e)` on the CPU when the mix changes: keep the
//! motion basis `F` (r3 x K 3V, [`facegen_core::decompose::Tucker::basis`]) on the GPU and
//! contract it there with the r3 basis weights `w = A x1 s x2 e` (`contract.wgsl`).
//!
//! Only measured, never used by the viewer (which takes the CPU way, see the README): it lives
//! with the benchmark (`benches/viewer.rs` times both ways) and the test that checks it against
//! the CPU (`tests/gpu_compute.rs`), which include this file. It is built from the viewer's
//! public GPU helpers, as any other compute pass outside the library would be.

use bytemuck::{Pod, Zeroable, cast_slice};
use facegen_core::{Mix, Model};
use facegen_viewer::gpu::context;
use facegen_viewer::gpu::pipelines::{bind_buffers, compute, compute_layout, workgroups};
use facegen_viewer::{Error, Result};
use wgpu::util::DeviceExt as _;

/// The WGSL source.
pub const SOURCE: &str = include_str!("contract.wgsl");

/// Threads per workgroup (one thread per output float); the shader's `override GROUP`.
pub const GROUP: u32 = 256;

/// `contract.wgsl` `Params`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct ContractParams {
    /// D: floats in the contracted output.
    pub len: u32,
    /// r3: basis rows.
    pub rank: u32,
    pub pad: [u32; 2],
}

pub struct GpuContraction {
    pipeline: wgpu::ComputePipeline,
    bind_group: wgpu::BindGroup,
    weights: wgpu::Buffer,
    out: wgpu::Buffer,
    len: u32,
    rank: usize,
}

impl GpuContraction {
    /// Uploads the motion basis of `model`.
    pub fn new(device: &wgpu::Device, model: &Model) -> Result<Self> {
        use wgpu::BufferUsages as U;
        let tucker = model.motion_decomposition();
        let rank = tucker.ranks[2];
        let bytes = 4 * tucker.basis.len() as u64;
        let limits = device.limits();
        if bytes
            > limits
                .max_storage_buffer_binding_size
                .min(limits.max_buffer_size)
        {
            return Err(Error::TooLarge(format!(
                "the motion basis needs {bytes} bytes"
            )));
        }
        let len = u32::try_from(tucker.dim)
            .map_err(|_| Error::TooLarge(format!("{} coefficients", tucker.dim)))?;
        let layout = compute_layout(device, "contract", &[true, true, false]);
        let pipeline = compute(device, "contract.wgsl", SOURCE, &layout, GROUP);
        let init = |label, contents: &[u8], usage| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents,
                usage,
            })
        };
        let params = init(
            "contract params",
            bytemuck::bytes_of(&ContractParams {
                len,
                rank: rank as u32,
                pad: [0; 2],
            }),
            U::UNIFORM,
        );
        let basis = init("motion basis", cast_slice(&tucker.basis), U::STORAGE);
        let weights = init(
            "basis weights",
            cast_slice(&vec![0.0_f32; rank.max(4)]),
            U::STORAGE | U::COPY_DST,
        );
        let out = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("contracted motion"),
            size: bytes / rank.max(1) as u64,
            usage: U::STORAGE | U::COPY_SRC,
            mapped_at_creation: false,
        });
        let bind_group = bind_buffers(
            device,
            "contract",
            &layout,
            &[&params, &weights, &basis, &out],
        );
        Ok(Self {
            pipeline,
            bind_group,
            weights,
            out,
            len,
            rank,
        })
    }

    /// The r3 basis weights of `mix`'s motion (Eq. 8 without the mode-3 product).
    #[must_use]
    pub fn basis_weights(model: &Model, mix: &Mix) -> Vec<f32> {
        let s = model.style_vector(&mix.style);
        let e = model.expression_vector(&mix.expression);
        model
            .motion_decomposition()
            .basis_weights(&s, &e)
            .iter()
            .map(|&w| w as f32)
            .collect()
    }

    /// Contracts the basis for `mix` on the GPU and waits for it.
    pub fn run(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        model: &Model,
        mix: &Mix,
    ) -> Result<()> {
        let w = Self::basis_weights(model, mix);
        debug_assert_eq!(w.len(), self.rank);
        queue.write_buffer(&self.weights, 0, cast_slice(&w));
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("contract"),
        });
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("contract"),
                timestamp_writes: None,
            });
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &self.bind_group, &[]);
            let (x, y) = workgroups(self.len, GROUP);
            pass.dispatch_workgroups(x, y, 1);
        }
        queue.submit([encoder.finish()]);
        context::wait(device)
    }

    /// The contracted motion coefficients (K x 3V).
    pub fn read(&self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<Vec<f32>> {
        let bytes = context::read_buffer(device, queue, &self.out, 4 * u64::from(self.len))?;
        Ok(bytemuck::pod_collect_to_vec(&bytes))
    }
}
