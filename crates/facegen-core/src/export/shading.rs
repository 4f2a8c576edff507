//! Normals for engines: glTF morphs `NORMAL` the way it morphs `POSITION`, an engine shades
//! keyframe `t` with `normalize(N + Σ_i w_ti ΔN_i)`. A target without `NORMAL` deltas leaves
//! every frame shaded with `N`, the first frame's normals.
//!
//! Normals are not linear in the weights, so no deltas are exact. Two ways to make them:
//!
//! - [`MorphAnimation::shape_normal_deltas`], the usual approximation of modelling tools, for
//!   targets that are shapes (a rig's): `N` = the base shape's normals,
//!   `ΔN_i = normals(base + target_i) − normals(base)`.
//! - [`MorphAnimation::fit_normal_deltas`], for targets that are not shapes (the model's kernel
//!   terms, whose `base + target_i` is far from any face, or principal components): `N` = the
//!   first frame's normals and the deltas that best reproduce every keyframe's true normals,
//!   least squares over the keyframes, `ΔN = (WᵀW + εI)⁻¹ Wᵀ (n_t − N)`.
//!
//! [`MorphAnimation::shading_error`] measures what an engine shows against the true normals of
//! every keyframe's shape, with the file's deltas and without any.

use nalgebra::DMatrix;

use crate::mesh::vertex_normals;

use super::morph::MorphAnimation;
use crate::par::prelude::*;

/// Angles between the normals an engine shades with and the true ones, over every vertex of
/// every keyframe, in degrees.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AngleStats {
    /// Median.
    pub median: f64,
    /// 95th percentile.
    pub p95: f64,
    /// Largest.
    pub max: f64,
}

impl std::fmt::Display for AngleStats {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "median {:.2}, 95th percentile {:.2}, max {:.1} degrees",
            self.median, self.p95, self.max
        )
    }
}

/// [`MorphAnimation::shading_error`]: as written, and as a file without normal deltas shades
/// (the first frame's normals throughout).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShadingError {
    /// With the file's normal deltas (`None` when it has none).
    pub with_deltas: Option<AngleStats>,
    /// With the first frame's normals throughout.
    pub without_deltas: AngleStats,
}

impl MorphAnimation {
    /// Gives every target normal deltas from its shape (module docs) and sets `N` to the base
    /// shape's normals.
    pub fn shape_normal_deltas(&mut self) {
        let base = vertex_normals(&self.triangles, &self.base);
        let deltas: Vec<Vec<f32>> = self
            .targets
            .par_iter()
            .map(|target| {
                let shape: Vec<f32> = self
                    .base
                    .iter()
                    .zip(&target.displacement)
                    .map(|(b, d)| b + d)
                    .collect();
                vertex_normals(&self.triangles, &shape)
                    .iter()
                    .zip(&base)
                    .map(|(n, b)| n - b)
                    .collect()
            })
            .collect();
        for (target, d) in self.targets.iter_mut().zip(deltas) {
            target.normals = Some(d);
        }
        self.normals = base;
    }

    /// Gives every target the normal deltas that best reproduce the keyframes' true normals
    /// (module docs), with `N` the first frame's normals.
    pub fn fit_normal_deltas(&mut self) {
        let (frames, n) = (self.frame_count(), self.targets.len());
        if frames == 0 || n == 0 {
            return;
        }
        let truth = self.keyframe_normals();
        self.normals.clone_from(&truth[0]);
        let w = DMatrix::from_fn(frames, n, |t, i| f64::from(self.weights_at(t)[i]));
        let mut normal = w.transpose() * &w;
        let ridge = 1e-9 * normal.trace().max(f64::MIN_POSITIVE) / n as f64;
        for i in 0..n {
            normal[(i, i)] += ridge;
        }
        let Some(inverse) = normal.try_inverse() else {
            return;
        };
        // Row i of P = (WᵀW + εI)⁻¹ Wᵀ: target i's delta is Σ_t P_it (n_t − N).
        let p = inverse * w.transpose();
        let first = &self.normals;
        let deltas: Vec<Vec<f32>> = (0..n)
            .into_par_iter()
            .map(|i| {
                let mut d = vec![0.0_f64; first.len()];
                for (t, normals) in truth.iter().enumerate() {
                    let c = p[(i, t)];
                    for ((x, &a), &b) in d.iter_mut().zip(normals).zip(first) {
                        *x += c * f64::from(a - b);
                    }
                }
                d.iter().map(|&x| x as f32).collect()
            })
            .collect();
        for (target, d) in self.targets.iter_mut().zip(deltas) {
            target.normals = Some(d);
        }
    }

    /// The true unit normals of every keyframe's shape (before head motion).
    fn keyframe_normals(&self) -> Vec<Vec<f32>> {
        (0..self.frame_count())
            .into_par_iter()
            .map(|t| {
                let mut shape = vec![0.0; self.base.len()];
                self.local_frame_into(t, &mut shape);
                vertex_normals(&self.triangles, &shape)
            })
            .collect()
    }

    /// How far the normals an engine shades each keyframe with are from the true normals of
    /// that keyframe's shape (module docs).
    #[must_use]
    pub fn shading_error(&self) -> ShadingError {
        let has_deltas = self.targets.iter().any(|t| t.normals.is_some());
        let truth = self.keyframe_normals();
        let Some(first) = truth.first() else {
            return ShadingError {
                with_deltas: None,
                without_deltas: stats(Vec::new()),
            };
        };
        let angles: Vec<(f32, f32)> = truth
            .par_iter()
            .enumerate()
            .flat_map_iter(|(t, truth)| {
                let mut morphed = self.normals.clone();
                for (target, &w) in self.targets.iter().zip(self.weights_at(t)) {
                    if let (Some(d), true) = (&target.normals, w != 0.0) {
                        for (m, x) in morphed.iter_mut().zip(d) {
                            *m += w * x;
                        }
                    }
                }
                (0..truth.len() / 3)
                    .map(|v| {
                        let r = 3 * v..3 * v + 3;
                        (
                            angle(&truth[r.clone()], &morphed[r.clone()]),
                            angle(&truth[r.clone()], &first[r]),
                        )
                    })
                    .collect::<Vec<_>>()
            })
            .collect();
        let (with, without): (Vec<f32>, Vec<f32>) = angles.into_iter().unzip();
        ShadingError {
            with_deltas: has_deltas.then(|| stats(with)),
            without_deltas: stats(without),
        }
    }
}

/// Degrees between `a` and `b` (either may be unnormalized; a zero vector is 90 degrees off).
fn angle(a: &[f32], b: &[f32]) -> f32 {
    let dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let len = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
        * (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]).sqrt();
    if len > 0.0 {
        (dot / len).clamp(-1.0, 1.0).acos().to_degrees()
    } else {
        90.0
    }
}

fn stats(mut angles: Vec<f32>) -> AngleStats {
    if angles.is_empty() {
        return AngleStats {
            median: 0.0,
            p95: 0.0,
            max: 0.0,
        };
    }
    angles.sort_unstable_by(f32::total_cmp);
    let at = |q: f64| f64::from(angles[((angles.len() - 1) as f64 * q).round() as usize]);
    AngleStats {
        median: at(0.5),
        p95: at(0.95),
        max: at(1.0),
    }
}
