//! Analysis (Eq. 17): style and expression of a new performance, and a new person's style.
//!
//! A new sequence goes through the training stages ([`observe`]): its neutral face (the robust
//! mean of its first and last frames) is aligned onto the model's mean neutral face, every frame
//! is aligned onto that neutral (head motion removed), the motion relative to it is embedded on
//! the circle (Eq. 3) and mapped by the model's GRBF (Eq. 6), giving its coefficient matrix
//! `B_new` (K x 3V, canonical frame, data units).
//!
//! Eq. 17 asks for the style and expression vectors whose coefficients are nearest:
//! `min_{α, β} ‖ B_{new} - B(s(α), e(β)) ‖` with convex weights
//! `s = Σ_p α_p s_p`, `e = Σ_j β_j e_j` (Eq. 15-16). The distance is measured in
//! motion space, not between raw coefficients (which weigh kernel terms, not motion): with
//! `G = ∫₀¹ ψ(u) ψ(u)ᵀ du` (the kernel's cycle Gram, K x K),
//! `‖X‖_G² = tr(Xᵀ G X) = ∫₀¹ |Xᵀ ψ(u)|² du` is the squared motion of `X`
//! summed over the 3V coordinates and averaged over one cycle. Residuals are reported as
//! `√{‖·‖_G² / V}`: the RMS per-vertex motion distance over the cycle, in the data's
//! units.
//!
//! Because `B(s, e)` is bilinear in `s` and `e`, `B(s(α), e(β)) =
//! Σ_{p,j} α_p β_j C_{pj}` with `C_{pj}` the model's reconstructed training cells, so
//! the whole problem lives in the (persons x expressions)² Gram matrix of the cells under `G`
//! and the observation's inner products with them. For one
//! expression type `j` the residual is a convex quadratic in `α` on the probability simplex,
//! solved by accelerated projected gradient; the type with the
//! smallest residual is the classification. The joint `(α, β)` alternates the two convex
//! problems, starting from the best type.
//!
//! [`add_person()`] stores the estimate as a new named style: a style row `Sᵀ α` in the motion
//! decomposition, a head-motion style row estimated the same way from the head tracks (Eq. 10-11),
//! the person's neutral face in a re-decomposed geometry model (Eq. 12-13), and per-cell timing
//! curves and frame counts.

mod add_person;
mod habit;
mod sides;
mod simplex;
mod style;

pub use add_person::{AddedPerson, add_person};
pub use habit::Habit;
pub use sides::Asymmetry;
pub(crate) use simplex::simplex_least_squares;
pub use style::{StyleEstimate, StyleFit};

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use nalgebra::{DMatrix, Vector3};

use crate::align::{
    Buffers, POSE_VERTICES, Rigid, Track, despike, onto_canonical, person_neutral, stride_for,
    track,
};
use crate::config::TrainConfig;
use crate::dataset::{MIN_FRAMES, Sequence};
use crate::decompose::{Tucker, metric_gram};
use crate::embed::{TimingCurve, phases};
use crate::geometry::neutral_into;
use crate::head::head_coefficients;
use crate::kernel::KernelSpace;
use crate::map::cell_metric;
use crate::mesh::{Neighbours, vertex_errors};
use crate::model::Model;
use crate::par::prelude::*;
use crate::{Error, Result};

/// Columns per parallel block of [`MotionMetric::apply`].
const METRIC_BLOCK: usize = 2048;

/// One sequence after the training stages, in the model's canonical frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Observation {
    /// Where the frames came from (for messages).
    pub source: PathBuf,
    /// Number of frames T.
    pub frames: usize,
    /// Phase `u_t` of each frame (Eq. 3), non-decreasing from 0 to 1.
    pub phases: Vec<f64>,
    /// Facial motion relative to the person's neutral face, head motion removed: T x 3V.
    pub motion: Vec<f32>,
    /// GRBF coefficients of the motion, K x 3V term-major (Eq. 6).
    pub coefficients: Vec<f32>,
    /// GRBF coefficients of the head-pose track over normalized time, K x 7.
    pub head: Vec<f32>,
}

impl Observation {
    /// Motion of frame `t` (3V).
    #[must_use]
    pub fn motion_frame(&self, t: usize) -> &[f32] {
        let n = self.motion.len() / self.frames;
        &self.motion[t * n..(t + 1) * n]
    }

    /// The phase curve as the model stores it.
    #[must_use]
    pub fn timing(&self) -> TimingCurve {
        TimingCurve::new(&self.phases)
    }
}

/// One person's sequences after the training stages.
#[derive(Clone, Debug, PartialEq)]
pub struct PersonObservation {
    /// The person's neutral face in the model's canonical frame (3V).
    pub neutral: Vec<f32>,
    /// In the order given.
    pub sequences: Vec<Observation>,
}

/// The model's mean neutral face (all persons' geometry weights equal), canonical frame.
#[must_use]
pub fn mean_neutral(model: &Model) -> Vec<f32> {
    let p = model.persons().len();
    let weights = vec![1.0 / p as f32; p];
    let mut out = vec![0.0; 3 * model.vertex_count()];
    neutral_into(&model.geometry, &model.geometry_vector(&weights), &mut out);
    out
}

/// Checks that `sequence` can be analyzed with `model`: the same vertex count, enough frames.
pub(crate) fn check_sequence(model: &Model, sequence: &Sequence) -> Result<()> {
    check_frames(
        model,
        &sequence.source,
        sequence.frames.vertex_count,
        sequence.frames.count,
    )
}

fn check_frames(model: &Model, source: &Path, vertices: usize, frames: usize) -> Result<()> {
    if vertices != model.vertex_count() {
        return Err(Error::format(
            source,
            format!(
                "the sequence has {vertices} vertices, the model has {}; a sequence must be tracked on the \
                 model's mesh (vertex correspondence is by file order)",
                model.vertex_count()
            ),
        ));
    }
    if frames < MIN_FRAMES {
        return Err(Error::format(
            source,
            format!("{frames} frames, at least {MIN_FRAMES} are needed"),
        ));
    }
    Ok(())
}

/// Runs one person's sequences through the training stages (alignment onto the model's mean
/// neutral face, embedding, GRBF mapping with the model's kernel and parameters).
pub fn observe(model: &Model, sequences: &[&Sequence]) -> Result<PersonObservation> {
    if sequences.is_empty() {
        return Err(Error::Dataset("no sequences to analyze".into()));
    }
    for s in sequences {
        check_sequence(model, s)?;
    }
    let config = &model.config;
    let stride = stride_for(model.vertex_count(), POSE_VERTICES);
    let ends: Vec<&[f32]> = sequences.iter().map(|s| s.frames.frame(0)).collect();
    let (neutral, poses) = person_neutral(&ends, stride, config.align_iterations);
    let (neutral, firsts) = onto_canonical(
        &neutral,
        &poses,
        &mean_neutral(model),
        stride,
        config.align_iterations,
    );
    let pivot = Vector3::from(model.pivot);
    let neighbours = model.topology.neighbours();
    let observed = sequences
        .par_iter()
        .zip(firsts.par_iter())
        .map(|(s, first)| {
            observe_sequence(
                s,
                (&neutral, first),
                &model.kernel,
                &neighbours,
                config,
                Some(pivot),
                stride,
            )
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(PersonObservation {
        neutral,
        sequences: observed,
    })
}

/// One sequence through the training stages: tracked onto `neutral` (canonical frame) from the
/// warm start `first` (`canonical_from_world` of its first frame), cleared of glitches
/// ([`despike`], over the mesh's `neighbours`), embedded and mapped with `kernel` and `config`;
/// its head track mapped about `pivot` (empty without one).
pub(crate) fn observe_sequence(
    s: &Sequence,
    (neutral, first): (&[f32], &Rigid),
    kernel: &KernelSpace,
    neighbours: &Neighbours,
    config: &TrainConfig,
    pivot: Option<Vector3<f64>>,
    stride: usize,
) -> Result<Observation> {
    let mut buffers = Buffers::default();
    let Track {
        mut motion,
        world_from_canonical,
    } = track(
        s,
        neutral,
        first,
        (stride, config.align_iterations),
        &mut buffers,
    );
    despike(&mut motion, s.frames.count, neighbours, &mut buffers);
    let phases = phases(
        &motion,
        s.frames.count,
        neutral.len(),
        config.phase_components,
    );
    let coefficients = kernel
        .fit(&phases, &motion, config.smoothing)
        .map_err(|e| match e {
            Error::Numeric(m) => Error::Numeric(format!("{}: {m}", s.source.display())),
            other => other,
        })?;
    let head = match pivot {
        Some(pivot) => {
            head_coefficients(&world_from_canonical, pivot, kernel, config.head_smoothing)?
        }
        None => Vec::new(),
    };
    Ok(Observation {
        source: s.source.clone(),
        frames: s.frames.count,
        // The phases as the model stores them (f32), as training keeps them.
        phases: TimingCurve::new(&phases)
            .samples
            .iter()
            .map(|&u| f64::from(u))
            .collect(),
        motion,
        coefficients,
        head,
    })
}

/// Mean over frames of the mean per-vertex distance (data units) between `observation`'s motion
/// at frame `t` and `predict(u_t, out)`, the motion predicted at the frame's phase `u_t`.
#[must_use]
pub(crate) fn error_at_phases(
    observation: &Observation,
    mut predict: impl FnMut(f64, &mut [f32]),
) -> f64 {
    let n = observation.motion.len() / observation.frames;
    let mut buf = vec![0.0_f32; n];
    let mut sum = 0.0;
    for t in 0..observation.frames {
        predict(observation.phases[t], &mut buf);
        sum += vertex_errors(&buf, observation.motion_frame(t)).0;
    }
    sum / observation.frames as f64
}

/// How closely `sequence` performs `reference` at equal phase: each frame of `reference` at its
/// phase `u_t` against `sequence`'s GRBF motion at `u_t` (both observed with `model`); mean
/// per-vertex distance, data units. Timing, head motion and neutral geometry do not enter.
#[must_use]
pub fn error_at_equal_phase(model: &Model, sequence: &Observation, reference: &Observation) -> f64 {
    error_at_phases(reference, |u, out| {
        model.motion_at_into(&sequence.coefficients, u, out);
    })
}

// ---------------------------------------------------------------------------------------------
// The motion-space metric and the cells under it

/// The inner product Eq. 17's residual is measured in.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Metric {
    /// Motion space, `tr(Xᵀ G X)`: the motion of `X` over one cycle.
    #[default]
    Motion,
    /// Raw coefficients, `tr(Xᵀ X)`: Eq. 17 taken literally, which weighs kernel terms
    /// rather than motion (kept to measure the difference).
    Coefficients,
}

/// `⟨X, Y⟩_G = tr(Xᵀ G Y)` for term-major K x D coefficient matrices.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct MotionMetric {
    /// `G`, K x K.
    pub gram: DMatrix<f64>,
    /// `ψ(u_i)ᵀ` at [`habit::SAMPLES`] phases over the cycle, both ends included (S x K).
    pub psi: DMatrix<f64>,
}

impl MotionMetric {
    #[must_use]
    pub fn of(kernel: &KernelSpace, metric: Metric) -> Self {
        let last = (habit::SAMPLES - 1) as f64;
        let rows: Vec<Vec<f32>> = (0..habit::SAMPLES)
            .map(|i| kernel.psi(i as f64 / last))
            .collect();
        let psi = DMatrix::from_fn(rows.len(), kernel.len(), |i, k| f64::from(rows[i][k]));
        let gram = match metric {
            Metric::Motion => cell_metric(kernel),
            Metric::Coefficients => DMatrix::identity(kernel.len(), kernel.len()),
        };
        Self { gram, psi }
    }

    /// `G X` (K x D).
    #[must_use]
    pub fn apply(&self, x: &[f32]) -> Vec<f32> {
        let k = self.gram.nrows();
        let d = x.len() / k;
        assert_eq!(x.len(), k * d, "coefficients do not have K rows");
        let g: Vec<f32> = (0..k * k)
            .map(|i| self.gram[(i / k, i % k)] as f32)
            .collect();
        let mut out = vec![0.0_f32; k * d];
        // Column blocks in parallel: out[r, block] = sum_l G[r, l] x[l, block].
        let blocks: Vec<(usize, Vec<f32>)> = (0..d)
            .step_by(METRIC_BLOCK)
            .collect::<Vec<_>>()
            .into_par_iter()
            .map(|start| {
                let w = METRIC_BLOCK.min(d - start);
                let mut acc = vec![0.0_f32; k * w];
                for l in 0..k {
                    let src = &x[l * d + start..l * d + start + w];
                    for r in 0..k {
                        let gl = g[r * k + l];
                        for (a, &v) in acc[r * w..(r + 1) * w].iter_mut().zip(src) {
                            *a += gl * v;
                        }
                    }
                }
                (start, acc)
            })
            .collect();
        for (start, acc) in blocks {
            let w = METRIC_BLOCK.min(d - start);
            for r in 0..k {
                out[r * d + start..r * d + start + w].copy_from_slice(&acc[r * w..(r + 1) * w]);
            }
        }
        out
    }

    /// `⟨X, Y⟩_G`.
    #[must_use]
    pub fn inner(&self, x: &[f32], y: &[f32]) -> f64 {
        dot(&self.apply(x), y)
    }
}

/// Dot product accumulated in f64.
pub(crate) fn dot(x: &[f32], y: &[f32]) -> f64 {
    x.par_chunks(8192)
        .zip(y.par_chunks(8192))
        .map(|(a, b)| {
            a.iter()
                .zip(b)
                .map(|(p, q)| f64::from(*p) * f64::from(*q))
                .sum::<f64>()
        })
        .sum()
}

/// A persons x expressions grid of cells seen through an inner product: their Gram matrix.
/// Cell `(p, j)` has index `p * expressions + j`.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct CellSpace {
    pub persons: usize,
    pub expressions: usize,
    /// `⟨C_a, C_b⟩`, (PX) x (PX).
    pub gram: DMatrix<f64>,
    /// Whether each cell was observed in training (false: filled by the decomposition).
    pub observed: Vec<bool>,
}

/// An observation seen from a [`CellSpace`]: its inner products with the cells and its own
/// squared norm, under the same inner product.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Projection {
    pub cross: Vec<f64>,
    pub norm2: f64,
}

/// The cells of a Tucker model (its training style and expression rows) under `G`, ready to
/// project coefficient matrices onto.
#[derive(Clone, Debug)]
pub(crate) struct TuckerCells<'a> {
    tucker: &'a Tucker,
    metric: MotionMetric,
    /// Basis weights `A x1 s_p x2 e_j` of each cell (PX x r3).
    weights: Vec<Vec<f64>>,
    pub space: CellSpace,
    /// Each vertex's side of the face ([`sides`]), where a take's coefficients are measured
    /// from its neutral face (facial motion, not head poses): the habit estimate then takes out
    /// the neutral's error first, and carries the person's asymmetry.
    sides: Option<Vec<f32>>,
    /// The cells' Gram matrices weighted by `sides`, made when first needed.
    sided_grams: OnceLock<sides::SidedGrams>,
}

impl<'a> TuckerCells<'a> {
    /// Cells of `tucker` whose rows `dim / K` long are coefficient matrices under `metric`.
    #[must_use]
    pub fn new(tucker: &'a Tucker, metric: MotionMetric) -> Self {
        let (persons, expressions) = (tucker.persons(), tucker.expressions());
        let r3 = tucker.ranks[2];
        let rows: Vec<&[f32]> = tucker.basis.chunks_exact(tucker.dim).collect();
        // M = F^T G F (r3 x r3): the basis rows' Gram under G, as one blocked SYRK.
        let m = metric_gram(&rows, &metric.gram, crate::decompose::Products::F64)
            .unwrap_or_else(|_| DMatrix::from_fn(r3, r3, |a, b| metric.inner(rows[a], rows[b])));
        let weights: Vec<Vec<f64>> = (0..persons * expressions)
            .map(|c| {
                tucker.basis_weights(
                    tucker.style_of(c / expressions),
                    tucker.expression_of(c % expressions),
                )
            })
            .collect();
        let w = DMatrix::from_fn(r3, weights.len(), |k, c| weights[c][k]);
        let gram = w.transpose() * m * w;
        Self {
            tucker,
            metric,
            weights,
            space: CellSpace::new(persons, expressions, gram),
            sides: None,
            sided_grams: OnceLock::new(),
        }
    }

    /// The same, for facial motion measured from the neutral face `neutral` (3V, canonical
    /// frame): [`StyleEstimate::Habit`] then corrects a take's neutral face and carries the
    /// person's left-right asymmetry.
    #[must_use]
    pub fn measured_from_neutral(self, neutral: &[f32]) -> Self {
        Self {
            sides: Some(sides::of_face(neutral)),
            ..self
        }
    }

    /// The same, with the cells a model filled marked (`observed[p * X + j]`, [`Model::observed`]):
    /// the leave-one-person-out choices score only observed cells.
    #[must_use]
    pub fn with_observed(mut self, observed: Vec<bool>) -> Self {
        self.space.observed = observed;
        self
    }

    /// Takes `takes` less `fit`'s neutral offset, as its style was estimated from them.
    #[must_use]
    pub fn less_neutral_offset(&self, takes: &[&[f32]], fit: &StyleFit) -> Vec<Vec<f32>> {
        match &fit.neutral_offset {
            Some(c) => habit::without_constant(takes, c, &self.metric),
            None => takes.iter().map(|x| x.to_vec()).collect(),
        }
    }

    /// Inner products of coefficients `x` (K x D) with every cell, and `|x|_G²`.
    #[must_use]
    pub fn project(&self, x: &[f32]) -> Projection {
        let gx = self.metric.apply(x);
        let c: Vec<f64> = self
            .tucker
            .basis
            .chunks_exact(self.tucker.dim)
            .map(|row| dot(row, &gx))
            .collect();
        let cross = self
            .weights
            .iter()
            .map(|w| w.iter().zip(&c).map(|(a, b)| a * b).sum())
            .collect();
        Projection {
            cross,
            norm2: dot(x, &gx),
        }
    }
}

impl TuckerCells<'_> {
    /// The style of coefficient matrices `coefficients[i]` of known types `types[i]`
    /// ([`CellSpace::estimate_style`]).
    #[must_use]
    pub fn estimate_style(
        &self,
        takes: &[&[f32]],
        types: &[usize],
        method: StyleEstimate,
    ) -> StyleFit {
        let estimate = |takes: &[&[f32]]| {
            let projections: Vec<Projection> = takes.iter().map(|c| self.project(c)).collect();
            let refs: Vec<&Projection> = projections.iter().collect();
            self.space.estimate_style(&refs, types, method)
        };
        let mut fit = estimate(takes);
        if method != StyleEstimate::Habit {
            return fit;
        }
        let courses = habit::courses(self.tucker, &self.metric);
        // What the takes' neutral face got wrong is taken out of them, and the style estimated
        // again from what is left ([`habit`]).
        fit.neutral_offset = self.sides.is_some().then(|| {
            let (_, c) = habit::mean_fit(
                self.tucker,
                &self.metric,
                &courses,
                takes,
                types,
                &fit.weights,
            );
            c.iter().map(|&v| v as f32).collect::<Vec<f32>>()
        });
        let corrected = self.less_neutral_offset(takes, &fit);
        let takes: Vec<&[f32]> = corrected.iter().map(Vec::as_slice).collect();
        if let Some(offset) = fit.neutral_offset.take() {
            fit = estimate(&takes);
            fit.neutral_offset = Some(offset);
        }
        // The person's asymmetry beyond the convex mix, as a gain on each type's own motion
        // (facial motion only); the habit is fitted on what it leaves.
        let symmetric: Option<Vec<Vec<f32>>> = self.sides.as_ref().map(|s| {
            let fitted: Vec<Vec<f32>> = types
                .iter()
                .map(|&j| predict_cell(self.tucker, &fit.weights, j))
                .collect();
            let grams = self.sided_grams.get_or_init(|| {
                sides::SidedGrams::new(self.tucker, &self.weights, &self.metric, s)
            });
            let share = self.space.side_share_by_persons(types, grams);
            let asymmetry = Asymmetry {
                gain: (share * sides::gain(&takes, &fitted, s, &self.metric)) as f32,
                sides: s.clone(),
            };
            let less: Vec<Vec<f32>> = takes
                .iter()
                .zip(&fitted)
                .map(|(x, f)| asymmetry.take_out(x, f))
                .collect();
            fit.asymmetry = Some(asymmetry);
            less
        });
        let takes: Vec<&[f32]> = match &symmetric {
            Some(less) => less.iter().map(Vec::as_slice).collect(),
            None => takes,
        };
        let patterns = habit::CellPatterns::new(self.tucker, &self.metric, &courses, types);
        fit.offset = self.space.habit_share_by_persons(types, &patterns);
        let (h, _) = habit::mean_fit(
            self.tucker,
            &self.metric,
            &courses,
            &takes,
            types,
            &fit.weights,
        );
        fit.habit = Some(Habit::new(&h, fit.offset, &courses));
        fit
    }
}

// ---------------------------------------------------------------------------------------------
// Eq. 17 on a cell space (convex weights by [`simplex_least_squares`])

impl CellSpace {
    /// The cells of a complete grid with Gram matrix `gram`.
    pub(crate) fn new(persons: usize, expressions: usize, gram: DMatrix<f64>) -> Self {
        Self {
            persons,
            expressions,
            gram,
            observed: vec![true; persons * expressions],
        }
    }

    pub(crate) fn cell(&self, p: usize, j: usize) -> usize {
        p * self.expressions + j
    }

    /// Squared residual `|x - Σ_{p,j} α_p β_j C_{pj}|²`.
    #[must_use]
    pub fn residual2(&self, proj: &Projection, alpha: &[f64], beta: &[f64]) -> f64 {
        let c: Vec<(usize, f64)> = (0..self.persons)
            .flat_map(|p| (0..self.expressions).map(move |j| (p, j)))
            .map(|(p, j)| (self.cell(p, j), alpha[p] * beta[j]))
            .collect();
        let mut r = proj.norm2;
        for &(a, wa) in &c {
            r -= 2.0 * wa * proj.cross[a];
            for &(b, wb) in &c {
                r += wa * wb * self.gram[(a, b)];
            }
        }
        r.max(0.0)
    }

    /// Best convex expression weights for one observation at style weights `alpha`.
    #[must_use]
    pub fn fit_expression(&self, proj: &Projection, alpha: &[f64]) -> Vec<f64> {
        let x = self.expressions;
        let mut h = DMatrix::<f64>::zeros(x, x);
        let mut b = vec![0.0; x];
        for j in 0..x {
            for (p, &ap) in alpha.iter().enumerate() {
                b[j] += ap * proj.cross[self.cell(p, j)];
                for k in 0..x {
                    for (q, &aq) in alpha.iter().enumerate() {
                        h[(j, k)] += ap * aq * self.gram[(self.cell(p, j), self.cell(q, k))];
                    }
                }
            }
        }
        simplex_least_squares(&h, &b)
    }

    /// Eq. 17 for one observation: the best style for each expression type, the type with the
    /// smallest residual, then style and expression weights jointly (alternating, from there).
    #[must_use]
    pub fn analyze(&self, proj: &Projection) -> Fit {
        let candidates: Vec<(Vec<f64>, f64)> = (0..self.expressions)
            .map(|j| self.fit_style(&[(proj, one_hot(self.expressions, j).as_slice())]))
            .collect();
        let best = (0..self.expressions)
            .min_by(|&a, &b| candidates[a].1.total_cmp(&candidates[b].1))
            .unwrap_or(0);
        let mut alpha = candidates[best].0.clone();
        let mut beta = one_hot(self.expressions, best);
        let mut r = candidates[best].1;
        for _ in 0..200 {
            let next_beta = self.fit_expression(proj, &alpha);
            let (next_alpha, next_r) = self.fit_style(&[(proj, &next_beta)]);
            if next_r > r {
                break;
            }
            let gain = r - next_r;
            (alpha, beta, r) = (next_alpha, next_beta, next_r);
            if gain <= 1e-12 * proj.norm2.max(f64::MIN_POSITIVE) {
                break;
            }
        }
        Fit {
            expression: best,
            candidates,
            style_weights: alpha,
            expression_weights: beta,
            residual2: r,
        }
    }
}

/// What [`CellSpace::analyze`] found (squared residuals, in the space's inner product).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Fit {
    /// The expression type with the smallest residual.
    pub expression: usize,
    /// Per expression type: its best style weights and squared residual.
    pub candidates: Vec<(Vec<f64>, f64)>,
    /// Joint convex weights.
    pub style_weights: Vec<f64>,
    pub expression_weights: Vec<f64>,
    pub residual2: f64,
}

pub(crate) fn one_hot(n: usize, i: usize) -> Vec<f64> {
    (0..n).map(|j| if j == i { 1.0 } else { 0.0 }).collect()
}

// ---------------------------------------------------------------------------------------------
// On a model

/// The model's side of Eq. 17: its motion and head cells under the motion-space metric.
/// Building it costs a few K x K x 3V products; reuse it for many observations.
///
/// ```
/// use facegen_core::estimate::{Estimator, observe};
/// use facegen_demo::{DemoConfig, demo_dataset};
///
/// let model = facegen_demo::trained();
/// let data = demo_dataset(&DemoConfig::default());
/// let take = data.sequence("chen", "devious_smirk").unwrap(); // or read::read_sequence
/// let estimator = Estimator::new(model)?;
/// let observed = observe(model, &[take])?; // the take through the training stages
/// let analysis = estimator.analyze(&observed.sequences[0]);
/// assert_eq!(model.expressions()[analysis.expression], "devious_smirk");
/// let most_like = analysis.style_weights.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1));
/// assert_eq!(model.persons()[most_like.unwrap().0], "chen");
/// # Ok::<(), facegen_core::Error>(())
/// ```
pub struct Estimator<'a> {
    /// The model estimated against.
    pub model: &'a Model,
    /// The motion cells `C_{pj}` (K x 3V each) and head-motion cells (K x 7) under `G`.
    pub(crate) motion: TuckerCells<'a>,
    pub(crate) head: TuckerCells<'a>,
}

/// Eq. 17 for one sequence on a model.
#[derive(Clone, Debug, PartialEq)]
pub struct Analysis {
    /// The estimated expression type (smallest residual), index into the model's expressions.
    pub expression: usize,
    /// `β`: convex weights of the joint fit, one per expression type.
    pub expression_weights: Vec<f64>,
    /// `α`: convex weights of the joint fit, one per training person.
    pub style_weights: Vec<f64>,
    /// `s = Σ_p α_p s_p` (a raw style vector of the decomposition, length r1).
    pub style_vector: Vec<f64>,
    /// `e = Σ_j β_j e_j` (a raw expression vector of the decomposition, length r2).
    pub expression_vector: Vec<f64>,
    /// RMS per-vertex motion distance over the cycle (data units) of the joint fit.
    pub residual: f64,
    /// Per expression type: the RMS residual (data units) with that type's best style.
    pub residuals: Vec<f64>,
    /// Per expression type: that best style's convex weights over the training persons.
    pub candidate_styles: Vec<Vec<f64>>,
    /// RMS per-vertex motion of the sequence itself over the cycle, for scale.
    pub motion_rms: f64,
}

impl<'a> Estimator<'a> {
    /// The estimator of `model`, with residuals measured in motion space ([`Metric::Motion`]).
    ///
    /// # Errors
    /// [`Error::Config`] for a model of one person: with one, there is no style to estimate.
    pub fn new(model: &'a Model) -> Result<Self> {
        Self::with_metric(model, Metric::Motion)
    }

    /// [`Estimator::new`] with residuals measured in `metric` (with [`Metric::Coefficients`],
    /// the reported residuals are in coefficient units, not motion).
    pub fn with_metric(model: &'a Model, metric: Metric) -> Result<Self> {
        if model.persons().len() < 2 {
            return Err(Error::Config(format!(
                "the model has one person ({}); estimating a style needs a model trained on at least two",
                model.persons().join(", ")
            )));
        }
        let metric = MotionMetric::of(&model.kernel, metric);
        Ok(Self {
            model,
            motion: TuckerCells::new(&model.motion, metric.clone())
                .measured_from_neutral(&mean_neutral(model))
                .with_observed(model.observed.clone()),
            head: TuckerCells::new(&model.head, metric).with_observed(model.observed.clone()),
        })
    }

    fn rms(&self, squared: f64) -> f64 {
        (squared.max(0.0) / self.model.vertex_count() as f64).sqrt()
    }

    /// Eq. 17 for one observed sequence.
    #[must_use]
    pub fn analyze(&self, observation: &Observation) -> Analysis {
        let proj = self.motion.project(&observation.coefficients);
        let fit = self.motion.space.analyze(&proj);
        let weights32 = |w: &[f64]| w.iter().map(|&x| x as f32).collect::<Vec<f32>>();
        Analysis {
            expression: fit.expression,
            style_vector: self.model.style_vector(&weights32(&fit.style_weights)),
            expression_vector: self
                .model
                .expression_vector(&weights32(&fit.expression_weights)),
            residual: self.rms(fit.residual2),
            residuals: fit.candidates.iter().map(|(_, r)| self.rms(*r)).collect(),
            candidate_styles: fit.candidates.into_iter().map(|(a, _)| a).collect(),
            expression_weights: fit.expression_weights,
            style_weights: fit.style_weights,
            motion_rms: self.rms(proj.norm2),
        }
    }

    /// The motion coefficients (K x 3V) for style weights `alpha` and expression type `j`:
    /// `Σ_p α_p C_{pj}`.
    #[must_use]
    pub fn predict(&self, alpha: &[f64], j: usize) -> Vec<f32> {
        predict_cell(&self.model.motion, alpha, j)
    }
}

/// The cell of style weights `alpha` and expression type `j` in `t`: `Σ_p α_p C_{pj}`, that is
/// `A x1 (Sᵀα) x2 e_j x3 F`.
#[must_use]
pub(crate) fn predict_cell(t: &Tucker, alpha: &[f64], j: usize) -> Vec<f32> {
    let mut s = vec![0.0; t.ranks[0]];
    for (p, &a) in alpha.iter().enumerate() {
        for (o, &v) in s.iter_mut().zip(t.style_of(p)) {
            *o += a * v;
        }
    }
    let mut out = vec![0.0; t.dim];
    t.cell_into(&s, t.expression_of(j), &mut out);
    out
}

#[cfg(test)]
mod tests {
    // Tests on the demo data (classification, add-person) are in tests/it/estimate.rs.
    use super::*;

    /// Random-ish vectors as cells, the Euclidean inner product.
    fn space_of(cells: &[Vec<f64>], persons: usize, expressions: usize) -> CellSpace {
        let n = cells.len();
        let gram = DMatrix::from_fn(n, n, |a, b| {
            cells[a].iter().zip(&cells[b]).map(|(x, y)| x * y).sum()
        });
        CellSpace::new(persons, expressions, gram)
    }

    fn project(cells: &[Vec<f64>], x: &[f64]) -> Projection {
        Projection {
            cross: cells
                .iter()
                .map(|c| c.iter().zip(x).map(|(a, b)| a * b).sum())
                .collect(),
            norm2: x.iter().map(|a| a * a).sum(),
        }
    }

    fn cells(persons: usize, expressions: usize, d: usize) -> Vec<Vec<f64>> {
        let mut state = 11_u64;
        (0..persons * expressions)
            .map(|_| {
                (0..d)
                    .map(|_| {
                        state = state
                            .wrapping_mul(6_364_136_223_846_793_005)
                            .wrapping_add(1_442_695_040_888_963_407);
                        ((state >> 33) as f64 / f64::from(1u32 << 31)) - 0.5
                    })
                    .collect()
            })
            .collect()
    }

    #[test]
    fn recovers_convex_style_weights_and_the_type_of_a_mixed_cell() {
        let (p, x, d) = (4, 3, 50);
        let c = cells(p, x, d);
        let space = space_of(&c, p, x);
        let alpha = [0.1, 0.6, 0.0, 0.3];
        let j = 2;
        let obs: Vec<f64> = (0..d)
            .map(|i| (0..p).map(|q| alpha[q] * c[q * x + j][i]).sum())
            .collect();
        let fit = space.analyze(&project(&c, &obs));
        assert_eq!(fit.expression, j);
        for (a, b) in fit.candidates[j].0.iter().zip(&alpha) {
            assert!(
                (a - b).abs() < 1e-6,
                "style weights {:?} vs {alpha:?}",
                fit.candidates[j].0
            );
        }
        assert!(
            fit.candidates[j].1 < 1e-9,
            "residual of the right type {}",
            fit.candidates[j].1
        );
        for (k, (_, r)) in fit.candidates.iter().enumerate() {
            if k != j {
                assert!(*r > 1.0, "type {k} fits too well: {r}");
            }
        }
        assert!(
            (fit.expression_weights[j] - 1.0).abs() < 1e-6,
            "{:?}",
            fit.expression_weights
        );
    }

    #[test]
    fn style_outside_the_hull_gets_the_nearest_convex_weights() {
        // Cells on a line: person 0 at 0, person 1 at 1 (one coordinate). An observation at 1.5
        // is nearest the convex hull at person 1.
        let c = vec![vec![0.0, 1.0], vec![1.0, 1.0]];
        let space = space_of(&c, 2, 1);
        let (alpha, r) = space.fit_style(&[(&project(&c, &[1.5, 1.0]), &[1.0][..])]);
        assert!(
            (alpha[1] - 1.0).abs() < 1e-9 && alpha[0].abs() < 1e-9,
            "{alpha:?}"
        );
        assert!((r - 0.25).abs() < 1e-9, "residual {r}");
    }

    #[test]
    fn metric_is_the_motion_averaged_over_the_cycle() {
        // |X|_G^2 equals the mean over the circle of |X^T psi(u)|^2.
        let kernel = KernelSpace::new(crate::Kernel::Gaussian, 12, 1.0);
        let metric = MotionMetric::of(&kernel, Metric::Motion);
        let k = kernel.len();
        let d = 5;
        let x: Vec<f32> = (0..k * d)
            .map(|i| ((i * 7 % 13) as f32 - 6.0) * 0.1)
            .collect();
        let mut direct = 0.0;
        let n = 4096_u32;
        let mut out = vec![0.0_f32; d];
        for i in 0..n {
            crate::map::evaluate_into(&x, &kernel.psi(f64::from(i) / f64::from(n)), None, &mut out);
            direct += out.iter().map(|v| f64::from(*v).powi(2)).sum::<f64>();
        }
        direct /= f64::from(n);
        let via_g = metric.inner(&x, &x);
        assert!(
            (via_g - direct).abs() < 1e-4 * direct,
            "{via_g} vs {direct}"
        );
    }
}
