//! Rig exports: a synthesized sequence as the weights of a user's blendshape rig
//! ([`crate::rig`]), with the head pose carried separately.
//!
//! - `.csv`: Live Link Face's layout. `Timecode` (`HH:MM:SS:FF.mmm`, frame `FF` of the second at
//!   the export's rate), `BlendShapeCount` (61), the 52 ARKit blendshapes in that app's order
//!   ([`LIVE_LINK_FACE`]; each the mean of the rig shapes the [`ArkitMap`] sends to it, 0 where
//!   none), then `HeadYaw`, `HeadPitch`, `HeadRoll` (radians, `R = R_y(yaw) R_x(pitch)
//!   R_z(roll)` in the rig's frame: y up, z out of the face as in ICT-FaceKit and ARKit) and the
//!   six eye angles, 0 (facegen has no eye model; the eyes move through the `EyeLook*` shapes).
//! - `.json`: `names` (the rig's shapes), `fps`, `weights` (frames x shapes), `head` (per frame
//!   `rotation` x, y, z, w and `translation`: the rigid motion of the rig's face in its own frame
//!   and units; `null` without head motion), `residual_mm` (per frame, RMS over vertices of the
//!   fit's residual; `null` where the model's units are unknown, `residual` then has it in the
//!   data's units), and the rig's placement.
//! - `.glb` / `.gltf`: the rig's neutral mesh with its named shapes as morph targets
//!   (`targetNames`), the weights animation and the head node, in metres where the units are
//!   known: it plays on any avatar built on that rig.

use std::fmt;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use serde_json::json as value;

use crate::dataset::Units;
use crate::error::{Error, Result};
use crate::fs::write_atomically;
use crate::model::Model;
use crate::rig::arkit::{ArkitMap, HEAD_AND_EYES, LIVE_LINK_FACE};
use crate::rig::fit::rig_head;
use crate::rig::{RigDriver, RigTrack};
use crate::synthesize::Synthesis;

use super::gltf::{GltfFormat, write_animation};
use super::morph::{HeadKey, MorphAnimation, MorphTarget};
use super::shading::ShadingError;

/// What a rig export writes, by extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RigFormat {
    /// Live Link Face's CSV: the 52 ARKit columns and the head angles.
    Csv,
    /// Every shape's weight per frame, head poses and residuals.
    Json,
    /// The rig itself, animated, binary glTF.
    Glb,
    /// The same as glTF JSON with the buffer embedded.
    Gltf,
}

impl RigFormat {
    /// The format a name (`csv`, `json`, `glb`, `gltf`, any case) or an extension stands for.
    #[must_use]
    pub fn from_name(name: &str) -> Option<Self> {
        match name.to_ascii_lowercase().as_str() {
            "csv" => Some(Self::Csv),
            "json" => Some(Self::Json),
            "glb" => Some(Self::Glb),
            "gltf" => Some(Self::Gltf),
            _ => None,
        }
    }

    /// The format `path`'s extension names.
    #[must_use]
    pub fn of_path(path: &Path) -> Option<Self> {
        Self::from_name(path.extension()?.to_str()?)
    }
}

/// How [`write_rig`] writes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigExportOptions {
    /// `None`: the format the path's extension names.
    pub format: Option<RigFormat>,
    /// Frames per second.
    pub fps: f32,
    /// glTF: give the shapes normal deltas
    /// ([`MorphAnimation::shape_normal_deltas`](crate::export::MorphAnimation::shape_normal_deltas)).
    pub normals: bool,
}

/// What [`write_rig`] wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct RigSummary {
    /// Where it was written.
    pub path: PathBuf,
    /// What was written.
    pub format: RigFormat,
    /// Frames.
    pub frames: usize,
    /// The rig's shapes.
    pub shapes: usize,
    /// RMS of the per-frame residuals (model units).
    pub residual_rms: f64,
    /// The largest per-frame residual.
    pub residual_max: f64,
    /// The model's units, where known.
    pub units: Option<Units>,
    /// Seconds the face's fit matrices took ([`RigDriver::prepare`]), once per export.
    pub prepare_seconds: f64,
    /// Seconds the frames took to fit, after that.
    pub fit_seconds: f64,
    /// glTF: how far an engine's normals are from each keyframe's true ones.
    pub shading: Option<ShadingError>,
}

impl fmt::Display for RigSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let residual = |x: f64| match self.units {
            Some(u) => format!("{:.4} mm", x * u.factor_to(Units::Millimetres)),
            None => format!("{x:.5} (data units)"),
        };
        write!(
            f,
            "wrote {} frames of {} rig weights to {}; fit residual {} RMS, {} at worst; fitted \
             at {:.0} frames/s (after {:.1} ms of set-up)",
            self.frames,
            self.shapes,
            self.path.display(),
            residual(self.residual_rms),
            residual(self.residual_max),
            self.frames as f64 / self.fit_seconds.max(1e-9),
            self.prepare_seconds * 1e3,
        )?;
        if let Some(s) = &self.shading {
            let with = s
                .with_deltas
                .map_or_else(|| "no normal deltas".to_owned(), |w| w.to_string());
            write!(
                f,
                "\n  normals against each keyframe's true ones: {with} (without normal deltas: {})",
                s.without_deltas
            )?;
        }
        Ok(())
    }
}

/// Synthesizes `request`, fits the rig's weights to every frame and writes them to `path` in
/// `format` (or the one its extension names) at `fps`. Atomic.
pub fn write_rig(
    path: &Path,
    model: &Model,
    request: &Synthesis,
    driver: &RigDriver,
    arkit: &ArkitMap,
    options: &RigExportOptions,
) -> Result<RigSummary> {
    let fps = options.fps;
    let Some(format) = options.format.or_else(|| RigFormat::of_path(path)) else {
        return Err(Error::format(
            path,
            "a rig export is .csv (Live Link Face), .json, .glb or .gltf",
        ));
    };
    if !(fps.is_finite() && fps > 0.0) {
        return Err(Error::Config(format!(
            "fps must be a positive number, got {fps}"
        )));
    }
    model.check_frames(request.frames)?;
    let face = model.face_of(request);
    let start = Instant::now();
    let prepared = driver.prepare(&face);
    let prepare_seconds = start.elapsed().as_secs_f64();
    let start = Instant::now();
    let track = prepared.fit(request.frames, request.head_motion);
    let fit_seconds = start.elapsed().as_secs_f64();
    let units = model.units();
    let mut shading = None;
    match format {
        RigFormat::Csv => {
            write_atomically(path, |w| csv(w, driver, arkit, &track, fps))?;
        }
        RigFormat::Json => {
            let text = json(driver, &track, fps, units);
            write_atomically(path, |w| w.write_all(text.as_bytes()))?;
        }
        RigFormat::Glb | RigFormat::Gltf => {
            let container = if format == RigFormat::Glb {
                GltfFormat::Glb
            } else {
                GltfFormat::Gltf
            };
            let mut animation = animation(driver, &track, fps, units);
            if options.normals {
                animation.shape_normal_deltas();
            }
            write_animation(path, &animation, container)?;
            shading = Some(animation.shading_error());
        }
    }
    Ok(RigSummary {
        path: path.to_owned(),
        format,
        frames: track.frame_count(),
        shapes: driver.shape_count(),
        residual_rms: track.residual_rms(),
        residual_max: track.residual.iter().copied().fold(0.0, f64::max),
        units,
        prepare_seconds,
        fit_seconds,
        shading,
    })
}

/// The rig's units: the model's divided by the placement's power of ten.
fn rig_units(model: Option<Units>, scale: f64) -> Option<Units> {
    let model = model?;
    [Units::Metres, Units::Centimetres, Units::Millimetres]
        .into_iter()
        .find(|u| (u.factor_to(model) / scale - 1.0).abs() < 1e-9)
}

/// Yaw, pitch, roll of `q` with `R = R_y(yaw) R_x(pitch) R_z(roll)`.
fn yaw_pitch_roll(q: &[f64; 4]) -> [f64; 3] {
    let r = UnitQuaternion::new_normalize(Quaternion::new(q[3], q[0], q[1], q[2]))
        .to_rotation_matrix()
        .into_inner();
    [
        r[(0, 2)].atan2(r[(2, 2)]),
        (-r[(1, 2)]).clamp(-1.0, 1.0).asin(),
        r[(1, 0)].atan2(r[(1, 1)]),
    ]
}

/// `HH:MM:SS:FF.mmm` of frame `t` at `fps`.
fn timecode(t: usize, fps: f32) -> String {
    let frames = t as f64;
    let fps = f64::from(fps);
    let seconds = (frames / fps).floor();
    let within = frames - seconds * fps;
    let (ff, sub) = (within.floor(), within.fract());
    let s = seconds as u64;
    format!(
        "{:02}:{:02}:{:02}:{:02}.{:03}",
        s / 3600,
        s / 60 % 60,
        s % 60,
        ff as u64,
        (sub * 1000.0).round() as u64
    )
}

fn csv(
    w: &mut dyn Write,
    driver: &RigDriver,
    arkit: &ArkitMap,
    track: &RigTrack,
    fps: f32,
) -> std::io::Result<()> {
    write!(w, "Timecode,BlendShapeCount")?;
    for name in LIVE_LINK_FACE.iter().chain(&HEAD_AND_EYES) {
        write!(w, ",{name}")?;
    }
    writeln!(w)?;
    for t in 0..track.frame_count() {
        let count = LIVE_LINK_FACE.len() + HEAD_AND_EYES.len();
        write!(w, "{},{count}", timecode(t, fps))?;
        for v in arkit.values(track.weights_at(t)) {
            write!(w, ",{v:.6}")?;
        }
        let head = track.head.as_ref().map_or([0.0; 3], |h| {
            yaw_pitch_roll(&rig_head(&driver.placement, &h[t]).0)
        });
        for a in head.iter().chain(&[0.0; 6]) {
            write!(w, ",{a:.6}")?;
        }
        writeln!(w)?;
    }
    Ok(())
}

fn json(driver: &RigDriver, track: &RigTrack, fps: f32, units: Option<Units>) -> String {
    let placement = &driver.placement;
    let to_mm = units.map(|u| u.factor_to(Units::Millimetres));
    let frames = track.frame_count();
    let weights: Vec<&[f32]> = (0..frames).map(|t| track.weights_at(t)).collect();
    let head = track.head.as_ref().map(|h| {
        h.iter()
            .map(|pose| {
                let (rotation, translation) = rig_head(placement, pose);
                value!({ "rotation": rotation, "translation": translation })
            })
            .collect::<Vec<_>>()
    });
    let q = placement.rigid.rotation.into_inner();
    let t = placement.rigid.translation;
    let doc = value!({
        "names": driver.rig.names,
        "fps": fps,
        "frames": frames,
        "weights": weights,
        "head": head,
        "head_units": rig_units(units, placement.scale).map(Units::symbol),
        "residual_mm": to_mm.map(|f| track.residual.iter().map(|r| r * f).collect::<Vec<_>>()),
        "residual": track.residual,
        "rig": {
            "source": driver.rig.source.display().to_string(),
            "placement": {
                "scale": placement.scale,
                "rotation": [q.i, q.j, q.k, q.w],
                "translation": [t.x, t.y, t.z],
                "residual_rms": placement.residual_rms,
                "residual_rms_mm": to_mm.map(|f| placement.residual_rms * f),
            },
        },
    });
    format!("{doc}\n")
}

/// The rig's neutral and shapes as a morph animation of the fitted weights, in the rig's frame,
/// in metres where the units are known.
fn animation(
    driver: &RigDriver,
    track: &RigTrack,
    fps: f32,
    units: Option<Units>,
) -> MorphAnimation {
    let rig = &driver.rig;
    let placement = &driver.placement;
    let own = rig_units(units, placement.scale);
    let factor = own.map_or(1.0, |u| u.factor_to(Units::Metres));
    let scaled = |x: &[f32]| {
        x.iter()
            .map(|&v| (f64::from(v) * factor) as f32)
            .collect::<Vec<_>>()
    };
    let base = scaled(&rig.neutral);
    let targets = (0..rig.shape_count())
        .map(|i| MorphTarget {
            name: rig.names[i].clone(),
            displacement: scaled(rig.delta(i)),
            normals: None,
        })
        .collect();
    let pose_pivot = track.head.as_ref().and_then(|h| h.first()).map(|p| p.pivot);
    let pivot_rig = pose_pivot.map_or_else(Vector3::zeros, |c| {
        placement.to_rig(Vector3::from(c.map(f64::from)))
    });
    let head = track.head.as_ref().map(|h| {
        let mut previous: Option<[f32; 4]> = None;
        h.iter()
            .map(|pose| {
                let (r, t) = rig_head(placement, pose);
                let q = UnitQuaternion::new_normalize(Quaternion::new(r[3], r[0], r[1], r[2]));
                // y = R x + t = R (x − c) + (R c + t).
                let shift = (q * pivot_rig + Vector3::from(t)) * factor;
                let mut rotation = r.map(|x| x as f32);
                if previous
                    .is_some_and(|p| p.iter().zip(&rotation).map(|(a, b)| a * b).sum::<f32>() < 0.0)
                {
                    rotation = rotation.map(|x| -x);
                }
                previous = Some(rotation);
                HeadKey {
                    rotation,
                    translation: [shift.x as f32, shift.y as f32, shift.z as f32],
                }
            })
            .collect()
    });
    let normals = rig.topology.vertex_normals(&base);
    MorphAnimation {
        vertex_count: rig.vertex_count(),
        triangles: rig.topology.triangles(),
        base,
        normals,
        targets,
        times_secs: (0..track.frame_count())
            .map(|t| (t as f64 / f64::from(fps)) as f32)
            .collect(),
        weights: track.weights.clone(),
        pivot: (pivot_rig * factor).map(|x| x as f32).into(),
        head,
        metadata: value!({
            "version": env!("CARGO_PKG_VERSION"),
            "rig": rig.source.display().to_string(),
            "units": if own.is_some() { value!("m") } else { value!("the rig's units (unknown, not rescaled)") },
            "source_units": own.map(Units::symbol),
            "fps": fps,
            "weights": "the rig's shapes, fitted by facegen to the synthesized facial motion (facegen_core::rig)",
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timecodes_count_frames_within_the_second() {
        assert_eq!(timecode(0, 30.0), "00:00:00:00.000");
        assert_eq!(timecode(31, 30.0), "00:00:01:01.000");
        assert_eq!(timecode(30 * 3661 + 29, 30.0), "01:01:01:29.000");
    }

    #[test]
    fn yaw_pitch_roll_inverts_its_own_order() {
        let (yaw, pitch, roll) = (0.3, -0.2, 0.1);
        let q = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), yaw)
            * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), pitch)
            * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), roll);
        let q = q.into_inner();
        let got = yaw_pitch_roll(&[q.i, q.j, q.k, q.w]);
        for (a, b) in got.iter().zip([yaw, pitch, roll]) {
            assert!((a - b).abs() < 1e-12, "{got:?}");
        }
    }
}
