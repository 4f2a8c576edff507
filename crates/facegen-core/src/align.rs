//! Head motion (Eq. 1-2): separating rigid head pose from facial motion.
//!
//! Each frame `y_t` (world coordinates) is related to the person's neutral face in the model's
//! canonical frame by a rigid transform, `y_t = T_t (n_p + m_t)` with
//! `T_t = world_from_canonical`. `T_t^{-1}` is estimated by iteratively reweighted Procrustes
//! (weighted Kabsch with Cauchy weights on the residuals), so that deforming regions (mouth,
//! cheeks, eyelids) get small weight and do not bias the pose. Poses are rotations as unit
//! quaternions plus translations, in the data's units.

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

use crate::dataset::Sequence;

/// Vertices used per frame for pose estimation (every k-th vertex of the mesh, see
/// [`stride_for`]).
pub const POSE_VERTICES: usize = 4000;

/// A rigid transform `y = R x + t`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rigid {
    pub rotation: UnitQuaternion<f64>,
    pub translation: Vector3<f64>,
}

impl Default for Rigid {
    fn default() -> Self {
        Self::identity()
    }
}

impl Rigid {
    #[must_use]
    pub fn identity() -> Self {
        Self {
            rotation: UnitQuaternion::identity(),
            translation: Vector3::zeros(),
        }
    }

    #[must_use]
    pub fn inverse(&self) -> Self {
        let r = self.rotation.inverse();
        Self {
            rotation: r,
            translation: -(r * self.translation),
        }
    }

    /// `self ∘ other`: apply `other` first.
    #[must_use]
    pub fn then_after(&self, other: &Self) -> Self {
        Self {
            rotation: self.rotation * other.rotation,
            translation: self.rotation * other.translation + self.translation,
        }
    }

    /// Applies the transform to packed `x, y, z` positions.
    pub fn apply_into(&self, source: &[f32], out: &mut [f32]) {
        let m = self
            .rotation
            .to_rotation_matrix()
            .into_inner()
            .cast::<f32>();
        let t = self.translation.cast::<f32>();
        for (p, o) in source.chunks_exact(3).zip(out.chunks_exact_mut(3)) {
            let v = m * Vector3::new(p[0], p[1], p[2]) + t;
            o.copy_from_slice(v.as_slice());
        }
    }
}

/// Robust rigid fit `target ≈ R source + t` over every `stride`-th vertex, starting at `init`.
/// Cauchy weights `1 / (1 + (r / c)^2)` with `c = 2.385 * 1.4826 * median(r)`.
#[must_use]
pub fn robust_fit(
    source: &[f32],
    target: &[f32],
    stride: usize,
    iterations: usize,
    init: &Rigid,
) -> Rigid {
    let points: Vec<usize> = (0..source.len() / 3).step_by(stride.max(1)).collect();
    let get = |s: &[f32], i: usize| {
        Vector3::new(
            f64::from(s[3 * i]),
            f64::from(s[3 * i + 1]),
            f64::from(s[3 * i + 2]),
        )
    };
    let src: Vec<Vector3<f64>> = points.iter().map(|&i| get(source, i)).collect();
    let dst: Vec<Vector3<f64>> = points.iter().map(|&i| get(target, i)).collect();
    let mut weights = vec![1.0_f64; src.len()];
    let mut pose = *init;
    let mut residuals = vec![0.0_f64; src.len()];
    let warm = *init != Rigid::identity();
    for iteration in 0..iterations.max(1) {
        if iteration > 0 || warm {
            let m = pose.rotation.to_rotation_matrix();
            for ((r, s), d) in residuals.iter_mut().zip(&src).zip(&dst) {
                *r = (m * s + pose.translation - d).norm();
            }
            let mut sorted = residuals.clone();
            let mid = sorted.len() / 2;
            let (_, median, _) = sorted.select_nth_unstable_by(mid, f64::total_cmp);
            let scale = (2.385 * 1.4826 * *median).max(1e-9);
            for (w, r) in weights.iter_mut().zip(&residuals) {
                *w = 1.0 / (1.0 + (r / scale).powi(2));
            }
        }
        pose = weighted_kabsch(&src, &dst, &weights);
    }
    pose
}

/// Least-squares rigid transform with per-point weights (Kabsch / Umeyama without scale).
#[must_use]
pub fn weighted_kabsch(src: &[Vector3<f64>], dst: &[Vector3<f64>], weights: &[f64]) -> Rigid {
    let total: f64 = weights.iter().sum::<f64>().max(f64::MIN_POSITIVE);
    let cs = src
        .iter()
        .zip(weights)
        .map(|(p, w)| p * *w)
        .sum::<Vector3<f64>>()
        / total;
    let cd = dst
        .iter()
        .zip(weights)
        .map(|(p, w)| p * *w)
        .sum::<Vector3<f64>>()
        / total;
    let mut h = Matrix3::<f64>::zeros();
    for ((s, d), w) in src.iter().zip(dst).zip(weights) {
        h += (s - cs) * (d - cd).transpose() * *w;
    }
    let svd = h.svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return Rigid::identity();
    };
    let v = v_t.transpose();
    let d = (v * u.transpose()).determinant().signum();
    let r = v * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * u.transpose();
    let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    Rigid {
        rotation,
        translation: cd - rotation * cs,
    }
}

/// Stride that keeps about `target` vertices for pose estimation.
#[must_use]
pub fn stride_for(vertex_count: usize, target: usize) -> usize {
    vertex_count.div_ceil(target.max(1)).max(1)
}

/// A person's neutral face: the robust mean of the first and last frames of all their
/// sequences (`row`), each aligned onto the first one; also each sequence's first-frame pose
/// (`neutral_from_world`).
#[must_use]
pub fn person_neutral(row: &[&Sequence], stride: usize, iters: usize) -> (Vec<f32>, Vec<Rigid>) {
    let reference = row[0].frames.frame(0);
    let ends: Vec<&[f32]> = row
        .iter()
        .flat_map(|s| [s.frames.frame(0), s.frames.frame(s.frames.count - 1)])
        .collect();
    let mut neutral = reference.to_vec();
    let mut poses = vec![Rigid::identity(); ends.len()];
    // Twice: onto the first frame, then onto the mean of the aligned neutral frames.
    for _ in 0..2 {
        let target = neutral.clone();
        let mut sum = vec![0.0_f64; neutral.len()];
        let mut aligned = vec![0.0_f32; neutral.len()];
        for (frame, pose) in ends.iter().zip(poses.iter_mut()) {
            *pose = robust_fit(frame, &target, stride, iters, pose);
            pose.apply_into(frame, &mut aligned);
            for (s, a) in sum.iter_mut().zip(&aligned) {
                *s += f64::from(*a);
            }
        }
        neutral = sum.iter().map(|s| (s / ends.len() as f64) as f32).collect();
    }
    let first_frames = poses.iter().step_by(2).copied().collect();
    (neutral, first_frames)
}

/// A person's neutral face moved onto the `canonical` face (robust rigid fit), and each
/// sequence's first-frame pose (`neutral_from_world`) turned into `canonical_from_world`: a warm
/// start for its [`track`].
#[must_use]
pub fn onto_canonical(
    neutral: &[f32],
    poses: &[Rigid],
    canonical: &[f32],
    stride: usize,
    iters: usize,
) -> (Vec<f32>, Vec<Rigid>) {
    let to_canonical = robust_fit(neutral, canonical, stride, iters, &Rigid::identity());
    let mut n = vec![0.0; neutral.len()];
    to_canonical.apply_into(neutral, &mut n);
    (
        n,
        poses.iter().map(|p| to_canonical.then_after(p)).collect(),
    )
}

/// A sequence with its head motion removed (Eq. 1-2).
#[derive(Clone, Debug, PartialEq)]
pub struct Track {
    /// Facial motion `m_t = T_t^{-1} y_t - n` relative to the neutral face `n`, canonical frame,
    /// T x 3V row-major, data units.
    pub motion: Vec<f32>,
    /// `T_t` of every frame.
    pub world_from_canonical: Vec<Rigid>,
}

/// Tracks every frame of `sequence` onto `neutral` (canonical frame): a robust fit per frame,
/// warm-started from the previous frame's pose, the first from `first` (`canonical_from_world`,
/// from [`onto_canonical`]).
#[must_use]
pub fn track(
    sequence: &Sequence,
    neutral: &[f32],
    first: &Rigid,
    stride: usize,
    iters: usize,
) -> Track {
    let n = neutral.len();
    let mut motion = vec![0.0_f32; sequence.frames.count * n];
    let mut world_from_canonical = Vec::with_capacity(sequence.frames.count);
    let mut pose = *first;
    for (t, m) in motion.chunks_exact_mut(n).enumerate() {
        let frame = sequence.frames.frame(t);
        pose = robust_fit(frame, neutral, stride, iters, &pose);
        pose.apply_into(frame, m);
        for (x, &b) in m.iter_mut().zip(neutral) {
            *x -= b;
        }
        world_from_canonical.push(pose.inverse());
    }
    Track {
        motion,
        world_from_canonical,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cloud(n: usize) -> Vec<f32> {
        (0..n)
            .flat_map(|i| {
                let a = i as f32 * 0.37;
                let b = i as f32 * 0.11;
                [
                    8.0 * a.cos() * b.sin(),
                    10.0 * b.cos(),
                    9.0 * a.sin() * b.sin(),
                ]
            })
            .collect()
    }

    #[test]
    fn recovers_a_known_pose_despite_a_deforming_region() {
        let n = 3000;
        let source = cloud(n);
        let truth = Rigid {
            rotation: UnitQuaternion::from_euler_angles(0.1, -0.2, 0.05),
            translation: Vector3::new(1.0, -2.0, 0.5),
        };
        let mut target = vec![0.0; source.len()];
        truth.apply_into(&source, &mut target);
        // A fifth of the vertices deform by up to 1.5 units (a "mouth").
        for i in 0..n / 5 {
            target[3 * i] += 1.5 * (i as f32 * 0.01).sin();
            target[3 * i + 1] += 1.0;
        }
        let fit = robust_fit(&source, &target, 1, 10, &Rigid::identity());
        let angle = (fit.rotation.inverse() * truth.rotation).angle();
        let offset = (fit.translation - truth.translation).norm();
        assert!(angle < 2e-3, "rotation off by {angle} rad");
        assert!(offset < 2e-2, "translation off by {offset}");
        // Plain least squares is pulled by the deforming region far more.
        let plain = robust_fit(&source, &target, 1, 0, &Rigid::identity());
        let plain_offset = (plain.translation - truth.translation).norm();
        assert!(
            plain_offset > 5.0 * offset,
            "robust {offset} vs plain {plain_offset}"
        );
    }

    #[test]
    fn inverse_and_composition_round_trip() {
        let a = Rigid {
            rotation: UnitQuaternion::from_euler_angles(0.3, 0.1, -0.4),
            translation: Vector3::new(0.2, 3.0, -1.0),
        };
        let id = a.then_after(&a.inverse());
        assert!(id.rotation.angle() < 1e-12 && id.translation.norm() < 1e-12);
    }
}
