//! A new person from their performances: their style estimated by Eq. 17 and stored in a copy of
//! the model as a new named person.
//!
//! The person's style `α` is estimated from all their sequences together, each at its given or
//! classified type ([`StyleEstimate`]: by default the paper's convex weights plus the takes'
//! habit, their unexplained part that moves with the expression, carried over). The motion
//! decomposition is then redone with one more person: their performed types are their own
//! coefficients (so exporting them reproduces the takes as a training cell is reproduced), the
//! others the prediction ([`StyleFit::predict`]). The
//! head-motion decomposition is extended the same way from the head tracks (Eq. 10-11); the person's
//! neutral face joins a re-decomposed geometry model (Eq. 12-13); each performed type keeps the
//! sequence's own timing curve and frame count, the others take the training persons' mean.

use nalgebra::DMatrix;

use crate::config::Rank;
use crate::dataset::Sequence;
use crate::decompose::{Tucker, hosvd_in};
use crate::embed::TimingCurve;
use crate::geometry::geometry_model;
use crate::map::cell_metric;
use crate::model::{FitError, Model};
use crate::synthesize::frames_for;
use crate::{Error, Result};

use super::{Estimator, PersonObservation, StyleEstimate, StyleFit, observe};

/// What [`add_person`] estimated.
#[derive(Clone, Debug, PartialEq)]
pub struct AddedPerson {
    /// Expression type of each sequence (given, or classified by Eq. 17).
    pub expressions: Vec<usize>,
    /// Whether each type was classified (true) or given (false).
    pub classified: Vec<bool>,
    /// How the style was estimated.
    pub method: StyleEstimate,
    /// The motion style over the model's persons: the weights the new person's unseen types
    /// are predicted from, and the convex weights for reporting.
    pub style: StyleFit,
    /// The head-motion style, estimated the same way from the head-pose tracks (Eq. 10-11).
    pub head_style: StyleFit,
    /// RMS per-vertex motion residual of the style fit over all the sequences (data units).
    pub residual: f64,
    /// Reconstruction error of the new model's cells for the performed types (world
    /// coordinates, head motion included, data units), in the order of `expressions`.
    pub fit: Vec<FitError>,
}

/// A copy of `model` with a new person `name` whose style (motion and head motion), neutral
/// geometry and timing are estimated from their `sequences`. `expressions[i]` names the type of
/// sequence `i` (an index into the model's expressions) or `None` to classify it (Eq. 17).
/// Each type may be performed at most once.
///
/// The new person's cells for types they did not perform take the mean timing curve and mean
/// length in seconds of the training persons who performed the type (at the person's frame rate:
/// their sequences' stated rate, else the model's), a fit error of zero (there is nothing to
/// compare with), and are marked filled ([`Model::observed`]).
pub fn add_person(
    model: &Model,
    name: &str,
    sequences: &[&Sequence],
    expressions: &[Option<usize>],
    method: StyleEstimate,
) -> Result<(Model, AddedPerson)> {
    let name = check_new_person(model, name, sequences.len(), expressions)?;
    let estimator = Estimator::new(model)?;
    let observed = observe(model, sequences)?;
    let types = expression_types(model, &estimator, &observed, sequences, expressions)?;
    let motion: Vec<&[f32]> = observed
        .sequences
        .iter()
        .map(|o| o.coefficients.as_slice())
        .collect();
    let style = estimator.motion.estimate_style(&motion, &types, method);
    // What the neutral face got wrong moves from the takes' motion into the face.
    let corrected = estimator.motion.less_neutral_offset(&motion, &style);
    let motion: Vec<&[f32]> = corrected.iter().map(Vec::as_slice).collect();
    let mut neutral = observed.neutral.clone();
    if let Some(offset) = &style.neutral_offset {
        for (n, o) in neutral.iter_mut().zip(offset) {
            *n += o;
        }
    }
    let head: Vec<&[f32]> = observed
        .sequences
        .iter()
        .map(|o| o.head.as_slice())
        .collect();
    let head_style = estimator.head.estimate_style(&head, &types, method);

    let mut new = model.clone();
    new.persons.push(name.to_owned());
    let metric = cell_metric(&model.kernel);
    new.motion = with_person(
        &model.motion,
        &motion,
        &types,
        &style,
        model.config.ranks(),
        &metric,
    )?;
    new.head = with_person(
        &model.head,
        &head,
        &types,
        &head_style,
        model.config.head_ranks(),
        &metric,
    )?;
    let mut neutrals: Vec<Vec<f32>> = (0..model.persons().len())
        .map(|p| model.geometry.cell(p, 0))
        .collect();
    neutrals.push(neutral);
    new.geometry = geometry_model(&neutrals, model.config.style_rank)?;
    let samples = model.frame_counts.iter().copied().max().unwrap_or(2);
    let persons = model.persons().len();
    let x = model.expressions().len();
    // The person's frame rate: their first sequence's that states one, else the model's.
    let stated = sequences.iter().find_map(|s| s.fps);
    let person_fps = stated.unwrap_or(model.fps);
    for j in 0..x {
        if let Some(i) = types.iter().position(|&t| t == j) {
            new.timing.push(observed.sequences[i].timing());
            new.frame_counts.push(observed.sequences[i].frames);
            new.cell_fps.push(sequences[i].fps.or(stated));
        } else {
            // The persons who performed type j (a training grid has at least one).
            let performed: Vec<usize> = (0..persons).filter(|&p| model.observed(p, j)).collect();
            let curves: Vec<(&TimingCurve, f64)> = performed
                .iter()
                .map(|&p| (model.timing(p, j), 1.0))
                .collect();
            new.timing.push(TimingCurve::blend(&curves, samples));
            // The mean length in seconds, at the person's rate.
            let seconds = performed
                .iter()
                .map(|&p| model.cell_seconds(p, j))
                .sum::<f64>()
                / performed.len().max(1) as f64;
            new.frame_counts.push(frames_for(seconds, person_fps));
            new.cell_fps.push(stated);
        }
        new.fit.push(FitError::default());
        new.observed.push(types.contains(&j));
    }
    let mut fit = Vec::with_capacity(types.len());
    for (s, &j) in sequences.iter().zip(&types) {
        let e = new.reconstruction_error(persons, j, s)?;
        new.fit[persons * x + j] = e;
        fit.push(e);
    }
    let vertices = sequences.len() as f64 * model.vertex_count() as f64;
    let added = AddedPerson {
        classified: expressions.iter().map(Option::is_none).collect(),
        expressions: types,
        method,
        residual: (style.residual2.max(0.0) / vertices).sqrt(),
        style,
        head_style,
        fit,
    };
    Ok((new, added))
}

/// The trimmed name, if it is new to the model and the labels fit the sequences.
fn check_new_person<'n>(
    model: &Model,
    name: &'n str,
    sequences: usize,
    expressions: &[Option<usize>],
) -> Result<&'n str> {
    let name = name.trim();
    if name.is_empty() {
        return Err(Error::Config(
            "the new person needs a non-empty name".into(),
        ));
    }
    if model.person_index(name).is_some() {
        return Err(Error::Config(format!(
            "a person named '{name}' is already in the model ({}); choose another name",
            model.persons().join(", ")
        )));
    }
    if expressions.len() != sequences {
        return Err(Error::Config(format!(
            "{sequences} sequences but {} expression labels",
            expressions.len()
        )));
    }
    if let Some(&Some(j)) = expressions
        .iter()
        .find(|e| e.is_some_and(|j| j >= model.expressions().len()))
    {
        return Err(Error::Config(format!(
            "expression index {j} is out of range"
        )));
    }
    Ok(name)
}

/// Each sequence's type: given, or the best one by Eq. 17; each type at most once.
fn expression_types(
    model: &Model,
    estimator: &Estimator<'_>,
    observed: &PersonObservation,
    sequences: &[&Sequence],
    expressions: &[Option<usize>],
) -> Result<Vec<usize>> {
    let types: Vec<usize> = observed
        .sequences
        .iter()
        .zip(expressions)
        .map(|(o, given)| given.unwrap_or_else(|| estimator.analyze(o).expression))
        .collect();
    for (i, &j) in types.iter().enumerate() {
        if let Some(k) = types[..i].iter().position(|&t| t == j) {
            return Err(Error::Dataset(format!(
                "{} and {} are both '{}' ({}); give each expression type at most once",
                sequences[k].source.display(),
                sequences[i].source.display(),
                model.expressions[j],
                if expressions[i].is_some() && expressions[k].is_some() {
                    "as labelled"
                } else {
                    "as classified"
                }
            )));
        }
    }
    Ok(types)
}

/// `t` re-decomposed with one more person: their cells of the performed `types` are their own
/// coefficients `own`, the others are predicted from their style ([`StyleFit::predict`]); the
/// training persons' cells are `t`'s. Decomposed in `metric`, as training does; at full ranks
/// every cell, the new person's performed ones included, is reproduced.
fn with_person(
    t: &Tucker,
    own: &[&[f32]],
    types: &[usize],
    style: &StyleFit,
    ranks: [Rank; 3],
    metric: &DMatrix<f64>,
) -> Result<Tucker> {
    let (persons, x) = (t.persons(), t.expressions());
    let mut cells: Vec<Vec<f32>> = (0..persons * x).map(|c| t.cell(c / x, c % x)).collect();
    for j in 0..x {
        cells.push(match types.iter().position(|&k| k == j) {
            Some(i) => own[i].to_vec(),
            None => style.predict(t, own, types, j),
        });
    }
    let refs: Vec<&[f32]> = cells.iter().map(Vec::as_slice).collect();
    hosvd_in(&refs, persons + 1, x, ranks, Some(metric))
}
