//! Gram matrices `G = Mᵀ M` of many long vectors (the cells of a tensor, the rows of a basis)
//! and linear combinations of them, as faer's matrix products (packed, cache-blocked, with
//! kernels chosen at run time: AVX-512 where the CPU has it; a Gram is its triangular product,
//! half the work of a full one). The vectors are
//! cut into panels of columns; each panel is packed into one contiguous matrix and multiplied
//! as a whole, so every entry is read from memory once per panel, and the kernel runs near the
//! core's arithmetic peak instead of at the speed of memory (a hand-written 4 x 8 register tile
//! over separately allocated vectors ran at 1-2 GFMA/s on 2,660 cells, its panel rows 10 KB
//! apart; `docs/scale.md` gives both, and `benches/decompose.rs` measures these kernels beside
//! a straightforward implementation; `docs/performance.md` compares faer's products with
//! matrixmultiply's, which they replaced).
//!
//! Accuracy: a Gram is accumulated in f64 over f64 copies of the f32 entries (exact products),
//! so the Gram of nearly equal vectors (neutral faces that differ by millimetres on a 20 cm
//! head) keeps the small eigenvalues that carry their differences; f32 partial sums over a panel
//! lost them. A truncated decomposition of the motion may take [`Products::F32`] instead.
//! Combinations are f32, as the cells are.

use faer::linalg::matmul::matmul;
use faer::linalg::matmul::triangular::{self, BlockStructure};
use faer::{Accum, MatMut, MatRef, Par};
use nalgebra::DMatrix;

use crate::par::{prelude::*, threads};

/// Columns of the vectors per panel of a plain Gram (the packed f64 panel of 2,660 vectors is
/// 22 MB).
pub(crate) const PANEL: usize = 1024;
/// Panels per parallel task of a Gram: each task has its own `n x n` partial sum.
const PANELS_PER_TASK: usize = 16;

/// The numbers a Gram's products are taken in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Products {
    /// f64 copies of the f32 entries: exact products, summed in f64.
    F64,
    /// The f32 entries as they are, each panel's products summed in f32 ([`syrk_add_f32`]) and
    /// the panels' sums in f64: 2-2.5 times the speed (f32 kernels against
    /// f64 ones), with errors of about 1e-7 of an entry's scale per panel, the size of the
    /// entries' own f32 rounding. Only for decompositions that keep no component near that
    /// level: an exact one needs its smallest components, and nearly equal vectors (neutral
    /// faces) their small differences.
    F32,
}

/// Reusable buffers of one task of [`gram_by_panels`].
#[derive(Default)]
pub(crate) struct Scratch {
    /// The packed panel in f64 ([`Products::F64`]).
    pub(crate) wide: Vec<f64>,
    /// The packed panel in f32 ([`Products::F32`]).
    pub(crate) narrow: Vec<f32>,
    /// One block row of the panel's Gram in f32 ([`syrk_add_f32`]).
    pub(crate) partial: Vec<f32>,
}

/// Adds one panel's products (`start`, `width`) to the upper triangle of a Gram matrix, with
/// reusable buffers for the packed panel.
pub(crate) type PanelFn<'f> = dyn Fn(usize, usize, &mut Scratch, &mut [f64]) + Sync + 'f;

/// Adds `t tᵀ` to the upper triangle of `g` (n x n row-major), where `t` is the packed panel
/// (n x depth row-major): `g[a][b] += Σ_i t[a][i] t[b][i]` for every `a <= b`. The row-major
/// `t` is the column-major `depth x n` matrix `T`, and `g`'s upper triangle is the lower one of
/// the column-major view, so this is faer's triangular product `lower(G) += Tᵀ T` (one thread).
pub(crate) fn syrk_add(t: &[f64], n: usize, g: &mut [f64]) {
    if n == 0 {
        return;
    }
    let panel = MatRef::from_column_major_slice(t, t.len() / n, n);
    lower_gram(
        MatMut::from_column_major_slice_mut(g, n, n),
        panel,
        Accum::Add,
    );
}

/// [`syrk_add`] of an f32 panel: the panel's products are summed in f32 (`partial`, n x n,
/// reused), then added to `g` in f64 ([`Products::F32`]).
pub(crate) fn syrk_add_f32(t: &[f32], n: usize, partial: &mut Vec<f32>, g: &mut [f64]) {
    if n == 0 {
        return;
    }
    partial.resize(n * n, 0.0);
    let panel = MatRef::from_column_major_slice(t, t.len() / n, n);
    lower_gram(
        MatMut::from_column_major_slice_mut(partial, n, n),
        panel,
        Accum::Replace,
    );
    // Column `a` of the column-major lower triangle is row `a` of `g`'s upper one.
    for a in 0..n {
        let run = a * n + a..(a + 1) * n;
        for (d, &x) in g[run.clone()].iter_mut().zip(&partial[run]) {
            *d += f64::from(x);
        }
    }
}

/// `lower(dst) (+)= Tᵀ T` for a column-major `depth x n` panel `T`, on one thread (so a Gram
/// does not depend on the machine's core count).
fn lower_gram<T>(dst: MatMut<'_, T>, panel: MatRef<'_, T>, accum: Accum)
where
    T: faer::traits::ComplexField + From<f32>,
{
    triangular::matmul(
        dst,
        BlockStructure::TriangularLower,
        accum,
        panel.transpose(),
        BlockStructure::Rectangular,
        panel,
        BlockStructure::Rectangular,
        T::from(1.0),
        Par::Seq,
    );
}

/// `G = Mᵀ M` over the cells (all of one length), accumulated in f64, in parallel over
/// groups of panels.
pub(crate) fn gram(cells: &[&[f32]]) -> DMatrix<f64> {
    let n = cells.len();
    let dim = cells.first().map_or(0, |c| c.len());
    gram_by_panels(n, dim, PANEL, &|start, width, scratch, g| {
        let t = &mut scratch.wide;
        t.clear();
        for cell in cells {
            t.extend(cell[start..start + width].iter().map(|&x| f64::from(x)));
        }
        syrk_add(t, n, g);
    })
}

/// The Gram matrix of `n` vectors of length `dim` from a function that adds the products of
/// columns `start..start + width` (one panel of at most `panel` columns) to the upper triangle
/// of `g`, run in parallel over groups of panels; the lower triangle is mirrored.
///
/// Memory: each group's partial Gram is `n x n` f64 (57 MB at 2,660 cells), so the groups run
/// in waves of one per thread and each wave's partials are added (in group order, so the sums
/// do not depend on the thread count) before the next wave starts: `threads x n x n`, never
/// one partial per group.
pub(crate) fn gram_by_panels(
    n: usize,
    dim: usize,
    panel: usize,
    add: &PanelFn<'_>,
) -> DMatrix<f64> {
    let task = panel * PANELS_PER_TASK;
    let tasks: Vec<usize> = (0..dim.div_ceil(task)).collect();
    let mut g = DMatrix::<f64>::zeros(n, n);
    for wave in tasks.chunks(threads().max(1)) {
        let partial: Vec<Vec<f64>> = wave
            .par_iter()
            .map(|&t| {
                let mut g = vec![0.0_f64; n * n];
                let mut scratch = Scratch::default();
                let end = ((t + 1) * task).min(dim);
                let mut start = t * task;
                while start < end {
                    let width = panel.min(end - start);
                    add(start, width, &mut scratch, &mut g);
                    start += width;
                }
                g
            })
            .collect();
        for part in partial {
            for a in 0..n {
                for b in a..n {
                    g[(a, b)] += part[a * n + b];
                }
            }
        }
    }
    for a in 0..n {
        for b in 0..a {
            g[(a, b)] = g[(b, a)];
        }
    }
    g
}

/// Linear combinations of vectors, `out[k] = Σ_c w[c][k] pieces[c]` for `k < rows` (a GEMM in
/// f32): `pieces` are all of one width (a piece of the same columns of each long vector), `w`
/// is c-major with `rows` entries per piece. Returns the `rows x width` outputs, row-major.
pub(crate) fn combine(pieces: &[&[f32]], w: &[f32], rows: usize) -> Vec<f32> {
    let width = pieces.first().map_or(0, |p| p.len());
    let mut out = vec![0.0_f32; rows * width];
    if width == 0 || rows == 0 {
        return out;
    }
    let mut packed = Vec::with_capacity(pieces.len() * width);
    for piece in pieces {
        packed.extend_from_slice(piece);
    }
    combine_rows(
        MatRef::from_column_major_slice(&packed, width, pieces.len()),
        w,
        &mut out,
    );
    out
}

/// `out = Wᵀ P` on one thread: row `j` of `out` (row-major, `r` rows of `w` numbers) is
/// `Σ_i W[i][j] P[i]`. `P` is `k` rows of `w` numbers, given as the column-major `w x k` view
/// `rows` (its column stride may be longer than `w`: rows in place in longer vectors), and `W`
/// is `k x r`, row-major.
pub(crate) fn combine_rows<T>(rows: MatRef<'_, T>, w: &[T], out: &mut [T])
where
    T: faer::traits::ComplexField + From<f32>,
{
    let (width, k) = (rows.nrows(), rows.ncols());
    let r = w.len() / k.max(1);
    // Column-major: `outᵀ = Pᵀ W`, with `W`'s row-major buffer the column-major `Wᵀ`.
    matmul(
        MatMut::from_column_major_slice_mut(out, width, r),
        Accum::Replace,
        rows,
        MatRef::from_column_major_slice(w, r, k).transpose(),
        T::from(1.0),
        Par::Seq,
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocked_combinations_equal_the_plain_sums() {
        // Small integers times quarters: every partial sum is exact in f32, whatever order the
        // GEMM adds in, so the bits must match.
        let (n, rows, dim) = (7, 6, 53);
        let cells: Vec<Vec<f32>> = (0..n)
            .map(|c| {
                (0..dim)
                    .map(|i| ((c * 31 + i * 17) % 23) as f32 - 11.0)
                    .collect()
            })
            .collect();
        let refs: Vec<&[f32]> = cells.iter().map(Vec::as_slice).collect();
        let w: Vec<f32> = (0..n * rows)
            .map(|i| ((i * 13) % 7) as f32 * 0.25 - 0.5)
            .collect();
        let start = 5;
        let pieces: Vec<&[f32]> = refs.iter().map(|c| &c[start..]).collect();
        let out = combine(&pieces, &w, rows);
        for (k, row) in out.chunks_exact(dim - start).enumerate() {
            for (j, &got) in row.iter().enumerate() {
                let mut want = 0.0_f32;
                for c in 0..n {
                    want += w[c * rows + k] * cells[c][start + j];
                }
                assert!(
                    got.to_bits() == want.to_bits(),
                    "output {k}, column {j}: {got} vs {want}"
                );
            }
        }
    }

    #[test]
    fn blocked_gram_equals_pairwise_dot_products() {
        // Sizes that are not multiples of the tile or the panel, and a single vector.
        for (n, dim) in [(1, 7), (5, 300), (19, 1000), (37, 4100), (600, 40)] {
            let cells: Vec<Vec<f32>> = (0..n)
                .map(|a| {
                    (0..dim)
                        .map(|i| (((a * 7919 + i * 104_729) % 1000) as f32 / 500.0) - 1.0)
                        .collect()
                })
                .collect();
            let refs: Vec<&[f32]> = cells.iter().map(Vec::as_slice).collect();
            let g = gram(&refs);
            for a in 0..n {
                for b in 0..n {
                    let want: f64 = cells[a]
                        .iter()
                        .zip(&cells[b])
                        .map(|(x, y)| f64::from(*x) * f64::from(*y))
                        .sum();
                    let scale = (g[(a, a)] * g[(b, b)]).sqrt().max(1.0);
                    assert!(
                        (g[(a, b)] - want).abs() < 1e-6 * scale,
                        "n {n} dim {dim}: G[{a},{b}] = {} vs {want}",
                        g[(a, b)]
                    );
                }
            }
        }
    }
}
