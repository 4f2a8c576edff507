//! Gram matrices `G = Mᵀ M` of many long vectors (the cells of a tensor, the rows of a basis)
//! as a blocked SYRK: the vectors are cut into panels of [`PANEL`] columns, each panel is packed
//! transposed (column `i` of the panel holds entry `i` of every vector, contiguous), and a
//! register tile of `MR` x `NR` products accumulates over the panel's columns. Every entry is
//! read from memory once per panel instead of once per pair, and the inner loop is a broadcast
//! times a contiguous row (it vectorizes without reordering a floating-point sum).
//!
//! Accuracy: products and sums are f64 (exact products of the f32 entries), so the Gram of
//! nearly equal vectors (neutral faces that differ by millimetres on a 20 cm head) keeps the
//! small eigenvalues that carry their differences; f32 partial sums over a panel lost them.

use nalgebra::DMatrix;

use crate::par::{prelude::*, threads};

/// Columns of the vectors packed together (the packed panel of 240 vectors is 240 KB).
pub(crate) const PANEL: usize = 256;
/// Rows of the register tile (vectors on the left).
const MR: usize = 4;
/// Columns of the register tile (vectors on the right: two 4-lane f64 registers).
const NR: usize = 8;
/// Panels per parallel task.
const PANELS_PER_TASK: usize = 16;

/// Adds one panel's products (`start`, `width`) to the upper triangle of a Gram matrix.
pub(crate) type PanelFn<'f> = dyn Fn(usize, usize, &mut Packed, &mut [f64]) + Sync + 'f;

/// A packing buffer for [`syrk_add`]: `PANEL` rows of the vectors' count rounded up to `NR`.
pub(crate) struct Packed {
    stride: usize,
    data: Vec<f32>,
}

impl Packed {
    pub(crate) fn new(vectors: usize) -> Self {
        let stride = vectors.div_ceil(NR).max(1) * NR;
        Self {
            stride,
            data: vec![0.0; PANEL * stride],
        }
    }
}

/// Adds `Σ_i a[i] b[i]` over the columns `start..start + width` (at most [`PANEL`]) of every
/// pair of `rows` to the upper triangle of `g` (n x n row-major, `a <= b`), where
/// `column(a, start, width)` is that piece of vector `a`.
pub(crate) fn syrk_add<'r>(
    n: usize,
    column: impl Fn(usize) -> &'r [f32],
    packed: &mut Packed,
    g: &mut [f64],
) {
    let stride = packed.stride;
    let width = column(0).len();
    debug_assert!(width <= PANEL && packed.data.len() >= width * stride);
    let p = &mut packed.data;
    for a in 0..n {
        for (i, &x) in column(a).iter().enumerate() {
            p[i * stride + a] = x;
        }
    }
    // Padding vectors (n..stride) stay zero: nothing ever writes there.
    for a0 in (0..n).step_by(MR) {
        for b0 in (a0 / NR * NR..stride).step_by(NR) {
            let tile = micro_tile(&p[..width * stride], stride, a0, b0);
            for (r, row) in tile.iter().enumerate() {
                let a = a0 + r;
                if a >= n {
                    break;
                }
                for (l, &v) in row.iter().enumerate() {
                    let b = b0 + l;
                    if b >= a && b < n {
                        g[a * n + b] += v;
                    }
                }
            }
        }
    }
}

/// `tile[r][l] = Σ_i p[i][a0 + r] p[i][b0 + l]` over the packed panel `p` (rows of `stride`),
/// products and sums in f64: the Gram of vectors that differ by little (persons' neutral
/// faces) keeps their differences.
#[inline]
fn micro_tile(p: &[f32], stride: usize, a0: usize, b0: usize) -> [[f64; NR]; MR] {
    let mut acc = [[0.0_f64; NR]; MR];
    for row in p.chunks_exact(stride) {
        let a: &[f32; MR] = row[a0..a0 + MR].try_into().expect("MR entries");
        let b: &[f32; NR] = row[b0..b0 + NR].try_into().expect("NR entries");
        let b: [f64; NR] = b.map(f64::from);
        for r in 0..MR {
            let ar = f64::from(a[r]);
            for l in 0..NR {
                acc[r][l] += ar * b[l];
            }
        }
    }
    acc
}

/// `G = Mᵀ M` over the cells (all of one length), accumulated in f64, in parallel over
/// groups of panels.
pub(crate) fn gram(cells: &[&[f32]]) -> DMatrix<f64> {
    let dim = cells.first().map_or(0, |c| c.len());
    gram_by_panels(cells.len(), dim, &|start, width, packed, g| {
        syrk_add(cells.len(), |a| &cells[a][start..start + width], packed, g);
    })
}

/// The Gram matrix of `n` vectors of length `dim` from a function that adds the products of
/// columns `start..start + width` (one panel) to the upper triangle of `g`, run in parallel
/// over groups of panels; the lower triangle is mirrored.
///
/// Memory: each group's partial Gram is `n x n` f64 (57 MB at 2,660 cells), so the groups run
/// in waves of one per thread and each wave's partials are added (in group order, so the sums
/// do not depend on the thread count) before the next wave starts: `threads x n x n`, never
/// one partial per group (239 of them, 13.5 GB, at FaMoS size).
pub(crate) fn gram_by_panels(n: usize, dim: usize, add: &PanelFn<'_>) -> DMatrix<f64> {
    let task = PANEL * PANELS_PER_TASK;
    let tasks: Vec<usize> = (0..dim.div_ceil(task)).collect();
    let mut g = DMatrix::<f64>::zeros(n, n);
    for wave in tasks.chunks(threads().max(1)) {
        let partial: Vec<Vec<f64>> = wave
            .par_iter()
            .map(|&t| {
                let mut g = vec![0.0_f64; n * n];
                let mut packed = Packed::new(n);
                let end = ((t + 1) * task).min(dim);
                let mut start = t * task;
                while start < end {
                    let width = PANEL.min(end - start);
                    add(start, width, &mut packed, &mut g);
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

/// Linear combinations of long vectors, `out[k] = Σ_c w[c][k] cells[c]` (a GEMM), over one
/// piece of their columns: `outs[k]` is the piece of output `k` that starts at column `start`,
/// `w` is c-major with `rows` (= `outs.len()`) entries per cell. A register tile of `MR`
/// outputs x `NR` columns accumulates over the cells, in cell order (the sum of each entry is
/// the plain sequential one).
pub(crate) fn combine_piece(cells: &[&[f32]], w: &[f32], start: usize, outs: &mut [&mut [f32]]) {
    let rows = outs.len();
    let width = outs.first().map_or(0, |o| o.len());
    let full = width / NR * NR;
    for k0 in (0..rows).step_by(MR) {
        let weight = |c: usize, r: usize| {
            if k0 + r < rows {
                w[c * rows + k0 + r]
            } else {
                0.0
            }
        };
        for j0 in (0..full).step_by(NR) {
            let mut acc = [[0.0_f32; NR]; MR];
            for (c, cell) in cells.iter().enumerate() {
                let x: &[f32; NR] = cell[start + j0..start + j0 + NR]
                    .try_into()
                    .expect("NR entries");
                let a: [f32; MR] = std::array::from_fn(|r| weight(c, r));
                for r in 0..MR {
                    for l in 0..NR {
                        acc[r][l] += a[r] * x[l];
                    }
                }
            }
            for (r, row) in acc.iter().enumerate().take(rows - k0) {
                outs[k0 + r][j0..j0 + NR].copy_from_slice(row);
            }
        }
        for j in full..width {
            for r in 0..MR.min(rows - k0) {
                let mut acc = 0.0_f32;
                for (c, cell) in cells.iter().enumerate() {
                    acc += weight(c, r) * cell[start + j];
                }
                outs[k0 + r][j] = acc;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocked_combinations_equal_the_sequential_sums() {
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
        let mut out = vec![vec![0.0_f32; dim - start]; rows];
        let mut pieces: Vec<&mut [f32]> = out.iter_mut().map(Vec::as_mut_slice).collect();
        combine_piece(&refs, &w, start, &mut pieces);
        for (k, row) in out.iter().enumerate() {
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
        for (n, dim) in [(1, 7), (5, 300), (19, 1000), (37, 4100)] {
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
