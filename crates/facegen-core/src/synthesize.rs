//! Synthesis (Eq. 8-9, 14-16): new motion for any style / expression / geometry mix.
//!
//! Style and expression vectors of a mix are convex combinations of the training ones,
//! `s = \sum_p \alpha_p s_p`, `e = \sum_j \beta_j e_j` (Eq. 15-16). The mix's coefficient matrix
//! is `B(s, e) = \mathcal{A} \times_1 s \times_2 e \times_3 F` (Eq. 8), its motion at manifold
//! point `x` is `m = B \psi(x)` (Eq. 9), and a frame in world coordinates is
//! `y_t = T_t (n(g) + m_t)` (Eq. 14) with the neutral face `n(g)` of [`crate::geometry`] and the
//! head pose `T_t` of [`crate::head`] synthesized from its own decomposition at the same `x_t`.
//!
//! [`Face`] is the model specialised to one mix: everything the per-frame path needs, so that a
//! frame costs one K x 3V product ([`Face::frame_into`] allocates nothing).
//! Head motion (Eq. 10-11) is mapped on the same circle at normalized time (see [`Face`]).

use rayon::prelude::*;

use crate::dataset::Frames;
use crate::decompose::Tucker;
use crate::embed::TimingCurve;
use crate::head::{POSE_DIM, Pose};
use crate::map::{KernelSpace, evaluate_into};
use crate::model::Model;
use crate::{Error, Result};

/// Convex weights over the model's persons (style and geometry) and expression types.
/// Each vector sums to 1 and has one entry per person / expression, in the model's order.
#[derive(Clone, Debug, PartialEq)]
pub struct Mix {
    pub style: Vec<f32>,
    pub expression: Vec<f32>,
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

fn weights(kind: &str, names: &[String], given: &[(String, f32)]) -> Result<Vec<f32>> {
    let mut out = vec![0.0_f32; names.len()];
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
        out[i] += w;
    }
    let total: f32 = out.iter().sum();
    if total <= 0.0 {
        return Err(Error::Weights(format!("{kind} weights are all zero")));
    }
    for w in &mut out {
        *w /= total;
    }
    Ok(out)
}

/// The model specialised to one mix.
///
/// Time enters as normalized time `tau` in [0, 1] over one performance. The face moves with
/// its phase `u = timing(tau)` (Eq. 3); the head moves with `tau` itself, since the head keeps
/// moving while the face holds its apex (measured on the ICT data: the phase stalls for a third
/// of the sequence while the head still sways).
#[derive(Clone, Debug, PartialEq)]
pub struct Face {
    /// `B(s, e)`, K x 3V term-major: row k is the motion of kernel term k (canonical frame).
    pub motion: Vec<f32>,
    /// `n(g)`, 3V: the neutral face (canonical frame).
    pub neutral: Vec<f32>,
    /// Head-pose coefficients, K x 7 term-major, over normalized time.
    pub head: Vec<f32>,
    /// Head rotation centre.
    pub pivot: [f32; 3],
    /// Phase over normalized time.
    pub timing: TimingCurve,
    pub kernel: KernelSpace,
}

/// Largest kernel vector (256 centres + 3 polynomial terms): per-frame buffers live on the stack.
pub const MAX_KERNEL_LEN: usize = 259;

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

    /// Positions without head motion at kernel vector `psi`: `n(g) + B(s, e) \psi` (3V).
    pub fn positions_into(&self, psi: &[f32], out: &mut [f32]) {
        evaluate_into(&self.motion, psi, Some(&self.neutral), out);
    }

    /// Head pose at normalized time `tau`.
    #[must_use]
    pub fn pose_at(&self, tau: f64) -> Pose {
        let mut psi = [0.0_f32; MAX_KERNEL_LEN];
        let psi = &mut psi[..self.kernel.len()];
        self.kernel.psi_into(tau, psi);
        let mut h = [0.0_f32; POSE_DIM];
        evaluate_into(&self.head, psi, None, &mut h);
        Pose::from_sample(&h, self.pivot)
    }

    /// One frame (Eq. 14) at normalized time `tau` into `out` (3V), with or without head
    /// motion. Allocates nothing.
    pub fn frame_into(&self, tau: f64, head_motion: bool, out: &mut [f32]) {
        let mut psi = [0.0_f32; MAX_KERNEL_LEN];
        let psi = &mut psi[..self.kernel.len()];
        self.kernel.psi_into(self.phase_at(tau), psi);
        self.positions_into(psi, out);
        if head_motion {
            self.pose_at(tau).apply(out);
        }
    }
}

/// The Lagrange polynomials through `0, 1/2, 1` at `t`: `q(t) = \sum_j L_j(t) q(t_j)` for any
/// quadratic `q`, such as a transition's coefficients over normalized time.
#[must_use]
pub fn lagrange(t: f64) -> [f64; 3] {
    [
        2.0 * (t - 0.5) * (t - 1.0),
        -4.0 * t * (t - 1.0),
        2.0 * t * (t - 0.5),
    ]
}

/// What to synthesize.
#[derive(Clone, Debug, PartialEq)]
pub struct Synthesis {
    /// The mix at the first frame.
    pub from: Mix,
    /// When set, weights move linearly from `from` to this mix over the sequence (Fig. 6, Eq. 18).
    pub to: Option<Mix>,
    /// Number of frames (>= 2).
    pub frames: usize,
    /// Phase over normalized time; `None`: the training timing curves blended with the mix.
    pub timing: Option<TimingCurve>,
    /// Apply the synthesized head motion (world coordinates) or not (canonical frame).
    pub head_motion: bool,
}

impl Model {
    /// The model specialised to `mix`, with the training timing curves blended by the mix.
    #[must_use]
    pub fn face(&self, mix: &Mix) -> Face {
        let samples = self.frame_counts.iter().copied().max().unwrap_or(2);
        let mut face = Face {
            motion: vec![0.0; self.motion.dim],
            neutral: vec![0.0; self.geometry.dim],
            head: vec![0.0; self.head.dim],
            pivot: self.pivot.map(|c| c as f32),
            timing: self.default_timing(mix, samples),
            kernel: self.kernel.clone(),
        };
        self.coefficients_into(mix, &mut face);
        face
    }

    /// Recomputes `face`'s coefficients and neutral face for `mix`, reusing its buffers and
    /// keeping its timing.
    pub fn coefficients_into(&self, mix: &Mix, face: &mut Face) {
        let s = self.style_vector(&mix.style);
        let e = self.expression_vector(&mix.expression);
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

    /// The training frame counts blended with the mix's cell weights, rounded.
    #[must_use]
    pub fn default_frames(&self, mix: &Mix) -> usize {
        let x = self.expressions().len();
        let n: f64 = self
            .frame_counts
            .iter()
            .enumerate()
            .map(|(c, &f)| f64::from(mix.style[c / x] * mix.expression[c % x]) * f as f64)
            .sum();
        (n.round() as usize).max(2)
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

    /// Synthesizes a whole sequence.
    pub fn synthesize(&self, request: &Synthesis) -> Result<Frames> {
        if request.frames < 2 {
            return Err(Error::Config(format!(
                "at least 2 frames are needed, got {}",
                request.frames
            )));
        }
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
        if request.frames < 2 || out.len() != request.frames * n {
            return Err(Error::Config(format!(
                "output holds {} floats, {} frames need {} (and at least 2 frames)",
                out.len(),
                request.frames,
                request.frames * n
            )));
        }
        let last = (request.frames - 1) as f64;
        let mut face = self.face(&request.from);
        face.timing = self.request_timing(request);
        match &request.to {
            None => {
                out.par_chunks_mut(n).enumerate().for_each(|(t, frame)| {
                    face.frame_into(t as f64 / last, request.head_motion, frame);
                });
            }
            Some(to) => {
                // B and the head coefficients are bilinear in the style and expression vectors
                // and n(g) is linear, so along the transition they are exactly quadratic in tau:
                // three evaluations, then per frame a Lagrange combination of them.
                let mut mid = face.clone();
                self.coefficients_into(&request.from.lerp(to, 0.5), &mut mid);
                let mut end = face.clone();
                self.coefficients_into(to, &mut end);
                let knots = [&face, &mid, &end];
                out.par_chunks_mut(n).enumerate().for_each_init(
                    || face.clone(),
                    |local, (t, frame)| {
                        let tau = t as f64 / last;
                        let w = lagrange(tau);
                        let blend = |out: &mut [f32], part: fn(&Face) -> &[f32]| {
                            for (i, o) in out.iter_mut().enumerate() {
                                *o = (w[0] * f64::from(part(knots[0])[i])
                                    + w[1] * f64::from(part(knots[1])[i])
                                    + w[2] * f64::from(part(knots[2])[i]))
                                    as f32;
                            }
                        };
                        blend(&mut local.motion, |f| &f.motion);
                        blend(&mut local.head, |f| &f.head);
                        blend(&mut local.neutral, |f| &f.neutral);
                        local.frame_into(tau, request.head_motion, frame);
                    },
                );
            }
        }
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
}

#[cfg(test)]
mod tests {
    use super::lagrange;

    #[test]
    fn lagrange_weights_reproduce_quadratics() {
        let q = |t: f64| 0.3 - 1.7 * t + 2.9 * t * t;
        for i in 0..=10 {
            let t = f64::from(i) / 10.0;
            let w = lagrange(t);
            let got = w[0] * q(0.0) + w[1] * q(0.5) + w[2] * q(1.0);
            assert!((got - q(t)).abs() < 1e-12, "t = {t}: {got} vs {}", q(t));
            assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        }
    }
}
