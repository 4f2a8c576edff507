//! The performances: three persons (their neutral [`Shape`], timing, amplitude, asymmetry, head
//! sway, habits) and three smile types (their channels, timing and head motion), and the
//! channel weights ([`weights`], after the envelope in the crate docs) and head pose
//! ([`head_pose`]) of a person performing a type at normalized time `tau` in [0, 1].

use crate::channels::{CHANNELS, Channel};
use crate::det::{self, bump, quat_from_degrees, scale, smoothstep};
use crate::head::Shape;
use crate::{DEMO_EXPRESSIONS, DEMO_PERSONS};

pub(crate) struct ExpressionSpec {
    pub(crate) name: &'static str,
    pub(crate) channels: &'static [(Channel, f64)],
    pub(crate) onset: f64,
    pub(crate) apex: f64,
    /// Yaw, pitch, roll at the apex, degrees.
    pub(crate) head_deg: [f64; 3],
    pub(crate) translation_cm: [f64; 3],
}

pub(crate) struct PersonSpec {
    pub(crate) name: &'static str,
    pub(crate) shape: Shape,
    pub(crate) frames: usize,
    pub(crate) amplitude: f64,
    /// Left channels scaled by `1 + asymmetry`, right ones by `1 - asymmetry`.
    pub(crate) asymmetry: f64,
    pub(crate) onset_scale: f64,
    pub(crate) apex_scale: f64,
    pub(crate) ease: f64,
    /// Delay of the eye and brow channels after the mouth, fraction of the sequence.
    pub(crate) lag: f64,
    pub(crate) head_scale: f64,
    /// Yaw, pitch, roll sway amplitude (one period over the sequence), degrees.
    pub(crate) sway_deg: [f64; 3],
    /// Channels this person always adds to an expression.
    pub(crate) extra: &'static [(Channel, f64)],
    /// Time of one blink, fraction of the sequence.
    pub(crate) blink_at: Option<f64>,
}

pub(crate) const EXPRESSIONS: [ExpressionSpec; 3] = [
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

pub(crate) const PERSONS: [PersonSpec; 3] = [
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

/// Envelope: 0 at `tau = 0`, rises over `[lag, lag + onset]`, holds for `apex`, falls to
/// `residual` at `tau = 1` (exactly 0 when `residual` is 0); `ease` shapes the rise (and its
/// inverse the fall).
pub(crate) fn envelope(tau: f64, lag: f64, onset: f64, apex: f64, ease: f64, residual: f64) -> f64 {
    let t2 = (lag + onset + apex).min(0.95);
    let rise = det::pow(smoothstep(lag, lag + onset, tau), ease);
    let fall = residual + (1.0 - residual) * det::pow(smoothstep(1.0, t2, tau), 1.0 / ease);
    rise.min(fall)
}

/// Channel weights of `person` performing `expression` at `tau` in [0, 1].
pub(crate) fn weights(person: &PersonSpec, expression: &ExpressionSpec, tau: f64) -> [f64; 18] {
    let mut w = [0.0; CHANNELS.len()];
    let onset = expression.onset * person.onset_scale;
    let apex = expression.apex * person.apex_scale;
    for &(channel, amount) in expression.channels.iter().chain(person.extra) {
        let lag = if channel.is_mouth() { 0.0 } else { person.lag };
        let side = 1.0 + person.asymmetry * channel.side();
        let i = CHANNELS.iter().position(|&c| c == channel).unwrap_or(0);
        w[i] +=
            amount * person.amplitude * side * envelope(tau, lag, onset, apex, person.ease, 0.0);
    }
    if let Some(at) = person.blink_at {
        w[CHANNELS.len() - 1] += bump(tau - at, 0.07);
    }
    w.map(|v| v.clamp(0.0, 1.2))
}

/// Head pose at `tau`: `(R - I, translation)`.
pub(crate) fn head_pose(
    person: &PersonSpec,
    expression: &ExpressionSpec,
    tau: f64,
) -> ([f64; 4], [f64; 3]) {
    let onset = expression.onset * person.onset_scale * 1.2;
    let apex = expression.apex * person.apex_scale;
    let env = envelope(tau, 0.05, onset, apex, 1.0, 0.0);
    let sway = det::sin_cos_turns(tau).0;
    let angle =
        |k: usize| expression.head_deg[k] * person.head_scale * env + person.sway_deg[k] * sway;
    let q = quat_from_degrees(angle(0), angle(1), angle(2));
    let t = scale(expression.translation_cm, person.head_scale * env);
    (q, t)
}
