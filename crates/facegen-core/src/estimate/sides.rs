//! A new person's left-right asymmetry, carried to the types they did not perform as a gain.
//!
//! A person who moves one side of the face more than the other does so in every expression:
//! their motion of type `k` is about `(1 + b s) ⊙ M_k`, with `M_k` a symmetric performance of
//! it, `s` each vertex's side of the face (-1 to 1) and `b` the person's asymmetry. The convex
//! weights mix the training persons' asymmetries and so reach only theirs. What the seen takes
//! show beyond that mix is fitted as `b`, by least squares against `s ⊙` the convex fit, and
//! the prediction of an unseen type `k` is `(1 + β b s) ⊙` its convex prediction: the gain
//! falls on that type's own motion, where a habit ([`super::habit`]) would carry the seen
//! type's pattern.
//!
//! `s` comes from the model's mean neutral face: the position along x about the centroid,
//! reaching ±1 at [`RAMP`] of the face's width from the midline, so that the midline's
//! vertices have no side. x is the face's left-right axis in the ICT and FLAME registrations;
//! where a dataset's is another, the gain explains little of the training persons' cells and
//! its share can fall to 0. `β`, the share of `b` carried, is chosen by leave-one-person-out on
//! the model's observed cells as the habit's share is ([`CellSpace::side_share_by_persons`]); every
//! error there is a quadratic in `β` of the cells' Gram entries under `G` and under `G` with
//! the columns weighted by `s` and by `s²` ([`SidedGrams`]).

use nalgebra::DMatrix;

use crate::decompose::{Products, Tucker, metric_gram};

use super::style::bilinear;
use super::{CellSpace, MotionMetric};

/// Distance from the midline, as a share of the face's width along x, where a vertex's side
/// reaches ±1.
pub(crate) const RAMP: f64 = 0.1;

/// The asymmetry a fit carries: `β b` and each vertex's side.
#[derive(Clone, Debug, PartialEq)]
pub struct Asymmetry {
    /// `β b`: the gain on the +x side (negative: the -x side moves more).
    pub gain: f32,
    /// `s`, one per vertex, -1 to 1.
    pub sides: Vec<f32>,
}

impl Asymmetry {
    /// Multiplies the coefficients `out` (K x 3V) by `1 + gain s`, vertex by vertex.
    pub fn apply(&self, out: &mut [f32]) {
        scale_vertices(out, &self.sides, |s| 1.0 + self.gain * s);
    }

    /// A take `x` less what the gain adds to its convex fit `fitted` (K x 3V each).
    pub(crate) fn take_out(&self, x: &[f32], fitted: &[f32]) -> Vec<f32> {
        let added = sided(fitted, &self.sides);
        x.iter()
            .zip(&added)
            .map(|(&v, &s)| v - self.gain * s)
            .collect()
    }
}

/// Each vertex's side of `neutral` (3V): `(x - x̄) / (RAMP w)` clamped to -1..1, with `x̄` the
/// centroid and `w` the width along x.
pub(crate) fn of_face(neutral: &[f32]) -> Vec<f32> {
    let xs: Vec<f64> = neutral.chunks_exact(3).map(|p| f64::from(p[0])).collect();
    let centre = xs.iter().sum::<f64>() / xs.len().max(1) as f64;
    let (lo, hi) = xs
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    let ramp = RAMP * (hi - lo);
    xs.iter()
        .map(|&x| {
            if ramp > 0.0 {
                ((x - centre) / ramp).clamp(-1.0, 1.0) as f32
            } else {
                0.0
            }
        })
        .collect()
}

/// `s ⊙ x` for coefficients `x` (K x 3V).
fn sided(x: &[f32], sides: &[f32]) -> Vec<f32> {
    let mut out = x.to_vec();
    scale_vertices(&mut out, sides, |s| s);
    out
}

/// Multiplies each vertex's coordinates in every row of `x` (K x 3V) by `weight(s)`, `s` its
/// side.
fn scale_vertices(x: &mut [f32], sides: &[f32], weight: impl Fn(f32) -> f32) {
    for row in x.chunks_exact_mut(3 * sides.len()) {
        for (xyz, &s) in row.chunks_exact_mut(3).zip(sides) {
            let w = weight(s);
            for v in xyz {
                *v *= w;
            }
        }
    }
}

/// `b`: the least squares gain of residuals `takes[i] - fitted[i]` on `s ⊙ fitted[i]` under
/// `metric`, over all takes; 0 where the fits do not move.
pub(crate) fn gain(takes: &[&[f32]], fitted: &[Vec<f32>], sides: &[f32], m: &MotionMetric) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for (x, f) in takes.iter().zip(fitted) {
        let g = sided(f, sides);
        let gg = m.apply(&g);
        let r: Vec<f32> = x.iter().zip(f).map(|(a, b)| a - b).collect();
        num += super::dot(&r, &gg);
        den += super::dot(&g, &gg);
    }
    if den > 0.0 { num / den } else { 0.0 }
}

/// The cells' Gram matrices under `G` with the columns weighted by `s` and by `s²`:
/// `⟨C_a, s ⊙ C_b⟩` and `⟨s ⊙ C_a, s ⊙ C_b⟩`, (PX) x (PX) each.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct SidedGrams {
    pub cross: DMatrix<f64>,
    pub sided: DMatrix<f64>,
}

impl SidedGrams {
    /// From `t`'s basis rows: `Fᵀ G_w F` (r3 x r3) for the weights `w = √s⁺`, `√s⁻`, `s⁺`,
    /// `s⁻` (a column weight `w²` is the rows scaled by `w`), then the cells' basis `weights`
    /// (PX x r3) on both sides. It holds one scaled copy of the basis while it runs.
    pub fn new(t: &Tucker, weights: &[Vec<f64>], metric: &MotionMetric, sides: &[f32]) -> Self {
        let r3 = t.basis.len() / t.dim;
        let mut scaled = vec![0.0_f32; t.basis.len()];
        let mut gram_of = |weight: fn(f32) -> f32| -> DMatrix<f64> {
            scaled.copy_from_slice(&t.basis);
            scale_vertices(&mut scaled, sides, weight);
            let rows: Vec<&[f32]> = scaled.chunks_exact(t.dim).collect();
            metric_gram(&rows, &metric.gram, Products::F64)
                .unwrap_or_else(|_| DMatrix::zeros(r3, r3))
        };
        let cross = gram_of(|s| s.max(0.0).sqrt()) - gram_of(|s| (-s).max(0.0).sqrt());
        let sided = gram_of(|s| s.max(0.0)) + gram_of(|s| (-s).max(0.0));
        let w = DMatrix::from_fn(r3, weights.len(), |k, c| weights[c][k]);
        Self {
            cross: w.transpose() * cross * &w,
            sided: w.transpose() * sided * &w,
        }
    }
}

impl CellSpace {
    /// The asymmetry share `β` that transfers best on the training persons themselves
    /// ([`CellSpace::share_by_persons`]): each in turn is fitted with convex weights over the
    /// others from their cells of `types`, their gain `b` fitted on those cells' residuals, and
    /// their other types predicted as `(1 + β b s) ⊙` the convex prediction.
    #[must_use]
    pub(crate) fn side_share_by_persons(&self, types: &[usize], grams: &SidedGrams) -> f64 {
        self.share_by_persons(
            types,
            // The fold's person's gain, from their seen cells' residuals.
            |fold| {
                let (mut num, mut den) = (0.0, 0.0);
                for &j in types {
                    let f = fold.mix(self, j);
                    let r = self.minus(fold.held, &fold.others, j, &fold.alpha);
                    num += bilinear(&grams.cross, &r, &f);
                    den += bilinear(&grams.sided, &f, &f);
                }
                if den > 0.0 { num / den } else { 0.0 }
            },
            |fold, &gain, k, e| {
                let f = fold.mix(self, k);
                (
                    gain * bilinear(&grams.cross, e, &f),
                    gain * gain * bilinear(&grams.sided, &f, &f),
                )
            },
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Rank;
    use crate::decompose::hosvd_in;
    use crate::estimate::{Metric, StyleEstimate, TuckerCells};
    use crate::kernel::{Kernel, KernelSpace};

    #[test]
    fn a_face_s_sides_run_from_minus_one_to_one_about_its_centroid() {
        // x from -2 to 8: centroid 3, width 10, so ±1 from 1 unit off the midline.
        let xs = [-2.0, 2.5, 3.0, 3.5, 8.0];
        let neutral: Vec<f32> = xs.iter().flat_map(|&x| [x, 1.0, 0.0]).collect();
        assert_eq!(of_face(&neutral), vec![-1.0, -0.5, 0.0, 0.5, 1.0]);
        assert_eq!(of_face(&[1.0, 0.0, 0.0, 1.0, 5.0, 0.0]), vec![0.0, 0.0]);
    }

    #[test]
    fn an_asymmetry_no_training_person_has_is_carried_to_the_unseen_type_s_own_motion() {
        let kernel = KernelSpace::new(Kernel::Gaussian, 24, 1.0);
        let metric = MotionMetric::of(&kernel, Metric::Motion);
        let k = kernel.len();
        // 12 vertices from x = -5 to 6; two types that move different vertices (type 1 the
        // outer ones), each along a course of its own.
        let vertices = 12;
        let neutral: Vec<f32> = (0..vertices)
            .flat_map(|v| [v as f32 - 5.0, 0.0, 0.0])
            .collect();
        let sides = of_face(&neutral);
        let course = |j: usize| -> Vec<f64> {
            (0..k)
                .map(|c| f64::from(u8::from((3 + 2 * j..=11 + j).contains(&c))))
                .collect()
        };
        let pattern = |j: usize| -> Vec<f64> {
            (0..vertices)
                .flat_map(|v| {
                    let outer = !(3..9).contains(&v);
                    let m = if outer == (j == 1) { 1.0 } else { 0.2 };
                    [m, 0.5 * m, 0.0]
                })
                .collect()
        };
        let sides = &sides;
        let cell = |asymmetry: f64, j: usize| -> Vec<f32> {
            let p = pattern(j);
            let mut out = Vec::with_capacity(k * p.len());
            for a in course(j) {
                for (c, &m) in p.iter().enumerate() {
                    out.push((a * m * (1.0 + asymmetry * f64::from(sides[c / 3]))) as f32);
                }
            }
            out
        };
        // Training persons between -0.1 and 0.15; the new person 0.5.
        let persons = [-0.1, 0.0, 0.05, 0.1, 0.15];
        let cells: Vec<Vec<f32>> = persons
            .iter()
            .flat_map(|&a| [cell(a, 0), cell(a, 1)])
            .collect();
        let refs: Vec<&[f32]> = cells.iter().map(Vec::as_slice).collect();
        let tucker =
            hosvd_in(&refs, persons.len(), 2, [Rank::Full; 3], Some(&metric.gram)).unwrap();
        let cells_of = TuckerCells::new(&tucker, metric.clone()).measured_from_neutral(&neutral);
        let (take, truth) = (cell(0.5, 0), cell(0.5, 1));
        let mut fit = cells_of.estimate_style(&[&take], &[0], StyleEstimate::Habit);
        let distance = |f: &crate::estimate::StyleFit| {
            let x = f.predict(&tucker, &[&take], &[0], 1);
            let diff: Vec<f32> = x.iter().zip(&truth).map(|(a, b)| a - b).collect();
            metric.inner(&diff, &diff).sqrt()
        };
        let gain = fit.asymmetry.as_ref().expect("an asymmetry").gain;
        assert!(gain > 0.2, "gain {gain}");
        let with = distance(&fit);
        fit.asymmetry = None;
        let without = distance(&fit);
        assert!(
            with < 0.4 * without,
            "{with} with the asymmetry, {without} without"
        );
    }
}
