//! Benchmark of the HOSVD (Eq. 7) at many cells: `decompose::hosvd` and `Tucker::cells` (every
//! cell rebuilt from the basis, as training's evaluate stage does) beside a straightforward
//! implementation of the same stages in the same run: the Gram by one f64 dot product per pair
//! of cells, nalgebra's eigendecomposition, the basis `F = M V Σ⁻¹` and the cells by one pass
//! over memory per output. Not a test: it prints seconds, GFMA/s and the ratios.
//!
//! `cargo bench -p facegen-core --bench decompose [-- PERSONS EXPRESSIONS DIM RANK]`
//! (default 95 x 14 cells of 14,848 random numbers, coefficient rank 600: FaMoS's persons, half
//! its types, cells 1/66 of the ICT rig's; the Gram and the basis scale with D, the
//! eigendecomposition does not). `-- 95 28 203 150` is the head motion's HOSVD at FaMoS size.

use std::time::Instant;

use facegen_core::decompose::{Rank, hosvd, symmetric_eigen};
use nalgebra::{DMatrix, SymmetricEigen};

fn seconds(run: impl FnOnce()) -> f64 {
    let start = Instant::now();
    run();
    start.elapsed().as_secs_f64()
}

fn main() {
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let [persons, expressions, dim, rank] = match args[..] {
        [p, x, d, r] => [p, x, d, r],
        _ => [95, 14, 14_848, 600],
    };
    let n = persons * expressions;
    let mut state = 0x9e37_79b9_7f4a_7c15_u64;
    let cells: Vec<Vec<f32>> = (0..n)
        .map(|_| {
            (0..dim)
                .map(|_| {
                    state ^= state << 13;
                    state ^= state >> 7;
                    state ^= state << 17;
                    (state >> 40) as f32 / 16_777_216.0 - 0.5
                })
                .collect()
        })
        .collect();
    let refs: Vec<&[f32]> = cells.iter().map(Vec::as_slice).collect();
    let all: Vec<(usize, usize)> = (0..persons)
        .flat_map(|p| (0..expressions).map(move |e| (p, e)))
        .collect();
    println!("{persons} x {expressions} cells of {dim}, coefficient rank {rank}");

    let mut tucker = None;
    let ranks = [Rank::Full, Rank::Full, Rank::Fixed(rank)];
    let hosvd_s = seconds(|| tucker = Some(hosvd(&refs, persons, expressions, ranks).unwrap()));
    let tucker = tucker.unwrap();
    let cells_s = seconds(|| assert_eq!(tucker.cells(&all).len(), n));

    // The straightforward stages.
    let mut gram = DMatrix::<f64>::zeros(n, n);
    let gram_s = seconds(|| {
        for a in 0..n {
            for b in a..n {
                let d: f64 = cells[a]
                    .iter()
                    .zip(&cells[b])
                    .map(|(x, y)| f64::from(*x) * f64::from(*y))
                    .sum();
                gram[(a, b)] = d;
                gram[(b, a)] = d;
            }
        }
    });
    let mut eig = None;
    let eig_s = seconds(|| eig = Some(SymmetricEigen::new(gram.clone())));
    let eig = eig.unwrap();
    let combine = |weights: &dyn Fn(usize) -> f32, rows: &[&[f32]]| {
        let mut out = vec![0.0_f32; dim];
        for (c, row) in rows.iter().enumerate() {
            let w = weights(c);
            for (o, &x) in out.iter_mut().zip(*row) {
                *o += w * x;
            }
        }
        out
    };
    let basis_s = seconds(|| {
        for k in 0..rank {
            let s = eig.eigenvalues[k].abs().sqrt().max(1e-30);
            let v = |c: usize| (eig.eigenvectors[(c, k)] / s) as f32;
            std::hint::black_box(combine(&v, &refs));
        }
    });
    let basis: Vec<&[f32]> = tucker.basis.chunks_exact(dim).collect();
    let plain_cells_s = seconds(|| {
        for &(p, e) in &all {
            let w = tucker.basis_weights(tucker.style_of(p), tucker.expression_of(e));
            std::hint::black_box(combine(&|k| w[k] as f32, &basis));
        }
    });

    let gfma = |fma: f64, s: f64| fma / s / 1e9;
    let (nf, df, rf) = (n as f64, dim as f64, rank as f64);
    let plain = gram_s + eig_s + basis_s;
    println!(
        "straightforward: Gram {gram_s:.2} s ({:.2} GFMA/s), eigen {eig_s:.2} s, basis {basis_s:.2} s ({:.2} GFMA/s): {plain:.2} s",
        gfma(nf * nf / 2.0 * df, gram_s),
        gfma(nf * rf * df, basis_s)
    );
    let eigen = eigen_note(&gram, dim, eig_s);
    println!(
        "facegen hosvd: {hosvd_s:.2} s, {:.1}x faster ({eigen})",
        plain / hosvd_s
    );
    println!(
        "every cell rebuilt: facegen {cells_s:.2} s ({:.2} GFMA/s), straightforward {plain_cells_s:.2} s: {:.1}x faster",
        gfma(nf * rf * df, cells_s),
        plain_cells_s / cells_s
    );
}

/// Which eigendecomposition facegen's HOSVD took, and (the whole Gram's) its time against
/// nalgebra's `eig_s` on the same Gram.
fn eigen_note(gram: &DMatrix<f64>, dim: usize, eig_s: f64) -> String {
    // Cells shorter than half their count: the Gram's rank is at most `dim`, and facegen
    // eigendecomposes it through a pivoted Cholesky factor instead (the head motion's case).
    if 2 * dim < gram.nrows() {
        return format!("facegen's eigendecomposition goes through a rank-{dim} factor");
    }
    let faer_s = seconds(|| {
        std::hint::black_box(symmetric_eigen(gram).unwrap());
    });
    format!(
        "facegen's eigendecomposition of the same Gram (faer) takes {faer_s:.2} s, {:.1}x faster than nalgebra's",
        eig_s / faer_s
    )
}
