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

use crate::config::TrainConfig;
use crate::dataset::{Dataset, Sequence};

pub mod cells;

use crate::decompose::{Tucker, hosvd};
use crate::estimate::{
    CellSpace, Estimator, Metric, Observation, PersonObservation, Projection, dot, error_at_phases,
    model_motion, observe,
};
use crate::model::Model;
use crate::train::train;
use crate::{Error, Result};
pub use cells::{CellsConfig, CellsCrossval, HeldOutCell, crossval_cells};
use nalgebra::DMatrix;

/// What to cross-validate.
#[derive(Clone, Debug, PartialEq)]
pub struct CrossvalConfig {
    /// Training parameters of every fold's model.
    pub train: TrainConfig,
    /// Phase samples `N` per sequence of the linear baseline.
    pub linear_samples: usize,
    /// Hold out only these persons (default: each person in turn).
    pub hold_out: Option<Vec<String>>,
    /// Where the model's style estimation measures its residual.
    pub metric: Metric,
}

impl Default for CrossvalConfig {
    fn default() -> Self {
        Self {
            train: TrainConfig::default(),
            linear_samples: 64,
            hold_out: None,
            metric: Metric::Motion,
        }
    }
}

/// Mean per-vertex motion errors at equal phase (data units), one per prediction.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Errors {
    pub model: f64,
    pub mean: f64,
    pub linear: f64,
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
    pub errors: Errors,
}

/// One held-out sequence: how it was classified, its style, what it predicted.
#[derive(Clone, Debug, PartialEq)]
pub struct Observed {
    /// Its true expression type.
    pub expression: String,
    /// The type the model (Eq. 17) and the linear baseline classified it as.
    pub classified: String,
    pub linear_classified: String,
    /// The model's style weights (over `trained_on`) for the classified type.
    pub style_weights: Vec<f64>,
    /// Per-type RMS residuals of the model (data units), in the model's expression order.
    pub residuals: Vec<f64>,
    pub transfers: Vec<Transfer>,
}

/// One held-out person.
#[derive(Clone, Debug, PartialEq)]
pub struct Fold {
    pub person: String,
    pub trained_on: Vec<String>,
    pub expressions: Vec<String>,
    pub sequences: Vec<Observed>,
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
    pub folds: Vec<Fold>,
    pub linear_samples: usize,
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
    let mut folds = Vec::with_capacity(held.len());
    for (i, h) in held.iter().enumerate() {
        progress(&format!("fold {}/{}: holding out {h}", i + 1, held.len()));
        folds.push(fold(dataset, h, config, progress)?);
    }
    Ok(Crossval {
        folds,
        linear_samples: config.linear_samples,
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

fn fold(
    dataset: &Dataset,
    held: &str,
    config: &CrossvalConfig,
    progress: &dyn Fn(&str),
) -> Result<Fold> {
    let training = Dataset {
        root: dataset.root.clone(),
        topology: dataset.topology.clone(),
        sequences: dataset
            .sequences
            .iter()
            .filter(|s| s.person != held)
            .cloned()
            .collect(),
        units: dataset.units,
    };
    let model = train(&training, &config.train)?;
    drop(training);
    let expressions = model.expressions().to_vec();
    let estimator = Estimator::with_metric(&model, config.metric)?;
    progress(&format!(
        "  trained on {}; observing {held}",
        model.persons().join(", ")
    ));
    let observed = observe(&model, &row(dataset, held, &expressions)?)?;
    progress("  building the linear baseline");
    let linear = LinearModel::new(&model, dataset, config.linear_samples)?;

    let x = expressions.len();
    let persons = model.persons().len();
    let uniform = vec![1.0 / persons as f64; persons];
    let floors: Vec<f64> = observed
        .sequences
        .iter()
        .map(|o| error_at_phases(o, |u, out| model_motion(&model, &o.coefficients, u, out)))
        .collect();
    let mut sequences = Vec::with_capacity(x);
    for (j, obs) in observed.sequences.iter().enumerate() {
        let analysis = estimator.analyze(obs);
        let alpha = analysis.candidate_styles[analysis.expression].clone();
        let linear_fit = linear.space.analyze(&linear.project(obs));
        let linear_alpha = &linear_fit.candidates[linear_fit.expression].0;
        let transfers = (0..x)
            .filter(|&k| k != j)
            .map(|k| {
                let real = &observed.sequences[k];
                let b = estimator.predict(&alpha, k);
                let errors = Errors {
                    model: error_at_phases(real, |u, out| model_motion(&model, &b, u, out)),
                    mean: error_at_phases(real, |u, out| linear.predict_into(&uniform, k, u, out)),
                    linear: error_at_phases(real, |u, out| {
                        linear.predict_into(linear_alpha, k, u, out);
                    }),
                    floor: floors[k],
                };
                Transfer {
                    expression: expressions[k].clone(),
                    errors,
                }
            })
            .collect();
        sequences.push(Observed {
            expression: expressions[j].clone(),
            classified: expressions[analysis.expression].clone(),
            linear_classified: expressions[linear_fit.expression].clone(),
            style_weights: alpha,
            residuals: analysis.residuals,
            transfers,
        });
    }
    Ok(Fold {
        person: held.to_owned(),
        trained_on: model.persons().to_vec(),
        expressions,
        sequences,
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
        let tucker = hosvd(&refs, model.persons().len(), expressions.len(), [None; 3])?;
        drop(frames);
        let x = expressions.len();
        let cells: Vec<Vec<f32>> = (0..model.persons().len() * x)
            .map(|c| tucker.cell(c / x, c % x))
            .collect();
        let n = cells.len();
        let scale = 1.0 / samples as f64;
        let mut gram = DMatrix::<f64>::zeros(n, n);
        for a in 0..n {
            for b in a..n {
                let v = scale * dot(&cells[a], &cells[b]);
                gram[(a, b)] = v;
                gram[(b, a)] = v;
            }
        }
        Ok(Self {
            samples,
            tucker,
            cells,
            space: CellSpace {
                persons: model.persons().len(),
                expressions: x,
                gram,
            },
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
