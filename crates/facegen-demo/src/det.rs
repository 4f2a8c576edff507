//! Deterministic arithmetic: `exp`, `ln`, `pow` and `sin`/`cos` from `+ - * /` and bit
//! manipulation only, so that results do not depend on the platform's libm (whose last bits
//! differ between systems); a splitmix64 noise generator; and the small shaping, vector and
//! quaternion helpers the rig is built from, all made of the same exact operations.

use std::f64::consts::{LOG2_E, SQRT_2, TAU};

const LN2_HI: f64 = 6.931_471_803_691_238e-1;
const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;

pub(crate) fn exp(x: f64) -> f64 {
    if x < -708.0 {
        return 0.0;
    }
    let x = x.min(709.0);
    let k = (x * LOG2_E).round();
    let r = (x - k * LN2_HI) - k * LN2_LO;
    let mut s = 1.0;
    for n in (1..=14).rev() {
        s = 1.0 + s * r / f64::from(n);
    }
    s * f64::from_bits(((k as i64 + 1023) as u64) << 52)
}

/// Natural logarithm of a positive, normal `x` (`-inf` for `x <= 0`).
pub(crate) fn ln(x: f64) -> f64 {
    if x <= 0.0 {
        return f64::NEG_INFINITY;
    }
    let bits = x.to_bits();
    let mut e = ((bits >> 52) & 0x7ff).cast_signed() - 1023;
    let mut m = f64::from_bits((bits & 0x000f_ffff_ffff_ffff) | 0x3ff0_0000_0000_0000);
    if m > SQRT_2 {
        m *= 0.5;
        e += 1;
    }
    let s = (m - 1.0) / (m + 1.0);
    let s2 = s * s;
    let mut p = 0.0;
    for k in (0..14).rev() {
        p = 1.0 / f64::from(2 * k + 1) + s2 * p;
    }
    let e = e as f64;
    e * LN2_HI + (e * LN2_LO + 2.0 * s * p)
}

/// `x^e` for `x > 0`, 0 for `x <= 0`.
pub(crate) fn pow(x: f64, e: f64) -> f64 {
    if x <= 0.0 { 0.0 } else { exp(e * ln(x)) }
}

/// `(sin, cos)` of `turns * 2 pi`; exact 0 and 1 at whole turns.
pub(crate) fn sin_cos_turns(turns: f64) -> (f64, f64) {
    let r = turns - turns.round();
    let q = (r * 4.0).round();
    let a = (r - q * 0.25) * TAU;
    let a2 = a * a;
    let (mut s, mut c) = (1.0, 1.0);
    for n in (1..=9).rev() {
        let n = f64::from(n);
        s = 1.0 - s * a2 / ((2.0 * n) * (2.0 * n + 1.0));
        c = 1.0 - c * a2 / ((2.0 * n - 1.0) * (2.0 * n));
    }
    let s = a * s;
    match q as i32 {
        1 => (c, -s),
        2 | -2 => (-s, -c),
        -1 => (-c, s),
        _ => (s, c),
    }
}

/// `(sin, cos)` of an angle in radians.
pub(crate) fn sin_cos(radians: f64) -> (f64, f64) {
    sin_cos_turns(radians / TAU)
}

/// splitmix64 (Steele, Lea & Flood 2014): tiny, fast, and the same on every platform.
pub(crate) struct SplitMix64(pub(crate) u64);

impl SplitMix64 {
    pub(crate) fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in (0, 1), never 0.
    pub(crate) fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) * (1.0 / 9_007_199_254_740_992.0)
    }

    /// Standard normal by Box-Muller (one value per call, the cosine branch).
    pub(crate) fn gaussian(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * ln(u1)).sqrt() * sin_cos_turns(u2).1
    }
}

pub(crate) fn smoothstep(e0: f64, e1: f64, x: f64) -> f64 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Unnormalised 2D Gaussian bump `exp(-(dx/sx)^2 - (dy/sy)^2)`.
pub(crate) fn g(dx: f64, sx: f64, dy: f64, sy: f64) -> f64 {
    exp(-(dx / sx) * (dx / sx) - (dy / sy) * (dy / sy))
}

pub(crate) fn g1(d: f64, s: f64) -> f64 {
    exp(-(d / s) * (d / s))
}

/// Compact bump `(1 - (d/w)^2)^2` for `|d| < w`, else 0.
pub(crate) fn bump(d: f64, w: f64) -> f64 {
    let t = d / w;
    if t.abs() >= 1.0 {
        0.0
    } else {
        (1.0 - t * t) * (1.0 - t * t)
    }
}

/// Cubic Hermite interpolation through `(x, y)` knots (ascending x, Catmull-Rom tangents),
/// constant beyond the ends.
pub(crate) fn spline(knots: &[(f64, f64)], x: f64) -> f64 {
    let n = knots.len();
    if x <= knots[0].0 {
        return knots[0].1;
    }
    if x >= knots[n - 1].0 {
        return knots[n - 1].1;
    }
    let i = knots.iter().position(|k| k.0 > x).unwrap_or(n - 1) - 1;
    let slope = |j: usize| {
        let (a, b) = (knots[j.saturating_sub(1)], knots[(j + 1).min(n - 1)]);
        (b.1 - a.1) / (b.0 - a.0)
    };
    let ((x0, y0), (x1, y1)) = (knots[i], knots[i + 1]);
    let h = x1 - x0;
    let t = (x - x0) / h;
    let (t2, t3) = (t * t, t * t * t);
    (2.0 * t3 - 3.0 * t2 + 1.0) * y0
        + (t3 - 2.0 * t2 + t) * h * slope(i)
        + (-2.0 * t3 + 3.0 * t2) * y1
        + (t3 - t2) * h * slope(i + 1)
}

/// `sqrt(a^2 + b^2)` (not `hypot`, which comes from the platform's libm).
pub(crate) fn norm2(a: f64, b: f64) -> f64 {
    (a * a + b * b).sqrt()
}

pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

pub(crate) fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

pub(crate) fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

pub(crate) fn scale(a: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}

/// Quaternion product `a * b`, both `[x, y, z, w]`.
pub(crate) fn quat_mul(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    let [ax, ay, az, aw] = a;
    let [bx, by, bz, bw] = b;
    [
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ]
}

/// `R - I` of a unit quaternion `[x, y, z, w]`: exactly zero for the identity, so applying an
/// identity pose as `p + (R - I)(p - c)` returns `p` bit for bit.
pub(crate) fn rotation_minus_identity(q: [f64; 4]) -> [[f64; 3]; 3] {
    let [x, y, z, w] = q;
    [
        [
            -2.0 * (y * y + z * z),
            2.0 * (x * y - z * w),
            2.0 * (x * z + y * w),
        ],
        [
            2.0 * (x * y + z * w),
            -2.0 * (x * x + z * z),
            2.0 * (y * z - x * w),
        ],
        [
            2.0 * (x * z - y * w),
            2.0 * (y * z + x * w),
            -2.0 * (x * x + y * y),
        ],
    ]
}

/// `[x, y, z, w]` of `R_y(yaw) R_x(pitch) R_z(roll)`, angles in degrees.
pub(crate) fn quat_from_degrees(yaw: f64, pitch: f64, roll: f64) -> [f64; 4] {
    let half = |deg: f64| sin_cos_turns(deg / 720.0);
    let (sy, cy) = half(yaw);
    let (sp, cp) = half(pitch);
    let (sr, cr) = half(roll);
    quat_mul(
        quat_mul([0.0, sy, 0.0, cy], [sp, 0.0, 0.0, cp]),
        [0.0, 0.0, sr, cr],
    )
}

/// Rotation about the x axis through `pivot` by `radians` (positive moves +z toward -y).
pub(crate) fn rotate_x(p: [f64; 3], pivot: [f64; 3], radians: f64) -> [f64; 3] {
    let (s, c) = sin_cos(radians);
    let d = sub(p, pivot);
    [
        p[0],
        pivot[1] + c * d[1] - s * d[2],
        pivot[2] + s * d[1] + c * d[2],
    ]
}

#[cfg(test)]
mod tests {
    #[test]
    fn agree_with_std_within_1e_14() {
        for i in -400..=400 {
            let x = f64::from(i) * 0.037;
            assert!((super::exp(x) - x.exp()).abs() <= 1e-14 * x.exp());
            let y = f64::from(i + 401) * 0.013;
            assert!((super::ln(y) - y.ln()).abs() <= 1e-14);
            let (s, c) = super::sin_cos(x);
            assert!((s - x.sin()).abs() <= 1e-14 && (c - x.cos()).abs() <= 1e-14);
        }
        assert_eq!(super::sin_cos_turns(1.0), (0.0, 1.0));
        assert!((std::f64::consts::LN_2 - super::ln(2.0)).abs() <= 1e-16);
    }
}
