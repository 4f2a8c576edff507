//! Training: read data in, fitted [`Model`] out. Runs the stages in the paper's order:
//! head motion ([`crate::align`]), embedding ([`crate::embed`]), mapping ([`crate::map`]),
//! decomposition ([`crate::decompose`], [`crate::geometry`], [`crate::head`]).
//!
//! Sequences are processed in parallel and one at a time each: a sequence's aligned motion
//! lives only while its coefficients are fitted, so peak memory stays near the dataset's size
//! plus the coefficient tensor.

use std::sync::Mutex;
use std::time::{Duration, Instant};

use nalgebra::Vector3;
use rayon::prelude::*;

use crate::align::{
    POSE_VERTICES, Rigid, Track, despike, onto_canonical, person_neutral, stride_for, track,
};
use crate::config::TrainConfig;
use crate::dataset::{Dataset, Sequence};
use crate::decompose::hosvd;
use crate::embed::{TimingCurve, phases};
use crate::evaluate::reconstruction_error;
use crate::geometry::geometry_model;
use crate::head::{estimate_pivot, head_coefficients};
use crate::kernel::KernelSpace;
use crate::mesh::Neighbours;
use crate::model::{FitError, Model};
use crate::{Error, Result};

/// A training stage, for progress reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// Neutral faces and per-frame head pose.
    Align,
    /// Embedding and GRBF mapping of one sequence.
    Map,
    /// HOSVD of motion, head motion and geometry.
    Decompose,
    /// Reconstruction error of every training sequence.
    Evaluate,
}

/// Where training is: `done` of `total` units of `stage`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Progress {
    pub stage: Stage,
    pub done: usize,
    pub total: usize,
}

/// Time spent per stage. Per-sequence stages run in parallel: their figures are thread time
/// summed over sequences (`*_cpu`); `total_secs` is wall-clock.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StageTimes {
    pub align_cpu: Duration,
    pub embed_cpu: Duration,
    pub map_cpu: Duration,
    pub decompose: Duration,
    pub evaluate: Duration,
    pub total: Duration,
}

/// What training measured.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TrainReport {
    pub times: StageTimes,
    /// Reconstruction error of each training sequence (world coordinates, head motion
    /// included), in the data's units.
    pub sequences: Vec<SequenceFit>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct SequenceFit {
    pub person: String,
    pub expression: String,
    pub frames: usize,
    pub error: FitError,
    /// (frame, vertex) values replaced as tracker glitches ([`despike`]).
    pub glitches: usize,
}

/// Trains a model with `config` on every sequence of `dataset`.
pub fn train(dataset: &Dataset, config: &TrainConfig) -> Result<Model> {
    train_with(dataset, config, &|_| {}).map(|(m, _)| m)
}

/// [`train`] with progress reports and a report of timings and training errors.
#[allow(clippy::too_many_lines)] // the stages in the paper's order, one after the other
pub fn train_with(
    dataset: &Dataset,
    config: &TrainConfig,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<(Model, TrainReport)> {
    let start = Instant::now();
    config.validate()?;
    let persons = dataset.persons();
    let expressions = dataset.expressions();
    let grid = cell_grid(dataset, &persons, &expressions)?;
    let vertices = dataset.topology.vertex_count;
    let stride = stride_for(vertices, POSE_VERTICES);
    let iters = config.align_iterations;

    // Stage 1: each person's neutral face in the canonical frame (person 0's first frame).
    let t_align = Instant::now();
    let neutral_poses: Vec<(Vec<f32>, Vec<Rigid>)> = grid
        .par_iter()
        .map(|row| person_neutral(row, stride, iters))
        .collect();
    let canonical = &neutral_poses[0].0;
    let mut neutrals = Vec::with_capacity(persons.len());
    let mut person_frames = Vec::with_capacity(persons.len());
    for (neutral, poses) in &neutral_poses {
        let (n, frames) = onto_canonical(neutral, poses, canonical, stride, iters);
        neutrals.push(n);
        person_frames.push(frames);
    }
    let mut times = StageTimes {
        align_cpu: t_align.elapsed(),
        ..StageTimes::default()
    };
    progress(Progress {
        stage: Stage::Align,
        done: 1,
        total: 1,
    });

    // Stage 2, per sequence: head pose of every frame, motion, phase, GRBF coefficients.
    let kernel = KernelSpace::new(config.kernel, config.centers, config.kernel_width)
        .with_drift(config.drift);
    let cells: Vec<(usize, usize)> = (0..persons.len())
        .flat_map(|p| (0..expressions.len()).map(move |e| (p, e)))
        .collect();
    let neighbours = dataset.topology.neighbours();
    let done = Mutex::new(0_usize);
    let fitted: Vec<CellFit> = cells
        .par_iter()
        .map(|&(p, e)| {
            let fit = fit_sequence(
                grid[p][e],
                (&neutrals[p], &person_frames[p][e]),
                &kernel,
                &neighbours,
                config,
                stride,
            );
            let mut d = done
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner);
            *d += 1;
            progress(Progress {
                stage: Stage::Map,
                done: *d,
                total: cells.len(),
            });
            fit
        })
        .collect::<Result<Vec<_>>>()?;
    for f in &fitted {
        times.align_cpu += f.align;
        times.embed_cpu += f.embed;
        times.map_cpu += f.map;
    }

    // Stage 3: head-pose tracks about one pivot, then the three decompositions.
    let t_dec = Instant::now();
    let all_poses: Vec<Rigid> = fitted
        .iter()
        .flat_map(|f| f.world_from_canonical.iter().copied())
        .collect();
    let pivot = estimate_pivot(&all_poses, centroid(canonical));
    // The head keeps moving while the face holds still, so its track is mapped at normalized
    // time rather than at the face's phase.
    let head_cells: Vec<Vec<f32>> = fitted
        .iter()
        .map(|f| {
            head_coefficients(
                &f.world_from_canonical,
                pivot,
                &kernel,
                config.head_smoothing,
            )
        })
        .collect::<Result<_>>()?;
    let ranks = [
        config.style_rank,
        config.expression_rank,
        config.coefficient_rank,
    ];
    let motion_refs: Vec<&[f32]> = fitted.iter().map(|f| f.motion.as_slice()).collect();
    let motion = hosvd(&motion_refs, persons.len(), expressions.len(), ranks)?;
    let head_refs: Vec<&[f32]> = head_cells.iter().map(Vec::as_slice).collect();
    let head = hosvd(&head_refs, persons.len(), expressions.len(), ranks)?;
    let geometry = geometry_model(&neutrals, config.style_rank)?;
    times.decompose = t_dec.elapsed();
    progress(Progress {
        stage: Stage::Decompose,
        done: 1,
        total: 1,
    });

    let fps = dataset.sequences.iter().find_map(|s| s.fps).unwrap_or(30.0);
    let mut model = Model {
        persons: persons.clone(),
        expressions: expressions.clone(),
        topology: dataset.topology.clone(),
        config: config.clone(),
        kernel,
        motion,
        head,
        geometry,
        pivot: [pivot.x, pivot.y, pivot.z],
        timing: fitted.iter().map(|f| f.timing.clone()).collect(),
        frame_counts: cells
            .iter()
            .map(|&(p, e)| grid[p][e].frames.count)
            .collect(),
        fit: vec![FitError::default(); cells.len()],
        fps,
        cell_fps: cells.iter().map(|&(p, e)| grid[p][e].fps).collect(),
        units: dataset.units,
    };
    let glitches: Vec<usize> = fitted.iter().map(|f| f.glitches).collect();
    drop(fitted);

    // Stage 4: how well the model reproduces each training sequence.
    let t_eval = Instant::now();
    let errors = cells
        .iter()
        .map(|&(p, e)| reconstruction_error(&model, p, e, grid[p][e]))
        .collect::<Result<Vec<_>>>()?;
    model.fit.clone_from(&errors);
    times.evaluate = t_eval.elapsed();
    progress(Progress {
        stage: Stage::Evaluate,
        done: 1,
        total: 1,
    });
    times.total = start.elapsed();

    let sequences = cells
        .iter()
        .zip(errors)
        .zip(glitches)
        .map(|((&(p, e), error), glitches)| SequenceFit {
            person: persons[p].clone(),
            expression: expressions[e].clone(),
            frames: grid[p][e].frames.count,
            error,
            glitches,
        })
        .collect();
    Ok((model, TrainReport { times, sequences }))
}

/// The dataset's sequences as a persons x expressions grid; every cell must be filled once.
fn cell_grid<'a>(
    dataset: &'a Dataset,
    persons: &[String],
    expressions: &[String],
) -> Result<Vec<Vec<&'a Sequence>>> {
    if dataset.sequences.is_empty() {
        return Err(Error::Dataset(format!(
            "{}: no sequences to train on",
            dataset.root.display()
        )));
    }
    let mut missing = Vec::new();
    let mut grid = Vec::with_capacity(persons.len());
    for p in persons {
        let mut row = Vec::with_capacity(expressions.len());
        for e in expressions {
            let mut found = dataset
                .sequences
                .iter()
                .filter(|s| &s.person == p && &s.expression == e);
            match (found.next(), found.next()) {
                (Some(s), None) => row.push(s),
                (Some(a), Some(b)) => {
                    return Err(Error::Dataset(format!(
                        "two sequences for {p} / {e}: {} and {}",
                        a.source.display(),
                        b.source.display()
                    )));
                }
                (None, _) => missing.push(format!("{p}/{e}")),
            }
        }
        grid.push(row);
    }
    if !missing.is_empty() {
        return Err(Error::Dataset(format!(
            "{}: the person x expression grid has {} missing sequence(s): {}; every person needs every expression type",
            dataset.root.display(),
            missing.len(),
            missing.join(", ")
        )));
    }
    for s in &dataset.sequences {
        if s.frames.vertex_count != dataset.topology.vertex_count {
            return Err(Error::Dataset(format!(
                "{}: {} vertices, the topology has {}",
                s.source.display(),
                s.frames.vertex_count,
                dataset.topology.vertex_count
            )));
        }
        if s.frames.count < 3 {
            return Err(Error::Dataset(format!(
                "{}: {} frames, at least 3 are needed",
                s.source.display(),
                s.frames.count
            )));
        }
    }
    Ok(grid)
}

/// One training sequence after stages 1-2 (Eq. 1-6), with the thread time each took.
struct CellFit {
    /// GRBF coefficients, K x 3V.
    motion: Vec<f32>,
    world_from_canonical: Vec<Rigid>,
    timing: TimingCurve,
    glitches: usize,
    align: Duration,
    embed: Duration,
    map: Duration,
}

/// Head pose of every frame and motion ([`track`]) cleared of glitches ([`despike`]), phase
/// ([`phases`], Eq. 3) and GRBF coefficients (Eq. 6) of one sequence, given its person's
/// neutral face and its first-frame pose. The aligned motion lives only while its coefficients
/// are fitted.
fn fit_sequence(
    sequence: &Sequence,
    (neutral, first): (&[f32], &Rigid),
    kernel: &KernelSpace,
    neighbours: &Neighbours,
    config: &TrainConfig,
    stride: usize,
) -> Result<CellFit> {
    let t0 = Instant::now();
    let Track {
        mut motion,
        world_from_canonical,
    } = track(sequence, neutral, first, stride, config.align_iterations);
    let glitches = despike(&mut motion, sequence.frames.count, neighbours);
    let align = t0.elapsed();
    let t1 = Instant::now();
    let u = phases(
        &motion,
        sequence.frames.count,
        neutral.len(),
        config.phase_components,
    );
    let embed = t1.elapsed();
    let t2 = Instant::now();
    let coefficients = kernel
        .fit(&u, &motion, config.smoothing)
        .map_err(|e| match e {
            Error::Numeric(m) => Error::Numeric(format!("{}: {m}", sequence.source.display())),
            other => other,
        })?;
    let map = t2.elapsed();
    Ok(CellFit {
        motion: coefficients,
        world_from_canonical,
        timing: TimingCurve::new(&u),
        glitches,
        align,
        embed,
        map,
    })
}

fn centroid(positions: &[f32]) -> Vector3<f64> {
    let n = (positions.len() / 3).max(1) as f64;
    let mut c = Vector3::zeros();
    for p in positions.chunks_exact(3) {
        c += Vector3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]));
    }
    c / n
}
