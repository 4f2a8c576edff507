//! Offscreen rendering without a window or X server: `facegen view --screenshot` and
//! `--bench`, and the tests. The GPU work goes through the same
//! [`FaceRenderer::encode_frame`] as the window.

use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

use facegen_core::{Mix, Model};

use crate::gpu::context::{self, GpuContext};
use crate::gpu::renderer::FaceRenderer;
use crate::gpu::target::RenderTarget;
use crate::state::{ViewOptions, ViewerState};
use crate::{Error, Result};

/// A device, a face renderer and an offscreen image.
pub struct Headless {
    /// The device.
    pub ctx: GpuContext,
    /// The model's buffers and pipelines.
    pub renderer: FaceRenderer,
    /// The image drawn into.
    pub target: RenderTarget,
}

impl Headless {
    /// `samples`: per pixel (1 or 4; `None`: [`context::live_samples`]).
    pub fn new(model: &Model, size: [u32; 2], samples: Option<u32>) -> Result<Self> {
        Self::with_context(GpuContext::headless()?, model, size, samples)
    }

    /// As [`Headless::new`], on a device already opened (with other limits, say).
    pub fn with_context(
        ctx: GpuContext,
        model: &Model,
        size: [u32; 2],
        samples: Option<u32>,
    ) -> Result<Self> {
        let samples = context::live_samples(&ctx.adapter, samples);
        let renderer = FaceRenderer::new(&ctx.device, model, samples)?;
        let target = context::checked(&ctx.device, "creating the face image", || {
            RenderTarget::new(&ctx.device, size, samples)
        })?;
        Ok(Self {
            ctx,
            renderer,
            target,
        })
    }

    /// Draws the state's current frame and waits for the GPU.
    pub fn draw(&mut self, state: &ViewerState) -> Result<()> {
        let frame = state.frame();
        let (device, queue) = (&self.ctx.device, &self.ctx.queue);
        context::checked(device, "drawing the face", || {
            let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("frame"),
            });
            self.renderer
                .encode_frame(device, queue, &mut encoder, &self.target, &frame)?;
            queue.submit([encoder.finish()]);
            Ok(())
        })?;
        self.ctx.wait()
    }

    /// Draws the state's current frame and reads the image back.
    pub fn render(&mut self, state: &ViewerState) -> Result<image::RgbaImage> {
        self.draw(state)?;
        context::checked(&self.ctx.device, "reading the face image back", || {
            self.target.read_image(&self.ctx.device, &self.ctx.queue)
        })
    }
}

/// `WxH` -> `[W, H]`.
pub fn parse_size(text: &str) -> Result<[u32; 2]> {
    let bad = || {
        Error::Settings(format!(
            "--size: '{text}' is not WIDTHxHEIGHT (for example 1280x720)"
        ))
    };
    let (w, h) = text.split_once(['x', 'X']).ok_or_else(bad)?;
    let w: u32 = w.trim().parse().map_err(|_| bad())?;
    let h: u32 = h.trim().parse().map_err(|_| bad())?;
    if w == 0 || h == 0 || w > 16_384 || h > 16_384 {
        return Err(Error::Settings(format!(
            "--size: {w}x{h} is out of range (1 to 16384 pixels a side)"
        )));
    }
    Ok([w, h])
}

/// Renders one frame of `options` at `size` and writes it to `path` as PNG (atomically).
/// Returns the adapter's description.
pub fn screenshot(
    model: Arc<Model>,
    options: ViewOptions,
    size: [u32; 2],
    path: &Path,
) -> Result<String> {
    let mut headless = Headless::new(&model, size, Some(options.samples.unwrap_or(4)))?;
    let state = ViewerState::new(model, options);
    let image = headless.render(&state)?;
    let mut png = Vec::new();
    image
        .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .map_err(|e| Error::Write {
            path: path.into(),
            message: format!("encoding PNG: {e}"),
        })?;
    facegen_core::fs::write_atomically(path, |w| w.write_all(&png))?;
    Ok(headless.ctx.adapter_summary())
}

/// Mean and 95th percentile of durations, in milliseconds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Timing {
    /// Mean time, milliseconds.
    pub mean_ms: f64,
    /// 95th percentile, milliseconds.
    pub p95_ms: f64,
    /// Samples measured.
    pub count: usize,
}

impl Timing {
    /// Mean and 95th percentile of `samples`.
    #[must_use]
    pub fn of(samples: &[Duration]) -> Self {
        let mut ms: Vec<f64> = samples.iter().map(|d| d.as_secs_f64() * 1e3).collect();
        ms.sort_by(f64::total_cmp);
        let mean_ms = ms.iter().sum::<f64>() / ms.len().max(1) as f64;
        let p95_ms = ms
            .get(((ms.len() as f64 * 0.95).ceil() as usize).saturating_sub(1))
            .copied()
            .unwrap_or(0.0);
        Self {
            mean_ms,
            p95_ms,
            count: ms.len(),
        }
    }
}

/// What `facegen view --bench` measures.
#[derive(Clone, Debug, PartialEq)]
pub struct BenchReport {
    /// The adapter ([`context::adapter_summary`]).
    pub adapter: String,
    /// Image width and height, pixels.
    pub size: [u32; 2],
    /// Samples per pixel.
    pub samples: u32,
    /// V: vertices of the model.
    pub vertices: usize,
    /// Triangles drawn.
    pub triangles: usize,
    /// K: kernel terms per frame.
    pub terms: usize,
    /// Compute + draw of one frame, submitted and waited for (no readback, no present).
    pub frame: Timing,
    /// The two compute passes alone (positions, normals).
    pub compute: Timing,
    /// Baseline: one frame on the CPU, `Face::frame_into` (positions with head motion, no normals).
    pub cpu_frame: Timing,
    /// A mix change the viewer's way: `coefficients_into` on the CPU + upload of K x 3V floats.
    pub mix_cpu: Timing,
    /// The CPU part of `mix_cpu`.
    pub mix_cpu_compute: Timing,
    /// Bytes uploaded per mix change.
    pub upload_bytes: usize,
    /// Why the positions were computed on the CPU ([`FaceRenderer::cpu_fallback`]), if they were.
    pub cpu_fallback: Option<String>,
}

impl std::fmt::Display for BenchReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mb = |b: usize| b as f64 / 1e6;
        writeln!(f, "adapter: {}", self.adapter)?;
        writeln!(
            f,
            "model: {} vertices, {} triangles, K = {} kernel terms; image {}x{}, samples per pixel: {}",
            self.vertices, self.triangles, self.terms, self.size[0], self.size[1], self.samples
        )?;
        let t = |x: &Timing| {
            format!(
                "mean {:.3} ms, p95 {:.3} ms ({} runs)",
                x.mean_ms, x.p95_ms, x.count
            )
        };
        writeln!(
            f,
            "frame (compute + draw, waited for): {}, {:.1} fps",
            t(&self.frame),
            1e3 / self.frame.mean_ms
        )?;
        writeln!(
            f,
            "compute only (positions + normals) per evaluation: {}",
            t(&self.compute)
        )?;
        writeln!(
            f,
            "  baseline, CPU Face::frame_into (positions only): {}",
            t(&self.cpu_frame)
        )?;
        write!(
            f,
            "mix change, B(s,e) on the CPU + upload of {:.1} MB (used): {} [CPU part: mean {:.3} ms]",
            mb(self.upload_bytes),
            t(&self.mix_cpu),
            self.mix_cpu_compute.mean_ms
        )?;
        if let Some(note) = &self.cpu_fallback {
            write!(f, "\nnote: {note}")?;
        }
        Ok(())
    }
}

/// Mix changes timed by [`bench()`] (after one untimed warm-up change).
pub const MIX_CHANGES: usize = 20;

/// The two mixes [`bench()`] alternates between, so that every change is real: the first person
/// performing the first expression, the last person the last one.
#[must_use]
pub fn bench_mixes(model: &Model) -> [Mix; 2] {
    let p = model.persons().len();
    let x = model.expressions().len();
    [Mix::cell(model, 0, 0), Mix::cell(model, p - 1, x - 1)]
}

/// Renders `frames` frames offscreen at `size` while playing, and times the parts.
pub fn bench(
    model: Arc<Model>,
    options: ViewOptions,
    size: [u32; 2],
    frames: usize,
) -> Result<BenchReport> {
    let frames = frames.max(1);
    let mut headless = Headless::new(&model, size, options.samples)?;
    let mut state = ViewerState::new(model, options);
    let model = Arc::clone(state.model());
    state.playback.playing = true;
    let step = 1.0 / 60.0;
    for _ in 0..10 {
        state
            .playback
            .advance(step, state.animation.duration_secs());
        headless.draw(&state)?;
    }
    let mut frame_times = Vec::with_capacity(frames);
    for _ in 0..frames {
        let start = Instant::now();
        state
            .playback
            .advance(step, state.animation.duration_secs());
        headless.draw(&state)?;
        frame_times.push(start.elapsed());
    }

    let (device, queue) = (&headless.ctx.device, &headless.ctx.queue);
    let mut compute_times = Vec::with_capacity(frames);
    for i in 0..frames {
        let start = Instant::now();
        let inputs = state.animation.frame(i as f64 / frames as f64, true);
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("compute"),
        });
        headless
            .renderer
            .encode_compute(queue, &mut encoder, &inputs.weights)?;
        queue.submit([encoder.finish()]);
        headless.ctx.wait()?;
        compute_times.push(start.elapsed());
    }

    let face = model.face(state.animation.from());
    let mut out = vec![0.0_f32; 3 * model.vertex_count()];
    let cpu_times: Vec<Duration> = (0..frames)
        .map(|i| {
            let start = Instant::now();
            face.frame_into(i as f64 / frames as f64, true, &mut out);
            start.elapsed()
        })
        .collect();

    let mixes = bench_mixes(&model);
    let changes = MIX_CHANGES;
    let (mut mix_total, mut mix_cpu) = (Vec::new(), Vec::new());
    // Index 0 is a warm-up (first use of buffers and pipelines), not timed.
    for i in 0..=changes {
        let start = Instant::now();
        state.animation.set_mix(mixes[i % 2].clone(), None);
        headless
            .renderer
            .upload(device, queue, state.animation.coefficients())?;
        queue.submit([]);
        headless.ctx.wait()?;
        if i > 0 {
            mix_total.push(start.elapsed());
            mix_cpu.push(state.animation.last_update);
        }
    }
    Ok(BenchReport {
        adapter: headless.ctx.adapter_summary(),
        size,
        samples: headless.renderer.samples(),
        vertices: model.vertex_count(),
        triangles: model.topology().triangles().len(),
        terms: model.kernel_len(),
        frame: Timing::of(&frame_times),
        compute: Timing::of(&compute_times),
        cpu_frame: Timing::of(&cpu_times),
        mix_cpu: Timing::of(&mix_total),
        mix_cpu_compute: Timing::of(&mix_cpu),
        upload_bytes: 4 * state.animation.coefficients().face.motion.len(),
        cpu_fallback: headless.renderer.cpu_fallback().map(str::to_owned),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_and_bad_ones_are_named() {
        assert_eq!(parse_size("1280x720").unwrap(), [1280, 720]);
        assert_eq!(parse_size("64X48").unwrap(), [64, 48]);
        for bad in ["1280", "0x10", "ax3", "100000x10"] {
            let e = parse_size(bad).unwrap_err().to_string();
            assert!(e.contains("--size"), "{bad}: {e}");
        }
    }

    #[test]
    fn percentiles() {
        let d: Vec<Duration> = (1..=100).map(Duration::from_millis).collect();
        let t = Timing::of(&d);
        assert!(
            (t.mean_ms - 50.5).abs() < 1e-9 && (t.p95_ms - 95.0).abs() < 1e-9,
            "{t:?}"
        );
    }
}
