//! Synthesis (Eq. 8-9, 14-16): new motion for any style / expression / geometry mix.
//!
//! Style and expression vectors of a mix are convex combinations of the training ones,
//! `s = Σ_p α_p s_p`, `e = Σ_j β_j e_j` (Eq. 15-16). The mix's coefficient matrix
//! is `B(s, e) = 𝒜 ×₁ s ×₂ e ×₃ F` (Eq. 8), its motion at manifold
//! point `x` is `m = B ψ(x)` (Eq. 9), and a frame in world coordinates is
//! `y_t = T_t (n(g) + m_t)` (Eq. 14) with the neutral face `n(g)` of [`crate::geometry`] and the
//! head pose `T_t` of [`crate::head`] synthesized from its own decomposition at the same `x_t`.
//!
//! [`Face`] is the model specialised to one mix: everything the per-frame path needs, so that a
//! frame costs one K x 3V product ([`Face::frame_into`] allocates nothing).
//! Head motion (Eq. 10-11) is mapped on the same circle at normalized time (see [`Face`]).
//!
//! # Time
//!
//! A performance runs over normalized time `τ ∈ [0, 1]`; its length in seconds comes from the
//! training takes: cell `(p, e)` lasts `(T_pe − 1) / fps_pe` from its first frame to its last
//! ([`Model::cell_seconds`]), a mix lasts the cells' lengths blended by its cell weights
//! `α_p β_e` ([`Model::default_seconds`]) and is written by default at the rate of its heaviest
//! cell ([`Model::default_fps`]), with [`frames_for`] frames. So a pure training cell comes out
//! at exactly its own frame count and rate, and a mix of a 30 fps and a 60 fps person lasts
//! the blend of their durations, not of their frame counts. Where the data stated no rate every
//! cell has the model's one rate (30 fps), and the default frame count is the training frame
//! counts blended by the mix, as before rates were per cell.

use crate::dataset::Frames;
use crate::decompose::Tucker;
use crate::embed::TimingCurve;
use crate::head::{POSE_DIM, Pose};
use crate::kernel::{KernelSpace, MAX_LEN};
use crate::map::{accumulate_into, evaluate_into};
use crate::model::Model;
use crate::par::prelude::*;
use crate::{Error, Result};

/// Convex weights over the model's persons (style and geometry) and expression types.
/// Each vector sums to 1 and has one entry per person / expression, in the model's order.
///
/// ```
/// use facegen_core::Mix;
///
/// let model = facegen_demo::trained(); // persons alice, bruno, chen
/// let w = |n: &str, x: f32| (n.to_owned(), x);
/// let mix = Mix::from_names(model, &[w("alice", 1.0), w("chen", 3.0)], &[w("coy_flirtation", 1.0)], None)?;
/// assert_eq!(mix.style, [0.25, 0.0, 0.75]); // normalized
/// assert_eq!(mix.geometry, mix.style); // geometry follows the style unless given
/// assert!(Mix::from_names(model, &[w("dana", 1.0)], &[w("coy_flirtation", 1.0)], None).is_err());
/// # Ok::<(), facegen_core::Error>(())
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct Mix {
    /// `α_p`: how much of each person's style of motion (Eq. 15).
    pub style: Vec<f32>,
    /// `β_e`: how much of each expression type (Eq. 16).
    pub expression: Vec<f32>,
    /// How much of each person's neutral face (Eq. 12-13, 18).
    pub geometry: Vec<f32>,
}

impl Mix {
    /// The training cell of person `p` performing expression `e`.
    #[must_use]
    pub fn cell(model: &Model, p: usize, e: usize) -> Self {
        let one_hot = |n: usize, i: usize| {
            (0..n)
                .map(|j| if j == i { 1.0 } else { 0.0 })
                .collect::<Vec<f32>>()
        };
        Self {
            style: one_hot(model.persons().len(), p),
            expression: one_hot(model.expressions().len(), e),
            geometry: one_hot(model.persons().len(), p),
        }
    }

    /// From named weights; geometry defaults to the style weights. Names must be the model's,
    /// weights non-negative and not all zero; they are normalized to sum 1.
    pub fn from_names(
        model: &Model,
        style: &[(String, f32)],
        expression: &[(String, f32)],
        geometry: Option<&[(String, f32)]>,
    ) -> Result<Self> {
        let style = weights("style", model.persons(), style)?;
        let expression = weights("expression", model.expressions(), expression)?;
        let geometry = match geometry {
            Some(g) => weights("geometry", model.persons(), g)?,
            None => style.clone(),
        };
        Ok(Self {
            style,
            expression,
            geometry,
        })
    }

    /// Weights from raw vectors (checked and normalized like [`Mix::from_names`]).
    pub fn new(model: &Model, style: &[f32], expression: &[f32], geometry: &[f32]) -> Result<Self> {
        let check = |kind: &str, names: &[String], w: &[f32]| -> Result<Vec<f32>> {
            if w.len() != names.len() {
                return Err(Error::Weights(format!(
                    "{kind} needs {} weights ({}), got {}",
                    names.len(),
                    names.join(", "),
                    w.len()
                )));
            }
            let named: Vec<(String, f32)> = names.iter().cloned().zip(w.iter().copied()).collect();
            weights(kind, names, &named)
        };
        Ok(Self {
            style: check("style", model.persons(), style)?,
            expression: check("expression", model.expressions(), expression)?,
            geometry: check("geometry", model.persons(), geometry)?,
        })
    }

    /// `(1 - t) self + t other`.
    #[must_use]
    pub fn lerp(&self, other: &Self, t: f32) -> Self {
        let mix = |a: &[f32], b: &[f32]| {
            a.iter()
                .zip(b)
                .map(|(x, y)| (1.0 - t) * x + t * y)
                .collect()
        };
        Self {
            style: mix(&self.style, &other.style),
            expression: mix(&self.expression, &other.expression),
            geometry: mix(&self.geometry, &other.geometry),
        }
    }
}

/// Named weights as one weight per name, normalized to sum 1. Summed and divided in f64: the
/// sum of f32 weights near `f32::MAX` (`3e38 + 3e38`) is finite there, where in f32 it would be
/// infinite and every weight would come out zero.
fn weights(kind: &str, names: &[String], given: &[(String, f32)]) -> Result<Vec<f32>> {
    let mut out = vec![0.0_f64; names.len()];
    for (name, w) in given {
        let Some(i) = names.iter().position(|n| n == name) else {
            return Err(Error::Weights(format!(
                "unknown {kind} '{name}'; the model has: {}",
                names.join(", ")
            )));
        };
        if !w.is_finite() || *w < 0.0 {
            return Err(Error::Weights(format!(
                "{kind} weight for '{name}' must be a non-negative number, got {w}"
            )));
        }
        out[i] += f64::from(*w);
    }
    let total: f64 = out.iter().sum();
    if total <= 0.0 {
        return Err(Error::Weights(format!("{kind} weights are all zero")));
    }
    Ok(out.iter().map(|w| (w / total) as f32).collect())
}

/// Most coefficient blocks of a [`Face`]: a transition that moves both style and expression is
/// quadratic in time.
pub const MAX_BLOCKS: usize = 3;

/// A face over time: the model specialised to one mix, or to a transition whose mix moves
/// linearly from one mix to another over the performance (Fig. 6, Eq. 18). Core evaluates it
/// ([`Face::frame_into`]); the glTF writer reads its polynomial blocks and the viewer uploads
/// them and evaluates [`Face::weights_into`] on the GPU.
///
/// Time enters as normalized time `τ` in [0, 1] over one performance. The face moves with
/// its phase `u = timing(τ)` (Eq. 3); the head moves with `τ` itself, since the head keeps
/// moving while the face holds its apex (measured on the ICT data: the phase stalls for a third
/// of the sequence while the head still sways).
///
/// The coefficients are polynomials in `τ`, stored as `J` blocks (`J` = [`Face::blocks`]):
///
/// ```text
/// B(τ) = Σ_j τʲ B_j      motion, K x 3V per block (Eq. 8)
/// H(τ) = Σ_j τʲ H_j      head pose, K x 7 per block (Eq. 10-11)
/// n(τ) = Σ_j τʲ n_j      neutral face, 3V per block (Eq. 12-13)
/// y(τ) = T(τ) (n(τ) + B(τ) ψ(x(u(τ))))      one frame in world coordinates (Eq. 9, 14)
/// ```
///
/// A fixed mix has `J = 1`. Along a transition the style and expression vectors are linear in
/// `τ` and `B(s, e)` is bilinear in them, so `B` is linear in `τ` when one of them moves and
/// quadratic when both do (`J = 3`); `n(g)` is linear in the geometry weights. The blocks are
/// exact, from evaluations of the mix at `τ = 0, 1/2, 1`; a block of a part that does not move
/// is exactly zero.
#[derive(Clone, Debug, PartialEq)]
pub struct Face {
    /// `J`: 1 for a fixed mix, 2 or 3 for a transition.
    pub blocks: usize,
    /// `B_j`, J x K x 3V, term-major: row `j K + k` is the motion of kernel term `k` times `τʲ`
    /// (canonical frame).
    pub motion: Vec<f32>,
    /// `n_j`, J x 3V (canonical frame).
    pub neutral: Vec<f32>,
    /// `H_j`, J x K x 7 term-major, over normalized time.
    pub head: Vec<f32>,
    /// Head rotation centre.
    pub pivot: [f32; 3],
    /// Phase over normalized time.
    pub timing: TimingCurve,
    /// The model's kernel space: `ψ` of [`Face::weights_into`].
    pub kernel: KernelSpace,
}

impl Face {
    /// Facial phase `u` at normalized time `tau`.
    #[must_use]
    pub fn phase_at(&self, tau: f64) -> f64 {
        self.timing.phase_at(tau)
    }

    /// Length K of the kernel vector.
    #[must_use]
    pub fn kernel_len(&self) -> usize {
        self.kernel.len()
    }

    /// 3V: floats per frame.
    #[must_use]
    pub fn frame_len(&self) -> usize {
        self.neutral.len() / self.blocks
    }

    /// Length `J (1 + K)` of [`Face::weights_into`]'s output.
    #[must_use]
    pub fn weights_len(&self) -> usize {
        self.blocks * (1 + self.kernel.len())
    }

    /// `τʲ` for each block.
    fn powers(&self, tau: f64) -> [f32; MAX_BLOCKS] {
        let mut a = [0.0_f32; MAX_BLOCKS];
        let mut power = 1.0_f64;
        for x in &mut a[..self.blocks] {
            *x = power as f32;
            power *= tau;
        }
        a
    }

    /// `out[j K + k] = τʲ ψ_k` for the kernel vector `ψ` at `at`: the weights of the stacked
    /// J K coefficient rows.
    fn row_weights_into(&self, tau: f64, at: f64, out: &mut [f32]) {
        let k = self.kernel.len();
        self.kernel.psi_into(at, &mut out[..k]);
        let a = self.powers(tau);
        for j in (1..self.blocks).rev() {
            let (psi, rest) = out.split_at_mut(k);
            for (o, &p) in rest[(j - 1) * k..j * k].iter_mut().zip(psi.iter()) {
                *o = a[j] * p;
            }
        }
    }

    /// The per-frame weights at normalized time `tau` into `out` (length [`Face::weights_len`]):
    /// `[a_0 .. a_{J-1}, a_0 ψ_0 .. a_0 ψ_{K-1}, a_1 ψ_0 ..]` with `a_j = τʲ` and `ψ` at the facial
    /// phase, so that the frame without head motion is `Σ_j a_j n_j + Σ_{j,k} a_j ψ_k B_jk`.
    /// This is what the viewer's compute shader evaluates.
    pub fn weights_into(&self, tau: f64, out: &mut [f32]) {
        let j = self.blocks;
        assert_eq!(
            out.len(),
            self.weights_len(),
            "weights have the wrong length"
        );
        out[..j].copy_from_slice(&self.powers(tau)[..j]);
        self.row_weights_into(tau, self.phase_at(tau), &mut out[j..]);
    }

    /// Positions without head motion at normalized time `tau` (3V): `n(τ) + B(τ) ψ(x(u(τ)))`.
    /// Allocates nothing.
    pub fn positions_into(&self, tau: f64, out: &mut [f32]) {
        let mut w = [0.0_f32; MAX_BLOCKS * MAX_LEN];
        let w = &mut w[..self.blocks * self.kernel.len()];
        self.row_weights_into(tau, self.phase_at(tau), w);
        if self.blocks == 1 {
            evaluate_into(&self.motion, w, Some(&self.neutral), out);
        } else {
            self.neutral_into(tau, out);
            accumulate_into(&self.motion, w, out);
        }
    }

    /// The neutral face `n(τ) = Σ_j τʲ n_j` at normalized time `tau` into `out` (3V).
    fn neutral_into(&self, tau: f64, out: &mut [f32]) {
        let n = out.len();
        // τ⁰ = 1: the first block as it is.
        out.copy_from_slice(&self.neutral[..n]);
        let a = self.powers(tau);
        let blocks = a.iter().zip(self.neutral.chunks_exact(n));
        for (&a, block) in blocks.take(self.blocks).skip(1) {
            for (o, &b) in out.iter_mut().zip(block) {
                *o += a * b;
            }
        }
    }

    /// The facial motion at normalized time `tau` into `out` (3V, canonical frame, data units):
    /// `B(τ) ψ(x(u(τ)))`, what [`Face::positions_into`] adds to the neutral face `n(τ)`.
    /// Allocates nothing.
    pub fn motion_into(&self, tau: f64, out: &mut [f32]) {
        let mut w = [0.0_f32; MAX_BLOCKS * MAX_LEN];
        let w = &mut w[..self.blocks * self.kernel.len()];
        self.row_weights_into(tau, self.phase_at(tau), w);
        if self.blocks == 1 {
            evaluate_into(&self.motion, w, None, out);
        } else {
            out.fill(0.0);
            accumulate_into(&self.motion, w, out);
        }
    }

    /// The facial motion `Σ_{j,k} a_j ψ_k B_jk` into `out` (3V, canonical frame, data units)
    /// for per-frame `weights` as [`Face::weights_into`] writes them (their first `J` entries,
    /// the neutral face's `a_j`, are not used): [`Face::motion_into`] when the weights are
    /// already at hand, as in the viewer, whose compute shader evaluates the same sum.
    ///
    /// # Panics
    /// If `weights` is not [`Face::weights_len`] long or `out` not [`Face::frame_len`].
    pub fn motion_with_weights_into(&self, weights: &[f32], out: &mut [f32]) {
        assert_eq!(weights.len(), self.weights_len(), "weights of another face");
        out.fill(0.0);
        accumulate_into(&self.motion, &weights[self.blocks..], out);
    }

    /// Head pose at normalized time `tau`.
    #[must_use]
    pub fn pose_at(&self, tau: f64) -> Pose {
        let mut w = [0.0_f32; MAX_BLOCKS * MAX_LEN];
        let w = &mut w[..self.blocks * self.kernel.len()];
        self.row_weights_into(tau, tau, w);
        let mut h = [0.0_f32; POSE_DIM];
        evaluate_into(&self.head, w, None, &mut h);
        Pose::from_sample(&h, self.pivot)
    }

    /// One frame (Eq. 14) at normalized time `tau` into `out` (3V), with or without head
    /// motion. Allocates nothing.
    pub fn frame_into(&self, tau: f64, head_motion: bool, out: &mut [f32]) {
        self.positions_into(tau, out);
        if head_motion {
            self.pose_at(tau).apply(out);
        }
    }

    /// Frames at normalized times `taus` into `out` (`taus.len()` x 3V, row-major): what
    /// [`Face::frame_into`] gives for each, as one matrix product over all of them, so that the
    /// coefficients are read once for the batch rather than once per frame. The same frames but
    /// for the order of the float sums.
    ///
    /// # Panics
    /// If `out` does not hold `taus.len()` frames.
    pub fn frames_into(&self, taus: &[f64], head_motion: bool, out: &mut [f32]) {
        let n = self.frame_len();
        assert_eq!(out.len(), taus.len() * n, "output of another frame count");
        let rows = self.blocks * self.kernel.len();
        let mut weights = vec![0.0_f32; taus.len() * rows];
        for ((&tau, w), o) in taus
            .iter()
            .zip(weights.chunks_exact_mut(rows))
            .zip(out.chunks_exact_mut(n))
        {
            self.row_weights_into(tau, self.phase_at(tau), w);
            self.neutral_into(tau, o);
        }
        // Row-major `rows x 3V` coefficients and `frames x rows` weights are column-major
        // `3V x rows` and `rows x frames`: out (column-major 3V x frames) += B W.
        let b = nalgebra::DMatrixView::<f32>::from_slice(&self.motion, n, rows);
        let w = nalgebra::DMatrixView::<f32>::from_slice(&weights, rows, taus.len());
        nalgebra::DMatrixViewMut::<f32>::from_slice(out, n, taus.len()).gemm(1.0, &b, &w, 1.0);
        if head_motion {
            for (&tau, o) in taus.iter().zip(out.chunks_exact_mut(n)) {
                self.pose_at(tau).apply(o);
            }
        }
    }
}

/// Frames per [`Face::frames_into`] call where many frames are made: enough that the
/// coefficients are read a few times per sequence, few enough that a batch stays small.
pub(crate) const FRAME_BATCH: usize = 16;

/// What to synthesize.
#[derive(Clone, Debug, PartialEq)]
pub struct Synthesis {
    /// The mix at the first frame.
    pub from: Mix,
    /// When set, weights move linearly from `from` to this mix over the sequence (Fig. 6, Eq. 18).
    pub to: Option<Mix>,
    /// Number of frames (>= 2), spread evenly over one performance: frame `t` is at normalized
    /// time `t / (frames − 1)`. At `fps` frames per second a performance `seconds` long has
    /// [`frames_for`]`(seconds, fps)` frames; [`Model::default_frames`] is the mix's own.
    pub frames: usize,
    /// Phase over normalized time; `None`: the training timing curves blended with the mix.
    pub timing: Option<TimingCurve>,
    /// Apply the synthesized head motion (world coordinates) or not (canonical frame).
    pub head_motion: bool,
}

impl Model {
    /// The model specialised to `mix` (one block), with the training timing curves blended by
    /// the mix.
    #[must_use]
    pub fn face(&self, mix: &Mix) -> Face {
        let mut face = Face {
            blocks: 1,
            motion: Vec::new(),
            neutral: Vec::new(),
            head: Vec::new(),
            pivot: self.pivot.map(|c| c as f32),
            timing: self.default_timing(mix, self.timing_samples()),
            kernel: self.kernel.clone(),
        };
        self.coefficients_into(mix, &mut face);
        face
    }

    /// The transition from `from` to `to`: the mix at normalized time `τ` is
    /// `from.lerp(to, τ)` (Fig. 6, Eq. 18), as exact polynomial blocks (see [`Face`]). Its
    /// timing is the two mixes' training timing curves averaged.
    #[must_use]
    pub fn transition(&self, from: &Mix, to: &Mix) -> Face {
        let moves = |part: fn(&Mix) -> &Vec<f32>| part(from) != part(to);
        let degree = usize::from(moves(|m| &m.style)) + usize::from(moves(|m| &m.expression));
        let geometry_moves = moves(|m| &m.geometry);
        let blocks = 1 + degree.max(usize::from(geometry_moves));
        let mut face = self.face(from);
        if blocks == 1 {
            return face;
        }
        let end = self.face(to);
        face.timing = TimingCurve::blend(
            &[(&face.timing, 0.5), (&end.timing, 0.5)],
            self.timing_samples(),
        );
        let mid = (degree == 2).then(|| self.face(&from.lerp(to, 0.5)));
        if degree > 0 {
            face.motion = power_blocks(
                blocks,
                &face.motion,
                mid.as_ref().map(|m| &m.motion[..]),
                &end.motion,
            );
            face.head = power_blocks(
                blocks,
                &face.head,
                mid.as_ref().map(|m| &m.head[..]),
                &end.head,
            );
        } else {
            face.motion.resize(blocks * face.motion.len(), 0.0);
            face.head.resize(blocks * face.head.len(), 0.0);
        }
        if geometry_moves {
            face.neutral = power_blocks(blocks, &face.neutral, None, &end.neutral);
        } else {
            face.neutral.resize(blocks * face.neutral.len(), 0.0);
        }
        face.blocks = blocks;
        face
    }

    /// The face `request` describes (a mix or a transition) with the timing it asks for.
    #[must_use]
    pub fn face_of(&self, request: &Synthesis) -> Face {
        let mut face = match &request.to {
            None => self.face(&request.from),
            Some(to) => self.transition(&request.from, to),
        };
        face.timing = self.request_timing(request);
        face
    }

    /// Recomputes `face` for the fixed `mix` (one block), reusing its buffers and keeping its
    /// timing.
    pub fn coefficients_into(&self, mix: &Mix, face: &mut Face) {
        let s = self.style_vector(&mix.style);
        let e = self.expression_vector(&mix.expression);
        face.blocks = 1;
        face.motion.resize(self.motion.dim, 0.0);
        self.motion.cell_into(&s, &e, &mut face.motion);
        let hs = Tucker::combine(&self.head.style, self.head.ranks[0], &mix.style);
        let he = Tucker::combine(&self.head.expression, self.head.ranks[1], &mix.expression);
        face.head.resize(self.head.dim, 0.0);
        self.head.cell_into(&hs, &he, &mut face.head);
        face.neutral.resize(self.geometry.dim, 0.0);
        crate::geometry::neutral_into(
            &self.geometry,
            &self.geometry_vector(&mix.geometry),
            &mut face.neutral,
        );
    }

    /// The face of training cell `(p, e)` with the given motion coefficients (K x 3V): with
    /// `motion` = [`Tucker::cell`]`(p, e)` this is [`Model::face`] of [`Mix::cell`], bit for
    /// bit, without rebuilding the cell from the basis (evaluation rebuilds many cells at once).
    #[must_use]
    pub(crate) fn cell_face(&self, p: usize, e: usize, motion: Vec<f32>) -> Face {
        assert_eq!(motion.len(), self.motion.dim, "motion has the wrong length");
        let mut head = vec![0.0; self.head.dim];
        self.head
            .cell_into(self.head.style_of(p), self.head.expression_of(e), &mut head);
        let mut neutral = vec![0.0; self.geometry.dim];
        crate::geometry::neutral_into(&self.geometry, self.geometry.style_of(p), &mut neutral);
        Face {
            blocks: 1,
            motion,
            neutral,
            head,
            pivot: self.pivot.map(|c| c as f32),
            timing: self.timing(p, e).clone(),
            kernel: self.kernel.clone(),
        }
    }

    /// Samples of a timing curve made for a face: the longest training sequence's frames.
    fn timing_samples(&self) -> usize {
        self.frame_counts.iter().copied().max().unwrap_or(2)
    }

    /// Style vector of convex person weights (Eq. 15).
    #[must_use]
    pub fn style_vector(&self, weights: &[f32]) -> Vec<f64> {
        Tucker::combine(&self.motion.style, self.motion.ranks[0], weights)
    }

    /// Expression vector of convex expression weights (Eq. 16).
    #[must_use]
    pub fn expression_vector(&self, weights: &[f32]) -> Vec<f64> {
        Tucker::combine(&self.motion.expression, self.motion.ranks[1], weights)
    }

    /// Geometry style vector of convex person weights (Eq. 18).
    #[must_use]
    pub fn geometry_vector(&self, weights: &[f32]) -> Vec<f64> {
        Tucker::combine(&self.geometry.style, self.geometry.ranks[0], weights)
    }

    /// The training timing curves blended with the mix's cell weights `alpha_p beta_e`,
    /// sampled at `frames` times.
    #[must_use]
    pub fn default_timing(&self, mix: &Mix, frames: usize) -> TimingCurve {
        let x = self.expressions().len();
        let curves: Vec<(&TimingCurve, f64)> = self
            .timing
            .iter()
            .enumerate()
            .map(|(c, curve)| (curve, f64::from(mix.style[c / x] * mix.expression[c % x])))
            .collect();
        TimingCurve::blend(&curves, frames)
    }

    /// Length in seconds of the training take of person `p` performing expression `e`, from
    /// its first frame to its last: `(frames − 1) / fps`.
    #[must_use]
    pub fn cell_seconds(&self, p: usize, e: usize) -> f64 {
        (self.frame_count(p, e) - 1) as f64 / f64::from(self.cell_fps(p, e))
    }

    /// The training takes' lengths in seconds ([`Model::cell_seconds`]) blended with the
    /// mix's cell weights `α_p β_e`: how long the mix's performance lasts, so that a mix of a
    /// 30 fps and a 60 fps person plays at the right speed.
    #[must_use]
    pub fn default_seconds(&self, mix: &Mix) -> f64 {
        let x = self.expressions().len();
        (0..self.frame_counts.len())
            .map(|c| {
                f64::from(mix.style[c / x] * mix.expression[c % x])
                    * self.cell_seconds(c / x, c % x)
            })
            .sum()
    }

    /// The frame rate a mix is written at by default: that of its heaviest cell (largest
    /// `α_p β_e`; the first in cell order `p X + e` on a tie). A training cell's own rate.
    #[must_use]
    pub fn default_fps(&self, mix: &Mix) -> f32 {
        let x = self.expressions().len();
        let mut best = (0, f32::NEG_INFINITY);
        for c in 0..self.frame_counts.len() {
            let w = mix.style[c / x] * mix.expression[c % x];
            if w > best.1 {
                best = (c, w);
            }
        }
        self.cell_fps(best.0 / x, best.0 % x)
    }

    /// Frames of the mix's performance at its default rate:
    /// [`frames_for`]`(`[`Model::default_seconds`]`, `[`Model::default_fps`]`)`. A training
    /// cell gets exactly its own frame count. When every cell has one rate (30 fps where the
    /// data said none) this is the training frame counts blended by the mix, rounded.
    #[must_use]
    pub fn default_frames(&self, mix: &Mix) -> usize {
        frames_for(self.default_seconds(mix), self.default_fps(mix))
    }

    /// Frames of the mix's performance written at `fps` (`facegen export --fps`): its length
    /// resampled, [`frames_for`]`(`[`Model::default_seconds`]`, fps)`, when the training data
    /// stated its rates ([`Model::has_stated_fps`]). Without stated rates the length in seconds
    /// is not known, and it is [`Model::default_frames`], played at `fps`.
    #[must_use]
    pub fn frames_at(&self, mix: &Mix, fps: f32) -> usize {
        if self.has_stated_fps() {
            frames_for(self.default_seconds(mix), fps)
        } else {
            self.default_frames(mix)
        }
    }

    /// The timing curve `request` uses (its own, or the training curves blended by the mix;
    /// for a transition, the two mixes' curves averaged).
    #[must_use]
    pub fn request_timing(&self, request: &Synthesis) -> TimingCurve {
        let n = request.frames;
        request.timing.clone().unwrap_or_else(|| match &request.to {
            None => self.default_timing(&request.from, n),
            Some(to) => {
                let a = self.default_timing(&request.from, n);
                let b = self.default_timing(to, n);
                TimingCurve::blend(&[(&a, 0.5), (&b, 0.5)], n)
            }
        })
    }

    /// Checks that `frames` frames of this model's mesh can be held in memory (what this
    /// machine has available: on Linux `MemAvailable + SwapFree`): the error says how many bytes
    /// they need and what the limit is.
    pub(crate) fn check_frames(&self, frames: usize) -> Result<()> {
        let v = self.vertex_count();
        crate::memory::check(
            &format!("{frames} frames of {v} vertices (frames x 3 x vertices floats)"),
            &[frames, 3, v],
            size_of::<f32>(),
        )
        .map(drop)
        .map_err(Error::Config)
    }

    /// Synthesizes a whole sequence.
    pub fn synthesize(&self, request: &Synthesis) -> Result<Frames> {
        if request.frames < 2 {
            return Err(Error::Config(format!(
                "at least 2 frames are needed, got {}",
                request.frames
            )));
        }
        self.check_frames(request.frames)?;
        let n = 3 * self.vertex_count();
        let mut positions = vec![0.0_f32; request.frames * n];
        self.synthesize_into(request, &mut positions)?;
        Ok(Frames {
            count: request.frames,
            vertex_count: self.vertex_count(),
            positions,
        })
    }

    /// Synthesizes into `out` (frames x 3V).
    pub fn synthesize_into(&self, request: &Synthesis, out: &mut [f32]) -> Result<()> {
        let n = 3 * self.vertex_count();
        let needed = request.frames.checked_mul(n);
        if request.frames < 2 || needed != Some(out.len()) {
            return Err(Error::Config(format!(
                "output holds {} floats, {} frames need {} (and at least 2 frames)",
                out.len(),
                request.frames,
                needed.map_or_else(|| "more than a usize".to_owned(), |n| n.to_string())
            )));
        }
        let last = (request.frames - 1) as f64;
        let face = self.face_of(request);
        out.par_chunks_mut(FRAME_BATCH * n)
            .enumerate()
            .for_each(|(b, frames)| {
                let taus: Vec<f64> = (0..frames.len() / n)
                    .map(|i| (b * FRAME_BATCH + i) as f64 / last)
                    .collect();
                face.frames_into(&taus, request.head_motion, frames);
            });
        Ok(())
    }

    /// The kernel vector `psi(x(u))` at phase `u` into `out` (length [`Model::kernel_len`]).
    pub fn kernel_into(&self, phase: f64, out: &mut [f32]) {
        self.kernel.psi_into(phase, out);
    }

    /// Length K of the kernel vector.
    #[must_use]
    pub fn kernel_len(&self) -> usize {
        self.kernel.len()
    }

    /// `out = B ψ(x(u))`: the facial motion (3V, canonical frame, data units) of motion
    /// coefficients `B` (K x 3V, term-major: a training cell's from
    /// [`Tucker::cells`](crate::decompose::Tucker::cells), or one block of [`Face::motion`]) at
    /// phase `u` of the performance (Eq. 9). Allocates nothing.
    pub fn motion_at_into(&self, coefficients: &[f32], phase: f64, out: &mut [f32]) {
        let mut psi = [0.0_f32; MAX_LEN];
        let psi = &mut psi[..self.kernel.len()];
        self.kernel.psi_into(phase, psi);
        evaluate_into(coefficients, psi, None, out);
    }
}

/// Frames of a performance `seconds` long from its first frame to its last, at `fps`:
/// `round(seconds × fps) + 1`, at least 2. Frame `t` plays at `t / fps` seconds and sits at
/// normalized time `τ = t / (frames − 1)`, so when `seconds × fps` is whole, takes of one length
/// at different rates show the same motion at equal times.
#[must_use]
pub fn frames_for(seconds: f64, fps: f32) -> usize {
    let frames = (seconds * f64::from(fps)).round();
    if frames.is_finite() && frames > 0.0 {
        (frames as usize).saturating_add(1).max(2)
    } else {
        2
    }
}

/// `blocks` power-form blocks `[c_0, c_1, c_2, 0 ..]` of the polynomial in `τ` with values `at0`,
/// `mid` and `at1` at `τ = 0, 1/2, 1` (a line through the ends when `mid` is `None`):
/// `c_1 = 4 m − 3 a − b`, `c_2 = 2 a + 2 b − 4 m` (a line: `c_1 = b − a`), in f64.
fn power_blocks(blocks: usize, at0: &[f32], mid: Option<&[f32]>, at1: &[f32]) -> Vec<f32> {
    let n = at0.len();
    let mut out = vec![0.0_f32; blocks * n];
    out[..n].copy_from_slice(at0);
    let (linear, quadratic) = out[n..].split_at_mut(n);
    for i in 0..n {
        let (a, b) = (f64::from(at0[i]), f64::from(at1[i]));
        match mid {
            None => linear[i] = (b - a) as f32,
            Some(m) => {
                let m = f64::from(m[i]);
                linear[i] = (4.0 * m - 3.0 * a - b) as f32;
                quadratic[i] = (2.0 * a + 2.0 * b - 4.0 * m) as f32;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::power_blocks;

    #[test]
    fn power_blocks_reproduce_quadratics_and_lines() {
        let q = |t: f64| [0.3 - 1.7 * t + 2.9 * t * t, -2.0 + 0.5 * t * t];
        let at = |t: f64| q(t).map(|x| x as f32);
        let c = power_blocks(3, &at(0.0), Some(&at(0.5)), &at(1.0));
        let line = power_blocks(2, &[1.0, -3.0], None, &[2.5, 4.0]);
        for i in 0..=10 {
            let t = f64::from(i) / 10.0;
            for (d, want) in q(t).iter().enumerate() {
                let got = f64::from(c[d]) + t * f64::from(c[2 + d]) + t * t * f64::from(c[4 + d]);
                assert!((got - want).abs() < 1e-6, "t = {t}: {got} vs {want}");
            }
            let got = f64::from(line[0]) + t * f64::from(line[2]);
            assert!((got - (1.0 + 1.5 * t)).abs() < 1e-6, "t = {t}: {got}");
        }
    }
}
