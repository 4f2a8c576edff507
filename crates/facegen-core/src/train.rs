//! Training: read data in, fitted [`Model`] out. Runs the stages in the paper's order:
//! head motion ([`crate::align`]), embedding ([`crate::embed`]), mapping ([`crate::map`]),
//! decomposition ([`crate::decompose`], [`crate::geometry`], [`crate::head`]).
//!
//! Training reads its sequences through [`Sequences`]: a [`Dataset`](crate::Dataset) in memory
//! is borrowed, a [`DatasetFiles`](crate::read::DatasetFiles) folder is read one person's takes
//! at a time (their frames dropped once fitted) and each take once more when it is evaluated.
//! Peak memory is the coefficient tensor, the model and one person's takes, not the dataset.
//!
//! **Missing cells.** The persons need not all perform every expression type. A person's
//! neutral face comes from the sequences they did perform; the decomposition fills the motion
//! and head-motion cells they did not ([`crate::decompose::fill`], method
//! [`TrainConfig::fill`]); a filled cell `(p, e)` takes the mean timing curve of the persons who
//! performed `e`, and the frame count of a two-way multiplicative fit of the observed frame
//! counts (person `p`'s pace times type `e`'s length, least squares on their logarithms). The model marks each
//! cell observed or filled ([`Model::observed`]); training errors are measured on observed cells
//! only. Every person and every type needs a sequence, and the sequences must link them all
//! (the bipartite graph of persons and types whose edges are the sequences is connected):
//! otherwise the error names what is missing or the groups that nothing links.

use std::borrow::Cow;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use nalgebra::Vector3;

use crate::align::{
    Buffers, POSE_VERTICES, Rigid, Track, despike, onto_canonical, person_neutral, stride_for,
    track,
};
use crate::config::TrainConfig;
use crate::dataset::{MIN_FRAMES, Sequence, Sequences, Take, labels};
use crate::decompose::fill::{FillOptions, FillReport, additive_values, groups, hosvd_with_holes};
use crate::decompose::hosvd_in_place;
use crate::embed::{TimingCurve, phases};
use crate::evaluate::reconstruction_errors;
use crate::geometry::geometry_model;
use crate::head::{estimate_pivot, head_coefficients};
use crate::kernel::KernelSpace;
use crate::map::cell_metric;
use crate::memory;
use crate::mesh::{Neighbours, Topology};
use crate::model::{FitError, Model};
use crate::par::{Pool, prelude::*, threads};
use crate::spill::{CellTensor, MemoryBudget, TensorWriter};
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
    /// The stage running.
    pub stage: Stage,
    /// Units of the stage finished: sequences for [`Stage::Map`]; the other stages report
    /// once, `1` of `1`, when they end.
    pub done: usize,
    /// Units of the stage in all.
    pub total: usize,
}

/// Time spent per stage. Per-sequence stages run in parallel: their figures are thread time
/// summed over sequences (`*_cpu`); the others, and `total`, are wall-clock.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StageTimes {
    /// Reading the frames of every sequence where training reads them itself (a streamed
    /// [`Sequences`] such as [`DatasetFiles`](crate::read::DatasetFiles); next to nothing for
    /// a [`Dataset`](crate::Dataset) in memory, which is only borrowed), thread time.
    pub read_cpu: Duration,
    /// Neutral faces, head poses and glitch removal (Eq. 1-2), thread time.
    pub align_cpu: Duration,
    /// The embedding of every sequence (Eq. 3), thread time.
    pub embed_cpu: Duration,
    /// The GRBF fits of every sequence (Eq. 4-6), thread time.
    pub map_cpu: Duration,
    /// The decompositions of motion, head motion and geometry (Eq. 7, 10-13), wall-clock.
    pub decompose: Duration,
    /// The reconstruction errors of the training sequences, wall-clock.
    pub evaluate: Duration,
    /// The whole of training, wall-clock.
    pub total: Duration,
    /// The process's peak resident memory at the end of training, in bytes, where the system
    /// says (Linux: `VmHWM` of `/proc/self/status`); `None` elsewhere.
    pub peak_rss_bytes: Option<u64>,
}

/// What training measured, beside the model ([`train_with`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TrainReport {
    /// Time spent in each stage.
    pub times: StageTimes,
    /// Reconstruction error of each training sequence (world coordinates, head motion
    /// included), in the data's units; filled cells have no sequence and are not listed.
    pub sequences: Vec<SequenceFit>,
    /// The cells that had no sequence and how they were filled (`None`: the grid was
    /// complete).
    pub filled: Option<FilledCells>,
    /// What trained but deserves a look, one line each naming the person and expression (a
    /// sequence without motion).
    pub warnings: Vec<String>,
    /// The folder the coefficient tensor was spilled to, where it took more than half of
    /// [`TrainConfig::memory`] (`None`: it was held in memory).
    pub spilled_to: Option<PathBuf>,
}

/// How closely the model reproduces one training sequence.
#[derive(Clone, Debug, PartialEq)]
pub struct SequenceFit {
    /// The sequence's person.
    pub person: String,
    /// The sequence's expression type.
    pub expression: String,
    /// Its frame count.
    pub frames: usize,
    /// The model's synthesis of its cell against it, world coordinates, head motion included,
    /// data units ([`Model::reconstruction_error`]).
    pub error: FitError,
    /// (frame, vertex) positions found thrown off the surface by the tracker and put back
    /// before the embedding and the mapping saw them.
    pub glitches: usize,
}

/// The cells of the grid that had no sequence, filled by the decomposition.
#[derive(Clone, Debug, PartialEq)]
pub struct FilledCells {
    /// `(person, expression)` of each filled cell, in cell order.
    pub cells: Vec<(String, String)>,
    /// How the motion tensor was filled.
    pub motion: FillReport,
    /// How the head-motion tensor was filled.
    pub head: FillReport,
}

/// Trains a model with `config` on every sequence of `dataset`.
///
/// ```
/// use facegen_demo::{DemoConfig, demo_dataset};
/// use facegen_core::{TrainConfig, train};
///
/// let data = demo_dataset(&DemoConfig::default()); // or read::read_dataset(path)?
/// let model = train(&data, &TrainConfig::default().with_centers(12))?;
/// assert_eq!(model.persons(), data.persons());
/// assert!(model.fit_error(0, 0).mean < 0.05); // centimetres, the demo data's units
/// # Ok::<(), facegen_core::Error>(())
/// ```
///
/// # Errors
/// [`Error::Config`] for a configuration [`TrainConfig::validate`] refuses,
/// [`Error::Dataset`] for sequences that do not form a trainable grid (the message names what
/// is missing), [`Error::Numeric`] where a decomposition fails.
pub fn train(dataset: &dyn Sequences, config: &TrainConfig) -> Result<Model> {
    train_with(dataset, config, &|_| {}).map(|(m, _)| m)
}

/// [`train()`] with progress reports (`progress` is called from the training threads) and a
/// report of timings and training errors.
///
/// ```
/// use std::sync::atomic::{AtomicUsize, Ordering};
///
/// use facegen_demo::{DemoConfig, demo_dataset};
/// use facegen_core::{Stage, TrainConfig, train_with};
///
/// let data = demo_dataset(&DemoConfig::default());
/// let mapped = AtomicUsize::new(0);
/// let (model, report) = train_with(&data, &TrainConfig::default(), &|p| {
///     if p.stage == Stage::Map {
///         mapped.fetch_max(p.done, Ordering::Relaxed);
///     }
/// })?;
/// assert_eq!(mapped.into_inner(), data.sequences.len());
/// assert_eq!(report.sequences.len(), data.sequences.len());
/// assert!(report.filled.is_none() && report.warnings.is_empty());
/// # let _ = model;
/// # Ok::<(), facegen_core::Error>(())
/// ```
pub fn train_with(
    dataset: &dyn Sequences,
    config: &TrainConfig,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<(Model, TrainReport)> {
    let start = Instant::now();
    config.validate()?;
    let (persons, expressions) = labels(&dataset.takes());
    let grid = cell_grid(dataset, &persons, &expressions)?;
    let kernel = config.kernel_space();
    // One reading of the memory available for every decision of this run.
    let budget = config.memory.resolved();
    check_tensor_fits(&grid, &kernel, &budget)?;
    let mut times = StageTimes::default();
    let mut fits = fit_grid(&grid, &kernel, config, progress, &mut times, Some(&budget))?;
    let spilled_to = fits
        .tensor
        .as_ref()
        .and_then(|t| t.spilled_to())
        .map(Path::to_path_buf);

    let t_dec = Instant::now();
    let fps = grid.takes.iter().find_map(|t| t.fps).unwrap_or(30.0);
    let (mut model, filled) = assemble(&grid, &mut fits, kernel, config, fps)?;
    let glitches: Vec<usize> = fits
        .cells
        .iter()
        .map(|f| f.as_ref().map_or(0, |f| f.glitches))
        .collect();
    let warnings = motionless_warnings(&grid, &fits);
    model.units = dataset.units();
    model.cell_fps = cell_rates(&grid);
    times.decompose = t_dec.elapsed();
    progress(Progress {
        stage: Stage::Decompose,
        done: 1,
        total: 1,
    });

    // Stage 4: how well the model reproduces each training sequence (filled cells have none).
    let t_eval = Instant::now();
    let observed: Vec<usize> = (0..grid.cells.len())
        .filter(|&c| grid.cells[c].is_some())
        .collect();
    let x = grid.expressions.len();
    let cells: Vec<(usize, usize)> = observed.iter().map(|&c| (c / x, c % x)).collect();
    // Where the decomposition reproduces its cells, they are the fitted coefficients.
    let fitted: Option<Vec<&[f32]>> = model
        .motion
        .is_exact()
        .then(|| observed.iter().map(|&c| fits.motion(c)).collect())
        .flatten();
    let read = Mutex::new(Duration::ZERO);
    let errors = reconstruction_errors(
        &model,
        &cells,
        &|i| timed(&read, || grid.sequence(observed[i])),
        fitted.as_deref(),
    )?;
    times.read_cpu += read
        .into_inner()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    drop(fitted);
    drop(fits);
    for (&c, e) in observed.iter().zip(&errors) {
        model.fit[c] = *e;
    }
    times.evaluate = t_eval.elapsed();
    progress(Progress {
        stage: Stage::Evaluate,
        done: 1,
        total: 1,
    });
    times.total = start.elapsed();
    times.peak_rss_bytes = memory::peak_resident();

    let sequences = observed
        .iter()
        .zip(errors)
        .map(|(&c, error)| SequenceFit {
            person: grid.persons[c / x].clone(),
            expression: grid.expressions[c % x].clone(),
            frames: grid.take(c).map_or(0, |t| t.frames),
            error,
            glitches: glitches[c],
        })
        .collect();
    Ok((
        model,
        TrainReport {
            times,
            sequences,
            filled,
            warnings,
            spilled_to,
        },
    ))
}

/// Stages 1-2 of a whole dataset, kept so that models of subsets of its persons need only
/// stage 3 ([`FittedGrid::train_without`]): leave-one-person-out cross-validation fits each take
/// once, not once per fold.
pub(crate) struct FittedGrid<'a> {
    grid: Grid<'a>,
    fits: Fits,
    kernel: KernelSpace,
    config: TrainConfig,
}

impl<'a> FittedGrid<'a> {
    /// Every take of `dataset` fitted ([`fit_grid`]), its coefficients kept per cell.
    pub(crate) fn new(dataset: &'a dyn Sequences, config: &TrainConfig) -> Result<Self> {
        config.validate()?;
        let (persons, expressions) = labels(&dataset.takes());
        let grid = cell_grid(dataset, &persons, &expressions)?;
        let kernel = config.kernel_space();
        let fits = fit_grid(
            &grid,
            &kernel,
            config,
            &|_| {},
            &mut StageTimes::default(),
            None,
        )?;
        Ok(Self {
            grid,
            fits,
            kernel,
            config: config.clone(),
        })
    }

    /// The model that [`train`] gives on the dataset without the persons named in `held`,
    /// from the kept fits (stage 3; the training errors of stage 4 are not measured and stay
    /// zero). A person's fits depend only on their own takes and the canonical frame, person
    /// 0's neutral face: where person 0 is not held out this is the model `train` gives; where
    /// they are, the model keeps their frame (`train` would take the next person's), a choice
    /// of coordinates.
    pub(crate) fn train_without(&mut self, held: &[String]) -> Result<Model> {
        let full = &self.grid;
        let kept: Vec<Take> = full
            .takes
            .iter()
            .filter(|t| !held.contains(&t.person))
            .cloned()
            .collect();
        let (persons, expressions) = labels(&kept);
        // A kept take's labels are the whole grid's.
        let index = |labels: &[String], name: &String| {
            labels
                .iter()
                .position(|l| l == name)
                .expect("a label of the whole grid")
        };
        let fx = full.expressions.len();
        // Per cell of the fold's grid, in order: its cell in the whole grid.
        let of_full: Vec<usize> = persons
            .iter()
            .flat_map(|p| expressions.iter().map(move |e| (p, e)))
            .map(|(p, e)| index(&full.persons, p) * fx + index(&full.expressions, e))
            .collect();
        let grid = Grid {
            persons,
            expressions,
            cells: of_full.iter().map(|&c| full.cells[c]).collect(),
            takes: full.takes.clone(),
            data: full.data,
            topology: full.topology,
            root: full.root.clone(),
        };
        grid.check_trainable()?;
        // As `train` does: a complete grid's coefficients gathered into one tensor (copied, as
        // its decomposition uses the buffer up).
        let tensor = if grid.cells.iter().all(Option::is_some) {
            let budget = self.config.memory.resolved();
            let dim = self.kernel.len() * 3 * grid.topology.vertex_count;
            let mut t = TensorWriter::new(grid.cells.len(), dim, &budget)?;
            for &c in &of_full {
                t.push(
                    self.fits
                        .motion(c)
                        .expect("an observed cell's coefficients"),
                )?;
            }
            Some(t.finish()?)
        } else {
            None
        };
        let mut fits = Fits {
            canonical: self.fits.canonical.clone(),
            neutrals: grid
                .persons
                .iter()
                .map(|p| self.fits.neutrals[index(&full.persons, p)].clone())
                .collect(),
            // Moved out for stage 3 and back afterwards, not copied.
            cells: of_full.iter().map(|&c| self.fits.cells[c].take()).collect(),
            tensor,
            firsts: of_full.iter().map(|&c| self.fits.firsts[c]).collect(),
        };
        let fps = kept.iter().find_map(|t| t.fps).unwrap_or(30.0);
        let assembled = assemble(&grid, &mut fits, self.kernel.clone(), &self.config, fps);
        for (&c, fit) in of_full.iter().zip(fits.cells) {
            self.fits.cells[c] = fit;
        }
        let (mut model, _) = assembled?;
        model.units = grid.data.units();
        model.cell_fps = cell_rates(&grid);
        Ok(model)
    }
}

/// One warning per sequence without motion (it trains, but teaches the model nothing).
fn motionless_warnings(grid: &Grid<'_>, fits: &Fits) -> Vec<String> {
    grid.cells
        .iter()
        .zip(&fits.cells)
        .enumerate()
        .filter_map(|(c, (s, f))| Some((c, grid.takes.get((*s)?)?, f.as_ref()?)))
        .filter(|(_, _, f)| f.motionless)
        .map(|(c, s, _)| {
            format!(
                "{} ({}) has no motion: after head alignment every frame equals the first within \
                 float noise, so it teaches the model nothing about the expression",
                grid.name(c),
                s.source.display()
            )
        })
        .collect()
}

/// The dataset's sequences as a persons x expressions grid (cell `p * X + e`, holding the index
/// of its sequence among the dataset's takes), `None` where a person did not perform an
/// expression. Frames are read from the dataset when a stage asks ([`Grid::sequence`]).
pub(crate) struct Grid<'a> {
    pub persons: Vec<String>,
    pub expressions: Vec<String>,
    pub cells: Vec<Option<usize>>,
    pub takes: Cow<'a, [Take]>,
    pub data: &'a dyn Sequences,
    pub topology: &'a Topology,
    /// The dataset's folder (for messages).
    pub root: PathBuf,
}

impl<'a> Grid<'a> {
    /// Which cells have a sequence.
    pub fn observed(&self) -> Vec<bool> {
        self.cells.iter().map(Option::is_some).collect()
    }

    /// The take of cell `c`, where it has a sequence.
    pub fn take(&self, c: usize) -> Option<&Take> {
        self.takes.get(self.cells[c]?)
    }

    /// Cell `c`'s sequence with its frames (read now where the dataset streams).
    pub fn sequence(&self, c: usize) -> Result<Cow<'a, Sequence>> {
        self.data.sequence(self.index(c)?)
    }

    /// Cell `c`'s first frame ([`Sequences::first_frame`]).
    pub fn first_frame(&self, c: usize) -> Result<Vec<f32>> {
        self.data.first_frame(self.index(c)?)
    }

    /// The index in [`Grid::data`] of cell `c`'s sequence.
    fn index(&self, c: usize) -> Result<usize> {
        self.cells[c]
            .ok_or_else(|| Error::Numeric(format!("cell {} has no sequence", self.name(c))))
    }

    /// Person `p`'s observed cells, in expression order.
    pub fn row(&self, p: usize) -> Vec<usize> {
        let x = self.expressions.len();
        (p * x..(p + 1) * x)
            .filter(|&c| self.cells[c].is_some())
            .collect()
    }

    /// The same grid without cell `c`.
    pub fn without(&self, c: usize) -> Self {
        let mut cells = self.cells.clone();
        cells[c] = None;
        Self {
            persons: self.persons.clone(),
            expressions: self.expressions.clone(),
            cells,
            takes: self.takes.clone(),
            data: self.data,
            topology: self.topology,
            root: self.root.clone(),
        }
    }

    /// `person/expression` of cell `c`.
    pub fn name(&self, c: usize) -> String {
        let x = self.expressions.len();
        format!("{}/{}", self.persons[c / x], self.expressions[c % x])
    }

    /// Checks that the grid can be trained: every person and every expression type has a
    /// sequence, and the sequences link them all (otherwise nothing relates one group's style
    /// or expression to another's, and the missing cells cannot be filled).
    pub fn check_trainable(&self) -> Result<()> {
        let (persons, expressions) = (self.persons.len(), self.expressions.len());
        let observed = self.observed();
        let root = self.root.display();
        let groups = groups(&observed, persons, expressions);
        let lonely_persons: Vec<&str> = groups
            .iter()
            .filter(|g| g.1.is_empty())
            .flat_map(|g| g.0.iter().map(|&p| self.persons[p].as_str()))
            .collect();
        if !lonely_persons.is_empty() {
            return Err(Error::Dataset(format!(
                "{root}: no sequence of {} is left to train on; every person needs at least one",
                lonely_persons.join(", ")
            )));
        }
        let lonely_expressions: Vec<&str> = groups
            .iter()
            .filter(|g| g.0.is_empty())
            .flat_map(|g| g.1.iter().map(|&e| self.expressions[e].as_str()))
            .collect();
        if !lonely_expressions.is_empty() {
            return Err(Error::Dataset(format!(
                "{root}: no sequence of expression {} is left to train on; every expression type needs at least one",
                lonely_expressions.join(", ")
            )));
        }
        if groups.len() > 1 {
            let described: Vec<String> = groups
                .iter()
                .map(|(ps, es)| {
                    let names = |idx: &[usize], labels: &[String]| {
                        idx.iter()
                            .map(|&i| labels[i].as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    };
                    format!(
                        "{{{}}} x {{{}}}",
                        names(ps, &self.persons),
                        names(es, &self.expressions)
                    )
                })
                .collect();
            return Err(Error::Dataset(format!(
                "{root}: the sequences fall into {} groups that share no person and no expression type, \
                 so nothing links their styles and expressions: {}; add a sequence of a person of one group \
                 performing an expression of another",
                groups.len(),
                described.join("; ")
            )));
        }
        Ok(())
    }
}

/// The dataset's sequences in a grid over `persons` x `expressions` (labels of the dataset):
/// at most one sequence per cell, every sequence on the topology with enough frames, and a
/// grid that can be trained ([`Grid::check_trainable`]).
pub(crate) fn cell_grid<'a>(
    dataset: &'a dyn Sequences,
    persons: &[String],
    expressions: &[String],
) -> Result<Grid<'a>> {
    let takes = dataset.takes();
    let root = dataset.root();
    if takes.is_empty() {
        return Err(Error::Dataset(format!(
            "{}: no sequences to train on",
            root.display()
        )));
    }
    let mut cells = Vec::with_capacity(persons.len() * expressions.len());
    for p in persons {
        for e in expressions {
            let mut found = takes
                .iter()
                .enumerate()
                .filter(|(_, t)| &t.person == p && &t.expression == e);
            match (found.next(), found.next()) {
                (Some((_, a)), Some((_, b))) => {
                    return Err(Error::Dataset(format!(
                        "two sequences for {p} / {e}: {} and {}",
                        a.source.display(),
                        b.source.display()
                    )));
                }
                (found, _) => cells.push(found.map(|(i, _)| i)),
            }
        }
    }
    let topology = dataset.topology();
    for t in takes.iter() {
        if t.vertices != topology.vertex_count {
            return Err(Error::Dataset(format!(
                "{}: {} vertices, the topology has {}",
                t.source.display(),
                t.vertices,
                topology.vertex_count
            )));
        }
        if t.frames < MIN_FRAMES {
            return Err(Error::Dataset(format!(
                "{}: {} frames, at least {MIN_FRAMES} are needed",
                t.source.display(),
                t.frames
            )));
        }
    }
    let grid = Grid {
        persons: persons.to_vec(),
        expressions: expressions.to_vec(),
        cells,
        takes,
        data: dataset,
        topology,
        root: root.to_path_buf(),
    };
    grid.check_trainable()?;
    Ok(grid)
}

/// `f()`, its thread time added to `total`.
fn timed<T>(total: &Mutex<Duration>, f: impl FnOnce() -> T) -> T {
    let t = Instant::now();
    let out = f();
    *total
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner) += t.elapsed();
    out
}

/// The coefficient tensor is held from the first take to the decomposition: in memory or, for a
/// complete grid past half the memory budget, in a file (`spill`). A tensor that must stay in
/// memory and does not fit is refused here, not after hours of fitting.
fn check_tensor_fits(grid: &Grid<'_>, kernel: &KernelSpace, budget: &MemoryBudget) -> Result<()> {
    let sequences = grid.cells.iter().flatten().count();
    let counts = [sequences, kernel.len(), 3 * grid.topology.vertex_count];
    let bytes = counts
        .iter()
        .try_fold(4_u64, |a, &b| a.checked_mul(b as u64));
    if sequences == grid.cells.len() && bytes.is_none_or(|b| budget.spills(b)) {
        return Ok(());
    }
    memory::check(
        &format!(
            "the motion coefficients of {sequences} sequences (sequences x terms x 3V floats)"
        ),
        &counts,
        4,
    )
    .map(drop)
    .map_err(Error::Config)
}

/// Stages 1-2 of every observed cell.
pub(crate) struct Fits {
    /// The canonical frame's face (person 0's neutral face, in its own frame).
    pub canonical: Vec<f32>,
    /// Each person's neutral face in the canonical frame.
    pub neutrals: Vec<Vec<f32>>,
    /// Per cell; `None` where the grid has no sequence.
    pub cells: Vec<Option<CellFit>>,
    /// Every cell's motion coefficients in one buffer (cell `c` at `c * dim`), where
    /// [`fit_grid`] gathered them (a complete grid, asked to): the cells' own `motion` is
    /// then empty. In memory, the motion decomposition builds its basis in this buffer;
    /// past half of [`TrainConfig::memory`], it is a file ([`crate::spill`]).
    pub tensor: Option<CellTensor>,
    /// Per cell: `canonical_from_world` of the sequence's first frame (the warm start of its
    /// track); `None` where the grid has no sequence.
    pub firsts: Vec<Option<Rigid>>,
}

/// Stages 1-2 of every person: their neutral face in the canonical frame (person 0's, stage 1)
/// and per observed sequence its head pose, motion, phase and GRBF coefficients (stage 2).
///
/// Person 0's neutral face comes first, as it is the canonical frame; everything else depends
/// only on it. Then groups of consecutive persons, each large enough to keep every core busy
/// ([`GROUP_TAKES`] takes per core, or one person): their neutral faces from their first frames,
/// then all their takes at once, each read, fitted and dropped. What stays is their
/// coefficients. With `gather` (the memory budget it is held within) and a complete grid the
/// coefficients go into one buffer ([`Fits::tensor`]): in memory, each fit writes its own
/// cell of it; in a spill file, each group's are written as it is done.
pub(crate) fn fit_grid(
    grid: &Grid<'_>,
    kernel: &KernelSpace,
    config: &TrainConfig,
    progress: &(dyn Fn(Progress) + Sync),
    times: &mut StageTimes,
    gather: Option<&MemoryBudget>,
) -> Result<Fits> {
    let persons = grid.persons.len();
    let observed = grid.cells.iter().flatten().count();
    let gather = gather.filter(|_| observed == grid.cells.len());
    let dim = kernel.len() * 3 * grid.topology.vertex_count;
    let mut tensor = gather
        .map(|budget| TensorWriter::new(observed, dim, budget))
        .transpose()?;
    let mut cells: Vec<Option<CellFit>> = (0..grid.cells.len()).map(|_| None).collect();
    let mut firsts: Vec<Option<Rigid>> = vec![None; grid.cells.len()];
    let mut neutrals = Vec::with_capacity(persons);
    let done = Mutex::new(0_usize);
    let counted = || {
        let mut d = done
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        *d += 1;
        progress(Progress {
            stage: Stage::Map,
            done: *d,
            total: observed,
        });
    };
    let buffers = Pool::new();
    let neighbours = grid.topology.neighbours();
    let mut first = if persons > 0 {
        Some(neutral_of(grid, 0, None, config)?)
    } else {
        None
    };
    let canonical = first.as_ref().map(|n| n.own.clone()).unwrap_or_default();
    progress(Progress {
        stage: Stage::Align,
        done: 1,
        total: 1,
    });
    let mut start = 0;
    while start < persons {
        let mut end = start + 1;
        let mut takes = grid.row(start).len();
        while end < persons && takes < GROUP_TAKES * threads() {
            takes += grid.row(end).len();
            end += 1;
        }
        // Person 0's neutral face is there already (the first group only).
        let mut group: Vec<PersonNeutral> = first.take().into_iter().collect();
        group.extend(
            (start.max(1)..end)
                .into_par_iter()
                .map(|p| neutral_of(grid, p, Some(&canonical), config))
                .collect::<Result<Vec<_>>>()?,
        );
        // Cells come in order (person-major, every cell observed): in memory, the group's
        // fits write their coefficients into the tensor itself.
        let group_takes = group.iter().map(|n| n.firsts.len()).sum();
        let slots: Vec<Option<&mut [f32]>> =
            match tensor.as_mut().and_then(|t| t.slots(group_takes, dim)) {
                Some(slots) => slots.map(Some).collect(),
                None => (0..group_takes).map(|_| None).collect(),
            };
        let fitted = fit_takes(
            grid,
            &group,
            (kernel, config),
            (&neighbours, &buffers),
            slots,
            &counted,
        )?;
        for (mut f, &(c, pose)) in fitted.into_iter().zip(group.iter().flat_map(|n| &n.firsts)) {
            times.align_cpu += f.align;
            times.embed_cpu += f.embed;
            times.map_cpu += f.map;
            times.read_cpu += f.read;
            if let Some(t) = &mut tensor
                && !f.motion.is_empty()
            {
                t.push(&std::mem::take(&mut f.motion))?;
            }
            cells[c] = Some(f);
            firsts[c] = Some(pose);
        }
        for person in group {
            times.read_cpu += person.read;
            times.align_cpu += person.align;
            neutrals.push(person.canonical);
        }
        start = end;
    }
    Ok(Fits {
        canonical,
        neutrals,
        cells,
        tensor: tensor.map(TensorWriter::finish).transpose()?,
        firsts,
    })
}

/// Takes per core that a group of persons in [`fit_grid`] gathers before its takes are fitted:
/// enough that the last ones leave few cores idle, few enough that their coefficients are a
/// small share of memory.
const GROUP_TAKES: usize = 4;

impl Fits {
    /// Cell `c`'s motion coefficients (K x 3V), from the gathered tensor or the cell's fit;
    /// `None` where the cell has no sequence, or where its coefficients are no longer in
    /// memory (spilled to a file, or gone into the basis).
    pub fn motion(&self, c: usize) -> Option<&[f32]> {
        let fit = self.cells[c].as_ref()?;
        match &self.tensor {
            Some(t) => {
                let t = t.in_memory()?;
                let dim = t.len() / self.cells.len();
                Some(&t[c * dim..(c + 1) * dim])
            }
            None => (!fit.motion.is_empty()).then_some(fit.motion.as_slice()),
        }
    }
}

/// A person's neutral face (canonical frame) and the fits of their sequences, `(cell, fit)`.
pub(crate) type PersonFits = (Vec<f32>, Vec<(usize, CellFit)>);

/// Stages 1-2 again for person `p` of `grid` alone, onto an existing `canonical` face: their
/// neutral face in the canonical frame and the fits of their sequences (`(cell, fit)`). Every
/// other person's fits do not depend on `p`'s sequences, so a grid that differs from a fitted
/// one only in row `p` needs only this.
pub(crate) fn refit_person(
    grid: &Grid<'_>,
    p: usize,
    canonical: &[f32],
    kernel: &KernelSpace,
    config: &TrainConfig,
) -> Result<PersonFits> {
    let person = [neutral_of(grid, p, Some(canonical), config)?];
    let neighbours = grid.topology.neighbours();
    let takes = person[0].firsts.len();
    let fits = fit_takes(
        grid,
        &person,
        (kernel, config),
        (&neighbours, &Pool::new()),
        (0..takes).map(|_| None).collect(),
        &|| {},
    )?;
    let [person] = person;
    let cells = person.firsts.iter().map(|&(c, _)| c).zip(fits).collect();
    Ok((person.canonical, cells))
}

/// A person's neutral face for stages 1-2 ([`neutral_of`]).
struct PersonNeutral {
    /// In their own first take's frame (the canonical face, for person 0).
    own: Vec<f32>,
    /// In the canonical frame.
    canonical: Vec<f32>,
    /// Per observed cell of their row, in order: the cell and its first frame's
    /// `canonical_from_world`.
    firsts: Vec<(usize, Rigid)>,
    /// Thread time reading the first frames, and wall time finding the neutral face.
    read: Duration,
    align: Duration,
}

/// Person `p`'s neutral face from each sequence's first frame (read alone where the data
/// streams), moved onto `canonical` (`None`: their own neutral face is the canonical one).
fn neutral_of(
    grid: &Grid<'_>,
    p: usize,
    canonical: Option<&[f32]>,
    config: &TrainConfig,
) -> Result<PersonNeutral> {
    let stride = stride_for(grid.topology.vertex_count, POSE_VERTICES);
    let iters = config.align_iterations;
    let row = grid.row(p);
    let read = Mutex::new(Duration::ZERO);
    let ends: Vec<Vec<f32>> = row
        .par_iter()
        .map(|&c| timed(&read, || grid.first_frame(c)))
        .collect::<Result<_>>()?;
    let t_align = Instant::now();
    let ends: Vec<&[f32]> = ends.iter().map(Vec::as_slice).collect();
    let (own, poses) = person_neutral(&ends, stride, iters);
    let (neutral, firsts) = onto_canonical(&own, &poses, canonical.unwrap_or(&own), stride, iters);
    Ok(PersonNeutral {
        canonical: neutral,
        own,
        firsts: row.into_iter().zip(firsts).collect(),
        read: read
            .into_inner()
            .unwrap_or_else(std::sync::PoisonError::into_inner),
        align: t_align.elapsed(),
    })
}

/// Every take of `persons` read, fitted ([`fit_sequence`]) and dropped, all at once, in the
/// persons' order and each row's (`fitted` is called after each). A take's coefficients go
/// into its slot where it has one (the fit's `motion` is then empty).
fn fit_takes(
    grid: &Grid<'_>,
    persons: &[PersonNeutral],
    (kernel, config): (&KernelSpace, &TrainConfig),
    (neighbours, buffers): (&Neighbours, &Pool<Buffers>),
    slots: Vec<Option<&mut [f32]>>,
    fitted: &(dyn Fn() + Sync),
) -> Result<Vec<CellFit>> {
    let stride = stride_for(grid.topology.vertex_count, POSE_VERTICES);
    let takes: Vec<(&[f32], usize, &Rigid)> = persons
        .iter()
        .flat_map(|n| {
            n.firsts
                .iter()
                .map(|(c, first)| (n.canonical.as_slice(), *c, first))
        })
        .collect();
    takes
        .into_par_iter()
        .zip(slots)
        .map(|((neutral, c, first), slot)| {
            let t_read = Instant::now();
            let sequence = grid.sequence(c)?;
            let read = t_read.elapsed();
            let mut fit = buffers.with(|buffers| {
                fit_sequence(
                    &sequence,
                    (neutral, first),
                    (kernel, neighbours),
                    config,
                    stride,
                    buffers,
                    slot,
                )
            })?;
            fit.read = read;
            fitted();
            Ok(fit)
        })
        .collect()
}

/// Stage 3: head-pose tracks about one pivot, the three decompositions (filling the cells
/// without a sequence), timing curves and frame counts: the model, with a zero fit error per
/// cell (stage 4 measures it). A gathered tensor ([`Fits::tensor`]) is decomposed in place:
/// it is gone afterwards unless the decomposition is exact.
fn assemble(
    grid: &Grid<'_>,
    all: &mut Fits,
    kernel: KernelSpace,
    config: &TrainConfig,
    fps: f32,
) -> Result<(Model, Option<FilledCells>)> {
    let (persons, x) = (grid.persons.len(), grid.expressions.len());
    let ranks = config.ranks();
    let metric = cell_metric(&kernel);
    let fill = FillOptions {
        method: config.fill,
        ranks: config.fill_ranks,
        metric: Some(&metric),
    };
    let (motion, motion_fill) = if let Some(tensor) = all.tensor.take() {
        let dim = kernel.len() * 3 * grid.topology.vertex_count;
        let (tucker, back) = hosvd_in_place(tensor, dim, persons, x, ranks, Some(&metric))?;
        all.tensor = back;
        (tucker, FillReport::complete(config.fill, persons, x))
    } else {
        let refs: Vec<Option<&[f32]>> = (0..grid.cells.len()).map(|c| all.motion(c)).collect();
        hosvd_with_holes(&refs, persons, x, ranks, &fill)?
    };
    let fits: Vec<Option<&CellFit>> = all.cells.iter().map(Option::as_ref).collect();
    let canonical = &all.canonical;
    let all_poses: Vec<Rigid> = fits
        .iter()
        .flatten()
        .flat_map(|f| f.world_from_canonical.iter().copied())
        .collect();
    let pivot = estimate_pivot(&all_poses, centroid(canonical));
    // The head keeps moving while the face holds still, so its track is mapped at normalized
    // time rather than at the face's phase.
    let head_cells: Vec<Option<Vec<f32>>> = fits
        .iter()
        .map(|f| {
            f.map(|f| {
                head_coefficients(
                    &f.world_from_canonical,
                    pivot,
                    &kernel,
                    config.head_smoothing,
                )
            })
            .transpose()
        })
        .collect::<Result<_>>()?;
    let head_refs: Vec<Option<&[f32]>> = head_cells.iter().map(Option::as_deref).collect();
    let (head, head_fill) = hosvd_with_holes(&head_refs, persons, x, config.head_ranks(), &fill)?;
    let geometry = geometry_model(&all.neutrals, config.style_rank)?;

    let observed = grid.observed();
    let (timing, frame_counts) = timing_and_frames(grid, &fits);
    let filled = (!motion_fill.filled.is_empty()).then(|| FilledCells {
        cells: motion_fill
            .filled
            .iter()
            .map(|&c| (grid.persons[c / x].clone(), grid.expressions[c % x].clone()))
            .collect(),
        motion: motion_fill,
        head: head_fill,
    });
    let model = Model {
        persons: grid.persons.clone(),
        expressions: grid.expressions.clone(),
        topology: grid.topology.clone(),
        config: config.clone(),
        kernel,
        motion,
        head,
        geometry,
        pivot: [pivot.x, pivot.y, pivot.z],
        timing,
        frame_counts,
        fit: vec![FitError::default(); observed.len()],
        observed,
        fps,
        cell_fps: vec![None; grid.cells.len()],
        units: None,
    };
    Ok((model, filled))
}

/// Per cell: an observed sequence's own timing curve and frame count; a filled cell `(p, e)`
/// takes the mean timing curve of the persons who performed `e` (sampled at the longest
/// sequence's frame count) and the frame count of a two-way multiplicative fit
/// `n(p, e) = exp(a_p + b_e)`, least squares on the log frame counts of the observed cells (a
/// person's pace times a type's length; [`additive_values`]).
fn timing_and_frames(grid: &Grid<'_>, fits: &[Option<&CellFit>]) -> (Vec<TimingCurve>, Vec<usize>) {
    let (persons, x) = (grid.persons.len(), grid.expressions.len());
    let frames = |c: usize| grid.take(c).map(|t| t.frames);
    let samples = (0..grid.cells.len()).filter_map(frames).max().unwrap_or(2);
    let logs: Vec<Option<f64>> = (0..grid.cells.len())
        .map(|c| frames(c).map(|n| (n as f64).ln()))
        .collect();
    let fitted = additive_values(&logs, persons, x);
    (0..grid.cells.len())
        .map(|c| {
            if let (Some(f), Some(n)) = (fits[c], frames(c)) {
                return (f.timing.clone(), n);
            }
            let e = c % x;
            let curves: Vec<(&TimingCurve, f64)> = (0..persons)
                .filter_map(|q| Some((&fits[q * x + e]?.timing, 1.0)))
                .collect();
            let n = fitted[c].exp().round() as usize;
            (TimingCurve::blend(&curves, samples), n.max(MIN_FRAMES))
        })
        .unzip()
}

/// One training sequence after stages 1-2 (Eq. 1-6), with the thread time each took.
pub(crate) struct CellFit {
    /// GRBF coefficients, K x 3V.
    pub motion: Vec<f32>,
    world_from_canonical: Vec<Rigid>,
    timing: TimingCurve,
    /// (frame, vertex) values replaced as tracker glitches ([`despike`]).
    glitches: usize,
    /// Whether every aligned frame equals the first within float noise ([`motionless`]).
    motionless: bool,
    /// Thread time of each stage, reading the take included.
    read: Duration,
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
    (kernel, neighbours): (&KernelSpace, &Neighbours),
    config: &TrainConfig,
    stride: usize,
    buffers: &mut Buffers,
    slot: Option<&mut [f32]>,
) -> Result<CellFit> {
    let t0 = Instant::now();
    let Track {
        mut motion,
        world_from_canonical,
    } = track(
        sequence,
        neutral,
        first,
        (stride, config.align_iterations),
        buffers,
    );
    let motionless = motionless(&motion, neutral);
    let glitches = despike(&mut motion, sequence.frames.count, neighbours, buffers);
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
    // Into the slot where there is one; otherwise the fit's own buffer.
    let own = match slot {
        Some(out) => kernel
            .fit_into(&u, &motion, config.smoothing, out)
            .map(|()| Vec::new()),
        None => kernel.fit(&u, &motion, config.smoothing),
    }
    .map_err(|e| match e {
        Error::Numeric(m) => Error::Numeric(format!("{}: {m}", sequence.source.display())),
        other => other,
    })?;
    let map = t2.elapsed();
    buffers.recycle(motion);
    Ok(CellFit {
        motion: own,
        world_from_canonical,
        timing: TimingCurve::new(&u),
        glitches,
        motionless,
        read: Duration::ZERO,
        align,
        embed,
        map,
    })
}

/// Each cell's stated frame rate: its sequence's, and for a filled cell its person's where
/// their sequences agree on one (`None` where nothing says).
fn cell_rates(grid: &Grid<'_>) -> Vec<Option<f32>> {
    let x = grid.expressions.len();
    (0..grid.cells.len())
        .map(|c| {
            if let Some(t) = grid.take(c) {
                return t.fps;
            }
            let mut rates = grid
                .row(c / x)
                .into_iter()
                .filter_map(|c| grid.take(c))
                .map(|t| t.fps);
            let first = rates.next().flatten();
            rates.all(|r| r == first).then_some(first).flatten()
        })
        .collect()
}

fn centroid(positions: &[f32]) -> Vector3<f64> {
    let n = (positions.len() / 3).max(1) as f64;
    let mut c = Vector3::zeros();
    for p in positions.chunks_exact(3) {
        c += Vector3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]));
    }
    c / n
}

/// Whether aligned `motion` (frames x 3V, [`Track`]) has no motion at all: every frame within
/// float noise of the first. Noise is measured against the face's size: f32 rounding of the
/// positions and of the head alignment leaves displacements of about `1e-7` of the largest
/// coordinate, far below `1e-5` of it, and far below any real expression.
fn motionless(motion: &[f32], neutral: &[f32]) -> bool {
    let dim = neutral.len();
    let scale = neutral.iter().fold(0.0_f32, |m, v| m.max(v.abs()));
    let tolerance = 1e-5 * scale.max(f32::MIN_POSITIVE);
    let Some(first) = motion.get(..dim) else {
        return false;
    };
    motion.chunks_exact(dim).all(|frame| {
        frame
            .iter()
            .zip(first)
            .all(|(a, b)| (a - b).abs() <= tolerance)
    })
}

#[cfg(test)]
pub(crate) mod fixtures {
    //! A small grid where persons differ by the amplitude of every expression: cell `(p, e)`
    //! is `a_p w(τ) Δ_e` on person `p`'s neutral face, `a_p = 0.6 + 0.3 p`, the same envelope
    //! `w(τ) = sin²(πτ)` for everyone (so phases agree), person-specific frame counts and neutral
    //! shapes, and a small head turn that returns. Its coefficient tensor is, up to the fits,
    //! `a_p C_e`: deviations from the expression means are rank 1 in persons.

    use std::path::PathBuf;

    use crate::dataset::{Dataset, Frames, Sequence};
    use crate::mesh::Topology;

    pub(crate) const VERTICES: usize = 400;

    fn base() -> Vec<[f32; 3]> {
        (0..VERTICES)
            .map(|i| {
                let a = i as f32 * 0.37;
                let b = 0.2 + 2.7 * i as f32 / VERTICES as f32;
                [
                    8.0 * a.cos() * b.sin(),
                    10.0 * b.cos(),
                    9.0 * a.sin() * b.sin(),
                ]
            })
            .collect()
    }

    /// Displacement of expression `e` at a vertex (smooth, each type its own region).
    fn delta(e: usize, [x, y, z]: [f32; 3]) -> [f32; 3] {
        let front = (z / 9.0).max(0.0);
        match e % 4 {
            0 => [0.0, front * (-y / 10.0).max(0.0), 0.2 * front],
            1 => [0.0, 0.0, front * (y / 10.0).max(0.0)],
            2 => [front * (x / 8.0).max(0.0), 0.3 * front, 0.0],
            _ => [
                0.2 * front * x / 8.0,
                -0.5 * front,
                0.4 * front * (y / 10.0).abs(),
            ],
        }
    }

    pub(crate) fn amplitude_grid(persons: usize, expressions: usize) -> Dataset {
        let base = base();
        let mut sequences = Vec::new();
        for p in 0..persons {
            let amplitude = 0.6 + 0.3 * p as f32;
            let neutral: Vec<[f32; 3]> = base
                .iter()
                .map(|&[x, y, z]| [x * (1.0 + 0.03 * p as f32), y, z * (1.0 - 0.02 * p as f32)])
                .collect();
            let frames = 30 + 5 * p;
            for e in 0..expressions {
                let mut positions = Vec::with_capacity(frames * VERTICES * 3);
                for t in 0..frames {
                    let tau = t as f32 / (frames - 1) as f32;
                    let w = amplitude * (std::f32::consts::PI * tau).sin().powi(2);
                    let turn = 0.05 * (std::f32::consts::TAU * tau).sin();
                    let (s, c) = turn.sin_cos();
                    for (&n, &b) in neutral.iter().zip(&base) {
                        let d = delta(e, b);
                        let [x, y, z] = [n[0] + w * d[0], n[1] + w * d[1], n[2] + w * d[2]];
                        positions.extend([c * x + s * z, y, -s * x + c * z]);
                    }
                }
                sequences.push(Sequence {
                    person: format!("p{p}"),
                    expression: format!("e{e}"),
                    fps: Some(30.0),
                    source: PathBuf::from(format!("p{p}/e{e}")),
                    frames: Frames {
                        count: frames,
                        vertex_count: VERTICES,
                        positions,
                    },
                });
            }
        }
        Dataset {
            root: PathBuf::from("<amplitudes>"),
            topology: Topology {
                vertex_count: VERTICES,
                faces: vec![vec![0, 1, 2]],
            },
            sequences,
            units: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Fill;
    use crate::dataset::Dataset;

    fn without(data: &Dataset, person: &str, expression: &str) -> Dataset {
        let mut d = data.clone();
        d.sequences
            .retain(|s| !(s.person == person && s.expression == expression));
        d
    }

    fn relative(a: &[f32], b: &[f32]) -> f64 {
        let num: f64 = a.iter().zip(b).map(|(x, y)| f64::from(x - y).powi(2)).sum();
        let den: f64 = b.iter().map(|y| f64::from(*y).powi(2)).sum();
        (num / den).sqrt()
    }

    #[test]
    fn a_grid_with_a_hole_trains_and_fills_it_closer_than_the_expression_mean() {
        let data = fixtures::amplitude_grid(4, 3);
        let config = TrainConfig::default();
        let truth = train(&data, &config).unwrap().motion.cell(3, 1);
        let holey = without(&data, "p3", "e1");
        let (model, report) = train_with(&holey, &config, &|_| {}).unwrap();
        let filled = report.filled.as_ref().expect("a cell was filled");
        assert_eq!(filled.cells, [("p3".to_owned(), "e1".to_owned())]);
        assert!(!model.observed(3, 1) && model.observed(3, 0) && model.observed(0, 1));
        assert_eq!(
            report.sequences.len(),
            11,
            "filled cells have no training error"
        );
        assert_eq!(model.fit_error(3, 1), FitError::default());
        // Frames: p3's takes are all 45 frames long (a pace times a length fits them exactly).
        assert_eq!(model.frame_count(3, 1), 45);
        let low_rank = relative(&model.motion.cell(3, 1), &truth);
        let mean_config = config.clone().with_fill(Fill::ExpressionMean, None);
        let mean = train(&holey, &mean_config).unwrap();
        let by_mean = relative(&mean.motion.cell(3, 1), &truth);
        assert!(
            low_rank < 0.1 && low_rank < 0.5 * by_mean,
            "low-rank fill {low_rank} vs expression mean {by_mean} ({:?})",
            filled.motion
        );
    }

    #[test]
    fn a_fold_from_the_kept_fits_is_the_model_training_on_the_fold_gives() {
        let data = fixtures::amplitude_grid(4, 3);
        let config = TrainConfig::default();
        let mut fitted = FittedGrid::new(&data, &config).unwrap();
        let fold = |held: &str| {
            let mut d = data.clone();
            d.sequences.retain(|s| s.person != held);
            train(&d, &config).unwrap()
        };
        for held in ["p2", "p0"] {
            let reused = fitted.train_without(&[held.to_owned()]).unwrap();
            let mut trained = fold(held);
            assert_eq!(reused.persons(), trained.persons());
            assert!(reused.fit.iter().all(|f| *f == FitError::default()));
            if held == "p2" {
                // Stage 4's training errors are the only difference.
                trained.fit.clone_from(&reused.fit);
                assert!(reused == trained, "holding out {held}");
            } else {
                // p0's neutral face stays the canonical frame: the same model, turned.
                for c in 0..reused.persons().len() * 3 {
                    let norm = |m: &Model| {
                        let cell = m.motion.cell(c / 3, c % 3);
                        cell.iter()
                            .map(|v| f64::from(*v).powi(2))
                            .sum::<f64>()
                            .sqrt()
                    };
                    let (a, b) = (norm(&reused), norm(&trained));
                    assert!((a - b).abs() < 1e-3 * b, "cell {c}: {a} against {b}");
                }
            }
        }
        // The fits are back in place: the whole grid again.
        let all = fitted.train_without(&[]).unwrap();
        assert_eq!(all.persons().len(), 4);
    }

    #[test]
    fn a_complete_grid_reports_nothing_filled() {
        let data = fixtures::amplitude_grid(3, 2);
        let (model, report) = train_with(&data, &TrainConfig::default(), &|_| {}).unwrap();
        assert!(report.filled.is_none());
        assert!(model.observed.iter().all(|&o| o));
    }

    #[test]
    fn grids_that_cannot_train_say_what_is_missing() {
        // p0, p1 did e0 only; p2 did e1 only: two groups that nothing links.
        let mut data = fixtures::amplitude_grid(3, 2);
        data.sequences
            .retain(|s| (s.person == "p2") == (s.expression == "e1"));
        let err = train(&data, &TrainConfig::default())
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("2 groups")
                && err.contains("{p0, p1} x {e0}")
                && err.contains("{p2} x {e1}"),
            "{err}"
        );
        // A person or type left without a sequence (as a held-out set can leave them).
        let data = fixtures::amplitude_grid(2, 2);
        let persons = data.persons();
        let mut expressions = data.expressions();
        expressions.push("e9".into());
        let err = cell_grid(&data, &persons, &expressions)
            .err()
            .expect("an expression without a sequence")
            .to_string();
        assert!(err.contains("expression e9"), "{err}");
        let mut persons = persons;
        persons.push("zoe".into());
        let err = cell_grid(&data, &persons, &data.expressions())
            .err()
            .expect("a person without a sequence")
            .to_string();
        assert!(err.contains("zoe") && err.contains("every person"), "{err}");
        // A cell present twice stays an error.
        let mut data = fixtures::amplitude_grid(2, 2);
        let again = data.sequences[0].clone();
        data.sequences.push(again);
        let err = train(&data, &TrainConfig::default())
            .unwrap_err()
            .to_string();
        assert!(err.contains("two sequences for p0 / e0"), "{err}");
    }
}
