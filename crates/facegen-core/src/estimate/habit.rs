//! A new person's habit: the part of their takes that the training styles do not explain,
//! reduced to what moves with the expression, carried over to the types they did not perform.
//!
//! A person's own habit (an extra channel that moves with every expression, a brow that always
//! rises) has the expression's time course and one spatial pattern: the residual of a take of
//! type `j` against its convex fit is `r(u) ≈ n_j(u) h`, with `n_j` the type's time course.
//! Tracking noise spreads over every time course, and a blink or a glitch is a pulse at one
//! time, so [`pattern`] fits `h` by least squares over the cycle's samples and leaves out the
//! samples the fit misses by far. The prediction of an unseen type `k` is the convex one plus
//! `γ n_k(u) h`: the same pattern along that type's own time course.
//!
//! Beside `h`, [`pattern`] fits a constant `c`: least squares for `h`, least absolute values for
//! `c`, so that a pulse moves neither. A take's neutral face is its first frame (the mean of the
//! first frames of takes observed together), and that frame's tracking noise is in all of the
//! take's motion, at every phase. Left in, part of it went into `h` and so into every unseen
//! type. [`mean_fit`] measures it, so that the style is estimated again without it, and
//! `add-person` moves it into the person's neutral face.
//!
//! `n_j` is the leading time course of the training persons' mean cell of type `j` (its first
//! left singular vector, K), scaled so that its value of largest magnitude over the cycle is 1:
//! a habit moves as far at every type's apex. At equal phase the persons' time courses of one
//! type differ little, which is what makes it one course per type.
//!
//! `γ` is chosen by leave-one-person-out on the model's cells, as [`super::style`] chooses the
//! ridge: each training person in turn plays the new person, from their cells of the seen types,
//! against the others. In that loop a cell's habit is the G-weighted least squares
//! `S_c = C_cᵀ G n_j / (n_jᵀ G n_j)` (the cells hold no blinks to leave out), and every error
//! is a quadratic in `γ` of Gram entries and inner products of those patterns.

use nalgebra::{DMatrix, DVector};

use crate::decompose::Tucker;

use super::{CellSpace, MotionMetric, predict_cell};

/// Samples of the cycle a pattern is fitted over.
pub(crate) const SAMPLES: usize = 128;

/// A sample is left out of the pattern's fit where its squared residual exceeds this many times
/// the median sample's: a pulse (a blink lasts 0.2 s, a few of the 128 samples), not a habit.
const PULSE: f64 = 4.0;

/// Rounds of fitting and leaving out.
const ROUNDS: usize = 3;

/// The habit a fit carries: its pattern and each type's time course.
#[derive(Clone, Debug, PartialEq)]
pub struct Habit {
    /// `γ h`, one value per coefficient column (D).
    pub pattern: Vec<f32>,
    /// `n_j` of every type (K each).
    pub courses: Vec<Vec<f64>>,
}

impl Habit {
    /// The habit `gamma h` along the types' `courses`.
    pub(crate) fn new(h: &[f64], gamma: f64, courses: &[DVector<f64>]) -> Self {
        Self {
            pattern: h.iter().map(|&v| (v * gamma) as f32).collect(),
            courses: courses
                .iter()
                .map(|c| c.iter().copied().collect())
                .collect(),
        }
    }

    /// Adds `n_k ⊗ γh` to the coefficients `out` (K x D) of type `k`.
    pub fn add_to(&self, k: usize, out: &mut [f32]) {
        let d = self.pattern.len();
        for (row, &n) in out.chunks_exact_mut(d).zip(&self.courses[k]) {
            for (o, &h) in row.iter_mut().zip(&self.pattern) {
                *o += n as f32 * h;
            }
        }
    }
}

/// `n_j` of every type of `t`, each scaled to 1 at its extreme over `metric`'s cycle samples.
pub(crate) fn courses(t: &Tucker, metric: &MotionMetric) -> Vec<DVector<f64>> {
    let persons = t.persons();
    let mean = vec![1.0 / persons as f64; persons];
    (0..t.expressions())
        .map(|j| course(&predict_cell(t, &mean, j), metric))
        .collect()
}

/// The leading time course of coefficients `x` (K x D): the top eigenvector of `X Xᵀ`, scaled
/// to 1 at its extreme over the cycle.
fn course(x: &[f32], metric: &MotionMetric) -> DVector<f64> {
    let k = metric.gram.nrows();
    let d = x.len() / k;
    let row = |a: usize| &x[a * d..(a + 1) * d];
    let m = DMatrix::from_fn(k, k, |a, b| super::dot(row(a), row(b)));
    let eig = m.symmetric_eigen();
    let top = eig.eigenvectors.column(eig.eigenvalues.imax()).into_owned();
    let values = &metric.psi * &top;
    let extreme = values
        .iter()
        .copied()
        .fold(0.0_f64, |e, v| if v.abs() > e.abs() { v } else { e });
    if extreme == 0.0 { top } else { top / extreme }
}

/// `h` and `c` (D each) with `r(u) ≈ n(u) h + c` over the cycle's samples, for residual
/// coefficients `r` (K x D): `h` by least squares for the `c` that leaves the smallest summed
/// absolute residual, then again without the samples the fit misses by more than [`PULSE`]
/// times the median sample, [`ROUNDS`] times. `c`, the same at every phase, is what the take's
/// neutral face got wrong; `h` moves with the expression.
fn pattern(r: &[f32], n: &DVector<f64>, metric: &MotionMetric) -> (Vec<f64>, Vec<f64>) {
    let k = n.len();
    let d = r.len() / k;
    let rows = DMatrix::from_fn(k, d, |a, c| f64::from(r[a * d + c]));
    let samples = &metric.psi * rows; // S x D
    let ns = &metric.psi * n;
    let mut keep = vec![true; ns.len()];
    let mut h = DVector::zeros(d);
    let mut c = DVector::zeros(d);
    let mut ratios = Vec::with_capacity(ns.len());
    for _ in 0..ROUNDS {
        let weights = DVector::from_fn(ns.len(), |i, _| if keep[i] { ns[i] } else { 0.0 });
        let norm2 = weights.dot(&ns);
        if norm2 <= 0.0 {
            return (vec![0.0; d], vec![0.0; d]);
        }
        // h(c) = h₀ - β c is the least squares `h` for a given `c`; the sample residuals are
        // then e_i - c a_i, with e_i the residual of h₀ and a_i = 1 - β n_i, and `c` minimizes
        // their summed magnitudes: the median of e_i / a_i weighted by |a_i|, which a pulse
        // (a few samples) does not move.
        let h0 = samples.tr_mul(&weights) / norm2;
        let beta = weights.sum() / norm2;
        let kept: Vec<(usize, f64)> = (0..ns.len())
            .filter(|&i| keep[i])
            .map(|i| (i, 1.0 - beta * ns[i]))
            .filter(|&(_, a)| a.abs() > 1e-9)
            .collect();
        for col in 0..d {
            ratios.clear();
            ratios.extend(
                kept.iter()
                    .map(|&(i, a)| ((samples[(i, col)] - ns[i] * h0[col]) / a, a.abs())),
            );
            c[col] = weighted_median(&mut ratios);
        }
        h = &h0 - &c * beta;
        let misses: Vec<f64> = (0..ns.len())
            .map(|i| (samples.row(i).transpose() - &h * ns[i] - &c).norm_squared())
            .collect();
        let mut sorted = misses.clone();
        sorted.sort_by(f64::total_cmp);
        let median = sorted[sorted.len() / 2];
        for (kept, &m) in keep.iter_mut().zip(&misses) {
            *kept = m <= PULSE * median;
        }
    }
    (h.iter().copied().collect(), c.iter().copied().collect())
}

/// The value at half the total weight of `(value, weight)` pairs (sorted in place); 0 if none.
fn weighted_median(pairs: &mut [(f64, f64)]) -> f64 {
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let half = 0.5 * pairs.iter().map(|p| p.1).sum::<f64>();
    let mut acc = 0.0;
    for &(v, w) in pairs.iter() {
        acc += w;
        if acc >= half {
            return v;
        }
    }
    0.0
}

/// The coefficients (K) of the constant 1 over the cycle: least squares over the samples.
fn constant(metric: &MotionMetric) -> DVector<f64> {
    let ones = DVector::from_element(metric.psi.nrows(), 1.0);
    metric
        .psi
        .clone()
        .svd(true, true)
        .solve(&ones, 1e-10)
        .unwrap_or_else(|_| DVector::zeros(metric.psi.ncols()))
}

/// The mean over takes `own[i]` (types `types[i]`) of their residuals' fits ([`pattern`])
/// against style weights `weights` in `t`, along the types' `courses`: `(h, c)`, the habit's
/// pattern and what the takes' neutral face got wrong.
pub(crate) fn mean_fit(
    t: &Tucker,
    metric: &MotionMetric,
    courses: &[DVector<f64>],
    own: &[&[f32]],
    types: &[usize],
    weights: &[f64],
) -> (Vec<f64>, Vec<f64>) {
    let d = t.dim / metric.gram.nrows();
    let (mut h, mut c) = (vec![0.0_f64; d], vec![0.0_f64; d]);
    let n = own.len().max(1) as f64;
    for (x, &j) in own.iter().zip(types) {
        let fitted = predict_cell(t, weights, j);
        let r: Vec<f32> = x.iter().zip(&fitted).map(|(&a, &f)| a - f).collect();
        let (hj, cj) = pattern(&r, &courses[j], metric);
        for (sum, v) in h.iter_mut().zip(hj).chain(c.iter_mut().zip(cj)) {
            *sum += v / n;
        }
    }
    (h, c)
}

/// Coefficients `takes[i]` (K x D each) less the constant `c` (D) at every phase.
pub(crate) fn without_constant(
    takes: &[&[f32]],
    c: &[f32],
    metric: &MotionMetric,
) -> Vec<Vec<f32>> {
    let kappa = constant(metric);
    let d = c.len();
    takes
        .iter()
        .map(|x| {
            x.iter()
                .enumerate()
                .map(|(i, &v)| v - kappa[i / d] as f32 * c[i % d])
                .collect()
        })
        .collect()
}

/// What [`CellSpace::habit_share_by_persons`] needs of the cells' patterns
/// `S_c = C_cᵀ G n_j / (n_jᵀ G n_j)`: their inner products, between the cells of the seen types
/// and every cell, and `z_j = n_jᵀ G n_j` per type.
pub(crate) struct CellPatterns {
    /// The cells of the seen types, in the order of `inner`'s rows.
    pub seen: Vec<usize>,
    /// `S_a · S_b` for `a` in `seen`, `b` every cell.
    pub inner: DMatrix<f64>,
    /// `z_j` per type.
    pub norm2: Vec<f64>,
}

impl CellPatterns {
    /// The patterns of `t`'s cells along the types' `courses`, under `metric`, for the seen
    /// `types`. Each type's basis patterns `F_rᵀ G n_j` are formed once (r3 x D), and a cell's
    /// pattern is its basis weights times them.
    pub fn new(
        t: &Tucker,
        metric: &MotionMetric,
        courses: &[DVector<f64>],
        types: &[usize],
    ) -> Self {
        let (persons, x) = (t.persons(), t.expressions());
        let k = metric.gram.nrows();
        let d = t.dim / k;
        let norm2: Vec<f64> = courses.iter().map(|n| n.dot(&(&metric.gram * n))).collect();
        let patterns_of = |j: usize| -> Vec<Vec<f64>> {
            let g = &metric.gram * &courses[j] / norm2[j].max(f64::MIN_POSITIVE);
            let basis: Vec<Vec<f64>> = t
                .basis
                .chunks_exact(t.dim)
                .map(|row| {
                    let mut p = vec![0.0; d];
                    for (terms, &gk) in row.chunks_exact(d).zip(g.iter()) {
                        for (o, &v) in p.iter_mut().zip(terms) {
                            *o += gk * f64::from(v);
                        }
                    }
                    p
                })
                .collect();
            (0..persons)
                .map(|p| {
                    let w = t.basis_weights(t.style_of(p), t.expression_of(j));
                    let mut s = vec![0.0; d];
                    for (b, &wr) in basis.iter().zip(&w) {
                        for (o, &v) in s.iter_mut().zip(b) {
                            *o += wr * v;
                        }
                    }
                    s
                })
                .collect()
        };
        let seen_patterns: Vec<(usize, Vec<f64>)> = types
            .iter()
            .flat_map(|&j| {
                patterns_of(j)
                    .into_iter()
                    .enumerate()
                    .map(move |(p, s)| (p * x + j, s))
            })
            .collect();
        let mut inner = DMatrix::zeros(seen_patterns.len(), persons * x);
        for j in 0..x {
            // A seen type's patterns are made above already (the first of a repeated type's).
            let unseen;
            let of_j: Vec<&Vec<f64>> = if types.contains(&j) {
                (0..persons)
                    .map(|p| {
                        let c = p * x + j;
                        &seen_patterns.iter().find(|(a, _)| *a == c).expect("seen").1
                    })
                    .collect()
            } else {
                unseen = patterns_of(j);
                unseen.iter().collect()
            };
            for (p, s) in of_j.into_iter().enumerate() {
                for (a, (_, sa)) in seen_patterns.iter().enumerate() {
                    inner[(a, p * x + j)] = sa.iter().zip(s).map(|(u, v)| u * v).sum();
                }
            }
        }
        Self {
            seen: seen_patterns.into_iter().map(|(c, _)| c).collect(),
            inner,
            norm2,
        }
    }

    /// `Σ u_a v_b S_a · S_b` for `u` over seen cells and `v` over any cells.
    fn dot(&self, u: &[(usize, f64)], v: &[(usize, f64)]) -> f64 {
        u.iter()
            .map(|&(a, wa)| {
                let row = self
                    .seen
                    .iter()
                    .position(|&c| c == a)
                    .expect("a cell of a seen type");
                wa * v
                    .iter()
                    .map(|&(b, wb)| wb * self.inner[(row, b)])
                    .sum::<f64>()
            })
            .sum()
    }
}

impl CellSpace {
    /// The habit share `γ` that transfers best on the training persons themselves
    /// ([`CellSpace::share_by_persons`]): each in turn is fitted with convex weights over the
    /// others from their cells of `types`, and their other types are predicted with the habit
    /// of those cells' residuals.
    #[must_use]
    pub(crate) fn habit_share_by_persons(&self, types: &[usize], patterns: &CellPatterns) -> f64 {
        self.share_by_persons(
            types,
            // The habit: the pattern of the mean over the seen types of their residuals.
            |fold| {
                let habit = self.mean_residual(fold.held, &fold.others, types, &fold.alpha);
                let hh = patterns.dot(&habit, &habit);
                (habit, hh)
            },
            |_, (habit, hh), k, e| {
                let z = patterns.norm2[k];
                (z * patterns.dot(habit, e), z * hh)
            },
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimate::Metric;
    use crate::kernel::{Kernel, KernelSpace};

    /// `n ⊗ h` as K x D coefficients.
    fn outer(n: &[f64], h: &[f64]) -> Vec<f32> {
        n.iter()
            .flat_map(|&a| h.iter().map(move |&b| (a * b) as f32))
            .collect()
    }

    /// The motion metric of 24 Gaussian centres, and a broad course on it (centres 4-12).
    fn metric_and_course() -> (MotionMetric, Vec<f64>) {
        let kernel = KernelSpace::new(Kernel::Gaussian, 24, 1.0);
        let n = (0..kernel.len())
            .map(|c| if (4..=12).contains(&c) { 1.0 } else { 0.0 })
            .collect();
        (MotionMetric::of(&kernel, Metric::Motion), n)
    }

    #[test]
    fn a_habit_along_the_time_course_is_recovered_and_a_pulse_is_left_out() {
        let (metric, n) = metric_and_course();
        let k = n.len();
        // A pulse at one centre far from the course (18).
        let pulse: Vec<f64> = (0..k).map(|c| if c == 18 { 1.0 } else { 0.0 }).collect();
        let habit: Vec<f64> = (0..30)
            .map(|i| (f64::from(i * 7 % 11) - 5.0) * 0.01)
            .collect();
        let blink: Vec<f64> = (0..30).map(|i| if i < 4 { 0.5 } else { 0.0 }).collect();
        let mut r = outer(&n, &habit);
        for (o, b) in r.iter_mut().zip(outer(&pulse, &blink)) {
            *o += b;
        }
        let n = DVector::from_vec(n);
        let (h, _) = pattern(&r, &n, &metric);
        // The same fit with every sample kept, for comparison.
        let rows = DMatrix::from_fn(k, 30, |a, c| f64::from(r[a * 30 + c]));
        let ns = &metric.psi * &n;
        let plain = (&metric.psi * rows).tr_mul(&ns) / ns.norm_squared();
        let error = |v: &[f64]| {
            v.iter()
                .zip(&habit)
                .map(|(a, b)| (a - b).powi(2))
                .sum::<f64>()
                .sqrt()
        };
        let norm = error(&[0.0; 30]);
        let plain: Vec<f64> = plain.iter().copied().collect();
        assert!(
            error(&h) < 0.02 * norm,
            "robust fit off by {} of {norm}",
            error(&h)
        );
        assert!(
            error(&plain) > 5.0 * error(&h),
            "the pulse did not bend the plain fit: {}",
            error(&plain)
        );
        // Without a pulse the fit is the habit itself.
        let (clean, _) = pattern(&outer(n.as_slice(), &habit), &n, &metric);
        assert!(error(&clean) < 1e-4 * norm);
    }

    #[test]
    fn a_course_is_one_at_its_extreme_whatever_the_sign_and_scale() {
        let (metric, n) = metric_and_course();
        let h: Vec<f64> = (0..30).map(|i| (f64::from(i) - 14.5) * 0.1).collect();
        for scale in [2.5, -0.3] {
            let x = outer(&n, &h.iter().map(|v| v * scale).collect::<Vec<_>>());
            let c = course(&x, &metric);
            let values = &metric.psi * &c;
            let extreme = values
                .iter()
                .copied()
                .fold(0.0_f64, |e, v| if v.abs() > e.abs() { v } else { e });
            assert!((extreme - 1.0).abs() < 1e-9, "extreme {extreme}");
            // The course is n's, up to scale.
            let n = DVector::from_vec(n.clone());
            let cosine = c.dot(&n).abs() / (c.norm() * n.norm());
            assert!(cosine > 0.999, "cosine {cosine}");
        }
    }

    #[test]
    fn a_habit_no_training_person_has_is_carried_to_the_unseen_type_and_the_neutral_offset_is_not()
    {
        use crate::config::Rank;
        use crate::decompose::hosvd_in;
        use crate::estimate::{StyleEstimate, TuckerCells};
        let kernel = KernelSpace::new(Kernel::Gaussian, 24, 1.0);
        let metric = MotionMetric::of(&kernel, Metric::Motion);
        let k = kernel.len();
        let d = 42;
        // Two types with their own courses and patterns; each training person a scale of them
        // and a habit of their own (an index of the pool), the new person one nobody has.
        let course = |j: usize| -> Vec<f64> {
            (0..k)
                .map(|c| {
                    if (3 + 2 * j..=11 + j).contains(&c) {
                        1.0
                    } else {
                        0.0
                    }
                })
                .collect()
        };
        let spread = |seed: usize| -> Vec<f64> {
            (0..d)
                .map(|i| (((i + 3) * (seed + 5) * 7919 % 101) as f64 / 101.0 - 0.5) * 0.2)
                .collect()
        };
        let cell = |amplitude: f64, habit: &[f64], j: usize| -> Vec<f32> {
            let h: Vec<f64> = spread(j)
                .iter()
                .zip(habit)
                .map(|(p, h)| amplitude * p + h)
                .collect();
            outer(&course(j), &h)
        };
        let persons = 6;
        let habits: Vec<Vec<f64>> = (0..persons)
            .map(|p| spread(10 + p).iter().map(|v| 0.3 * v).collect())
            .collect();
        let cells: Vec<Vec<f32>> = (0..persons * 2)
            .map(|c| cell(0.8 + 0.1 * (c / 2) as f64, &habits[c / 2], c % 2))
            .collect();
        let refs: Vec<&[f32]> = cells.iter().map(Vec::as_slice).collect();
        let tucker = hosvd_in(&refs, persons, 2, [Rank::Full; 3], Some(&metric.gram)).unwrap();
        // A neutral face with every vertex on the midline: no asymmetry to carry.
        let cells_of = TuckerCells::new(&tucker, metric.clone()).measured_from_neutral(&[0.0; 42]);
        let own: Vec<f64> = spread(40).iter().map(|v| 0.6 * v).collect();
        let take = cell(1.0, &own, 0);
        let truth = cell(1.0, &own, 1);
        let distance = |x: &[f32]| -> f64 {
            let diff: Vec<f32> = x.iter().zip(&truth).map(|(a, b)| a - b).collect();
            metric.inner(&diff, &diff).sqrt()
        };
        let fit = |method| cells_of.estimate_style(&[&take], &[0], method);
        let (convex, habit) = (fit(StyleEstimate::Convex), fit(StyleEstimate::Habit));
        assert!(habit.offset > 0.0, "no habit share chosen");
        // The take has no offset to take out, so its convex weights are the convex estimate's.
        for (a, b) in habit.weights.iter().zip(&convex.weights) {
            assert!((a - b).abs() < 1e-9, "habit weights {a} against convex {b}");
        }
        let error =
            |f: &crate::estimate::StyleFit| distance(&f.predict(&tucker, &[&take], &[0], 1));
        assert!(
            error(&habit) < 0.8 * error(&convex),
            "habit {} against convex {}",
            error(&habit),
            error(&convex)
        );

        // The same take off by a constant (the noise of the neutral face it was measured from):
        // the constant is taken out, not carried to the other type as habit.
        let kappa = constant(&metric);
        let shift: Vec<f64> = spread(77).iter().map(|v| 0.6 * v).collect();
        let constant_part = outer(kappa.as_slice(), &shift);
        let shifted: Vec<f32> = take
            .iter()
            .zip(&constant_part)
            .map(|(a, b)| a + b)
            .collect();
        let moved = cells_of.estimate_style(&[&shifted], &[0], StyleEstimate::Habit);
        let moved_error = distance(&moved.predict(&tucker, &[&shifted], &[0], 1));
        let size = metric.inner(&constant_part, &constant_part).sqrt();
        assert!(
            moved_error < error(&habit) + 0.02 * size,
            "with the offset {moved_error}, without {}, offset {size}",
            error(&habit)
        );
    }
}
