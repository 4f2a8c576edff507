//! # facegen-core
//!
//! Learns how people perform facial expressions from tracked 3D face sequences and synthesizes
//! new ones, after Lee & Samaras, "Analysis and Synthesis of Facial Expressions Using
//! Decomposable Nonlinear Generative Models".
//!
//! # The public API
//!
//! What an application needs is at the crate root and in a few modules, in the order a program
//! uses it:
//!
//! - **Data in**: [`read`] ([`read::read_dataset`], [`read::read_dataset_with`] with
//!   [`read::GltfOptions`] and a [`read::ReadReport`], [`read::read_sequence`]) builds a
//!   [`Dataset`]: [`Sequence`]s of [`Frames`] on one [`Topology`], in [`Units`] where the data
//!   says; or [`read::DatasetFiles`], the same folder with only its headers read, whose
//!   sequences training reads one person at a time (both are [`Sequences`], each sequence known
//!   before its frames by its [`Take`]).
//! - **Training**: [`TrainConfig`] (a validated builder; [`Fill`] for missing cells, [`Kernel`])
//!   -> [`train()`], or [`train_with`] with [`Progress`] through each [`Stage`] and a
//!   [`TrainReport`] -> [`Model`]: immutable, `Send + Sync`, one file ([`Model::save`],
//!   [`Model::load`], [`ModelInfo`]); [`Model::reconstruction_error`] measures it on any take.
//! - **Synthesis**: a [`Mix`] of styles, expression types and geometries;
//!   [`Model::synthesize`] of a [`Synthesis`] (a mix, or a transition to another mix), or per
//!   frame and allocation-free the [`Face`] of [`Model::face`], whose [`Face::frame_into`] is
//!   one frame (its [`Pose`], its [`TimingCurve`]).
//! - **Analysis**: [`estimate`] (Eq. 17: [`estimate::observe`] a new take,
//!   [`estimate::Estimator`] for its expression type and style, [`estimate::add_person`] for a
//!   new person in a model) and [`crossval`] (leave-one-person-out and leave-one-cell-out).
//! - **Data out**: [`export`] ([`export::write`] with [`export::ExportOptions`] in an
//!   [`export::Format`]: obj frames, npy, glb or gltf) and [`rig`] (a user's blendshape rig
//!   driven by the model, written by [`export::write_rig`]).
//! - **Shared**: [`Error`], one `#[non_exhaustive]` enum to match on, and [`Result`]; [`mesh`]
//!   (per-vertex errors and normals); [`fs`] (the atomic write every output goes through).
//!
//! Three stages stay public for research on the method itself: [`align`] (the robust rigid
//! fit that removes head motion, Eq. 1-2), [`embed`] (the phase embedding, Eq. 3) and
//! [`decompose`] (the HOSVD, Eq. 7, whose factors are the model's style and expression
//! vectors: [`Model::motion_decomposition`]).
//!
//! # The stages
//!
//! Inside, one module per stage, in the order data flows: `read` -> `align` (head motion,
//! Eq. 1-2) -> `embed` (Eq. 3) -> `map` (GRBF, Eq. 4-6) -> `decompose` (HOSVD, Eq. 7) ->
//! `geometry` (Eq. 12-13) and `head` (Eq. 10-11) -> `model` (the file) -> `synthesize`
//! (Eq. 8-9, 14-16) -> `evaluate` -> `estimate` (Eq. 17) -> `train` -> `crossval` -> `rig` ->
//! `export`. Each imports only modules before it. What several stages share sits below them
//! all: `error`, `fs` (atomic writes), `memory` (what a size from the user or a file may
//! allocate), `spill` (the coefficient tensor in memory or, past the memory budget, in a
//! file), `mesh`, `kernel` (the GRBF kernel `φ`, `ψ(x)` and its ranges), `config`, `dataset`
//! (the sequence types) and `par` (rayon, or one thread). The private stages' pages,
//! with their equations, are in `cargo doc -p facegen-core --document-private-items`.
//!
//! # Features
//!
//! - `parallel` (default): reading, training, synthesis and export spread their loops over
//!   every core with rayon. Without it (`default-features = false`) the same code runs on one
//!   thread and the crate pulls in no thread pool.
//!
//! facegen-core depends on no GPU, windowing or command-line library: the viewer and the
//! `facegen` binary are built on this API.
//!
//! # Example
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

#![warn(missing_docs)]

// The public modules: what an application calls, grouped where a user looks for it.
pub mod crossval;
pub mod estimate;
pub mod export;
pub mod fs;
pub mod mesh;
pub mod read;
pub mod rig;

// Stages kept public for research on the method itself; each module's documentation says why.
pub mod align;
pub mod decompose;
pub mod embed;

// The other stages and the shared pieces below them: their public types are re-exported here.
mod config;
mod dataset;
mod error;
mod evaluate;
mod geometry;
mod head;
mod kernel;
mod map;
mod memory;
mod model;
mod par;
mod spill;
mod synthesize;
mod train;

pub use config::{Fill, Rank, TrainConfig};
pub use dataset::{Dataset, Frames, Sequence, Sequences, Take, Units, format_length};
pub use embed::TimingCurve;
pub use error::{Error, Result};
pub use head::Pose;
pub use kernel::{Kernel, KernelSpace};
pub use mesh::Topology;
pub use model::{FitError, Model, ModelInfo};
pub use spill::MemoryBudget;
pub use synthesize::{Face, Mix, Synthesis, frames_for};
pub use train::{
    FilledCells, Progress, SequenceFit, Stage, StageTimes, TrainReport, train, train_with,
};
