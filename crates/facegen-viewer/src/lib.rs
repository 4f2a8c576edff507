//! # facegen-viewer
//!
//! Faces from facegen models on the GPU, in egui and wgpu: a widget for your own app
//! ([`FaceView`]), offscreen frames into your own texture ([`gpu`]), and the live viewer that
//! `facegen view` opens, built on the same widget. It uses only facegen-core's public API, as
//! any app embedding the library would.
//!
//! Per frame the CPU computes the kernel vector `psi(x_t)` for the current phase (K floats,
//! Eq. 4) and the head pose (Eq. 10-11, the model matrix); a compute shader evaluates
//! `n(g) + B(s, e) psi(x_t)` for every vertex (Eq. 9, 14), a second one the normals, and the
//! render pass draws the result. Vertex data is never uploaded per frame. When the mix changes,
//! `B(s, e)` (Eq. 8) is recomputed on the CPU and uploaded once ([`Animation`]).
//!
//! **In your egui app**: [`FaceView::install`] once, then `ui.add(FaceView::of_mix(&model, &mix,
//! None))` in any `Ui` (the `face_widget` example). **Into your own texture**:
//! [`gpu::renderer::FaceRenderer`] draws a [`Frame`] of an [`Animation`] into a
//! [`gpu::target::RenderTarget`] made on your texture (the `offscreen_texture` example).
//! **The viewer**: [`ViewerApp`] in any `Ui`, or [`run_window`] for its own window (feature
//! `window`, on by default; without it the crate needs no windowing library).
//!
//! Layout: [`animation`] (CPU math per mix and per frame), [`scene`] (camera, lights, shading
//! and the [`Frame`] the renderer draws), [`widget`] (the face view), [`gpu`] (device, buffers,
//! pipelines, renderer, `shaders/*.wgsl`), [`state`] (what the viewer's animator edits),
//! [`ui`] (the viewer's panel), [`app`] (the viewer in a `Ui`), `window` (the viewer's window),
//! [`headless`] (screenshots, benchmark, tests; the same GPU path), [`export`] (the export
//! button), [`rig`] (a blendshape rig driven by the face shown).

#![warn(missing_docs)]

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
pub mod widget;
#[cfg(feature = "window")]
pub mod window;

pub use animation::Animation;
pub use app::ViewerApp;
pub use error::{Error, Result};
pub use headless::{BenchReport, Headless, bench, parse_size, screenshot};
pub use rig::{RigCurves, ViewerRig};
pub use scene::{Camera, Frame, Shading};
pub use state::{Playback, ViewOptions, ViewerState};
pub use widget::FaceView;
#[cfg(feature = "window")]
pub use window::run_window;
