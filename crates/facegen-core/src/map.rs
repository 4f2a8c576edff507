//! Mapping (Eq. 4-6): a generalized radial basis function from the unit circle to the motion.
//!
//! For a manifold point `x = (cos 2 pi u, sin 2 pi u)` the kernel vector is
//! `ψ(x) = [φ(|x - z_1|), ..., φ(|x - z_N|), 1, x_1, x_2]ᵀ` with centres
//! `z_j = (cos 2 pi j / N, sin 2 pi j / N)` (Eq. 4), and a sequence's motion is
//! `m_t = B ψ(x_t)` (Eq. 5). `B` solves the ridge-regularized least squares
//! `min_B Σ_t |m_t - B ψ(x_t)|² + λ |B_φ|²` (Eq. 6), where only the
//! kernel part `B_φ` is penalised, so constants (the neutral face) are reproduced exactly.
//! With drift (see [`crate::kernel`]) `ψ` has two more, unpenalised, entries. The system
//! solved is K x K, never one over vertices.
//!
//! Coefficients are stored term-major: row `k` of a `K x D` matrix is what kernel term `k`
//! contributes to the `D` outputs (3 x vertices for motion, 7 for head pose).

use crate::kernel::KernelSpace;
use crate::{Error, Result};
use nalgebra::{DMatrix, DVector};

impl KernelSpace {
    /// The (K x T) matrix `P = (Ψᵀ Ψ + λ R)⁻¹ Ψᵀ` that maps T samples at
    /// `phases` to GRBF coefficients (Eq. 6); `smoothing` is relative to the mean kernel energy.
    pub(crate) fn solver(&self, phases: &[f64], smoothing: f64) -> Result<DMatrix<f64>> {
        let k = self.len();
        let t = phases.len();
        let mut psi = DMatrix::<f64>::zeros(t, k);
        let mut row = vec![0.0_f32; k];
        for (i, &u) in phases.iter().enumerate() {
            self.psi_into(u, &mut row);
            for (j, &v) in row.iter().enumerate() {
                psi[(i, j)] = f64::from(v);
            }
        }
        let mut normal = psi.transpose() * &psi;
        let energy: f64 =
            (0..self.centers).map(|j| normal[(j, j)]).sum::<f64>() / self.centers as f64;
        let ridge = smoothing * energy.max(f64::EPSILON) + 1e-12 * energy.max(1.0);
        // The kernel terms and the drift terms (which could otherwise trade off against them on
        // a take that does return) share the ridge; the polynomial block gets a vanishing one,
        // only to keep the system definite when phases do not span the circle.
        let polynomial = self.centers..self.centers + 3;
        for j in 0..k {
            normal[(j, j)] += if polynomial.contains(&j) {
                1e-12 * energy.max(1.0)
            } else {
                ridge
            };
        }
        let chol = normal.cholesky().ok_or_else(|| {
            Error::Numeric(format!(
                "the GRBF system ({k} x {k}) is not positive definite; try more smoothing or fewer centres"
            ))
        })?;
        Ok(chol.solve(&psi.transpose()))
    }

    /// Fits term-major coefficients (K x D) to `samples` (T x D, row-major, f32) at `phases`.
    pub(crate) fn fit(&self, phases: &[f64], samples: &[f32], smoothing: f64) -> Result<Vec<f32>> {
        let d = samples.len() / phases.len().max(1);
        let mut out = vec![0.0; self.len() * d];
        self.fit_into(phases, samples, smoothing, &mut out)?;
        Ok(out)
    }

    /// [`KernelSpace::fit`] into `out` (K x D, every value written).
    pub(crate) fn fit_into(
        &self,
        phases: &[f64],
        samples: &[f32],
        smoothing: f64,
        out: &mut [f32],
    ) -> Result<()> {
        let t = phases.len();
        let d = samples.len() / t.max(1);
        let solver = self.solver(phases, smoothing)?;
        apply_solver_into(&solver, samples, d, out);
        Ok(())
    }
}

/// `coefficients = P samples`: (K x T) times (T x D), as blocked f64 matrix products over
/// chunks of D (P can be ill-conditioned when smoothing is tiny, so no f32 products).
/// A chunk of row-major T x D samples is a column-major (chunk x T) matrix `X`, and `X Pᵀ`
/// (faer's product, on one thread per chunk) gives that chunk of every term's row of the
/// term-major K x D result. Each worker reuses its chunk's buffers.
#[must_use]
pub fn apply_solver(solver: &DMatrix<f64>, samples: &[f32], d: usize) -> Vec<f32> {
    let mut out = vec![0.0_f32; solver.nrows() * d];
    apply_solver_into(solver, samples, d, &mut out);
    out
}

/// [`apply_solver`] into `out` (K x D), every value of which is written.
///
/// # Panics
/// If `samples` or `out` do not match the solver and `d`.
pub fn apply_solver_into(solver: &DMatrix<f64>, samples: &[f32], d: usize, out: &mut [f32]) {
    use crate::par::prelude::*;
    const CHUNK: usize = 4096;
    let (k, t) = solver.shape();
    assert_eq!(samples.len(), t * d, "samples do not match the solver");
    assert_eq!(out.len(), k * d, "output does not match the solver");
    let p_t = faer::Mat::<f64>::from_fn(t, k, |a, b| solver[(b, a)]);
    let mut pieces: Vec<Vec<&mut [f32]>> = (0..d.div_ceil(CHUNK))
        .map(|_| Vec::with_capacity(k))
        .collect();
    for row in out.chunks_mut(d.max(1)) {
        for (i, piece) in row.chunks_mut(CHUNK).enumerate() {
            pieces[i].push(piece);
        }
    }
    let buffers = || (Vec::<f64>::new(), faer::Mat::<f64>::zeros(CHUNK, k));
    pieces
        .into_par_iter()
        .enumerate()
        .for_each_init(buffers, |(x, product), (i, rows)| {
            let start = i * CHUNK;
            let width = rows.first().map_or(0, |r| r.len());
            // Column `frame` of `x` is that frame's piece, converted as one run of memory.
            x.clear();
            for frame in 0..t {
                let piece = &samples[frame * d + start..frame * d + start + width];
                x.extend(piece.iter().map(|&v| f64::from(v)));
            }
            let x = faer::MatRef::from_column_major_slice(x, width, t);
            faer::linalg::matmul::matmul(
                product.as_mut().subrows_mut(0, width),
                faer::Accum::Replace,
                x,
                p_t.as_ref(),
                1.0,
                faer::Par::Seq,
            );
            for (term, row) in rows.into_iter().enumerate() {
                for (o, &v) in row.iter_mut().zip(product.col(term).iter()) {
                    *o = v as f32;
                }
            }
        });
}

/// `out = base + coefficientsᵀ psi`: evaluates term-major coefficients (K x D) at one kernel
/// vector. The per-frame path: allocates nothing; large outputs are split across threads.
pub fn evaluate_into(coefficients: &[f32], psi: &[f32], base: Option<&[f32]>, out: &mut [f32]) {
    product_into(
        coefficients,
        psi,
        base.map_or(Start::Zero, Start::Base),
        out,
    );
}

/// `out += coefficientsᵀ psi`, as [`evaluate_into`].
pub fn accumulate_into(coefficients: &[f32], psi: &[f32], out: &mut [f32]) {
    product_into(coefficients, psi, Start::Out, out);
}

/// What a product adds to.
#[derive(Clone, Copy)]
enum Start<'a> {
    Zero,
    Base(&'a [f32]),
    Out,
}

fn product_into(coefficients: &[f32], psi: &[f32], start: Start<'_>, out: &mut [f32]) {
    use crate::par::prelude::*;
    /// Below this many outputs one thread is faster than waking others.
    const PARALLEL_FROM: usize = 16_384;
    let d = out.len();
    assert_eq!(
        coefficients.len(),
        psi.len() * d,
        "coefficients do not match the output"
    );
    // Blocks of 16 outputs stay in registers while every term's coefficients stream past once.
    let part = |first: usize, out: &mut [f32]| {
        const LANES: usize = 16;
        for (b, block) in out.chunks_mut(LANES).enumerate() {
            let at = first + b * LANES;
            let n = block.len();
            let mut acc = [0.0_f32; LANES];
            match start {
                Start::Zero => {}
                Start::Base(base) => acc[..n].copy_from_slice(&base[at..at + n]),
                Start::Out => acc[..n].copy_from_slice(block),
            }
            if n == LANES {
                for (k, &w) in psi.iter().enumerate() {
                    let row: &[f32; LANES] = coefficients[k * d + at..k * d + at + LANES]
                        .try_into()
                        .unwrap_or(&[0.0; LANES]);
                    for l in 0..LANES {
                        acc[l] += w * row[l];
                    }
                }
            } else {
                for (k, &w) in psi.iter().enumerate() {
                    for (a, &c) in acc[..n]
                        .iter_mut()
                        .zip(&coefficients[k * d + at..k * d + at + n])
                    {
                        *a += w * c;
                    }
                }
            }
            block.copy_from_slice(&acc[..n]);
        }
    };
    if d < PARALLEL_FROM {
        part(0, out);
    } else {
        let chunk = d.div_ceil(crate::par::threads()).next_multiple_of(64);
        out.par_chunks_mut(chunk)
            .enumerate()
            .for_each(|(i, o)| part(i * chunk, o));
    }
}

/// Mean kernel Gram matrix over the cycle, `∫₀¹ ψ(u) ψ(u)ᵀ du` (K x K), by
/// `samples` points: the metric that turns coefficient differences into motion differences.
#[must_use]
pub fn cycle_gram(space: &KernelSpace, samples: usize) -> DMatrix<f64> {
    let k = space.len();
    let mut g = DMatrix::<f64>::zeros(k, k);
    let mut psi = vec![0.0_f32; k];
    for i in 0..samples {
        space.psi_into(i as f64 / samples as f64, &mut psi);
        let v = DVector::from_iterator(k, psi.iter().map(|&x| f64::from(x)));
        g += &v * v.transpose();
    }
    g / samples as f64
}

/// The inner product training decomposes and fills the motion and head cells in: their motion
/// over one cycle ([`cycle_gram`], as Eq. 17 measures it in [`crate::estimate`]).
pub(crate) fn cell_metric(kernel: &KernelSpace) -> DMatrix<f64> {
    cycle_gram(kernel, 1024)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::Kernel;

    fn phases(t: usize) -> Vec<f64> {
        (0..t).map(|i| i as f64 / (t - 1) as f64).collect()
    }

    #[test]
    fn reproduces_samples_that_lie_in_the_span() {
        // Any target that is itself B psi(x) for some B is reproduced exactly (no smoothing).
        for kernel in [Kernel::Gaussian, Kernel::ThinPlate] {
            let space = KernelSpace::new(kernel, 10, 1.0);
            let t = 40;
            let ph = phases(t);
            let d = 5;
            let truth: Vec<f32> = (0..space.len() * d)
                .map(|i| ((i * 37 % 11) as f32 - 5.0) * 0.1)
                .collect();
            let mut samples = vec![0.0_f32; t * d];
            for (i, &u) in ph.iter().enumerate() {
                evaluate_into(
                    &truth,
                    &space.psi(u),
                    None,
                    &mut samples[i * d..(i + 1) * d],
                );
            }
            let fitted = space.fit(&ph, &samples, 0.0).unwrap();
            let mut out = vec![0.0_f32; d];
            for (i, &u) in ph.iter().enumerate() {
                evaluate_into(&fitted, &space.psi(u), None, &mut out);
                for (a, b) in out.iter().zip(&samples[i * d..(i + 1) * d]) {
                    assert!((a - b).abs() < 1e-4, "{kernel}: frame {i}: {a} vs {b}");
                }
            }
        }
    }

    #[test]
    fn smooth_cycle_is_fitted_closely_with_default_smoothing() {
        let space = KernelSpace::new(Kernel::Gaussian, 16, 1.0);
        let t = 60;
        let ph = phases(t);
        // A neutral-to-neutral bump plus a constant offset (the neutral face).
        let samples: Vec<f32> = ph
            .iter()
            .flat_map(|&u| {
                let bump = (std::f64::consts::PI * u).sin().powi(2);
                [(3.0 + bump) as f32, (-1.0 + 0.5 * bump * bump) as f32]
            })
            .collect();
        let fitted = space.fit(&ph, &samples, 1e-3).unwrap();
        let mut out = [0.0_f32; 2];
        let mut worst = 0.0_f32;
        for (i, &u) in ph.iter().enumerate() {
            evaluate_into(&fitted, &space.psi(u), None, &mut out);
            worst = worst
                .max((out[0] - samples[2 * i]).abs())
                .max((out[1] - samples[2 * i + 1]).abs());
        }
        assert!(
            worst < 2e-3,
            "worst fit error {worst} on a unit-amplitude bump"
        );
    }

    #[test]
    fn constant_offset_is_reproduced_exactly_under_smoothing() {
        let space = KernelSpace::new(Kernel::Gaussian, 12, 1.0);
        let ph = phases(30);
        let samples = vec![7.5_f32; 30];
        let fitted = space.fit(&ph, &samples, 10.0).unwrap();
        let mut out = [0.0_f32];
        evaluate_into(&fitted, &space.psi(0.37), None, &mut out);
        assert!(
            (out[0] - 7.5).abs() < 1e-4,
            "constant came back as {}",
            out[0]
        );
    }
}
