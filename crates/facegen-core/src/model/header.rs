//! Validation of a model file's header ([`ModelInfo`]) and of the tensor shapes it implies.
//!
//! Everything a client later indexes with or divides by is checked here, before any tensor is
//! read: names, ranks, the kernel space, frame counts and rates, the pivot and the per-cell
//! vectors. A failure names the header field, what it must be and what the file holds.

use std::collections::HashSet;

use crate::dataset::MIN_FRAMES;
use crate::head::POSE_DIM;
use crate::kernel::MAX_CENTERS;

use super::ModelInfo;

/// The shapes of one decomposition's tensors, as the header implies them.
#[derive(Clone, Copy, Debug)]
pub(super) struct TuckerShape {
    /// Rows of the style matrix.
    pub persons: usize,
    /// Rows of the expression matrix.
    pub expressions: usize,
    pub ranks: [usize; 3],
    /// Length D of a cell.
    pub dim: usize,
}

impl TuckerShape {
    pub fn style(&self) -> [usize; 2] {
        [self.persons, self.ranks[0]]
    }

    pub fn expression(&self) -> [usize; 2] {
        [self.expressions, self.ranks[1]]
    }

    pub fn core(&self) -> [usize; 3] {
        self.ranks
    }

    pub fn basis(&self) -> [usize; 2] {
        [self.ranks[2], self.dim]
    }
}

/// What the header says the motion, head and geometry tensors hold.
#[derive(Clone, Copy, Debug)]
pub(super) struct Shapes {
    pub motion: TuckerShape,
    pub head: TuckerShape,
    pub geometry: TuckerShape,
    /// Persons x expressions.
    pub cells: usize,
}

/// Checks every field of the header; the message names the field, what it must be and what
/// was found.
pub(super) fn check(info: &ModelInfo) -> Result<Shapes, String> {
    names("persons", &info.persons)?;
    names("expressions", &info.expressions)?;
    let persons = info.persons.len();
    let expressions = info.expressions.len();
    let cells = persons
        .checked_mul(expressions)
        .ok_or_else(|| format!("{persons} persons x {expressions} expressions overflow"))?;

    if info.vertices == 0 {
        return Err("header field `vertices`: expected at least 1, found 0".into());
    }
    let centers = info.kernel.centers;
    if !(3..=MAX_CENTERS).contains(&centers) {
        return Err(format!(
            "header field `kernel.centers`: expected 3 to {MAX_CENTERS} kernel centres, found {centers}"
        ));
    }
    if info.centers != centers {
        return Err(format!(
            "header field `centers`: expected {centers} (the kernel's), found {}",
            info.centers
        ));
    }
    if !(info.kernel.sigma.is_finite() && info.kernel.sigma > 0.0) {
        return Err(format!(
            "header field `kernel.sigma`: expected a positive, finite width, found {}",
            info.kernel.sigma
        ));
    }
    info.config
        .validate()
        .map_err(|e| format!("header field `config`: {e}"))?;

    let k = info.kernel.len();
    let dim = |what: &str, factors: &[usize]| {
        factors
            .iter()
            .try_fold(1_usize, |a, &b| a.checked_mul(b))
            .ok_or_else(|| format!("the {what} cell length overflows ({factors:?})"))
    };
    let motion = tucker(
        "motion_ranks",
        info.motion_ranks,
        persons,
        expressions,
        dim("motion", &[k, 3, info.vertices])?,
    )?;
    let head = tucker(
        "head_ranks",
        info.head_ranks,
        persons,
        expressions,
        dim("head", &[k, POSE_DIM])?,
    )?;
    let geometry = tucker(
        "geometry_ranks",
        info.geometry_ranks,
        persons,
        1,
        dim("geometry", &[3, info.vertices])?,
    )?;

    if let Some((axis, value)) = info.pivot.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(format!(
            "header field `pivot[{axis}]`: expected a finite coordinate, found {value}"
        ));
    }
    if !(info.fps.is_finite() && info.fps > 0.0) {
        return Err(format!(
            "header field `fps`: expected a positive, finite frame rate, found {}",
            info.fps
        ));
    }

    cell_fields(info, cells)?;
    Ok(Shapes {
        motion,
        head,
        geometry,
        cells,
    })
}

/// The per-cell vectors: one entry per cell, each valid.
fn cell_fields(info: &ModelInfo, cells: usize) -> Result<(), String> {
    per_cell("frame_counts", info.frame_counts.len(), cells, false)?;
    if let Some((c, n)) = info
        .frame_counts
        .iter()
        .enumerate()
        .find(|&(_, &n)| n < MIN_FRAMES)
    {
        return Err(format!(
            "header field `frame_counts[{c}]` ({}): expected at least {MIN_FRAMES} frames, found {n}",
            cell_name(info, c)
        ));
    }
    per_cell("cell_fps", info.cell_fps.len(), cells, true)?;
    if let Some((c, f)) = info
        .cell_fps
        .iter()
        .enumerate()
        .find_map(|(c, f)| f.filter(|f| !(f.is_finite() && *f > 0.0)).map(|f| (c, f)))
    {
        return Err(format!(
            "header field `cell_fps[{c}]` ({}): expected a positive, finite frame rate, found {f}",
            cell_name(info, c)
        ));
    }
    per_cell("fit", info.fit.len(), cells, false)?;
    if let Some((c, f)) =
        info.fit.iter().enumerate().find(|(_, f)| {
            !(f.mean.is_finite() && f.max.is_finite() && f.mean >= 0.0 && f.max >= 0.0)
        })
    {
        return Err(format!(
            "header field `fit[{c}]` ({}): expected finite errors of at least 0, found mean {} and max {}",
            cell_name(info, c),
            f.mean,
            f.max
        ));
    }
    per_cell("observed", info.observed.len(), cells, true)
}

/// A list of names: at least one, none empty, no two alike.
fn names(field: &str, list: &[String]) -> Result<(), String> {
    if list.is_empty() {
        return Err(format!(
            "header field `{field}`: expected at least one name, found none"
        ));
    }
    let mut seen = HashSet::new();
    for (i, name) in list.iter().enumerate() {
        if name.trim().is_empty() {
            return Err(format!(
                "header field `{field}[{i}]`: expected a name, found an empty one"
            ));
        }
        if !seen.insert(name.as_str()) {
            return Err(format!(
                "header field `{field}`: expected unique names, found '{name}' twice"
            ));
        }
    }
    Ok(())
}

/// Ranks of a decomposition of a `persons x expressions x dim` tensor: each at least 1 and at
/// most the size of its mode.
fn tucker(
    field: &str,
    ranks: [usize; 3],
    persons: usize,
    expressions: usize,
    dim: usize,
) -> Result<TuckerShape, String> {
    let cells = persons * expressions;
    for (m, (rank, size, mode)) in [
        (ranks[0], persons, "persons"),
        (ranks[1], expressions, "expressions"),
        (ranks[2], cells.min(dim), "cells"),
    ]
    .into_iter()
    .enumerate()
    {
        if !(1..=size).contains(&rank) {
            return Err(format!(
                "header field `{field}[{m}]`: expected a rank from 1 to {size} (the {mode}), found {rank}"
            ));
        }
    }
    Ok(TuckerShape {
        persons,
        expressions,
        ranks,
        dim,
    })
}

/// A per-cell vector holds one entry per cell (or none, where `may_be_empty`: a file from before
/// the field existed).
fn per_cell(field: &str, len: usize, cells: usize, may_be_empty: bool) -> Result<(), String> {
    if len == cells || (may_be_empty && len == 0) {
        return Ok(());
    }
    Err(format!(
        "header field `{field}`: expected {cells} entries (one per person x expression), found {len}: the lengths do not match"
    ))
}

fn cell_name(info: &ModelInfo, c: usize) -> String {
    let x = info.expressions.len();
    format!("{}/{}", info.persons[c / x], info.expressions[c % x])
}
