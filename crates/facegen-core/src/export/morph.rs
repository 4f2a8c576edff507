//! A synthesized sequence as base mesh + morph targets + per-keyframe weights + head keys
//! ([`MorphAnimation`]): the exact, format-neutral form that the glTF writer ([`super::gltf`])
//! serializes and that another writer (USD, a rig's weights) can take as well.
//!
//! # The math
//!
//! A frame is `y_t = T_t (n(τ) + B(τ) ψ(x_t))` (Eq. 9, 14) at normalized time
//! `τ = t / (T − 1)`: the face's polynomial blocks `B(τ) = Σ_j τʲ C_j`, `n(τ) = Σ_j τʲ n_j`
//! ([`Face`]: one block for a fixed mix, up to three for a transition), the kernel vector `ψ` at
//! the facial phase `u_t = u(τ)` and the head pose `T_t` at `τ`. That is linear in the products
//! `τʲ ψ_k`, so it is exactly a glTF morph animation: `POSITION = base + Σ_i w_i target_i`.
//!
//! Weights must lie in [0, 1] to play back as written (Blender clamps them), and kernel terms are
//! signed. Each term `ψ_k` ranges over a known interval `[lo_k, hi_k]` on the circle
//! ([`KernelSpace::term_range`](crate::kernel::KernelSpace::term_range)), so with
//! `w_k = (ψ_k − lo_k) / (hi_k − lo_k) ∈ [0, 1]`,
//! `C_jk ψ_k = lo_k C_jk + w_k (hi_k − lo_k) C_jk`. So, before head motion,
//!
//! ```text
//! y = n_0 + Σ_k lo_k C_0k                              base
//!   + Σ_{j ≥ 1} τʲ (Σ_k lo_k C_jk + n_j)               offset target j, weight τʲ
//!   + Σ_{j, k} (τʲ w_k) (hi_k − lo_k) C_jk             term target (j, k), weight τʲ w_k
//! ```
//!
//! with one term target per power `j` whose motion block moves and non-constant term `k` (the
//! constant term, `lo = hi = 1`, folds into the base). Every weight is a product of numbers in
//! [0, 1]. Targets: `K − 1` for a fixed mix, `2 (K − 1) + 1` when style or expression moves,
//! `K` when only the geometry moves, `3 (K − 1) + 2` when style and expression move.
//!
//! At each keyframe the animation reproduces [`Model::synthesize`] up to float rounding;
//! between keyframes viewers interpolate the weights linearly.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use serde_json::{Value, json as value};

use crate::dataset::Units;
use crate::kernel::KernelSpace;
use crate::model::Model;
use crate::synthesize::{Face, MAX_BLOCKS, Mix, Synthesis};
use crate::{Error, Result};

/// One morph target: a displacement per vertex (3V, the mesh's frame, data units).
#[derive(Clone, Debug, PartialEq)]
pub struct MorphTarget {
    /// Its name in `mesh.extras.targetNames`.
    pub name: String,
    /// `POSITION` displacement per vertex (3V).
    pub displacement: Vec<f32>,
    /// Normal deltas (3V), where the export carries them
    /// ([`MorphAnimation::fit_normal_deltas`], [`MorphAnimation::shape_normal_deltas`]).
    pub normals: Option<Vec<f32>>,
}

/// The head node's transform at one keyframe.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeadKey {
    /// Unit quaternion `x, y, z, w`: `R_t`.
    pub rotation: [f32; 4],
    /// `c + r_t` (pivot plus the pose's translation), data units.
    pub translation: [f32; 3],
}

/// A synthesized sequence as base mesh + morph targets + per-keyframe weights + head keys:
/// everything a glTF export holds, before it is serialized.
#[derive(Clone, Debug, PartialEq)]
pub struct MorphAnimation {
    /// Vertices of the mesh.
    pub vertex_count: usize,
    /// Its faces, as triangles.
    pub triangles: Vec<[u32; 3]>,
    /// Base positions (3V, the mesh node's frame: the model's canonical frame).
    pub base: Vec<f32>,
    /// The `NORMAL` attribute (3V): unit normals of the first frame's shape, or of the base
    /// shape where the targets carry normal deltas
    /// ([`MorphAnimation::shape_normal_deltas`]).
    pub normals: Vec<f32>,
    /// The morph targets, in file order.
    pub targets: Vec<MorphTarget>,
    /// Keyframe times in seconds, `t / fps`.
    pub times_secs: Vec<f32>,
    /// Keyframes x targets, frame-major; every value in [0, 1].
    pub weights: Vec<f32>,
    /// Head rotation centre `c` (the mesh node is translated by `-c`).
    pub pivot: [f32; 3],
    /// Per keyframe, with head motion; `None` leaves the head at rest.
    pub head: Option<Vec<HeadKey>>,
    /// What the file is (`asset.extras.facegen`).
    pub metadata: Value,
}

/// What a target's weight is at a keyframe.
#[derive(Clone, Copy, Debug)]
enum Weight {
    /// `λ^power w_k`.
    Term { power: i32, k: usize },
    /// `λ^power`.
    Offset { power: i32 },
}

/// The base, the targets and what each target's weight is.
struct MorphSet {
    base: Vec<f32>,
    targets: Vec<MorphTarget>,
    weights: Vec<Weight>,
}

/// Powers of `λ` with their target-name prefixes.
const POWERS: [(i32, &str); 3] = [(0, ""), (1, "lambda*"), (2, "lambda^2*")];

impl MorphSet {
    /// Re-expresses `Σ_j τʲ (n_j + B_j ψ)` with weights in [0, 1] (module docs). A power whose
    /// motion block is zero gets no term targets, one whose motion and neutral blocks are both
    /// zero no offset target.
    fn new(face: &Face) -> Self {
        let space = &face.kernel;
        let v3 = face.frame_len();
        let rows = space.len() * v3;
        let moving = |block: &[f32]| block.iter().any(|&x| x != 0.0);
        let mut base = Vec::new();
        let mut offsets: Vec<(i32, Vec<f64>)> = Vec::new();
        let mut targets = Vec::new();
        let mut weights = Vec::new();
        for (j, (power, prefix)) in POWERS.iter().copied().enumerate().take(face.blocks) {
            let c = &face.motion[j * rows..(j + 1) * rows];
            let neutral = &face.neutral[j * v3..(j + 1) * v3];
            // n_j + Σ_k lo_k C_jk: the base for j = 0, offset target j otherwise.
            let mut fixed: Vec<f64> = neutral.iter().map(|&x| f64::from(x)).collect();
            let has_terms = j == 0 || moving(c);
            for k in (0..space.len()).filter(|_| has_terms) {
                let row = &c[k * v3..(k + 1) * v3];
                let (lo, hi) = space.term_range(k);
                if lo != 0.0 {
                    for (s, &x) in fixed.iter_mut().zip(row) {
                        *s += lo * f64::from(x);
                    }
                }
                if hi > lo {
                    targets.push(MorphTarget {
                        name: format!("{prefix}{}", space.term_name(k)),
                        displacement: row
                            .iter()
                            .map(|&x| ((hi - lo) * f64::from(x)) as f32)
                            .collect(),
                        normals: None,
                    });
                    weights.push(Weight::Term { power, k });
                }
            }
            if j == 0 {
                base = fixed;
            } else if has_terms || moving(neutral) {
                offsets.push((power, fixed));
            }
        }
        for (power, offset) in offsets {
            targets.push(MorphTarget {
                name: if power == 1 {
                    "lambda".to_owned()
                } else {
                    format!("lambda^{power}")
                },
                displacement: offset.iter().map(|&x| x as f32).collect(),
                normals: None,
            });
            weights.push(Weight::Offset { power });
        }
        Self {
            base: base.iter().map(|&x| x as f32).collect(),
            targets,
            weights,
        }
    }

    /// The weights of keyframe `tau` (normalized time = `λ`), into `out`.
    fn weights_into(&self, space: &KernelSpace, psi: &[f32], tau: f64, out: &mut Vec<f32>) {
        for m in &self.weights {
            out.push(match *m {
                Weight::Term { power, k } => {
                    let (lo, hi) = space.term_range(k);
                    let w = ((f64::from(psi[k]) - lo) / (hi - lo)).clamp(0.0, 1.0);
                    (tau.powi(power) * w) as f32
                }
                Weight::Offset { power } => tau.powi(power) as f32,
            });
        }
    }
}

impl MorphAnimation {
    /// The morph animation of `request` at `fps` keyframes per second (module docs).
    pub fn new(model: &Model, request: &Synthesis, fps: f32) -> Result<Self> {
        if request.frames < 2 {
            return Err(Error::Config(format!(
                "at least 2 frames are needed, got {}",
                request.frames
            )));
        }
        if !(fps.is_finite() && fps > 0.0) {
            return Err(Error::Config(format!(
                "fps must be a positive number, got {fps}"
            )));
        }
        let frames = request.frames;
        // Per keyframe: the timing curve's sample and phase (f32 + f64), and a weight per
        // target (at most one per kernel term and an offset, per block) and a head key, held
        // twice (here and serialized). Checked before any of it is made.
        let targets = MAX_BLOCKS * (model.kernel_len() + 1);
        let per_frame = 12 + 2 * (targets * size_of::<f32>() + size_of::<HeadKey>());
        crate::memory::check(
            &format!("{frames} keyframes of up to {targets} morph weights and a head pose"),
            &[frames],
            per_frame,
        )
        .map_err(Error::Config)?;
        let face = model.face_of(request);
        let space = &face.kernel;
        let target_set = MorphSet::new(&face);

        // Per keyframe: weights at the facial phase, head pose at normalized time.
        let last = (frames - 1) as f64;
        let mut weights = Vec::with_capacity(frames * target_set.targets.len());
        let mut psi = vec![0.0_f32; space.len()];
        let mut head_keys: Vec<HeadKey> = Vec::with_capacity(frames);
        for t in 0..frames {
            let tau = t as f64 / last;
            space.psi_into(face.phase_at(tau), &mut psi);
            target_set.weights_into(space, &psi, tau, &mut weights);
            if request.head_motion {
                let pose = face.pose_at(tau);
                // One hemisphere, so that slerp between keys takes the short way.
                let mut rotation = pose.rotation;
                if head_keys.last().is_some_and(|k| {
                    k.rotation
                        .iter()
                        .zip(&rotation)
                        .map(|(a, b)| a * b)
                        .sum::<f32>()
                        < 0.0
                }) {
                    rotation = rotation.map(|x| -x);
                }
                let translation = [0, 1, 2].map(|i| pose.pivot[i] + pose.translation[i]);
                head_keys.push(HeadKey {
                    rotation,
                    translation,
                });
            }
        }

        let v3 = target_set.base.len();
        let metadata = metadata(model, request, fps, &target_set);
        let mut animation = Self {
            vertex_count: model.vertex_count(),
            triangles: model.topology().triangles(),
            base: target_set.base,
            normals: Vec::new(),
            times_secs: (0..frames)
                .map(|t| (t as f64 / f64::from(fps)) as f32)
                .collect(),
            weights,
            targets: target_set.targets,
            pivot: face.pivot,
            head: request.head_motion.then_some(head_keys),
            metadata,
        };
        let mut first = vec![0.0_f32; v3];
        animation.local_frame_into(0, &mut first);
        animation.normals = model.topology().vertex_normals(&first);
        Ok(animation)
    }

    /// The animation with every length multiplied by `factor` and recorded as in `units` (a
    /// change of units, [`crate::export::ExportOptions::units`]): base, targets, pivot and head
    /// translations scale, rotations, normals and weights do not, so each keyframe is the
    /// unscaled one times `factor`.
    pub fn rescale(&mut self, factor: f64, units: Option<Units>) {
        let scale = |x: &mut f32| *x = (f64::from(*x) * factor) as f32;
        self.base.iter_mut().for_each(scale);
        for target in &mut self.targets {
            target.displacement.iter_mut().for_each(scale);
        }
        self.pivot.iter_mut().for_each(scale);
        for key in self.head.iter_mut().flatten() {
            key.translation.iter_mut().for_each(scale);
        }
        self.metadata["units"] = units_value(units);
    }

    /// Number of keyframes.
    #[must_use]
    pub fn frame_count(&self) -> usize {
        self.times_secs.len()
    }

    /// The weights of keyframe `t` (one per target).
    #[must_use]
    pub fn weights_at(&self, t: usize) -> &[f32] {
        let n = self.targets.len();
        &self.weights[t * n..(t + 1) * n]
    }

    /// Keyframe `t` in the mesh node's frame: `base + Σ_i w_i target_i` (3V).
    pub fn local_frame_into(&self, t: usize, out: &mut [f32]) {
        out.copy_from_slice(&self.base);
        for (target, &w) in self.targets.iter().zip(self.weights_at(t)) {
            if w != 0.0 {
                for (o, &d) in out.iter_mut().zip(&target.displacement) {
                    *o += w * d;
                }
            }
        }
    }

    /// Keyframe `t` in world coordinates, as a glTF viewer computes it (3V).
    pub fn frame_into(&self, t: usize, out: &mut [f32]) {
        self.local_frame_into(t, out);
        if let Some(head) = &self.head {
            let key = head[t];
            let [x, y, z, w] = key.rotation;
            let r = UnitQuaternion::new_normalize(Quaternion::new(w, x, y, z));
            let c = Vector3::from(self.pivot);
            let shift = Vector3::from(key.translation);
            for p in out.chunks_exact_mut(3) {
                let v = r * (Vector3::new(p[0], p[1], p[2]) - c) + shift;
                p.copy_from_slice(v.as_slice());
            }
        }
    }
}

/// `asset.extras.facegen.units`: `"m"`, `"cm"`, `"mm"`, or a note that they are unknown.
fn units_value(units: Option<Units>) -> Value {
    units.map_or_else(
        || value!("the training data's units (unknown, not rescaled)"),
        |u| value!(u.symbol()),
    )
}

/// The weights of a mix by name.
fn named(names: &[String], weights: &[f32]) -> Value {
    Value::Object(
        names
            .iter()
            .cloned()
            .zip(weights.iter().map(|&w| value!(w)))
            .collect(),
    )
}

fn mix_json(model: &Model, mix: &Mix) -> Value {
    value!({
        "style": named(model.persons(), &mix.style),
        "expression": named(model.expressions(), &mix.expression),
        "geometry": named(model.persons(), &mix.geometry),
    })
}

fn metadata(model: &Model, request: &Synthesis, fps: f32, targets: &MorphSet) -> Value {
    let degree = targets
        .weights
        .iter()
        .filter_map(|w| match *w {
            Weight::Term { power, .. } => Some(power),
            Weight::Offset { .. } => None,
        })
        .max()
        .unwrap_or(0);
    let geometry_moves = request
        .to
        .as_ref()
        .is_some_and(|to| to.geometry != request.from.geometry);
    value!({
        "version": env!("CARGO_PKG_VERSION"),
        "persons": model.persons(),
        "expressions": model.expressions(),
        "from": mix_json(model, &request.from),
        "to": request.to.as_ref().map(|to| mix_json(model, to)),
        "frames": request.frames,
        "fps": fps,
        "head_motion": request.head_motion,
        "kernel": model.kernel_space(),
        "pivot": model.pivot(),
        "units": units_value(model.units()),
        "source_units": model.units().map(Units::symbol),
        "morph": {
            "lambda_degree": degree,
            "geometry_moves": geometry_moves,
            "weights": "target 'P*term' has weight lambda^P (psi_term - lo) / (hi - lo), target 'lambda^P' has weight lambda^P, lambda = t / (frames - 1); see facegen_core::export::morph",
        },
    })
}
