//! A wgpu device without a window: for `--screenshot`, `--bench` and the tests.
//!
//! The backend follows `WGPU_BACKEND` (`vulkan`, `gl`, ...) when it is set. Without a GPU,
//! Mesa's lavapipe (package `mesa-vulkan-drivers`) is a Vulkan adapter running on the CPU.
//!
//! wgpu reports most errors (a pipeline the device cannot build, a binding over a limit, out of
//! memory) not as return values but to the device's error handler, whose default panics. The
//! viewer's device work runs inside [`checked`], whose error scopes turn them into an
//! [`Error::Gpu`] that names the work.

use crate::{Error, Result};

/// Instance, adapter, device and queue.
pub struct GpuContext {
    /// The wgpu instance the adapter came from.
    pub instance: wgpu::Instance,
    /// The adapter (hardware, or a software one such as lavapipe).
    pub adapter: wgpu::Adapter,
    /// The device, with the limits the viewer asks for.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
}

impl GpuContext {
    /// Opens the best adapter there is (a GPU before a software one), headless.
    pub fn headless() -> Result<Self> {
        Self::headless_with_limits(|_| {})
    }

    /// As [`GpuContext::headless`], with the device's limits changed by `adjust` after the
    /// viewer has chosen them ([`device_descriptor`]): to see what a smaller GPU would do (tests
    /// lower `max_storage_buffer_binding_size`, for one). Limits above the adapter's fail here.
    pub fn headless_with_limits(adjust: impl FnOnce(&mut wgpu::Limits)) -> Result<Self> {
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: None,
            apply_limit_buckets: false,
        }))
        .map_err(|e| Error::NoAdapter(e.to_string()))?;
        let mut descriptor = device_descriptor(&adapter);
        adjust(&mut descriptor.required_limits);
        let (device, queue) =
            pollster::block_on(adapter.request_device(&descriptor)).map_err(|e| {
                Error::NoAdapter(format!(
                    "{} would not open a device: {e}",
                    adapter.get_info().name
                ))
            })?;
        Ok(Self {
            instance,
            adapter,
            device,
            queue,
        })
    }

    /// "name (backend, device type)".
    #[must_use]
    pub fn adapter_summary(&self) -> String {
        adapter_summary(&self.adapter)
    }

    /// Waits until the GPU has finished everything submitted.
    pub fn wait(&self) -> Result<()> {
        wait(&self.device)
    }

    /// An egui-wgpu render state on this device, drawing to `format` (what eframe makes for
    /// the window): to render the whole viewer offscreen, panel included (tests, pictures).
    #[must_use]
    pub fn into_render_state(self, format: wgpu::TextureFormat) -> egui_wgpu::RenderState {
        let renderer = egui_wgpu::Renderer::new(
            &self.device,
            format,
            egui_wgpu::RendererOptions::PREDICTABLE,
        );
        egui_wgpu::RenderState {
            available_adapters: vec![self.adapter.clone()],
            adapter: self.adapter,
            instance: self.instance,
            device: self.device,
            queue: self.queue,
            target_format: format,
            renderer: std::sync::Arc::new(egui::mutex::RwLock::new(renderer)),
        }
    }
}

/// The device the viewer asks for: default features, and the adapter's own buffer limits (so
/// that large meshes fit where the hardware allows).
#[must_use]
pub fn device_descriptor(adapter: &wgpu::Adapter) -> wgpu::DeviceDescriptor<'static> {
    let supported = adapter.limits();
    wgpu::DeviceDescriptor {
        label: Some("facegen viewer"),
        required_limits: wgpu::Limits {
            max_buffer_size: supported.max_buffer_size,
            max_storage_buffer_binding_size: supported.max_storage_buffer_binding_size,
            ..wgpu::Limits::default().using_resolution(supported.clone())
        },
        ..Default::default()
    }
}

/// Samples per pixel for live drawing: `requested`, or 4 on a GPU and 1 on a software adapter.
#[must_use]
pub fn live_samples(adapter: &wgpu::Adapter, requested: Option<u32>) -> u32 {
    requested.unwrap_or(if adapter.get_info().device_type == wgpu::DeviceType::Cpu {
        1
    } else {
        4
    })
}

/// "name (backend, device type, driver)".
#[must_use]
pub fn adapter_summary(adapter: &wgpu::Adapter) -> String {
    let info = adapter.get_info();
    let driver = if info.driver_info.is_empty() {
        String::new()
    } else {
        format!(", {}", info.driver_info)
    };
    format!(
        "{} ({:?}, {:?}{driver})",
        info.name, info.backend, info.device_type
    )
}

/// Runs `work` (device calls) inside error scopes for validation, out-of-memory and internal
/// errors, and returns the first error they caught as [`Error::Gpu`] "`what`: ...", on one line,
/// instead of leaving it to wgpu's default handler, which panics. Errors that `work` returns
/// itself come second: a caught wgpu error is usually their cause. Scopes belong to the calling
/// thread, as the work does.
pub fn checked<T>(
    device: &wgpu::Device,
    what: &str,
    work: impl FnOnce() -> Result<T>,
) -> Result<T> {
    let out_of_memory = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
    let internal = device.push_error_scope(wgpu::ErrorFilter::Internal);
    let validation = device.push_error_scope(wgpu::ErrorFilter::Validation);
    let result = work();
    // Innermost first; the pops take effect at once, the futures are ready on native backends.
    let caught = [
        pollster::block_on(validation.pop()),
        pollster::block_on(internal.pop()),
        pollster::block_on(out_of_memory.pop()),
    ];
    match caught.into_iter().flatten().next() {
        Some(e) => Err(Error::Gpu(format!("{what}: {}", one_line(&e)))),
        None => result,
    }
}

/// A wgpu error's report ("Validation Error", "Caused by:", the chain of causes, one per line)
/// on one line.
fn one_line(e: &wgpu::Error) -> String {
    e.to_string()
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && *l != "Caused by:")
        .collect::<Vec<_>>()
        .join(": ")
}

/// Blocks until the device is idle (at most 60 s: a software adapter can be slow).
pub fn wait(device: &wgpu::Device) -> Result<()> {
    device
        .poll(wgpu::PollType::Wait {
            submission_index: None,
            timeout: Some(std::time::Duration::from_mins(1)),
        })
        .map(|_| ())
        .map_err(|e| Error::Gpu(format!("waiting for the GPU: {e}")))
}

/// Copies a buffer's first `len` bytes back to the CPU (for tests and screenshots).
pub fn read_buffer(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    source: &wgpu::Buffer,
    len: u64,
) -> Result<Vec<u8>> {
    checked(device, "reading a buffer back", || {
        let staging = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: len,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("readback"),
        });
        encoder.copy_buffer_to_buffer(source, 0, &staging, 0, len);
        queue.submit([encoder.finish()]);
        map_read(device, &staging)
    })
}

/// Maps a `MAP_READ` buffer and returns its bytes.
pub fn map_read(device: &wgpu::Device, buffer: &wgpu::Buffer) -> Result<Vec<u8>> {
    let slice = buffer.slice(..);
    let (send, receive) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        let _ = send.send(r);
    });
    wait(device)?;
    receive
        .recv()
        .map_err(|e| Error::Gpu(format!("buffer mapping never completed: {e}")))?
        .map_err(|e| Error::Gpu(format!("mapping a buffer for reading: {e}")))?;
    let bytes = slice
        .get_mapped_range()
        .map_err(|e| Error::Gpu(format!("reading a mapped buffer: {e}")))?
        .to_vec();
    buffer.unmap();
    Ok(bytes)
}
