//! `#[repr(C)]` types shared with the shaders, field for field (see the WGSL `struct`s).
//! Matrices are column-major `[column][row]`, as WGSL `mat4x4<f32>` and
//! [`facegen_core::Pose::matrix`].

use bytemuck::{Pod, Zeroable};

/// `deform.wgsl` `Params`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct DeformParams {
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
    pub vertex_count: u32,
    pub pad: [u32; 3],
}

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

/// `shade.wgsl` `Frame`: camera, head pose, lights and display options of one frame.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct FrameUniforms {
    pub clip_from_world: [[f32; 4]; 4],
    /// The head pose (Eq. 14), [`facegen_core::Pose::matrix`]; identity without head motion.
    pub world_from_canonical: [[f32; 4]; 4],
    pub eye: [f32; 4],
    pub key_light: [f32; 4],
    pub fill_light: [f32; 4],
    pub up: [f32; 4],
    /// Linear RGB base colour, a = highlight strength.
    pub surface: [f32; 4],
    /// Linear RGB wire colour, a = opacity.
    pub wire: [f32; 4],
    /// x: colour map on (1) or off (0); y: displacement at the top of the map (data units).
    pub map: [f32; 4],
}

/// `blit.wgsl` `Blit`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct BlitParams {
    pub decode_srgb: u32,
    pub pad: [u32; 3],
}

/// One vertex as the compute passes write it and the render pass reads it: `deformed` holds
/// `[x, y, z, displacement]`, `normals` holds `[nx, ny, nz, 0]`.
pub type Vec4 = [f32; 4];
