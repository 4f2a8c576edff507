//! # facegen-demo
//!
//! Built-in demo data for facegen: a procedural face rig that bakes a small tracked-looking
//! dataset, and the model trained on it ([`trained`]). It sits beside `facegen-core` (as
//! `linfa-datasets` sits beside `linfa`) and uses only its public API.
//!
//! ```
//! use facegen_demo::{DEMO_PERSONS, DemoConfig, demo_dataset};
//!
//! let data = demo_dataset(&DemoConfig::default());
//! assert_eq!(data.persons(), DEMO_PERSONS);
//! let model = facegen_demo::trained(); // facegen_core::train(&data, &TrainConfig::default()), once
//! assert_eq!(model.vertex_count(), data.topology.vertex_count);
//! ```
//!
//! The rig is a closed head mesh (skull, forehead, brow ridge, eye sockets with eyelids and
//! separate eyeballs, nose, lips with a mouth line, cheeks, chin, jaw line, ears, neck stub) built
//! from a latitude/longitude-style grid whose columns and rows are packed densely over the face,
//! plus 18 expression channels: smooth displacement fields (blendshapes) in centimetres.
//! Three persons ([`DEMO_PERSONS`]) with their own neutral geometry, timing, amplitude, asymmetry
//! and head motion perform three smile types ([`DEMO_EXPRESSIONS`], after Lee & Samaras).
//!
//! Units and frames: centimetres; local (head) frame = world frame at the first frame of every
//! sequence: y up, the face looks along +z, the person's left is +x (so `_l` channels act on
//! +x), the head is about 20 cm tall (chin near y = -9.5, crown at y = 11.2) above a neck stub
//! down to y = -15. Faces wind counter-clockwise seen from outside.
//!
//! Each sequence runs neutral -> apex -> neutral over `tau` in [0, 1]: channel `c` has weight
//! `w_c(tau) = a_c min(s((tau - l) / o)^e, s((1 - tau) / (1 - t_2))^{1/e})` with `s` the
//! smoothstep, onset `o`, lag `l` (eye and brow channels start later than the mouth), ease `e`
//! and `t_2 = l + o + apex`. Head motion is a rotation about the neck pivot
//! [`DEMO_NECK_PIVOT_CM`] `c` plus a small translation `t`, applied in world coordinates:
//! `x_world = R (x_local - c) + c + t` with `R = R_y(yaw) R_x(pitch) R_z(roll)` (positive pitch
//! looks down, positive yaw turns the face toward +x, positive roll lifts the person's left
//! side). Weights and pose are exactly zero and identity at the first and the last frame, so
//! every sequence starts and ends at the person's neutral face, bit for bit.
//!
//! Results are bit-identical across runs and platforms: the rig uses only IEEE-exact operations
//! (`+ - * /`, `sqrt`, rounding) and its own `exp`, `ln` and `sin`/`cos` (module `det`) instead of
//! the platform's libm, iterates in fixed order and runs on one thread.
//!
//! Size: 2,278 vertices (2,130 skin, 74 per eyeball), 2,352 faces (2,192 quads, 160
//! triangles); 32, 36 and 40 frames for alice, bruno and chen (324 frames in all), so the nine
//! sequences as float32 npy files (frames x vertices x 3 x 4 bytes, plus a 128-byte header
//! each) total 8,858,016 bytes (8.9 MB).
//!
//! [`capture`] is the other generator: capture-like data at FaMoS scale (95 persons x 28
//! expression types, tens of GB) from the ICT-FaceKit rig, streamed to disk
//! (`facegen demo-data --rig`).
//!
//! Files: `det.rs` (the exact arithmetic), `head.rs` (the mesh and a person's neutral shape),
//! `channels.rs` (the expression channels), `performances.rs` (persons, smile types, weights
//! and head pose over time); this file bakes them into a [`Dataset`].

pub mod capture;
mod channels;
mod det;
mod head;
mod performances;
#[cfg(test)]
mod tests;

use std::path::PathBuf;
use std::sync::OnceLock;

use facegen_core::{Dataset, Frames, Model, Sequence, Topology, TrainConfig};

use crate::channels::channel_deltas;
use crate::det::{SplitMix64, add, dot, rotation_minus_identity, scale, sub};
use crate::head::{Rig, build_head, topology};
use crate::performances::{EXPRESSIONS, PERSONS, head_pose, weights};

/// Person labels, in dataset order.
pub const DEMO_PERSONS: [&str; 3] = ["alice", "bruno", "chen"];
/// Expression labels, in dataset order (the paper's three smile types).
pub const DEMO_EXPRESSIONS: [&str; 3] = ["soft_affection", "coy_flirtation", "devious_smirk"];
/// The point the head rotates about (centimetres, local = world frame), low in the neck.
pub const DEMO_NECK_PIVOT_CM: [f32; 3] = [0.0, -10.0, -3.0];
/// Frame rate of every demo sequence.
pub const DEMO_FPS: f32 = 30.0;

/// What to bake.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DemoConfig {
    /// Standard deviation of Gaussian tracking noise added to every coordinate, centimetres
    /// (0, negative or NaN: none).
    pub noise_cm: f32,
    /// Seed of the noise generator (the rig itself has no randomness).
    pub seed: u64,
}

impl Default for DemoConfig {
    fn default() -> Self {
        Self {
            noise_cm: 0.0,
            seed: 0x5eed_face,
        }
    }
}

/// A head pose, `world_from_local`: `x_world = R (x_local - c) + c + t` with `c` the neck pivot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DemoPose {
    /// Unit quaternion of `R`, `[x, y, z, w]`.
    pub rotation_xyzw: [f32; 4],
    /// `t`, centimetres.
    pub translation_cm: [f32; 3],
}

/// Ground truth of one demo sequence (same order as [`demo_dataset`]'s sequences).
#[derive(Clone, Debug, PartialEq)]
pub struct DemoTruth {
    pub person: &'static str,
    pub expression: &'static str,
    /// The pivot `c` of every pose, centimetres.
    pub pivot_cm: [f32; 3],
    /// Head pose per frame (identity at the first and the last frame).
    pub poses: Vec<DemoPose>,
    /// The person's neutral face, local frame, `3 * vertex_count` floats: equal to the first and
    /// last frame of the (noise-free) sequence.
    pub neutral: Vec<f32>,
}

impl DemoTruth {
    /// Maps a local (head-frame) point to world coordinates at frame `t`.
    #[must_use]
    pub fn world_from_local(&self, t: usize, local: [f32; 3]) -> [f32; 3] {
        let (r, c, tr) = self.pose_parts(t);
        let d = [0, 1, 2].map(|k| f64::from(local[k]) - c[k]);
        [0, 1, 2].map(|i| (dot(r[i], d) + c[i] + tr[i]) as f32)
    }

    /// Maps a world point at frame `t` back to the local (head) frame.
    #[must_use]
    pub fn local_from_world(&self, t: usize, world: [f32; 3]) -> [f32; 3] {
        let (r, c, tr) = self.pose_parts(t);
        let d = [0, 1, 2].map(|k| f64::from(world[k]) - c[k] - tr[k]);
        [0, 1, 2].map(|i| (r[0][i] * d[0] + r[1][i] * d[1] + r[2][i] * d[2] + c[i]) as f32)
    }

    fn pose_parts(&self, t: usize) -> ([[f64; 3]; 3], [f64; 3], [f64; 3]) {
        let pose = &self.poses[t];
        let q = pose.rotation_xyzw.map(f64::from);
        let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
        let m = rotation_minus_identity(q.map(|v| v / n));
        let r = [0, 1, 2].map(|i| [0, 1, 2].map(|k| m[i][k] + if i == k { 1.0 } else { 0.0 }));
        (
            r,
            self.pivot_cm.map(f64::from),
            pose.translation_cm.map(f64::from),
        )
    }
}

/// The demo dataset: 3 persons x 3 smile types, persons then expressions in the order of
/// [`DEMO_PERSONS`] and [`DEMO_EXPRESSIONS`], world coordinates, centimetres, 30 fps, with
/// `config.noise_cm` of Gaussian noise per coordinate. Deterministic: equal configs give
/// bit-identical datasets.
#[must_use]
pub fn demo_dataset(config: &DemoConfig) -> Dataset {
    let (topology, baked) = bake();
    let mut sequences: Vec<Sequence> = baked.into_iter().map(|(s, _)| s).collect();
    if config.noise_cm > 0.0 {
        let mut rng = SplitMix64(config.seed);
        let sigma = f64::from(config.noise_cm);
        for s in &mut sequences {
            for p in &mut s.frames.positions {
                *p = (f64::from(*p) + sigma * rng.gaussian()) as f32;
            }
        }
    }
    Dataset {
        root: PathBuf::from("<demo>"),
        topology,
        sequences,
        // Centimetres, but unstated, as in assets/demo (which has no dataset.toml): the
        // in-memory and the on-disk demo data train the same model.
        units: None,
    }
}

/// Ground truth of [`demo_dataset`]: per sequence the head pose per frame and the person's
/// neutral geometry. Nothing in `config` changes it today (the truth is noise-free and the rig
/// has no randomness); it takes the config so that callers pass the same one to both.
#[must_use]
pub fn demo_ground_truth(config: &DemoConfig) -> Vec<DemoTruth> {
    let _ = config;
    bake().1.into_iter().map(|(_, t)| t).collect()
}

/// The model trained with [`TrainConfig::default`] on [`demo_dataset`] with the default
/// config: trained on first use, then shared by every caller in the process (tests use it so
/// that each test binary trains it once).
///
/// # Panics
/// If the demo data does not train with the default configuration (a bug in facegen).
#[must_use]
pub fn trained() -> &'static Model {
    static MODEL: OnceLock<Model> = OnceLock::new();
    MODEL.get_or_init(|| {
        facegen_core::train(
            &demo_dataset(&DemoConfig::default()),
            &TrainConfig::default(),
        )
        .expect("the demo data trains with the default configuration")
    })
}

/// The noise-free dataset and its truth.
pub(crate) fn bake() -> (Topology, Vec<(Sequence, DemoTruth)>) {
    let topology = topology();
    let pivot = DEMO_NECK_PIVOT_CM.map(f64::from);
    let mut out = Vec::new();
    for person in &PERSONS {
        let rig = Rig::new(person.shape);
        let head = build_head(&rig);
        let deltas = channel_deltas(&rig, &head);
        let v = head.positions.len();
        let neutral: Vec<f32> = head.positions.iter().flatten().map(|&c| c as f32).collect();
        for expression in &EXPRESSIONS {
            let mut positions = Vec::with_capacity(person.frames * v * 3);
            let mut poses = Vec::with_capacity(person.frames);
            for t in 0..person.frames {
                let tau = t as f64 / (person.frames - 1) as f64;
                let w = weights(person, expression, tau);
                let (q, translation) = head_pose(person, expression, tau);
                let m = rotation_minus_identity(q);
                for (i, &p) in head.positions.iter().enumerate() {
                    let mut local = p;
                    for (c, &wc) in w.iter().enumerate() {
                        if wc != 0.0 {
                            local = add(local, scale(deltas[c][i], wc));
                        }
                    }
                    let d = sub(local, pivot);
                    let world = [0, 1, 2].map(|k| local[k] + dot(m[k], d) + translation[k]);
                    positions.extend(world.map(|c| c as f32));
                }
                poses.push(DemoPose {
                    rotation_xyzw: q.map(|c| c as f32),
                    translation_cm: translation.map(|c| c as f32),
                });
            }
            let sequence = Sequence {
                person: person.name.to_owned(),
                expression: expression.name.to_owned(),
                fps: Some(DEMO_FPS),
                source: PathBuf::from(format!("<demo>/{}/{}", person.name, expression.name)),
                frames: Frames {
                    count: person.frames,
                    vertex_count: v,
                    positions,
                },
            };
            let truth = DemoTruth {
                person: person.name,
                expression: expression.name,
                pivot_cm: DEMO_NECK_PIVOT_CM,
                poses,
                neutral: neutral.clone(),
            };
            out.push((sequence, truth));
        }
    }
    (topology, out)
}
