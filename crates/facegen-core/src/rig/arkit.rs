//! The 52 ARKit blendshapes, in the column order of Epic's Live Link Face CSV, and the map from a
//! rig's shape names to them.
//!
//! The default map matches names after folding case, dropping `_` / `.` and spelling a side
//! suffix out (`_L`, `.L` → `Left`, `_R`, `.R` → `Right`): `mouthSmile_L` is `MouthSmileLeft`,
//! `jawOpen` is `JawOpen`, and an ARKit-named rig maps onto itself. A sided name whose ARKit
//! shape has no side maps without it: `browInnerUp_L` and `browInnerUp_R` both make
//! `BrowInnerUp`. A column made of several shapes is their mean; a column no shape makes (e.g.
//! `TongueOut` on ICT-FaceKit's rig) is 0. A user's map ([`read_user_map`]) names the ARKit
//! column of any shape, overriding the default.

use std::collections::BTreeMap;
use std::path::Path;

use crate::error::{Error, Result};

/// The ARKit blendshapes in Live Link Face's CSV column order (after `Timecode` and
/// `BlendShapeCount`).
pub const LIVE_LINK_FACE: [&str; 52] = [
    "EyeBlinkLeft",
    "EyeLookDownLeft",
    "EyeLookInLeft",
    "EyeLookOutLeft",
    "EyeLookUpLeft",
    "EyeSquintLeft",
    "EyeWideLeft",
    "EyeBlinkRight",
    "EyeLookDownRight",
    "EyeLookInRight",
    "EyeLookOutRight",
    "EyeLookUpRight",
    "EyeSquintRight",
    "EyeWideRight",
    "JawForward",
    "JawRight",
    "JawLeft",
    "JawOpen",
    "MouthClose",
    "MouthFunnel",
    "MouthPucker",
    "MouthRight",
    "MouthLeft",
    "MouthSmileLeft",
    "MouthSmileRight",
    "MouthFrownLeft",
    "MouthFrownRight",
    "MouthDimpleLeft",
    "MouthDimpleRight",
    "MouthStretchLeft",
    "MouthStretchRight",
    "MouthRollLower",
    "MouthRollUpper",
    "MouthShrugLower",
    "MouthShrugUpper",
    "MouthPressLeft",
    "MouthPressRight",
    "MouthLowerDownLeft",
    "MouthLowerDownRight",
    "MouthUpperUpLeft",
    "MouthUpperUpRight",
    "BrowDownLeft",
    "BrowDownRight",
    "BrowInnerUp",
    "BrowOuterUpLeft",
    "BrowOuterUpRight",
    "CheekPuff",
    "CheekSquintLeft",
    "CheekSquintRight",
    "NoseSneerLeft",
    "NoseSneerRight",
    "TongueOut",
];

/// The columns after the blendshapes: head and eye rotations.
pub const HEAD_AND_EYES: [&str; 9] = [
    "HeadYaw",
    "HeadPitch",
    "HeadRoll",
    "LeftEyeYaw",
    "LeftEyePitch",
    "LeftEyeRoll",
    "RightEyeYaw",
    "RightEyePitch",
    "RightEyeRoll",
];

/// Which of a rig's shapes make each ARKit column.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ArkitMap {
    /// Per column of [`LIVE_LINK_FACE`], the rig's shape indices (empty: the column is 0).
    pub columns: Vec<Vec<usize>>,
    /// The rig's shapes that make no column.
    pub unmapped: Vec<String>,
}

/// Case folded, `_` and `.` dropped, a side suffix spelt out.
fn key(name: &str) -> String {
    let lower = name.to_ascii_lowercase();
    let sided = [
        ("_l", "left"),
        (".l", "left"),
        ("_r", "right"),
        (".r", "right"),
    ]
    .iter()
    .find_map(|(suffix, side)| lower.strip_suffix(suffix).map(|s| format!("{s}{side}")))
    .unwrap_or(lower);
    sided.chars().filter(|c| *c != '_' && *c != '.').collect()
}

/// The column an ARKit name (any case) is, or `None`.
fn column(name: &str) -> Option<usize> {
    let k = key(name);
    LIVE_LINK_FACE.iter().position(|a| key(a) == k)
}

impl ArkitMap {
    /// The map of `names` (a rig's shapes): the default rule (module docs), with `user`'s
    /// entries (rig shape → ARKit name, `None`: no column) taking precedence.
    pub fn new(names: &[String], user: &BTreeMap<String, Option<String>>) -> Result<Self> {
        for (shape, target) in user {
            if !names.contains(shape) {
                return Err(Error::Config(format!(
                    "the ARKit map names shape '{shape}', which the rig does not have"
                )));
            }
            if let Some(t) = target.as_deref().filter(|t| column(t).is_none()) {
                return Err(Error::Config(format!(
                    "the ARKit map sends '{shape}' to '{t}', which is not one of the 52 ARKit \
                     blendshapes"
                )));
            }
        }
        let mut columns = vec![Vec::new(); LIVE_LINK_FACE.len()];
        let mut unmapped = Vec::new();
        for (i, name) in names.iter().enumerate() {
            let target = match user.get(name) {
                Some(t) => t.as_deref().and_then(column),
                None => column(name).or_else(|| {
                    let k = key(name);
                    let bare = k.strip_suffix("left").or_else(|| k.strip_suffix("right"))?;
                    LIVE_LINK_FACE.iter().position(|a| key(a) == bare)
                }),
            };
            match target {
                Some(c) => columns[c].push(i),
                None => unmapped.push(name.clone()),
            }
        }
        Ok(Self { columns, unmapped })
    }

    /// The 52 column values of one frame's rig weights: each the mean of its shapes.
    #[must_use]
    pub fn values(&self, weights: &[f32]) -> Vec<f32> {
        self.columns
            .iter()
            .map(|shapes| {
                if shapes.is_empty() {
                    0.0
                } else {
                    shapes.iter().map(|&i| weights[i]).sum::<f32>() / shapes.len() as f32
                }
            })
            .collect()
    }
}

/// Reads a user's ARKit map: a JSON object from rig shape names to ARKit names (any case), or
/// to `null` for a shape that makes no column.
pub fn read_user_map(path: &Path) -> Result<BTreeMap<String, Option<String>>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    serde_json::from_str(&text).map_err(|e| {
        Error::format(
            path,
            format!("is not a JSON object of rig shape names to ARKit names or null: {e}"),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(list: &[&str]) -> Vec<String> {
        list.iter().map(|s| (*s).to_owned()).collect()
    }

    #[test]
    fn ict_names_map_to_arkit_columns_sides_merging_where_arkit_has_one() {
        let rig = names(&[
            "mouthSmile_L",
            "browInnerUp_L",
            "browInnerUp_R",
            "jawOpen",
            "cheekPuff_R",
            "oddShape",
        ]);
        let map = ArkitMap::new(&rig, &BTreeMap::new()).unwrap();
        let col = |n: &str| &map.columns[LIVE_LINK_FACE.iter().position(|a| *a == n).unwrap()];
        assert_eq!(col("MouthSmileLeft"), &vec![0]);
        assert_eq!(col("BrowInnerUp"), &vec![1, 2]);
        assert_eq!(col("JawOpen"), &vec![3]);
        assert_eq!(col("CheekPuff"), &vec![4]);
        assert!(col("TongueOut").is_empty());
        assert_eq!(map.unmapped, vec!["oddShape".to_owned()]);
        let v = map.values(&[0.5, 0.2, 0.4, 1.0, 0.0, 0.9]);
        assert!(
            (v[LIVE_LINK_FACE
                .iter()
                .position(|a| *a == "BrowInnerUp")
                .unwrap()]
                - 0.3)
                .abs()
                < 1e-6
        );
    }

    #[test]
    fn a_user_map_overrides_and_is_checked() {
        let rig = names(&["smile", "mouthSmile_L"]);
        let user: BTreeMap<_, _> = [
            ("smile".to_owned(), Some("mouthSmileRight".to_owned())),
            ("mouthSmile_L".to_owned(), None),
        ]
        .into();
        let map = ArkitMap::new(&rig, &user).unwrap();
        assert_eq!(map.columns[24], vec![0], "MouthSmileRight is column 24");
        assert_eq!(map.unmapped, vec!["mouthSmile_L".to_owned()]);
        let bad: BTreeMap<_, _> = [("smile".to_owned(), Some("grin".to_owned()))].into();
        assert!(
            ArkitMap::new(&rig, &bad)
                .unwrap_err()
                .to_string()
                .contains("grin")
        );
        let missing: BTreeMap<_, _> = [("frown".to_owned(), None)].into();
        assert!(
            ArkitMap::new(&rig, &missing)
                .unwrap_err()
                .to_string()
                .contains("frown")
        );
    }
}
