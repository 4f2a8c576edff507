//! # facegen-core
//!
//! Learns how people perform facial expressions from tracked 3D face sequences and synthesizes
//! new ones, after Lee & Samaras, "Analysis and Synthesis of Facial Expressions Using
//! Decomposable Nonlinear Generative Models".
//!
//! The modules follow the pipeline in the order data flows:
//! [`read`] -> [`align`] (head motion, Eq. 1-2) -> [`embed`] (Eq. 3) -> [`map`] (GRBF, Eq. 4-6)
//! -> [`decompose`] (HOSVD, Eq. 7) -> [`geometry`] (Eq. 12-13) and [`head`] (Eq. 10-11)
//! -> [`model`] -> [`synthesize`] (Eq. 8-9, 14-16) -> [`evaluate`] -> [`estimate`] (Eq. 17) ->
//! [`train`](mod@train) -> [`crossval`] -> [`rig`] (blendshape rigs driven by the model) ->
//! [`export`]. Each imports only modules before it.
//! What several stages share sits below them all: [`error`], [`fs`] (atomic writes),
//! [`memory`] (what a size from the user or a file may allocate),
//! [`mesh`], [`kernel`] (the GRBF kernel `φ`, `ψ(x)` and its ranges), [`config`] and
//! [`dataset`] (the sequence types). [`train()`] runs the training stages; [`Model`] is the
//! fitted, immutable result, and [`Face`] the model specialised to a mix or a transition, the
//! one thing every client (synthesis, glTF, the viewer) evaluates.
//!
//! ```
//! use facegen_demo::{DemoConfig, demo_dataset}; // the built-in demo data (crate facegen-demo)
//! use facegen_core::{Mix, Synthesis, TrainConfig, train};
//!
//! let data = demo_dataset(&DemoConfig::default()); // or read::read_dataset(path)?
//! let model = train(&data, &TrainConfig::default())?;
//! let w = |n: &str, x: f32| (n.to_owned(), x);
//! let mix = Mix::from_names(
//!     &model,
//!     &[w("alice", 0.5), w("bruno", 0.5)],
//!     &[w("soft_affection", 0.75), w("devious_smirk", 0.25)],
//!     None, // geometry weights: the style weights
//! )?;
//! let frames = model.synthesize(&Synthesis { from: mix.clone(), to: None, frames: 60, timing: None, head_motion: true })?;
//! assert_eq!(frames.count, 60);
//!
//! // Per frame, allocation-free: the model specialised to the mix, at normalized time 0.4.
//! let face = model.face(&mix);
//! let mut out = vec![0.0; 3 * model.vertex_count()];
//! face.frame_into(0.4, true, &mut out);
//! # Ok::<(), facegen_core::Error>(())
//! ```

pub mod dataset;
pub mod error;
pub mod fs;
pub mod kernel;
pub mod memory;
pub mod mesh;
mod par;

pub mod align;
pub mod crossval;
pub mod decompose;
pub mod embed;
pub mod estimate;
pub mod evaluate;
pub mod export;
pub mod geometry;
pub mod head;
pub mod map;
pub mod read;
pub mod rig;
pub mod synthesize;

pub mod config;
pub mod model;
pub mod train;

pub use config::{Fill, TrainConfig};
pub use dataset::{Dataset, Frames, Sequence, Units};
pub use embed::TimingCurve;
pub use error::{Error, Result};
pub use head::Pose;
pub use kernel::Kernel;
pub use mesh::Topology;
pub use model::{FitError, Model, ModelInfo};
pub use synthesize::{Face, Mix, Synthesis};
pub use train::{Progress, Stage, TrainReport, train, train_with};
