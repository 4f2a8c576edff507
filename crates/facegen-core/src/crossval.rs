//! Leave-one-person-out cross-validation of Eq. 17 and style transfer, against two baselines.
//!
//! For each held-out person `h`: a model is trained on the other persons; each of `h`'s
//! sequences (type `j`) is observed through the training stages ([`crate::estimate::observe`]),
//! classified, and its style weights `α` estimated (Eq. 17, the type's best convex weights);
//! then `h`'s other types `j'` are predicted and compared with `h`'s real sequences of those
//! types **at equal phase**: frame `t` of the real sequence, at its phase `u_t` (Eq. 3), against
//! the prediction at `u_t`, both as facial motion relative to the person's neutral face in the
//! model's canonical frame (head motion removed). The error is the mean over frames of the mean
//! per-vertex Euclidean distance, in the data's units.
//!
//! Predictions on the same splits:
//! - **model**: `Σ_p α_p C_{pj'} ψ(u)`, the decomposable nonlinear model (Eq. 8-9).
//! - **mean**: the mean of the training persons' motion for type `j'` at phase `u`, from their
//!   phase-aligned frames (below).
//! - **linear**: a linear multilinear model. Each training sequence's aligned motion is resampled
//!   at `N` equally spaced phases `i / N` (linear interpolation between frames in phase), the
//!   persons x expressions x (N x 3V) tensor is decomposed by HOSVD (Eq. 7 on frames instead of
//!   GRBF coefficients), and the held-out sequence's style weights are estimated the same way
//!   (convex weights, smallest residual, residual = mean squared distance over the `N` samples).
//!   Its prediction `Σ_p α_p T_{pj'}` is interpolated at `u` the same way.
//! - **floor**: the real sequence against its own GRBF fit: what tracking noise and the mapping
//!   leave even with the person's own coefficients.
//!
//! **Cost.** Every take is read and fitted once (stages 1-2, `train::FittedGrid`); each fold then
//! decomposes its training persons' fits, which are what training on them alone would fit, as
//! a person's fits depend only on their own takes and the canonical frame. A fold that holds
//! out person 0 keeps person 0's neutral face as the canonical frame, a choice of coordinates.

use crate::config::TrainConfig;
use crate::dataset::{Dataset, Sequence};

mod cells;
mod curve;
mod shape;

use crate::decompose::{Rank, Tucker, hosvd};
use crate::estimate::{
    CellSpace, Estimator, Metric, Observation, PersonObservation, Projection, StyleEstimate, dot,
    error_at_phases, mean_neutral, observe,
};
use crate::model::Model;
use crate::train::FittedGrid;
use crate::{Error, Result};
pub use cells::{CellsConfig, CellsCrossval, HeldOutCell, crossval_cells};
use curve::Predictor;
pub use curve::TakesPoint;
use shape::Sides;
pub use shape::{Shape, Shapes};

/// What to cross-validate.
#[derive(Clone, Debug, PartialEq)]
pub struct CrossvalConfig {
    /// Training parameters of every fold's model.
    pub train: TrainConfig,
    /// Phase samples `N` per sequence of the linear baseline.
    pub linear_samples: usize,
    /// Hold out only these persons (default: each person in turn).
    pub hold_out: Option<Vec<String>>,
    /// Hold them out together: one model trained without all of them predicts each.
    pub together: bool,
    /// Where the model's style estimation measures its residual.
    pub metric: Metric,
    /// How the held-out person's style is estimated from their take.
    pub style: StyleEstimate,
    /// Also predict each held-out person from k of their takes together, k = 1 .. types - 1.
    pub curve: bool,
}

impl Default for CrossvalConfig {
    fn default() -> Self {
        Self {
            train: TrainConfig::default(),
            linear_samples: 64,
            hold_out: None,
            together: false,
            metric: Metric::Motion,
            style: StyleEstimate::default(),
            curve: false,
        }
    }
}

/// Mean per-vertex motion errors at equal phase (data units), one per prediction.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Errors {
    /// The decomposable nonlinear model: `Σ_p α_p C_{pj'} ψ(u)` (Eq. 8-9).
    pub model: f64,
    /// The training persons' mean motion of the type at equal phase.
    pub mean: f64,
    /// The linear multilinear model (HOSVD of phase-resampled frames).
    pub linear: f64,
    /// The real take against its own GRBF fit: what no prediction can beat.
    pub floor: f64,
}

impl Errors {
    fn average(all: &[Self]) -> Self {
        let n = all.len().max(1) as f64;
        let sum = |f: fn(&Self) -> f64| all.iter().map(f).sum::<f64>() / n;
        Self {
            model: sum(|e| e.model),
            mean: sum(|e| e.mean),
            linear: sum(|e| e.linear),
            floor: sum(|e| e.floor),
        }
    }
}

/// One prediction of a held-out person's expression type from one of their other sequences.
#[derive(Clone, Debug, PartialEq)]
pub struct Transfer {
    /// The predicted expression type.
    pub expression: String,
    /// Each prediction's error against the real take of that type.
    pub errors: Errors,
    /// Amplitude and asymmetry of the real take and of each prediction.
    pub shapes: Shapes,
}

/// One held-out sequence: how it was classified, its style, what it predicted.
#[derive(Clone, Debug, PartialEq)]
pub struct Observed {
    /// Its true expression type.
    pub expression: String,
    /// The type the model classified it as (Eq. 17).
    pub classified: String,
    /// The type the linear baseline classified it as.
    pub linear_classified: String,
    /// The model's style weights (over [`Fold::trained_on`]) for the classified type, as
    /// estimated by [`CrossvalConfig::style`].
    pub style_weights: Vec<f64>,
    /// The convex weights of the same fit (for reporting: "most like ...").
    pub convex_weights: Vec<f64>,
    /// The ridge strength of the estimate ([`crate::estimate::StyleFit::ridge`]).
    pub ridge: f64,
    /// The residual share of the estimate ([`crate::estimate::StyleFit::offset`]).
    pub offset: f64,
    /// The asymmetry gain carried ([`crate::estimate::Asymmetry::gain`]; 0 if none).
    pub asymmetry_gain: f64,
    /// Per-type RMS residuals of the model (data units), in the model's expression order.
    pub residuals: Vec<f64>,
    /// The person's other types predicted from this take.
    pub transfers: Vec<Transfer>,
}

/// One held-out person.
#[derive(Clone, Debug, PartialEq)]
pub struct Fold {
    /// The held-out person.
    pub person: String,
    /// The persons this fold's model was trained on.
    pub trained_on: Vec<String>,
    /// The expression types, in the model's order.
    pub expressions: Vec<String>,
    /// Each of the held-out person's takes.
    pub sequences: Vec<Observed>,
    /// The k-takes curve, k = 1 .. types - 1 (empty unless [`CrossvalConfig::curve`]).
    pub curve: Vec<TakesPoint>,
}

impl Fold {
    /// Mean over every (observed, predicted) pair of this person.
    #[must_use]
    pub fn errors(&self) -> Errors {
        let all: Vec<Errors> = self
            .sequences
            .iter()
            .flat_map(|s| s.transfers.iter().map(|t| t.errors))
            .collect();
        Errors::average(&all)
    }

    /// The error of predicting `predicted` from the sequence of type `observed`.
    #[must_use]
    pub fn transfer(&self, observed: &str, predicted: &str) -> Option<Errors> {
        let s = self.sequences.iter().find(|s| s.expression == observed)?;
        s.transfers
            .iter()
            .find(|t| t.expression == predicted)
            .map(|t| t.errors)
    }
}

/// The whole run.
#[derive(Clone, Debug, PartialEq)]
pub struct Crossval {
    /// One per held-out person (one for all of them with [`CrossvalConfig::together`]).
    pub folds: Vec<Fold>,
    /// Phase samples `N` per sequence of the linear baseline.
    pub linear_samples: usize,
    /// How the held-out styles were estimated.
    pub style: StyleEstimate,
}

/// The model's error over a baseline's, per (observed, predicted) pair.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Ratios {
    /// The median ratio (below 1: the model is better in most pairs).
    pub median: f64,
    /// The largest ratio.
    pub worst: f64,
    /// The mean ratio.
    pub average: f64,
    /// Pairs where the model's error is below the baseline's, of `pairs`.
    pub wins: usize,
    /// Pairs in all.
    pub pairs: usize,
}

impl Ratios {
    /// Of `(model, baseline)` error pairs.
    #[must_use]
    pub fn of(pairs: impl IntoIterator<Item = (f64, f64)>) -> Self {
        let mut r: Vec<f64> = pairs
            .into_iter()
            .map(|(m, b)| m / b.max(f64::MIN_POSITIVE))
            .collect();
        if r.is_empty() {
            return Self::default();
        }
        r.sort_by(f64::total_cmp);
        let n = r.len();
        let median = if n % 2 == 1 {
            r[n / 2]
        } else {
            0.5 * (r[n / 2 - 1] + r[n / 2])
        };
        Self {
            median,
            worst: r[n - 1],
            average: r.iter().sum::<f64>() / n as f64,
            wins: r.iter().filter(|&&x| x < 1.0).count(),
            pairs: n,
        }
    }
}

impl Crossval {
    /// Mean over every transfer of every fold.
    #[must_use]
    pub fn errors(&self) -> Errors {
        let all: Vec<Errors> = self
            .folds
            .iter()
            .flat_map(|f| {
                f.sequences
                    .iter()
                    .flat_map(|s| s.transfers.iter().map(|t| t.errors))
            })
            .collect();
        Errors::average(&all)
    }

    /// The model's error over the baseline `baseline` picks, over every transfer of every fold.
    #[must_use]
    pub fn ratios(&self, baseline: fn(&Errors) -> f64) -> Ratios {
        Ratios::of(self.folds.iter().flat_map(|f| {
            f.sequences.iter().flat_map(move |s| {
                s.transfers
                    .iter()
                    .map(move |t| (t.errors.model, baseline(&t.errors)))
            })
        }))
    }

    /// Correctly classified sequences (model, linear baseline) and the number of sequences.
    #[must_use]
    pub fn accuracy(&self) -> (usize, usize, usize) {
        let all = || self.folds.iter().flat_map(|f| f.sequences.iter());
        (
            all().filter(|s| s.classified == s.expression).count(),
            all()
                .filter(|s| s.linear_classified == s.expression)
                .count(),
            all().count(),
        )
    }
}

/// Leave-one-person-out over `dataset` (a full persons x expressions grid, at least 3 persons
/// and 2 expression types). `progress` hears one line per step.
pub fn crossval(
    dataset: &Dataset,
    config: &CrossvalConfig,
    progress: &dyn Fn(&str),
) -> Result<Crossval> {
    let persons = dataset.persons();
    let expressions = dataset.expressions();
    if persons.len() < 3 {
        return Err(Error::Dataset(format!(
            "{}: cross-validation needs at least 3 persons (each fold trains on all but one, and estimating \
             a style needs at least two), found {}: {}",
            dataset.root.display(),
            persons.len(),
            persons.join(", ")
        )));
    }
    if expressions.len() < 2 {
        return Err(Error::Dataset(format!(
            "{}: cross-validation predicts the other expression types of a person, but there is only one ({})",
            dataset.root.display(),
            expressions.join(", ")
        )));
    }
    if config.linear_samples < 4 {
        return Err(Error::Config(format!(
            "linear baseline samples must be at least 4, got {}",
            config.linear_samples
        )));
    }
    config.train.validate()?;
    let held: Vec<String> = match &config.hold_out {
        None => persons.clone(),
        Some(names) => {
            for n in names {
                if !persons.contains(n) {
                    return Err(Error::Dataset(format!(
                        "{}: no person '{n}' to hold out; the dataset has {}",
                        dataset.root.display(),
                        persons.join(", ")
                    )));
                }
            }
            names.clone()
        }
    };
    if config.together && persons.len() - held.len() < 2 {
        return Err(Error::Dataset(format!(
            "{}: holding out {} together leaves fewer than 2 persons to train on",
            dataset.root.display(),
            held.join(", ")
        )));
    }
    let groups: Vec<&[String]> = if config.together {
        vec![held.as_slice()]
    } else {
        held.chunks(1).collect()
    };
    progress("fitting every take once (stages 1-2); each fold then decomposes its persons' fits");
    let mut fitted = FittedGrid::new(dataset, &config.train)?;
    let mut folds = Vec::with_capacity(held.len());
    for (i, group) in groups.iter().enumerate() {
        progress(&format!(
            "fold {}/{}: holding out {}",
            i + 1,
            groups.len(),
            group.join(", ")
        ));
        folds.extend(fold(dataset, &mut fitted, group, config, progress)?);
    }
    Ok(Crossval {
        folds,
        linear_samples: config.linear_samples,
        style: config.style,
    })
}

/// A person's sequences in the order of `expressions`; every type must be there once.
fn row<'a>(
    dataset: &'a Dataset,
    person: &str,
    expressions: &[String],
) -> Result<Vec<&'a Sequence>> {
    expressions
        .iter()
        .map(|e| {
            let mut found = dataset
                .sequences
                .iter()
                .filter(|s| s.person == person && &s.expression == e);
            match (found.next(), found.next()) {
                (Some(s), None) => Ok(s),
                (None, _) => Err(Error::Dataset(format!(
                    "{}: {person} has no '{e}' sequence",
                    dataset.root.display()
                ))),
                (Some(a), Some(b)) => Err(Error::Dataset(format!(
                    "two sequences for {person} / {e}: {} and {}",
                    a.source.display(),
                    b.source.display()
                ))),
            }
        })
        .collect()
}

/// One model trained without the persons `held` (from the fits of the others' takes), and each
/// of them predicted with it.
fn fold(
    dataset: &Dataset,
    fitted: &mut FittedGrid<'_>,
    held: &[String],
    config: &CrossvalConfig,
    progress: &dyn Fn(&str),
) -> Result<Vec<Fold>> {
    let model = fitted.train_without(held)?;
    let estimator = Estimator::with_metric(&model, config.metric)?;
    progress(&format!(
        "  trained on {}; building the linear baseline",
        model.persons().join(", ")
    ));
    let linear = LinearModel::new(&model, dataset, config.linear_samples)?;
    held.iter()
        .map(|h| {
            progress(&format!("  observing {h}"));
            predict_person(dataset, h, &model, &estimator, &linear, config)
        })
        .collect()
}

/// Each of `held`'s takes classified, its style estimated, and `held`'s other types predicted.
fn predict_person(
    dataset: &Dataset,
    held: &str,
    model: &Model,
    estimator: &Estimator<'_>,
    linear: &LinearModel,
    config: &CrossvalConfig,
) -> Result<Fold> {
    let expressions = model.expressions().to_vec();
    // The real takes, observed together, are what predictions are compared with; a seen take is
    // observed on its own (its neutral from it alone), as `add-person` observes it.
    let takes = row(dataset, held, &expressions)?;
    let observed = observe(model, &takes)?;

    let x = expressions.len();
    let persons = model.persons().len();
    let uniform = vec![1.0 / persons as f64; persons];
    let floors: Vec<f64> = observed
        .sequences
        .iter()
        .map(|o| error_at_phases(o, |u, out| model.motion_at_into(&o.coefficients, u, out)))
        .collect();
    let sides = Sides::of(&mean_neutral(model));
    let mut sequences = Vec::with_capacity(x);
    let mut classified = Vec::with_capacity(x);
    for (j, take) in takes.iter().enumerate() {
        let alone = observe(model, &[take])?;
        let obs = &alone.sequences[0];
        let analysis = estimator.analyze(obs);
        classified.push(analysis.expression);
        let style = estimator.motion.estimate_style(
            &[&obs.coefficients],
            &[analysis.expression],
            config.style,
        );
        let alpha = style.weights.clone();
        let linear_fit = linear.space.analyze(&linear.project(obs));
        let linear_alpha = &linear_fit.candidates[linear_fit.expression].0;
        let transfers = (0..x)
            .filter(|&k| k != j)
            .map(|k| {
                let real = &observed.sequences[k];
                let b = style.predict(
                    &model.motion,
                    &[&obs.coefficients],
                    &[analysis.expression],
                    k,
                );
                let model_at = |u: f64, out: &mut [f32]| model.motion_at_into(&b, u, out);
                let mean_at = |u: f64, out: &mut [f32]| linear.predict_into(&uniform, k, u, out);
                let linear_at =
                    |u: f64, out: &mut [f32]| linear.predict_into(linear_alpha, k, u, out);
                let (model_error, model_shape) = sides.compare(real, model_at);
                let (mean_error, mean_shape) = sides.compare(real, mean_at);
                let (linear_error, linear_shape) = sides.compare(real, linear_at);
                let errors = Errors {
                    model: model_error,
                    mean: mean_error,
                    linear: linear_error,
                    floor: floors[k],
                };
                let shapes = Shapes {
                    real: sides.of_observation(real),
                    model: model_shape,
                    mean: mean_shape,
                    linear: linear_shape,
                };
                Transfer {
                    expression: expressions[k].clone(),
                    errors,
                    shapes,
                }
            })
            .collect();
        sequences.push(Observed {
            expression: expressions[j].clone(),
            classified: expressions[analysis.expression].clone(),
            linear_classified: expressions[linear_fit.expression].clone(),
            style_weights: alpha,
            convex_weights: style.convex,
            ridge: style.ridge,
            offset: style.offset,
            asymmetry_gain: style.asymmetry.as_ref().map_or(0.0, |a| f64::from(a.gain)),
            residuals: analysis.residuals,
            transfers,
        });
    }
    let curve = if config.curve {
        let predictor = Predictor {
            model,
            estimator,
            linear,
            takes: &takes,
            observed: &observed,
            floors: &floors,
            style: config.style,
        };
        predictor.curve(&classified, &sequences)?
    } else {
        Vec::new()
    };
    Ok(Fold {
        person: held.to_owned(),
        trained_on: model.persons().to_vec(),
        expressions,
        sequences,
        curve,
    })
}

/// The linear baseline: HOSVD of phase-aligned frames.
struct LinearModel {
    samples: usize,
    tucker: Tucker,
    /// The reconstructed cells, N x 3V each, cell `p * X + j`.
    cells: Vec<Vec<f32>>,
    space: CellSpace,
}

impl LinearModel {
    fn new(model: &Model, dataset: &Dataset, samples: usize) -> Result<Self> {
        let expressions = model.expressions();
        let rows: Vec<PersonObservation> = model
            .persons()
            .iter()
            .map(|p| observe(model, &row(dataset, p, expressions)?))
            .collect::<Result<_>>()?;
        let frames: Vec<Vec<f32>> = rows
            .iter()
            .flat_map(|r| r.sequences.iter().map(|o| resample(o, samples)))
            .collect();
        let refs: Vec<&[f32]> = frames.iter().map(Vec::as_slice).collect();
        let tucker = hosvd(
            &refs,
            model.persons().len(),
            expressions.len(),
            [Rank::Full; 3],
        )?;
        drop(frames);
        let x = expressions.len();
        let cells: Vec<Vec<f32>> = (0..model.persons().len() * x)
            .map(|c| tucker.cell(c / x, c % x))
            .collect();
        // One blocked SYRK over the cells, not a dot product per pair.
        let refs: Vec<&[f32]> = cells.iter().map(Vec::as_slice).collect();
        let gram = crate::decompose::gram(&refs) / samples as f64;
        Ok(Self {
            samples,
            tucker,
            cells,
            space: CellSpace::new(model.persons().len(), x, gram),
        })
    }

    fn project(&self, observation: &Observation) -> Projection {
        let r = resample(observation, self.samples);
        let scale = 1.0 / self.samples as f64;
        Projection {
            cross: self.cells.iter().map(|c| scale * dot(c, &r)).collect(),
            norm2: scale * dot(&r, &r),
        }
    }

    /// `Σ_p α_p T_{pj}` at phase `u`.
    fn predict_into(&self, alpha: &[f64], j: usize, u: f64, out: &mut [f32]) {
        let x = self.tucker.expressions();
        out.fill(0.0);
        for (p, &a) in alpha.iter().enumerate() {
            if a != 0.0 {
                add_at_phase(&self.cells[p * x + j], self.samples, u, a as f32, out);
            }
        }
    }
}

/// `out += a * r(u)`, with `r` motion resampled at `samples` phases `i / samples` ([`resample`],
/// samples x D) and linearly interpolated at phase `u` (on the circle: after the last sample
/// comes the first).
fn add_at_phase(resampled: &[f32], samples: usize, u: f64, a: f32, out: &mut [f32]) {
    let d = out.len();
    let pos = u.rem_euclid(1.0) * samples as f64;
    let i = (pos.floor() as usize).min(samples - 1);
    let f = (pos - i as f64) as f32;
    let next = (i + 1) % samples;
    let (lo, hi) = (
        &resampled[i * d..(i + 1) * d],
        &resampled[next * d..(next + 1) * d],
    );
    for ((o, &l), &h) in out.iter_mut().zip(lo).zip(hi) {
        *o += a * ((1.0 - f) * l + f * h);
    }
}

/// An observation's motion at phases `i / n`, i = 0..n, by linear interpolation between the
/// frames on either side in phase (N x 3V).
fn resample(observation: &Observation, n: usize) -> Vec<f32> {
    let d = observation.motion.len() / observation.frames;
    let u = &observation.phases;
    let last = observation.frames - 1;
    let mut out = vec![0.0_f32; n * d];
    for (i, o) in out.chunks_exact_mut(d).enumerate() {
        let phase = i as f64 / n as f64;
        // The last frame t with u_t <= phase, and the next one.
        let t = u
            .partition_point(|&v| v <= phase)
            .saturating_sub(1)
            .min(last - 1);
        let span = u[t + 1] - u[t];
        let f = if span > 0.0 {
            ((phase - u[t]) / span).clamp(0.0, 1.0) as f32
        } else {
            0.0
        };
        let (a, b) = (observation.motion_frame(t), observation.motion_frame(t + 1));
        for ((o, &x), &y) in o.iter_mut().zip(a).zip(b) {
            *o = (1.0 - f) * x + f * y;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    // Cross-validation on the demo data is tested in tests/it/crossval.rs.
    use super::*;

    fn observation(phases: Vec<f64>, values: &[f32]) -> Observation {
        Observation {
            source: "test".into(),
            frames: phases.len(),
            phases,
            motion: values.to_vec(),
            coefficients: Vec::new(),
            head: Vec::new(),
        }
    }

    #[test]
    fn a_perfect_prediction_has_zero_error() {
        let phases = vec![0.0, 0.3, 0.6, 1.0];
        let values: Vec<f32> = phases
            .iter()
            .flat_map(|&u: &f64| [u as f32, 2.0 * u as f32, 0.0])
            .collect();
        let o = observation(phases, &values);
        let exact = error_at_phases(&o, |u, out| {
            out.copy_from_slice(&[u as f32, 2.0 * u as f32, 0.0]);
        });
        assert!(exact < 1e-7);
        let shifted = error_at_phases(&o, |u, out| {
            out.copy_from_slice(&[u as f32, 2.0 * u as f32, 0.5]);
        });
        assert!((shifted - 0.5).abs() < 1e-6, "{shifted}");
    }

    #[test]
    fn resampling_interpolates_in_phase_and_skips_stalls() {
        // One coordinate; motion = 10 u, with a stall (two frames at u = 0.5).
        let phases = vec![0.0, 0.25, 0.5, 0.5, 1.0];
        let values: Vec<f32> = phases.iter().map(|&u| (10.0 * u) as f32).collect();
        let r = resample(&observation(phases, &values), 8);
        for (i, v) in r.iter().enumerate() {
            let want = 10.0 * i as f32 / 8.0;
            assert!((v - want).abs() < 1e-5, "sample {i}: {v} vs {want}");
        }
    }
}
