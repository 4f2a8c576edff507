//! Head-motion model (Eq. 10-11): the rigid pose track of each sequence, represented so that
//! it can be mapped on the same embedding and decomposed by style and expression like the
//! facial motion.
//!
//! A pose is `world = R (x - c) + c + r`: a rotation `R` about the pivot `c` (the neck, one per
//! model, estimated from all poses) followed by a residual translation `r`. Each frame becomes the
//! 7-vector `h_t = [r_x, r_y, r_z, q_x, q_y, q_z, q_w]` with the unit quaternion `q` kept on one
//! hemisphere along the sequence (`q_w ≥ 0` at the first frame, `q_t · q_{t-1} ≥ 0`).
//! A synthesized `h` is renormalized before use.

use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

use crate::Result;
use crate::align::Rigid;
use crate::kernel::KernelSpace;
use crate::map::apply_solver;

/// Floats per head-pose sample.
pub const POSE_DIM: usize = 7;

/// A head pose: `world = rotation (x - pivot) + pivot + translation` (`world_from_canonical`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Unit quaternion, `x, y, z, w`.
    pub rotation: [f32; 4],
    /// Residual translation after the rotation about the pivot, data units.
    pub translation: [f32; 3],
    /// Rotation centre, canonical = world coordinates, data units.
    pub pivot: [f32; 3],
}

impl Pose {
    /// No head motion.
    #[must_use]
    pub fn identity(pivot: [f32; 3]) -> Self {
        Self {
            rotation: [0.0, 0.0, 0.0, 1.0],
            translation: [0.0; 3],
            pivot,
        }
    }

    /// From a (possibly unnormalized) 7-vector `[r, q]`.
    #[must_use]
    pub fn from_sample(sample: &[f32], pivot: [f32; 3]) -> Self {
        let q = Quaternion::new(sample[6], sample[3], sample[4], sample[5]);
        let unit = if q.norm() > 1e-12 {
            UnitQuaternion::from_quaternion(q)
        } else {
            UnitQuaternion::identity()
        };
        Self {
            rotation: [unit.i, unit.j, unit.k, unit.w],
            translation: [sample[0], sample[1], sample[2]],
            pivot,
        }
    }

    fn unit(&self) -> UnitQuaternion<f32> {
        let [x, y, z, w] = self.rotation;
        UnitQuaternion::new_normalize(Quaternion::new(w, x, y, z))
    }

    /// Applies the pose to packed `x, y, z` positions in place.
    pub fn apply(&self, positions: &mut [f32]) {
        let m = self.unit().to_rotation_matrix().into_inner();
        let c = Vector3::from(self.pivot);
        let t = Vector3::from(self.translation) + c - m * c;
        for p in positions.chunks_exact_mut(3) {
            let v = m * Vector3::new(p[0], p[1], p[2]) + t;
            p.copy_from_slice(v.as_slice());
        }
    }

    /// The 4 x 4 `world_from_canonical` matrix, column-major (`m[column][row]`).
    #[must_use]
    pub fn matrix(&self) -> [[f32; 4]; 4] {
        let m = self.unit().to_rotation_matrix().into_inner();
        let c = Vector3::from(self.pivot);
        let t = Vector3::from(self.translation) + c - m * c;
        [
            [m[(0, 0)], m[(1, 0)], m[(2, 0)], 0.0],
            [m[(0, 1)], m[(1, 1)], m[(2, 1)], 0.0],
            [m[(0, 2)], m[(1, 2)], m[(2, 2)], 0.0],
            [t.x, t.y, t.z, 1.0],
        ]
    }
}

/// The point `c` that makes the translations of all `poses` (`world_from_canonical`) smallest
/// when written as rotations about `c`: least squares of `t_i = (I - R_i) c + r_i`, pulled
/// weakly toward `prior` (the face's centroid) along axes no rotation constrains.
#[must_use]
pub fn estimate_pivot(poses: &[Rigid], prior: Vector3<f64>) -> Vector3<f64> {
    let mut normal = Matrix3::<f64>::zeros();
    let mut rhs = Vector3::<f64>::zeros();
    for p in poses {
        let a = Matrix3::identity() - p.rotation.to_rotation_matrix().into_inner();
        normal += a.transpose() * a;
        rhs += a.transpose() * p.translation;
    }
    let mu = 1e-3 * normal.trace() / 3.0 + 1e-12;
    normal += Matrix3::identity() * mu;
    rhs += prior * mu;
    normal.lu().solve(&rhs).unwrap_or(prior)
}

/// 7-vectors `[r, q]` of a pose track about `pivot`, hemisphere-consistent, T x 7 row-major.
#[must_use]
pub fn pose_samples(poses: &[Rigid], pivot: Vector3<f64>) -> Vec<f32> {
    let mut out = Vec::with_capacity(poses.len() * POSE_DIM);
    let mut previous: Option<UnitQuaternion<f64>> = None;
    for p in poses {
        let mut q = p.rotation;
        let flip = match previous {
            None => q.w < 0.0,
            Some(prev) => q.coords.dot(&prev.coords) < 0.0,
        };
        if flip {
            q = UnitQuaternion::new_unchecked(-q.into_inner());
        }
        previous = Some(q);
        let r = p.translation - (pivot - p.rotation * pivot);
        out.extend([r.x, r.y, r.z, q.i, q.j, q.k, q.w].map(|v| v as f32));
    }
    out
}

/// GRBF coefficients (K x 7, Eq. 6) of a head-pose track (`world_from_canonical` per frame)
/// about `pivot`, mapped at normalized time `t / (T - 1)`: the head keeps moving while the face
/// holds still, so its track is not mapped at the face's phase.
pub fn head_coefficients(
    world_from_canonical: &[Rigid],
    pivot: Vector3<f64>,
    kernel: &KernelSpace,
    smoothing: f64,
) -> Result<Vec<f32>> {
    let frames = world_from_canonical.len();
    let tau: Vec<f64> = (0..frames)
        .map(|t| t as f64 / (frames - 1) as f64)
        .collect();
    let solver = kernel.solver(&tau, smoothing)?;
    Ok(apply_solver(
        &solver,
        &pose_samples(world_from_canonical, pivot),
        POSE_DIM,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pivot_of_rotations_about_a_point_is_found() {
        let c = Vector3::new(0.0, -12.0, -3.0);
        let poses: Vec<Rigid> = (0..20)
            .map(|i| {
                let a = f64::from(i) * 0.1;
                let rotation = UnitQuaternion::from_euler_angles(
                    0.1 * a.sin(),
                    0.2 * a.cos(),
                    0.05 * (2.0 * a).sin(),
                );
                Rigid {
                    rotation,
                    translation: c - rotation * c,
                }
            })
            .collect();
        let found = estimate_pivot(&poses, Vector3::zeros());
        assert!((found - c).norm() < 0.05, "pivot {found:?}");
        let samples = pose_samples(&poses, found);
        for s in samples.chunks(7) {
            assert!(
                s[..3].iter().all(|v| v.abs() < 5e-3),
                "residual translation {s:?}"
            );
        }
    }

    #[test]
    fn pose_sample_round_trip_and_hemisphere() {
        let c = Vector3::new(1.0, 2.0, 3.0);
        let rotation = UnitQuaternion::from_euler_angles(0.2, -0.1, 0.3);
        let rigid = Rigid {
            rotation,
            translation: Vector3::new(0.5, -0.5, 0.25),
        };
        let flipped = Rigid {
            rotation: UnitQuaternion::new_unchecked(-rotation.into_inner()),
            ..rigid
        };
        let s = pose_samples(&[rigid, flipped], c);
        assert!(
            (s[3..7]
                .iter()
                .zip(&s[10..14])
                .map(|(a, b)| a * b)
                .sum::<f32>()
                - 1.0)
                .abs()
                < 1e-6
        );
        let pose = Pose::from_sample(&s[..7], [1.0, 2.0, 3.0]);
        let mut p = vec![4.0_f32, -1.0, 2.0];
        let mut want = vec![0.0_f32; 3];
        rigid.apply_into(&p, &mut want);
        pose.apply(&mut p);
        for (a, b) in p.iter().zip(&want) {
            assert!((a - b).abs() < 1e-5, "{a} vs {b}");
        }
        let m = pose.matrix();
        let x = [4.0_f32, -1.0, 2.0];
        for row in 0..3 {
            let v = m[0][row] * x[0] + m[1][row] * x[1] + m[2][row] * x[2] + m[3][row];
            assert!((v - want[row]).abs() < 1e-5);
        }
    }
}
