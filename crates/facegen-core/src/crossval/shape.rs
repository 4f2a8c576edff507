//! Amplitude and left-right asymmetry of facial motion: whether a transfer carries these parts of
//! a person's style to the types it predicts.
//!
//! For motion frames `m_t` (3V, canonical frame, head motion removed), at the real take's
//! phases:
//! - amplitude `a = √(mean_{t,v} |m_{t,v}|²)`, the RMS per-vertex motion (data units);
//! - asymmetry `(E_L - E_R) / (E_L + E_R)` with `E_L`, `E_R` the summed `|m_{t,v}|²` over
//!   the vertices on either side of the face's midline (the model's mean neutral face, split at
//!   its centroid along x; vertices within 0.1 % of the face's width of the midline count for
//!   neither side). 0 is symmetric motion, +1 all on the +x side.

use crate::estimate::Observation;
use crate::mesh::vertex_errors;

/// Amplitude and asymmetry of one motion (facial motion relative to the neutral face, over the
/// frames of a take or of its prediction at the take's phases).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Shape {
    /// RMS per-vertex motion over the frames, data units.
    pub amplitude: f64,
    /// Motion energy on the person's left (+x) side minus the right's, over both sides', in
    /// [-1, 1]: 0 for a symmetric motion (vertices on the midline count for neither side).
    pub asymmetry: f64,
}

/// The real take's shape and each prediction's.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Shapes {
    /// The real take.
    pub real: Shape,
    /// The model's prediction ([`crate::crossval::Errors::model`]).
    pub model: Shape,
    /// The mean baseline's.
    pub mean: Shape,
    /// The linear baseline's.
    pub linear: Shape,
}

/// Each vertex's side of the midline: +1, -1 or 0.
pub(crate) struct Sides(Vec<f64>);

impl Sides {
    /// Of a face `neutral` (3V).
    pub(crate) fn of(neutral: &[f32]) -> Self {
        let xs: Vec<f64> = neutral.chunks_exact(3).map(|v| f64::from(v[0])).collect();
        let centre = xs.iter().sum::<f64>() / xs.len().max(1) as f64;
        let (lo, hi) = xs
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            });
        let band = 1e-3 * (hi - lo).max(0.0);
        Self(
            xs.iter()
                .map(|&x| {
                    if x > centre + band {
                        1.0
                    } else if x < centre - band {
                        -1.0
                    } else {
                        0.0
                    }
                })
                .collect(),
        )
    }

    fn shape<'f>(&self, frames: impl Iterator<Item = &'f [f32]>) -> Shape {
        let mut sum = ShapeSum::default();
        for frame in frames {
            sum.add(frame, &self.0);
        }
        sum.shape()
    }

    /// The shape of `observation`'s own motion frames.
    pub(crate) fn of_observation(&self, observation: &Observation) -> Shape {
        self.shape((0..observation.frames).map(|t| observation.motion_frame(t)))
    }

    /// `predict(u_t, out)` at `observation`'s phases, evaluated once: its error against the
    /// observation's frames (as [`crate::estimate::error_at_phases`] measures it) and its shape.
    pub(crate) fn compare(
        &self,
        observation: &Observation,
        mut predict: impl FnMut(f64, &mut [f32]),
    ) -> (f64, Shape) {
        let n = observation.motion.len() / observation.frames.max(1);
        let mut buf = vec![0.0_f32; n];
        let (mut error, mut sum) = (0.0, ShapeSum::default());
        for (t, &u) in observation.phases.iter().enumerate() {
            predict(u, &mut buf);
            error += vertex_errors(&buf, observation.motion_frame(t)).0;
            sum.add(&buf, &self.0);
        }
        (error / observation.frames as f64, sum.shape())
    }
}

/// Running sums of the motion energy: all of it, signed by side, and on either side.
#[derive(Default)]
struct ShapeSum {
    total: f64,
    signed: f64,
    sided: f64,
    vertices: usize,
}

impl ShapeSum {
    fn add(&mut self, frame: &[f32], sides: &[f64]) {
        for (v, &side) in frame.chunks_exact(3).zip(sides) {
            let e: f64 = v.iter().map(|&c| f64::from(c).powi(2)).sum();
            self.total += e;
            self.signed += side * e;
            self.sided += side.abs() * e;
            self.vertices += 1;
        }
    }

    fn shape(&self) -> Shape {
        Shape {
            amplitude: (self.total / self.vertices.max(1) as f64).sqrt(),
            asymmetry: if self.sided > 0.0 {
                self.signed / self.sided
            } else {
                0.0
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn motion_on_one_side_is_fully_asymmetric_and_its_amplitude_is_the_rms() {
        // Three vertices at x = -1, 0, 1; motion of length 2 on the +x one only.
        let sides = Sides::of(&[-1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0]);
        let frame = [0.0_f32, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 2.0, 0.0];
        let s = sides.shape(std::iter::once(&frame[..]));
        assert!((s.asymmetry - 1.0).abs() < 1e-12, "{s:?}");
        assert!(
            (s.amplitude - (4.0_f64 / 3.0).sqrt()).abs() < 1e-12,
            "{s:?}"
        );
        // Mirrored motion is symmetric.
        let both = [0.0_f32, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0];
        assert!(sides.shape(std::iter::once(&both[..])).asymmetry.abs() < 1e-12);
    }
}
