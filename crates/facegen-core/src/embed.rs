//! Embedding (Eq. 3): each sequence on the unit circle by cumulative displacement.
//!
//! With `q_t = Σ_{i ≤ t} |m_i - m_{i-1}|` and `Q = q_{T-1}`, frame t sits at phase
//! `u_t = q_t / Q` and manifold point `x_t = (cos 2π u_t, sin 2π u_t)`. The first and last
//! frames (both neutral) meet at `u = 0 ≡ 1`.
//!
//! Tracking noise of a fraction of a millimetre per coordinate, summed over tens of thousands of
//! coordinates, outweighs the true motion between frames and would flatten `u_t` toward uniform
//! time. So displacement is measured in the sequence's leading principal components (where the
//! motion is), after a Gaussian smoothing in time over 4 % of the take, and the expected noise
//! energy (estimated from the discarded components) is subtracted from each squared step.
//!
//! A blink (or a tracker's glitch) is a large, fast excursion that comes back: summed as it
//! stands, it would put every later frame at a later phase than the same expression state in
//! another take. So the principal coordinates pass through a running median over 15 % of the
//! take before their steps are summed. A median keeps every monotone stretch (an onset, a hold,
//! a release) exactly and takes out an excursion shorter than half its window; an apex shorter
//! than that is flattened a little. Only the phases are measured this way: the mapping
//! (Eq. 4-6) fits every frame as it is.
//!
//! The timing curve `u(τ)` over normalized time `τ = t / (T-1)` is kept as a monotone
//! piecewise-cubic (Fritsch-Carlson) interpolant of the samples `u_t`.
//!
//! **Why this stage is public.** The embedding is the part of the method most open to study:
//! [`phases`] is facegen's Eq. 3 (with the noise handling above), [`raw_phases`] the equation as
//! the paper writes it, and the `phase_noise` example compares the two on noisy captures
//! (`docs/accuracy.md`). [`TimingCurve`] is a model's and a synthesis's timing
//! ([`crate::Synthesis::timing`]).

use nalgebra::{DMatrix, SymmetricEigen};
use serde::{Deserialize, Serialize};

/// A principal component counts as motion when its eigenvalue exceeds this multiple of the
/// median (noise-level) eigenvalue.
const NOISE_FACTOR: f64 = 4.0;

/// The running median's window, as a share of the take's frames: an excursion shorter than
/// half of it (a blink of 0.2-0.3 s in a take of 3 s) is taken out of the phases.
const PULSE_WINDOW: f64 = 0.15;

/// The Gaussian that smooths the principal coordinates before their steps are summed: its
/// standard deviation as a share of the take's frames, and at least `SMOOTH_MIN` frames. Each
/// step of a noisy coordinate adds to the path length whether or not the face moved, so what
/// noise is left after the median makes the phase creep through a hold. 4 % (0.1-0.15 s of a
/// take of 3 s) was the best of a sweep over 3-8 % on capture-like takes
/// (`docs/style-transfer.md`, the phases' smoothing).
const SMOOTH_SHARE: f64 = 0.04;
const SMOOTH_MIN: f64 = 0.7;

/// Phases `u_t` in [0, 1] of T frames of motion (`frames` x `dim`, row-major), measured in at
/// most `components` leading principal components (those above the noise level). Training
/// calls it on each take's motion relative to the neutral face, head motion removed
/// (`dim` = 3V).
///
/// # Panics
/// If `motion` does not hold `frames x dim` values.
#[must_use]
pub fn phases(motion: &[f32], frames: usize, dim: usize, components: usize) -> Vec<f64> {
    assert_eq!(
        motion.len(),
        frames * dim,
        "motion does not have frames x dim values"
    );
    if frames < 2 {
        return vec![0.0; frames];
    }
    let gram = centred_gram(motion, frames, dim);
    let eig = SymmetricEigen::new(gram);
    let mut order: Vec<usize> = (0..frames).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    // Noise level: with far more coordinates than frames, a noise-only component of the centred
    // Gram has eigenvalue about dim * sigma^2, and most components are noise-only, so the median
    // eigenvalue measures it. Components well above it carry the motion.
    let values: Vec<f64> = order[..frames - 1]
        .iter()
        .map(|&i| eig.eigenvalues[i].max(0.0))
        .collect();
    let median = values[values.len() / 2];
    let k = values
        .iter()
        .take(components.min(frames - 1))
        .take_while(|&&v| v > NOISE_FACTOR * median)
        .count()
        .max(1);
    let sigma2 = median / dim as f64;
    // Principal coordinates: Y[t, c] = sqrt(lambda_c) V[t, c]; each carries noise of variance
    // about sigma^2 per frame.
    let coords: Vec<Vec<f64>> = order[..k]
        .iter()
        .map(|&i| {
            let s = eig.eigenvalues[i].max(0.0).sqrt();
            (0..frames).map(|t| s * eig.eigenvectors[(t, i)]).collect()
        })
        .collect();

    let half = ((PULSE_WINDOW * frames as f64 / 2.0).round() as usize).max(1);
    let kernel = gaussian((SMOOTH_SHARE * frames as f64).max(SMOOTH_MIN));
    let smoothed: Vec<Vec<f64>> = coords
        .iter()
        .map(|c| smooth(&running_median(c, half), &kernel))
        .collect();
    // Variance of a smoothed difference of white noise: sum of the squared difference filter.
    let diff_gain: f64 = {
        let mut g = vec![0.0; kernel.len() + 1];
        for (i, &h) in kernel.iter().enumerate() {
            g[i + 1] += h;
            g[i] -= h;
        }
        g.iter().map(|x| x * x).sum()
    };
    let noise_step2 = k as f64 * sigma2 * diff_gain;

    let mut q = vec![0.0_f64; frames];
    for t in 1..frames {
        let step2: f64 = smoothed.iter().map(|c| (c[t] - c[t - 1]).powi(2)).sum();
        q[t] = q[t - 1] + (step2 - noise_step2).max(0.0).sqrt();
    }
    let total = q[frames - 1];
    if total <= f64::EPSILON {
        return (0..frames)
            .map(|t| t as f64 / (frames - 1) as f64)
            .collect();
    }
    q.iter().map(|&v| v / total).collect()
}

/// Phases from raw frame-to-frame displacement (Eq. 3 as written, no noise handling), for
/// `frames` x `dim` row-major motion.
///
/// # Panics
/// If `motion` holds fewer than `frames x dim` values.
#[must_use]
pub fn raw_phases(motion: &[f32], frames: usize, dim: usize) -> Vec<f64> {
    let mut q = vec![0.0_f64; frames];
    for t in 1..frames {
        let a = &motion[(t - 1) * dim..t * dim];
        let b = &motion[t * dim..(t + 1) * dim];
        let step: f64 = a.iter().zip(b).map(|(x, y)| f64::from(y - x).powi(2)).sum();
        q[t] = q[t - 1] + step.sqrt();
    }
    let total = q.last().copied().unwrap_or(0.0).max(f64::MIN_POSITIVE);
    q.iter().map(|&v| v / total).collect()
}

/// `J G J` with `G` the Gram matrix of the frames and `J` the centring matrix: the Gram of
/// the frames minus their mean. Row-major T x D frames are a column-major D x T matrix `X`;
/// `Xᵀ X` is one blocked f32 matrix product of which only the lower triangle is computed
/// (faer's triangular product, on one thread: the sequences run in parallel already).
fn centred_gram(motion: &[f32], frames: usize, dim: usize) -> DMatrix<f64> {
    use faer::linalg::matmul::triangular::{BlockStructure, matmul};
    let x = faer::MatRef::from_column_major_slice(motion, dim, frames);
    let mut lower = faer::Mat::<f32>::zeros(frames, frames);
    matmul(
        lower.as_mut(),
        BlockStructure::TriangularLower,
        faer::Accum::Replace,
        x.transpose(),
        BlockStructure::Rectangular,
        x,
        BlockStructure::Rectangular,
        1.0,
        faer::Par::Seq,
    );
    let g = DMatrix::from_fn(frames, frames, |a, b| {
        f64::from(lower[(a.max(b), a.min(b))])
    });
    let n = frames as f64;
    let rows: Vec<f64> = (0..frames).map(|a| g.row(a).sum() / n).collect();
    let all = rows.iter().sum::<f64>() / n;
    DMatrix::from_fn(frames, frames, |a, b| g[(a, b)] - rows[a] - rows[b] + all)
}

/// The median of `x` over `2 half + 1` samples centred on each, narrower toward the ends so
/// that it stays centred (the first and last samples are kept).
fn running_median(x: &[f64], half: usize) -> Vec<f64> {
    let n = x.len();
    let mut window = Vec::with_capacity(2 * half + 1);
    (0..n)
        .map(|t| {
            let h = half.min(t).min(n - 1 - t);
            window.clear();
            window.extend_from_slice(&x[t - h..=t + h]);
            window.sort_by(f64::total_cmp);
            window[h]
        })
        .collect()
}

/// A normalized Gaussian of standard deviation `sigma` samples, cut at 3 `sigma`.
fn gaussian(sigma: f64) -> Vec<f64> {
    let r = (3.0 * sigma).ceil() as usize;
    let w: Vec<f64> = (0..=2 * r)
        .map(|i| (-0.5 * ((i as f64 - r as f64) / sigma).powi(2)).exp())
        .collect();
    let total: f64 = w.iter().sum();
    w.into_iter().map(|v| v / total).collect()
}

/// Convolution with a centred, odd-length `kernel`, edge values held (the sequence rests at
/// neutral at both ends).
fn smooth(x: &[f64], kernel: &[f64]) -> Vec<f64> {
    let n = x.len();
    let r = kernel.len() / 2;
    (0..n)
        .map(|t| {
            kernel
                .iter()
                .enumerate()
                .map(|(i, &k)| k * x[(t + i).saturating_sub(r).min(n - 1)])
                .sum()
        })
        .collect()
}

/// A sequence's timing `u(τ)`: phase as a monotone function of normalized time in [0, 1].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TimingCurve {
    /// `u` at `τ_i = i / (n - 1)`, non-decreasing from 0 to 1.
    pub samples: Vec<f32>,
}

impl TimingCurve {
    /// From phases at equally spaced times (made non-decreasing, first 0, last 1).
    #[must_use]
    pub fn new(phases: &[f64]) -> Self {
        let mut samples: Vec<f32> = phases.iter().map(|&u| u.clamp(0.0, 1.0) as f32).collect();
        for i in 1..samples.len() {
            samples[i] = samples[i].max(samples[i - 1]);
        }
        if let Some(first) = samples.first_mut() {
            *first = 0.0;
        }
        if let Some(last) = samples.last_mut() {
            *last = 1.0;
        }
        Self { samples }
    }

    /// Uniform timing `u = τ`.
    #[must_use]
    pub fn uniform() -> Self {
        Self {
            samples: vec![0.0, 1.0],
        }
    }

    /// Phase at normalized time `tau` (clamped to [0, 1]), monotone cubic interpolation.
    #[must_use]
    pub fn phase_at(&self, tau: f64) -> f64 {
        let y = &self.samples;
        let n = y.len();
        if n < 2 {
            return tau.clamp(0.0, 1.0);
        }
        let h = 1.0 / (n - 1) as f64;
        let x = tau.clamp(0.0, 1.0) / h;
        let i = (x.floor() as usize).min(n - 2);
        let s = x - i as f64;
        let (y0, y1) = (f64::from(y[i]), f64::from(y[i + 1]));
        let (m0, m1) = (self.slope(i), self.slope(i + 1));
        let (s2, s3) = (s * s, s * s * s);
        (2.0 * s3 - 3.0 * s2 + 1.0) * y0
            + (s3 - 2.0 * s2 + s) * m0
            + (-2.0 * s3 + 3.0 * s2) * y1
            + (s3 - s2) * m1
    }

    /// Fritsch-Carlson tangent at sample i, in units of "per sample step".
    fn slope(&self, i: usize) -> f64 {
        let y = &self.samples;
        let n = y.len();
        let d = |j: usize| f64::from(y[j + 1]) - f64::from(y[j]);
        if i == 0 {
            return d(0);
        }
        if i == n - 1 {
            return d(n - 2);
        }
        let (a, b) = (d(i - 1), d(i));
        if a <= 0.0 || b <= 0.0 {
            0.0
        } else {
            // Harmonic mean keeps the interpolant monotone.
            2.0 * a * b / (a + b)
        }
    }

    /// Convex blend of several curves, sampled at `samples` equally spaced times (Eq. 15-16
    /// applied to timing). A single curve of weight 1 comes back unchanged.
    #[must_use]
    pub fn blend(curves: &[(&Self, f64)], samples: usize) -> Self {
        let live: Vec<&(&Self, f64)> = curves.iter().filter(|(_, w)| *w > 0.0).collect();
        if let [(only, _)] = live.as_slice() {
            return (*only).clone();
        }
        let total: f64 = live
            .iter()
            .map(|(_, w)| w)
            .sum::<f64>()
            .max(f64::MIN_POSITIVE);
        let n = samples.max(2);
        let phases: Vec<f64> = (0..n)
            .map(|i| {
                let tau = i as f64 / (n - 1) as f64;
                live.iter().map(|(c, w)| w * c.phase_at(tau)).sum::<f64>() / total
            })
            .collect();
        Self::new(&phases)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A smile-like sequence: `frames` of a 2-D motion path embedded in `dim` coordinates, with
    /// a slow ease-in so that uniform time and arc length differ, plus Gaussian noise.
    fn sequence(frames: usize, dim: usize, noise: f32) -> (Vec<f32>, Vec<f64>) {
        let mut state = 7_u64;
        let mut gauss = move || {
            let mut u = || {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                (state >> 11) as f64 / (1u64 << 53) as f64
            };
            let (a, b) = (u().max(1e-12), u());
            ((-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()) as f32
        };
        let mut motion = vec![0.0_f32; frames * dim];
        let mut clean = vec![0.0_f32; frames * dim];
        for t in 0..frames {
            let tau = t as f64 / (frames - 1) as f64;
            let s = (std::f64::consts::PI * tau.powi(2)).sin().powi(2);
            for d in 0..dim {
                let w = ((d * 31 % 17) as f64 / 17.0 - 0.5) * 0.05;
                let v = (w * s) as f32;
                clean[t * dim + d] = v;
                motion[t * dim + d] = v + noise * gauss();
            }
        }
        (motion, raw_phases(&clean, frames, dim))
    }

    #[test]
    fn noise_free_phase_matches_cumulative_displacement() {
        let (motion, truth) = sequence(60, 3000, 0.0);
        let u = phases(&motion, 60, 3000, 4);
        let worst = u
            .iter()
            .zip(&truth)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(worst < 0.03, "phase off by {worst}");
        assert!(u[0] == 0.0 && (u[59] - 1.0).abs() < 1e-12);
        assert!(u.windows(2).all(|w| w[1] >= w[0]));
    }

    #[test]
    fn noisy_phase_stays_close_where_raw_displacement_collapses() {
        let (motion, truth) = sequence(60, 20_000, 0.004);
        let robust = phases(&motion, 60, 20_000, 4);
        let raw = raw_phases(&motion, 60, 20_000);
        let err = |u: &[f64]| {
            u.iter()
                .zip(&truth)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max)
        };
        assert!(err(&robust) < 0.06, "robust phase off by {}", err(&robust));
        assert!(
            err(&raw) > 2.0 * err(&robust),
            "raw {} vs robust {}",
            err(&raw),
            err(&robust)
        );
    }

    /// An expression's level at frame `t` of 90: onset over frames 10-30, hold to 60, release
    /// to 80.
    fn onset_hold_release(t: usize) -> f64 {
        match t {
            11..=30 => (t - 10) as f64 / 20.0,
            31..=60 => 1.0,
            61..=80 => (80 - t) as f64 / 20.0,
            _ => 0.0,
        }
    }

    #[test]
    fn a_blink_on_a_hold_does_not_move_the_later_phases() {
        // A blink (frames 40-45) on the hold, in coordinates the expression hardly moves.
        let (frames, dim) = (90, 600);
        let take = |blink: bool| -> Vec<f32> {
            (0..frames * dim)
                .map(|i| {
                    let (t, d) = (i / dim, i % dim);
                    let face = onset_hold_release(t) * if d < 400 { 0.01 } else { 0.001 };
                    let eyelid = if blink && d >= 500 && (40..=45).contains(&t) {
                        0.02
                    } else {
                        0.0
                    };
                    (face + eyelid) as f32
                })
                .collect()
        };
        let (clean, blinking) = (take(false), take(true));
        let worst = |a: &[f64], b: &[f64]| {
            a.iter()
                .zip(b)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max)
        };
        let moved = worst(
            &phases(&blinking, frames, dim, 8),
            &phases(&clean, frames, dim, 8),
        );
        let raw_moved = worst(
            &raw_phases(&blinking, frames, dim),
            &raw_phases(&clean, frames, dim),
        );
        assert!(moved < 0.01, "the blink moved the phases by {moved}");
        assert!(
            raw_moved > 0.1,
            "the blink is too small to test with: raw phases moved {raw_moved}"
        );
    }

    #[test]
    fn smooth_tracking_noise_moves_the_phases_little() {
        // In 600 coordinates, plus a tracker's slowly wandering error: AR(1) (rho 0.9) in 3
        // spatial patterns.
        let (frames, dim) = (90, 600);
        let mut state = 11_u64;
        let mut uniform = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let mut ar = [0.0_f64; 3];
        let mut wander = vec![[0.0_f64; 3]; frames];
        for w in &mut wander {
            for a in &mut ar {
                *a = 0.9 * *a + 0.19 * 3.46 * uniform();
            }
            *w = ar;
        }
        let take = |noisy: bool| -> Vec<f32> {
            (0..frames * dim)
                .map(|i| {
                    let (t, d) = (i / dim, i % dim);
                    let face = onset_hold_release(t) * if d % 3 == 0 { 0.01 } else { -0.004 };
                    let noise: f64 = (0..3)
                        .map(|f| wander[t][f] * (((d * (7 + 5 * f)) % 13) as f64 / 13.0 - 0.5))
                        .sum();
                    (face + if noisy { 0.002 * noise } else { 0.0 }) as f32
                })
                .collect()
        };
        let (clean, noisy) = (take(false), take(true));
        let moved = phases(&noisy, frames, dim, 8)
            .iter()
            .zip(phases(&clean, frames, dim, 8))
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        // Measured: 0.014, against 0.037 with the 3-tap smoothing this one replaced.
        assert!(
            moved < 0.025,
            "the tracker's error moved the phases by {moved}"
        );
    }

    #[test]
    fn a_running_median_keeps_monotone_stretches_and_takes_out_a_short_excursion() {
        let ramp: Vec<f64> = (0..20).map(|t| f64::from(t).sqrt()).collect();
        assert_eq!(running_median(&ramp, 3), ramp);
        let mut hold = vec![1.0; 20];
        hold[9] = 5.0;
        hold[10] = 4.0;
        assert_eq!(running_median(&hold, 3), vec![1.0; 20]);
    }

    #[test]
    fn timing_curve_interpolates_monotonically_through_samples() {
        let c = TimingCurve::new(&[0.0, 0.05, 0.05, 0.6, 0.9, 1.0]);
        for (i, &s) in c.samples.iter().enumerate() {
            assert!((c.phase_at(i as f64 / 5.0) - f64::from(s)).abs() < 1e-6);
        }
        let mut last = -1.0;
        for i in 0..=1000 {
            let u = c.phase_at(f64::from(i) / 1000.0);
            assert!(u >= last - 1e-12, "not monotone at {i}: {u} < {last}");
            last = u;
        }
        // Flat stretch stays flat.
        assert!((c.phase_at(0.3) - 0.05).abs() < 1e-9);
    }

    #[test]
    fn blend_of_one_curve_is_that_curve_and_blends_are_convex() {
        let a = TimingCurve::new(&[0.0, 0.2, 0.5, 1.0]);
        let b = TimingCurve::uniform();
        assert_eq!(TimingCurve::blend(&[(&a, 1.0), (&b, 0.0)], 50), a);
        let m = TimingCurve::blend(&[(&a, 0.5), (&b, 0.5)], 31);
        let tau = 0.4;
        let want = 0.5 * a.phase_at(tau) + 0.5 * b.phase_at(tau);
        assert!((m.phase_at(tau) - want).abs() < 1e-3);
    }
}
