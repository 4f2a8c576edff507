//! The head mesh: a closed head (skull, forehead, brow ridge, eye sockets with eyelids and
//! separate eyeballs, nose, lips with a mouth line, cheeks, chin, jaw line, ears, neck stub) on
//! a latitude/longitude-style grid whose columns and rows are packed densely over the face, and
//! a person's neutral shape on it ([`Shape`] -> [`Rig`] -> [`build_head`]).
//!
//! Centimetres, local (head) frame: y up, the face looks along +z, the person's left is +x.
//! The faces ([`topology`]) are the same for every person, counter-clockwise seen from outside.

use std::f64::consts::PI;

use facegen_core::Topology;

use crate::det::{self, add, g, g1, norm2, scale, smoothstep, spline};

/// Height of the eye centres and of the mouth line (the same for every person, so that the
/// grid rows placed at these heights suit everyone).
pub(crate) const Y_EYE: f64 = 1.5;
pub(crate) const Y_MOUTH: f64 = -5.0;
/// Centre height and vertical semi-axis of the ellipsoid the skull follows above the eyes.
pub(crate) const SKULL_Y: f64 = 1.5;
pub(crate) const SKULL_RY: f64 = 9.7;
/// Height of the neck's top ring, where the under-jaw surface starts.
pub(crate) const NECK_TOP_Y: f64 = -11.6;
/// Grid columns (longitudes), an even number so that one column runs down the face's middle.
pub(crate) const COLUMNS: usize = 56;
pub(crate) const NECK_ROWS_Y: [f64; 2] = [-15.0, -13.2];
/// Bezier parameters of the rows between the neck top (0) and the jaw line (1, the first face
/// row).
pub(crate) const UNDER_JAW_ROWS_Q: [f64; 3] = [0.0, 0.4, 0.75];
/// Face rows by their height at the front of a reference face; placed at the lips' margins
/// and the mouth line (-5.25, -5.0, -4.75), the nose, the eyelids and the eye opening (0.7 to
/// 2.3) and the brow.
pub(crate) const FACE_ROWS_Y: [f64; 29] = [
    -9.4, -8.7, -8.0, -7.3, -6.7, -6.15, -5.65, -5.25, -5.0, -4.75, -4.35, -3.9, -3.45, -2.95,
    -2.45, -1.95, -1.35, -0.7, -0.05, 0.7, 1.15, 1.5, 1.85, 2.3, 2.85, 3.45, 4.1, 4.9, 5.8,
];
/// First of the five face rows around the eyes (lower lid, lower margin, middle, upper margin,
/// upper lid).
pub(crate) const EYE_ROWS_FIRST: usize = 19;
/// Reference chin height (first face row) and the height below which the rows follow the jaw
/// line, which climbs from the chin toward the nape.
pub(crate) const REF_CHIN_Y: f64 = -9.4;
pub(crate) const LOWER_LIP_ROW_Y: f64 = -5.65;
pub(crate) const JAW_BLEND_TOP_Y: f64 = -0.7;
pub(crate) const NAPE_Y: f64 = -4.6;
/// Latitudes (degrees) of the skull cap rows above the face rows, toward the crown pole.
pub(crate) const CAP_ROWS_DEG: [f64; 4] = [39.0, 52.0, 65.0, 78.0];
/// Eyeball: radius, lid thickness over it, depth of the eyeball front behind the base surface,
/// half width and heights of the eye opening, upward tilt of its outer corner.
pub(crate) const EYE_RADIUS: f64 = 1.25;
pub(crate) const LID_THICKNESS: f64 = 0.14;
pub(crate) const EYE_INSET: f64 = 0.7;
pub(crate) const EYE_HALF_WIDTH: f64 = 1.35;
pub(crate) const EYE_OPEN_UP: f64 = 0.55;
pub(crate) const EYE_OPEN_DOWN: f64 = 0.42;
pub(crate) const EYE_TILT: f64 = 0.08;
/// Height of the upper-lid crease above the eye centre.
pub(crate) const LID_CREASE: f64 = 1.05;
pub(crate) const EYE_SEGMENTS: usize = 12;
/// Polar angles (radians from the front pole) of the eyeball's rings, dense over the part the
/// eye opening shows.
pub(crate) const EYE_RINGS: [f64; 6] = [0.25, 0.5, 0.75, 1.0, 1.35, 2.0];

/// The grid's row kinds, bottom to top.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Row {
    Neck(f64),
    UnderJaw(f64),
    /// Index into [`FACE_ROWS_Y`].
    Face(usize),
    Cap(f64),
}

pub(crate) fn rows() -> Vec<Row> {
    let mut rows: Vec<Row> = NECK_ROWS_Y.iter().map(|&y| Row::Neck(y)).collect();
    rows.extend(UNDER_JAW_ROWS_Q.iter().map(|&q| Row::UnderJaw(q)));
    rows.extend((0..FACE_ROWS_Y.len()).map(Row::Face));
    rows.extend(CAP_ROWS_DEG.iter().map(|&d| Row::Cap(d * PI / 180.0)));
    rows
}

/// Column longitudes (radians, 0 = front, positive toward +x), `COLUMNS` of them from -pi,
/// spaced by the inverse of a density that is about five times higher over the face than at
/// the back of the head, with a bump at the ears; symmetric, with a column at 0.
pub(crate) fn column_angles() -> Vec<f64> {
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
pub(crate) struct Shape {
    /// Face and head width.
    pub(crate) width: f64,
    /// Jaw width.
    pub(crate) jaw: f64,
    /// Chin length (positive: longer, lower chin).
    pub(crate) chin: f64,
    /// Nose size (height and width).
    pub(crate) nose: f64,
    /// Lip fullness.
    pub(crate) lips: f64,
    /// Eye spacing.
    pub(crate) eyes: f64,
    /// Mouth width.
    pub(crate) mouth: f64,
    /// Brow ridge height.
    pub(crate) brow: f64,
}

/// Geometry derived from a [`Shape`].
pub(crate) struct Rig {
    pub(crate) shape: Shape,
    pub(crate) eye_x: f64,
    pub(crate) mouth_half_width: f64,
    pub(crate) chin_y: f64,
    pub(crate) nose_height: f64,
    pub(crate) nose_width: f64,
    pub(crate) lips: f64,
    /// Eyeball centres, left (+x) then right.
    pub(crate) eye_centers: [[f64; 3]; 2],
}

impl Rig {
    pub(crate) fn new(shape: Shape) -> Self {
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
    pub(crate) fn face_point(&self, theta: f64, k: usize) -> [f64; 3] {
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
    pub(crate) fn skin_point(&self, theta: f64, y: f64) -> [f64; 3] {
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

pub(crate) fn mouth_line_y(x: f64, half_width: f64) -> f64 {
    Y_MOUTH + 0.06 * (x / half_width) * (x / half_width)
}

/// Distance from `(ax, y)` to the nasolabial fold, a segment from the nose wing to beside the
/// mouth corner.
pub(crate) fn nasolabial_distance(rig: &Rig, ax: f64, y: f64) -> f64 {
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
pub(crate) fn eye_opening(u: f64) -> (f64, f64) {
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
pub(crate) fn eyeball_z(dx: f64, dy: f64, center_z: f64) -> f64 {
    center_z
        + (EYE_RADIUS * EYE_RADIUS - dx * dx - dy * dy)
            .max(0.0)
            .sqrt()
}

/// The skin around one eye: the lids hug the eyeball (the opening is cut by the eye rows, see
/// [`Rig::face_point`]).
/// `dx` is lateral (positive away from the nose), `dy` up, both from the eye centre.
pub(crate) fn eye_skin(dx: f64, dy: f64, z: f64, center_z: f64) -> f64 {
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
pub(crate) enum Kind {
    /// Skin: cosine of the longitude, and how much of the jaw's motion its row follows.
    Skin { cos_theta: f64, jaw_row: f64 },
    /// The neck and the poles: never moved by an expression.
    Still,
    /// Eyeball vertex, 0 = left (+x), 1 = right.
    Eye(usize),
}

/// A person's neutral head.
pub(crate) struct Head {
    pub(crate) positions: Vec<[f64; 3]>,
    pub(crate) kinds: Vec<Kind>,
}

pub(crate) fn build_head(rig: &Rig) -> Head {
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
pub(crate) fn topology() -> Topology {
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
