//! Fewer morph targets, for runtimes that morph only a handful at once (the glTF spec asks
//! clients for at least 8; some crash above that).
//!
//! The keyframes' shapes before head motion are `base + W T` (`W` keyframes x targets, `T` the
//! targets). [`MorphAnimation::reduce_targets`] replaces them with the first `N` principal
//! components of that motion over the keyframes: `base + μ + Σ_k c_tk U_k`, exact when the
//! motion's rank is at most `N` (a fixed mix: `K − 1` targets, but the motion over one cycle
//! often has fewer directions). Each component is re-expressed with weights in [0, 1], as the
//! targets are ([`super::morph`]): `c U = lo U + ((c − lo) / (hi − lo)) (hi − lo) U`, with `lo`,
//! `hi` the component's range over the keyframes, so the base absorbs `μ + Σ_k lo_k U_k`.
//!
//! The components come from the small matrices only: with the targets' Gram `G = T Tᵀ =
//! V Λ Vᵀ`, `T = V Λ^½ Q` with orthonormal rows `Q`, so the centred motion is
//! `(W − w̄) V Λ^½ Q`, whose principal directions are those of the keyframes x targets matrix
//! `A = (W − w̄) V Λ^½`.

use nalgebra::{DMatrix, DVector, SymmetricEigen};

use super::morph::{MorphAnimation, MorphTarget};
use crate::dataset::Units;
use crate::par::prelude::*;

/// What [`MorphAnimation::reduce_targets`] did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TargetReduction {
    /// Targets before.
    pub from: usize,
    /// Targets after.
    pub to: usize,
    /// Share of the motion's variance (about its mean over the keyframes) the kept components
    /// hold.
    pub retained: f64,
    /// Largest per-vertex distance between a keyframe and its full version, over all keyframes
    /// and vertices (the animation's units).
    pub max_error: f64,
    /// The mean of those distances.
    pub mean_error: f64,
}

impl TargetReduction {
    /// One line for a person, errors in millimetres where `units` (the animation's) are known.
    #[must_use]
    pub fn describe(&self, units: Option<Units>) -> String {
        let length = |x: f64| match units {
            Some(u) => format!("{:.4} mm", x * u.factor_to(Units::Millimetres)),
            None => format!("{x:.3e} (data units)"),
        };
        format!(
            "{} morph targets reduced to {} ({:.4} % of the motion's variance): keyframes within {} of the exact export at worst, {} on average",
            self.from,
            self.to,
            100.0 * self.retained,
            length(self.max_error),
            length(self.mean_error)
        )
    }
}

impl MorphAnimation {
    /// Replaces the targets by at most `n` principal components of the keyframes' motion
    /// (module docs); nothing changes when there are no more than `n`. Normal deltas are
    /// dropped (add them again after).
    pub fn reduce_targets(&mut self, n: usize) -> TargetReduction {
        let from = self.targets.len();
        let frames = self.frame_count();
        if from <= n || frames == 0 {
            return TargetReduction {
                from,
                to: from,
                retained: 1.0,
                max_error: 0.0,
                mean_error: 0.0,
            };
        }
        let full: Vec<Vec<f32>> = (0..frames)
            .into_par_iter()
            .map(|t| {
                let mut out = vec![0.0; self.base.len()];
                self.local_frame_into(t, &mut out);
                out
            })
            .collect();

        let pcs = self.principal_components(n);
        let (mean, order) = (&pcs.mean, &pcs.directions);
        let v3 = self.base.len();
        let mut base: Vec<f64> = self.base.iter().map(|&x| f64::from(x)).collect();
        // The mean motion Σ_i w̄_i T_i goes into the base.
        for (target, m) in self.targets.iter().zip(mean) {
            for (b, &d) in base.iter_mut().zip(&target.displacement) {
                *b += m * f64::from(d);
            }
        }
        let mut targets = Vec::with_capacity(order.len());
        let mut weights = vec![0.0_f32; frames * order.len()];
        for (slot, r) in order.iter().enumerate() {
            let mix = &pcs.inverse * r;
            let coefficients = &pcs.a * r;
            let lo = coefficients.min();
            let hi = coefficients.max();
            let span = (hi - lo).max(f64::MIN_POSITIVE);
            let mut u = vec![0.0_f64; v3];
            for (target, m) in self.targets.iter().zip(mix.iter()) {
                for (x, &d) in u.iter_mut().zip(&target.displacement) {
                    *x += m * f64::from(d);
                }
            }
            for (b, x) in base.iter_mut().zip(&u) {
                *b += lo * x;
            }
            for t in 0..frames {
                weights[t * order.len() + slot] = ((coefficients[t] - lo) / span) as f32;
            }
            targets.push(MorphTarget {
                name: format!("pc{slot:02}"),
                displacement: u.iter().map(|x| (x * span) as f32).collect(),
                normals: None,
            });
        }
        self.base = base.iter().map(|&x| x as f32).collect();
        self.targets = targets;
        self.weights = weights;
        self.metadata["morph"]["weights"] = serde_json::json!(format!(
            "targets 'pcKK' are the first {} principal components of the motion over the keyframes, weights in [0, 1] over each one's range; see facegen_core::export::reduce",
            order.len()
        ));

        let (max_error, mean_error) = self.distance_to(&full);
        TargetReduction {
            from,
            to: self.targets.len(),
            retained: pcs.retained,
            max_error,
            mean_error,
        }
    }

    /// The first `n` principal components of the keyframes' motion (module docs).
    fn principal_components(&self, n: usize) -> Components {
        let (frames, from) = (self.frame_count(), self.targets.len());
        // G = T Tᵀ = V Λ Vᵀ; A = (W − w̄) V Λ^½ (frames x rank).
        let gram = DMatrix::from_fn(from, from, |i, j| {
            dot(&self.targets[i].displacement, &self.targets[j].displacement)
        });
        let eigen = SymmetricEigen::new(gram);
        let top = eigen.eigenvalues.max().max(f64::MIN_POSITIVE);
        let kept: Vec<usize> = (0..from)
            .filter(|&i| eigen.eigenvalues[i] > 1e-12 * top)
            .collect();
        let mut w = DMatrix::from_fn(frames, from, |t, i| f64::from(self.weights_at(t)[i]));
        let mean: Vec<f64> = (0..from).map(|i| w.column(i).mean()).collect();
        for (i, m) in mean.iter().enumerate() {
            w.column_mut(i).add_scalar_mut(-m);
        }
        let basis = DMatrix::from_fn(from, kept.len(), |i, k| {
            eigen.eigenvectors[(i, kept[k])] * eigen.eigenvalues[kept[k]].sqrt()
        });
        let a = &w * &basis;
        // Principal directions of A: eigenvectors of AᵀA, largest first.
        let ata = SymmetricEigen::new(a.transpose() * &a);
        let mut order: Vec<usize> = (0..kept.len()).collect();
        order.sort_by(|&x, &y| ata.eigenvalues[y].total_cmp(&ata.eigenvalues[x]));
        let total: f64 = ata.eigenvalues.iter().map(|x| x.max(0.0)).sum();
        let order = &order[..n.min(order.len())];
        let retained = if total > 0.0 {
            order
                .iter()
                .map(|&k| ata.eigenvalues[k].max(0.0))
                .sum::<f64>()
                / total
        } else {
            1.0
        };
        // Component k: U_k = Σ_i m_ik T_i with m = V Λ^-½ R_k (so that U_k = R_kᵀ Q), and its
        // coefficients c_tk = (A R)_tk.
        let inverse = DMatrix::from_fn(from, kept.len(), |i, k| {
            eigen.eigenvectors[(i, kept[k])] / eigen.eigenvalues[kept[k]].sqrt()
        });
        Components {
            mean,
            inverse,
            a,
            directions: order
                .iter()
                .map(|&k| ata.eigenvectors.column(k).into_owned())
                .collect(),
            retained,
        }
    }

    /// Largest and mean per-vertex distance of the keyframes (before head motion) from `full`.
    fn distance_to(&self, full: &[Vec<f32>]) -> (f64, f64) {
        let v3 = self.base.len();
        let per_frame: Vec<(f64, f64)> = (0..self.frame_count())
            .into_par_iter()
            .map(|t| {
                let mut out = vec![0.0; v3];
                self.local_frame_into(t, &mut out);
                out.chunks_exact(3)
                    .zip(full[t].chunks_exact(3))
                    .map(|(p, q)| {
                        let d2: f32 = (0..3).map(|i| (p[i] - q[i]).powi(2)).sum();
                        f64::from(d2.sqrt())
                    })
                    .fold((0.0_f64, 0.0_f64), |(m, s), d| (m.max(d), s + d))
            })
            .collect();
        let (max, sum) = per_frame
            .iter()
            .fold((0.0_f64, 0.0_f64), |a, b| (a.0.max(b.0), a.1 + b.1));
        (max, sum / (self.frame_count() * v3 / 3).max(1) as f64)
    }
}

/// What the principal components of a motion are made of.
struct Components {
    /// `w̄`, the mean weights over the keyframes.
    mean: Vec<f64>,
    /// `V Λ^-½`: component `R` is the targets mixed by `V Λ^-½ R`.
    inverse: DMatrix<f64>,
    /// `A`, keyframes x rank: component `R`'s coefficients are `A R`.
    a: DMatrix<f64>,
    /// The kept eigenvectors `R_k` of `AᵀA`, largest first.
    directions: Vec<DVector<f64>>,
    /// Their share of the variance.
    retained: f64,
}

fn dot(a: &[f32], b: &[f32]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(&x, &y)| f64::from(x) * f64::from(y))
        .sum()
}
