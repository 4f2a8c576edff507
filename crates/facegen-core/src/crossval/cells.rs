//! Leave-one-cell-out: how well training fills a cell that has no sequence
//! ([`crate::decompose::fill`]).
//!
//! Each observed cell `(p, e)` whose removal leaves the grid trainable (every person and
//! type keeps a sequence and the sequences still link them all) is held out in turn: the model
//! is trained without it, and its filled cell `ℬ̂(p, e)` is compared with the real take **at
//! equal phase, head motion removed**, as in leave-one-person-out ([`super`]): frame `t` of the
//! real take, tracked onto `p`'s neutral face of that fold (made from `p`'s other takes) in the
//! canonical frame, at its own phase `u_t` (Eq. 3), against `ℬ̂(p, e)ᵀ ψ(u_t)`. The error is the
//! mean over frames of the mean per-vertex distance, in the data's units.
//!
//! With [`CellsConfig::together`] the listed cells are held out at once, in one fold: the model
//! trains as on a dataset that misses them all, and each is scored.
//!
//! Beside the fills ([`CellsConfig::methods`], by default all three: low-rank, additive,
//! expression mean):
//! - **mean**: the other persons' phase-aligned motion of type `e`: each of their takes of `e`
//!   that the fold trains on, resampled at `N` phases `i / N` (as the linear baseline of
//!   [`super`]), averaged, and interpolated at `u_t`. Motion is relative to the neutral face, so this is the other
//!   persons' mean motion placed on `p`'s neutral face.
//! - **floor**: the real take against its own GRBF fit: what tracking noise and the mapping
//!   leave even with the cell's own coefficients.
//!
//! **Cost.** A person's neutral face, and so the fits of their takes (stage 2), depend only on
//! their own takes, and the canonical frame is person 0's neutral face. So the grid is fitted
//! once, and each fold refits only person `p`'s remaining takes (their neutral face loses the
//! held-out take's first and last frames) and decomposes the motion again (once per fill).
//! For `p ≠ 0` a fold's filled cell is then exactly the one that training on the dataset
//! without the cell gives; a fold of person 0 keeps the whole grid's canonical frame (person
//! 0's neutral face from all their takes), a choice of coordinates.

use crate::align::{POSE_VERTICES, stride_for};
use crate::config::{Fill, TrainConfig};
use crate::dataset::Dataset;
use crate::decompose::fill::{FillOptions, hosvd_with_holes};
use crate::estimate::{Observation, error_at_phases, observe_sequence};
use crate::map::{cell_metric, evaluate_into};
use crate::train::{CellFit, Grid, StageTimes, cell_grid, fit_grid, refit_person};
use crate::{Error, Result};

use super::{add_at_phase, resample};
use crate::par::prelude::*;

/// `grid` without `cells`.
fn without<'a>(grid: &Grid<'a>, cells: &[usize]) -> Grid<'a> {
    let mut g = grid.without(cells[0]);
    for &c in &cells[1..] {
        g.cells[c] = None;
    }
    g
}

/// What to hold out and how to score it.
#[derive(Clone, Debug, PartialEq)]
pub struct CellsConfig {
    /// Training parameters of every fold (its `fill` is not used: see `methods`).
    pub train: TrainConfig,
    /// Phase samples `N` per take of the mean baseline.
    pub samples: usize,
    /// Hold out only these cells, `(person, expression)` (default: every cell that can be).
    pub hold_out: Option<Vec<(String, String)>>,
    /// Hold the `hold_out` cells out together, in one fold (as a dataset that misses them all
    /// would train), instead of one at a time.
    pub together: bool,
    /// The fills to score, on the same folds.
    pub methods: Vec<Fill>,
}

impl Default for CellsConfig {
    fn default() -> Self {
        Self {
            train: TrainConfig::default(),
            samples: 64,
            hold_out: None,
            together: false,
            methods: vec![Fill::LowRank, Fill::Additive, Fill::ExpressionMean],
        }
    }
}

/// One held-out cell: mean per-vertex motion errors at equal phase (data units).
#[derive(Clone, Debug, PartialEq)]
pub struct HeldOutCell {
    /// The cell's person.
    pub person: String,
    /// The cell's expression type.
    pub expression: String,
    /// Frames of the real take.
    pub frames: usize,
    /// Each fill's error, in the order of [`CellsConfig::methods`].
    pub fills: Vec<(Fill, f64)>,
    /// The low-rank fill's ranks in this fold (when it was scored).
    pub low_rank_ranks: Option<[usize; 2]>,
    /// The mean baseline's error.
    pub mean: f64,
    /// The real take against its own GRBF fit.
    pub floor: f64,
}

impl HeldOutCell {
    /// The error of fill `method`, if it was scored.
    #[must_use]
    pub fn fill(&self, method: Fill) -> Option<f64> {
        self.fills.iter().find(|f| f.0 == method).map(|f| f.1)
    }
}

/// The whole run.
#[derive(Clone, Debug, PartialEq)]
pub struct CellsCrossval {
    /// Each held-out cell, in cell order.
    pub cells: Vec<HeldOutCell>,
    /// `person/expression` of the observed cells that were not held out because the grid
    /// needs them (a person's or a type's only take, or the only link between two groups).
    pub kept: Vec<String>,
    /// The fills scored ([`CellsConfig::methods`]).
    pub methods: Vec<Fill>,
    /// Phase samples `N` per take of the mean baseline.
    pub samples: usize,
}

impl CellsCrossval {
    /// Mean over the held-out cells of each fill's error, the mean baseline's and the floor.
    #[must_use]
    pub fn average(&self) -> (Vec<(Fill, f64)>, f64, f64) {
        let n = self.cells.len().max(1) as f64;
        let fills = self
            .methods
            .iter()
            .map(|&m| {
                let sum: f64 = self.cells.iter().filter_map(|c| c.fill(m)).sum();
                (m, sum / n)
            })
            .collect();
        let mean = self.cells.iter().map(|c| c.mean).sum::<f64>() / n;
        let floor = self.cells.iter().map(|c| c.floor).sum::<f64>() / n;
        (fills, mean, floor)
    }

    /// Cells where fill `method` beats the mean baseline.
    #[must_use]
    pub fn wins(&self, method: Fill) -> usize {
        self.cells
            .iter()
            .filter(|c| c.fill(method).is_some_and(|f| f < c.mean))
            .count()
    }
}

/// Leave-one-cell-out over `dataset` (a grid that trains, with or without missing cells).
/// `progress` hears one line per step.
#[allow(clippy::too_many_lines)] // one fold after the other, each scored in place
pub fn crossval_cells(
    dataset: &Dataset,
    config: &CellsConfig,
    progress: &dyn Fn(&str),
) -> Result<CellsCrossval> {
    config.train.validate()?;
    if config.samples < 4 {
        return Err(Error::Config(format!(
            "mean baseline samples must be at least 4, got {}",
            config.samples
        )));
    }
    if config.methods.is_empty() {
        return Err(Error::Config("no fill method to score".into()));
    }
    let grid = cell_grid(dataset, &dataset.persons(), &dataset.expressions())?;
    let (persons, x) = (grid.persons.len(), grid.expressions.len());
    let root = dataset.root.display();

    // The cells to hold out, and the observed ones the grid cannot do without.
    let mut kept = Vec::new();
    let folds: Vec<Vec<usize>> = match &config.hold_out {
        Some(names) => {
            let cells = names
                .iter()
                .map(|(p, e)| {
                    grid.persons
                        .iter()
                        .position(|q| q == p)
                        .zip(grid.expressions.iter().position(|f| f == e))
                        .map(|(p, e)| p * x + e)
                        .filter(|&c| grid.cells[c].is_some())
                        .ok_or_else(|| {
                            Error::Dataset(format!("{root}: no sequence {p}/{e} to hold out"))
                        })
                })
                .collect::<Result<Vec<usize>>>()?;
            let folds: Vec<Vec<usize>> = if config.together {
                vec![cells]
            } else {
                cells.into_iter().map(|c| vec![c]).collect()
            };
            for fold in &folds {
                without(&grid, fold).check_trainable().map_err(|err| {
                    let names: Vec<String> = fold.iter().map(|&c| grid.name(c)).collect();
                    Error::Dataset(format!("cannot hold out {}: {err}", names.join(", ")))
                })?;
            }
            folds
        }
        None => (0..grid.cells.len())
            .filter(|&c| grid.cells[c].is_some())
            .filter(|&c| {
                let ok = grid.without(c).check_trainable().is_ok();
                if !ok {
                    kept.push(grid.name(c));
                }
                ok
            })
            .map(|c| vec![c])
            .collect(),
    };
    if folds.is_empty() {
        return Err(Error::Dataset(format!(
            "{root}: no observed cell can be held out: each one is a person's or an expression type's only \
             sequence, or the only link between groups of persons and types"
        )));
    }
    let held: Vec<usize> = folds.iter().flatten().copied().collect();

    let train = &config.train;
    let kernel = train.kernel_space();
    progress(&format!(
        "fitting the {} sequences once",
        grid.cells.iter().flatten().count()
    ));
    let fits = fit_grid(
        &grid,
        &kernel,
        train,
        &|_| {},
        &mut StageTimes::default(),
        None,
    )?;
    let stride = stride_for(dataset.topology.vertex_count, POSE_VERTICES);
    let neighbours = dataset.topology.neighbours();
    let observe = |c: usize, neutral: &[f32]| -> Result<Observation> {
        let Some(first) = fits.firsts[c] else {
            return Err(Error::Numeric(format!("{} has no sequence", grid.name(c))));
        };
        observe_sequence(
            &*grid.sequence(c)?,
            (neutral, &first),
            &kernel,
            &neighbours,
            train,
            None,
            stride,
        )
    };

    // The mean baseline's sums: per type of a held-out cell, the resampled motion of every
    // observed take of it (f64), and how many there are.
    let n = config.samples;
    let mut sums: Vec<Option<(Vec<f64>, usize)>> = vec![None; x];
    for (e, slot) in sums.iter_mut().enumerate() {
        if !held.iter().any(|&c| c % x == e) {
            continue;
        }
        progress(&format!(
            "resampling the takes of {} for the mean baseline",
            grid.expressions[e]
        ));
        let takes: Vec<usize> = (0..persons)
            .map(|p| p * x + e)
            .filter(|&c| grid.cells[c].is_some())
            .collect();
        let resampled = takes
            .par_iter()
            .map(|&c| Ok(resample(&observe(c, &fits.neutrals[c / x])?, n)))
            .collect::<Result<Vec<_>>>()?;
        let mut sum = vec![0.0_f64; resampled[0].len()];
        for r in &resampled {
            for (s, &v) in sum.iter_mut().zip(r) {
                *s += f64::from(v);
            }
        }
        *slot = Some((sum, takes.len()));
    }

    let ranks = train.ranks();
    let metric = cell_metric(&kernel);
    let motion_of = |coefficients: &[f32], u: f64, out: &mut [f32]| {
        evaluate_into(coefficients, &kernel.psi(u), None, out);
    };
    let mut cells = Vec::with_capacity(held.len());
    for (i, fold_cells) in folds.iter().enumerate() {
        let names: Vec<String> = fold_cells.iter().map(|&c| grid.name(c)).collect();
        progress(&format!(
            "fold {}/{}: holding out {}",
            i + 1,
            folds.len(),
            names.join(", ")
        ));
        let fold = without(&grid, fold_cells);
        // Refit the persons who lost a take; everyone else's fits stand.
        let mut refitted: Vec<usize> = fold_cells.iter().map(|&c| c / x).collect();
        refitted.sort_unstable();
        refitted.dedup();
        let mut neutrals: Vec<Option<Vec<f32>>> = vec![None; persons];
        let mut refits: Vec<(usize, CellFit)> = Vec::new();
        for &p in &refitted {
            let (neutral, fits_p) = refit_person(&fold, p, &fits.canonical, &kernel, train)?;
            neutrals[p] = Some(neutral);
            refits.extend(fits_p);
        }
        let mut fold_fits: Vec<Option<&CellFit>> = fits.cells.iter().map(Option::as_ref).collect();
        for &c in fold_cells {
            fold_fits[c] = None;
        }
        for (c, f) in &refits {
            fold_fits[*c] = Some(f);
        }
        let motion: Vec<Option<&[f32]>> = fold_fits
            .iter()
            .map(|f| f.map(|f| f.motion.as_slice()))
            .collect();
        let mut predicted: Vec<Vec<(Fill, Vec<f32>)>> = vec![Vec::new(); fold_cells.len()];
        let mut low_rank = None;
        for &method in &config.methods {
            let options = FillOptions {
                method,
                ranks: train.fill_ranks,
                metric: Some(&metric),
            };
            let (tucker, report) = hosvd_with_holes(&motion, persons, x, ranks, &options)?;
            for (k, &c) in fold_cells.iter().enumerate() {
                predicted[k].push((method, tucker.cell(c / x, c % x)));
            }
            if method == Fill::LowRank {
                low_rank = Some(report);
            }
        }
        // The held-out takes as they entered the mean baseline's sums.
        let summed: Vec<Vec<f32>> = fold_cells
            .iter()
            .map(|&c| Ok(resample(&observe(c, &fits.neutrals[c / x])?, n)))
            .collect::<Result<_>>()?;
        for (&c, predicted) in fold_cells.iter().zip(predicted) {
            let (p, e) = (c / x, c % x);
            let neutral = neutrals[p].as_deref().expect("refitted above");
            let real = observe(c, neutral)?;
            let fills = predicted
                .iter()
                .map(|(m, b)| (*m, error_at_phases(&real, |u, out| motion_of(b, u, out))))
                .collect();
            // The mean over the fold's takes of the type: the sum without the held-out ones.
            let (sum, count) = sums[e]
                .as_ref()
                .expect("summed above for every held-out type");
            let mut rest = sum.clone();
            let mut others = *count;
            for (&h, r) in fold_cells.iter().zip(&summed).filter(|(h, _)| *h % x == e) {
                debug_assert!(grid.cells[h].is_some());
                for (s, &v) in rest.iter_mut().zip(r) {
                    *s -= f64::from(v);
                }
                others -= 1;
            }
            let others = others.max(1) as f64;
            let mean_motion: Vec<f32> = rest.iter().map(|&s| (s / others) as f32).collect();
            let mean = error_at_phases(&real, |u, out| {
                out.fill(0.0);
                add_at_phase(&mean_motion, n, u, 1.0, out);
            });
            let floor = error_at_phases(&real, |u, out| motion_of(&real.coefficients, u, out));
            cells.push(HeldOutCell {
                person: grid.persons[p].clone(),
                expression: grid.expressions[e].clone(),
                frames: real.frames,
                fills,
                low_rank_ranks: low_rank.as_ref().and_then(|r| r.ranks_of(e)),
                mean,
                floor,
            });
        }
    }
    Ok(CellsCrossval {
        cells,
        kept,
        methods: config.methods.clone(),
        samples: n,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::train::{fixtures, train};

    #[test]
    fn a_fold_scores_what_training_without_the_cell_fills() {
        // Person 1's cell: the fold refits only person 1, and its filled cell must be the one
        // that training from scratch on the dataset without the cell makes.
        let data = fixtures::amplitude_grid(4, 3);
        let config = CellsConfig {
            hold_out: Some(vec![("p1".into(), "e2".into())]),
            ..CellsConfig::default()
        };
        let r = crossval_cells(&data, &config, &|_| {}).unwrap();
        assert_eq!(r.cells.len(), 1);
        let mut without = data.clone();
        without
            .sequences
            .retain(|s| !(s.person == "p1" && s.expression == "e2"));
        let model = train(&without, &config.train).unwrap();

        let grid = cell_grid(&data, &data.persons(), &data.expressions()).unwrap();
        let kernel = model.kernel_space().clone();
        let fits = fit_grid(
            &grid,
            &kernel,
            &config.train,
            &|_| {},
            &mut StageTimes::default(),
            None,
        )
        .unwrap();
        let c = 3 + 2;
        // The real take as the fold sees it (onto person 1's neutral face without the cell).
        let (neutral, _) =
            refit_person(&grid.without(c), 1, &fits.canonical, &kernel, &config.train).unwrap();
        let stride = stride_for(fixtures::VERTICES, POSE_VERTICES);
        let real = observe_sequence(
            &grid.sequence(c).unwrap(),
            (&neutral, &fits.firsts[c].unwrap()),
            &kernel,
            &data.topology.neighbours(),
            &config.train,
            None,
            stride,
        )
        .unwrap();
        let predicted = model.motion_decomposition().cell(1, 2);
        let want = error_at_phases(&real, |u, out| {
            evaluate_into(&predicted, &kernel.psi(u), None, out);
        });
        let got = r.cells[0].fill(Fill::LowRank).unwrap();
        assert!(
            (got - want).abs() < 1e-9 * want,
            "fold {got} vs training without the cell {want}"
        );
        // And on this grid (amplitudes differ), the fill beats the other persons' mean.
        let cell = &r.cells[0];
        assert!(got < cell.mean, "{cell:?}");
        assert!(cell.floor < got, "{cell:?}");
    }

    #[test]
    fn every_removable_cell_is_held_out_and_the_rest_are_named() {
        // p2 performed only e0: that cell is p2's only one and stays in.
        let mut data = fixtures::amplitude_grid(3, 2);
        data.sequences
            .retain(|s| !(s.person == "p2" && s.expression == "e1"));
        let r = crossval_cells(&data, &CellsConfig::default(), &|_| {}).unwrap();
        let held: Vec<String> = r
            .cells
            .iter()
            .map(|c| format!("{}/{}", c.person, c.expression))
            .collect();
        assert_eq!(held, ["p0/e0", "p0/e1", "p1/e0", "p1/e1"]);
        assert_eq!(r.kept, ["p2/e0"]);
        let config = CellsConfig {
            hold_out: Some(vec![("p2".into(), "e0".into())]),
            ..CellsConfig::default()
        };
        let err = crossval_cells(&data, &config, &|_| {})
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("cannot hold out p2/e0") && err.contains("no sequence of p2"),
            "{err}"
        );
    }
}
