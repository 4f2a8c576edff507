//! Decomposition (Eq. 7): the coefficient tensor of all sequences and its HOSVD.
//!
//! The per-sequence coefficients (persons x expressions x D) form an order-3 tensor
//! `ℬ = 𝒜 ×₁ S ×₂ E ×₃ F`. Rows of `S` are style vectors,
//! rows of `E` expression vectors, columns of `F` an orthonormal basis of the coefficient space,
//! `𝒜` the core tensor. Training measures the cells by their motion ([`hosvd_in`]): `F` is
//! orthonormal in that inner product, and energy ranks keep a share of the motion.
//!
//! Everything is derived from the (persons x expressions)² Gram matrix `G = Mᵀ M` of the
//! mode-3 unfolding `M` (D x PE): the mode-1 and mode-2 Grams are partial traces of `G`,
//! `M = F Σ Vᵀ` gives `F = M V Σ⁻¹`, and the core follows from
//! `Fᵀ M = Σ Vᵀ`. No (D x D) matrix is formed; `M` is read twice (Gram, then `F`). In a metric
//! ([`hosvd_in`]) the Gram is the cells' inner products in it and everything else is the same.
//! Signs are deterministic: the largest-magnitude entry of each `S`, `E` and `V` column is positive.
//!
//! A grid whose persons did not all perform every expression has holes; training completes the
//! tensor first ([`crate::Fill`], reported as a [`FillReport`]), and a complete grid goes
//! through [`hosvd`] unchanged.
//!
//! **Why this stage is public.** [`Tucker`] is the fitted model's own factorization
//! ([`Model::motion_decomposition`](crate::Model::motion_decomposition) and the head and
//! geometry ones): its style and expression vectors are what the paper plots and what
//! `facegen plot` draws, and a research user reads its factors, rebuilds cells
//! ([`Tucker::cell`]) and runs [`hosvd`] itself on other tensors (the training benchmark times
//! it against numpy). The fill of missing cells stays internal.

use nalgebra::DMatrix;

pub use crate::config::Rank;
use crate::memory;
use crate::par::prelude::*;
use crate::spill::{CellTensor, Spill};
use crate::{Error, Result};

pub(crate) mod fill;
mod gram;

pub(crate) use gram::Products;
pub(crate) use gram::gram;

pub(crate) use fill::metric_gram;
pub use fill::{FillReport, RankChoice};

/// Columns of D per task of the blocked combinations ([`gram::combine`]): the packed
/// piece of 2,660 cells is 22 MB.
const GEMM_COLUMNS: usize = 2048;

/// A Tucker model `A x1 S x2 E x3 F` of a persons x expressions x D tensor.
#[derive(Clone, Debug, PartialEq)]
pub struct Tucker {
    /// `[r1, r2, r3]`.
    pub ranks: [usize; 3],
    /// Length of a cell (D).
    pub dim: usize,
    /// Style vectors, P x r1, row-major (row p is person p's style).
    pub style: Vec<f64>,
    /// Expression vectors, X x r2, row-major.
    pub expression: Vec<f64>,
    /// Core tensor r1 x r2 x r3, index `(i * r2 + j) * r3 + k`.
    pub core: Vec<f64>,
    /// Basis F, stored as r3 rows of length D (row k is column k of F).
    pub basis: Vec<f32>,
    /// Singular values of each mode (all of them, before truncation).
    pub singular_values: [Vec<f64>; 3],
}

/// HOSVD of the tensor whose cell `(p, e)` is `cells[p * expressions + e]` (each of length D),
/// each mode `m` truncated as `ranks[m]` says.
pub fn hosvd(
    cells: &[&[f32]],
    persons: usize,
    expressions: usize,
    ranks: [Rank; 3],
) -> Result<Tucker> {
    hosvd_in(cells, persons, expressions, ranks, None)
}

/// [`hosvd`] with the cells measured in the inner product `⟨a, b⟩ = tr(aᵀ G b)` of
/// `metric = G` (K x K, for cells that are K x (D / K) term-major; `None`: the plain dot
/// product). With `G = ∫₀¹ ψ(u) ψ(u)ᵀ du`, the kernel's Gram over one cycle, that is the motion's
/// energy over the cycle: `S` and `E` are the leading directions of the motion, `F`'s columns are
/// `G`-orthonormal, the singular values are the motion's, and a truncated mode leaves out exactly
/// the motion energy its discarded `σ²` sum to. At full rank the tensor comes back as with
/// [`hosvd`].
pub fn hosvd_in(
    cells: &[&[f32]],
    persons: usize,
    expressions: usize,
    ranks: [Rank; 3],
    metric: Option<&DMatrix<f64>>,
) -> Result<Tucker> {
    let n = persons * expressions;
    if n == 0 || cells.len() != n {
        return Err(Error::Numeric(format!(
            "HOSVD needs {persons} x {expressions} cells, got {}",
            cells.len()
        )));
    }
    let dim = cells[0].len();
    if cells.iter().any(|c| c.len() != dim) {
        return Err(Error::Numeric("HOSVD cells differ in length".into()));
    }
    hosvd_with_gram(
        cells,
        &cell_gram(cells, metric, Products::F64)?,
        persons,
        expressions,
        ranks,
    )
}

/// The cells' Gram matrix under `metric` ([`metric_gram`], its products in `products`), or
/// their plain one (`None`, in f64).
pub(crate) fn cell_gram(
    cells: &[&[f32]],
    metric: Option<&DMatrix<f64>>,
    products: Products,
) -> Result<DMatrix<f64>> {
    match metric {
        Some(metric) => metric_gram(cells, metric, products),
        None => Ok(gram(cells)),
    }
}

/// The products training's motion Gram is built from ([`hosvd_in_place`]): f32 where the
/// coefficient rank is chosen by an energy below 1, f64 otherwise. Such a rank leaves out the
/// components that hold the last share of the energy (a per mille by default); the f32
/// products' errors lie orders of magnitude below them, at the level of the cells' own f32
/// rounding. An exact or fixed-rank decomposition may keep components of any size.
fn training_products(rank: Rank) -> Products {
    match rank {
        Rank::Energy(e) | Rank::EnergyAboveNoise(e) if e < 1.0 => Products::F32,
        _ => Products::F64,
    }
}

/// [`hosvd`] with the cells' Gram matrix already known, plain or in a metric ([`cell_gram`]);
/// the cells are checked by the caller: `persons * expressions` of them, all of one length.
fn hosvd_with_gram(
    cells: &[&[f32]],
    gram: &DMatrix<f64>,
    persons: usize,
    expressions: usize,
    ranks: [Rank; 3],
) -> Result<Tucker> {
    let (mut tucker, weights) = factors(gram, persons, expressions, ranks, cells[0].len())?;
    tucker.basis = basis(cells, &weights, tucker.ranks[2]);
    Ok(tucker)
}

/// [`hosvd_in`] of a complete tensor held in one buffer (cell `c` is
/// `tensor[c * dim..(c + 1) * dim]`), which it builds the basis in where it can: if the
/// decomposition is truncated (not [`Tucker::is_exact`]), `F = M V Σ⁻¹` is computed piece by
/// piece of D into the place of the first `r3` cells (each piece of the output needs only the
/// same piece of the cells), and the buffer, cut to those rows, becomes the basis. So memory
/// peaks at the tensor, not at the tensor and the basis. An exact decomposition is made as
/// [`hosvd_in`] makes it, and the tensor comes back unchanged (the second value), as the
/// callers that reproduce cells from their coefficients need it. A tensor spilled to a file
/// ([`crate::spill`]) is only read: its basis is a buffer of its own.
pub(crate) fn hosvd_in_place(
    tensor: CellTensor,
    dim: usize,
    persons: usize,
    expressions: usize,
    ranks: [Rank; 3],
    metric: Option<&DMatrix<f64>>,
) -> Result<(Tucker, Option<CellTensor>)> {
    let n = persons * expressions;
    let mut tensor = match tensor {
        CellTensor::Memory(t) => t,
        CellTensor::File(spill) => {
            let tucker = hosvd_spilled(&spill, persons, expressions, ranks, metric)?;
            return Ok((tucker, None));
        }
    };
    if n == 0 || dim == 0 || tensor.len() != n * dim {
        return Err(Error::Numeric(format!(
            "HOSVD needs {persons} x {expressions} cells of {dim}, got {} numbers",
            tensor.len()
        )));
    }
    let gram = cell_gram(
        &tensor.chunks_exact(dim).collect::<Vec<_>>(),
        metric,
        training_products(ranks[2]),
    )?;
    let (mut tucker, weights) = factors(&gram, persons, expressions, ranks, dim)?;
    let r3 = tucker.ranks[2];
    if tucker.is_exact() {
        tucker.basis = basis(&tensor.chunks_exact(dim).collect::<Vec<_>>(), &weights, r3);
        return Ok((tucker, Some(CellTensor::Memory(tensor))));
    }
    let pieces = by_piece(tensor.chunks_mut(dim), dim, n);
    pieces.into_par_iter().for_each(|mut cells| {
        let width = cells[0].len();
        let out = gram::combine(
            &cells.iter().map(|c| &**c).collect::<Vec<_>>(),
            &weights,
            r3,
        );
        for (cell, row) in cells.iter_mut().zip(out.chunks_exact(width)) {
            cell.copy_from_slice(row);
        }
    });
    // Cutting a buffer this large gives the pages of the other cells back to the system.
    tensor.truncate(r3 * dim);
    tensor.shrink_to_fit();
    tucker.basis = tensor;
    Ok((tucker, None))
}

/// [`hosvd_in`] of a tensor spilled to a file, read back in blocks of cells
/// ([`crate::spill`]): the Gram block pair by block pair (the Gram of the union of two blocks
/// gives their cross terms, so the off-diagonal blocks cost twice the in-memory Gram's work),
/// then the basis block by block, `F += M_b (V Σ⁻¹)_b`.
fn hosvd_spilled(
    spill: &Spill,
    persons: usize,
    expressions: usize,
    ranks: [Rank; 3],
    metric: Option<&DMatrix<f64>>,
) -> Result<Tucker> {
    let (n, dim) = (persons * expressions, spill.dim);
    if n == 0 || dim == 0 || spill.cells != n {
        return Err(Error::Numeric(format!(
            "HOSVD needs {persons} x {expressions} cells of {dim}, got {} cells",
            spill.cells
        )));
    }
    let blocks = spill.blocks();
    let products = training_products(ranks[2]);
    let mut g = DMatrix::<f64>::zeros(n, n);
    for (i, a) in blocks.iter().enumerate() {
        let cells_a = spill.read(a.clone())?;
        let refs_a: Vec<&[f32]> = cells_a.chunks_exact(dim).collect();
        if blocks.len() == 1 {
            g = cell_gram(&refs_a, metric, products)?;
            break;
        }
        for b in &blocks[i + 1..] {
            let cells_b = spill.read(b.clone())?;
            let both: Vec<&[f32]> = refs_a
                .iter()
                .copied()
                .chain(cells_b.chunks_exact(dim))
                .collect();
            let pair = cell_gram(&both, metric, products)?;
            let (la, lb) = (a.len(), b.len());
            g.view_mut((a.start, a.start), (la, la))
                .copy_from(&pair.view((0, 0), (la, la)));
            g.view_mut((b.start, b.start), (lb, lb))
                .copy_from(&pair.view((la, la), (lb, lb)));
            g.view_mut((a.start, b.start), (la, lb))
                .copy_from(&pair.view((0, la), (la, lb)));
            g.view_mut((b.start, a.start), (lb, la))
                .copy_from(&pair.view((la, 0), (lb, la)));
        }
    }
    let (mut tucker, weights) = factors(&g, persons, expressions, ranks, dim)?;
    let r3 = tucker.ranks[2];
    memory::check(
        &format!("the basis of {r3} components (components x D floats)"),
        &[r3, dim],
        4,
    )
    .map_err(|e| Error::Config(format!("{e}; a smaller coefficient rank bounds it")))?;
    let mut basis = vec![0.0_f32; r3 * dim];
    for block in blocks {
        let cells = spill.read(block.clone())?;
        combine_all(
            &cells.chunks_exact(dim).collect::<Vec<_>>(),
            &weights[block.start * r3..block.end * r3],
            &mut basis.chunks_mut(dim).collect::<Vec<_>>(),
            true,
        );
    }
    tucker.basis = basis;
    Ok(tucker)
}

/// `F = M V Σ⁻¹` (row k of the stored basis is column k of F) from the cells and the weights
/// `V Σ⁻¹` (cell-major, `r3` per cell).
fn basis(cells: &[&[f32]], weights: &[f32], r3: usize) -> Vec<f32> {
    let dim = cells[0].len();
    let mut basis = vec![0.0_f32; r3 * dim];
    combine_all(
        cells,
        weights,
        &mut basis.chunks_mut(dim).collect::<Vec<_>>(),
        false,
    );
    basis
}

/// `outs[k] = Σ_c w[c][k] ins[c]` (`+=` with `add`) for every output (all vectors of one
/// length, `w` c-major with `outs.len()` entries per input): a GEMM piece by piece of their
/// columns, in parallel, each piece of the inputs read once for all the outputs.
fn combine_all(ins: &[&[f32]], w: &[f32], outs: &mut [&mut [f32]], add: bool) {
    let rows = outs.len();
    let Some(dim) = ins.first().map(|x| x.len()) else {
        if !add {
            for o in outs.iter_mut() {
                o.fill(0.0);
            }
        }
        return;
    };
    if rows == 0 {
        return;
    }
    by_piece(outs.iter_mut().map(|o| &mut **o), dim, rows)
        .into_par_iter()
        .enumerate()
        .for_each(|(i, mut outs)| {
            let start = i * GEMM_COLUMNS;
            let width = outs[0].len();
            let piece: Vec<&[f32]> = ins.iter().map(|x| &x[start..start + width]).collect();
            let combined = gram::combine(&piece, w, rows);
            for (o, c) in outs.iter_mut().zip(combined.chunks_exact(width)) {
                if add {
                    for (o, &c) in o.iter_mut().zip(c) {
                        *o += c;
                    }
                } else {
                    o.copy_from_slice(c);
                }
            }
        });
}

/// The [`GEMM_COLUMNS`]-wide pieces of `count` vectors of length `dim`, grouped by piece:
/// element `i` holds piece `i` of every vector, in order, so that the pieces can be worked on
/// in parallel.
fn by_piece<'a>(
    vectors: impl Iterator<Item = &'a mut [f32]>,
    dim: usize,
    count: usize,
) -> Vec<Vec<&'a mut [f32]>> {
    let mut pieces: Vec<Vec<&mut [f32]>> = (0..dim.div_ceil(GEMM_COLUMNS))
        .map(|_| Vec::with_capacity(count))
        .collect();
    for vector in vectors {
        for (i, piece) in vector.chunks_mut(GEMM_COLUMNS).enumerate() {
            pieces[i].push(piece);
        }
    }
    pieces
}

/// Everything of the HOSVD but the basis, from the cells' Gram: the factors, the singular
/// values and the core, in a [`Tucker`] whose `basis` is still empty, and the basis weights
/// `V Σ⁻¹` (cell-major, `r3` per cell) that make it from the cells.
fn factors(
    gram: &DMatrix<f64>,
    persons: usize,
    expressions: usize,
    ranks: [Rank; 3],
    dim: usize,
) -> Result<(Tucker, Vec<f32>)> {
    let n = persons * expressions;
    // Mode 1 and 2 Grams as partial traces of the cell Gram.
    let g1 = DMatrix::from_fn(persons, persons, |p, q| {
        (0..expressions)
            .map(|e| gram[(p * expressions + e, q * expressions + e)])
            .sum()
    });
    let g2 = DMatrix::from_fn(expressions, expressions, |e, f| {
        (0..persons)
            .map(|p| gram[(p * expressions + e, p * expressions + f)])
            .sum()
    });
    // A mode's vectors are the unfolding's rows: a person's cells, a type's cells, a cell.
    let (s, sv1) = leading_eigenvectors(&g1, ranks[0], "style", expressions * dim)?;
    let (e, sv2) = leading_eigenvectors(&g2, ranks[1], "expression", persons * dim)?;
    // The cells' Gram has rank at most `dim` (the head motion: 29 x 7 numbers per cell).
    let (v, sv3) = leading_eigenvectors(gram, ranks[2], "coefficient", dim)?;
    let r = [s.ncols(), e.ncols(), v.ncols()];
    let sigma: Vec<f64> = sv3[..r[2]].to_vec();
    let weights: Vec<f32> = (0..n)
        .flat_map(|c| (0..r[2]).map(move |k| (c, k)))
        .map(|(c, k)| (v[(c, k)] / sigma[k]) as f32)
        .collect();

    // Core: A[i,j,k] = sigma_k sum_p S[p,i] sum_e E[e,j] V[(p,e),k], one mode at a time
    // (P X r2 r3 + P r1 r2 r3 products instead of P X r1 r2 r3).
    let plane = r[1] * r[2];
    let mut by_person = vec![0.0; persons * plane];
    for p in 0..persons {
        let t = &mut by_person[p * plane..(p + 1) * plane];
        for x in 0..expressions {
            let vrow = v.row(p * expressions + x);
            for j in 0..r[1] {
                let exj = e[(x, j)];
                for (k, t) in t[j * r[2]..(j + 1) * r[2]].iter_mut().enumerate() {
                    *t += exj * vrow[k];
                }
            }
        }
    }
    let mut core = vec![0.0; r[0] * plane];
    for p in 0..persons {
        let t = &by_person[p * plane..(p + 1) * plane];
        for i in 0..r[0] {
            let spi = s[(p, i)];
            for (a, &t) in core[i * plane..(i + 1) * plane].iter_mut().zip(t) {
                *a += spi * t;
            }
        }
    }
    for (idx, a) in core.iter_mut().enumerate() {
        *a *= sigma[idx % r[2]];
    }
    let tucker = Tucker {
        ranks: r,
        dim,
        style: row_major(&s),
        expression: row_major(&e),
        core,
        basis: Vec::new(),
        singular_values: [sv1, sv2, sv3],
    };
    Ok((tucker, weights))
}

impl Tucker {
    /// Number of persons (rows of S).
    #[must_use]
    pub fn persons(&self) -> usize {
        self.style.len() / self.ranks[0]
    }

    /// Number of expression types (rows of E).
    #[must_use]
    pub fn expressions(&self) -> usize {
        self.expression.len() / self.ranks[1]
    }

    /// Style vector of person `p` (row of S).
    #[must_use]
    pub fn style_of(&self, p: usize) -> &[f64] {
        &self.style[p * self.ranks[0]..(p + 1) * self.ranks[0]]
    }

    /// Expression vector of type `e` (row of E).
    #[must_use]
    pub fn expression_of(&self, e: usize) -> &[f64] {
        &self.expression[e * self.ranks[1]..(e + 1) * self.ranks[1]]
    }

    /// Convex combination of rows of a row-major factor (Eq. 15-16).
    #[must_use]
    pub fn combine(factor: &[f64], rank: usize, weights: &[f32]) -> Vec<f64> {
        let mut out = vec![0.0; rank];
        for (row, &w) in factor.chunks_exact(rank).zip(weights) {
            for (o, &x) in out.iter_mut().zip(row) {
                *o += f64::from(w) * x;
            }
        }
        out
    }

    /// `A x1 s x2 e`: the weights of F's columns for style vector `s` and expression vector `e`.
    #[must_use]
    pub fn basis_weights(&self, s: &[f64], e: &[f64]) -> Vec<f64> {
        self.expression_weights(&self.style_plane(s), e)
    }

    /// `A x1 s`: the core contracted with a style vector (r2 x r3, row-major).
    fn style_plane(&self, s: &[f64]) -> Vec<f64> {
        let plane = self.ranks[1] * self.ranks[2];
        let mut out = vec![0.0; plane];
        for (&si, core) in s.iter().zip(self.core.chunks_exact(plane)) {
            if si != 0.0 {
                for (o, &a) in out.iter_mut().zip(core) {
                    *o += si * a;
                }
            }
        }
        out
    }

    /// `(A x1 s) x2 e` from the style's plane ([`Self::style_plane`]).
    fn expression_weights(&self, plane: &[f64], e: &[f64]) -> Vec<f64> {
        let r3 = self.ranks[2];
        let mut w = vec![0.0; r3];
        for (&ej, row) in e.iter().zip(plane.chunks_exact(r3)) {
            if ej != 0.0 {
                for (wk, &a) in w.iter_mut().zip(row) {
                    *wk += ej * a;
                }
            }
        }
        w
    }

    /// The cell for style vector `s` and expression vector `e`: `A x1 s x2 e x3 F` (Eq. 8).
    pub fn cell_into(&self, s: &[f64], e: &[f64], out: &mut [f32]) {
        let w = self.basis_weights(s, e);
        self.basis_into(&w, out);
    }

    /// `out = F w` for basis weights `w` (length r3).
    pub fn basis_into(&self, w: &[f64], out: &mut [f32]) {
        assert_eq!(out.len(), self.dim, "output has the wrong length");
        out.fill(0.0);
        let chunk = 8192.min(self.dim.max(1));
        out.par_chunks_mut(chunk).enumerate().for_each(|(c, o)| {
            let start = c * chunk;
            for (k, &wk) in w.iter().enumerate() {
                let wk = wk as f32;
                let row = &self.basis[k * self.dim + start..k * self.dim + start + o.len()];
                for (x, &b) in o.iter_mut().zip(row) {
                    *x += wk * b;
                }
            }
        });
    }

    /// Whether the decomposition reproduces its tensor: no mode was truncated below its
    /// numerical rank (every singular value left out is below `1e-6` of the mode's largest, the
    /// threshold of the full numerical rank), so each training cell comes back within about
    /// `1e-6` of its norm (and f32 rounding).
    #[must_use]
    pub fn is_exact(&self) -> bool {
        self.singular_values
            .iter()
            .zip(self.ranks)
            .all(|(values, r)| {
                let top = values.first().copied().unwrap_or(0.0);
                values.iter().skip(r).all(|&v| v <= top * 1e-6)
            })
    }

    /// Per mode, the fraction of the tensor's squared norm the kept components hold:
    /// `Σ_{k<r} σ_k² / Σ_k σ_k²` (1 at full rank; [`Rank::Energy`]).
    #[must_use]
    pub fn retained_energy(&self) -> [f64; 3] {
        std::array::from_fn(|m| {
            let values = &self.singular_values[m];
            let total: f64 = values.iter().map(|v| v * v).sum();
            let kept: f64 = values.iter().take(self.ranks[m]).map(|v| v * v).sum();
            if total > 0.0 { kept / total } else { 1.0 }
        })
    }

    /// The reconstructed training cells `cells[i] = (p, e)` together (`A x1 s_p x2 e_e x3 F`
    /// each): F is read once for all of them, chunk by chunk of D, instead of once per cell.
    #[must_use]
    pub fn cells(&self, cells: &[(usize, usize)]) -> Vec<Vec<f32>> {
        let mut out = self.zeroed(cells.len());
        self.cells_into(cells, &mut out);
        out
    }

    /// [`Tucker::cells`] into `out`, one vector of D per cell, every value written (evaluation
    /// reuses its buffers from batch to batch).
    pub(crate) fn cells_into(&self, cells: &[(usize, usize)], out: &mut [Vec<f32>]) {
        let pairs: Vec<(&[f64], &[f64])> = cells
            .iter()
            .map(|&(p, e)| (self.style_of(p), self.expression_of(e)))
            .collect();
        self.cells_of_into(&pairs, out);
    }

    /// The cells `A x1 s x2 e x3 F` of many (style vector, expression vector) pairs together,
    /// F read once for all of them ([`Tucker::cells`] for any vectors, as mixes make them).
    #[must_use]
    pub fn cells_of(&self, pairs: &[(&[f64], &[f64])]) -> Vec<Vec<f32>> {
        let mut out = self.zeroed(pairs.len());
        self.cells_of_into(pairs, &mut out);
        out
    }

    /// `count` zeroed cells, each allocated zeroed: the combination's threads fault their pages
    /// in. (`vec![cell; count]` would clone one cell into the others, on one thread: for a batch
    /// of 128 cells of the ICT rig that took about as long as rebuilding them.)
    fn zeroed(&self, count: usize) -> Vec<Vec<f32>> {
        (0..count).map(|_| vec![0.0; self.dim]).collect()
    }

    /// [`Tucker::cells_of`] into `out`, one vector of D per pair, every value written.
    fn cells_of_into(&self, pairs: &[(&[f64], &[f64])], out: &mut [Vec<f32>]) {
        let nb = pairs.len();
        assert!(
            out.len() == nb && out.iter().all(|o| o.len() == self.dim),
            "{nb} cells of {} are needed",
            self.dim
        );
        // w[k * nb + b]: weight of basis row k in cell b (basis-row-major, as gram::combine
        // takes it); the style's plane (the costly contraction) once per run of one style.
        let mut weights = vec![0.0_f32; self.ranks[2] * nb];
        let mut b = 0;
        for run in pairs.chunk_by(|x, y| x.0 == y.0) {
            let plane = self.style_plane(run[0].0);
            for &(_, e) in run {
                let w = self.expression_weights(&plane, e);
                for (k, &wk) in w.iter().enumerate() {
                    weights[k * nb + b] = wk as f32;
                }
                b += 1;
            }
        }
        let rows: Vec<&[f32]> = self.basis.chunks_exact(self.dim).collect();
        combine_all(
            &rows,
            &weights,
            &mut out.iter_mut().map(Vec::as_mut_slice).collect::<Vec<_>>(),
            false,
        );
    }

    /// The reconstructed training cell `(p, e)`.
    #[must_use]
    pub fn cell(&self, p: usize, e: usize) -> Vec<f32> {
        let mut out = vec![0.0; self.dim];
        self.cell_into(self.style_of(p), self.expression_of(e), &mut out);
        out
    }
}

/// Dot product in f64 with eight independent f32 lanes per block (the tests' reference).
#[cfg(test)]
pub(crate) fn dot(x: &[f32], y: &[f32]) -> f64 {
    let mut acc = 0.0_f64;
    for (a, b) in x.chunks(512).zip(y.chunks(512)) {
        let mut lanes = [0.0_f32; 8];
        let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
        let tail: f32 = ca
            .remainder()
            .iter()
            .zip(cb.remainder())
            .map(|(p, q)| p * q)
            .sum();
        for (pa, pb) in ca.zip(cb) {
            for l in 0..8 {
                lanes[l] += pa[l] * pb[l];
            }
        }
        acc += lanes.iter().map(|&l| f64::from(l)).sum::<f64>() + f64::from(tail);
    }
    acc
}

/// Eigenvectors of the Gram `g` of vectors of length `length` (so of rank at most that) for
/// its largest eigenvalues, sorted descending, signs fixed; returns them with the singular
/// values `sqrt(lambda)` of every eigenvalue.
fn leading_eigenvectors(
    g: &DMatrix<f64>,
    rank: Rank,
    mode: &str,
    length: usize,
) -> Result<(DMatrix<f64>, Vec<f64>)> {
    let n = g.nrows();
    let (eigenvalues, eigenvectors) = eigen(g, length)?;
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| eigenvalues[b].total_cmp(&eigenvalues[a]));
    let values: Vec<f64> = order
        .iter()
        .map(|&i| eigenvalues[i].max(0.0).sqrt())
        .collect();
    let top = values.first().copied().unwrap_or(0.0);
    let numerical = values
        .iter()
        .filter(|&&v| v > top * 1e-6 && v > 0.0)
        .count();
    if numerical == 0 {
        return Err(Error::Numeric(format!(
            "the {mode} mode is all zeros (no motion in the data?)"
        )));
    }
    let r = rank.kept(&values, numerical, length, mode)?;
    let mut out = DMatrix::<f64>::zeros(n, r);
    for (k, &i) in order.iter().take(r).enumerate() {
        let col = eigenvectors.column(i);
        let pivot = (0..n)
            .max_by(|&a, &b| col[a].abs().total_cmp(&col[b].abs()))
            .unwrap_or(0);
        let sign = if col[pivot] < 0.0 { -1.0 } else { 1.0 };
        for row in 0..n {
            out[(row, k)] = sign * col[row];
        }
    }
    Ok((out, values))
}

/// Eigenvalues (n of them, unsorted) and eigenvectors (one column per value, as far as there
/// are columns) of a symmetric PSD `n x n` matrix of rank at most `bound`.
///
/// Where `bound` is under half of `n`, from a pivoted Cholesky factor `G = R Rᵀ` (`R` is
/// `n x k`, `k <= bound`) and the small eigenproblem `Rᵀ R = U Λ Uᵀ`: the eigenvectors of `G`
/// are `R U Λ^(-1/2)`, its other eigenvalues zero. That is `n k²` work instead of `n³`: the
/// whole HOSVD of the head motion's 2,660 cells of 203 numbers takes 0.6 s instead of a minute
/// (`benches/decompose.rs`).
fn eigen(g: &DMatrix<f64>, bound: usize) -> Result<(Vec<f64>, DMatrix<f64>)> {
    let n = g.nrows();
    if 2 * bound >= n {
        return symmetric_eigen(g);
    }
    let r = pivoted_cholesky(g, bound);
    let (mut values, small) = symmetric_eigen(&(r.transpose() * &r))?;
    let mut vectors = &r * &small;
    for (k, &lambda) in values.iter().enumerate() {
        let scale = if lambda > 0.0 {
            lambda.sqrt().recip()
        } else {
            0.0
        };
        vectors.column_mut(k).scale_mut(scale);
    }
    values.resize(n, 0.0);
    Ok((values, vectors))
}

/// Eigenvalues (ascending) and eigenvectors (column `k` for value `k`) of a symmetric matrix
/// (its lower triangle is read): faer's blocked reduction to tridiagonal form and divide and
/// conquer, on one thread, so that a model does not depend on the machine's core count. On a
/// Gram of 2,660 cells that is 10.1 s against 62.9 s for nalgebra's `SymmetricEigen` (the same
/// run of `benches/decompose.rs`, which prints both); it was the largest step of the HOSVD at
/// FaMoS size.
///
/// # Errors
/// [`Error::Numeric`] where the iteration does not converge (a matrix with non-finite entries).
pub fn symmetric_eigen(g: &DMatrix<f64>) -> Result<(Vec<f64>, DMatrix<f64>)> {
    let n = g.nrows();
    let evd = faer::Mat::<f64>::from_fn(n, n, |i, j| g[(i, j)])
        .self_adjoint_eigen(faer::Side::Lower)
        .map_err(|e| {
            Error::Numeric(format!(
                "the eigendecomposition of a {n} x {n} Gram matrix did not converge ({e:?})"
            ))
        })?;
    let (s, u) = (evd.S(), evd.U());
    let values = (0..n).map(|k| s[k]).collect();
    Ok((values, DMatrix::from_fn(n, n, |i, j| u[(i, j)])))
}

/// `R` (`n x k`, `k <= bound`) with `G = R Rᵀ` up to rounding, for a symmetric PSD `G`:
/// Cholesky with the largest remaining diagonal as the pivot, stopped where what is left of
/// the diagonal is at the level of rounding.
fn pivoted_cholesky(g: &DMatrix<f64>, bound: usize) -> DMatrix<f64> {
    let n = g.nrows();
    let mut left: Vec<f64> = (0..n).map(|i| g[(i, i)]).collect();
    let floor = 1e3 * f64::EPSILON * left.iter().copied().fold(0.0, f64::max);
    let mut r = DMatrix::<f64>::zeros(n, bound.min(n));
    let mut k = 0;
    while k < r.ncols() {
        let (p, &top) = left
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .unwrap_or((0, &0.0));
        if top <= floor {
            break;
        }
        let done = r.columns(0, k);
        let mut col = g.column(p) - done * done.row(p).transpose();
        col /= top.sqrt();
        for (l, c) in left.iter_mut().zip(col.iter()) {
            *l -= c * c;
        }
        left[p] = 0.0;
        r.set_column(k, &col);
        k += 1;
    }
    r.columns(0, k).into_owned()
}

fn row_major(m: &DMatrix<f64>) -> Vec<f64> {
    let mut out = Vec::with_capacity(m.len());
    for r in 0..m.nrows() {
        out.extend(m.row(r).iter());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tensor(p: usize, x: usize, d: usize, seed: u64) -> Vec<Vec<f32>> {
        let mut state = seed;
        (0..p * x)
            .map(|_| {
                (0..d)
                    .map(|_| {
                        state = state
                            .wrapping_mul(6_364_136_223_846_793_005)
                            .wrapping_add(1_442_695_040_888_963_407);
                        ((state >> 33) as f32 / (1u64 << 31) as f32) - 0.5
                    })
                    .collect()
            })
            .collect()
    }

    #[test]
    fn full_rank_hosvd_reconstructs_within_eps_sqrt_n() {
        let (p, x, d) = (4, 3, 5000);
        let cells = tensor(p, x, d, 1);
        let refs: Vec<&[f32]> = cells.iter().map(Vec::as_slice).collect();
        let t = hosvd(&refs, p, x, [Rank::Full; 3]).unwrap();
        assert_eq!(t.ranks, [4, 3, 12]);
        let n = (p * x * d) as f64;
        let tol = f64::from(f32::EPSILON) * n.sqrt();
        let (mut err, mut norm) = (0.0_f64, 0.0_f64);
        for a in 0..p {
            for b in 0..x {
                let r = t.cell(a, b);
                for (u, v) in r.iter().zip(&cells[a * x + b]) {
                    err += f64::from(u - v).powi(2);
                    norm += f64::from(*v).powi(2);
                }
            }
        }
        let rel = (err / norm).sqrt();
        assert!(
            rel < tol,
            "relative reconstruction error {rel} above eps*sqrt(n) = {tol}"
        );
    }

    #[test]
    fn both_eigendecompositions_give_the_eigenpairs_of_nalgebra_s() {
        // 60 cells of 7 numbers (as the head motion's cells are few numbers each): rank 7.
        // Both of facegen's paths (faer's on the whole Gram, and the pivoted Cholesky factor's
        // small problem) against nalgebra's `SymmetricEigen`, an independent implementation.
        let cells = tensor(12, 5, 7, 3);
        let g = gram(&cells.iter().map(Vec::as_slice).collect::<Vec<_>>());
        let sorted = |(values, vectors): (Vec<f64>, DMatrix<f64>)| {
            let mut order: Vec<usize> = (0..values.len()).collect();
            order.sort_by(|&a, &b| values[b].total_cmp(&values[a]));
            let top: Vec<DMatrix<f64>> = order[..7]
                .iter()
                .map(|&i| {
                    let v = vectors.column(i);
                    v * v.transpose()
                })
                .collect();
            (order.iter().map(|&i| values[i]).collect::<Vec<_>>(), top)
        };
        let factored = eigen(&g, 7).unwrap();
        assert_eq!(
            factored.1.ncols(),
            7,
            "the pivoted Cholesky path gives rank-many vectors"
        );
        let reference = nalgebra::SymmetricEigen::new(g.clone());
        let (want, want_projectors) = sorted((
            reference.eigenvalues.iter().copied().collect(),
            reference.eigenvectors,
        ));
        assert!(want[6] > 1e-3 * want[0] && want[7] < 1e-12 * want[0]);
        for path in [factored, eigen(&g, 60).unwrap()] {
            let (got, got_projectors) = sorted(path);
            assert_eq!(got.len(), 60);
            for (k, (a, b)) in got.iter().zip(&want).enumerate() {
                assert!(
                    (a - b).abs() < 1e-9 * want[0],
                    "eigenvalue {k}: {a} against {b}"
                );
            }
            // Each eigenvector up to its sign: the projector onto it.
            for (a, b) in got_projectors.iter().zip(&want_projectors) {
                assert!((a - b).amax() < 1e-9, "{}", (a - b).amax());
            }
        }
    }

    #[test]
    fn factors_are_orthonormal() {
        let (p, x, d) = (3, 4, 3000);
        let cells = tensor(p, x, d, 2);
        let refs: Vec<&[f32]> = cells.iter().map(Vec::as_slice).collect();
        let t = hosvd(&refs, p, x, [Rank::Full; 3]).unwrap();
        let check = |f: &[f64], rows: usize, r: usize, name: &str| {
            for a in 0..r {
                for b in 0..r {
                    let dot: f64 = (0..rows).map(|i| f[i * r + a] * f[i * r + b]).sum();
                    let want = if a == b { 1.0 } else { 0.0 };
                    assert!((dot - want).abs() < 1e-10, "{name}: column {a}.{b} = {dot}");
                }
            }
        };
        check(&t.style, p, t.ranks[0], "S");
        check(&t.expression, x, t.ranks[1], "E");
        let tol = f64::from(f32::EPSILON) * (d as f64).sqrt();
        for a in 0..t.ranks[2] {
            for b in 0..t.ranks[2] {
                let ra = &t.basis[a * d..(a + 1) * d];
                let rb = &t.basis[b * d..(b + 1) * d];
                let dot = super::dot(ra, rb);
                let want = if a == b { 1.0 } else { 0.0 };
                assert!((dot - want).abs() < tol, "F: column {a}.{b} = {dot}");
            }
        }
    }

    #[test]
    fn signs_are_deterministic_under_cell_order_noise() {
        let cells = tensor(2, 2, 1000, 3);
        let refs: Vec<&[f32]> = cells.iter().map(Vec::as_slice).collect();
        let a = hosvd(&refs, 2, 2, [Rank::Full; 3]).unwrap();
        let b = hosvd(&refs, 2, 2, [Rank::Full; 3]).unwrap();
        assert_eq!(a, b);
        for k in 0..a.ranks[0] {
            let col: Vec<f64> = (0..2).map(|p| a.style[p * a.ranks[0] + k]).collect();
            let big = col
                .iter()
                .copied()
                .max_by(|u, v| u.abs().total_cmp(&v.abs()))
                .unwrap();
            assert!(big > 0.0, "style column {k} has a negative largest entry");
        }

        // The cells permuted (persons and expression types reordered): the same factors, rows
        // permuted alike, every sign kept, the core and the basis unchanged. The sign rule
        // (largest-magnitude entry positive) does not depend on the order of the cells.
        let (p, x, d) = (3, 4, 1000);
        let cells = tensor(p, x, d, 7);
        let refs: Vec<&[f32]> = cells.iter().map(Vec::as_slice).collect();
        let a = hosvd(&refs, p, x, [Rank::Full; 3]).unwrap();
        for (persons, types) in [
            ([2, 0, 1], [0, 1, 2, 3]),
            ([0, 1, 2], [3, 1, 0, 2]),
            ([1, 2, 0], [2, 3, 1, 0]),
        ] {
            // Cell (i, j) of the permuted grid is cell (persons[i], types[j]) of the original.
            let permuted: Vec<&[f32]> = (0..p * x)
                .map(|c| refs[persons[c / x] * x + types[c % x]])
                .collect();
            let b = hosvd(&permuted, p, x, [Rank::Full; 3]).unwrap();
            assert_eq!(b.ranks, a.ranks);
            let close = |u: f64, v: f64, what: &str| {
                assert!(
                    (u - v).abs() < 1e-9 * (1.0 + v.abs()),
                    "{persons:?} {types:?}: {what}: {u} vs {v} (a sign flipped?)"
                );
            };
            for (i, &from) in persons.iter().enumerate() {
                for k in 0..a.ranks[0] {
                    close(
                        b.style[i * b.ranks[0] + k],
                        a.style[from * a.ranks[0] + k],
                        "S",
                    );
                }
            }
            for (j, &from) in types.iter().enumerate() {
                for k in 0..a.ranks[1] {
                    let (u, v) = (
                        b.expression[j * b.ranks[1] + k],
                        a.expression[from * a.ranks[1] + k],
                    );
                    close(u, v, "E");
                }
            }
            for (u, v) in b.core.iter().zip(&a.core) {
                close(*u, *v, "core");
            }
            let tol = 1e-4 * a.basis.iter().fold(0.0_f32, |m, v| m.max(v.abs()));
            for (i, (u, v)) in b.basis.iter().zip(&a.basis).enumerate() {
                assert!(
                    (u - v).abs() < tol,
                    "{persons:?} {types:?}: F[{i}]: {u} vs {v} (a sign flipped?)"
                );
            }
        }
    }

    #[test]
    fn in_place_and_spilled_equal_the_borrowed_decomposition_and_give_an_exact_tensor_back() {
        // 4 x 3 cells of 2 terms x 2,500: wider than one GEMM piece, so the in-place basis
        // is built over several pieces.
        let (p, x, d) = (4, 3, 5000);
        let cells = tensor(p, x, d, 11);
        let refs: Vec<&[f32]> = cells.iter().map(Vec::as_slice).collect();
        let flat: Vec<f32> = cells.concat();
        let metric = DMatrix::from_row_slice(2, 2, &[1.0, 0.3, 0.3, 0.5]);
        for (ranks, exact) in [
            ([Rank::Full, Rank::Full, Rank::Fixed(5)], false),
            ([Rank::Full; 3], true),
        ] {
            let want = hosvd_in(&refs, p, x, ranks, Some(&metric)).unwrap();
            // In memory, and spilled to a file (a budget of nothing spills every tensor).
            let dir = tempfile::tempdir().unwrap();
            let spill = crate::MemoryBudget {
                bytes: Some(0),
                spill_dir: Some(dir.path().to_path_buf()),
            };
            // One cell per block (an eighth of the budget), so every block pair is read.
            let mut writer = crate::spill::TensorWriter::new(p * x, d, &spill).unwrap();
            for c in &cells {
                writer.push(c).unwrap();
            }
            let spilled = writer.finish().unwrap();
            assert!(spilled.spilled_to().is_some());
            for (t, in_memory) in [(CellTensor::Memory(flat.clone()), true), (spilled, false)] {
                let (got, back) = hosvd_in_place(t, d, p, x, ranks, Some(&metric)).unwrap();
                assert_eq!(got.ranks, want.ranks);
                assert_eq!(got.is_exact(), exact);
                // A spilled tensor is not given back: its file goes with it.
                assert_eq!(
                    back.as_ref().and_then(CellTensor::in_memory),
                    (exact && in_memory).then_some(&flat[..])
                );
                assert_eq!(
                    (got.style.clone(), got.core.clone()),
                    (want.style.clone(), want.core.clone())
                );
                assert_eq!(got.basis.len(), want.basis.len());
                for (i, (a, b)) in got.basis.iter().zip(&want.basis).enumerate() {
                    assert!(
                        (a - b).abs() <= 1e-6 * b.abs().max(1.0),
                        "basis {i}: {a} vs {b}"
                    );
                }
            }
        }
    }

    #[test]
    fn cells_of_vector_pairs_equal_the_cells_one_by_one() {
        let (p, x, d) = (3, 2, 3000);
        let cells = tensor(p, x, d, 21);
        let refs: Vec<&[f32]> = cells.iter().map(Vec::as_slice).collect();
        let t = hosvd(&refs, p, x, [Rank::Full, Rank::Full, Rank::Fixed(4)]).unwrap();
        let mix: Vec<f64> = (0..t.ranks[0])
            .map(|i| 0.5 * (t.style_of(0)[i] + t.style_of(2)[i]))
            .collect();
        let pairs = [
            (mix.as_slice(), t.expression_of(1)),
            (mix.as_slice(), t.expression_of(0)),
            (t.style_of(1), t.expression_of(1)),
        ];
        let together = t.cells_of(&pairs);
        assert!(t.cells_of(&[]).is_empty());
        for ((s, e), got) in pairs.iter().zip(&together) {
            let mut want = vec![0.0; d];
            t.cell_into(s, e, &mut want);
            for (a, b) in got.iter().zip(&want) {
                assert!((a - b).abs() <= 1e-5 * b.abs().max(1.0), "{a} vs {b}");
            }
        }
    }

    #[test]
    fn the_noise_floor_stops_the_coefficient_rank_at_the_signal() {
        // 120 cells of a rank-5 signal plus independent noise in every cell that holds 0.6 %
        // of the energy: 99.9 % keeps most of the noise's components, the floor only the signal.
        let (p, x, d, signal) = (10, 12, 3000, 5);
        let base = tensor(1, signal, d, 11);
        let weights = tensor(p * x, signal, 1, 12);
        let noise = tensor(p, x, d, 13);
        let clean: Vec<Vec<f32>> = (0..p * x)
            .map(|c| {
                (0..d)
                    .map(|i| {
                        (0..signal)
                            .map(|j| weights[c * signal + j][0] * base[j][i])
                            .sum()
                    })
                    .collect()
            })
            .collect();
        let noisy: Vec<Vec<f32>> = clean
            .iter()
            .zip(&noise)
            .map(|(c, n)| c.iter().zip(n).map(|(a, b)| a + 0.05 * b).collect())
            .collect();
        let refs: Vec<&[f32]> = noisy.iter().map(Vec::as_slice).collect();
        let fit = |rank| hosvd(&refs, p, x, [Rank::Full, Rank::Full, rank]).unwrap();
        let energy = fit(Rank::Energy(0.999));
        let floor = fit(Rank::EnergyAboveNoise(0.999));
        assert!(energy.ranks[2] > 50, "99.9 % keeps {}", energy.ranks[2]);
        assert_eq!(floor.ranks[2], signal);
        // What the floor leaves out is noise: its cells are nearer the noise-free ones.
        let error = |t: &Tucker| -> f64 {
            (0..p * x)
                .map(|c| {
                    let cell = t.cell(c / x, c % x);
                    cell.iter()
                        .zip(&clean[c])
                        .map(|(a, b)| f64::from(a - b).powi(2))
                        .sum::<f64>()
                })
                .sum()
        };
        let (with_noise, without) = (error(&energy), error(&floor));
        assert!(without < 0.2 * with_noise, "{without} vs {with_noise}");
    }

    #[test]
    fn without_a_flat_tail_or_with_few_values_the_floor_keeps_the_energy_rank() {
        // A tail that keeps falling (a noise-free mode; the threshold alone would keep 115 of
        // its 300, the energy 283), and a flat one with too few values.
        let falling: Vec<f64> = (0..300).map(|i| 0.99_f64.powi(i)).collect();
        let flat: Vec<f64> = (0..crate::config::NOISE_FLOOR_MIN_VALUES - 1)
            .map(|i| if i < 5 { 1.0 } else { 0.05 })
            .collect();
        for values in [falling, flat] {
            let n = values.len();
            let energy = Rank::Energy(0.999).kept(&values, n, 1 << 20, "c").unwrap();
            let floor = Rank::EnergyAboveNoise(0.999)
                .kept(&values, n, 1 << 20, "c")
                .unwrap();
            assert_eq!(floor, energy, "{n} values");
        }
        // The same flat tail with enough values has its floor at the 5 leading ones.
        let flat: Vec<f64> = (0..200).map(|i| if i < 5 { 1.0 } else { 0.05 }).collect();
        let floor = Rank::EnergyAboveNoise(0.999)
            .kept(&flat, 200, 1 << 20, "c")
            .unwrap();
        assert_eq!(floor, 5);
    }

    #[test]
    fn truncation_keeps_the_leading_subspace() {
        // A rank-1 style structure plus small noise: rank-1 truncation explains nearly all of it.
        let (p, x, d) = (3, 2, 2000);
        let base = tensor(1, x, d, 4);
        let noise = tensor(p, x, d, 5);
        let cells: Vec<Vec<f32>> = (0..p * x)
            .map(|c| {
                let scale = 1.0 + (c / x) as f32;
                base[c % x]
                    .iter()
                    .zip(&noise[c])
                    .map(|(b, n)| scale * b + 1e-3 * n)
                    .collect()
            })
            .collect();
        let refs: Vec<&[f32]> = cells.iter().map(Vec::as_slice).collect();
        let t = hosvd(&refs, p, x, [Rank::Fixed(1), Rank::Full, Rank::Full]).unwrap();
        assert_eq!(t.ranks[0], 1);
        let r = t.cell(2, 1);
        let err: f32 = r
            .iter()
            .zip(&cells[5])
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f32::max);
        assert!(err < 1e-2, "rank-1 truncation error {err}");
        assert!(hosvd(&refs, p, x, [Rank::Fixed(4), Rank::Full, Rank::Full]).is_err());
    }

    #[test]
    fn under_a_metric_the_basis_is_metric_orthonormal_and_truncation_loses_the_left_out_energy() {
        // Cells of K = 3 terms x 400; a metric that weighs the third term a thousandth: in it the
        // cells are nearly their first two terms, whose content is rank 2 over the cells; the
        // third holds large noise (the nearly dependent kernel directions of real coefficients).
        let (p, x, k, n) = (3, 4, 3, 400);
        let noise = tensor(p, x, k * n, 11);
        let shapes = tensor(2, 1, 2 * n, 12);
        let cells: Vec<Vec<f32>> = (0..p * x)
            .map(|c| {
                let (a, b) = (1.0 + c as f32, 6.0 * (c as f32 * 0.7).sin());
                let mut cell: Vec<f32> = noise[c].iter().map(|v| 10.0 * v).collect();
                for i in 0..2 * n {
                    cell[i] = a * shapes[0][i] + b * shapes[1][i] + 1e-3 * noise[c][i];
                }
                cell
            })
            .collect();
        let refs: Vec<&[f32]> = cells.iter().map(Vec::as_slice).collect();
        let g = DMatrix::from_row_slice(3, 3, &[1.0, 0.2, 0.0, 0.2, 1.0, 0.0, 0.0, 0.0, 1e-3]);
        let inner = |a: &[f32], b: &[f32]| -> f64 {
            let mut sum = 0.0;
            for i in 0..k {
                for j in 0..k {
                    sum += g[(i, j)] * dot(&a[i * n..(i + 1) * n], &b[j * n..(j + 1) * n]);
                }
            }
            sum
        };

        let full = hosvd_in(&refs, p, x, [Rank::Full; 3], Some(&g)).unwrap();
        assert_eq!(full.ranks, [3, 4, 12]);
        for a in 0..12 {
            for b in 0..12 {
                let (ra, rb) = (
                    &full.basis[a * k * n..][..k * n],
                    &full.basis[b * k * n..][..k * n],
                );
                let want = if a == b { 1.0 } else { 0.0 };
                let got = inner(ra, rb);
                assert!((got - want).abs() < 1e-3, "F: {a}.{b} = {got} under G");
            }
        }
        for (c, cell) in cells.iter().enumerate() {
            let back = full.cell(c / x, c % x);
            let err: f32 = back
                .iter()
                .zip(cell)
                .map(|(u, v)| (u - v).abs())
                .fold(0.0, f32::max);
            assert!(err < 1e-3, "cell {c} comes back {err} off");
        }

        // 99 % of the energy in the metric: two components, where the plain HOSVD needs more
        // (the third term is as large as the others in plain numbers).
        let metric = hosvd_in(
            &refs,
            p,
            x,
            [Rank::Full, Rank::Full, Rank::Energy(0.99)],
            Some(&g),
        )
        .unwrap();
        let plain = hosvd(&refs, p, x, [Rank::Full, Rank::Full, Rank::Energy(0.99)]).unwrap();
        assert_eq!(metric.ranks[2], 2);
        assert!(plain.ranks[2] > 6, "plain rank {}", plain.ranks[2]);
        // What truncation leaves out, measured under G, is the discarded squared singular values.
        let lost: f64 = (0..p * x)
            .map(|c| {
                let back = metric.cell(c / x, c % x);
                let d: Vec<f32> = back.iter().zip(&cells[c]).map(|(u, v)| u - v).collect();
                inner(&d, &d)
            })
            .sum();
        let left_out: f64 = metric.singular_values[2][2..].iter().map(|v| v * v).sum();
        assert!(
            (lost - left_out).abs() < 1e-3 * left_out,
            "lost {lost} vs the left-out energy {left_out}"
        );
    }

    #[test]
    fn energy_keeps_the_fewest_components_that_reach_it() {
        // Style mode of the tensor above: one dominant person direction, noise in the rest.
        let (p, x, d) = (3, 2, 2000);
        let base = tensor(1, x, d, 4);
        let noise = tensor(p, x, d, 5);
        let cells: Vec<Vec<f32>> = (0..p * x)
            .map(|c| {
                base[c % x]
                    .iter()
                    .zip(&noise[c])
                    .map(|(b, n)| (1.0 + (c / x) as f32) * b + 1e-2 * n)
                    .collect()
            })
            .collect();
        let refs: Vec<&[f32]> = cells.iter().map(Vec::as_slice).collect();
        let full = hosvd(&refs, p, x, [Rank::Full; 3]).unwrap();
        assert!(
            full.retained_energy()
                .iter()
                .all(|&e| (e - 1.0).abs() < 1e-15)
        );
        let sv = &full.singular_values[0];
        let total: f64 = sv.iter().map(|v| v * v).sum();
        let first = sv[0] * sv[0] / total;
        assert!(first > 0.99 && first < 1.0, "leading style energy {first}");
        for (energy, want) in [(first - 1e-9, 1), (0.5 * (first + 1.0), 2), (1.0, 3)] {
            let t = hosvd(&refs, p, x, [Rank::Energy(energy), Rank::Full, Rank::Full]).unwrap();
            assert_eq!(t.ranks[0], want, "energy {energy}");
            let kept = t.retained_energy()[0];
            assert!(kept >= energy - 1e-12, "kept {kept} below {energy}");
            assert_eq!(t.is_exact(), want == 3);
        }
        for bad in [0.0, -0.1, 1.5, f64::NAN] {
            let e = hosvd(&refs, p, x, [Rank::Energy(bad), Rank::Full, Rank::Full]).unwrap_err();
            assert!(e.to_string().contains("(0, 1]"), "{e}");
        }
    }
}
