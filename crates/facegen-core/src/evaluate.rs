//! Evaluation: how closely a model reproduces a tracked sequence. Training's last stage reports
//! it for every training cell ([`crate::train::Stage::Evaluate`]), `add_person` for the new
//! person's cells, `facegen eval` for any dataset.
//!
//! The error of cell `(p, e)` against a sequence of `T` frames is the model's synthesis of that
//! cell at `T` frames, head motion included, compared frame by frame in world coordinates: per
//! frame the mean and the largest Euclidean distance over vertices ([`vertex_errors`]), then
//! the mean of the per-frame means and the largest of the maxima, in the data's units.
//!
//! Cost: a cell's coefficients `B(s_p, e_e)` are `r3` rows of the basis combined (`r3 x K x 3V`
//! products); [`reconstruction_errors`] rebuilds a batch of cells per pass over the basis
//! ([`Tucker::cells`]), or takes them as given where the decomposition is exact
//! ([`Tucker::is_exact`]: training passes its fitted coefficients), so that evaluating every
//! training cell costs one synthesis per cell rather than one pass over the whole basis per cell.

use std::borrow::Cow;

use crate::dataset::Sequence;
use crate::decompose::Tucker;
use crate::mesh::vertex_errors;
use crate::model::{FitError, Model};
use crate::par::prelude::*;
use crate::synthesize::{FRAME_BATCH, Face};
use crate::{Error, Result};

/// Bytes of rebuilt cells per pass over the basis in [`reconstruction_errors`] (128 cells of
/// the ICT rig; every cell at once on small models): each pass reads the whole basis.
const BATCH_BYTES: usize = 512 << 20;

impl Model {
    /// How closely the model reproduces `sequence` as cell `(p, e)` (person `p` performing
    /// expression `e`): the mean and the largest per-vertex distance between the model's
    /// synthesis of the cell at the sequence's frame count and the sequence, frame by frame in
    /// world coordinates with head motion, in the data's units (what `facegen eval` prints).
    ///
    /// # Errors
    /// [`Error::Config`] for a cell the model does not have or a sequence of fewer than 2
    /// frames, [`Error::Format`] (naming the sequence's file) for a sequence tracked on another
    /// mesh than the model's.
    pub fn reconstruction_error(
        &self,
        p: usize,
        e: usize,
        sequence: &Sequence,
    ) -> Result<FitError> {
        let (persons, expressions) = (self.persons().len(), self.expressions().len());
        if p >= persons || e >= expressions {
            return Err(Error::Config(format!(
                "cell ({p}, {e}) is not in the model ({persons} persons x {expressions} expressions)"
            )));
        }
        let vertices = sequence.frames.vertex_count;
        if vertices != self.vertex_count() {
            return Err(Error::format(
                &sequence.source,
                format!(
                    "the sequence has {vertices} vertices, the model has {}",
                    self.vertex_count()
                ),
            ));
        }
        let errors =
            reconstruction_errors(self, &[(p, e)], &|_| Ok(Cow::Borrowed(sequence)), None)?;
        Ok(errors[0])
    }
}

/// [`Model::reconstruction_error`] of many cells `(p, e)`, cell `i`'s sequence given by
/// `sequence(i)` (read when its turn comes, so a streamed dataset holds one sequence per thread
/// at a time). `coefficients`, where given, are the cells' motion coefficients `B(s_p, e_e)`
/// (K x 3V each, in the order of `cells`); callers pass them only where the model reproduces
/// them ([`Tucker::is_exact`] of its motion decomposition). Otherwise the cells are rebuilt
/// from the model, a batch of [`BATCH_BYTES`] per pass over its basis, into the buffers of the
/// batch before (a fresh batch's pages would be faulted in again each time).
///
/// The cells of a batch are evaluated in parallel, one per task, so that each thread reads its
/// own sequence while the others synthesize. The batches go from the last to the first: a
/// streamed training has just read its takes in order, and the last of them are the ones still
/// in the page cache.
pub(crate) fn reconstruction_errors<'s>(
    model: &Model,
    cells: &[(usize, usize)],
    sequence: &(dyn Fn(usize) -> Result<Cow<'s, Sequence>> + Sync),
    coefficients: Option<&[&[f32]]>,
) -> Result<Vec<FitError>> {
    let motion: &Tucker = model.motion_decomposition();
    let batch_cells = (BATCH_BYTES / (4 * motion.dim).max(1)).max(1);
    let mut out = vec![FitError::default(); cells.len()];
    // Rebuilt cells' buffers, handed back by each batch's faces for the next batch.
    let mut spare: Vec<Vec<f32>> = Vec::new();
    for (b, batch) in cells.chunks(batch_cells).enumerate().rev() {
        let first = b * batch_cells;
        let rebuilt: Vec<Vec<f32>> = if let Some(given) = coefficients {
            given[first..first + batch.len()]
                .iter()
                .map(|c| c.to_vec())
                .collect()
        } else {
            spare.resize_with(spare.len().max(batch.len()), || vec![0.0; motion.dim]);
            let mut rebuilt: Vec<Vec<f32>> = spare.drain(..batch.len()).collect();
            motion.cells_into(batch, &mut rebuilt);
            rebuilt
        };
        let errors: Vec<(Result<FitError>, Vec<f32>)> = batch
            .par_iter()
            .zip(rebuilt)
            .enumerate()
            .map(|(i, (&(p, e), coefficients))| {
                let face = model.cell_face(p, e, coefficients);
                let error = sequence(first + i).and_then(|s| face_error(model, &face, &s));
                (error, face.motion)
            })
            .collect();
        for (slot, (error, buffer)) in out[first..].iter_mut().zip(errors) {
            *slot = error?;
            if coefficients.is_none() {
                spare.push(buffer);
            }
        }
    }
    Ok(out)
}

/// The error of `face` (head motion included) against `sequence`, frame by frame in parallel.
fn face_error(model: &Model, face: &Face, sequence: &Sequence) -> Result<FitError> {
    let frames = sequence.frames.count;
    if frames < 2 {
        return Err(Error::Config(format!(
            "{}: at least 2 frames are needed, got {frames}",
            sequence.source.display()
        )));
    }
    let n = 3 * model.vertex_count();
    let last = (frames - 1) as f64;
    let batches: Vec<usize> = (0..frames).step_by(FRAME_BATCH).collect();
    let per_frame: Vec<(f64, f64)> = batches
        .into_par_iter()
        .flat_map_iter(|first| {
            let taus: Vec<f64> = (first..frames.min(first + FRAME_BATCH))
                .map(|t| t as f64 / last)
                .collect();
            let mut synthesized = vec![0.0_f32; taus.len() * n];
            face.frames_into(&taus, true, &mut synthesized);
            synthesized
                .chunks_exact(n)
                .enumerate()
                .map(|(i, s)| vertex_errors(s, sequence.frames.frame(first + i)))
                .collect::<Vec<_>>()
        })
        .collect();
    let (mut mean, mut max) = (0.0_f64, 0.0_f64);
    for (m, x) in per_frame {
        mean += m;
        max = max.max(x);
    }
    Ok(FitError {
        mean: mean / frames as f64,
        max,
    })
}
