//! Fitting rig weights to facial motion, frame by frame.
//!
//! For a frame's facial motion `m` (canonical frame, head removed, relative to that face's
//! neutral `n`), the placed shape deltas `D` (3V x S) and six rigid columns `R` (3V x 6: a small
//! rotation about the neutral's centroid and a translation, linearized on `n`), the frame's
//! unknowns are the weights `w` and a rigid correction `θ`:
//!
//! ```text
//! min ‖D w + R θ − m‖² + μ ḡ Σ_i w_i + λ ḡ Σ_t ‖w_t − w_{t+1}‖²   over 0 ≤ w ≤ 1, θ free
//! ```
//!
//! with `ḡ` the mean squared norm of a shape (the Gram's mean diagonal), so that the sparsity
//! `μ` and the smoothing `λ` (summed over consecutive frames) are dimensionless. The rigid
//! correction is there because a head pose estimated from a deforming face takes up a little
//! of the expression (a few tenths of a degree on the ICT smiles), which no blendshape
//! explains; it goes into the head pose of the output, not into the weights. Each frame is a
//! box-constrained quadratic program on the Gram of `[D R]`, solved exactly by an active-set
//! method (Lawson-Hanson style, both bounds) warm-started from the previous frame. With
//! smoothing the frames are coupled; they are solved by symmetric Gauss-Seidel sweeps over time
//! ([`SWEEPS`] backward-forward pairs).
//!
//! A model's face never needs its frames: its motion is `M r(τ)` with the face's coefficient
//! rows `M` (JK x 3V) and per-frame row weights `r(τ)` ([`Face::weights_into`]), so
//! `[D R]ᵀm = ([D R]ᵀMᵀ) r` and `‖m‖² = rᵀ(M Mᵀ) r`. Both matrices are made once per face; a frame
//! then costs `(S + 6)·JK` for its right-hand side and the small solve, not `S·3V`.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use crate::error::{Error, Result};
use crate::estimate::mean_neutral;
use crate::head::Pose;
use crate::model::Model;
use crate::synthesize::Face;

use super::{Placement, Rig};
use crate::par::prelude::*;

/// Forward-backward sweep pairs over time when smoothing couples the frames.
pub const SWEEPS: usize = 6;

/// How weights are fitted (default: neither smoothing nor sparsity).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RigOptions {
    /// `λ` (module docs): 0 fits each frame on its own.
    pub smoothing: f64,
    /// `μ` (module docs): 0 adds no sparsity.
    pub sparsity: f64,
}

/// A rig placed in a model's frame, ready to fit that model's faces.
#[derive(Clone, Debug)]
pub struct RigDriver {
    /// The rig as read (its own frame and units).
    pub rig: Rig,
    /// Where the rig sits in the model's frame.
    pub placement: Placement,
    /// The placed deltas, shape-major S x 3V (model frame and units).
    deltas: Vec<f32>,
    /// `DᵀD`, S x S.
    gram: Vec<f64>,
    /// `ḡ`, the Gram's mean diagonal.
    scale: f64,
    options: RigOptions,
}

/// Fitted weights over a sequence.
#[derive(Clone, Debug, PartialEq)]
pub struct RigTrack {
    /// Frames x shapes, frame-major, each in [0, 1].
    pub weights: Vec<f32>,
    /// Per frame: RMS over vertices of `‖D w + R θ − m‖` (model units).
    pub residual: Vec<f64>,
    /// Per frame: the head pose (model frame) with the fit's rigid correction; `None` without
    /// head motion.
    pub head: Option<Vec<Pose>>,
}

impl RigTrack {
    /// Number of frames.
    #[must_use]
    pub fn frame_count(&self) -> usize {
        self.residual.len()
    }

    /// The weights of frame `t`.
    #[must_use]
    pub fn weights_at(&self, t: usize) -> &[f32] {
        let s = self.weights.len() / self.residual.len().max(1);
        &self.weights[t * s..(t + 1) * s]
    }

    /// RMS of the per-frame residuals (model units).
    #[must_use]
    pub fn residual_rms(&self) -> f64 {
        let n = self.residual.len().max(1) as f64;
        (self.residual.iter().map(|r| r * r).sum::<f64>() / n).sqrt()
    }
}

/// Unknowns per frame beside the weights: the rigid correction `θ` (rotation, translation).
const RIGID: usize = 6;

/// The rigid columns on `neutral` (3V): `e_a × (p − c)` for the three axes, then the three unit
/// translations, row-major 6 x 3V; and the centroid `c`.
fn rigid_columns(neutral: &[f32]) -> (Vec<f32>, Vector3<f64>) {
    let v = neutral.len() / 3;
    let c = neutral
        .chunks_exact(3)
        .map(|p| Vector3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2])))
        .sum::<Vector3<f64>>()
        / v.max(1) as f64;
    let mut cols = vec![0.0_f32; RIGID * neutral.len()];
    let n = neutral.len();
    for (i, p) in neutral.chunks_exact(3).enumerate() {
        let q = [0, 1, 2].map(|k| (f64::from(p[k]) - c[k]) as f32);
        let at = |col: usize, k: usize| col * n + 3 * i + k;
        // e_x × q = (0, −q_z, q_y), e_y × q = (q_z, 0, −q_x), e_z × q = (−q_y, q_x, 0).
        cols[at(0, 1)] = -q[2];
        cols[at(0, 2)] = q[1];
        cols[at(1, 0)] = q[2];
        cols[at(1, 2)] = -q[0];
        cols[at(2, 0)] = -q[1];
        cols[at(2, 1)] = q[0];
        for k in 0..3 {
            cols[at(3 + k, k)] = 1.0;
        }
    }
    (cols, c)
}

/// The Gram of `[D R]` ((S + 6)²) from `DᵀD`, the deltas and the rigid columns.
fn extended_gram(gram: &[f64], deltas: &[f32], rigid: &[f32], v3: usize) -> Vec<f64> {
    let s = deltas.len() / v3;
    let n = s + RIGID;
    let dr = cross(deltas, rigid, v3); // S x 6
    let rr = cross(rigid, rigid, v3); // 6 x 6
    let mut h = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..n {
            h[i * n + j] = match (i < s, j < s) {
                (true, true) => gram[i * s + j],
                (true, false) => dr[i * RIGID + j - s],
                (false, true) => dr[j * RIGID + i - s],
                (false, false) => rr[(i - s) * RIGID + j - s],
            };
        }
    }
    h
}

impl RigDriver {
    /// Places `rig` on the model's mean neutral and precomputes its Gram. The rig must have the
    /// model's vertex count.
    pub fn new(rig: Rig, model: &Model, options: RigOptions) -> Result<Self> {
        if rig.vertex_count() != model.vertex_count() {
            return Err(Error::format(
                &rig.source,
                format!(
                    "the rig has {} vertices, the model {}: a rig must be on the model's mesh",
                    rig.vertex_count(),
                    model.vertex_count()
                ),
            ));
        }
        for (name, x) in [
            ("smoothing", options.smoothing),
            ("sparsity", options.sparsity),
        ] {
            if !(x.is_finite() && x >= 0.0) {
                return Err(Error::Config(format!(
                    "rig {name} must be a number >= 0, got {x}"
                )));
            }
        }
        let placement = Placement::fit(&rig.neutral, &mean_neutral(model));
        let deltas: Vec<f32> = (0..rig.shape_count())
            .into_par_iter()
            .flat_map_iter(|i| placement.displacement(rig.delta(i)))
            .collect();
        let v3 = rig.neutral.len();
        let gram = cross(&deltas, &deltas, v3);
        let s = rig.shape_count();
        let scale =
            ((0..s).map(|i| gram[i * s + i]).sum::<f64>() / s as f64).max(f64::MIN_POSITIVE);
        Ok(Self {
            rig,
            placement,
            deltas,
            gram,
            scale,
            options,
        })
    }

    /// Number of shapes.
    #[must_use]
    pub fn shape_count(&self) -> usize {
        self.rig.shape_count()
    }

    /// The placed deltas of shape `i` (3V, model frame and units).
    #[must_use]
    pub fn delta(&self, i: usize) -> &[f32] {
        let n = self.deltas.len() / self.shape_count();
        &self.deltas[i * n..(i + 1) * n]
    }

    /// Fits `frames` evenly spaced frames (normalized time `t / (frames − 1)`) of `face`, with
    /// the head pose per frame when `head_motion`: [`RigDriver::prepare`] then [`FaceRig::fit`].
    #[must_use]
    pub fn fit_face(&self, face: &Face, frames: usize, head_motion: bool) -> RigTrack {
        self.prepare(face).fit(frames, head_motion)
    }

    /// What fitting `face`'s frames needs, made once per face (module docs).
    #[must_use]
    pub fn prepare<'a>(&'a self, face: &'a Face) -> FaceRig<'a> {
        let v3 = face.frame_len();
        let rows = face.blocks * face.kernel_len();
        let motion = &face.motion[..rows * v3];
        let (rigid, centroid) = rigid_columns(&face.neutral[..v3]);
        let mut columns = self.deltas.clone();
        columns.extend_from_slice(&rigid);
        FaceRig {
            driver: self,
            face,
            projected: cross(&columns, motion, v3),
            motion_gram: cross(motion, motion, v3),
            gram: extended_gram(&self.gram, &self.deltas, &rigid, v3),
            centroid,
        }
    }

    /// Fits explicit motion: `frames` x 3V displacements from `neutral` (model frame, head
    /// removed), without head poses. The reference [`RigDriver::fit_face`] is checked against.
    #[must_use]
    pub fn fit_motion(&self, neutral: &[f32], motion: &[f32], frames: usize) -> RigTrack {
        let v3 = neutral.len();
        let (rigid, _) = rigid_columns(neutral);
        let mut columns = self.deltas.clone();
        columns.extend_from_slice(&rigid);
        let rhs = cross(&motion[..frames * v3], &columns, v3); // frames x (S + 6)
        let norms = motion
            .chunks_exact(v3)
            .take(frames)
            .map(|m| m.iter().map(|&x| f64::from(x) * f64::from(x)).sum())
            .collect::<Vec<f64>>();
        let h = extended_gram(&self.gram, &self.deltas, &rigid, v3);
        let (weights, _, residual) = self.solve(&h, &rhs, &norms, v3 / 3);
        RigTrack {
            weights,
            residual,
            head: None,
        }
    }

    /// Solves every frame from its `[D R]ᵀm` (frames x (S + 6)) and `‖m‖²`: the weights
    /// (frames x S), the rigid corrections and the residuals.
    fn solve(
        &self,
        h: &[f64],
        rhs: &[f64],
        norms: &[f64],
        vertices: usize,
    ) -> (Vec<f32>, Vec<[f64; RIGID]>, Vec<f64>) {
        let s = self.shape_count();
        let n = s + RIGID;
        let frames = norms.len();
        let RigOptions {
            smoothing,
            sparsity,
        } = self.options;
        let (lambda, mu) = (smoothing * self.scale, sparsity * self.scale);
        let mut lo = vec![0.0; n];
        let mut hi = vec![1.0; n];
        lo[s..].fill(f64::NEG_INFINITY);
        hi[s..].fill(f64::INFINITY);
        let mut x = vec![0.0_f64; frames * n];
        let mut qp = BoxQp::new(n);
        let mut c = vec![0.0; n];
        let mut diagonal = vec![0.0; n];
        let mut pass = |t: usize, x: &mut [f64], qp: &mut BoxQp| {
            // ½ of the objective: ½ xᵀ(H + σ)x − cᵀx, σ and c from the neighbours' weights.
            let before = t > 0;
            let after = t + 1 < frames;
            let neighbours = f64::from(u8::from(before) + u8::from(after));
            for i in 0..n {
                c[i] = rhs[t * n + i];
                diagonal[i] = 0.0;
                if i < s {
                    c[i] -= 0.5 * mu;
                    if lambda > 0.0 {
                        diagonal[i] = neighbours * lambda;
                        if before {
                            c[i] += lambda * x[(t - 1) * n + i];
                        }
                        if after {
                            c[i] += lambda * x[(t + 1) * n + i];
                        }
                    }
                }
            }
            let (lo, hi) = (&lo[..], &hi[..]);
            qp.solve(h, &diagonal, &c, lo, hi, &mut x[t * n..(t + 1) * n]);
        };
        for t in 0..frames {
            if t > 0 {
                x.copy_within((t - 1) * n..t * n, t * n);
            }
            pass(t, &mut x, &mut qp);
        }
        if lambda > 0.0 {
            for _ in 0..SWEEPS {
                for t in (0..frames).rev() {
                    pass(t, &mut x, &mut qp);
                }
                for t in 0..frames {
                    pass(t, &mut x, &mut qp);
                }
            }
        }
        let residual = (0..frames)
            .map(|t| {
                let xt = &x[t * n..(t + 1) * n];
                let hx: f64 = (0..n)
                    .map(|i| xt[i] * (0..n).map(|j| h[i * n + j] * xt[j]).sum::<f64>())
                    .sum();
                let r2 = norms[t] - 2.0 * dot(xt, &rhs[t * n..(t + 1) * n]) + hx;
                (r2.max(0.0) / vertices.max(1) as f64).sqrt()
            })
            .collect();
        let weights = x
            .chunks_exact(n)
            .flat_map(|xt| xt[..s].iter().map(|&w| w as f32))
            .collect();
        let thetas = x
            .chunks_exact(n)
            .map(|xt| std::array::from_fn(|k| xt[s + k]))
            .collect();
        (weights, thetas, residual)
    }
}

/// A rig ready to fit one face's frames ([`RigDriver::prepare`]).
pub struct FaceRig<'a> {
    driver: &'a RigDriver,
    face: &'a Face,
    /// `[D R]ᵀ Mᵀ`, (S + 6) x JK.
    projected: Vec<f64>,
    /// `M Mᵀ`, JK x JK.
    motion_gram: Vec<f64>,
    /// The Gram of `[D R]`.
    gram: Vec<f64>,
    /// The face's neutral centroid, about which the rigid correction rotates.
    centroid: Vector3<f64>,
}

impl FaceRig<'_> {
    /// Fits `frames` evenly spaced frames (normalized time `t / (frames − 1)`), with the head
    /// pose per frame when `head_motion`.
    #[must_use]
    pub fn fit(&self, frames: usize, head_motion: bool) -> RigTrack {
        let face = self.face;
        let rows = face.blocks * face.kernel_len();
        let n = self.driver.shape_count() + RIGID;
        let mut r = vec![0.0_f32; face.weights_len()];
        let last = (frames.max(2) - 1) as f64;
        let mut rhs = vec![0.0; frames * n];
        let mut norms = vec![0.0; frames];
        for t in 0..frames {
            face.weights_into(t as f64 / last, &mut r);
            let r = &r[face.blocks..];
            for (i, b) in rhs[t * n..(t + 1) * n].iter_mut().enumerate() {
                *b = dot64(&self.projected[i * rows..(i + 1) * rows], r);
            }
            norms[t] = (0..rows)
                .map(|a| f64::from(r[a]) * dot64(&self.motion_gram[a * rows..(a + 1) * rows], r))
                .sum();
        }
        let (weights, thetas, residual) =
            self.driver
                .solve(&self.gram, &rhs, &norms, face.frame_len() / 3);
        let head = head_motion.then(|| {
            (0..frames)
                .map(|t| corrected(&face.pose_at(t as f64 / last), &thetas[t], self.centroid))
                .collect()
        });
        RigTrack {
            weights,
            residual,
            head,
        }
    }
}

/// `pose ∘ F_θ`: the frame's head pose after the fit's rigid correction
/// `F_θ(x) = Q_ω (x − c̄) + c̄ + v` (`θ = (ω, v)`, `c̄` the neutral's centroid).
fn corrected(pose: &Pose, theta: &[f64; RIGID], centroid: Vector3<f64>) -> Pose {
    let [x, y, z, w] = pose.rotation.map(f64::from);
    let r = UnitQuaternion::new_normalize(Quaternion::new(w, x, y, z));
    let omega = Vector3::new(theta[0], theta[1], theta[2]);
    let v = Vector3::new(theta[3], theta[4], theta[5]);
    let q = UnitQuaternion::from_scaled_axis(omega);
    let c = Vector3::from(pose.pivot.map(f64::from));
    let t = Vector3::from(pose.translation.map(f64::from));
    // R (Q (x − c̄) + c̄ + v − c) + c + t = R Q (x − c) + c + [R (Q (c − c̄) + c̄ + v − c) + t].
    let rotation = r * q;
    let translation = r * (q * (c - centroid) + centroid + v - c) + t;
    let rq = rotation.into_inner();
    Pose {
        rotation: [rq.i, rq.j, rq.k, rq.w].map(|a| a as f32),
        translation: [translation.x, translation.y, translation.z].map(|a| a as f32),
        pivot: pose.pivot,
    }
}

/// The head pose of a frame in the rig's frame and units: the rigid transform `y = R x + t`
/// that moves the rig's face at rest to that frame (rotation `x, y, z, w`).
#[must_use]
pub fn rig_head(placement: &Placement, pose: &Pose) -> ([f64; 4], [f64; 3]) {
    let [x, y, z, w] = pose.rotation.map(f64::from);
    let q = UnitQuaternion::new_normalize(Quaternion::new(w, x, y, z));
    let c = Vector3::from(pose.pivot.map(f64::from));
    let r = Vector3::from(pose.translation.map(f64::from));
    // In the model frame y = Q (x − c) + c + r, with x = P(x_rig): in the rig's frame the
    // rotation is Rᵀ Q R and the translation P⁻¹(Q (P(0) − c) + c + r).
    let rotation = placement.rotation_to_rig(q);
    let origin = placement.to_rig(q * (placement.rigid.translation - c) + c + r);
    let q = rotation.into_inner();
    ([q.i, q.j, q.k, q.w], [origin.x, origin.y, origin.z])
}

/// `A Bᵀ` for row-major `A` (n x len) and `B` (m x len): n x m, in f64.
fn cross(a: &[f32], b: &[f32], len: usize) -> Vec<f64> {
    a.par_chunks_exact(len)
        .flat_map_iter(|x| b.chunks_exact(len).map(move |y| dot32(x, y)))
        .collect()
}

fn dot32(a: &[f32], b: &[f32]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(&x, &y)| f64::from(x) * f64::from(y))
        .sum()
}

fn dot64(a: &[f64], b: &[f32]) -> f64 {
    a.iter().zip(b).map(|(&x, &y)| x * f64::from(y)).sum()
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// An active-set solver for `min ½ xᵀ(H + diag(d))x − cᵀx` over `lo ≤ x ≤ hi` (infinite bounds
/// allowed), with its scratch space.
struct BoxQp {
    n: usize,
    free: Vec<bool>,
    index: Vec<usize>,
    chol: Vec<f64>,
    rhs: Vec<f64>,
}

impl BoxQp {
    fn new(n: usize) -> Self {
        Self {
            n,
            free: vec![false; n],
            index: Vec::with_capacity(n),
            chol: vec![0.0; n * n],
            rhs: vec![0.0; n],
        }
    }

    /// Solves in place; `x` is the warm start (clamped into the box) and the result.
    fn solve(&mut self, h: &[f64], d: &[f64], c: &[f64], lo: &[f64], hi: &[f64], x: &mut [f64]) {
        let n = self.n;
        let hij = |i: usize, j: usize| h[i * n + j] + if i == j { d[i] } else { 0.0 };
        let scale = (0..n)
            .map(|i| hij(i, i))
            .fold(0.0_f64, f64::max)
            .max(f64::MIN_POSITIVE);
        let tol = 1e-10 * scale;
        for i in 0..n {
            x[i] = x[i].clamp(lo[i], hi[i]);
            self.free[i] = x[i] > lo[i] && x[i] < hi[i];
        }
        for _ in 0..4 * n + 8 {
            self.inner(&hij, c, lo, hi, x);
            // Release the bound variable whose gradient most wants it inside.
            let mut best: Option<(usize, f64)> = None;
            for i in (0..n).filter(|&i| !self.free[i]) {
                let grad = (0..n).map(|j| hij(i, j) * x[j]).sum::<f64>() - c[i];
                let want = if x[i] <= lo[i] { -grad } else { grad };
                if want > tol && best.is_none_or(|(_, b)| want > b) {
                    best = Some((i, want));
                }
            }
            match best {
                Some((i, _)) => self.free[i] = true,
                None => return,
            }
        }
    }

    /// Minimizes over the free variables with the bound ones fixed, stepping back to the box
    /// (and fixing the variable that meets a bound) until the free solution is inside.
    fn inner(
        &mut self,
        h: &impl Fn(usize, usize) -> f64,
        c: &[f64],
        lo: &[f64],
        hi: &[f64],
        x: &mut [f64],
    ) {
        let n = self.n;
        for _ in 0..=n {
            self.index.clear();
            self.index.extend((0..n).filter(|&i| self.free[i]));
            let f = self.index.len();
            if f == 0 {
                return;
            }
            for (a, &i) in self.index.iter().enumerate() {
                self.rhs[a] = c[i]
                    - (0..n)
                        .filter(|&j| !self.free[j])
                        .map(|j| h(i, j) * x[j])
                        .sum::<f64>();
                for (b, &j) in self.index.iter().enumerate() {
                    self.chol[a * f + b] = h(i, j);
                }
            }
            if !cholesky_solve(&mut self.chol[..f * f], &mut self.rhs[..f], f) {
                // A singular free block: fix the last freed variable at its nearer bound.
                if let Some(&i) = self.index.iter().rev().find(|&&i| lo[i].is_finite()) {
                    self.free[i] = false;
                    x[i] = if x[i] - lo[i] < hi[i] - x[i] {
                        lo[i]
                    } else {
                        hi[i]
                    };
                    continue;
                }
                return;
            }
            let z = &self.rhs[..f];
            let mut alpha = 1.0_f64;
            let mut hit = None;
            for (a, &i) in self.index.iter().enumerate() {
                let (step, bound) = if z[a] < lo[i] {
                    ((x[i] - lo[i]) / (x[i] - z[a]), lo[i])
                } else if z[a] > hi[i] {
                    ((hi[i] - x[i]) / (z[a] - x[i]), hi[i])
                } else {
                    continue;
                };
                if step < alpha {
                    alpha = step;
                    hit = Some((i, bound));
                }
            }
            for (a, &i) in self.index.iter().enumerate() {
                x[i] = (x[i] + alpha * (z[a] - x[i])).clamp(lo[i], hi[i]);
            }
            let Some((i, bound)) = hit else {
                return;
            };
            // The variable that met its bound is fixed there, with any other that reached one.
            x[i] = bound;
            for &j in &self.index {
                if x[j] <= lo[j] || x[j] >= hi[j] {
                    self.free[j] = false;
                }
            }
        }
    }
}

/// Solves `A x = b` in place for symmetric positive definite `A` (n x n, overwritten by its
/// Cholesky factor); `false` when `A` is not positive definite.
fn cholesky_solve(a: &mut [f64], b: &mut [f64], n: usize) -> bool {
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        if d <= 0.0 || !d.is_finite() {
            return false;
        }
        let d = d.sqrt();
        a[j * n + j] = d;
        for i in j + 1..n {
            let mut x = a[i * n + j];
            for k in 0..j {
                x -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = x / d;
        }
    }
    for i in 0..n {
        let mut x = b[i];
        for k in 0..i {
            x -= a[i * n + k] * b[k];
        }
        b[i] = x / a[i * n + i];
    }
    for i in (0..n).rev() {
        let mut x = b[i];
        for k in i + 1..n {
            x -= a[k * n + i] * b[k];
        }
        b[i] = x / a[i * n + i];
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Brute force over a fine grid for two variables.
    fn brute(g: &[f64; 4], c: &[f64; 2]) -> [f64; 2] {
        let mut best = (f64::INFINITY, [0.0, 0.0]);
        for a in 0..=400 {
            for b in 0..=400 {
                let w = [f64::from(a) / 400.0, f64::from(b) / 400.0];
                let f = 0.5 * (g[0] * w[0] * w[0] + 2.0 * g[1] * w[0] * w[1] + g[3] * w[1] * w[1])
                    - c[0] * w[0]
                    - c[1] * w[1];
                if f < best.0 {
                    best = (f, w);
                }
            }
        }
        best.1
    }

    #[test]
    fn box_qp_matches_brute_force_on_every_kind_of_bound() {
        let g = [2.0, 1.2, 1.2, 1.0];
        // interior, lower bound, upper bound, one of each, correlated pulls
        for c in [[1.5, 1.0], [-1.0, 0.3], [5.0, 5.0], [3.0, -2.0], [0.2, 1.5]] {
            let mut qp = BoxQp::new(2);
            let mut w = [0.5, 0.5];
            qp.solve(&g, &[0.0; 2], &c, &[0.0; 2], &[1.0; 2], &mut w);
            let want = brute(&[g[0], g[1], g[2], g[3]], &c);
            for i in 0..2 {
                assert!(
                    (w[i] - want[i]).abs() < 5e-3,
                    "c {c:?}: got {w:?}, brute force {want:?}"
                );
            }
        }
    }

    #[test]
    fn box_qp_recovers_weights_in_the_box_from_any_warm_start() {
        // A random well-posed 12-shape problem: G = DᵀD, c = Dᵀ D w_true.
        let (n, m) = (12, 60);
        let d: Vec<f64> = (0..n * m)
            .map(|i| (i * 7919 % 1000) as f64 / 500.0 - 1.0)
            .collect();
        let truth: Vec<f64> = (0..n).map(|i| [0.0, 1.0, 0.3, 0.75][i % 4]).collect();
        let mut g = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                g[i * n + j] = (0..m).map(|k| d[i * m + k] * d[j * m + k]).sum();
            }
        }
        let c: Vec<f64> = (0..n)
            .map(|i| (0..n).map(|j| g[i * n + j] * truth[j]).sum())
            .collect();
        let mut qp = BoxQp::new(n);
        for start in [0.0, 1.0, 0.5] {
            let mut w = vec![start; n];
            qp.solve(&g, &vec![0.0; n], &c, &vec![0.0; n], &vec![1.0; n], &mut w);
            for (a, b) in w.iter().zip(&truth) {
                assert!((a - b).abs() < 1e-8, "start {start}: {w:?} vs {truth:?}");
            }
        }
    }
}
