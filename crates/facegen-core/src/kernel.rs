//! The kernel of the GRBF mapping (Eq. 4): one home for `φ`, the kernel vector `ψ(x)` and the
//! range each of its terms takes on the unit circle.
//!
//! For phase `u` the manifold point is `x = (cos 2πu, sin 2πu)` (Eq. 3) and the kernel vector is
//!
//! ```text
//! ψ(x) = [φ(|x − z₁|), …, φ(|x − z_N|), 1, x₁, x₂]ᵀ      (K = N + 3 terms)
//! ```
//!
//! with `N` centres `z_j = (cos 2πj/N, sin 2πj/N)` equally spaced on the circle. A kernel space
//! with `drift` appends two terms that are not periodic, `d(u) = u` and `b(u) = 4u(1 − u)` on
//! `[0, 1]` (so `K = N + 5`). The circle's terms take the same value at `u = 0` and `u = 1`;
//! `d` carries whatever differs between a take's first and last frames (a head that does not come
//! back, a face that does not fully return to neutral), and `b` the difference of its slopes
//! there (a head still drifting as the take ends), which the circle's terms could only smooth
//! over. `|x − z_j|` is
//! the chord `2 |sin((2πu − 2πj/N) / 2)|`, in `[0, 2]`. Two kernels:
//!
//! - Gaussian, `φ(r) = exp(−r² / 2σ²)`, `σ` = width × the chord between neighbouring centres:
//!   values in `(0, 1]`;
//! - thin-plate spline, `φ(r) = r² ln r` (scale-free): values in `[−1/(2e), 4 ln 2]`
//!   (minimum at `r = e^{−1/2}`, maximum at `r = 2`).
//!
//! The model file, the training stages, the synthesis, the glTF writer and the viewer all take
//! `ψ` and its ranges from here. [`MAX_CENTERS`] bounds `N`, so one frame's kernel vector fits a
//! stack buffer of [`MAX_LEN`] floats.

use serde::{Deserialize, Serialize};

/// Most GRBF centres a model may have.
pub const MAX_CENTERS: usize = 256;

/// Longest kernel vector: [`MAX_CENTERS`] kernel terms, the polynomial `[1, x₁, x₂]` and the
/// [`DRIFT_TERMS`].
pub const MAX_LEN: usize = MAX_CENTERS + 3 + DRIFT_TERMS;

/// Terms a kernel space with drift adds: `d(u)` and `b(u)` (module docs).
pub const DRIFT_TERMS: usize = 2;

/// Radial basis function `φ` of the GRBF mapping (Eq. 4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Kernel {
    /// `φ(r) = exp(−r² / 2σ²)`, σ = `kernel_width` × the chord between centres.
    Gaussian,
    /// `φ(r) = r² ln r` (scale-free; `kernel_width` is ignored).
    ThinPlate,
}

impl std::fmt::Display for Kernel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Gaussian => "gaussian",
            Self::ThinPlate => "thin-plate",
        })
    }
}

/// The kernel space shared by every sequence of a model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct KernelSpace {
    /// The basis function `φ`.
    pub kernel: Kernel,
    /// `N`, centres evenly spaced on the unit circle.
    pub centers: usize,
    /// Gaussian sigma on the unit circle (chord length units).
    pub sigma: f64,
    /// Whether `ψ` ends with the drift terms `d(u), b(u)` (module docs). Model files written before it
    /// existed have none.
    #[serde(default)]
    pub drift: bool,
}

impl KernelSpace {
    #[must_use]
    /// `centers` centres with a Gaussian width of `width` times the chord between neighbours.
    pub fn new(kernel: Kernel, centers: usize, width: f64) -> Self {
        let chord = 2.0 * (std::f64::consts::PI / centers as f64).sin();
        Self {
            kernel,
            centers,
            sigma: width * chord,
            drift: false,
        }
    }

    /// The same space with (or without) the drift terms.
    #[must_use]
    pub fn with_drift(mut self, drift: bool) -> Self {
        self.drift = drift;
        self
    }

    /// Length K of the kernel vector: N + 3, and 2 more with drift.
    #[must_use]
    pub fn len(&self) -> usize {
        self.centers + 3 + if self.drift { DRIFT_TERMS } else { 0 }
    }

    /// Always false: a kernel space has at least the polynomial terms.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        false
    }

    /// `psi(x(u))` for phase `u` into `out` (length K). Any real `u` wraps: the circle's terms
    /// are periodic, and the drift terms read `u` on `[0, 1]`, repeated (`1.25` reads as `0.25`,
    /// while `1` stays `1`: the end of a take, not its start).
    pub fn psi_into(&self, phase: f64, out: &mut [f32]) {
        assert_eq!(out.len(), self.len(), "kernel vector has the wrong length");
        let n = self.centers;
        let angle = std::f64::consts::TAU * phase;
        for (j, o) in out[..n].iter_mut().enumerate() {
            // |x - z_j| on the unit circle is the chord 2 |sin((angle - a_j) / 2)|.
            let r = 2.0
                * ((angle - std::f64::consts::TAU * j as f64 / n as f64) / 2.0)
                    .sin()
                    .abs();
            *o = self.phi(r) as f32;
        }
        out[n] = 1.0;
        out[n + 1] = angle.cos() as f32;
        out[n + 2] = angle.sin() as f32;
        if self.drift {
            let d = drift_phase(phase);
            out[n + 3] = d as f32;
            out[n + 4] = (4.0 * d * (1.0 - d)) as f32;
        }
    }

    /// `psi(x(u))` as a new vector.
    #[must_use]
    pub fn psi(&self, phase: f64) -> Vec<f32> {
        let mut out = vec![0.0; self.len()];
        self.psi_into(phase, &mut out);
        out
    }

    /// `φ(r)` for a chord `r` in `[0, 2]`.
    #[must_use]
    pub fn phi(&self, r: f64) -> f64 {
        match self.kernel {
            Kernel::Gaussian => (-r * r / (2.0 * self.sigma * self.sigma)).exp(),
            Kernel::ThinPlate => {
                if r <= 1e-12 {
                    0.0
                } else {
                    r * r * r.ln()
                }
            }
        }
    }

    /// `[lo, hi]`: the values kernel term `k` takes over the whole circle (module docs). The
    /// constant term is `[1, 1]`, `cos` and `sin` are `[−1, 1]`, the drift terms `[0, 1]`.
    #[must_use]
    pub fn term_range(&self, k: usize) -> (f64, f64) {
        use std::cmp::Ordering;
        match (k.cmp(&self.centers), self.kernel) {
            (Ordering::Less, Kernel::Gaussian) => (0.0, 1.0),
            (Ordering::Less, Kernel::ThinPlate) => {
                (-0.5 / std::f64::consts::E, 4.0 * std::f64::consts::LN_2)
            }
            (Ordering::Equal, _) => (1.0, 1.0),
            _ if k >= self.centers + 3 => (0.0, 1.0),
            (Ordering::Greater, _) => (-1.0, 1.0),
        }
    }

    /// Name of kernel term `k`: `rbf07` (centre 7 of N), `const`, `cos`, `sin`, `drift`,
    /// `bend`.
    #[must_use]
    pub fn term_name(&self, k: usize) -> String {
        let n = self.centers;
        match k.checked_sub(n) {
            None => format!("rbf{k:0width$}", width = (n - 1).to_string().len().max(2)),
            Some(0) => "const".to_owned(),
            Some(1) => "cos".to_owned(),
            Some(2) => "sin".to_owned(),
            Some(3) => "drift".to_owned(),
            Some(_) => "bend".to_owned(),
        }
    }
}

/// `u` on `(0, 1]` (and `0` at `0`), repeated with period 1 elsewhere.
fn drift_phase(u: f64) -> f64 {
    if u > 0.0 {
        u - (u.ceil() - 1.0)
    } else {
        u - u.floor()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kernel_vector_has_polynomial_tail_and_wraps() {
        let space = KernelSpace::new(Kernel::Gaussian, 8, 1.0);
        let a = space.psi(0.25);
        assert_eq!(a.len(), 11);
        assert!((a[8] - 1.0).abs() < 1e-7);
        assert!(a[9].abs() < 1e-6 && (a[10] - 1.0).abs() < 1e-6);
        let b = space.psi(1.25);
        for (x, y) in a.iter().zip(&b) {
            assert!(
                (x - y).abs() < 1e-5,
                "phase 0.25 and 1.25 differ: {x} vs {y}"
            );
        }
        // A Gaussian centre at phase 2/8 = 0.25 is at its peak there.
        assert!((a[2] - 1.0).abs() < 1e-6);
    }

    #[test]
    fn drift_term_tells_the_end_of_a_take_from_its_start() {
        let periodic = KernelSpace::new(Kernel::Gaussian, 8, 1.0);
        let space = periodic.clone().with_drift(true);
        assert_eq!(space.len(), periodic.len() + DRIFT_TERMS);
        assert_eq!(space.term_name(11), "drift");
        assert_eq!(space.term_name(12), "bend");
        assert_eq!(space.term_range(11), (0.0, 1.0));
        assert_eq!(space.term_range(12), (0.0, 1.0));
        let (start, end) = (space.psi(0.0), space.psi(1.0));
        // The circle's terms agree at both ends; only the drift term differs.
        for k in 0..11 {
            assert!((start[k] - end[k]).abs() < 1e-6, "term {k}");
            assert!((start[k] - periodic.psi(0.0)[k]).abs() < 1e-7);
        }
        assert_eq!((start[11], end[11]), (0.0, 1.0));
        assert_eq!((start[12], end[12]), (0.0, 0.0));
        assert!((space.psi(0.5)[12] - 1.0).abs() < 1e-7);
        assert!((space.psi(0.3)[11] - 0.3).abs() < 1e-7);
        assert!((space.psi(1.25)[11] - 0.25).abs() < 1e-6);
        assert!((space.psi(2.0)[11] - 1.0).abs() < 1e-7);
        assert!((space.psi(-0.25)[11] - 0.75).abs() < 1e-6);
    }

    #[test]
    fn term_ranges_contain_every_kernel_value() {
        for kernel in [Kernel::Gaussian, Kernel::ThinPlate] {
            let space = KernelSpace::new(kernel, 12, 1.0).with_drift(true);
            let mut seen = vec![(f64::INFINITY, f64::NEG_INFINITY); space.len()];
            for i in 0..=4000 {
                let psi = space.psi(f64::from(i) / 4000.0);
                for (k, &p) in psi.iter().enumerate() {
                    let (lo, hi) = space.term_range(k);
                    let p = f64::from(p);
                    assert!(
                        p >= lo - 1e-6 && p <= hi + 1e-6,
                        "{kernel} term {k}: {p} outside [{lo}, {hi}]"
                    );
                    seen[k] = (seen[k].0.min(p), seen[k].1.max(p));
                }
            }
            // The ranges are tight where the kernel reaches them (so targets are not inflated).
            for (k, (lo_seen, hi_seen)) in seen.iter().enumerate() {
                let (lo, hi) = space.term_range(k);
                assert!(
                    (hi - hi_seen).abs() < 1e-3,
                    "{kernel} term {k}: max {hi_seen} vs {hi}"
                );
                if kernel == Kernel::ThinPlate || k >= space.centers {
                    assert!(
                        (lo - lo_seen).abs() < 1e-3,
                        "{kernel} term {k}: min {lo_seen} vs {lo}"
                    );
                }
            }
        }
    }
}
