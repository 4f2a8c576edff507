//! Built-in demo data: a procedural face rig that bakes a small tracked-looking dataset.
//!
//! The rig is a closed head mesh (skull, forehead, brow ridge, eye sockets with eyelids and
//! separate eyeballs, nose, lips with a mouth line, cheeks, chin, jaw line, ears, neck stub) built
//! from a latitude/longitude-style grid whose columns and rows are packed densely over the face,
//! plus 18 expression channels: smooth displacement fields (blendshapes) in centimetres.
//! Three persons ([`DEMO_PERSONS`]) with their own neutral geometry, timing, amplitude, asymmetry
//! and head motion perform three smile types ([`DEMO_EXPRESSIONS`], after Lee & Samaras).
//!
//! Units and frames: centimetres; local (head) frame = world frame at the first frame of every
//! sequence: y up, the face looks along +z, the person's left is +x (so `_l` channels act on
//! +x), the head is about 20 cm tall (chin near y = -9.5, crown at y = 11.2) above a neck stub
//! down to y = -15. Faces wind counter-clockwise seen from outside.
//!
//! Each sequence runs neutral -> apex -> neutral over `tau` in [0, 1]: channel `c` has weight
//! `w_c(tau) = a_c min(s((tau - l) / o)^e, s((1 - tau) / (1 - t_2))^{1/e})` with `s` the
//! smoothstep, onset `o`, lag `l` (eye and brow channels start later than the mouth), ease `e`
//! and `t_2 = l + o + apex`. Head motion is a rotation about the neck pivot
//! [`DEMO_NECK_PIVOT_CM`] `c` plus a small translation `t`, applied in world coordinates:
//! `x_world = R (x_local - c) + c + t` with `R = R_y(yaw) R_x(pitch) R_z(roll)` (positive pitch
//! looks down, positive yaw turns the face toward +x, positive roll lifts the person's left
//! side). Weights and pose are exactly zero and identity at the first and the last frame, so
//! every sequence starts and ends at the person's neutral face, bit for bit.
//!
//! Results are bit-identical across runs and platforms: the rig uses only IEEE-exact operations
//! (`+ - * /`, `sqrt`, rounding) and its own `exp`, `ln` and `sin`/`cos` (module `det`) instead of
//! the platform's libm, iterates in fixed order and runs on one thread.
//!
//! Size: 2,278 vertices (2,130 skin, 74 per eyeball), 2,352 faces (2,192 quads, 160
//! triangles); 32, 36 and 40 frames for alice, bruno and chen (324 frames in all), so the nine
//! sequences as float32 npy files (frames x vertices x 3 x 4 bytes, plus a 128-byte header
//! each) total 8,858,016 bytes (8.9 MB).

use std::f64::consts::PI;
use std::path::PathBuf;

use crate::dataset::{Dataset, Frames, Sequence};
use crate::mesh::Topology;

/// Person labels, in dataset order.
pub const DEMO_PERSONS: [&str; 3] = ["alice", "bruno", "chen"];
/// Expression labels, in dataset order (the paper's three smile types).
pub const DEMO_EXPRESSIONS: [&str; 3] = ["soft_affection", "coy_flirtation", "devious_smirk"];
/// The point the head rotates about (centimetres, local = world frame), low in the neck.
pub const DEMO_NECK_PIVOT_CM: [f32; 3] = [0.0, -10.0, -3.0];
/// Frame rate of every demo sequence.
pub const DEMO_FPS: f32 = 30.0;

/// What to bake.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DemoConfig {
    /// Standard deviation of Gaussian tracking noise added to every coordinate, centimetres
    /// (0, negative or NaN: none).
    pub noise_cm: f32,
    /// Seed of the noise generator (the rig itself has no randomness).
    pub seed: u64,
}

impl Default for DemoConfig {
    fn default() -> Self {
        Self {
            noise_cm: 0.0,
            seed: 0x5eed_face,
        }
    }
}

/// A head pose, `world_from_local`: `x_world = R (x_local - c) + c + t` with `c` the neck pivot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DemoPose {
    /// Unit quaternion of `R`, `[x, y, z, w]`.
    pub rotation_xyzw: [f32; 4],
    /// `t`, centimetres.
    pub translation_cm: [f32; 3],
}

/// Ground truth of one demo sequence (same order as [`demo_dataset`]'s sequences).
#[derive(Clone, Debug, PartialEq)]
pub struct DemoTruth {
    pub person: &'static str,
    pub expression: &'static str,
    /// The pivot `c` of every pose, centimetres.
    pub pivot_cm: [f32; 3],
    /// Head pose per frame (identity at the first and the last frame).
    pub poses: Vec<DemoPose>,
    /// The person's neutral face, local frame, `3 * vertex_count` floats: equal to the first and
    /// last frame of the (noise-free) sequence.
    pub neutral: Vec<f32>,
}

impl DemoTruth {
    /// Maps a local (head-frame) point to world coordinates at frame `t`.
    #[must_use]
    pub fn world_from_local(&self, t: usize, local: [f32; 3]) -> [f32; 3] {
        let (r, c, tr) = self.pose_parts(t);
        let d = [0, 1, 2].map(|k| f64::from(local[k]) - c[k]);
        [0, 1, 2].map(|i| (dot(r[i], d) + c[i] + tr[i]) as f32)
    }

    /// Maps a world point at frame `t` back to the local (head) frame.
    #[must_use]
    pub fn local_from_world(&self, t: usize, world: [f32; 3]) -> [f32; 3] {
        let (r, c, tr) = self.pose_parts(t);
        let d = [0, 1, 2].map(|k| f64::from(world[k]) - c[k] - tr[k]);
        [0, 1, 2].map(|i| (r[0][i] * d[0] + r[1][i] * d[1] + r[2][i] * d[2] + c[i]) as f32)
    }

    fn pose_parts(&self, t: usize) -> ([[f64; 3]; 3], [f64; 3], [f64; 3]) {
        let pose = &self.poses[t];
        let q = pose.rotation_xyzw.map(f64::from);
        let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
        let m = rotation_minus_identity(q.map(|v| v / n));
        let r = [0, 1, 2].map(|i| [0, 1, 2].map(|k| m[i][k] + if i == k { 1.0 } else { 0.0 }));
        (
            r,
            self.pivot_cm.map(f64::from),
            pose.translation_cm.map(f64::from),
        )
    }
}

/// The demo dataset: 3 persons x 3 smile types, persons then expressions in the order of
/// [`DEMO_PERSONS`] and [`DEMO_EXPRESSIONS`], world coordinates, centimetres, 30 fps, with
/// `config.noise_cm` of Gaussian noise per coordinate. Deterministic: equal configs give
/// bit-identical datasets.
#[must_use]
pub fn demo_dataset(config: &DemoConfig) -> Dataset {
    let (topology, baked) = bake();
    let mut sequences: Vec<Sequence> = baked.into_iter().map(|(s, _)| s).collect();
    if config.noise_cm > 0.0 {
        let mut rng = SplitMix64(config.seed);
        let sigma = f64::from(config.noise_cm);
        for s in &mut sequences {
            for p in &mut s.frames.positions {
                *p = (f64::from(*p) + sigma * rng.gaussian()) as f32;
            }
        }
    }
    Dataset {
        root: PathBuf::from("<demo>"),
        topology,
        sequences,
    }
}

/// Ground truth of [`demo_dataset`]: per sequence the head pose per frame and the person's
/// neutral geometry. Nothing in `config` changes it today (the truth is noise-free and the rig
/// has no randomness); it takes the config so that callers pass the same one to both.
#[must_use]
pub fn demo_ground_truth(config: &DemoConfig) -> Vec<DemoTruth> {
    let _ = config;
    bake().1.into_iter().map(|(_, t)| t).collect()
}

// ---------------------------------------------------------------------------------------------
// Deterministic arithmetic

/// `exp`, `ln`, `sin`/`cos` from `+ - * /` and bit manipulation only, so that results do not
/// depend on the platform's libm (whose last bits differ between systems).
mod det {
    use std::f64::consts::{LOG2_E, SQRT_2, TAU};

    const LN2_HI: f64 = 6.931_471_803_691_238e-1;
    const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;

    pub fn exp(x: f64) -> f64 {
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
    pub fn ln(x: f64) -> f64 {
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
    pub fn pow(x: f64, e: f64) -> f64 {
        if x <= 0.0 { 0.0 } else { exp(e * ln(x)) }
    }

    /// `(sin, cos)` of `turns * 2 pi`; exact 0 and 1 at whole turns.
    pub fn sin_cos_turns(turns: f64) -> (f64, f64) {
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
    pub fn sin_cos(radians: f64) -> (f64, f64) {
        sin_cos_turns(radians / TAU)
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
}

/// splitmix64 (Steele, Lea & Flood 2014): tiny, fast, and the same on every platform.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in (0, 1), never 0.
    fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) * (1.0 / 9_007_199_254_740_992.0)
    }

    /// Standard normal by Box-Muller (one value per call, the cosine branch).
    fn gaussian(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * det::ln(u1)).sqrt() * det::sin_cos_turns(u2).1
    }
}

fn smoothstep(e0: f64, e1: f64, x: f64) -> f64 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Unnormalised 2D Gaussian bump `exp(-(dx/sx)^2 - (dy/sy)^2)`.
fn g(dx: f64, sx: f64, dy: f64, sy: f64) -> f64 {
    det::exp(-(dx / sx) * (dx / sx) - (dy / sy) * (dy / sy))
}

fn g1(d: f64, s: f64) -> f64 {
    det::exp(-(d / s) * (d / s))
}

/// Compact bump `(1 - (d/w)^2)^2` for `|d| < w`, else 0.
fn bump(d: f64, w: f64) -> f64 {
    let t = d / w;
    if t.abs() >= 1.0 {
        0.0
    } else {
        (1.0 - t * t) * (1.0 - t * t)
    }
}

/// Cubic Hermite interpolation through `(x, y)` knots (ascending x, Catmull-Rom tangents),
/// constant beyond the ends.
fn spline(knots: &[(f64, f64)], x: f64) -> f64 {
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
fn norm2(a: f64, b: f64) -> f64 {
    (a * a + b * b).sqrt()
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn scale(a: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}

/// Quaternion product `a * b`, both `[x, y, z, w]`.
fn quat_mul(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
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
fn rotation_minus_identity(q: [f64; 4]) -> [[f64; 3]; 3] {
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
fn quat_from_degrees(yaw: f64, pitch: f64, roll: f64) -> [f64; 4] {
    let half = |deg: f64| det::sin_cos_turns(deg / 720.0);
    let (sy, cy) = half(yaw);
    let (sp, cp) = half(pitch);
    let (sr, cr) = half(roll);
    quat_mul(
        quat_mul([0.0, sy, 0.0, cy], [sp, 0.0, 0.0, cp]),
        [0.0, 0.0, sr, cr],
    )
}

/// Rotation about the x axis through `pivot` by `radians` (positive moves +z toward -y).
fn rotate_x(p: [f64; 3], pivot: [f64; 3], radians: f64) -> [f64; 3] {
    let (s, c) = det::sin_cos(radians);
    let d = sub(p, pivot);
    [
        p[0],
        pivot[1] + c * d[1] - s * d[2],
        pivot[2] + s * d[1] + c * d[2],
    ]
}

// ---------------------------------------------------------------------------------------------
// The head mesh

/// Height of the eye centres and of the mouth line (the same for every person, so that the
/// grid rows placed at these heights suit everyone).
const Y_EYE: f64 = 1.5;
const Y_MOUTH: f64 = -5.0;
/// Centre height and vertical semi-axis of the ellipsoid the skull follows above the eyes.
const SKULL_Y: f64 = 1.5;
const SKULL_RY: f64 = 9.7;
/// Height of the neck's top ring, where the under-jaw surface starts.
const NECK_TOP_Y: f64 = -11.6;
/// Grid columns (longitudes), an even number so that one column runs down the face's middle.
const COLUMNS: usize = 56;
const NECK_ROWS_Y: [f64; 2] = [-15.0, -13.2];
/// Bezier parameters of the rows between the neck top (0) and the jaw line (1, the first face
/// row).
const UNDER_JAW_ROWS_Q: [f64; 3] = [0.0, 0.4, 0.75];
/// Face rows by their height at the front of a reference face; placed at the lips' margins
/// and the mouth line (-5.25, -5.0, -4.75), the nose, the eyelids and the eye opening (0.7 to
/// 2.3) and the brow.
const FACE_ROWS_Y: [f64; 29] = [
    -9.4, -8.7, -8.0, -7.3, -6.7, -6.15, -5.65, -5.25, -5.0, -4.75, -4.35, -3.9, -3.45, -2.95,
    -2.45, -1.95, -1.35, -0.7, -0.05, 0.7, 1.15, 1.5, 1.85, 2.3, 2.85, 3.45, 4.1, 4.9, 5.8,
];
/// First of the five face rows around the eyes (lower lid, lower margin, middle, upper margin,
/// upper lid).
const EYE_ROWS_FIRST: usize = 19;
/// Reference chin height (first face row) and the height below which the rows follow the jaw
/// line, which climbs from the chin toward the nape.
const REF_CHIN_Y: f64 = -9.4;
const LOWER_LIP_ROW_Y: f64 = -5.65;
const JAW_BLEND_TOP_Y: f64 = -0.7;
const NAPE_Y: f64 = -4.6;
/// Latitudes (degrees) of the skull cap rows above the face rows, toward the crown pole.
const CAP_ROWS_DEG: [f64; 4] = [39.0, 52.0, 65.0, 78.0];
/// Eyeball: radius, lid thickness over it, depth of the eyeball front behind the base surface,
/// half width and heights of the eye opening, upward tilt of its outer corner.
const EYE_RADIUS: f64 = 1.25;
const LID_THICKNESS: f64 = 0.14;
const EYE_INSET: f64 = 0.7;
const EYE_HALF_WIDTH: f64 = 1.35;
const EYE_OPEN_UP: f64 = 0.55;
const EYE_OPEN_DOWN: f64 = 0.42;
const EYE_TILT: f64 = 0.08;
/// Height of the upper-lid crease above the eye centre.
const LID_CREASE: f64 = 1.05;
const EYE_SEGMENTS: usize = 12;
/// Polar angles (radians from the front pole) of the eyeball's rings, dense over the part the
/// eye opening shows.
const EYE_RINGS: [f64; 6] = [0.25, 0.5, 0.75, 1.0, 1.35, 2.0];

/// The grid's row kinds, bottom to top.
#[derive(Clone, Copy, Debug)]
enum Row {
    Neck(f64),
    UnderJaw(f64),
    /// Index into [`FACE_ROWS_Y`].
    Face(usize),
    Cap(f64),
}

fn rows() -> Vec<Row> {
    let mut rows: Vec<Row> = NECK_ROWS_Y.iter().map(|&y| Row::Neck(y)).collect();
    rows.extend(UNDER_JAW_ROWS_Q.iter().map(|&q| Row::UnderJaw(q)));
    rows.extend((0..FACE_ROWS_Y.len()).map(Row::Face));
    rows.extend(CAP_ROWS_DEG.iter().map(|&d| Row::Cap(d * PI / 180.0)));
    rows
}

/// Column longitudes (radians, 0 = front, positive toward +x), `COLUMNS` of them from -pi,
/// spaced by the inverse of a density that is about five times higher over the face than at
/// the back of the head, with a bump at the ears; symmetric, with a column at 0.
fn column_angles() -> Vec<f64> {
    const STEPS: usize = 2048;
    let density = |t: f64| {
        let u = t / 0.7;
        0.6 + 2.4 / (1.0 + u * u * u * u) + 0.9 * g1(t - 1.62, 0.25)
    };
    let mut cumulative = vec![0.0; STEPS + 1];
    for i in 0..STEPS {
        let (a, b) = (
            PI * i as f64 / STEPS as f64,
            PI * (i + 1) as f64 / STEPS as f64,
        );
        cumulative[i + 1] = cumulative[i] + 0.5 * (density(a) + density(b)) * (b - a);
    }
    let half = COLUMNS / 2;
    let total = cumulative[STEPS];
    let mut positive = vec![0.0; half + 1];
    let mut i = 0;
    for (m, theta) in positive.iter_mut().enumerate().skip(1) {
        let target = total * m as f64 / half as f64;
        while i + 1 < STEPS && cumulative[i + 1] < target {
            i += 1;
        }
        let f = ((target - cumulative[i]) / (cumulative[i + 1] - cumulative[i])).clamp(0.0, 1.0);
        *theta = PI * (i as f64 + f) / STEPS as f64;
    }
    positive[half] = PI;
    (0..COLUMNS)
        .map(|j| {
            if j < half {
                -positive[half - j]
            } else {
                positive[j - half]
            }
        })
        .collect()
}

/// A person's neutral shape: smooth shape modes, each about -1.5 to 1.5.
#[derive(Clone, Copy, Debug)]
struct Shape {
    /// Face and head width.
    width: f64,
    /// Jaw width.
    jaw: f64,
    /// Chin length (positive: longer, lower chin).
    chin: f64,
    /// Nose size (height and width).
    nose: f64,
    /// Lip fullness.
    lips: f64,
    /// Eye spacing.
    eyes: f64,
    /// Mouth width.
    mouth: f64,
    /// Brow ridge height.
    brow: f64,
}

/// Geometry derived from a [`Shape`].
struct Rig {
    shape: Shape,
    eye_x: f64,
    mouth_half_width: f64,
    chin_y: f64,
    nose_height: f64,
    nose_width: f64,
    lips: f64,
    /// Eyeball centres, left (+x) then right.
    eye_centers: [[f64; 3]; 2],
}

impl Rig {
    fn new(shape: Shape) -> Self {
        let mut rig = Self {
            shape,
            eye_x: 3.15 + 0.15 * shape.eyes,
            mouth_half_width: 2.45 + 0.15 * shape.mouth,
            chin_y: REF_CHIN_Y - 0.3 * shape.chin,
            nose_height: 1.0 + 0.2 * shape.nose,
            nose_width: 1.0 + 0.12 * shape.nose,
            lips: 1.0 + 0.3 * shape.lips,
            eye_centers: [[0.0; 3]; 2],
        };
        // Eyeball centre: behind the base surface at (eye_x, Y_EYE) by the inset and a radius.
        let (mut lo, mut hi) = (0.0, 1.3);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            let x = rig.base_radius(mid, Y_EYE) * det::sin_cos(mid).0;
            if x < rig.eye_x {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let theta = 0.5 * (lo + hi);
        let z = rig.base_radius(theta, Y_EYE) * det::sin_cos(theta).1 - EYE_INSET - EYE_RADIUS;
        rig.eye_centers = [[rig.eye_x, Y_EYE, z], [-rig.eye_x, Y_EYE, z]];
        rig
    }

    /// Half width, front depth and back depth of the head's horizontal section at height `y`:
    /// splines through measured-looking knots up to the eyes, continued through samples of
    /// the skull ellipsoid (so that the join is smooth), the ellipsoid itself from the brow up.
    fn section(&self, y: f64) -> (f64, f64, f64) {
        /// `(y, half width, front depth, back depth)` below the skull ellipsoid's centre.
        const LOWER: [(f64, f64, f64, f64); 8] = [
            (-11.0, 4.2, 7.5, 6.6),
            (-9.5, 4.6, 7.9, 6.7),
            (-8.0, 5.5, 8.3, 6.8),
            (-6.0, 6.25, 8.7, 7.0),
            (-4.0, 6.8, 8.85, 7.65),
            (-2.0, 7.2, 8.95, 8.55),
            (-0.25, 7.5, 9.0, 9.4),
            (0.75, 7.58, 9.0, 9.85),
        ];
        const SKULL: (f64, f64, f64) = (7.6, 9.0, 10.0);
        const JOIN_Y: f64 = 3.5;
        let ellipsoid = |y: f64| {
            let t = ((y - SKULL_Y) / SKULL_RY).clamp(-1.0, 1.0);
            (1.0 - t * t).max(0.0).sqrt()
        };
        let (a, f, b) = if y > JOIN_Y {
            let k = ellipsoid(y);
            (SKULL.0 * k, SKULL.1 * k, SKULL.2 * k)
        } else {
            let mut knots = [[(0.0, 0.0); 11]; 3];
            for (i, &(ky, ka, kf, kb)) in LOWER.iter().enumerate() {
                knots[0][i] = (ky, ka);
                knots[1][i] = (ky, kf);
                knots[2][i] = (ky, kb);
            }
            for (i, ky) in [SKULL_Y + 0.5, SKULL_Y + 2.0, SKULL_Y + 3.0]
                .into_iter()
                .enumerate()
            {
                let k = ellipsoid(ky);
                knots[0][8 + i] = (ky, SKULL.0 * k);
                knots[1][8 + i] = (ky, SKULL.1 * k);
                knots[2][8 + i] = (ky, SKULL.2 * k);
            }
            (
                spline(&knots[0], y),
                spline(&knots[1], y),
                spline(&knots[2], y),
            )
        };
        let s = &self.shape;
        let a = a * (1.0 + 0.045 * s.width) * (1.0 + 0.07 * s.jaw * smoothstep(-3.0, -8.0, y));
        (a, f, b)
    }

    /// Horizontal distance from the vertical axis to the base (featureless) head surface at
    /// longitude `theta`, height `y`: a superellipse, flatter over the face.
    fn base_radius(&self, theta: f64, y: f64) -> f64 {
        let (a, front, back) = self.section(y);
        let (s, c) = det::sin_cos(theta);
        let p = 2.0 + 0.3 * smoothstep(0.0, 0.6, c);
        let b = if c >= 0.0 { front } else { back };
        let sum = det::pow((s / a).abs(), p) + det::pow((c / b).abs(), p);
        det::pow(sum, -1.0 / p)
    }

    /// Height of the jaw line at longitude `theta`: the chin at the front, climbing past the
    /// jaw angle to the nape.
    fn jaw_y(&self, theta: f64) -> f64 {
        self.chin_y + (NAPE_Y - self.chin_y) * smoothstep(0.3, PI, theta.abs())
    }

    /// Height of a face row (given by its reference front height) at longitude `theta`.
    fn face_row_y(&self, row_y: f64, theta: f64) -> f64 {
        if row_y >= JAW_BLEND_TOP_Y {
            return row_y;
        }
        // This person's chin length stretches the rows below the lower lip.
        let front = if row_y < LOWER_LIP_ROW_Y {
            LOWER_LIP_ROW_Y
                + (row_y - LOWER_LIP_ROW_Y) * (self.chin_y - LOWER_LIP_ROW_Y)
                    / (REF_CHIN_Y - LOWER_LIP_ROW_Y)
        } else {
            row_y
        };
        let jaw = self.jaw_y(theta);
        jaw + (front - self.chin_y) * (JAW_BLEND_TOP_Y - jaw) / (JAW_BLEND_TOP_Y - self.chin_y)
    }

    fn neck_point(&self, theta: f64, y: f64) -> [f64; 3] {
        let (s, c) = det::sin_cos(theta);
        let a = 5.0 * (1.0 + 0.03 * self.shape.width);
        let b = if c >= 0.0 { 3.7 } else { 6.7 };
        let r = 1.0 / ((s / a) * (s / a) + (c / b) * (c / b)).sqrt();
        [r * s, y, r * c]
    }

    /// The vertex of face row `k` at longitude `theta`. The five rows around the eyes are moved
    /// onto the eye opening's shape: the lid rows just outside its margins, the margin rows on
    /// them and the middle row between, and the last three are pushed behind the eyeball.
    fn face_point(&self, theta: f64, k: usize) -> [f64; 3] {
        let y = self.face_row_y(FACE_ROWS_Y[k], theta);
        let Some(role) = k.checked_sub(EYE_ROWS_FIRST).filter(|&r| r < 5) else {
            return self.skin_point(theta, y);
        };
        let estimate = self.skin_point(theta, y);
        let (side, eye) = if estimate[0] >= 0.0 {
            (1.0, 0)
        } else {
            (-1.0, 1)
        };
        let u = (side * estimate[0] - self.eye_x) / EYE_HALF_WIDTH;
        let (up, lo) = eye_opening(u);
        let target = Y_EYE
            + EYE_TILT * u.clamp(-1.0, 1.0)
            + [lo - 0.2, lo, 0.5 * (up + lo), up, up + 0.2][role];
        let front = smoothstep(0.05, 0.45, det::sin_cos(theta).1);
        let warp = front * smoothstep(1.6, 1.0, u.abs());
        let mut p = self.skin_point(theta, y + warp * (target - y));
        if (1..=3).contains(&role) {
            let open = front * smoothstep(0.0, 0.3, up - lo);
            let (dx, dy) = (side * p[0] - self.eye_x, p[1] - Y_EYE);
            let center_z = self.eye_centers[eye][2];
            let z = if role == 2 {
                center_z - 0.25
            } else {
                eyeball_z(dx, dy, center_z) - 0.06
            };
            p[2] += open * (z - p[2]);
        }
        p
    }

    /// A skin point of the face or cap at longitude `theta`, height `y`.
    fn skin_point(&self, theta: f64, y: f64) -> [f64; 3] {
        let (s, c) = det::sin_cos(theta);
        let mut r = self.base_radius(theta, y);
        // Ears: raised ovals at the sides with a hollow (the concha) in the middle.
        let arc = (theta.abs() - 1.66) * r;
        let ear = norm2(arc / 1.5, (y + 0.3) / 3.0);
        r += 1.2 * smoothstep(1.0, 0.6, ear) - 0.5 * g(arc + 0.2, 0.6, y + 0.6, 1.0);
        let (x, z_base) = (r * s, r * c);
        let fade = smoothstep(0.05, 0.45, c);
        if fade <= 0.0 {
            return [x, y, z_base];
        }
        let mut z = z_base + fade * self.relief(x, y);
        for (side, center) in [(1.0, self.eye_centers[0]), (-1.0, self.eye_centers[1])] {
            z = eye_skin(side * x - self.eye_x, y - Y_EYE, z, center[2]);
        }
        [x, y, z]
    }

    /// Depth relief of the facial features at `(x, y)`, centimetres along +z.
    fn relief(&self, x: f64, y: f64) -> f64 {
        let ax = x.abs();
        let xc = self.mouth_half_width;
        let brow = 1.0 + 0.3 * self.shape.brow;
        let mut dz = 0.3 * g(x, 4.0, y - 4.6, 2.2); // forehead
        dz += 0.6 * brow * g(ax - 2.9, 2.3, y - 3.35, 0.7); // brow ridge
        dz += 0.2 * g(x, 1.1, y - 3.0, 0.8); // glabella
        dz -= 1.3 * g(ax - self.eye_x, 1.9, y - 1.55, 1.3); // eye socket
        dz -= 0.25 * g(ax - 6.2, 1.2, y - 2.6, 1.6); // temple
        dz += 0.7 * g(ax - 4.5, 1.7, y + 0.4, 1.2); // cheekbone
        dz -= 0.3 * g(ax - 5.0, 1.4, y + 3.3, 1.2); // below the cheekbone
        dz += 0.2 * g(ax - 3.6, 1.5, y + 3.4, 1.4); // cheek
        dz += self.nose(x, y);
        dz -= 0.12 * g1(nasolabial_distance(self, ax, y), 0.45);
        dz += 0.55 * g(x, 3.0, y + 5.2, 2.0); // muzzle
        dz -= 0.1 * g(x, 0.35, y + 4.0, 0.5); // philtrum
        // Lips, the mouth line and the corners.
        let dy = y - mouth_line_y(x, xc);
        let width = det::pow(1.0 - (x / (xc + 0.25)) * (x / (xc + 0.25)), 0.6);
        let lip = if dy >= 0.0 {
            // Upper lip: full to its border, which dips in the middle (Cupid's bow).
            let border = 0.8 - 0.12 * g1(ax - 0.45, 0.35) + 0.08 * g1(x, 0.25);
            0.7 * smoothstep(border + 0.1, border - 0.25, dy) * (0.75 + 0.25 * g1(dy - 0.3, 0.3))
        } else {
            0.8 * smoothstep(-1.1, -0.6, dy) * (0.75 + 0.25 * g1(dy + 0.4, 0.3))
        };
        dz += self.lips * width * lip;
        let line = smoothstep(0.17, 0.06, dy.abs()) * smoothstep(xc + 0.05, xc - 0.45, ax);
        dz -= 1.1 * line;
        dz -= 0.2 * g(ax - xc, 0.35, dy, 0.3); // corners
        dz -= 0.28 * g(x, 1.8, y + 6.55, 0.4); // chin crease
        dz += 0.5 * g(x, 1.6, y - (self.chin_y + 1.2), 1.1); // chin
        dz
    }

    /// Nose: a rounded ridge from the bridge to the tip, the tip's bulb, the alae (wings) with
    /// their creases, the columella.
    fn nose(&self, x: f64, y: f64) -> f64 {
        const HEIGHT: [(f64, f64); 8] = [
            (-3.55, 0.0),
            (-3.15, 0.55),
            (-2.6, 1.75),
            (-2.0, 2.4),
            (-0.9, 1.95),
            (0.5, 1.35),
            (1.7, 0.8),
            (2.9, 0.0),
        ];
        const WIDTH: [(f64, f64); 8] = [
            (-3.55, 1.0),
            (-3.15, 1.0),
            (-2.6, 1.05),
            (-2.0, 1.0),
            (-0.9, 0.85),
            (0.5, 0.75),
            (1.7, 0.8),
            (2.9, 1.0),
        ];
        let (ax, nw) = (x.abs(), self.nose_width);
        let alae = 0.75 * self.nose_height * g(ax - 1.15 * nw, 0.5, y + 2.75, 0.45)
            - 0.2
                * g1(
                    norm2((ax - 1.15 * nw) / 0.5, (y + 2.75) / 0.45) - 1.25,
                    0.25,
                );
        if !(-3.55..=2.9).contains(&y) {
            return alae;
        }
        let h = spline(&HEIGHT, y).max(0.0) * self.nose_height;
        let w = spline(&WIDTH, y) * nw;
        let t = x / w;
        let ridge = 1.0 / (1.0 + t * t * (1.0 + 0.6 * t * t));
        let tip = 0.3 * self.nose_height * g(x, 0.8 * nw, y + 2.05, 0.55);
        h * ridge + tip + alae
    }
}

fn mouth_line_y(x: f64, half_width: f64) -> f64 {
    Y_MOUTH + 0.06 * (x / half_width) * (x / half_width)
}

/// Distance from `(ax, y)` to the nasolabial fold, a segment from the nose wing to beside the
/// mouth corner.
fn nasolabial_distance(rig: &Rig, ax: f64, y: f64) -> f64 {
    let a = [1.55 * rig.nose_width, -2.75];
    let b = [rig.mouth_half_width + 0.45, -5.6];
    let ab = [b[0] - a[0], b[1] - a[1]];
    let ap = [ax - a[0], y - a[1]];
    let t = ((ap[0] * ab[0] + ap[1] * ab[1]) / (ab[0] * ab[0] + ab[1] * ab[1])).clamp(0.0, 1.0);
    let d = [ap[0] - t * ab[0], ap[1] - t * ab[1]];
    (d[0] * d[0] + d[1] * d[1]).sqrt()
}

/// Upper and lower margin of the eye opening at `u = dx / EYE_HALF_WIDTH` (relative to the
/// eye centre, before tilt); both 0 outside `|u| < 1`.
fn eye_opening(u: f64) -> (f64, f64) {
    let k = 1.0 - u * u;
    if k <= 0.0 {
        (0.0, 0.0)
    } else {
        (
            EYE_OPEN_UP * det::pow(k, 0.7),
            -EYE_OPEN_DOWN * det::pow(k, 0.8),
        )
    }
}

/// Depth of the eyeball's front surface at `(dx, dy)` from its axis (its centre plane outside).
fn eyeball_z(dx: f64, dy: f64, center_z: f64) -> f64 {
    center_z
        + (EYE_RADIUS * EYE_RADIUS - dx * dx - dy * dy)
            .max(0.0)
            .sqrt()
}

/// The skin around one eye: the lids hug the eyeball (the opening is cut by the eye rows, see
/// [`Rig::face_point`]).
/// `dx` is lateral (positive away from the nose), `dy` up, both from the eye centre.
fn eye_skin(dx: f64, dy: f64, z: f64, center_z: f64) -> f64 {
    let rho = norm2(dx / 1.75, dy / 1.3);
    if rho >= 1.6 {
        return z;
    }
    let ball = eyeball_z(dx, dy, center_z);
    let mut z = z + smoothstep(1.0, 0.7, rho) * (ball + LID_THICKNESS - z);
    if dx * dx + dy * dy < EYE_RADIUS * EYE_RADIUS {
        // Never let the eyeball poke through the skin outside the opening (smooth maximum).
        let b = ball + 0.06;
        z = 0.5 * (z + b + ((z - b) * (z - b) + 0.0025).sqrt());
    }
    z - 0.1 * g(dx, 1.1, dy - 0.95, 0.18) // upper-lid crease
}

/// What a vertex is, for the expression fields.
#[derive(Clone, Copy, Debug)]
enum Kind {
    /// Skin: cosine of the longitude, and how much of the jaw's motion its row follows.
    Skin { cos_theta: f64, jaw_row: f64 },
    /// The neck and the poles: never moved by an expression.
    Still,
    /// Eyeball vertex, 0 = left (+x), 1 = right.
    Eye(usize),
}

/// A person's neutral head.
struct Head {
    positions: Vec<[f64; 3]>,
    kinds: Vec<Kind>,
}

fn build_head(rig: &Rig) -> Head {
    let thetas = column_angles();
    let mut positions = Vec::new();
    let mut kinds = Vec::new();
    for row in rows() {
        for &theta in &thetas {
            let cos_theta = det::sin_cos(theta).1;
            let (p, kind) = match row {
                Row::Neck(y) => (rig.neck_point(theta, y), Kind::Still),
                Row::UnderJaw(q) => {
                    let p0 = rig.neck_point(theta, NECK_TOP_Y);
                    let p2 = rig.face_point(theta, 0);
                    let p1 = [
                        p0[0] + 0.15 * (p2[0] - p0[0]),
                        p2[1] - 0.35,
                        p0[2] + 0.15 * (p2[2] - p0[2]),
                    ];
                    let p = add(
                        add(
                            scale(p0, (1.0 - q) * (1.0 - q)),
                            scale(p1, 2.0 * q * (1.0 - q)),
                        ),
                        scale(p2, q * q),
                    );
                    let jaw_row = smoothstep(0.0, 1.0, q);
                    (p, Kind::Skin { cos_theta, jaw_row })
                }
                Row::Face(k) => (
                    rig.face_point(theta, k),
                    Kind::Skin {
                        cos_theta,
                        jaw_row: 1.0,
                    },
                ),
                Row::Cap(lat) => (
                    rig.skin_point(theta, SKULL_Y + SKULL_RY * det::sin_cos(lat).0),
                    Kind::Skin {
                        cos_theta,
                        jaw_row: 1.0,
                    },
                ),
            };
            positions.push(p);
            kinds.push(kind);
        }
    }
    positions.push([0.0, NECK_ROWS_Y[0], -1.5]);
    kinds.push(Kind::Still);
    positions.push([0.0, SKULL_Y + SKULL_RY, 0.0]);
    kinds.push(Kind::Still);
    for (eye, center) in rig.eye_centers.iter().enumerate() {
        positions.push(add(*center, [0.0, 0.0, EYE_RADIUS * 1.04]));
        for (k, &polar) in EYE_RINGS.iter().enumerate() {
            let (sa, ca) = det::sin_cos(polar);
            let bulge = if k == 0 { 1.02 } else { 1.0 };
            for m in 0..EYE_SEGMENTS {
                let (sb, cb) = det::sin_cos_turns(m as f64 / EYE_SEGMENTS as f64);
                let d = [sa * cb, sa * sb, ca];
                positions.push(add(*center, scale(d, EYE_RADIUS * bulge)));
            }
        }
        positions.push(add(*center, [0.0, 0.0, -EYE_RADIUS]));
        kinds.extend(std::iter::repeat_n(
            Kind::Eye(eye),
            2 + EYE_RINGS.len() * EYE_SEGMENTS,
        ));
    }
    Head { positions, kinds }
}

/// Faces of the head mesh (the same for every person), counter-clockwise seen from outside.
fn topology() -> Topology {
    let n_rows = rows().len();
    let grid = |r: usize, j: usize| (r * COLUMNS + j % COLUMNS) as u32;
    let neck_center = (n_rows * COLUMNS) as u32;
    let crown = neck_center + 1;
    let mut faces = Vec::new();
    for j in 0..COLUMNS {
        faces.push(vec![neck_center, grid(0, j + 1), grid(0, j)]);
    }
    for r in 0..n_rows - 1 {
        for j in 0..COLUMNS {
            faces.push(vec![
                grid(r, j),
                grid(r, j + 1),
                grid(r + 1, j + 1),
                grid(r + 1, j),
            ]);
        }
    }
    for j in 0..COLUMNS {
        faces.push(vec![grid(n_rows - 1, j), grid(n_rows - 1, j + 1), crown]);
    }
    let per_eye = 2 + EYE_RINGS.len() * EYE_SEGMENTS;
    for eye in 0..2 {
        let front = crown + 1 + (eye * per_eye) as u32;
        let ring = |k: usize, m: usize| front + 1 + (k * EYE_SEGMENTS + m % EYE_SEGMENTS) as u32;
        let back = front + per_eye as u32 - 1;
        for m in 0..EYE_SEGMENTS {
            faces.push(vec![front, ring(0, m), ring(0, m + 1)]);
        }
        for k in 0..EYE_RINGS.len() - 1 {
            for m in 0..EYE_SEGMENTS {
                faces.push(vec![
                    ring(k, m),
                    ring(k + 1, m),
                    ring(k + 1, m + 1),
                    ring(k, m + 1),
                ]);
            }
        }
        for m in 0..EYE_SEGMENTS {
            let k = EYE_RINGS.len() - 1;
            faces.push(vec![ring(k, m + 1), ring(k, m), back]);
        }
    }
    Topology {
        vertex_count: n_rows * COLUMNS + 2 + 2 * per_eye,
        faces,
    }
}

// ---------------------------------------------------------------------------------------------
// Expression channels

/// The rig's blendshape channels; `L` acts on the person's left (+x).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Channel {
    SmileL,
    SmileR,
    CheekRaiseL,
    CheekRaiseR,
    EyeSquintL,
    EyeSquintR,
    LookDown,
    BrowInnerUp,
    BrowDownL,
    BrowDownR,
    LipPressL,
    LipPressR,
    DimpleL,
    DimpleR,
    NoseSneerL,
    NoseSneerR,
    JawOpen,
    Blink,
}

const CHANNELS: [Channel; 18] = [
    Channel::SmileL,
    Channel::SmileR,
    Channel::CheekRaiseL,
    Channel::CheekRaiseR,
    Channel::EyeSquintL,
    Channel::EyeSquintR,
    Channel::LookDown,
    Channel::BrowInnerUp,
    Channel::BrowDownL,
    Channel::BrowDownR,
    Channel::LipPressL,
    Channel::LipPressR,
    Channel::DimpleL,
    Channel::DimpleR,
    Channel::NoseSneerL,
    Channel::NoseSneerR,
    Channel::JawOpen,
    Channel::Blink,
];

impl Channel {
    /// Side sign: +1 left, -1 right, 0 both.
    fn side(self) -> f64 {
        use Channel as C;
        match self {
            C::SmileL
            | C::CheekRaiseL
            | C::EyeSquintL
            | C::BrowDownL
            | C::LipPressL
            | C::DimpleL
            | C::NoseSneerL => 1.0,
            C::SmileR
            | C::CheekRaiseR
            | C::EyeSquintR
            | C::BrowDownR
            | C::LipPressR
            | C::DimpleR
            | C::NoseSneerR => -1.0,
            C::LookDown | C::BrowInnerUp | C::JawOpen | C::Blink => 0.0,
        }
    }

    /// Mouth channels start with the expression; the others lag by the person's lag.
    fn is_mouth(self) -> bool {
        use Channel as C;
        matches!(
            self,
            C::SmileL
                | C::SmileR
                | C::LipPressL
                | C::LipPressR
                | C::DimpleL
                | C::DimpleR
                | C::JawOpen
        )
    }
}

/// Jaw hinge (a line along x in front of the ears) and the opening angle at weight 1.
const JAW_HINGE: [f64; 3] = [0.0, -1.2, -0.5];
const JAW_OPEN_RADIANS: f64 = 0.31;
/// Eyeball rotation at full look-down, and how far the upper lids follow (fraction of a blink).
const LOOK_DOWN_RADIANS: f64 = 0.38;
const LOOK_DOWN_LID: f64 = 0.55;

/// Displacement of every vertex for every channel, `CHANNELS.len()` x vertices.
fn channel_deltas(rig: &Rig, head: &Head) -> Vec<Vec<[f64; 3]>> {
    CHANNELS
        .iter()
        .map(|&channel| {
            head.positions
                .iter()
                .zip(&head.kinds)
                .map(|(&p, &kind)| delta(rig, channel, p, kind))
                .collect()
        })
        .collect()
}

fn delta(rig: &Rig, channel: Channel, p: [f64; 3], kind: Kind) -> [f64; 3] {
    match kind {
        Kind::Still => [0.0; 3],
        Kind::Eye(eye) => {
            if channel == Channel::LookDown {
                let c = rig.eye_centers[eye];
                sub(rotate_x(p, c, LOOK_DOWN_RADIANS), p)
            } else {
                [0.0; 3]
            }
        }
        Kind::Skin { cos_theta, jaw_row } => {
            if channel == Channel::JawOpen {
                let w = jaw_weight(rig, p[0], p[1]) * jaw_row * smoothstep(-0.45, -0.05, cos_theta);
                return scale(sub(rotate_x(p, JAW_HINGE, JAW_OPEN_RADIANS), p), w);
            }
            let fade = smoothstep(-0.2, 0.3, cos_theta);
            if fade <= 0.0 {
                return [0.0; 3];
            }
            scale(skin_delta(rig, channel, p), fade)
        }
    }
}

/// How much of the jaw's rotation a skin point at `(x, y)` follows: all of it below the mouth
/// line, none above, with a transition that widens and climbs toward the hinge at the sides.
fn jaw_weight(rig: &Rig, x: f64, y: f64) -> f64 {
    let xc = rig.mouth_half_width + 0.15;
    let ex = (x.abs() - xc).max(0.0);
    let line = mouth_line_y(x, rig.mouth_half_width) + 0.6 * ex;
    let width = 0.12 + 1.0 * ex;
    smoothstep(width, -width, y - line)
}

fn skin_delta(rig: &Rig, channel: Channel, p: [f64; 3]) -> [f64; 3] {
    use Channel as C;
    let side = channel.side();
    let [x, y, _] = p;
    let xl = if side < 0.0 { -x } else { x }; // x toward the channel's side
    let xc = rig.mouth_half_width;
    let corner = g(xl - xc, 1.0, y - Y_MOUTH - 0.06, 0.85);
    let (dx_eye, dy_eye) = (xl - rig.eye_x, y - Y_EYE);
    let lower_lid = g(dx_eye, 1.3, dy_eye + 0.6, 0.45);
    let d = match channel {
        C::SmileL | C::SmileR => {
            let cheek = g(xl - xc - 0.7, 1.9, y - Y_MOUTH - 1.6, 1.6);
            [
                0.55 * corner + 0.12 * cheek,
                0.8 * corner + 0.35 * cheek,
                -0.4 * corner + 0.3 * cheek,
            ]
        }
        C::CheekRaiseL | C::CheekRaiseR => {
            let cheek = g(xl - 3.9, 1.5, y + 0.7, 1.25);
            add(
                scale([0.06, 0.55, 0.3], cheek),
                scale([0.0, 0.1, 0.05], g(dx_eye, 1.3, dy_eye + 0.65, 0.42)),
            )
        }
        C::EyeSquintL | C::EyeSquintR => {
            let upper_lid = g(dx_eye, 1.3, dy_eye - 0.7, 0.4);
            [
                0.0,
                0.26 * lower_lid - 0.07 * upper_lid,
                0.14 * lower_lid + 0.02 * upper_lid,
            ]
        }
        C::BrowDownL | C::BrowDownR => add(
            scale([-0.15, -0.65, 0.2], g(xl - 2.7, 1.6, y - 3.3, 1.0)),
            scale([-0.1, -0.15, 0.05], g(xl - 1.2, 0.8, y - 2.9, 0.8)),
        ),
        C::LipPressL | C::LipPressR => {
            let dy = y - mouth_line_y(x, xc);
            let w = smoothstep(-0.8, 0.8, xl) * smoothstep(xc + 0.6, xc - 0.2, x.abs());
            add(
                scale([0.0, -0.12, -0.2], w * g1(dy - 0.3, 0.45)),
                scale([0.0, 0.14, -0.24], w * g1(dy + 0.35, 0.5)),
            )
        }
        C::DimpleL | C::DimpleR => add(
            scale(
                [-0.05, 0.0, -0.28],
                g(xl - xc - 0.65, 0.38, y - Y_MOUTH + 0.2, 0.45),
            ),
            scale([0.03, 0.05, -0.1], corner),
        ),
        C::NoseSneerL | C::NoseSneerR => {
            let wing = g(xl - 1.3 * rig.nose_width, 0.8, y + 2.6, 0.75);
            let bridge = g(xl - 0.9, 0.6, y + 0.7, 0.9);
            let lip = g(xl - 1.0, 1.0, y + 4.4, 0.55);
            [
                0.04 * wing,
                0.3 * wing + 0.12 * bridge + 0.12 * lip,
                0.04 * wing - 0.04 * bridge + 0.02 * lip,
            ]
        }
        C::BrowInnerUp => {
            let inner = g(x.abs() - 1.5, 1.1, y - 3.4, 0.9);
            [
                0.0,
                0.5 * inner + 0.12 * g(x, 2.6, y - 4.6, 1.3),
                0.05 * inner,
            ]
        }
        C::Blink | C::LookDown => {
            let amount = if channel == C::Blink {
                1.0
            } else {
                LOOK_DOWN_LID
            };
            let closed = add(blink_delta(rig, 0, p), blink_delta(rig, 1, p));
            return scale(closed, amount);
        }
        C::JawOpen => [0.0; 3],
    };
    [if side < 0.0 { -d[0] } else { d[0] }, d[1], d[2]]
}

/// Displacement that closes the eyelids of eye `eye` over the eyeball: the upper lid slides
/// down along the ball to the lower lid, the opening collapses just behind it.
fn blink_delta(rig: &Rig, eye: usize, p: [f64; 3]) -> [f64; 3] {
    let c = rig.eye_centers[eye];
    let side = if eye == 0 { 1.0 } else { -1.0 };
    let dx = side * p[0] - rig.eye_x;
    let u = dx / EYE_HALF_WIDTH;
    let lateral = smoothstep(1.3, 1.0, u.abs());
    if lateral <= 0.0 {
        return [0.0; 3];
    }
    let tilt = EYE_TILT * u.clamp(-1.0, 1.0);
    let dy = p[1] - Y_EYE - tilt;
    let (up, lo) = eye_opening(u);
    if dy < lo || dy > LID_CREASE + 0.1 {
        return [0.0; 3];
    }
    let (dy_closed, over) = if dy <= up {
        (lo + 0.04 * (dy - lo) / (up - lo).max(1e-6), 0.12)
    } else {
        let base = lo + 0.04;
        (
            base + (dy - up) * (LID_CREASE - base) / (LID_CREASE - up),
            LID_THICKNESS + 0.06,
        )
    };
    let z = eyeball_z(dx, dy_closed + tilt, c[2]) + over;
    let f = smoothstep(LID_CREASE + 0.1, LID_CREASE - 0.3, dy) * lateral;
    [0.0, f * (dy_closed - dy), f * (z - p[2])]
}

// ---------------------------------------------------------------------------------------------
// Persons, expressions, baking

struct ExpressionSpec {
    name: &'static str,
    channels: &'static [(Channel, f64)],
    onset: f64,
    apex: f64,
    /// Yaw, pitch, roll at the apex, degrees.
    head_deg: [f64; 3],
    translation_cm: [f64; 3],
}

struct PersonSpec {
    name: &'static str,
    shape: Shape,
    frames: usize,
    amplitude: f64,
    /// Left channels scaled by `1 + asymmetry`, right ones by `1 - asymmetry`.
    asymmetry: f64,
    onset_scale: f64,
    apex_scale: f64,
    ease: f64,
    /// Delay of the eye and brow channels after the mouth, fraction of the sequence.
    lag: f64,
    head_scale: f64,
    /// Yaw, pitch, roll sway amplitude (one period over the sequence), degrees.
    sway_deg: [f64; 3],
    /// Channels this person always adds to an expression.
    extra: &'static [(Channel, f64)],
    /// Time of one blink, fraction of the sequence.
    blink_at: Option<f64>,
}

const EXPRESSIONS: [ExpressionSpec; 3] = [
    ExpressionSpec {
        name: DEMO_EXPRESSIONS[0],
        channels: &[
            (Channel::SmileL, 0.6),
            (Channel::SmileR, 0.6),
            (Channel::CheekRaiseL, 0.5),
            (Channel::CheekRaiseR, 0.5),
            (Channel::EyeSquintL, 0.3),
            (Channel::EyeSquintR, 0.3),
            (Channel::DimpleL, 0.15),
            (Channel::DimpleR, 0.15),
        ],
        onset: 0.3,
        apex: 0.3,
        head_deg: [2.0, -3.0, 5.0],
        translation_cm: [0.0, 0.15, 0.3],
    },
    ExpressionSpec {
        name: DEMO_EXPRESSIONS[1],
        channels: &[
            (Channel::SmileL, 0.4),
            (Channel::SmileR, 0.4),
            (Channel::LipPressL, 0.3),
            (Channel::LipPressR, 0.3),
            (Channel::LookDown, 0.55),
            (Channel::BrowInnerUp, 0.25),
            (Channel::EyeSquintL, 0.15),
            (Channel::EyeSquintR, 0.15),
        ],
        onset: 0.22,
        apex: 0.35,
        head_deg: [12.0, 10.0, -6.0],
        translation_cm: [0.4, -0.3, 0.2],
    },
    ExpressionSpec {
        name: DEMO_EXPRESSIONS[2],
        channels: &[
            (Channel::SmileL, 0.75),
            (Channel::DimpleL, 0.35),
            (Channel::NoseSneerL, 0.2),
            (Channel::EyeSquintL, 0.3),
            (Channel::CheekRaiseL, 0.2),
            (Channel::BrowDownR, 0.45),
            (Channel::LipPressR, 0.25),
        ],
        onset: 0.15,
        apex: 0.25,
        head_deg: [-14.0, -4.0, 3.0],
        translation_cm: [-0.3, 0.1, -0.4],
    },
];

const PERSONS: [PersonSpec; 3] = [
    PersonSpec {
        name: DEMO_PERSONS[0],
        shape: Shape {
            width: -1.0,
            jaw: -0.8,
            chin: 0.3,
            nose: -0.8,
            lips: 1.0,
            eyes: 0.0,
            mouth: -0.3,
            brow: -0.5,
        },
        frames: 32,
        amplitude: 1.0,
        asymmetry: 0.08,
        onset_scale: 1.0,
        apex_scale: 1.1,
        ease: 1.0,
        lag: 0.04,
        head_scale: 1.0,
        sway_deg: [1.0, 0.6, 0.0],
        extra: &[],
        blink_at: None,
    },
    PersonSpec {
        name: DEMO_PERSONS[1],
        shape: Shape {
            width: 1.0,
            jaw: 1.2,
            chin: -0.5,
            nose: 1.2,
            lips: -0.8,
            eyes: -0.8,
            mouth: 0.6,
            brow: 1.0,
        },
        frames: 36,
        amplitude: 0.85,
        asymmetry: -0.1,
        onset_scale: 1.3,
        apex_scale: 0.9,
        ease: 1.4,
        lag: 0.08,
        head_scale: 0.6,
        sway_deg: [0.0, 1.0, 1.0],
        extra: &[(Channel::JawOpen, 0.12)],
        blink_at: None,
    },
    PersonSpec {
        name: DEMO_PERSONS[2],
        shape: Shape {
            width: 0.2,
            jaw: -0.2,
            chin: 1.0,
            nose: -0.3,
            lips: 0.2,
            eyes: 1.2,
            mouth: 0.0,
            brow: 0.0,
        },
        frames: 40,
        amplitude: 1.1,
        asymmetry: 0.15,
        onset_scale: 0.8,
        apex_scale: 1.2,
        ease: 0.8,
        lag: 0.02,
        head_scale: 1.3,
        sway_deg: [1.5, 0.0, 0.6],
        extra: &[],
        blink_at: Some(0.55),
    },
];

/// Envelope: 0 at `tau = 0` and `tau = 1`, rises over `[lag, lag + onset]`, holds for `apex`,
/// falls to the end; `ease` shapes the rise (and its inverse the fall).
fn envelope(tau: f64, lag: f64, onset: f64, apex: f64, ease: f64) -> f64 {
    let t2 = (lag + onset + apex).min(0.95);
    let rise = det::pow(smoothstep(lag, lag + onset, tau), ease);
    let fall = det::pow(smoothstep(1.0, t2, tau), 1.0 / ease);
    rise.min(fall)
}

/// Channel weights of `person` performing `expression` at `tau` in [0, 1].
fn weights(person: &PersonSpec, expression: &ExpressionSpec, tau: f64) -> [f64; 18] {
    let mut w = [0.0; CHANNELS.len()];
    let onset = expression.onset * person.onset_scale;
    let apex = expression.apex * person.apex_scale;
    for &(channel, amount) in expression.channels.iter().chain(person.extra) {
        let lag = if channel.is_mouth() { 0.0 } else { person.lag };
        let side = 1.0 + person.asymmetry * channel.side();
        let i = CHANNELS.iter().position(|&c| c == channel).unwrap_or(0);
        w[i] += amount * person.amplitude * side * envelope(tau, lag, onset, apex, person.ease);
    }
    if let Some(at) = person.blink_at {
        w[CHANNELS.len() - 1] += bump(tau - at, 0.07);
    }
    w.map(|v| v.clamp(0.0, 1.2))
}

/// Head pose at `tau`: `(R - I, translation)`.
fn head_pose(person: &PersonSpec, expression: &ExpressionSpec, tau: f64) -> ([f64; 4], [f64; 3]) {
    let onset = expression.onset * person.onset_scale * 1.2;
    let apex = expression.apex * person.apex_scale;
    let env = envelope(tau, 0.05, onset, apex, 1.0);
    let sway = det::sin_cos_turns(tau).0;
    let angle =
        |k: usize| expression.head_deg[k] * person.head_scale * env + person.sway_deg[k] * sway;
    let q = quat_from_degrees(angle(0), angle(1), angle(2));
    let t = scale(expression.translation_cm, person.head_scale * env);
    (q, t)
}

/// The noise-free dataset and its truth.
fn bake() -> (Topology, Vec<(Sequence, DemoTruth)>) {
    let topology = topology();
    let pivot = DEMO_NECK_PIVOT_CM.map(f64::from);
    let mut out = Vec::new();
    for person in &PERSONS {
        let rig = Rig::new(person.shape);
        let head = build_head(&rig);
        let deltas = channel_deltas(&rig, &head);
        let v = head.positions.len();
        let neutral: Vec<f32> = head.positions.iter().flatten().map(|&c| c as f32).collect();
        for expression in &EXPRESSIONS {
            let mut positions = Vec::with_capacity(person.frames * v * 3);
            let mut poses = Vec::with_capacity(person.frames);
            for t in 0..person.frames {
                let tau = t as f64 / (person.frames - 1) as f64;
                let w = weights(person, expression, tau);
                let (q, translation) = head_pose(person, expression, tau);
                let m = rotation_minus_identity(q);
                for (i, &p) in head.positions.iter().enumerate() {
                    let mut local = p;
                    for (c, &wc) in w.iter().enumerate() {
                        if wc != 0.0 {
                            local = add(local, scale(deltas[c][i], wc));
                        }
                    }
                    let d = sub(local, pivot);
                    let world = [0, 1, 2].map(|k| local[k] + dot(m[k], d) + translation[k]);
                    positions.extend(world.map(|c| c as f32));
                }
                poses.push(DemoPose {
                    rotation_xyzw: q.map(|c| c as f32),
                    translation_cm: translation.map(|c| c as f32),
                });
            }
            let sequence = Sequence {
                person: person.name.to_owned(),
                expression: expression.name.to_owned(),
                fps: Some(DEMO_FPS),
                source: PathBuf::from(format!("<demo>/{}/{}", person.name, expression.name)),
                frames: Frames {
                    count: person.frames,
                    vertex_count: v,
                    positions,
                },
            };
            let truth = DemoTruth {
                person: person.name,
                expression: expression.name,
                pivot_cm: DEMO_NECK_PIVOT_CM,
                poses,
                neutral: neutral.clone(),
            };
            out.push((sequence, truth));
        }
    }
    (topology, out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(positions: &[f32], i: usize) -> [f64; 3] {
        [0, 1, 2].map(|k| f64::from(positions[3 * i + k]))
    }

    fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
        dot(sub(a, b), sub(a, b)).sqrt()
    }

    /// Frame `t` of `sequence` with the head motion removed by the ground truth.
    fn local_frame(sequence: &Sequence, truth: &DemoTruth, t: usize) -> Vec<f32> {
        sequence
            .frames
            .frame(t)
            .chunks_exact(3)
            .flat_map(|p| truth.local_from_world(t, [p[0], p[1], p[2]]))
            .collect()
    }

    /// The local frame farthest (mean vertex distance) from the neutral, minus the neutral.
    fn apex_displacement(sequence: &Sequence, truth: &DemoTruth) -> Vec<[f64; 3]> {
        let v = sequence.frames.vertex_count;
        let mean = |f: &[f32]| {
            (0..v)
                .map(|i| dist(at(f, i), at(&truth.neutral, i)))
                .sum::<f64>()
        };
        let apex = (0..sequence.frames.count)
            .map(|t| local_frame(sequence, truth, t))
            .max_by(|a, b| mean(a).total_cmp(&mean(b)))
            .unwrap();
        (0..v)
            .map(|i| sub(at(&apex, i), at(&truth.neutral, i)))
            .collect()
    }

    fn rms(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
        let sum: f64 = a
            .iter()
            .zip(b)
            .map(|(p, q)| dot(sub(*p, *q), sub(*p, *q)))
            .sum();
        (sum / a.len() as f64).sqrt()
    }

    #[test]
    fn mesh_is_closed_consistently_wound_and_sized() {
        let topo = topology();
        let v = topo.vertex_count;
        assert_eq!(v, 2278);
        assert!((2000..=2600).contains(&v));
        assert_eq!(topo.faces.len(), 2352);
        let mut used = vec![false; v];
        let mut edges = std::collections::BTreeSet::new();
        for face in &topo.faces {
            assert!(face.len() == 3 || face.len() == 4, "face {face:?}");
            for (k, &i) in face.iter().enumerate() {
                assert!((i as usize) < v, "face {face:?} indexes past {v} vertices");
                assert!(!face[..k].contains(&i), "face {face:?} repeats a vertex");
                used[i as usize] = true;
                let j = face[(k + 1) % face.len()];
                assert!(edges.insert((i, j)), "directed edge {i}->{j} used twice");
            }
        }
        assert!(used.iter().all(|&u| u), "unused vertex");
        // Closed and consistently oriented: every directed edge has its reverse.
        for &(i, j) in &edges {
            assert!(edges.contains(&(j, i)), "edge {i}->{j} has no twin");
        }
        let data = demo_dataset(&DemoConfig::default());
        assert_eq!(data.topology, topo);
        assert!(data.sequences.iter().all(|s| s.frames.vertex_count == v));
    }

    #[test]
    fn faces_wind_outward() {
        let truth = demo_ground_truth(&DemoConfig::default());
        let topo = topology();
        for t in truth.iter().step_by(3) {
            let p = |i: u32| at(&t.neutral, i as usize);
            let (mut volume, mut outward, mut total) = (0.0, 0, 0);
            let eye_start = topo.vertex_count - 2 * (2 + EYE_RINGS.len() * EYE_SEGMENTS);
            let eye_centers = Rig::new(PERSONS[0].shape).eye_centers;
            for [a, b, c] in topo.triangles() {
                let (pa, pb, pc) = (p(a), p(b), p(c));
                let n = {
                    let (u, w) = (sub(pb, pa), sub(pc, pa));
                    [
                        u[1] * w[2] - u[2] * w[1],
                        u[2] * w[0] - u[0] * w[2],
                        u[0] * w[1] - u[1] * w[0],
                    ]
                };
                volume += dot(pa, n) / 6.0;
                let centroid = scale(add(add(pa, pb), pc), 1.0 / 3.0);
                // Reference inside: the eyeball centre, or a point on the head's axis.
                let inside = if a as usize >= eye_start {
                    let e = usize::from(centroid[0] < 0.0);
                    [
                        eye_centers[e][0].signum() * centroid[0].abs().min(4.0),
                        Y_EYE,
                        eye_centers[e][2],
                    ]
                } else {
                    [0.0, centroid[1].clamp(-12.0, 2.0), -1.0]
                };
                if dot(n, sub(centroid, inside)) > 0.0 {
                    outward += 1;
                }
                total += 1;
            }
            // A closed head of about 20 x 15 x 19 cm: 2,500 to 5,000 cm^3, positive when outward.
            assert!(
                (2500.0..5000.0).contains(&volume),
                "{}: volume {volume}",
                t.person
            );
            let share = f64::from(outward) / f64::from(total);
            assert!(
                share > 0.95,
                "{}: only {share} of triangles face outward",
                t.person
            );
        }
    }

    #[test]
    fn head_is_about_20_cm_tall_and_looks_along_z() {
        for t in demo_ground_truth(&DemoConfig::default()).iter().step_by(3) {
            let v = t.neutral.len() / 3;
            let points: Vec<[f64; 3]> = (0..v).map(|i| at(&t.neutral, i)).collect();
            let crown = points.iter().map(|p| p[1]).fold(f64::MIN, f64::max);
            let chin = points
                .iter()
                .filter(|p| p[2] > 5.0)
                .map(|p| p[1])
                .fold(f64::MAX, f64::min);
            let tall = crown - chin;
            assert!((19.0..22.5).contains(&tall), "{}: {tall} cm tall", t.person);
            let nose = points.iter().max_by(|a, b| a[2].total_cmp(&b[2])).unwrap();
            assert!(
                nose[0].abs() < 1e-9 && (-3.0..-1.0).contains(&nose[1]),
                "nose tip {nose:?}"
            );
            assert!(
                nose[2] > 10.0,
                "nose tip {nose:?} should stand out along +z"
            );
            let back = points.iter().map(|p| p[2]).fold(f64::MAX, f64::min);
            assert!(
                (-11.0..-9.0).contains(&back),
                "back of the head at z = {back}"
            );
        }
    }

    #[test]
    fn sequences_start_and_end_at_the_neutral_face() {
        let data = demo_dataset(&DemoConfig::default());
        let truth = demo_ground_truth(&DemoConfig::default());
        for (s, t) in data.sequences.iter().zip(&truth) {
            let last = s.frames.count - 1;
            for frame in [0, last] {
                let err = s
                    .frames
                    .frame(frame)
                    .iter()
                    .zip(&t.neutral)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0_f32, f32::max);
                // Asked: within 1e-6 cm; in fact exact (identity pose, zero weights).
                assert!(
                    err <= 0.0,
                    "{}: frame {frame} is {err} cm off the neutral",
                    s.source.display()
                );
                let pose = t.poses[frame];
                assert_eq!(
                    pose.rotation_xyzw.map(f32::to_bits),
                    [0.0, 0.0, 0.0, 1.0_f32].map(f32::to_bits)
                );
                assert!(
                    pose.translation_cm.iter().all(|c| c.abs() <= 0.0),
                    "{pose:?}"
                );
            }
            // And the expression does happen in between.
            let mid = s.frames.frame(s.frames.count / 2);
            let moved = (0..t.neutral.len() / 3)
                .map(|i| dist(at(mid, i), at(&t.neutral, i)))
                .fold(0.0, f64::max);
            assert!(moved > 1.0, "{}: moves only {moved} cm", s.source.display());
        }
    }

    #[test]
    fn persons_have_different_neutral_faces() {
        let truth = demo_ground_truth(&DemoConfig::default());
        let neutral = |p: usize| -> Vec<[f64; 3]> {
            let n = &truth[3 * p].neutral;
            (0..n.len() / 3).map(|i| at(n, i)).collect()
        };
        for (a, b) in [(0, 1), (0, 2), (1, 2)] {
            let (na, nb) = (neutral(a), neutral(b));
            let max = na
                .iter()
                .zip(&nb)
                .map(|(p, q)| dist(*p, *q))
                .fold(0.0, f64::max);
            let rms = rms(&na, &nb);
            // Stated: shape modes move vertices by more than 0.2 cm on average (rms), 0.5 cm somewhere.
            assert!(
                rms > 0.2 && max > 0.5,
                "{a} vs {b}: rms {rms} cm, max {max} cm"
            );
        }
        // All sequences of one person share that person's neutral.
        for t in &truth {
            assert_eq!(
                t.neutral,
                truth[3 * DEMO_PERSONS.iter().position(|&p| p == t.person).unwrap()].neutral
            );
        }
    }

    #[test]
    fn smile_types_have_different_apex_shapes() {
        let data = demo_dataset(&DemoConfig::default());
        let truth = demo_ground_truth(&DemoConfig::default());
        let neutral = &truth[0].neutral;
        let v = neutral.len() / 3;
        // The mesh is mirror-symmetric (x -> -x) for every person: find each vertex's mirror.
        let points: Vec<[f64; 3]> = (0..v).map(|i| at(neutral, i)).collect();
        let mirror: Vec<usize> = points
            .iter()
            .map(|p| {
                let m = [-p[0], p[1], p[2]];
                (0..v)
                    .min_by(|&a, &b| dist(points[a], m).total_cmp(&dist(points[b], m)))
                    .unwrap()
            })
            .collect();
        assert!((0..v).all(|i| dist(
            points[mirror[i]],
            [-points[i][0], points[i][1], points[i][2]]
        ) < 1e-5));
        // Antisymmetric share of a displacement field: 0 symmetric, 1 one-sided or worse.
        let asymmetry = |d: &[[f64; 3]]| {
            let anti: Vec<[f64; 3]> = (0..v)
                .map(|i| {
                    let m = d[mirror[i]];
                    scale(sub(d[i], [-m[0], m[1], m[2]]), 0.5)
                })
                .collect();
            rms(&anti, &vec![[0.0; 3]; v]) / rms(d, &vec![[0.0; 3]; v])
        };
        for p in 0..3 {
            let apex: Vec<Vec<[f64; 3]>> = (0..3)
                .map(|e| apex_displacement(&data.sequences[3 * p + e], &truth[3 * p + e]))
                .collect();
            let zero = vec![[0.0; 3]; v];
            for (a, b) in [(0, 1), (0, 2), (1, 2)] {
                let diff = rms(&apex[a], &apex[b]);
                let size = rms(&apex[a], &zero).min(rms(&apex[b], &zero));
                assert!(
                    diff > 0.35 * size && diff > 0.05,
                    "person {p}: apex {a} vs {b} differ by rms {diff} cm (size {size})"
                );
            }
            let (soft, smirk) = (asymmetry(&apex[0]), asymmetry(&apex[2]));
            assert!(
                soft < 0.15 && smirk > 0.25,
                "person {p}: asymmetry soft {soft}, smirk {smirk}"
            );
        }
    }

    #[test]
    fn ground_truth_pose_explains_the_head_motion() {
        let data = demo_dataset(&DemoConfig::default());
        let truth = demo_ground_truth(&DemoConfig::default());
        for (s, t) in data.sequences.iter().zip(&truth) {
            // The back of the head and neck is never moved by an expression channel.
            let back: Vec<usize> = (0..s.frames.vertex_count)
                .filter(|&i| at(&t.neutral, i)[2] < -5.0)
                .collect();
            assert!(back.len() > 200, "{} vertices behind z = -5 cm", back.len());
            let mut world_motion: f64 = 0.0;
            for frame in 0..s.frames.count {
                let local = local_frame(s, t, frame);
                for &i in &back {
                    let err = dist(at(&local, i), at(&t.neutral, i));
                    assert!(
                        err < 1e-4,
                        "{} frame {frame} vertex {i}: {err} cm",
                        s.source.display()
                    );
                    world_motion =
                        world_motion.max(dist(at(s.frames.frame(frame), i), at(&t.neutral, i)));
                }
            }
            assert!(
                world_motion > 0.5,
                "{}: head moves only {world_motion} cm",
                s.source.display()
            );
        }
    }

    fn fnv1a(data: &Dataset) -> u64 {
        let mut h = 0xcbf2_9ce4_8422_2325_u64;
        let mut eat = |bytes: [u8; 4]| {
            for b in bytes {
                h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
            }
        };
        for f in &data.topology.faces {
            for i in f {
                eat(i.to_le_bytes());
            }
        }
        for s in &data.sequences {
            for p in &s.frames.positions {
                eat(p.to_bits().to_le_bytes());
            }
        }
        h
    }

    #[test]
    fn dataset_is_deterministic() {
        let config = DemoConfig {
            noise_cm: 0.02,
            seed: 11,
        };
        let (a, b) = (demo_dataset(&config), demo_dataset(&config));
        assert_eq!(a.topology, b.topology);
        for (s, t) in a.sequences.iter().zip(&b.sequences) {
            assert!(
                s.frames
                    .positions
                    .iter()
                    .zip(&t.frames.positions)
                    .all(|(p, q)| p.to_bits() == q.to_bits())
            );
        }
        assert_eq!(
            demo_ground_truth(&config),
            demo_ground_truth(&DemoConfig::default())
        );
    }

    /// The same bits on every platform: this hash of the default dataset was computed on
    /// `x86_64` Linux (rustc 1.95) when the rig was written; a change means the rig changed
    /// (update it deliberately) or the platform computes differently (a bug).
    #[test]
    fn dataset_matches_reference_bits() {
        assert_eq!(fnv1a(&demo_dataset(&DemoConfig::default())), REFERENCE_HASH);
    }
    const REFERENCE_HASH: u64 = 16_711_622_671_527_932_687;

    #[test]
    fn noise_has_the_requested_standard_deviation() {
        let clean = demo_dataset(&DemoConfig::default());
        let config = DemoConfig {
            noise_cm: 0.05,
            seed: 3,
        };
        let noisy = demo_dataset(&config);
        let (mut n, mut sum, mut sum2) = (0.0, 0.0, 0.0);
        for (c, d) in clean.sequences.iter().zip(&noisy.sequences) {
            for (a, b) in c.frames.positions.iter().zip(&d.frames.positions) {
                let e = f64::from(*b) - f64::from(*a);
                n += 1.0;
                sum += e;
                sum2 += e * e;
            }
        }
        let mean = sum / n;
        let std = (sum2 / n - mean * mean).sqrt();
        assert!((std / 0.05 - 1.0).abs() < 0.1, "std {std} cm, asked 0.05");
        assert!(mean.abs() < 0.005, "mean {mean} cm");
        let other = demo_dataset(&DemoConfig { seed: 4, ..config });
        assert_ne!(
            other.sequences[0].frames.positions,
            noisy.sequences[0].frames.positions
        );
    }

    #[test]
    fn labels_order_and_size() {
        let data = demo_dataset(&DemoConfig::default());
        assert_eq!(data.root, PathBuf::from("<demo>"));
        assert_eq!(data.persons(), DEMO_PERSONS);
        assert_eq!(data.expressions(), DEMO_EXPRESSIONS);
        let mut bytes = 0;
        for (k, s) in data.sequences.iter().enumerate() {
            let (person, expression) = (DEMO_PERSONS[k / 3], DEMO_EXPRESSIONS[k % 3]);
            assert_eq!(
                (s.person.as_str(), s.expression.as_str()),
                (person, expression)
            );
            assert_eq!(
                s.source,
                PathBuf::from(format!("<demo>/{person}/{expression}"))
            );
            assert_eq!(s.fps, Some(30.0));
            assert_eq!(s.frames.count, [32, 36, 40][k / 3]);
            assert_eq!(
                s.frames.positions.len(),
                s.frames.count * s.frames.vertex_count * 3
            );
            bytes += 128 + 4 * s.frames.positions.len();
        }
        // As float32 npy files (128-byte header each): stated in the module docs, at most 9 MB.
        assert_eq!(bytes, 8_858_016);
        assert!(bytes <= 9_000_000);
    }

    #[test]
    #[allow(clippy::float_cmp, reason = "the rows are these exact table entries")]
    fn eye_rows_are_the_rows_around_the_eye_centre() {
        assert_eq!(
            &FACE_ROWS_Y[EYE_ROWS_FIRST..EYE_ROWS_FIRST + 5],
            &[0.7, 1.15, 1.5, 1.85, 2.3]
        );
        assert_eq!(FACE_ROWS_Y[EYE_ROWS_FIRST + 2], Y_EYE);
        assert_eq!(FACE_ROWS_Y[8], Y_MOUTH);
        assert_eq!(FACE_ROWS_Y[0], REF_CHIN_Y);
        assert_eq!(FACE_ROWS_Y[6], LOWER_LIP_ROW_Y);
    }
}
