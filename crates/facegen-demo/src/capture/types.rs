//! The expression types of a capture bake: FaMoS's kind of sequence list (its 28 sequences are
//! named the same way), each a fixed sparse mix of ICT-FaceKit blendshapes at its apex.

/// One expression type: its label and its blendshapes with their apex weights. A shape name
/// without a side (`mouthSmile`) stands for the rig's left/right pair (`mouthSmile_L`,
/// `mouthSmile_R`), both at that weight; a name the rig has as it is (`jawOpen`,
/// `mouthSmile_L`) is that one shape.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExpressionType {
    /// Label, used (with its index) as the file name: `e00_happiness.npy`.
    pub name: &'static str,
    /// `(shape, weight at the apex)`.
    pub shapes: &'static [(&'static str, f32)],
}

const fn t(name: &'static str, shapes: &'static [(&'static str, f32)]) -> ExpressionType {
    ExpressionType { name, shapes }
}

/// The expression types, in order: `--expressions N` takes the first `N`.
pub const EXPRESSION_TYPES: [ExpressionType; 28] = [
    t(
        "happiness",
        &[
            ("mouthSmile", 0.6),
            ("cheekSquint", 0.45),
            ("eyeSquint", 0.25),
            ("mouthDimple", 0.15),
        ],
    ),
    t(
        "high_smile",
        &[
            ("mouthSmile", 0.9),
            ("cheekSquint", 0.6),
            ("mouthUpperUp", 0.3),
            ("eyeSquint", 0.35),
            ("jawOpen", 0.15),
        ],
    ),
    t(
        "smile_closed",
        &[
            ("mouthSmile", 0.55),
            ("mouthPress", 0.3),
            ("cheekSquint", 0.3),
        ],
    ),
    t(
        "anger",
        &[
            ("browDown", 0.7),
            ("eyeSquint", 0.35),
            ("noseSneer", 0.35),
            ("mouthPress", 0.35),
            ("jawForward", 0.1),
        ],
    ),
    t(
        "sadness",
        &[
            ("browInnerUp", 0.6),
            ("mouthFrown", 0.55),
            ("mouthShrugLower", 0.3),
            ("eyeLookDown", 0.2),
        ],
    ),
    t(
        "surprise",
        &[
            ("browInnerUp", 0.6),
            ("browOuterUp", 0.6),
            ("eyeWide", 0.55),
            ("jawOpen", 0.45),
        ],
    ),
    t(
        "fear",
        &[
            ("browInnerUp", 0.7),
            ("eyeWide", 0.6),
            ("mouthStretch", 0.45),
            ("jawOpen", 0.2),
        ],
    ),
    t(
        "disgust",
        &[
            ("noseSneer", 0.7),
            ("mouthUpperUp", 0.45),
            ("browDown", 0.35),
            ("mouthFrown", 0.2),
        ],
    ),
    t(
        "bareteeth",
        &[
            ("mouthUpperUp", 0.7),
            ("mouthLowerDown", 0.7),
            ("mouthStretch", 0.4),
        ],
    ),
    t(
        "blow_cheeks",
        &[
            ("cheekPuff", 0.8),
            ("mouthClose", 0.3),
            ("mouthPucker", 0.2),
        ],
    ),
    t(
        "cheeks_in",
        &[
            ("mouthPucker", 0.5),
            ("mouthFunnel", 0.3),
            ("mouthRollLower", 0.2),
            ("mouthRollUpper", 0.2),
        ],
    ),
    t("eyebrow", &[("browInnerUp", 0.7), ("browOuterUp", 0.7)]),
    t("jaw", &[("jawOpen", 0.8), ("jawForward", 0.2)]),
    t("kissing", &[("mouthPucker", 0.85), ("mouthFunnel", 0.3)]),
    t(
        "lip_corners_down",
        &[("mouthFrown", 0.8), ("mouthStretch", 0.2)],
    ),
    t(
        "lips_back",
        &[
            ("mouthStretch", 0.6),
            ("mouthDimple", 0.4),
            ("mouthPress", 0.2),
        ],
    ),
    t(
        "lips_up",
        &[("mouthUpperUp", 0.75), ("mouthShrugUpper", 0.3)],
    ),
    t("mouth_down", &[("mouthLowerDown", 0.7), ("jawOpen", 0.2)]),
    t(
        "mouth_extreme",
        &[
            ("jawOpen", 0.95),
            ("mouthStretch", 0.5),
            ("mouthFunnel", 0.2),
        ],
    ),
    t("mouth_middle", &[("mouthFunnel", 0.6), ("jawOpen", 0.25)]),
    t(
        "mouth_open",
        &[
            ("jawOpen", 0.7),
            ("mouthLowerDown", 0.25),
            ("mouthUpperUp", 0.2),
        ],
    ),
    t("mouth_side_left", &[("mouthLeft", 0.7), ("jawLeft", 0.3)]),
    t(
        "mouth_side_right",
        &[("mouthRight", 0.7), ("jawRight", 0.3)],
    ),
    t(
        "mouth_up",
        &[
            ("mouthShrugUpper", 0.5),
            ("mouthShrugLower", 0.5),
            ("mouthClose", 0.2),
        ],
    ),
    t(
        "rolling_lips",
        &[("mouthRollLower", 0.7), ("mouthRollUpper", 0.7)],
    ),
    t(
        "smirk_left",
        &[
            ("mouthSmile_L", 0.7),
            ("mouthDimple_L", 0.35),
            ("noseSneer_L", 0.2),
            ("eyeSquint_L", 0.3),
            ("browDown_R", 0.3),
        ],
    ),
    t(
        "wink_right",
        &[
            ("eyeBlink_R", 0.95),
            ("cheekSquint_R", 0.4),
            ("mouthSmile_R", 0.3),
        ],
    ),
    t(
        "squint",
        &[("eyeSquint", 0.7), ("cheekSquint", 0.4), ("browDown", 0.3)],
    ),
];
