//! The k-takes curve: a held-out person predicted from k of their takes together, k = 1 ..
//! types - 1, against the same baselines as one take ([`super::crossval`]).

use crate::Result;
use crate::dataset::Sequence;
use crate::estimate::{
    Estimator, PersonObservation, Projection, StyleEstimate, error_at_phases, observe, one_hot,
};
use crate::model::Model;

use super::{Errors, LinearModel, Observed};

/// Most sets of takes per point of the k-takes curve (all of them when there are fewer).
const MAX_SETS: usize = 20;

/// One point of the k-takes curve: the person's unseen types predicted from each of `sets` sets
/// of `takes` takes (all of them, or at most 20 drawn with a fixed seed).
#[derive(Clone, Debug, PartialEq)]
pub struct TakesPoint {
    /// k: takes the style is estimated from.
    pub takes: usize,
    /// Sets of k takes tried.
    pub sets: usize,
    /// Mean over every (set, unseen type) pair.
    pub errors: Errors,
    /// Pairs where the model beats the mean baseline, of `pairs`.
    pub wins: usize,
    /// (set, unseen type) pairs in all.
    pub pairs: usize,
}

impl TakesPoint {
    /// Of the errors of every (set, unseen type) pair.
    fn of(takes: usize, sets: usize, all: &[Errors]) -> Self {
        Self {
            takes,
            sets,
            errors: Errors::average(all),
            wins: all.iter().filter(|e| e.model < e.mean).count(),
            pairs: all.len(),
        }
    }
}

/// What predicting a held-out person from a set of their takes needs.
pub(super) struct Predictor<'a> {
    pub(super) model: &'a Model,
    pub(super) estimator: &'a Estimator<'a>,
    pub(super) linear: &'a LinearModel,
    /// The person's takes, and the same observed together (what predictions are compared with).
    pub(super) takes: &'a [&'a Sequence],
    pub(super) observed: &'a PersonObservation,
    pub(super) floors: &'a [f64],
    pub(super) style: StyleEstimate,
}

impl Predictor<'_> {
    /// The curve, k = 1 .. types - 1; `types[i]` is take `i`'s (classified) type. Its k = 1
    /// point is the one-take transfers already made (`one_take`, one per take).
    pub(super) fn curve(&self, types: &[usize], one_take: &[Observed]) -> Result<Vec<TakesPoint>> {
        let first = TakesPoint::of(
            1,
            one_take.len(),
            &one_take
                .iter()
                .flat_map(|s| s.transfers.iter().map(|t| t.errors))
                .collect::<Vec<_>>(),
        );
        std::iter::once(Ok(first))
            .chain((2..types.len()).map(|k| self.point(types, k)))
            .collect()
    }

    /// The curve's point for `k` takes; `types[i]` is take `i`'s (classified) type.
    /// Each set of seen takes is observed together, as `add-person` observes them.
    fn point(&self, types: &[usize], k: usize) -> Result<TakesPoint> {
        let x = types.len();
        let sets = take_sets(x, k);
        let persons = self.model.persons().len();
        let uniform = vec![1.0 / persons as f64; persons];
        let mut all = Vec::new();
        for set in &sets {
            let together: Vec<&Sequence> = set.iter().map(|&i| self.takes[i]).collect();
            let seen_observed = observe(self.model, &together)?;
            let seen: Vec<&[f32]> = seen_observed
                .sequences
                .iter()
                .map(|o| o.coefficients.as_slice())
                .collect();
            let seen_types: Vec<usize> = set.iter().map(|&i| types[i]).collect();
            let style = self
                .estimator
                .motion
                .estimate_style(&seen, &seen_types, self.style);
            let projections: Vec<Projection> = seen_observed
                .sequences
                .iter()
                .map(|o| self.linear.project(o))
                .collect();
            let betas: Vec<Vec<f64>> = seen_types.iter().map(|&j| one_hot(x, j)).collect();
            let pairs: Vec<(&Projection, &[f64])> = projections
                .iter()
                .zip(&betas)
                .map(|(p, b)| (p, b.as_slice()))
                .collect();
            let (linear_alpha, _) = self.linear.space.fit_style(&pairs);
            for t in (0..x).filter(|t| !set.contains(t)) {
                let real = &self.observed.sequences[t];
                let j = types[t];
                let b = style.predict(&self.model.motion, &seen, &seen_types, j);
                all.push(Errors {
                    model: error_at_phases(real, |u, out| self.model.motion_at_into(&b, u, out)),
                    mean: error_at_phases(real, |u, out| {
                        self.linear.predict_into(&uniform, j, u, out);
                    }),
                    linear: error_at_phases(real, |u, out| {
                        self.linear.predict_into(&linear_alpha, j, u, out);
                    }),
                    floor: self.floors[t],
                });
            }
        }
        Ok(TakesPoint::of(k, sets.len(), &all))
    }
}

/// Sets of `k` of `n` takes: all of them where there are at most [`MAX_SETS`], else that many
/// distinct ones drawn with a fixed seed.
fn take_sets(n: usize, k: usize) -> Vec<Vec<usize>> {
    let mut all = Vec::new();
    let mut state = 0x9e37_79b9_7f4a_7c15_u64;
    if binomial(n, k) <= MAX_SETS {
        for mask in 0_u64..(1 << n) {
            if mask.count_ones() as usize == k {
                all.push((0..n).filter(|&i| mask >> i & 1 == 1).collect());
            }
        }
        return all;
    }
    while all.len() < MAX_SETS {
        let mut order: Vec<usize> = (0..n).collect();
        for i in (1..n).rev() {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            order.swap(i, (state >> 33) as usize % (i + 1));
        }
        let mut set = order[..k].to_vec();
        set.sort_unstable();
        if !all.contains(&set) {
            all.push(set);
        }
    }
    all
}

fn binomial(n: usize, k: usize) -> usize {
    (0..k).fold(1_usize, |acc, i| acc.saturating_mul(n - i) / (i + 1))
}
