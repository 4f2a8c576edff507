//! Data out: sequences and meshes as obj frames, npy arrays and glTF animations, in the
//! layouts [`read`](crate::read) reads back.
//!
//! - [`write_obj`] / [`write_topology_obj`]: one mesh, `v` lines with 6 decimals then `f` lines
//!   with 1-based indices.
//! - [`write_obj_frames`]: a folder `frame_0000.obj, frame_0001.obj, ...` (4 digits, more when
//!   there are more than 10,000 frames), written in parallel.
//! - [`write_npy`]: float32, shape (frames, vertices, 3), C order.
//! - [`write_gltf`] ([`gltf`]): a synthesized sequence as one glTF morph-target animation
//!   (`.glb` / `.gltf`), written from the model and the request rather than from frames.
//! - [`write_rig`] ([`rig`]): a synthesized sequence as a blendshape rig's weights (Live Link
//!   Face CSV, JSON, or the rig itself as an animated glTF).
//!
//! Three submodules are public for their documentation, each the reference of what it writes:
//! [`gltf`] (the glTF file's layout), [`morph`] (the exact morph-target form of a synthesis,
//! [`MorphAnimation`], for writers of other formats) and [`rig`] (the CSV and JSON layouts).
//! Their items are re-exported here.
//!
//! [`write()`] writes a synthesis in the model's units (glTF: in metres, where the model knows
//! its units), or converts it to the units [`ExportOptions::units`] asks for (metres,
//! centimetres, millimetres: positions, head translations and the pivot scale by the ratio,
//! rotations do not change). Its frames play at
//! [`ExportOptions::fps`]; their count is the request's ([`Model::default_frames`] for the
//! mix's own length and rate).
//!
//! Every output is atomic: a file is written to a temporary file in the same folder and renamed
//! into place ([`write_atomically`], which the model and glTF writers use too); a folder of
//! frames is written to a temporary sibling folder and renamed into place. A failure leaves
//! neither a half-written output nor a temporary file behind. Parent folders are not created.

use std::fs::{self, File};
use std::io::{self, Write};
use std::path::Path;

use ndarray::ArrayView3;
use ndarray_npy::WriteNpyExt;

use crate::dataset::{Frames, Units};
use crate::error::{Error, Result};
use crate::fs::{create_temp_dir, sibling, write_atomically, write_to};
use crate::mesh::Topology;
use crate::model::Model;
use crate::par::prelude::*;
use crate::synthesize::Synthesis;

pub mod gltf;
pub mod morph;
mod reduce;
pub mod rig;
mod shading;

pub use self::gltf::{GltfFormat, GltfOptions, GltfSummary, write_animation, write_gltf};
pub use self::morph::{HeadKey, MorphAnimation, MorphTarget};
pub use self::reduce::TargetReduction;
pub use self::rig::{RigExportOptions, RigFormat, RigSummary, write_rig};
pub use self::shading::{AngleStats, ShadingError};

/// What an export writes: the one table from names and file extensions to writers, used by
/// `facegen export` and the viewer's export button alike.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// A folder of `frame_0000.obj, ...` ([`write_obj_frames`]).
    ObjFrames,
    /// One float32 array (frames, vertices, 3) ([`write_npy`]).
    Npy,
    /// Binary glTF, morph targets + animation ([`write_gltf`]).
    Glb,
    /// glTF JSON with the buffer embedded ([`write_gltf`]).
    Gltf,
}

impl Format {
    /// Every format, in the order `--format` lists them.
    pub const ALL: [Self; 4] = [Self::ObjFrames, Self::Npy, Self::Glb, Self::Gltf];

    /// The format an output path implies: `.npy`, `.glb`, `.gltf` (any case); anything else is
    /// a folder of obj frames.
    #[must_use]
    pub fn of_path(path: &Path) -> Self {
        let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
        Self::ALL
            .into_iter()
            .find(|f| f.extension().is_some_and(|x| x.eq_ignore_ascii_case(ext)))
            .unwrap_or(Self::ObjFrames)
    }

    /// The name `--format` takes: `obj`, `npy`, `glb`, `gltf`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::ObjFrames => "obj",
            Self::Npy => "npy",
            Self::Glb => "glb",
            Self::Gltf => "gltf",
        }
    }

    /// The file extension that implies this format (`None` for a folder of frames).
    #[must_use]
    pub fn extension(self) -> Option<&'static str> {
        match self {
            Self::ObjFrames => None,
            other => Some(other.name()),
        }
    }

    /// What a person reads: `obj frames`, `npy`, `glb`, `gltf`.
    #[must_use]
    pub fn description(self) -> &'static str {
        match self {
            Self::ObjFrames => "obj frames",
            other => other.name(),
        }
    }
}

impl std::str::FromStr for Format {
    type Err = Error;

    /// A [`Format::name`], any case; anything else is [`Error::UnknownName`].
    fn from_str(s: &str) -> Result<Self> {
        Self::ALL
            .into_iter()
            .find(|f| f.name().eq_ignore_ascii_case(s))
            .ok_or_else(|| Error::UnknownName {
                what: "format",
                found: s.to_owned(),
                allowed: Self::ALL.map(Self::name).to_vec(),
            })
    }
}

/// How to write an export.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExportOptions {
    /// `None`: the format the path implies ([`Format::of_path`]).
    pub format: Option<Format>,
    /// The rate the request's frames play at: keyframe `t` of a glTF animation is at `t / fps`
    /// seconds (obj frames and npy arrays hold no times). [`Model::default_fps`] is a mix's own
    /// rate; the frame count that fills a length at this rate is
    /// [`frames_for`](crate::synthesize::frames_for).
    pub fps: f32,
    /// Units to write positions in. `None`: metres for glTF (its unit: engines and viewers
    /// show true size) where the model knows its units, the model's own otherwise. Converting
    /// needs a model that knows its units ([`Model::units`]); positions, head translations and
    /// the pivot are scaled by [`Units::factor_to`], rotations are kept. A glTF file records
    /// the units it is in and the training data's (`asset.extras.facegen.units`,
    /// `source_units`).
    pub units: Option<Units>,
    /// glTF: give the morph targets normal deltas
    /// ([`MorphAnimation::fit_normal_deltas`]), so that engines shade each
    /// frame's shape rather than the first frame's.
    pub normals: bool,
    /// glTF: at most this many morph targets, the principal components of the motion
    /// ([`MorphAnimation::reduce_targets`]); `None`: the exact targets.
    pub max_targets: Option<usize>,
}

impl Default for ExportOptions {
    fn default() -> Self {
        Self {
            format: None,
            fps: GltfOptions::default().fps,
            units: None,
            normals: true,
            max_targets: None,
        }
    }
}

impl ExportOptions {
    /// The factor from the model's units to the ones written for `format` (see
    /// [`ExportOptions::units`]), and those units; an error when units are asked for and the
    /// model does not know its own.
    pub(crate) fn scale(&self, model: &Model, format: Format) -> Result<(f64, Option<Units>)> {
        let gltf = matches!(format, Format::Glb | Format::Gltf);
        let units = self
            .units
            .or_else(|| model.units().filter(|_| gltf).map(|_| Units::Metres));
        match (units, model.units()) {
            (None, own) => Ok((1.0, own)),
            (Some(to), Some(own)) => Ok((own.factor_to(to), Some(to))),
            (Some(to), None) => Err(Error::Config(format!(
                "cannot write positions in {to}: the model does not know the units of its \
                 training data (give them with `units` in dataset.toml or `facegen train \
                 --units` when training)"
            ))),
        }
    }
}

/// What [`write()`] wrote; its `Display` is the one-line summary the CLI and the viewer print.
#[derive(Clone, Debug, PartialEq)]
pub struct ExportSummary {
    /// What was written.
    pub format: Format,
    /// Where.
    pub path: std::path::PathBuf,
    /// Frames (glTF: keyframes).
    pub frames: usize,
    /// Vertices per frame.
    pub vertices: usize,
    /// The units the positions are in, where known.
    pub units: Option<Units>,
    /// glTF only: what the file holds and how well it shades.
    pub gltf: Option<GltfReport>,
}

/// What a glTF export holds, beside [`ExportSummary`]'s counts.
#[derive(Clone, Debug, PartialEq)]
pub struct GltfReport {
    /// Morph targets, file size.
    pub file: GltfSummary,
    /// Keyframes per second.
    pub fps: f32,
    /// How far an engine's normals are from each keyframe's true ones.
    pub shading: ShadingError,
    /// With [`ExportOptions::max_targets`], what the reduction did.
    pub reduced: Option<TargetReduction>,
}

impl std::fmt::Display for ExportSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let units = self.units.map_or(String::new(), |u| format!(" in {u}"));
        let Some(g) = &self.gltf else {
            return write!(
                f,
                "wrote {} frames of {} vertices{units} ({}) to {}",
                self.frames,
                self.vertices,
                self.format.description(),
                self.path.display()
            );
        };
        write!(
            f,
            "wrote {} keyframes at {} fps, {} vertices{units}, {} morph targets ({}, {} bytes) to {}",
            g.file.frames,
            g.fps,
            g.file.vertices,
            g.file.targets,
            self.format.description(),
            g.file.bytes,
            self.path.display()
        )?;
        if let Some(r) = &g.reduced {
            write!(f, "\n  {}", r.describe(self.units))?;
        }
        match g.shading.with_deltas {
            Some(with) => write!(
                f,
                "\n  normals against each keyframe's true ones: {with} (without normal deltas: {})",
                g.shading.without_deltas
            ),
            None => write!(
                f,
                "\n  normals against each keyframe's true ones: {} (no normal deltas)",
                g.shading.without_deltas
            ),
        }
    }
}

/// Synthesizes `request` and writes it to `path` in the format `options` names (or the path
/// implies): frames for obj and npy, the exact morph-target form for glTF, in the units
/// `options` asks for ([`ExportOptions::units`]: by default the model's, metres for glTF), with
/// normal deltas and at most [`ExportOptions::max_targets`] targets for glTF. Atomic.
pub fn write(
    path: &Path,
    model: &Model,
    request: &Synthesis,
    options: &ExportOptions,
) -> Result<ExportSummary> {
    let format = options.format.unwrap_or_else(|| Format::of_path(path));
    let (factor, units) = options.scale(model, format)?;
    let container = match format {
        Format::Glb => Some(GltfFormat::Glb),
        Format::Gltf => Some(GltfFormat::Gltf),
        Format::ObjFrames | Format::Npy => None,
    };
    if let Some(container) = container {
        let mut animation = MorphAnimation::new(model, request, options.fps)?;
        if units != model.units() {
            animation.rescale(factor, units);
        }
        let reduced = options.max_targets.map(|n| animation.reduce_targets(n));
        if options.normals {
            animation.fit_normal_deltas();
        }
        let file = write_animation(path, &animation, container)?;
        return Ok(ExportSummary {
            format,
            path: path.to_owned(),
            frames: file.frames,
            vertices: file.vertices,
            units,
            gltf: Some(GltfReport {
                file,
                fps: options.fps,
                shading: animation.shading_error(),
                reduced,
            }),
        });
    }
    let mut frames = model.synthesize(request)?;
    if units != model.units() {
        frames
            .positions
            .par_iter_mut()
            .for_each(|p| *p = (f64::from(*p) * factor) as f32);
    }
    if format == Format::Npy {
        write_npy(path, &frames)?;
    } else {
        write_obj_frames(path, model.topology(), &frames)?;
    }
    Ok(ExportSummary {
        format,
        path: path.to_owned(),
        frames: frames.count,
        vertices: frames.vertex_count,
        units,
        gltf: None,
    })
}

/// Writes one mesh as obj: `v x y z` lines with 6 decimals, then `f` lines, 1-based.
/// `positions` holds `3 * topology.vertex_count` floats.
pub fn write_obj(path: &Path, topology: &Topology, positions: &[f32]) -> Result<()> {
    check_mesh(path, topology, positions)?;
    write_atomically(path, |w| obj_text(w, topology, positions))
}

/// Writes the shared faces as `topology.obj` (with `positions`, e.g. the neutral face, as its
/// vertices); the same as [`write_obj`].
pub fn write_topology_obj(path: &Path, topology: &Topology, positions: &[f32]) -> Result<()> {
    write_obj(path, topology, positions)
}

/// Writes `frames` as `dir/frame_0000.obj, ...`, in parallel. `dir` is created, or replaced if
/// it exists and holds nothing but `frame_*.obj` files; a folder holding anything else is
/// refused, not emptied.
pub fn write_obj_frames(dir: &Path, topology: &Topology, frames: &Frames) -> Result<()> {
    check_frames(dir, frames)?;
    let per_frame = 3 * frames.vertex_count;
    if frames.count > 0 {
        check_mesh(dir, topology, &frames.positions[..per_frame])?;
    }
    let existing = match fs::metadata(dir) {
        Ok(meta) if meta.is_dir() => {
            check_only_frames(dir)?;
            true
        }
        Ok(_) => {
            return Err(Error::format(
                dir,
                "exists and is not a folder; refusing to replace it with frames",
            ));
        }
        Err(e) if e.kind() == io::ErrorKind::NotFound => false,
        Err(e) => return Err(Error::io(dir, e)),
    };

    let digits = frames.count.saturating_sub(1).to_string().len().max(4);
    let temp = create_temp_dir(dir).map_err(|e| Error::io(dir, e))?;
    let written = (0..frames.count).into_par_iter().try_for_each(|t| {
        let path = temp.join(frame_name(t, digits));
        let file = File::create_new(&path).map_err(|e| Error::io(&path, e))?;
        write_to(file, |w| obj_text(w, topology, frames.frame(t))).map_err(|e| Error::io(&path, e))
    });
    if let Err(e) = written {
        let _ = fs::remove_dir_all(&temp);
        return Err(e);
    }
    if existing {
        replace_dir(dir, &temp)
    } else {
        fs::rename(&temp, dir).map_err(|e| {
            let _ = fs::remove_dir_all(&temp);
            Error::io(dir, e)
        })
    }
}

/// Writes `frames` as a float32 npy array of shape (frames, vertices, 3).
pub fn write_npy(path: &Path, frames: &Frames) -> Result<()> {
    check_frames(path, frames)?;
    let view = ArrayView3::from_shape(
        (frames.count, frames.vertex_count, 3),
        frames.positions.as_slice(),
    )
    .map_err(|e| {
        Error::format(
            path,
            format!("positions do not form (frames, vertices, 3): {e}"),
        )
    })?;
    write_atomically(path, |w| view.write_npy(w).map_err(io::Error::other))
}

// ---------------------------------------------------------------------------------------------

fn frame_name(t: usize, digits: usize) -> String {
    format!("frame_{t:0digits$}.obj")
}

fn is_frame_name(name: &str) -> bool {
    name.starts_with("frame_")
        && Path::new(name)
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("obj"))
}

/// Refuses to replace a folder that holds anything but `frame_*.obj` files.
fn check_only_frames(dir: &Path) -> Result<()> {
    for entry in fs::read_dir(dir).map_err(|e| Error::io(dir, e))? {
        let entry = entry.map_err(|e| Error::io(dir, e))?;
        let is_file = entry.file_type().is_ok_and(|t| t.is_file());
        let name = entry.file_name();
        if !(is_file && name.to_str().is_some_and(is_frame_name)) {
            return Err(Error::format(
                dir,
                format!(
                    "the folder exists and holds {}, which is not a frame_*.obj file; refusing \
                     to replace it (choose a new or empty folder)",
                    name.to_string_lossy()
                ),
            ));
        }
    }
    Ok(())
}

/// Swaps the finished `temp` folder in for `dir` (which holds only old frames) and deletes the
/// old frames. Two renames: in between, `dir` briefly does not exist; if the second fails the old
/// folder is put back.
fn replace_dir(dir: &Path, temp: &Path) -> Result<()> {
    let old = sibling(dir, "facegen-old").map_err(|e| Error::io(dir, e))?;
    if let Err(e) = fs::rename(dir, &old) {
        let _ = fs::remove_dir_all(temp);
        return Err(Error::io(dir, e));
    }
    if let Err(e) = fs::rename(temp, dir) {
        let _ = fs::rename(&old, dir);
        let _ = fs::remove_dir_all(temp);
        return Err(Error::io(dir, e));
    }
    // Delete only what was checked to be frames, so a file added meanwhile survives.
    let removed = fs::read_dir(&old).and_then(|entries| {
        for entry in entries {
            let entry = entry?;
            if entry.file_name().to_str().is_some_and(is_frame_name) {
                fs::remove_file(entry.path())?;
            }
        }
        fs::remove_dir(&old)
    });
    removed.map_err(|e| {
        Error::io(
            &old,
            io::Error::new(
                e.kind(),
                format!(
                    "the new frames are in {}, but the folder of the old ones could not be \
                     removed: {e}",
                    dir.display()
                ),
            ),
        )
    })
}

/// Checks that `frames.positions` holds `count * vertex_count * 3` floats.
fn check_frames(path: &Path, frames: &Frames) -> Result<()> {
    let expected = frames.count.checked_mul(3 * frames.vertex_count);
    if expected != Some(frames.positions.len()) {
        return Err(Error::format(
            path,
            format!(
                "cannot write {} frames of {} vertices from {} position values",
                frames.count,
                frames.vertex_count,
                frames.positions.len()
            ),
        ));
    }
    Ok(())
}

/// Checks that `positions` and the faces fit `topology.vertex_count`.
fn check_mesh(path: &Path, topology: &Topology, positions: &[f32]) -> Result<()> {
    let v = topology.vertex_count;
    if positions.len() != 3 * v {
        return Err(Error::format(
            path,
            format!(
                "cannot write {} position values for a topology of {v} vertices ({} expected)",
                positions.len(),
                3 * v
            ),
        ));
    }
    if let Some((f, i)) = topology
        .faces
        .iter()
        .enumerate()
        .find_map(|(f, face)| face.iter().find(|&&i| i as usize >= v).map(|&i| (f, i)))
    {
        return Err(Error::format(
            path,
            format!("face {f} refers to vertex {i}, but the topology has {v} vertices"),
        ));
    }
    Ok(())
}

/// The obj text of one mesh.
fn obj_text(w: &mut dyn Write, topology: &Topology, positions: &[f32]) -> io::Result<()> {
    writeln!(
        w,
        "# facegen: {} vertices, {} faces",
        topology.vertex_count,
        topology.faces.len()
    )?;
    for p in positions.chunks_exact(3) {
        writeln!(w, "v {:.6} {:.6} {:.6}", p[0], p[1], p[2])?;
    }
    for face in &topology.faces {
        w.write_all(b"f")?;
        for &i in face {
            write!(w, " {}", u64::from(i) + 1)?;
        }
        w.write_all(b"\n")?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::read::read_sequence;

    fn mesh() -> (Topology, Frames) {
        let topology = Topology {
            vertex_count: 5,
            faces: vec![vec![0, 1, 2, 3], vec![4, 3, 2]],
        };
        let positions = (0..4 * 5 * 3)
            .map(|i| (i as f32 * 0.371_234_5).sin() * 12.345_678 - 0.000_000_4)
            .collect();
        let frames = Frames {
            count: 4,
            vertex_count: 5,
            positions,
        };
        (topology, frames)
    }

    fn names(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    #[test]
    fn obj_frames_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("seq");
        let (topology, frames) = mesh();
        write_obj_frames(&out, &topology, &frames).unwrap();
        assert_eq!(
            names(&out),
            [
                "frame_0000.obj",
                "frame_0001.obj",
                "frame_0002.obj",
                "frame_0003.obj"
            ]
        );
        assert_eq!(names(dir.path()), ["seq"], "no temporary folder is left");
        let (read_topology, read_frames) = read_sequence(&out).unwrap();
        assert_eq!(read_topology, topology);
        assert_eq!((read_frames.count, read_frames.vertex_count), (4, 5));
        // 6 decimals: within half a unit in the 6th decimal, plus f32 rounding of the value read.
        for (a, b) in frames.positions.iter().zip(&read_frames.positions) {
            assert!(
                (a - b).abs() <= 0.5e-6 + 2.0 * f32::EPSILON * a.abs(),
                "{a} vs {b}"
            );
        }
    }

    #[test]
    fn obj_frames_replace_frames_but_not_other_files() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("seq");
        let (topology, mut frames) = mesh();
        fs::create_dir(&out).unwrap();
        for name in ["frame_0000.obj", "frame_0007.obj"] {
            fs::write(out.join(name), "old").unwrap();
        }
        frames.count = 3;
        frames.positions.truncate(3 * 5 * 3);
        write_obj_frames(&out, &topology, &frames).unwrap();
        assert_eq!(
            names(&out),
            ["frame_0000.obj", "frame_0001.obj", "frame_0002.obj"]
        );
        assert_eq!(names(dir.path()), ["seq"]);

        fs::write(out.join("notes.txt"), "mine").unwrap();
        let e = write_obj_frames(&out, &topology, &frames)
            .unwrap_err()
            .to_string();
        assert!(e.contains("notes.txt") && e.contains("refusing"), "{e}");
        assert_eq!(fs::read_to_string(out.join("notes.txt")).unwrap(), "mine");
        assert_eq!(names(dir.path()), ["seq"]);
    }

    #[test]
    fn frame_names_widen_past_9999() {
        assert_eq!(frame_name(7, 4), "frame_0007.obj");
        let digits = 10_001_usize.saturating_sub(1).to_string().len().max(4);
        assert_eq!(frame_name(10_000, digits), "frame_10000.obj");
        assert_eq!(frame_name(3, digits), "frame_00003.obj");
    }

    #[test]
    fn npy_round_trip_is_exact() {
        let dir = tempfile::tempdir().unwrap();
        let (topology, frames) = mesh();
        write_topology_obj(&dir.path().join("topology.obj"), &topology, frames.frame(0)).unwrap();
        let path = dir.path().join("smile.npy");
        write_npy(&path, &frames).unwrap();
        let (read_topology, read_frames) = read_sequence(&path).unwrap();
        assert_eq!(read_frames, frames);
        assert_eq!(read_topology, topology);
    }

    #[test]
    fn failed_writes_leave_nothing_behind() {
        let dir = tempfile::tempdir().unwrap();
        let (topology, frames) = mesh();
        let file = dir.path().join("a_file");
        fs::write(&file, "x").unwrap();
        assert!(write_obj(&file.join("m.obj"), &topology, frames.frame(0)).is_err());
        assert!(write_npy(&file.join("m.npy"), &frames).is_err());
        assert!(write_obj_frames(&file.join("seq"), &topology, &frames).is_err());
        assert!(write_obj_frames(&file, &topology, &frames).is_err());
        assert_eq!(names(dir.path()), ["a_file"]);
        assert_eq!(fs::read_to_string(&file).unwrap(), "x");

        // A writer that fails midway: the old file stays, the temporary file goes.
        let target = dir.path().join("model.bin");
        fs::write(&target, "old").unwrap();
        let e = write_atomically(&target, |w| {
            w.write_all(b"half")?;
            Err(io::Error::other("disk full"))
        })
        .unwrap_err();
        assert!(e.to_string().contains("disk full"), "{e}");
        assert_eq!(fs::read_to_string(&target).unwrap(), "old");
        assert_eq!(names(dir.path()), ["a_file", "model.bin"]);

        // Mismatched sizes are refused before anything is created.
        assert!(write_obj(&dir.path().join("m.obj"), &topology, &frames.positions).is_err());
        assert_eq!(names(dir.path()), ["a_file", "model.bin"]);
    }
}
