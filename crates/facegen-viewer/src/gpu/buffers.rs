//! `#[repr(C)]` types shared with the shaders, field for field (see the WGSL `struct`s).
//! Matrices are column-major `[column][row]`, as WGSL `mat4x4<f32>` and
//! [`facegen_core::Pose::matrix`].

use bytemuck::{Pod, Zeroable};
use facegen_core::Pose;
use glam::Vec3;

use crate::scene::{Look, View};

/// `deform.wgsl` `Params`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct DeformParams {
    /// V: vertices to deform.
    pub vertex_count: u32,
    /// J: copies of (neutral, motion) in the coefficient buffers (1, or 3 for a transition).
    pub blocks: u32,
    /// K: kernel terms per motion block.
    pub terms: u32,
    /// 3V.
    pub row_len: u32,
}

/// `normals.wgsl` `Params`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct NormalParams {
    /// V: vertices whose normals are computed.
    pub vertex_count: u32,
    /// Padding to 16 bytes (WGSL uniform layout).
    pub pad: [u32; 3],
}

/// `shade.wgsl` `Frame`: camera, head pose, lights and display options of one frame.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct FrameUniforms {
    /// World to clip space, column-major.
    pub clip_from_world: [[f32; 4]; 4],
    /// The head pose (Eq. 14), [`facegen_core::Pose::matrix`]; identity without head motion.
    pub world_from_canonical: [[f32; 4]; 4],
    /// Camera position (world), w = 1.
    pub eye: [f32; 4],
    /// Unit direction toward the key light (world), w = 0.
    pub key_light: [f32; 4],
    /// Unit direction toward the fill light (world), w = 0.
    pub fill_light: [f32; 4],
    /// The camera's orbit axis (world), w = 0.
    pub up: [f32; 4],
    /// Linear RGB base colour, a = highlight strength.
    pub surface: [f32; 4],
    /// Linear RGB wire colour, a = opacity.
    pub wire: [f32; 4],
    /// x: colour map on (1) or off (0); y: displacement at the top of the map (data units).
    pub map: [f32; 4],
}

impl FrameUniforms {
    /// The uniforms of one frame: camera and lights, head pose, look (surface and wire
    /// colours; the wire is light over the colour map, dark over the plain surface).
    #[must_use]
    pub fn new(view: &View, pose: &Pose, look: Look) -> Self {
        let v4 = |v: Vec3, w: f32| [v.x, v.y, v.z, w];
        let wire = if look.colormap {
            [0.9, 0.9, 0.9, 0.35]
        } else {
            [0.02, 0.02, 0.03, 0.45]
        };
        Self {
            clip_from_world: view.clip_from_world.to_cols_array_2d(),
            world_from_canonical: pose.matrix(),
            eye: v4(view.eye, 1.0),
            key_light: v4(view.key_light, 0.0),
            fill_light: v4(view.fill_light, 0.0),
            up: v4(view.up, 0.0),
            surface: [0.62, 0.46, 0.38, 0.12],
            wire,
            map: [
                if look.colormap { 1.0 } else { 0.0 },
                look.colormap_max,
                0.0,
                0.0,
            ],
        }
    }
}

/// `blit.wgsl` `Blit`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct BlitParams {
    /// 1 when the target format is sRGB: the blit decodes the sRGB-encoded image first.
    pub decode_srgb: u32,
    /// Padding to 16 bytes (WGSL uniform layout).
    pub pad: [u32; 3],
}

/// One vertex as the compute passes write it and the render pass reads it: `deformed` holds
/// `[x, y, z, displacement]`, `normals` holds `[nx, ny, nz, 0]`.
pub type Vec4 = [f32; 4];
