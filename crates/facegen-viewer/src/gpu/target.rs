//! The offscreen image a face is drawn into: colour ([`COLOR_FORMAT`], sRGB-encoded values),
//! depth, and a multisampled colour buffer resolved into the image when `samples > 1`.

use wgpu::TextureUsages as U;

use super::context;
use super::pipelines::{COLOR_FORMAT, DEPTH_FORMAT};
use crate::{Error, Result};

/// A colour image with the depth (and multisampled colour) buffers a face is drawn with.
pub struct RenderTarget {
    /// Width and height in pixels.
    pub size: [u32; 2],
    /// Samples per pixel of the depth and multisampled buffers (1 or 4).
    pub samples: u32,
    /// The image (single-sampled, [`COLOR_FORMAT`]).
    pub color: wgpu::Texture,
    /// A view of the whole image.
    pub color_view: wgpu::TextureView,
    multisampled_view: Option<wgpu::TextureView>,
    depth_view: wgpu::TextureView,
}

impl RenderTarget {
    /// A new `size` image that can be drawn, sampled and copied from.
    pub fn new(device: &wgpu::Device, size: [u32; 2], samples: u32) -> Result<Self> {
        let max = device.limits().max_texture_dimension_2d;
        if size[0] == 0 || size[1] == 0 || size[0] > max || size[1] > max {
            return Err(Error::Settings(format!(
                "image size {}x{} is outside what the GPU draws (1 to {max} pixels a side)",
                size[0], size[1]
            )));
        }
        let color = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("face image"),
            size: wgpu::Extent3d {
                width: size[0],
                height: size[1],
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: COLOR_FORMAT,
            usage: U::RENDER_ATTACHMENT | U::TEXTURE_BINDING | U::COPY_SRC,
            view_formats: &[],
        });
        Self::for_texture(device, &color, samples)
    }

    /// Draws into the app's own `texture`: a 2-D, single-sampled [`COLOR_FORMAT`] texture with
    /// `RENDER_ATTACHMENT` usage (the face is written sRGB-encoded, as for an `Rgba8UnormSrgb`
    /// view). The depth and multisampled buffers are made here. [`RenderTarget::read_image`]
    /// also needs `COPY_SRC`.
    pub fn for_texture(
        device: &wgpu::Device,
        texture: &wgpu::Texture,
        samples: u32,
    ) -> Result<Self> {
        let problem = if texture.format() != COLOR_FORMAT {
            Some(format!(
                "its format is {:?}, not {COLOR_FORMAT:?}",
                texture.format()
            ))
        } else if !texture.usage().contains(U::RENDER_ATTACHMENT) {
            Some("it lacks RENDER_ATTACHMENT usage".to_owned())
        } else if texture.sample_count() != 1 || texture.dimension() != wgpu::TextureDimension::D2 {
            Some("it is not a single-sampled 2-D texture".to_owned())
        } else {
            None
        };
        if let Some(problem) = problem {
            return Err(Error::Settings(format!(
                "cannot draw the face into the texture: {problem}"
            )));
        }
        let extent = wgpu::Extent3d {
            depth_or_array_layers: 1,
            ..texture.size()
        };
        let buffer = |label, format, usage| {
            device
                .create_texture(&wgpu::TextureDescriptor {
                    label: Some(label),
                    size: extent,
                    mip_level_count: 1,
                    sample_count: samples,
                    dimension: wgpu::TextureDimension::D2,
                    format,
                    usage,
                    view_formats: &[],
                })
                .create_view(&wgpu::TextureViewDescriptor::default())
        };
        let multisampled_view = (samples > 1).then(|| {
            buffer(
                "face image (multisampled)",
                COLOR_FORMAT,
                U::RENDER_ATTACHMENT,
            )
        });
        let depth_view = buffer("face depth", DEPTH_FORMAT, U::RENDER_ATTACHMENT);
        Ok(Self {
            size: [extent.width, extent.height],
            samples,
            color: texture.clone(),
            color_view: texture.create_view(&wgpu::TextureViewDescriptor::default()),
            multisampled_view,
            depth_view,
        })
    }

    /// Begins a render pass that clears to `clear` (sRGB-encoded) and draws into the image.
    pub fn begin_pass<'e>(
        &self,
        encoder: &'e mut wgpu::CommandEncoder,
        clear: [f64; 4],
    ) -> wgpu::RenderPass<'e> {
        let [r, g, b, a] = clear;
        let (view, resolve_target) = match &self.multisampled_view {
            Some(ms) => (ms, Some(&self.color_view)),
            None => (&self.color_view, None),
        };
        encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("face"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view,
                resolve_target,
                depth_slice: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color { r, g, b, a }),
                    // The multisampled buffer is only needed until it is resolved.
                    store: if resolve_target.is_some() {
                        wgpu::StoreOp::Discard
                    } else {
                        wgpu::StoreOp::Store
                    },
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &self.depth_view,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        })
    }

    /// Copies the image back to the CPU.
    pub fn read_image(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
    ) -> Result<image::RgbaImage> {
        let [w, h] = self.size;
        let row = 4 * w;
        let padded =
            row.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let staging = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("image readback"),
            size: u64::from(padded) * u64::from(h),
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("image readback"),
        });
        encoder.copy_texture_to_buffer(
            self.color.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &staging,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(padded),
                    rows_per_image: None,
                },
            },
            wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
        );
        queue.submit([encoder.finish()]);
        let bytes = context::map_read(device, &staging)?;
        let pixels: Vec<u8> = bytes
            .chunks_exact(padded as usize)
            .flat_map(|r| &r[..row as usize])
            .copied()
            .collect();
        image::RgbaImage::from_raw(w, h, pixels)
            .ok_or_else(|| Error::Gpu("image readback has the wrong size".into()))
    }
}
