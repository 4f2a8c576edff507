//! glTF animation channels, sampled as the glTF spec says, and the node transforms they animate.
//!
//! `STEP` holds a key until the next; `LINEAR` interpolates (slerp for rotations, on the shortest
//! arc); `CUBICSPLINE` is the Hermite spline of the spec, with in- and out-tangents scaled by the
//! key interval, rotations renormalized. Every channel is held constant before its first and
//! after its last key. A node's local transform is a static matrix, or `T R S` with any of the
//! three animated.

use gltf::accessor::{DataType, Dimensions};
use gltf::animation::{Interpolation, Property};
use nalgebra::{Matrix4, Quaternion, UnitQuaternion, Vector3};

use super::accessors::read_components;

/// One animation sampler: keys and values (`dim` per key; 3 x `dim` for CUBICSPLINE: in-tangent,
/// value, out-tangent).
#[derive(Debug)]
pub(super) struct Track {
    /// Key times, seconds, increasing.
    pub times: Vec<f32>,
    values: Vec<f32>,
    dim: usize,
    interpolation: Interpolation,
    rotation: bool,
}

impl Track {
    /// The value at time `t` (seconds) into `out` (`dim`).
    pub fn sample(&self, t: f64, out: &mut [f32]) {
        let d = self.dim;
        let cubic = self.interpolation == Interpolation::CubicSpline;
        let stride = if cubic { 3 * d } else { d };
        let value = |k: usize| {
            let at = k * stride + if cubic { d } else { 0 };
            &self.values[at..at + d]
        };
        let n = self.times.len();
        // Keys at or before t.
        let after = self.times.partition_point(|&k| f64::from(k) <= t);
        if after == 0 || after == n || self.interpolation == Interpolation::Step {
            out.copy_from_slice(value(after.max(1) - 1));
            return;
        }
        let (i, j) = (after - 1, after);
        let (t0, t1) = (f64::from(self.times[i]), f64::from(self.times[j]));
        let s = (t - t0) / (t1 - t0);
        match self.interpolation {
            Interpolation::Linear if self.rotation => {
                let q = |k: usize| {
                    let v = value(k);
                    UnitQuaternion::new_normalize(Quaternion::new(
                        f64::from(v[3]),
                        f64::from(v[0]),
                        f64::from(v[1]),
                        f64::from(v[2]),
                    ))
                };
                let (a, mut b) = (q(i), q(j));
                if a.coords.dot(&b.coords) < 0.0 {
                    b = UnitQuaternion::new_unchecked(-b.into_inner());
                }
                let r = a.try_slerp(&b, s, 1e-12).unwrap_or(a);
                out.copy_from_slice(&[r.i as f32, r.j as f32, r.k as f32, r.w as f32]);
            }
            Interpolation::Linear => {
                for (o, (a, b)) in out.iter_mut().zip(value(i).iter().zip(value(j))) {
                    *o = ((1.0 - s) * f64::from(*a) + s * f64::from(*b)) as f32;
                }
            }
            _ => {
                let dt = t1 - t0;
                let (s2, s3) = (s * s, s * s * s);
                let (h00, h10, h01, h11) = (
                    2.0 * s3 - 3.0 * s2 + 1.0,
                    s3 - 2.0 * s2 + s,
                    -2.0 * s3 + 3.0 * s2,
                    s3 - s2,
                );
                let out_tangent = &self.values[i * stride + 2 * d..i * stride + 3 * d];
                let in_tangent = &self.values[j * stride..j * stride + d];
                for c in 0..d {
                    out[c] = (h00 * f64::from(value(i)[c])
                        + h10 * dt * f64::from(out_tangent[c])
                        + h01 * f64::from(value(j)[c])
                        + h11 * dt * f64::from(in_tangent[c])) as f32;
                }
                if self.rotation {
                    let norm = out.iter().map(|x| x * x).sum::<f32>().sqrt();
                    if norm > 0.0 {
                        for x in out.iter_mut() {
                            *x /= norm;
                        }
                    }
                }
            }
        }
    }
}

/// A node's local transform: static, or TRS with animated parts.
#[derive(Debug)]
pub(super) enum Local {
    Matrix(Matrix4<f64>),
    Trs {
        translation: [f32; 3],
        rotation: [f32; 4],
        scale: [f32; 3],
        tracks: [Option<Track>; 3],
    },
}

impl Local {
    pub fn at(&self, t: f64) -> Matrix4<f64> {
        match self {
            Local::Matrix(m) => *m,
            Local::Trs {
                translation,
                rotation,
                scale,
                tracks,
            } => {
                let (mut tr, mut r, mut s) = (*translation, *rotation, *scale);
                if let Some(track) = &tracks[0] {
                    track.sample(t, &mut tr);
                }
                if let Some(track) = &tracks[1] {
                    track.sample(t, &mut r);
                }
                if let Some(track) = &tracks[2] {
                    track.sample(t, &mut s);
                }
                let v =
                    |a: [f32; 3]| Vector3::new(f64::from(a[0]), f64::from(a[1]), f64::from(a[2]));
                let q = UnitQuaternion::new_normalize(Quaternion::new(
                    f64::from(r[3]),
                    f64::from(r[0]),
                    f64::from(r[1]),
                    f64::from(r[2]),
                ));
                Matrix4::new_translation(&v(tr))
                    * q.to_homogeneous()
                    * Matrix4::new_nonuniform_scaling(&v(s))
            }
        }
    }
}

/// A channel's sampler, `dim` values per key (x 3 for CUBICSPLINE).
pub(super) fn read_track(
    channel: &gltf::animation::Channel,
    dim: usize,
    buffers: &[&[u8]],
) -> Result<Track, String> {
    let sampler = channel.sampler();
    let what = format!(
        "animation {} channel {} ({:?})",
        channel.animation().index(),
        channel.index(),
        channel.target().property()
    );
    let input = sampler.input();
    if !matches!(input.dimensions(), Dimensions::Scalar) || input.data_type() != DataType::F32 {
        return Err(format!("{what}: keyframe times must be float scalars"));
    }
    let times: Vec<f32> = read_components(&input, buffers)
        .map_err(|e| format!("{what} times: {e}"))?
        .into_iter()
        .map(|t| t as f32)
        .collect();
    if times.is_empty() {
        return Err(format!("{what} has no keyframes"));
    }
    if times.iter().any(|t| !t.is_finite()) {
        return Err(format!("{what}: a keyframe time is not finite"));
    }
    if let Some(i) = times.windows(2).position(|w| w[1] <= w[0]) {
        return Err(format!(
            "{what}: keyframe times must increase, but key {} is at {} s and key {} at {} s",
            i,
            times[i],
            i + 1,
            times[i + 1]
        ));
    }
    let output = sampler.output();
    let values: Vec<f32> = read_components(&output, buffers)
        .map_err(|e| format!("{what} values: {e}"))?
        .into_iter()
        .map(|v| v as f32)
        .collect();
    let interpolation = sampler.interpolation();
    let per_key = if interpolation == Interpolation::CubicSpline {
        3 * dim
    } else {
        dim
    };
    if values.len() != times.len() * per_key {
        return Err(format!(
            "{what}: {} values for {} keyframes of {dim} (expected {})",
            values.len(),
            times.len(),
            times.len() * per_key
        ));
    }
    if values.iter().any(|v| !v.is_finite()) {
        return Err(format!("{what}: a value is not finite"));
    }
    Ok(Track {
        times,
        values,
        dim,
        interpolation,
        rotation: channel.target().property() == Property::Rotation,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: &[f32], b: &[f32]) -> bool {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-5)
    }

    #[test]
    fn step_and_cubic_spline_follow_the_gltf_spec() {
        let step = Track {
            times: vec![0.0, 1.0],
            values: vec![1.0, 3.0],
            dim: 1,
            interpolation: Interpolation::Step,
            rotation: false,
        };
        let mut out = [0.0_f32];
        step.sample(0.99, &mut out);
        assert!((out[0] - 1.0).abs() < 1e-7);
        step.sample(1.0, &mut out);
        assert!((out[0] - 3.0).abs() < 1e-7);
        step.sample(-5.0, &mut out);
        assert!((out[0] - 1.0).abs() < 1e-7, "held before the first key");
        // Hermite with value 0 -> 1 and zero tangents at s = 0.5 is 0.5; with out-tangent 2 at
        // the first key (dt = 2): 0.5 + h10 * dt * 2 = 0.5 + 0.125 * 4 = 1.0.
        let cubic = |b0: f32| Track {
            times: vec![0.0, 2.0],
            values: vec![0.0, 0.0, b0, 0.0, 1.0, 0.0],
            dim: 1,
            interpolation: Interpolation::CubicSpline,
            rotation: false,
        };
        cubic(0.0).sample(1.0, &mut out);
        assert!((out[0] - 0.5).abs() < 1e-6, "{}", out[0]);
        cubic(2.0).sample(1.0, &mut out);
        assert!((out[0] - 1.0).abs() < 1e-6, "{}", out[0]);
        // Rotation LINEAR is slerp on the short arc: halfway between identity and -identity's
        // neighbour (90 degrees about z, stored with negative w) is 45 degrees about z.
        let h = std::f32::consts::FRAC_1_SQRT_2;
        let rot = Track {
            times: vec![0.0, 1.0],
            values: vec![0.0, 0.0, 0.0, 1.0, 0.0, 0.0, -h, -h],
            dim: 4,
            interpolation: Interpolation::Linear,
            rotation: true,
        };
        let mut q = [0.0_f32; 4];
        rot.sample(0.5, &mut q);
        let half = (std::f32::consts::PI / 8.0).sin_cos();
        assert!(close(&q, &[0.0, 0.0, half.0, half.1]), "{q:?}");
    }
}
