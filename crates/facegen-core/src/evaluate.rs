//! Evaluation: how closely a model reproduces a tracked sequence. Training's last stage reports
//! it for every training cell ([`crate::train::Stage::Evaluate`]), `add_person` for the new
//! person's cells, `facegen eval` for any dataset.
//!
//! The error of cell `(p, e)` against a sequence of `T` frames is the model's synthesis of that
//! cell at `T` frames, head motion included, compared frame by frame in world coordinates: per
//! frame the mean and the largest Euclidean distance over vertices ([`vertex_errors`]), then
//! the mean of the per-frame means and the largest of the maxima, in the data's units.

use crate::Result;
use crate::dataset::Sequence;
use crate::mesh::vertex_errors;
use crate::model::{FitError, Model};
use crate::synthesize::{Mix, Synthesis};

/// Mean / max per-vertex error of the model's synthesis of cell (p, e) against `sequence`,
/// world coordinates, at the sequence's frame count.
pub fn reconstruction_error(
    model: &Model,
    p: usize,
    e: usize,
    sequence: &Sequence,
) -> Result<FitError> {
    let frames = sequence.frames.count;
    let synth = model.synthesize(&Synthesis {
        from: Mix::cell(model, p, e),
        to: None,
        frames,
        timing: None,
        head_motion: true,
    })?;
    let n = 3 * model.vertex_count();
    let (mut mean, mut max) = (0.0_f64, 0.0_f64);
    for t in 0..frames {
        let (m, x) = vertex_errors(
            &synth.positions[t * n..(t + 1) * n],
            sequence.frames.frame(t),
        );
        mean += m;
        max = max.max(x);
    }
    Ok(FitError {
        mean: mean / frames as f64,
        max,
    })
}
