//! The probability-simplex least squares that Eq. 17's convex weights solve:
//! `min_α αᵀ H α - 2 bᵀ α` subject to `α ≥ 0`, `Σ α = 1`,
//! with `H` symmetric positive semi-definite (a Gram matrix of cells, [`super::CellSpace`]).
//!
//! Accelerated projected gradient (FISTA, Beck & Teboulle 2009) with an adaptive restart of the
//! momentum whenever it points uphill (O'Donoghue & Candès 2015), and the sort-based Euclidean
//! projection onto the simplex (Duchi et al. 2008). The problems here are small (one weight per
//! training person or expression type), so `H` is dense and its largest eigenvalue exact.

use nalgebra::{DMatrix, SymmetricEigen};

/// `min_α αᵀ H α - 2 bᵀ α` over the probability simplex
/// (`α ≥ 0`, `Σ α = 1`): accelerated projected gradient (FISTA with restart),
/// step `1 / (2 λ_{max}(H))`, until no weight moves by more than 1e-12.
#[must_use]
pub fn simplex_least_squares(h: &DMatrix<f64>, b: &[f64]) -> Vec<f64> {
    let n = b.len();
    if n == 1 {
        return vec![1.0];
    }
    let lmax = SymmetricEigen::new(h.clone()).eigenvalues.max();
    if !(lmax.is_finite() && lmax > 0.0) {
        return vec![1.0 / n as f64; n];
    }
    let step = 0.5 / lmax;
    let gradient = |x: &[f64]| -> Vec<f64> {
        (0..n)
            .map(|i| 2.0 * ((0..n).map(|j| h[(i, j)] * x[j]).sum::<f64>() - b[i]))
            .collect()
    };
    let mut x = vec![1.0 / n as f64; n];
    let mut y = x.clone();
    let mut t = 1.0_f64;
    for _ in 0..100_000 {
        let g = gradient(&y);
        let next = project_simplex(
            &y.iter()
                .zip(&g)
                .map(|(v, d)| v - step * d)
                .collect::<Vec<_>>(),
        );
        let moved: Vec<f64> = next.iter().zip(&x).map(|(a, b)| a - b).collect();
        let change = moved.iter().fold(0.0_f64, |m, d| m.max(d.abs()));
        // Restart the momentum when it points uphill.
        let uphill = g.iter().zip(&moved).map(|(a, b)| a * b).sum::<f64>() > 0.0;
        let t_next = if uphill {
            1.0
        } else {
            f64::midpoint(1.0, (1.0 + 4.0 * t * t).sqrt())
        };
        let beta = if uphill { 0.0 } else { (t - 1.0) / t_next };
        y = next.iter().zip(&moved).map(|(a, d)| a + beta * d).collect();
        x = next;
        t = t_next;
        if change < 1e-12 {
            break;
        }
    }
    x
}

/// Euclidean projection onto the probability simplex (sort-based, Duchi et al. 2008).
fn project_simplex(v: &[f64]) -> Vec<f64> {
    let mut u = v.to_vec();
    u.sort_by(|a, b| b.total_cmp(a));
    let mut sum = 0.0;
    let mut theta = 0.0;
    for (j, &uj) in u.iter().enumerate() {
        sum += uj;
        let candidate = (sum - 1.0) / (j + 1) as f64;
        if uj - candidate > 0.0 {
            theta = candidate;
        }
    }
    v.iter().map(|x| (x - theta).max(0.0)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn simplex_projection_lands_on_the_simplex() {
        for v in [
            vec![0.2, 0.3, 0.5],
            vec![3.0, -1.0, 0.5],
            vec![-2.0, -2.0, -2.0],
            vec![0.9, 0.9],
        ] {
            let x = project_simplex(&v);
            assert!(
                (x.iter().sum::<f64>() - 1.0).abs() < 1e-12,
                "{v:?} -> {x:?}"
            );
            assert!(x.iter().all(|&a| a >= 0.0));
        }
        // A point already on the simplex stays where it is.
        let x = project_simplex(&[0.2, 0.3, 0.5]);
        assert!((x[0] - 0.2).abs() < 1e-12 && (x[2] - 0.5).abs() < 1e-12);
    }
}
