//! Expression channels: the rig's 18 blendshapes, smooth displacement fields of every vertex
//! in centimetres (local frame), one per [`Channel`]; `L` channels act on the person's left
//! (+x). The jaw opens by a rotation about a hinge in front of the ears, the eyes look down by
//! rotating the eyeballs, and a blink slides the upper lids down along the eyeballs.

use crate::det::{add, g, g1, rotate_x, scale, smoothstep, sub};
use crate::head::{
    EYE_HALF_WIDTH, EYE_TILT, Head, Kind, LID_CREASE, LID_THICKNESS, Rig, Y_EYE, Y_MOUTH,
    eye_opening, eyeball_z, mouth_line_y,
};

/// The rig's blendshape channels; `L` acts on the person's left (+x).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Channel {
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

pub(crate) const CHANNELS: [Channel; 18] = [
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
    pub(crate) fn side(self) -> f64 {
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
    pub(crate) fn is_mouth(self) -> bool {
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
pub(crate) const JAW_HINGE: [f64; 3] = [0.0, -1.2, -0.5];
pub(crate) const JAW_OPEN_RADIANS: f64 = 0.31;
/// Eyeball rotation at full look-down, and how far the upper lids follow (fraction of a blink).
pub(crate) const LOOK_DOWN_RADIANS: f64 = 0.38;
pub(crate) const LOOK_DOWN_LID: f64 = 0.55;

/// Displacement of every vertex for every channel, `CHANNELS.len()` x vertices.
pub(crate) fn channel_deltas(rig: &Rig, head: &Head) -> Vec<Vec<[f64; 3]>> {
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

pub(crate) fn delta(rig: &Rig, channel: Channel, p: [f64; 3], kind: Kind) -> [f64; 3] {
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
pub(crate) fn jaw_weight(rig: &Rig, x: f64, y: f64) -> f64 {
    let xc = rig.mouth_half_width + 0.15;
    let ex = (x.abs() - xc).max(0.0);
    let line = mouth_line_y(x, rig.mouth_half_width) + 0.6 * ex;
    let width = 0.12 + 1.0 * ex;
    smoothstep(width, -width, y - line)
}

pub(crate) fn skin_delta(rig: &Rig, channel: Channel, p: [f64; 3]) -> [f64; 3] {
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
pub(crate) fn blink_delta(rig: &Rig, eye: usize, p: [f64; 3]) -> [f64; 3] {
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
