//! Missing cells: completing the persons x expressions x D tensor before its HOSVD (Eq. 7).
//!
//! When person `p` never performed expression `e`, the cell `ℬ(p, e)` is unknown. With `O` the
//! observed cells, three fills are offered ([`Fill`]):
//!
//! - **expression mean**: `ℬ̂(p, e) = mean_{q : (q, e) ∈ O} ℬ(q, e)`;
//! - **additive**: `ℬ̂(p, e) = a_p + b_e`, the least-squares two-way fit over `O` (alternating
//!   means from `a = 0`: the first sweep is the expression's mean plus the person's mean
//!   offset over their observed expressions; sweeps repeat until the change is below 1e-10);
//! - **low-rank** (the default): EM imputation with a truncated Tucker model of each person's
//!   deviation from the expression's mean. Start at the additive fill, then repeat: take the
//!   completed tensor's expression means `b_e` and deviations `ℛ(p, e) = ℬ(p, e) - b_e`;
//!   `U₁` (P x r₁) and `U₂` (X x r₂), the leading eigenvectors of the deviations' mode-1 and
//!   mode-2 Grams; `ℛ̂ = ℛ ×₁ U₁ S U₁ᵀ ×₂ U₂U₂ᵀ`, with `S` the person mode's soft threshold
//!   (below); replace **only** the missing cells by `b_e + ℛ̂(p, e)`; stop when their RMS
//!   change is below [`TOLERANCE`] times the observed cells' RMS, or after
//!   [`MAX_ITERATIONS`]. Mode 3 is kept whole: the fill asks which persons
//!   and expressions deviate alike, not which coefficients matter. This is the missing-data
//!   scheme of Bolkart and Wuhrer's robust multilinear model (on GRBF coefficients, centred per
//!   expression). Ranks `(0, 0)` keep no deviation (the expression mean); full ranks keep the
//!   start (the additive fill); the ranks in between are what the data decide.
//!
//! **The soft threshold.** `S = diag(max(0, 1 - σ_ν / σ_k))` lowers each kept singular value
//! `σ_k` of the deviations' person unfolding by `σ_ν`, the RMS of the singular values the rank
//! discards (the soft-impute step of Mazumder, Hastie and Tibshirani). Without it, a person who
//! deviates from the others alone becomes the leading person component, and their missing cell
//! is then held up by nothing but its own value: the iterations let it drift. On capture-like
//! data with 4 persons, one person's missing surprise went to 9.6x the mean baseline's error
//! after 500 iterations (13x after 2,000), never converging; with the threshold it stops at
//! 0.69x in 63 iterations (`docs/missing-cells.md`). Exactly low-rank deviations discard nothing
//! and are recovered exactly (more slowly); noise in some types lowers the other types' kept
//! components a little (2.5 % in the unit test).
//!
//! **The inner product.** Cells are GRBF coefficient matrices (K x 3V, term-major), and the
//! fills measure them by the motion they make over one cycle, `‖X‖² = tr(Xᵀ G X)` with `G`
//! the kernel's cycle Gram ([`crate::map::cycle_gram`]; `FillOptions::metric`), not by the raw
//! coefficients: Gaussian terms plus the constant, cosine and sine terms are nearly dependent,
//! and raw-coefficient distances are dominated by directions that barely move the face (on
//! capture-like data the raw held-out error was 0.57 of the cells' norm against 0.05 in motion,
//! and the ranks it chose predicted worse; see `docs/missing-cells.md`). The fills are linear
//! combinations of observed cells, so the inner product changes which combination, never what
//! is combined. The completed tensor's HOSVD measures in the same inner product
//! ([`hosvd_in`]), so its ranks keep a share of the motion.
//!
//! **Fill ranks.** Unless given ([`crate::TrainConfig::fill_ranks`]), they are chosen for each
//! expression with a missing cell, by leave-one-observed-cell-out over that expression's
//! observed cells (over all observed cells where fewer than [`MIN_TYPE_CELLS`] of them can be
//! held out): types differ in
//! how far one person's deviation carries over to them (on capture-like data a type performed
//! with other channels than the rest was filled 1.2x worse than the mean baseline by the ranks
//! that suited the others, and better than it at its own). For `(0, 0)` and every pair `1 ≤ r₁ ≤ min(P - 1, 8)`,
//! `1 ≤ r₂ ≤ min(X, 8)` (the deviations sum to zero over persons, so `r₁ = P - 1` is already
//! full), each observed cell whose removal leaves the grid trainable (at most
//! [`HELD_OUT_CELLS`] of them, evenly spread in cell order) is filled from the others, and the
//! pair with the smallest `Σ ‖ℬ̂(c) - ℬ(c)‖² / Σ ‖ℬ(c)‖²` wins; ties go to the smaller ranks.
//! Where no observed cell can be removed, the ranks are full (the additive fill).
//!
//! **Cost.** Every fill is a linear combination of observed cells, so everything runs in their
//! span. With the observed cells' Gram `G_O = Q Λ Qᵀ` (O x O, one pass over the data), cell `c`
//! has coordinates `y_c = Λ^{1/2} Qᵀ e_c`, an isometry: means, mode Grams and Tucker
//! projections are the same on the `P x X x r` tensor of coordinates (`r ≤ O`), where the
//! iterations and the rank choice run without touching the data (the rank choice on the leading
//! [`CHOICE_DIMENSIONS`] coordinates, each trial to [`CHOICE_TOLERANCE`] or at most
//! [`CHOICE_ITERATIONS`] iterations). Each
//! filled cell is then made once, as `Σ_o w_o ℬ(o)` with `w = Q Λ^{-1/2} y` (a second pass),
//! and the completed tensor's Gram follows from the weights, so the HOSVD reads the data
//! only once more (for its basis). A complete grid goes straight to [`hosvd_in`].

use faer::MatRef;
use nalgebra::{DMatrix, SymmetricEigen};

use crate::config::Fill;
use crate::par::prelude::*;
use crate::{Error, Result};

#[cfg(test)]
use super::dot;
use super::gram::{Products, combine_rows, gram_by_panels, syrk_add, syrk_add_f32};
use super::{GEMM_COLUMNS as CHUNK, Rank, Tucker, cell_gram, hosvd_in, hosvd_with_gram};

/// Iteration cap of the low-rank fill.
pub const MAX_ITERATIONS: usize = 2000;
/// The low-rank fill stops when the filled cells' RMS change is below this fraction of the
/// observed cells' RMS.
pub const TOLERANCE: f64 = 1e-7;
/// Largest style or expression rank the rank choice tries.
pub const MAX_FILL_RANK: usize = 8;
/// At most this many observed cells are held out by the rank choice.
pub const HELD_OUT_CELLS: usize = 16;
/// The ranks of one expression's fill are chosen from its own cells only when at least this
/// many of them can be held out; with fewer the choice over all cells is steadier.
pub const MIN_TYPE_CELLS: usize = 3;
/// The rank choice works on at most this many leading coordinates of the observed span.
pub const CHOICE_DIMENSIONS: usize = 32;
/// Iteration cap and tolerance of each trial fill of the rank choice (it compares ranks; the
/// final fill runs to [`TOLERANCE`]).
pub const CHOICE_ITERATIONS: usize = 200;
pub const CHOICE_TOLERANCE: f64 = 1e-5;
/// Directions of the observed cells' span with eigenvalues below this fraction of the largest
/// are dropped (they are rounding noise).
const SPAN_EPS: f64 = 1e-12;
/// Columns of each term per panel of a metric Gram ([`metric_gram`]): 2,660 cells of 29 terms
/// make a packed f64 panel of 39 MB.
const METRIC_PANEL: usize = 64;
/// Eigenvalues of a metric below this fraction of its largest are its null directions
/// ([`metric_gram`] leaves them out).
const NULL_METRIC: f64 = 1e-12;
/// Sweep cap and relative tolerance of the additive fit.
const ADDITIVE_SWEEPS: usize = 1000;
const ADDITIVE_TOLERANCE: f64 = 1e-10;

/// How a tensor's missing cells were filled.
#[derive(Clone, Debug, PartialEq)]
pub struct FillReport {
    /// The method used ([`crate::TrainConfig::fill`]).
    pub method: Fill,
    /// The filled cells, `p * expressions + e`, in order (empty for a complete grid).
    pub filled: Vec<usize>,
    /// Low-rank fill: per expression that has filled cells, `(expression, ranks, where they
    /// came from)`, the style and expression ranks its cells were filled at (empty for the
    /// other methods and a complete grid).
    pub ranks: Vec<(usize, [usize; 2], RankChoice)>,
    /// Iterations of the fill (low-rank: EM iterations; additive: sweeps).
    pub iterations: usize,
    /// Whether the iterations met their tolerance before the cap.
    pub converged: bool,
    /// Persons and expressions of the grid.
    pub grid: [usize; 2],
}

/// Where the low-rank fill's ranks came from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RankChoice {
    /// Given by [`crate::TrainConfig::fill_ranks`].
    Given,
    /// Chosen by leave-one-cell-out, with the relative error
    /// `Σ‖ℬ̂(c) - ℬ(c)‖² / Σ‖ℬ(c)‖²` of the held-out cells.
    HeldOut {
        /// `Σ‖ℬ̂(c) - ℬ(c)‖² / Σ‖ℬ(c)‖²` over the held-out cells `c`, at the chosen ranks.
        relative_error: f64,
        /// How many observed cells were held out.
        cells: usize,
    },
    /// No observed cell could be held out (each is needed to keep the grid linked): (1, 1).
    NothingToHoldOut,
}

impl FillReport {
    /// Whether low-rank fill ranks keep every deviation (person rank `P - 1`, all
    /// expressions), which leaves the additive fill.
    #[must_use]
    pub fn is_additive(&self, [r1, r2]: [usize; 2]) -> bool {
        r1 + 1 >= self.grid[0] && r2 >= self.grid[1]
    }

    /// The ranks the cells of expression `e` were filled at (low-rank fill).
    #[must_use]
    pub fn ranks_of(&self, e: usize) -> Option<[usize; 2]> {
        self.ranks.iter().find(|r| r.0 == e).map(|r| r.1)
    }

    pub(crate) fn complete(method: Fill, persons: usize, expressions: usize) -> Self {
        Self {
            method,
            filled: Vec::new(),
            ranks: Vec::new(),
            iterations: 0,
            converged: true,
            grid: [persons, expressions],
        }
    }
}

/// The groups of persons and expressions linked by observed cells: the connected components
/// of the bipartite graph whose nodes are the persons and the expressions and whose edges are
/// the observed cells (`observed[p * expressions + e]`). Each group is `(persons,
/// expressions)`, sorted; a person or expression without an observed cell is a group alone.
#[must_use]
pub fn groups(
    observed: &[bool],
    persons: usize,
    expressions: usize,
) -> Vec<(Vec<usize>, Vec<usize>)> {
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    // Union-find over persons (0..P) and expressions (P..P+X).
    let mut parent: Vec<usize> = (0..persons + expressions).collect();
    for p in 0..persons {
        for e in 0..expressions {
            if observed[p * expressions + e] {
                let (a, b) = (root(&mut parent, p), root(&mut parent, persons + e));
                parent[a.max(b)] = a.min(b);
            }
        }
    }
    let mut out: Vec<(usize, Vec<usize>, Vec<usize>)> = Vec::new();
    for node in 0..persons + expressions {
        let r = root(&mut parent, node);
        let at = out.iter().position(|g| g.0 == r).unwrap_or_else(|| {
            out.push((r, Vec::new(), Vec::new()));
            out.len() - 1
        });
        if node < persons {
            out[at].1.push(node);
        } else {
            out[at].2.push(node - persons);
        }
    }
    out.into_iter().map(|(_, p, e)| (p, e)).collect()
}

/// Whether a grid with these observed cells can be filled: every person and every expression
/// has an observed cell, and the observed cells link them all ([`groups`] is one group).
#[must_use]
pub fn fillable(observed: &[bool], persons: usize, expressions: usize) -> bool {
    persons * expressions > 0 && groups(observed, persons, expressions).len() == 1 && {
        let g = &groups(observed, persons, expressions)[0];
        g.0.len() == persons && g.1.len() == expressions
    }
}

/// How to fill the missing cells.
#[derive(Clone, Copy, Debug, Default)]
pub struct FillOptions<'a> {
    pub method: Fill,
    /// The low-rank fill's style and expression ranks (`None`: chosen by leave-one-cell-out).
    pub ranks: Option<[usize; 2]>,
    /// `G` (K x K) of the inner product `tr(Xᵀ G Y)` the fill measures cells in, for cells
    /// that are K x (D / K) term-major; `None`: the plain dot product of the cells.
    pub metric: Option<&'a DMatrix<f64>>,
}

/// HOSVD (at `ranks`, as [`hosvd`]) of the persons x expressions tensor whose cell `(p, e)` is
/// `cells[p * expressions + e]`, `None` where it is missing: the missing cells are filled as
/// `options` say first. With no missing cell this is [`hosvd`] itself. Returns the model of the
/// completed tensor and how it was filled.
#[allow(clippy::too_many_lines)] // checks, the fill, then the completed tensor's HOSVD
pub fn hosvd_with_holes(
    cells: &[Option<&[f32]>],
    persons: usize,
    expressions: usize,
    ranks: [Rank; 3],
    options: &FillOptions<'_>,
) -> Result<(Tucker, FillReport)> {
    let method = options.method;
    let n = persons * expressions;
    if n == 0 || cells.len() != n {
        return Err(Error::Numeric(format!(
            "HOSVD needs {persons} x {expressions} cells, got {}",
            cells.len()
        )));
    }
    if cells.iter().all(Option::is_some) {
        let full: Vec<&[f32]> = cells.iter().flatten().copied().collect();
        return Ok((
            hosvd_in(&full, persons, expressions, ranks, options.metric)?,
            FillReport::complete(method, persons, expressions),
        ));
    }
    let known: Vec<bool> = cells.iter().map(Option::is_some).collect();
    if !fillable(&known, persons, expressions) {
        return Err(Error::Numeric(
            "the observed cells do not link every person and expression; the missing cells cannot be filled"
                .into(),
        ));
    }
    let observed: Vec<&[f32]> = cells.iter().flatten().copied().collect();
    let dim = observed[0].len();
    if observed.iter().any(|c| c.len() != dim) {
        return Err(Error::Numeric("HOSVD cells differ in length".into()));
    }
    if let (Fill::LowRank, Some([r1, r2])) = (method, options.ranks)
        && (r1 > persons || r2 > expressions)
    {
        return Err(Error::Config(format!(
            "fill ranks {r1}, {r2} exceed the grid's {persons} persons x {expressions} expressions"
        )));
    }

    let g_observed = cell_gram(&observed, options.metric, Products::F64)?;
    let (coordinates, back) = span(&g_observed)?;
    let mut t: Vec<Vec<f64>> = vec![vec![0.0; back.ncols()]; n];
    for (i, c) in (0..n).filter(|&c| known[c]).enumerate() {
        t[c].clone_from(&coordinates[i]);
    }
    // The low-rank fill's ranks, per expression with a missing cell: given, or chosen by
    // leave-one-out over that expression's observed cells (types differ in how persons deviate
    // from them, e.g. one a person performs unlike any other), falling back to all cells.
    let missing_expressions: Vec<usize> = (0..expressions)
        .filter(|&e| (0..persons).any(|p| !known[p * expressions + e]))
        .collect();
    let ranks_used: Vec<(usize, [usize; 2], RankChoice)> = match (method, options.ranks) {
        (Fill::LowRank, Some(r)) => missing_expressions
            .iter()
            .map(|&e| (e, r, RankChoice::Given))
            .collect(),
        (Fill::LowRank, None) => {
            // The choice over all cells only where some type needs it (it is the costly part).
            let all = std::cell::OnceCell::new();
            missing_expressions
                .iter()
                .map(|&e| {
                    let (r, choice) = match choose_ranks(&t, &known, persons, expressions, Some(e))
                    {
                        own @ (_, RankChoice::HeldOut { cells, .. }) if cells >= MIN_TYPE_CELLS => {
                            own
                        }
                        _ => *all
                            .get_or_init(|| choose_ranks(&t, &known, persons, expressions, None)),
                    };
                    (e, r, choice)
                })
                .collect()
        }
        _ => Vec::new(),
    };
    let (iterations, converged) = if ranks_used.is_empty() {
        fill_coordinates(
            &mut t,
            &known,
            persons,
            expressions,
            method,
            [persons, expressions],
            (MAX_ITERATIONS, TOLERANCE),
        )
    } else {
        // One fill per distinct rank pair; each keeps the cells of its expressions.
        let mut runs = (0, true);
        let mut pairs: Vec<[usize; 2]> = ranks_used.iter().map(|r| r.1).collect();
        pairs.sort_unstable();
        pairs.dedup();
        let start = t.clone();
        for pair in pairs {
            let mut trial = start.clone();
            let (i, c) = fill_coordinates(
                &mut trial,
                &known,
                persons,
                expressions,
                method,
                pair,
                (MAX_ITERATIONS, TOLERANCE),
            );
            runs = (runs.0.max(i), runs.1 && c);
            for &(e, _, _) in ranks_used.iter().filter(|r| r.1 == pair) {
                for p in (0..persons).filter(|&p| !known[p * expressions + e]) {
                    t[p * expressions + e].clone_from(&trial[p * expressions + e]);
                }
            }
        }
        runs
    };

    // Each filled cell as weights over the observed cells; the completed tensor's Gram.
    let filled: Vec<usize> = (0..n).filter(|&c| !known[c]).collect();
    let mut weights: Vec<Vec<f64>> = Vec::with_capacity(n);
    let mut at = 0;
    for c in 0..n {
        if known[c] {
            let mut w = vec![0.0; observed.len()];
            w[at] = 1.0;
            at += 1;
            weights.push(w);
        } else {
            let w = &back * nalgebra::DVector::from_column_slice(&t[c]);
            weights.push(w.as_slice().to_vec());
        }
    }
    let gw: Vec<Vec<f64>> = weights
        .iter()
        .map(|w| {
            (&g_observed * nalgebra::DVector::from_column_slice(w))
                .as_slice()
                .to_vec()
        })
        .collect();
    let gram_all = DMatrix::from_fn(n, n, |a, b| dot64(&weights[a], &gw[b]));
    let made: Vec<Vec<f32>> = filled
        .iter()
        .map(|&c| combine(&observed, &weights[c], dim))
        .collect();
    let all: Vec<&[f32]> = (0..n)
        .map(|c| match (cells[c], filled.iter().position(|&f| f == c)) {
            (Some(x), _) => x,
            (None, Some(i)) => made[i].as_slice(),
            (None, None) => unreachable!("every missing cell was filled"),
        })
        .collect();
    let tucker = hosvd_with_gram(&all, &gram_all, persons, expressions, ranks)?;
    Ok((
        tucker,
        FillReport {
            method,
            filled,
            ranks: ranks_used,
            iterations,
            converged,
            grid: [persons, expressions],
        },
    ))
}

/// `⟨a, b⟩ = tr(aᵀ G b)` between every pair of cells (K x (D / K) term-major), as a Gram
/// matrix: with `G = L Lᵀ` it is the plain Gram of the cells `Lᵀ a`, made chunk by chunk
/// of columns so that no transformed copy of the cells is held; its products in `products`.
pub(crate) fn metric_gram(
    cells: &[&[f32]],
    metric: &DMatrix<f64>,
    products: Products,
) -> Result<DMatrix<f64>> {
    let k = metric.nrows();
    let dim = cells[0].len();
    if k == 0 || metric.ncols() != k || !dim.is_multiple_of(k) {
        return Err(Error::Numeric(format!(
            "a {}-term metric does not fit cells of length {dim}",
            metric.nrows()
        )));
    }
    let n = dim / k;
    let eig = SymmetricEigen::new(metric.clone());
    // The metric's null directions add nothing (the kernel's cycle Gram has three, about 1e-15
    // of its largest eigenvalue: its constant and first harmonic lie in the Gaussians' span),
    // so L keeps only the `r` others: l[kk * r + j] = L[kk, j] = V[kk, j] sqrt(lambda_j).
    let top = eig.eigenvalues.max();
    let kept: Vec<usize> = (0..k)
        .filter(|&j| eig.eigenvalues[j] > NULL_METRIC * top)
        .collect();
    let r = kept.len();
    let l: Vec<f64> = (0..k * r)
        .map(|i| {
            let j = kept[i % r];
            eig.eigenvectors[(i / r, j)] * eig.eigenvalues[j].sqrt()
        })
        .collect();
    let l32: Vec<f32> = l.iter().map(|&x| x as f32).collect();
    let m = cells.len();
    // Per panel of `w` columns of each term: the transformed cells `Lᵀ a` of the panel (one
    // GEMM per cell), cell `a`'s r x w numbers as row `a` of one m x (r w) matrix, whose Gram
    // is the panel's share.
    let g = gram_by_panels(m, n, METRIC_PANEL, &|start, w, scratch, g| match products {
        Products::F64 => {
            let t = &mut scratch.wide;
            t.clear();
            t.resize(m * r * w, 0.0);
            let mut panel = vec![0.0_f64; k * w];
            for (a, cell) in cells.iter().enumerate() {
                for (kk, row) in panel.chunks_exact_mut(w).enumerate() {
                    let src = &cell[kk * n + start..kk * n + start + w];
                    for (d, &x) in row.iter_mut().zip(src) {
                        *d = f64::from(x);
                    }
                }
                let panel = MatRef::from_column_major_slice(&panel, w, k);
                combine_rows(panel, &l, &mut t[a * r * w..(a + 1) * r * w]);
            }
            syrk_add(t, m, g);
        }
        Products::F32 => {
            let t = &mut scratch.narrow;
            t.resize(m * r * w, 0.0);
            for (a, cell) in cells.iter().enumerate() {
                // The cell's panel in place: k rows of w, a term's length apart.
                let panel = MatRef::from_column_major_slice_with_stride(&cell[start..], w, k, n);
                combine_rows(panel, &l32, &mut t[a * r * w..(a + 1) * r * w]);
            }
            syrk_add_f32(t, m, &mut scratch.partial, g);
        }
    });
    Ok(g)
}

/// Isometric coordinates of the observed cells in their span (row `i` of the first value is
/// cell `i`'s), and the map back from coordinates to weights over the cells (O x r).
fn span(g: &DMatrix<f64>) -> Result<(Vec<Vec<f64>>, DMatrix<f64>)> {
    let n = g.nrows();
    let (values, vectors) = super::symmetric_eigen(g)?;
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| values[b].total_cmp(&values[a]));
    let top = order.first().map_or(0.0, |&i| values[i]);
    if top.is_nan() || top <= 0.0 {
        return Err(Error::Numeric(
            "the observed cells are all zeros (no motion in the data?)".into(),
        ));
    }
    let keep: Vec<usize> = order
        .into_iter()
        .filter(|&i| values[i] > SPAN_EPS * top)
        .collect();
    let coordinates = (0..n)
        .map(|c| {
            keep.iter()
                .map(|&k| values[k].sqrt() * vectors[(c, k)])
                .collect()
        })
        .collect();
    let back = DMatrix::from_fn(n, keep.len(), |c, j| {
        vectors[(c, keep[j])] / values[keep[j]].sqrt()
    });
    Ok((coordinates, back))
}

/// The ranks of the low-rank fill by leave-one-observed-cell-out (module docs), holding out
/// only cells of `expression` where given; full ranks (the additive fill) where no observed
/// cell can be held out.
fn choose_ranks(
    t: &[Vec<f64>],
    known: &[bool],
    persons: usize,
    expressions: usize,
    expression: Option<usize>,
) -> ([usize; 2], RankChoice) {
    let removable: Vec<usize> = (0..known.len())
        .filter(|&c| {
            known[c] && expression.is_none_or(|e| c % expressions == e) && {
                let mut k = known.to_vec();
                k[c] = false;
                fillable(&k, persons, expressions)
            }
        })
        .collect();
    if removable.is_empty() {
        return ([persons - 1, expressions], RankChoice::NothingToHoldOut);
    }
    let held: Vec<usize> = if removable.len() <= HELD_OUT_CELLS {
        removable
    } else {
        (0..HELD_OUT_CELLS)
            .map(|i| removable[i * removable.len() / HELD_OUT_CELLS])
            .collect()
    };
    // The leading coordinates (they come sorted by the span's eigenvalues).
    let r = t[0].len().min(CHOICE_DIMENSIONS);
    let t: Vec<Vec<f64>> = t.iter().map(|c| c[..r].to_vec()).collect();
    let norm: f64 = held.iter().map(|&c| dot64(&t[c], &t[c])).sum();
    let mut candidates: Vec<[usize; 2]> = vec![[0, 0]];
    // Deviations from the expression means sum to zero over persons: person-mode rank P - 1
    // is already full.
    candidates.extend(
        (1..=(persons - 1).min(MAX_FILL_RANK))
            .flat_map(|a| (1..=expressions.min(MAX_FILL_RANK)).map(move |b| [a, b])),
    );
    candidates.sort_by_key(|r| (r[0] + r[1], r[0]));
    let scores: Vec<f64> = candidates
        .par_iter()
        .map(|&ranks| {
            held.iter()
                .map(|&c| {
                    let mut k = known.to_vec();
                    k[c] = false;
                    let mut trial = t.clone();
                    fill_coordinates(
                        &mut trial,
                        &k,
                        persons,
                        expressions,
                        Fill::LowRank,
                        ranks,
                        (CHOICE_ITERATIONS, CHOICE_TOLERANCE),
                    );
                    trial[c]
                        .iter()
                        .zip(&t[c])
                        .map(|(a, b)| (a - b).powi(2))
                        .sum::<f64>()
                })
                .sum::<f64>()
                / norm.max(f64::MIN_POSITIVE)
        })
        .collect();
    let mut best = 0;
    for (i, &s) in scores.iter().enumerate() {
        if s < scores[best] * (1.0 - 1e-9) {
            best = i;
        }
    }
    (
        candidates[best],
        RankChoice::HeldOut {
            relative_error: scores[best],
            cells: held.len(),
        },
    )
}

/// Fills the cells of `t` (coordinates, P * X rows) that are not `known`, in place, by
/// `method` (`ranks`, `(iterations, tolerance)`: the low-rank fill's). Returns the iterations
/// and whether they converged.
fn fill_coordinates(
    t: &mut [Vec<f64>],
    known: &[bool],
    persons: usize,
    expressions: usize,
    method: Fill,
    ranks: [usize; 2],
    stop: (usize, f64),
) -> (usize, bool) {
    match method {
        Fill::ExpressionMean => {
            expression_mean(t, known, persons, expressions);
            (0, true)
        }
        Fill::Additive => additive(t, known, persons, expressions),
        Fill::LowRank => {
            additive(t, known, persons, expressions);
            low_rank(t, known, persons, expressions, ranks, stop)
        }
    }
}

fn expression_mean(t: &mut [Vec<f64>], known: &[bool], persons: usize, expressions: usize) {
    let r = t[0].len();
    for e in 0..expressions {
        let mut mean = vec![0.0; r];
        let mut count = 0.0;
        for p in (0..persons).filter(|&p| known[p * expressions + e]) {
            axpy(&mut mean, 1.0, &t[p * expressions + e]);
            count += 1.0;
        }
        for m in &mut mean {
            *m /= f64::max(count, 1.0);
        }
        for p in (0..persons).filter(|&p| !known[p * expressions + e]) {
            t[p * expressions + e].clone_from(&mean);
        }
    }
}

/// The additive fill of a grid of numbers (`None`: missing): the least-squares fit
/// `a_p + b_e` of the known values, as [`Fill::Additive`] does for cells. The grid must be
/// [`fillable`].
#[must_use]
pub fn additive_values(values: &[Option<f64>], persons: usize, expressions: usize) -> Vec<f64> {
    let known: Vec<bool> = values.iter().map(Option::is_some).collect();
    let mut t: Vec<Vec<f64>> = values.iter().map(|v| vec![v.unwrap_or(0.0)]).collect();
    additive(&mut t, &known, persons, expressions);
    t.into_iter().map(|v| v[0]).collect()
}

/// The least-squares fit `a_p + b_e` of the known cells by alternating means; fills the rest.
fn additive(
    t: &mut [Vec<f64>],
    known: &[bool],
    persons: usize,
    expressions: usize,
) -> (usize, bool) {
    let r = t[0].len();
    let cell = |p: usize, e: usize| p * expressions + e;
    let mut a = vec![vec![0.0; r]; persons];
    let mut b = vec![vec![0.0; r]; expressions];
    let scale: f64 = (0..t.len())
        .filter(|&c| known[c])
        .map(|c| dot64(&t[c], &t[c]))
        .sum::<f64>()
        .max(f64::MIN_POSITIVE);
    let mut sweeps = 0;
    let mut converged = false;
    while sweeps < ADDITIVE_SWEEPS && !converged {
        sweeps += 1;
        let mut change = 0.0;
        for (e, be) in b.iter_mut().enumerate() {
            let mut next = vec![0.0; r];
            let mut count = 0.0;
            for p in (0..persons).filter(|&p| known[cell(p, e)]) {
                axpy(&mut next, 1.0, &t[cell(p, e)]);
                axpy(&mut next, -1.0, &a[p]);
                count += 1.0;
            }
            for v in &mut next {
                *v /= f64::max(count, 1.0);
            }
            change += next
                .iter()
                .zip(be.iter())
                .map(|(x, y)| (x - y).powi(2))
                .sum::<f64>();
            *be = next;
        }
        for (p, ap) in a.iter_mut().enumerate() {
            let mut next = vec![0.0; r];
            let mut count = 0.0;
            for e in (0..expressions).filter(|&e| known[cell(p, e)]) {
                axpy(&mut next, 1.0, &t[cell(p, e)]);
                axpy(&mut next, -1.0, &b[e]);
                count += 1.0;
            }
            for v in &mut next {
                *v /= f64::max(count, 1.0);
            }
            change += next
                .iter()
                .zip(ap.iter())
                .map(|(x, y)| (x - y).powi(2))
                .sum::<f64>();
            *ap = next;
        }
        converged = change <= ADDITIVE_TOLERANCE * ADDITIVE_TOLERANCE * scale;
    }
    for p in 0..persons {
        for e in (0..expressions).filter(|&e| !known[cell(p, e)]) {
            let c = &mut t[cell(p, e)];
            c.clone_from(&a[p]);
            axpy(c, 1.0, &b[e]);
        }
    }
    (sweeps, converged)
}

/// EM iterations of the truncated Tucker fill of the deviations from the expression means,
/// from the current values of the missing cells.
fn low_rank(
    t: &mut [Vec<f64>],
    known: &[bool],
    persons: usize,
    expressions: usize,
    [r1, r2]: [usize; 2],
    (iterations, tolerance): (usize, f64),
) -> (usize, bool) {
    let cell = |p: usize, e: usize| p * expressions + e;
    let missing: Vec<usize> = (0..t.len()).filter(|&c| !known[c]).collect();
    let observed = t.len() - missing.len();
    if missing.is_empty() || (r1 + 1 >= persons && r2 >= expressions) {
        return (0, true);
    }
    let r = t[0].len();
    let observed_ms: f64 = (0..t.len())
        .filter(|&c| known[c])
        .map(|c| dot64(&t[c], &t[c]))
        .sum::<f64>()
        / observed as f64;
    let limit = tolerance * tolerance * observed_ms * missing.len() as f64;
    for iteration in 1..=iterations {
        // Expression means and deviations of the completed tensor.
        let means: Vec<Vec<f64>> = (0..expressions)
            .map(|e| {
                let mut m = vec![0.0; r];
                for p in 0..persons {
                    axpy(&mut m, 1.0 / persons as f64, &t[cell(p, e)]);
                }
                m
            })
            .collect();
        let next: Vec<Vec<f64>> = if r1 == 0 || r2 == 0 {
            missing
                .iter()
                .map(|&c| means[c % expressions].clone())
                .collect()
        } else {
            let dev: Vec<Vec<f64>> = (0..t.len())
                .map(|c| {
                    let mut d = t[c].clone();
                    axpy(&mut d, -1.0, &means[c % expressions]);
                    d
                })
                .collect();
            let g1 = DMatrix::from_fn(persons, persons, |p, q| {
                (0..expressions)
                    .map(|e| dot64(&dev[cell(p, e)], &dev[cell(q, e)]))
                    .sum()
            });
            let g2 = DMatrix::from_fn(expressions, expressions, |e, f| {
                (0..persons)
                    .map(|p| dot64(&dev[cell(p, e)], &dev[cell(p, f)]))
                    .sum()
            });
            let p1 = soft_projector(&g1, r1);
            let p2 = projector(&g2, r2);
            // Z_e(q) = Σ_f P2[e, f] dev(q, f), for the expressions that have a missing cell.
            let mut z: Vec<Option<Vec<Vec<f64>>>> = vec![None; expressions];
            for &c in &missing {
                let e = c % expressions;
                if z[e].is_none() {
                    z[e] = Some(
                        (0..persons)
                            .map(|q| {
                                let mut acc = vec![0.0; r];
                                for f in 0..expressions {
                                    axpy(&mut acc, p2[(e, f)], &dev[cell(q, f)]);
                                }
                                acc
                            })
                            .collect(),
                    );
                }
            }
            missing
                .iter()
                .map(|&c| {
                    let (p, e) = (c / expressions, c % expressions);
                    let mut acc = means[e].clone();
                    for (q, zq) in z[e].as_ref().expect("made above").iter().enumerate() {
                        axpy(&mut acc, p1[(p, q)], zq);
                    }
                    acc
                })
                .collect()
        };
        let mut change = 0.0;
        for (&c, v) in missing.iter().zip(next) {
            change += v
                .iter()
                .zip(&t[c])
                .map(|(a, b)| (a - b).powi(2))
                .sum::<f64>();
            t[c] = v;
        }
        if change <= limit {
            return (iteration, true);
        }
    }
    (iterations, false)
}

/// `U Uᵀ` for the `rank` leading eigenvectors `U` of a symmetric PSD matrix (the identity at
/// full rank).
fn projector(g: &DMatrix<f64>, rank: usize) -> DMatrix<f64> {
    let n = g.nrows();
    if rank >= n {
        return DMatrix::identity(n, n);
    }
    let u = leading(g, rank).1;
    &u * u.transpose()
}

/// The soft-thresholded projector of the person mode: `Σ_k max(0, 1 - σ_ν / σ_k) u_k u_kᵀ` over
/// the `rank` leading eigenvectors `u_k` of the deviations' Gram `g` (eigenvalues `σ_k²`), with
/// `σ_ν` the RMS singular value of the components the rank discards (those above rounding).
/// Applied to the deviations, it is their rank-`rank` approximation with every singular value
/// lowered by `σ_ν`, the soft-impute step: a component that only a filled cell's own value
/// holds up (a person who deviates alone, whose fill would otherwise keep whatever value it
/// has) shrinks by `σ_ν` each iteration until the observed cells hold it, instead of drifting.
/// Exactly low-rank deviations (nothing discarded) are projected unchanged.
fn soft_projector(g: &DMatrix<f64>, rank: usize) -> DMatrix<f64> {
    let n = g.nrows();
    let (values, u) = leading(g, n);
    let top = values.first().copied().unwrap_or(0.0).max(0.0);
    let rest: Vec<f64> = values
        .iter()
        .skip(rank)
        .copied()
        .filter(|&v| v > SPAN_EPS * top)
        .collect();
    let noise = if rest.is_empty() {
        0.0
    } else {
        (rest.iter().sum::<f64>() / rest.len() as f64).sqrt()
    };
    let shrink = DMatrix::from_fn(n, n, |i, j| {
        if i != j || i >= rank || values[i] <= 0.0 {
            0.0
        } else {
            (1.0 - noise / values[i].sqrt()).max(0.0)
        }
    });
    &u * shrink * u.transpose()
}

/// The eigenvalues of a symmetric matrix in decreasing order, and the eigenvectors of the
/// `count` largest as columns.
fn leading(g: &DMatrix<f64>, count: usize) -> (Vec<f64>, DMatrix<f64>) {
    let n = g.nrows();
    let eig = SymmetricEigen::new(g.clone());
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let values = order.iter().map(|&i| eig.eigenvalues[i]).collect();
    let u = DMatrix::from_fn(n, count.min(n), |i, k| eig.eigenvectors[(i, order[k])]);
    (values, u)
}

/// `Σ_o w_o cells[o]`, accumulated in f64, in parallel over chunks of D.
fn combine(cells: &[&[f32]], weights: &[f64], dim: usize) -> Vec<f32> {
    let mut out = vec![0.0_f32; dim];
    out.par_chunks_mut(CHUNK).enumerate().for_each(|(i, o)| {
        let start = i * CHUNK;
        let mut acc = vec![0.0_f64; o.len()];
        for (cell, &w) in cells.iter().zip(weights) {
            for (a, &x) in acc.iter_mut().zip(&cell[start..start + o.len()]) {
                *a += w * f64::from(x);
            }
        }
        for (o, a) in o.iter_mut().zip(acc) {
            *o = a as f32;
        }
    });
    out
}

fn dot64(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn axpy(y: &mut [f64], a: f64, x: &[f64]) {
    for (y, &x) in y.iter_mut().zip(x) {
        *y += a * x;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::decompose::hosvd;

    fn options(method: Fill, ranks: Option<[usize; 2]>) -> FillOptions<'static> {
        FillOptions {
            method,
            ranks,
            metric: None,
        }
    }

    /// Uniform numbers in [-0.5, 0.5) from `seed` (a linear congruential generator).
    fn uniform(mut state: u64) -> impl FnMut() -> f32 {
        move || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            ((state >> 33) as f32 / (1u64 << 31) as f32) - 0.5
        }
    }

    /// Cells `a_p * C_e + n_pe` with `C_e` random, amplitudes `a_p`, noise of size `noise`.
    fn amplitudes(persons: usize, expressions: usize, d: usize, noise: f32) -> Vec<Vec<f32>> {
        let mut next = uniform(7);
        let base: Vec<Vec<f32>> = (0..expressions)
            .map(|_| (0..d).map(|_| next()).collect())
            .collect();
        (0..persons * expressions)
            .map(|c| {
                let a = 0.5 + 0.4 * (c / expressions) as f32;
                base[c % expressions]
                    .iter()
                    .map(|&x| a * x + noise * next())
                    .collect()
            })
            .collect()
    }

    fn relative_error(a: &[f32], b: &[f32]) -> f64 {
        let num: f64 = a.iter().zip(b).map(|(x, y)| f64::from(x - y).powi(2)).sum();
        let den: f64 = b.iter().map(|y| f64::from(*y).powi(2)).sum();
        (num / den).sqrt()
    }

    fn with_holes<'a>(cells: &'a [Vec<f32>], holes: &[usize]) -> Vec<Option<&'a [f32]>> {
        cells
            .iter()
            .enumerate()
            .map(|(c, x)| (!holes.contains(&c)).then_some(x.as_slice()))
            .collect()
    }

    #[test]
    fn a_complete_grid_is_plain_hosvd_bit_for_bit() {
        let cells = amplitudes(3, 3, 500, 0.01);
        let refs: Vec<&[f32]> = cells.iter().map(Vec::as_slice).collect();
        let plain = hosvd(&refs, 3, 3, [Rank::Full; 3]).unwrap();
        let (t, report) = hosvd_with_holes(
            &with_holes(&cells, &[]),
            3,
            3,
            [Rank::Full; 3],
            &options(Fill::LowRank, None),
        )
        .unwrap();
        assert_eq!(t, plain);
        assert_eq!(report, FillReport::complete(Fill::LowRank, 3, 3));
        assert_eq!(
            report.iterations, 0,
            "a complete grid went through the fill"
        );
    }

    #[test]
    fn low_rank_fill_recovers_a_scaled_person_where_means_cannot() {
        // Exactly rank 1 in persons (amplitudes times a shape per expression): the low-rank fill
        // recovers a hidden cell, the expression mean gives the mean amplitude, the additive fill
        // an offset instead of a scale.
        let (p, x) = (4, 3);
        let cells = amplitudes(p, x, 400, 0.0);
        let hole = 3 * x + 1; // the largest amplitude
        let holes = with_holes(&cells, &[hole]);
        let error = |method| {
            let (t, r) =
                hosvd_with_holes(&holes, p, x, [Rank::Full; 3], &options(method, None)).unwrap();
            assert_eq!(r.filled, [hole]);
            (relative_error(&t.cell(3, 1), &cells[hole]), r)
        };
        let (low, report) = error(Fill::LowRank);
        let (mean, _) = error(Fill::ExpressionMean);
        let (additive, _) = error(Fill::Additive);
        assert!(low < 1e-4, "low-rank fill off by {low} ({report:?})");
        assert!(report.converged, "{report:?}");
        assert!(
            matches!(
                report.ranks.as_slice(),
                [(_, [1, _], RankChoice::HeldOut { .. })]
            ),
            "{report:?}"
        );
        assert!(mean > 0.2, "expression mean {mean}");
        assert!(
            additive > 10.0 * low,
            "additive {additive} vs low-rank {low}"
        );
    }

    #[test]
    fn a_person_who_deviates_alone_does_not_drift_into_their_missing_cell() {
        // Person 0 deviates from the others along a pattern of their own in types 0-2; type 3
        // has only small, unrelated deviations, and person 0's type 3 is missing (as with one
        // odd person's surprise among smiles). At style rank 1 the person mode's leading
        // component is person 0 against the rest, which leaves their missing cell held up by
        // its own value alone: plain SVD imputation lets it drift (measured: 12x the expression
        // mean's error after 500 iterations, not converged); the soft threshold holds it near
        // what the observed cells support (1.8x).
        let (p, x, d) = (4, 4, 300);
        let mut next = uniform(11);
        let shapes: Vec<Vec<f32>> = (0..2 * x)
            .map(|_| (0..d).map(|_| next()).collect())
            .collect();
        let odd = [1.0_f32, -0.3, -0.3, -0.4];
        let cells: Vec<Vec<f32>> = (0..p * x)
            .map(|c| {
                let (q, e) = (c / x, c % x);
                (0..d)
                    .map(|i| {
                        let own = if e < 3 {
                            odd[q] * shapes[x + e][i]
                        } else {
                            0.0
                        };
                        shapes[e][i] + own + 0.05 * next()
                    })
                    .collect()
            })
            .collect();
        let holes = [3, x, 2 * x + 1];
        let (tucker, report) = hosvd_with_holes(
            &with_holes(&cells, &holes),
            p,
            x,
            [Rank::Full; 3],
            &options(Fill::LowRank, Some([1, x])),
        )
        .unwrap();
        let (mean, _) = hosvd_with_holes(
            &with_holes(&cells, &holes),
            p,
            x,
            [Rank::Full; 3],
            &options(Fill::ExpressionMean, None),
        )
        .unwrap();
        let low = relative_error(&tucker.cell(0, 3), &cells[3]);
        let mean = relative_error(&mean.cell(0, 3), &cells[3]);
        assert!(low < 2.0 * mean, "low-rank {low} against the mean's {mean}");
        assert!(report.converged, "{report:?}");
    }

    #[test]
    fn each_type_gets_the_ranks_its_own_cells_choose() {
        // Types 0-2: persons scale one shape per type (rank 1 in persons, as above). Type 3: each
        // person's take is the type's shape plus deviations of their own that carry over from
        // nothing (noise-like), so its mean predicts it about as well as anything. One hole in
        // type 1, one in type 3.
        let (p, x, d) = (6, 4, 300);
        let mut cells = amplitudes(p, x, d, 0.0);
        let mut state = 99_u64;
        for q in 0..p {
            for v in &mut cells[q * x + 3] {
                state = state
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1);
                *v = 0.5 * *v / (0.5 + 0.4 * q as f32)
                    + 0.3 * ((state >> 33) as f32 / (1u64 << 31) as f32 - 0.5);
            }
        }
        let holes = [2 * x + 1, 4 * x + 3];
        let (tucker, report) = hosvd_with_holes(
            &with_holes(&cells, &holes),
            p,
            x,
            [Rank::Full; 3],
            &options(Fill::LowRank, None),
        )
        .unwrap();
        let scaled = report.ranks_of(1).unwrap();
        let odd = report.ranks_of(3).unwrap();
        assert_eq!(scaled[0], 1, "{report:?}");
        assert_ne!(odd, scaled, "type 3 is not filled like type 1: {report:?}");
        // Not exact: the soft threshold lowers the kept person component by the size of what
        // the rank discards, here type 3's deviations (measured: 2.5 %; below 1e-3 without it).
        let e21 = relative_error(&tucker.cell(2, 1), &cells[2 * x + 1]);
        assert!(e21 < 0.05, "{e21} {report:?}");
        // Type 3 at type 1's ranks would be worse than its mean.
        let (forced, _) = hosvd_with_holes(
            &with_holes(&cells, &holes),
            p,
            x,
            [Rank::Full; 3],
            &options(Fill::LowRank, Some(scaled)),
        )
        .unwrap();
        assert!(
            relative_error(&tucker.cell(4, 3), &cells[4 * x + 3])
                < relative_error(&forced.cell(4, 3), &cells[4 * x + 3]),
            "{report:?}"
        );
    }

    #[test]
    fn observed_cells_are_kept_and_fills_are_combinations_of_them() {
        let (p, x) = (4, 3);
        let cells = amplitudes(p, x, 300, 0.05);
        let holes = with_holes(&cells, &[2, 7]);
        for method in [Fill::LowRank, Fill::Additive, Fill::ExpressionMean] {
            let (t, r) = hosvd_with_holes(
                &holes,
                p,
                x,
                [Rank::Full; 3],
                &options(method, Some([2, 2])),
            )
            .unwrap();
            assert_eq!(r.filled, [2, 7]);
            for (c, cell) in cells
                .iter()
                .enumerate()
                .filter(|(c, _)| ![2, 7].contains(c))
            {
                let e = relative_error(&t.cell(c / x, c % x), cell);
                assert!(e < 1e-5, "{method}: observed cell {c} changed by {e}");
            }
        }
        // The expression mean, computed directly.
        let (t, _) = hosvd_with_holes(
            &holes,
            p,
            x,
            [Rank::Full; 3],
            &options(Fill::ExpressionMean, None),
        )
        .unwrap();
        let want: Vec<f32> = (0..300)
            .map(|i| (cells[5][i] + cells[8][i] + cells[11][i]) / 3.0)
            .collect();
        assert!(relative_error(&t.cell(0, 2), &want) < 1e-5);
    }

    #[test]
    fn the_metric_gram_is_the_trace_inner_product() {
        // Cells of K = 3 rows of 5: <a, b> = tr(a^T G b) = sum_kl G_kl <a_k, b_l>.
        let cells = amplitudes(2, 2, 15, 0.3);
        let refs: Vec<&[f32]> = cells.iter().map(Vec::as_slice).collect();
        let full = DMatrix::from_row_slice(3, 3, &[2.0, 0.5, 0.1, 0.5, 1.0, -0.2, 0.1, -0.2, 0.7]);
        // One with a null direction (eigenvalues 2, 0.5 and 0), which the Gram leaves out.
        let null = DMatrix::from_row_slice(3, 3, &[1.0, 1.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.5]);
        for (g, products) in [
            (&full, Products::F64),
            (&full, Products::F32),
            (&null, Products::F64),
        ] {
            let m = metric_gram(&refs, g, products).unwrap();
            for a in 0..4 {
                for b in 0..4 {
                    let mut want = 0.0;
                    for k in 0..3 {
                        for l in 0..3 {
                            let row = |c: usize, r: usize| &cells[c][r * 5..(r + 1) * 5];
                            want += g[(k, l)] * dot(row(a, k), row(b, l));
                        }
                    }
                    assert!(
                        (m[(a, b)] - want).abs() < 1e-5 * want.abs().max(1.0),
                        "{products:?} {a},{b}: {} vs {want}",
                        m[(a, b)]
                    );
                }
            }
        }
    }

    #[test]
    fn the_metric_gram_in_f32_products_is_the_f64_one_to_the_cells_precision() {
        // 600 cells (two blocks of 512, the second partial) of K = 3 terms of 150 columns
        // (three panels, the last partial): every block and panel edge.
        let (n, k, w) = (600, 3, 150);
        let cells: Vec<Vec<f32>> = (0..n)
            .map(|a| {
                (0..k * w)
                    .map(|i| (((a * 7919 + i * 104_729) % 1000) as f32 / 500.0) - 1.0)
                    .collect()
            })
            .collect();
        let refs: Vec<&[f32]> = cells.iter().map(Vec::as_slice).collect();
        let g = DMatrix::from_row_slice(3, 3, &[2.0, 0.5, 0.1, 0.5, 1.0, -0.2, 0.1, -0.2, 0.7]);
        let wide = metric_gram(&refs, &g, Products::F64).unwrap();
        let narrow = metric_gram(&refs, &g, Products::F32).unwrap();
        for a in 0..n {
            for b in 0..n {
                let scale = (wide[(a, a)] * wide[(b, b)]).sqrt();
                let off = (narrow[(a, b)] - wide[(a, b)]).abs();
                assert!(off < 1e-6 * scale, "{a},{b}: {off} of {scale}");
                assert_eq!(narrow[(a, b)].to_bits(), narrow[(b, a)].to_bits());
            }
        }
    }

    #[test]
    fn groups_find_unlinked_persons_and_expressions() {
        // Persons 0, 1 performed expression 0; person 2 only expression 1; nobody expression 2.
        let observed = [
            true, false, false, //
            true, false, false, //
            false, true, false,
        ];
        let g = groups(&observed, 3, 3);
        assert_eq!(
            g,
            vec![(vec![0, 1], vec![0]), (vec![2], vec![1]), (vec![], vec![2])]
        );
        assert!(!fillable(&observed, 3, 3));
        let linked = [true, true, false, false, true, true];
        assert!(fillable(&linked, 2, 3));
        let cells = amplitudes(3, 3, 50, 0.1);
        let holes: Vec<usize> = (0..9).filter(|&c| !observed[c]).collect();
        assert!(
            hosvd_with_holes(
                &with_holes(&cells, &holes),
                3,
                3,
                [Rank::Full; 3],
                &options(Fill::LowRank, None)
            )
            .is_err()
        );
    }

    #[test]
    fn given_fill_ranks_must_fit_the_grid() {
        let cells = amplitudes(3, 2, 50, 0.1);
        let err = hosvd_with_holes(
            &with_holes(&cells, &[0]),
            3,
            2,
            [Rank::Full; 3],
            &options(Fill::LowRank, Some([1, 3])),
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("exceed"), "{err}");
    }
}
