//! A person's style from their takes of known types: the convex weights of Eq. 15-17, or a
//! regularized least-squares estimate in the whole span of the training styles.
//!
//! Both minimize the squared motion residual of the takes `x_i` (types `j_i`) against the
//! model's cells `C_{pj}`, with `s = Σ_p α_p s_p` (the style rows of the decomposition):
//! `r(α) = Σ_i |x_i - Σ_p α_p C_{p j_i}|² = c - 2 bᵀα + αᵀHα`.
//!
//! - [`StyleEstimate::Convex`] (the paper): `α` on the probability simplex. A new person whose
//!   motion lies outside the convex hull of the training persons' (a larger amplitude, another
//!   asymmetry) is projected onto the hull's nearest face, which then predicts their other types.
//! - [`StyleEstimate::Span`]: `α` free, with a ridge toward the training persons' mean
//!   (`α₀ = 1/P`, the mean style):
//!   `min_α r(α) + λ h̄ |α - α₀|²`, `h̄ = tr(H) / P`, so
//!   `(H + λ h̄ I) α = b + λ h̄ α₀`. With orthonormal style columns (full style rank)
//!   `|α - α₀|` is the distance of `s` from the mean style, so this is the MAP estimate under an
//!   isotropic Gaussian prior on the style vector; directions the takes hardly constrain (small
//!   eigenvalues of `H`) stay near the mean, the well-measured ones (amplitude, asymmetry) follow
//!   the data, beyond the hull where it leads.
//! - [`StyleEstimate::Offset`]: span, plus `γ` times the takes' mean residual
//!   `x_i - Σ_p α_p C_{p j_i}` carried over to the unseen types at equal phase: a habit no
//!   training person has (an extra channel that moves with every type) transfers with it.
//! - [`StyleEstimate::Habit`] (the default): convex weights, plus the takes' residual reduced
//!   to one spatial pattern along each type's time course, pulses (blinks, glitches) left out
//!   ([`super::habit`]): what offset carries, without what belongs to one take.
//!
//! `λ` and `γ` are chosen by leave-one-person-out on the model's own cells
//! ([`CellSpace::transfer_by_persons`]): each training person in turn plays the new person, with
//! their cells of the seen types as takes and the other persons' cells as the model; the pair
//! that beats the others' mean cell in the most (person, unseen type) pairs wins, ties going to
//! the smaller mean error ratio. This is the transfer task itself, measured where the answer is
//! known, and it works from one take (a leave-one-type-out on the new person's takes would need
//! two). It costs only Gram entries.

use nalgebra::DMatrix;

use crate::decompose::Tucker;

use super::habit::Habit;
use super::sides::Asymmetry;
use super::simplex::simplex_least_squares;
use super::{CellSpace, Projection, predict_cell};

/// Ridge strengths `λ` (relative to `h̄`) that [`CellSpace::transfer_by_persons`] tries.
pub const RIDGE_GRID: [f64; 16] = [
    0.0, 1e-4, 3e-4, 1e-3, 3e-3, 1e-2, 3e-2, 0.1, 0.3, 1.0, 3.0, 10.0, 30.0, 100.0, 1e3, 1e5,
];

/// How much smaller than the mean baseline's a squared error must be to count as a win in
/// [`CellSpace::transfer_by_persons`] (so that the mean itself, at a huge ridge, never wins).
pub(crate) const WIN_MARGIN: f64 = 1e-6;

/// Residual shares `γ` that [`CellSpace::transfer_by_persons`] (offset) and
/// `CellSpace::habit_share_by_persons` (habit) try.
pub const OFFSET_GRID: [f64; 9] = [0.0, 0.125, 0.25, 0.375, 0.5, 0.625, 0.75, 0.875, 1.0];

/// How a new person's style vector is estimated from their takes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum StyleEstimate {
    /// Convex weights of the training persons (Eq. 15-17): inside their hull.
    Convex,
    /// Least squares in the span of the training styles, ridge toward the mean style, its
    /// strength chosen by leave-one-person-out on the training cells.
    Span,
    /// [`StyleEstimate::Span`] plus the part of the takes the span cannot explain, carried
    /// over to the unseen types at equal phase (scaled by `γ`, chosen with the ridge).
    Offset,
    /// Convex weights (the paper's), plus the takes' residual reduced to the pattern that moves
    /// with the expression, carried to each unseen type along its own time course (the
    /// `estimate::habit` module). The default: the best on capture-like data with blinks and
    /// noise, level with offset on clean takes (`docs/style-transfer.md`).
    #[default]
    Habit,
}

impl StyleEstimate {
    /// Every variant with its command-line name.
    pub const ALL: [(Self, &'static str); 4] = [
        (Self::Convex, "convex"),
        (Self::Span, "span"),
        (Self::Offset, "offset"),
        (Self::Habit, "habit"),
    ];

    /// The command-line name (`convex`, `span`, `offset`, `habit`; [`StyleEstimate::ALL`]), which
    /// `str::parse` reads back.
    #[must_use]
    pub fn name(self) -> &'static str {
        Self::ALL
            .iter()
            .find(|(s, _)| *s == self)
            .map_or("offset", |(_, n)| n)
    }
}

impl std::str::FromStr for StyleEstimate {
    type Err = crate::Error;

    /// A [`StyleEstimate::name`]; anything else is [`crate::Error::UnknownName`].
    fn from_str(s: &str) -> crate::Result<Self> {
        Self::ALL
            .iter()
            .find(|(_, n)| *n == s)
            .map(|(v, _)| *v)
            .ok_or_else(|| crate::Error::UnknownName {
                what: "style estimate",
                found: s.to_owned(),
                allowed: Self::ALL.map(|(_, n)| n).to_vec(),
            })
    }
}

/// A style estimated from takes.
#[derive(Clone, Debug, PartialEq)]
pub struct StyleFit {
    /// The weights that synthesize: `s = Σ_p α_p s_p` (free for [`StyleEstimate::Span`]).
    pub weights: Vec<f64>,
    /// The convex weights of the same takes, for reporting ("most like bo and cy").
    pub convex: Vec<f64>,
    /// The ridge strength used (relative to `h̄`; 0 for convex).
    pub ridge: f64,
    /// `γ`: how much of the takes' mean residual the unseen types carry (0 unless
    /// [`StyleEstimate::Offset`] or [`StyleEstimate::Habit`]).
    pub offset: f64,
    /// The habit carried ([`StyleEstimate::Habit`]); for the others the residual itself is.
    pub habit: Option<Habit>,
    /// The left-right asymmetry carried ([`StyleEstimate::Habit`] on facial motion).
    pub asymmetry: Option<Asymmetry>,
    /// What the takes' neutral face got wrong, the same at every phase of their motion (D,
    /// [`StyleEstimate::Habit`] on facial motion): the neutral face plus it is the person's,
    /// and the takes less it are the motion.
    pub neutral_offset: Option<Vec<f32>>,
    /// Summed squared residual of the takes at `weights`.
    pub residual2: f64,
}

impl StyleFit {
    /// The coefficients of type `k` for the person whose takes `own[i]` (types `types[i]`) gave
    /// this fit, in decomposition `t`: `Σ_p α_p C_{pk} + γ r̄` with `r̄` the mean residual of
    /// the takes, `own_i - Σ_p α_p C_{p j_i}`.
    #[must_use]
    pub(crate) fn predict(
        &self,
        t: &Tucker,
        own: &[&[f32]],
        types: &[usize],
        k: usize,
    ) -> Vec<f32> {
        let mut out = predict_cell(t, &self.weights, k);
        if let Some(asymmetry) = &self.asymmetry {
            asymmetry.apply(&mut out);
        }
        if let Some(habit) = &self.habit {
            habit.add_to(k, &mut out);
        } else if self.offset != 0.0 && !own.is_empty() {
            let share = (self.offset / own.len() as f64) as f32;
            for (x, &j) in own.iter().zip(types) {
                let fitted = predict_cell(t, &self.weights, j);
                for ((o, &a), &f) in out.iter_mut().zip(x.iter()).zip(&fitted) {
                    *o += share * (a - f);
                }
            }
        }
        out
    }
}

impl CellSpace {
    /// `H` and `b` of `r(α)` for observations `(projection, expression weights)`.
    fn normal_equations(&self, observations: &[(&Projection, &[f64])]) -> (DMatrix<f64>, Vec<f64>) {
        let p = self.persons;
        let mut h = DMatrix::<f64>::zeros(p, p);
        let mut b = vec![0.0; p];
        for (proj, beta) in observations {
            for a in 0..p {
                for (j, &bj) in beta.iter().enumerate() {
                    b[a] += bj * proj.cross[self.cell(a, j)];
                    for q in 0..p {
                        for (k, &bk) in beta.iter().enumerate() {
                            h[(a, q)] += bj * bk * self.gram[(self.cell(a, j), self.cell(q, k))];
                        }
                    }
                }
            }
        }
        (h, b)
    }

    /// Best convex style weights for observations `(projection, expression weights)` together:
    /// `min_α Σ_i |x_i - Σ_{p,j} α_p β_{ij} C_{pj}|²`. Returns the weights and
    /// the summed squared residual.
    #[must_use]
    pub fn fit_style(&self, observations: &[(&Projection, &[f64])]) -> (Vec<f64>, f64) {
        let (h, b) = self.normal_equations(observations);
        let alpha = simplex_least_squares(&h, &b);
        let r = self.residual2_all(observations, &alpha);
        (alpha, r)
    }

    fn residual2_all(&self, observations: &[(&Projection, &[f64])], alpha: &[f64]) -> f64 {
        observations
            .iter()
            .map(|(proj, beta)| self.residual2(proj, alpha, beta))
            .sum()
    }

    /// The style of takes of known types `types[i]` (projections `projections[i]`).
    #[must_use]
    pub fn estimate_style(
        &self,
        projections: &[&Projection],
        types: &[usize],
        method: StyleEstimate,
    ) -> StyleFit {
        let betas: Vec<Vec<f64>> = types
            .iter()
            .map(|&j| super::one_hot(self.expressions, j))
            .collect();
        let observations: Vec<(&Projection, &[f64])> = projections
            .iter()
            .zip(&betas)
            .map(|(p, b)| (*p, b.as_slice()))
            .collect();
        let (h, b) = self.normal_equations(&observations);
        let convex = simplex_least_squares(&h, &b);
        let (weights, ridge, offset) = match method {
            StyleEstimate::Convex | StyleEstimate::Habit => (convex.clone(), 0.0, 0.0),
            StyleEstimate::Span | StyleEstimate::Offset => {
                let (ridge, offset) =
                    self.transfer_by_persons(types, method == StyleEstimate::Offset);
                (ridge_solve(&h, &b, ridge), ridge, offset)
            }
        };
        StyleFit {
            residual2: self.residual2_all(&observations, &weights),
            weights,
            convex,
            ridge,
            offset,
            habit: None,
            asymmetry: None,
            neutral_offset: None,
        }
    }

    /// The ridge strength `λ` (from [`RIDGE_GRID`]) and, `with_offset`, the residual share `γ`
    /// (from [`OFFSET_GRID`]) that transfer best on the training persons themselves: each
    /// training person in turn is predicted from the others (their cells of `types` as the
    /// takes, their other types to predict), and the pair chosen beats the others' mean cell
    /// in the most (person, type) pairs; among those, it has the smallest mean ratio of its
    /// error to the mean's. Counting wins first keeps the estimate from trading a few large
    /// losses for a better average; the mean cell itself, which never wins, is the fallback.
    /// With every type seen there is nothing to predict: the smallest `λ`, no offset.
    #[must_use]
    pub fn transfer_by_persons(&self, types: &[usize], with_offset: bool) -> (f64, f64) {
        let (n, x) = (self.persons, self.expressions);
        let unseen: Vec<usize> = (0..x).filter(|j| !types.contains(j)).collect();
        if unseen.is_empty() || n < 2 || types.is_empty() {
            return (RIDGE_GRID[0], 0.0);
        }
        let offsets: &[f64] = if with_offset { &OFFSET_GRID } else { &[0.0] };
        // Per (λ, γ): the pairs where the prediction beats the mean, and the summed ratio.
        let mut wins = vec![vec![0_usize; offsets.len()]; RIDGE_GRID.len()];
        let mut total = vec![vec![0.0_f64; offsets.len()]; RIDGE_GRID.len()];
        for held in self.stand_ins(types) {
            let (others, h, b) = self.held_out(held, types);
            let m = others.len();
            let minus = |k: usize, weights: &[f64]| self.minus(held, &others, k, weights);
            let mean = vec![1.0 / m as f64; m];
            let scored = self.scored(held, &unseen);
            let baseline: Vec<f64> = scored
                .iter()
                .map(|&k| {
                    let e = minus(k, &mean);
                    self.inner(&e, &e).max(f64::MIN_POSITIVE)
                })
                .collect();
            for (i, &lambda) in RIDGE_GRID.iter().enumerate() {
                let alpha = ridge_solve(&h, &b, lambda);
                let r = self.mean_residual(held, &others, types, &alpha);
                let rr = self.inner(&r, &r);
                for (&k, &em) in scored.iter().zip(&baseline) {
                    let e = minus(k, &alpha);
                    let (ee, er) = (self.inner(&e, &e), self.inner(&e, &r));
                    for (c, &gamma) in offsets.iter().enumerate() {
                        let ratio = (ee - 2.0 * gamma * er + gamma * gamma * rr).max(0.0) / em;
                        wins[i][c] += usize::from(ratio < 1.0 - WIN_MARGIN);
                        total[i][c] += ratio.sqrt();
                    }
                }
            }
        }
        let mut best = (0, 0);
        for i in 0..RIDGE_GRID.len() {
            for c in 0..offsets.len() {
                let (bi, bc) = best;
                if wins[i][c] > wins[bi][bc]
                    || (wins[i][c] == wins[bi][bc] && total[i][c] < total[bi][bc])
                {
                    best = (i, c);
                }
            }
        }
        (RIDGE_GRID[best.0], offsets[best.1])
    }
}

/// Leave-one-person-out pairs tallied per share of [`OFFSET_GRID`]: in how many the prediction
/// beats the others' mean cell, and the summed error ratio.
struct ShareTally {
    wins: [usize; OFFSET_GRID.len()],
    total: [f64; OFFSET_GRID.len()],
}

impl ShareTally {
    fn new() -> Self {
        Self {
            wins: [0; OFFSET_GRID.len()],
            total: [0.0; OFFSET_GRID.len()],
        }
    }

    /// One pair: `error2(share)` is its squared error at each share, `baseline2` the mean
    /// cell's.
    fn add(&mut self, baseline2: f64, error2: impl Fn(f64) -> f64) {
        let baseline2 = baseline2.max(f64::MIN_POSITIVE);
        for (i, &share) in OFFSET_GRID.iter().enumerate() {
            let ratio = error2(share).max(0.0) / baseline2;
            self.wins[i] += usize::from(ratio < 1.0 - WIN_MARGIN);
            self.total[i] += ratio.sqrt();
        }
    }

    /// The share with the most wins; among those, the smallest summed ratio.
    fn best(&self) -> f64 {
        let mut best = 0;
        for i in 1..OFFSET_GRID.len() {
            if self.wins[i] > self.wins[best]
                || (self.wins[i] == self.wins[best] && self.total[i] < self.total[best])
            {
                best = i;
            }
        }
        OFFSET_GRID[best]
    }
}

/// One fold of a leave-one-person-out: `held` plays the new person, fitted by the convex
/// weights `alpha` over the `others` from their cells of the seen types.
pub(crate) struct Fold {
    pub held: usize,
    pub others: Vec<usize>,
    pub alpha: Vec<f64>,
}

impl Fold {
    /// The others' cells of type `k` in the fold's mix.
    pub fn mix(&self, space: &CellSpace, k: usize) -> Vec<(usize, f64)> {
        self.others
            .iter()
            .zip(&self.alpha)
            .map(|(&p, &a)| (space.cell(p, k), a))
            .collect()
    }
}

impl CellSpace {
    /// The share (from [`OFFSET_GRID`]) of what a prediction carries beyond the convex mix that
    /// transfers best on the training persons themselves. Each stand-in ([`CellSpace::stand_ins`])
    /// in turn is a [`Fold`]; `prepare` estimates what the fold's person carries, and for each
    /// unseen type `k` they performed, `quadratic(fold, prepared, k, e)` gives `(eq, qq)` with
    /// `e` the convex prediction's error, so that the error at share `s` is
    /// `|e|² - 2 s eq + s² qq`. Chosen by [`ShareTally`]; 0 with nothing to predict.
    pub(crate) fn share_by_persons<P>(
        &self,
        types: &[usize],
        prepare: impl Fn(&Fold) -> P,
        quadratic: impl Fn(&Fold, &P, usize, &[(usize, f64)]) -> (f64, f64),
    ) -> f64 {
        let unseen: Vec<usize> = (0..self.expressions)
            .filter(|j| !types.contains(j))
            .collect();
        if unseen.is_empty() || self.persons < 2 || types.is_empty() {
            return 0.0;
        }
        let mut tally = ShareTally::new();
        for held in self.stand_ins(types) {
            let (others, h, b) = self.held_out(held, types);
            let alpha = simplex_least_squares(&h, &b);
            let mean = vec![1.0 / others.len() as f64; others.len()];
            let fold = Fold {
                held,
                others,
                alpha,
            };
            let prepared = prepare(&fold);
            for k in self.scored(held, &unseen) {
                let baseline = self.minus(held, &fold.others, k, &mean);
                let e = self.minus(held, &fold.others, k, &fold.alpha);
                let ee = self.inner(&e, &e);
                let (eq, qq) = quadratic(&fold, &prepared, k, &e);
                tally.add(self.inner(&baseline, &baseline), |share| {
                    ee - 2.0 * share * eq + share * share * qq
                });
            }
        }
        tally.best()
    }
}

/// `Σ u_a v_b m_ab` for vectors in a cell space given as (cell, coefficient) pairs.
pub(crate) fn bilinear(m: &DMatrix<f64>, u: &[(usize, f64)], v: &[(usize, f64)]) -> f64 {
    u.iter()
        .map(|&(a, wa)| wa * v.iter().map(|&(b, wb)| wb * m[(a, b)]).sum::<f64>())
        .sum()
}

impl CellSpace {
    /// The training persons who can play the new person in a leave-one-person-out from their
    /// cells of `types`: those whose cells of `types` were observed (a filled cell is the
    /// model's own prediction, not a take).
    pub(crate) fn stand_ins(&self, types: &[usize]) -> Vec<usize> {
        (0..self.persons)
            .filter(|&p| types.iter().all(|&j| self.observed[self.cell(p, j)]))
            .collect()
    }

    /// The types of `unseen` whose cell of `held` was observed: the ones a prediction can be
    /// scored on.
    pub(crate) fn scored(&self, held: usize, unseen: &[usize]) -> Vec<usize> {
        unseen
            .iter()
            .copied()
            .filter(|&k| self.observed[self.cell(held, k)])
            .collect()
    }

    /// `⟨u, v⟩` of vectors in the cell space given as (cell, coefficient) pairs.
    pub(crate) fn inner(&self, u: &[(usize, f64)], v: &[(usize, f64)]) -> f64 {
        bilinear(&self.gram, u, v)
    }

    /// Person `held` left out: the others, and `H`, `b` of `held`'s cells of `types` as takes
    /// against the others' cells.
    pub(crate) fn held_out(
        &self,
        held: usize,
        types: &[usize],
    ) -> (Vec<usize>, DMatrix<f64>, Vec<f64>) {
        let others: Vec<usize> = (0..self.persons).filter(|&p| p != held).collect();
        let m = others.len();
        let g = |a: usize, b: usize| self.gram[(a, b)];
        let mut h = DMatrix::<f64>::zeros(m, m);
        let mut b = vec![0.0; m];
        for &j in types {
            let own = self.cell(held, j);
            for (a, &p) in others.iter().enumerate() {
                b[a] += g(own, self.cell(p, j));
                for (c, &q) in others.iter().enumerate() {
                    h[(a, c)] += g(self.cell(p, j), self.cell(q, j));
                }
            }
        }
        (others, h, b)
    }

    /// The mean over `types` of `held`'s residuals against the combination `weights` of the
    /// `others`.
    pub(crate) fn mean_residual(
        &self,
        held: usize,
        others: &[usize],
        types: &[usize],
        weights: &[f64],
    ) -> Vec<(usize, f64)> {
        let share = 1.0 / types.len() as f64;
        types
            .iter()
            .flat_map(|&j| {
                self.minus(held, others, j, weights)
                    .into_iter()
                    .map(move |(c, w)| (c, w * share))
            })
            .collect()
    }

    /// `held`'s cell of type `k` minus the combination `weights` of the `others`' cells of `k`.
    pub(crate) fn minus(
        &self,
        held: usize,
        others: &[usize],
        k: usize,
        weights: &[f64],
    ) -> Vec<(usize, f64)> {
        std::iter::once((self.cell(held, k), 1.0))
            .chain(
                others
                    .iter()
                    .zip(weights)
                    .map(|(&p, &a)| (self.cell(p, k), -a)),
            )
            .collect()
    }
}

/// `(H + λ h̄ I) α = b + λ h̄ α₀` with `h̄ = tr(H)/P` and `α₀` the uniform weights; a
/// pseudo-inverse where `H + λ h̄ I` is singular (`λ = 0` and fewer constraints than persons).
fn ridge_solve(h: &DMatrix<f64>, b: &[f64], lambda: f64) -> Vec<f64> {
    let p = b.len();
    let mu = lambda * h.trace() / p as f64;
    let prior = 1.0 / p as f64;
    let lhs = h + DMatrix::identity(p, p) * mu;
    let rhs = nalgebra::DVector::from_iterator(p, b.iter().map(|&v| v + mu * prior));
    if let Some(chol) = lhs.clone().cholesky() {
        return chol.solve(&rhs).iter().copied().collect();
    }
    // Minimum-norm deviation from the prior: α₀ + (H + μI)⁺ (rhs - (H + μI) α₀).
    let alpha0 = nalgebra::DVector::from_element(p, prior);
    let r = &rhs - &lhs * &alpha0;
    let eps = 1e-12 * lhs.norm().max(f64::MIN_POSITIVE);
    match lhs.pseudo_inverse(eps) {
        Ok(inv) => (alpha0 + inv * r).iter().copied().collect(),
        Err(_) => vec![prior; p],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Cells `C_{pj}` as explicit vectors, seen through the Euclidean inner product, and an
    /// observation's projection onto them.
    struct Grid {
        cells: Vec<Vec<f64>>,
        space: CellSpace,
    }

    impl Grid {
        fn new(
            persons: usize,
            expressions: usize,
            cell: impl Fn(usize, usize) -> Vec<f64>,
        ) -> Self {
            let cells: Vec<Vec<f64>> = (0..persons * expressions)
                .map(|c| cell(c / expressions, c % expressions))
                .collect();
            let n = cells.len();
            let gram = DMatrix::from_fn(n, n, |a, b| dot(&cells[a], &cells[b]));
            Self {
                cells,
                space: CellSpace::new(persons, expressions, gram),
            }
        }

        fn project(&self, x: &[f64]) -> Projection {
            Projection {
                cross: self.cells.iter().map(|c| dot(c, x)).collect(),
                norm2: dot(x, x),
            }
        }

        /// `Σ_p α_p C_{pk} + γ (x - Σ_p α_p C_{pj})`, as [`StyleFit::predict`] forms it.
        fn predict(&self, fit: &StyleFit, x: &[f64], j: usize, k: usize) -> Vec<f64> {
            let e = self.space.expressions;
            (0..x.len())
                .map(|i| {
                    let span = |t: usize| -> f64 {
                        fit.weights
                            .iter()
                            .enumerate()
                            .map(|(p, a)| a * self.cells[p * e + t][i])
                            .sum()
                    };
                    span(k) + fit.offset * (x[i] - span(j))
                })
                .collect()
        }
    }

    fn dot(a: &[f64], b: &[f64]) -> f64 {
        a.iter().zip(b).map(|(x, y)| x * y).sum()
    }

    fn distance(a: &[f64], b: &[f64]) -> f64 {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).powi(2))
            .sum::<f64>()
            .sqrt()
    }

    /// A fixed pseudo-random pattern per seed.
    fn pattern(seed: u64, d: usize) -> Vec<f64> {
        let mut state = seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1;
        (0..d)
            .map(|_| {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                (state >> 11) as f64 / (1_u64 << 53) as f64 - 0.5
            })
            .collect()
    }

    #[test]
    fn a_larger_amplitude_than_any_training_person_is_reached_in_the_span_not_by_convex_weights() {
        // Persons differ only in amplitude (0.8 .. 1.2) plus a little noise per cell; the new
        // person moves at 1.5. Convex weights stop at the hull's edge (1.2); the span does not.
        let (p, x, d) = (6, 4, 40);
        let base: Vec<Vec<f64>> = (0..x).map(|j| pattern(j as u64 + 1, d)).collect();
        let amplitude = |q: usize| 0.8 + 0.08 * q as f64;
        let grid = Grid::new(p, x, |q, j| {
            let noise = pattern(100 + (q * x + j) as u64, d);
            base[j]
                .iter()
                .zip(&noise)
                .map(|(b, n)| amplitude(q) * b + 0.01 * n)
                .collect()
        });
        let new: Vec<Vec<f64>> = base
            .iter()
            .map(|b| b.iter().map(|v| 1.5 * v).collect())
            .collect();
        let (j, k) = (0, 2);
        let proj = grid.project(&new[j]);
        let convex = grid
            .space
            .estimate_style(&[&proj], &[j], StyleEstimate::Convex);
        let span = grid
            .space
            .estimate_style(&[&proj], &[j], StyleEstimate::Span);
        let err = |fit: &StyleFit| {
            distance(&grid.predict(fit, &new[j], j, k), &new[k]) / distance(&new[k], &[0.0; 40])
        };
        assert!((convex.weights.iter().sum::<f64>() - 1.0).abs() < 1e-9);
        assert!(
            span.weights.iter().sum::<f64>() > 1.4,
            "span weights {:?}",
            span.weights
        );
        assert!(
            err(&span) < 0.05 && err(&convex) > 0.15,
            "span {} convex {}",
            err(&span),
            err(&convex)
        );
        assert_eq!(
            span.convex, convex.weights,
            "the convex weights are reported either way"
        );
        assert!(span.offset == 0.0 && convex.ridge == 0.0);
    }

    #[test]
    fn a_person_offset_outside_the_span_is_carried_to_the_unseen_types() {
        // Each person adds their own pattern o_p to every type (a habit: an extra channel);
        // the new person's pattern is one no training person has. The span cannot reach it,
        // the carried residual can, and leave-one-person-out finds that it transfers.
        let (p, x, d) = (6, 4, 60);
        let base: Vec<Vec<f64>> = (0..x).map(|j| pattern(j as u64 + 1, d)).collect();
        let offset = |q: usize| pattern(50 + q as u64, d);
        let grid = Grid::new(p, x, |q, j| {
            base[j]
                .iter()
                .zip(offset(q))
                .map(|(b, o)| b + 0.5 * o)
                .collect()
        });
        let own = offset(p);
        let new: Vec<Vec<f64>> = base
            .iter()
            .map(|b| b.iter().zip(&own).map(|(v, o)| v + 0.5 * o).collect())
            .collect();
        let (j, k) = (1, 3);
        let proj = grid.project(&new[j]);
        let span = grid
            .space
            .estimate_style(&[&proj], &[j], StyleEstimate::Span);
        let carried = grid
            .space
            .estimate_style(&[&proj], &[j], StyleEstimate::Offset);
        let err = |fit: &StyleFit| distance(&grid.predict(fit, &new[j], j, k), &new[k]);
        assert!(carried.offset > 0.5, "residual share {}", carried.offset);
        assert!(
            err(&carried) < 0.5 * err(&span),
            "offset {} span {}",
            err(&carried),
            err(&span)
        );
    }

    #[test]
    fn the_ridge_pulls_toward_the_mean_style_and_vanishes_at_zero() {
        let h = DMatrix::from_row_slice(2, 2, &[2.0, 0.0, 0.0, 1.0]);
        let b = [2.0, 3.0];
        let free = ridge_solve(&h, &b, 0.0);
        assert!(
            (free[0] - 1.0).abs() < 1e-12 && (free[1] - 3.0).abs() < 1e-12,
            "{free:?}"
        );
        let strong = ridge_solve(&h, &b, 1e9);
        assert!(strong.iter().all(|a| (a - 0.5).abs() < 1e-6), "{strong:?}");
        // Singular H (fewer constraints than persons) still solves, at the prior where free.
        let singular = DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 1.0, 1.0]);
        let s = ridge_solve(&singular, &[2.0, 2.0], 0.0);
        assert!((s[0] + s[1] - 2.0).abs() < 1e-9, "{s:?}");
    }

    #[test]
    fn a_filled_cell_is_neither_a_take_nor_a_target_of_the_leave_one_person_out() {
        // Every person's cells are the type's base plus a habit of their own, so the offset
        // carried whole (γ = 1) transfers exactly. Person 3's type 1 is then replaced by what
        // a poor fill might give, marked filled or not.
        let habit =
            |p: usize| -> Vec<f64> { (0..6).map(|i| if i == p + 2 { 0.5 } else { 0.0 }).collect() };
        let cell = |p: usize, j: usize, fill: bool| -> Vec<f64> {
            let h = habit(p);
            let sign = if fill && p == 3 && j == 1 { -3.0 } else { 1.0 };
            (0..6)
                .map(|i| f64::from(u8::from(i == j)) + sign * h[i])
                .collect()
        };
        let share = |fill: bool, observed: bool| {
            let mut grid = Grid::new(4, 2, |p, j| cell(p, j, fill));
            grid.space.observed[3 * 2 + 1] = observed;
            grid.space.transfer_by_persons(&[0], true).1
        };
        let mut space = CellSpace::new(4, 2, DMatrix::zeros(8, 8));
        space.observed[3 * 2 + 1] = false;
        assert_eq!(space.scored(3, &[0, 1]), vec![0]);
        assert_eq!(space.stand_ins(&[1]), vec![0, 1, 2]);
        assert!((share(false, true) - 1.0).abs() < 1e-12);
        // Scored as person 3's real type 1, the poor fill drives the share to nothing; marked
        // filled, it moves the share only through the others' mixes, where it is the model.
        let (marked, scored) = (share(true, false), share(true, true));
        assert!(
            scored < 0.5,
            "the fill scored as a take left the share at {scored}"
        );
        assert!(
            marked >= 0.75,
            "the filled cell moved the share to {marked}"
        );
    }
}
