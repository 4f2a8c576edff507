//! # facegen-viewer
//!
//! A live viewer for facegen models: an animator plays and edits an expression (style,
//! expression and geometry mixes, transitions within a cycle, geometry morphs) while the GPU
//! synthesizes every frame. It uses only facegen-core's public API, as an app embedding the
//! library would.
//!
//! Per frame the CPU computes the kernel vector `psi(x_t)` for the current phase (K floats,
//! Eq. 4) and the head pose (Eq. 10-11, the model matrix); a compute shader evaluates
//! `n(g) + B(s, e) psi(x_t)` for every vertex (Eq. 9, 14), a second one the normals, and the
//! render pass draws the result. Vertex data is never uploaded per frame. When the mix changes,
//! `B(s, e)` (Eq. 8) is recomputed on the CPU and uploaded once ([`animation`]).
//!
//! Layout: [`animation`] (CPU math per mix and per frame), [`state`] (what the animator edits),
//! [`scene`] (camera, lights, and the [`scene::Frame`] the state describes and the renderer
//! draws), [`gpu`] (device, buffers, pipelines, renderer), `shaders/*.wgsl`, [`ui`] (egui panel
//! and 3D view), [`app`] (the window), [`headless`] (screenshots, benchmark, tests; same GPU
//! code path as the window), [`export`] (the export button), [`rig`] (a blendshape rig driven
//! by the face shown: its weight curves and exports).

pub mod animation;
pub mod app;
pub mod error;
pub mod export;
pub mod gpu;
pub mod headless;
pub mod rig;
pub mod scene;
pub mod state;
pub mod ui;

pub use app::{ViewerApp, run_window};
pub use error::{Error, Result};
pub use headless::{BenchReport, Headless, bench, parse_size, screenshot};
pub use rig::{RigCurves, ViewerRig};
pub use state::{ViewOptions, ViewerState};
