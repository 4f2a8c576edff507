//! Data in: tracked face-mesh sequences from a dataset folder.
//!
//! Every sequence of a dataset shares one [`Topology`]. Vertex correspondence is by the order of
//! the `v` lines of an obj file, the rows of an npy array or the `POSITION` accessor of a glTF
//! mesh, and that order is preserved exactly
//! (general obj loaders such as tobj reorder vertices and drop unreferenced ones, so facegen
//! parses obj itself).
//!
//! # Layouts
//!
//! Without a `dataset.toml`, [`read_dataset`] walks the folder:
//!
//! ```text
//! <root>/topology.obj                  optional: the faces (and vertex count) of every sequence
//! <root>/<person>/<expression>/*.obj   one obj per frame, frames in natural sort order
//! <root>/<person>/<expression>.npy     float32 or float64, shape (frames, vertices, 3)
//! <root>/<person>/<expression>.glb     a morph-target animation (also .gltf), see below
//! ```
//!
//! Sequences are sorted by person, then expression, in natural order (`p2` before `p10`); frames
//! of an obj folder likewise (`frame_2.obj` before `frame_10.obj`). npy sequences take their faces
//! from `<root>/topology.obj`, which must then exist; obj and glTF sequences take them from it
//! when it exists and otherwise from the first sequence (its first frame; a glTF file's
//! triangles). Only the `v` lines of the
//! other frames are read (their `f` lines are skipped, not checked).
//!
//! npy files may be little- or big-endian, C or Fortran order; they must have exactly the
//! `frames x vertices x 3` values their header announces.
//!
//! # `dataset.toml`
//!
//! An optional manifest at the root names the sequences explicitly:
//!
//! ```toml
//! fps = 30                    # optional: frame rate of every sequence (frames per second)
//! topology = "topology.obj"   # optional: faces file, relative to the root
//!                             #   (default: <root>/topology.obj where it exists)
//!
//! [[sequence]]
//! person = "alice"
//! expression = "smile"
//! path = "alice/smile"        # an obj-frame folder, an .npy or a .glb/.gltf file, relative to the root
//! fps = 60                    # optional: overrides the top-level fps for this sequence
//!                             #   (a glTF animation is then sampled at this rate)
//! ```
//!
//! When it exists it is the whole dataset: exactly its sequences are read, in its order, and the
//! rest of the tree is not looked at. Unknown keys, duplicate (person, expression) pairs, empty
//! labels, a non-positive fps and a missing path are errors. Without a manifest, `fps` is `None`
//! (except for a glTF file with evenly spaced keyframes: their rate).
//!
//! # What is read, what is ignored, what is an error
//!
//! Valid data is never silently dropped. While walking the folder facegen ignores only names that
//! are never data: hidden files and folders (`.*`), `README*`, `LICENSE*`, `LICENCE*`, `COPYING*`,
//! `CHANGELOG*`, `Thumbs.db`, `desktop.ini`, and files ending in `.json` (e.g.
//! `ground_truth.json`), `.md`, `.mtl`, `.png`, `.jpg`, `.jpeg` (obj materials and textures), plus
//! `dataset.toml` and `topology.obj` at the root. A name with a data extension (`.obj`, `.npy`,
//! `.glb`, `.gltf`) is always data, whatever its stem. Anything else (a `.txt` frame list, a
//! folder inside an expression folder, an `.npy` at the root) is an error that names it.
//!
//! # glTF sequences
//!
//! A `.glb` or `.gltf` (external buffers beside it, or data URIs) holding a mesh with morph targets
//! and an animation of their weights, as ARKit-style captures exported from Blender or a capture
//! app, and as `facegen export --format glb` writes. The mesh is the node whose mesh has morph
//! targets (when several have, the one whose weights are animated; more than one is an error); its
//! primitives (triangles) are concatenated, and the order of their `POSITION` accessors is the
//! vertex order. The animation is the first one with a `weights` channel on that node. Frames are
//! sampled at that channel's keyframe times, or, with an fps from `dataset.toml`, from its first
//! to its last keyframe at that rate; at each time the morphed mesh is moved by the node
//! transforms of the mesh node and its ancestors, animated by the same animation's translation,
//! rotation and scale channels: that is the head motion, in world coordinates. Skinned meshes,
//! other primitive modes and required extensions the `gltf` crate does not know are errors.
//! The faces of a glTF sequence are its triangles; only its vertex count is checked against the
//! dataset's topology.
//!
//! # The obj subset
//!
//! `v x y z` lines in file order (a 4th `w` or colour values are ignored); `f` lines with `i`,
//! `i/j`, `i//k` and `i/j/k` vertices, negative (relative) indices included; `vn vt vp o g s
//! usemtl mtllib` lines and `#` comments are ignored; any other statement (e.g. `l`, `cstype`)
//! is an error. Line continuations (`\` at the end of a line) are not supported.
//!
//! # Cost
//!
//! Files and frames are read in parallel (rayon). Positions are stored once, as `f32`, in place:
//! each obj frame is parsed straight into its slot of the sequence's buffer, and a float64 npy is
//! converted in chunks of 64 Ki values, so no second full copy is ever held.

use std::cmp::Ordering;
use std::ffi::OsString;
use std::fmt::Write as _;
use std::fs::{self, File};
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use ndarray_npy::npy::header::Header as NpyFileHeader;
use rayon::prelude::*;
use serde::Deserialize;

use crate::error::{Error, Result};
use crate::mesh::Topology;

mod gltf;

/// The frames of one sequence: `count` frames of `vertex_count` vertices, frame-major,
/// `x, y, z` interleaved, world coordinates, the data's units.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Frames {
    pub count: usize,
    pub vertex_count: usize,
    pub positions: Vec<f32>,
}

impl Frames {
    /// Positions of frame `t` (`3 * vertex_count` floats).
    #[must_use]
    pub fn frame(&self, t: usize) -> &[f32] {
        let n = 3 * self.vertex_count;
        &self.positions[t * n..(t + 1) * n]
    }
}

/// One performance: a person performing an expression type, neutral to neutral.
#[derive(Clone, Debug, PartialEq)]
pub struct Sequence {
    pub person: String,
    pub expression: String,
    /// Frames per second where the data says so.
    pub fps: Option<f32>,
    /// The file or folder the frames came from (for messages).
    pub source: PathBuf,
    pub frames: Frames,
}

/// Every sequence of a dataset folder.
#[derive(Clone, Debug, PartialEq)]
pub struct Dataset {
    pub root: PathBuf,
    pub topology: Topology,
    pub sequences: Vec<Sequence>,
}

impl Dataset {
    /// Person labels in order of first appearance.
    #[must_use]
    pub fn persons(&self) -> Vec<String> {
        unique(self.sequences.iter().map(|s| s.person.as_str()))
    }

    /// Expression labels in order of first appearance.
    #[must_use]
    pub fn expressions(&self) -> Vec<String> {
        unique(self.sequences.iter().map(|s| s.expression.as_str()))
    }

    /// Total number of frames over all sequences.
    #[must_use]
    pub fn frame_count(&self) -> usize {
        self.sequences.iter().map(|s| s.frames.count).sum()
    }

    /// The sequence of `person` performing `expression`, if the dataset has it.
    #[must_use]
    pub fn sequence(&self, person: &str, expression: &str) -> Option<&Sequence> {
        self.sequences
            .iter()
            .find(|s| s.person == person && s.expression == expression)
    }

    /// One line for people: `9 sequences, 3 persons (A, B, C), 3 expressions (smile, ...),
    /// 1,234 frames, 2,345 vertices, 2,300 faces`.
    #[must_use]
    pub fn summary(&self) -> String {
        let persons = self.persons();
        let expressions = self.expressions();
        format!(
            "{}, {} ({}), {} ({}), {}, {}, {}",
            counted(self.sequences.len(), "sequence"),
            counted(persons.len(), "person"),
            label_list(&persons),
            counted(expressions.len(), "expression"),
            label_list(&expressions),
            counted(self.frame_count(), "frame"),
            counted(self.topology.vertex_count, "vertex"),
            counted(self.topology.faces.len(), "face"),
        )
    }
}

fn unique<'a>(labels: impl Iterator<Item = &'a str>) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for l in labels {
        if !out.iter().any(|o| o == l) {
            out.push(l.to_owned());
        }
    }
    out
}

/// `1,234 frames`, `1 frame`, `2 vertices`.
fn counted(n: usize, noun: &str) -> String {
    let digits = n.to_string();
    let mut grouped = String::with_capacity(digits.len() + digits.len() / 3);
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i).is_multiple_of(3) {
            grouped.push(',');
        }
        grouped.push(c);
    }
    let noun = match (n, noun) {
        (1, _) => noun.to_owned(),
        (_, "vertex") => "vertices".to_owned(),
        _ => format!("{noun}s"),
    };
    format!("{grouped} {noun}")
}

/// Labels joined by `, `; long lists end in `... (N more)`.
fn label_list(labels: &[String]) -> String {
    const SHOWN: usize = 8;
    let mut out = labels
        .iter()
        .take(SHOWN)
        .map(String::as_str)
        .collect::<Vec<_>>()
        .join(", ");
    if labels.len() > SHOWN {
        let _ = write!(out, ", ... ({} more)", labels.len() - SHOWN);
    }
    out
}

/// Name of the optional manifest at a dataset's root.
pub const MANIFEST_FILE: &str = "dataset.toml";
/// Name of the file that holds the faces shared by the sequences of a folder.
pub const TOPOLOGY_FILE: &str = "topology.obj";
/// The fewest frames a sequence may have (neutral, at least one expressive frame, neutral).
pub const MIN_FRAMES: usize = 3;

/// Reads every sequence of a dataset folder (layouts and rules in the [module docs](self)).
pub fn read_dataset(root: &Path) -> Result<Dataset> {
    let meta = fs::metadata(root).map_err(|e| Error::io(root, e))?;
    if !meta.is_dir() {
        return Err(Error::format(root, "a dataset is a folder, this is a file"));
    }
    let manifest_path = root.join(MANIFEST_FILE);
    let (plans, topology_file) = if manifest_path.is_file() {
        plan_from_manifest(root, &manifest_path)?
    } else {
        let topology = root.join(TOPOLOGY_FILE);
        (
            plan_from_tree(root)?,
            topology.is_file().then_some(topology),
        )
    };

    if topology_file.is_none()
        && let Some(npy) = plans.iter().find(|p| matches!(p.source, Source::Npy(_)))
    {
        return Err(Error::format(
            &npy.path,
            format!(
                "an .npy sequence takes its faces from {}, which does not exist",
                root.join(TOPOLOGY_FILE).display()
            ),
        ));
    }
    let first = plans
        .first()
        .ok_or_else(|| Error::format(root, "no sequences found"))?;
    let (topology, topology_source) = resolve_topology(topology_file, &first.source)?;

    let sources: Vec<&Source> = plans.iter().map(|p| &p.source).collect();
    let frames = read_sources(&topology, &topology_source, &sources)?;
    let sequences = plans
        .into_iter()
        .zip(frames)
        .map(|(plan, frames)| Sequence {
            person: plan.person,
            expression: plan.expression,
            fps: plan.fps,
            source: plan.path,
            frames,
        })
        .collect();
    Ok(Dataset {
        root: root.to_path_buf(),
        topology,
        sequences,
    })
}

/// Reads one sequence given directly: a folder of obj frames (faces from its first frame), or an
/// `.npy` file whose faces come from `topology.obj` in the same folder or, failing that, its
/// parent.
pub fn read_sequence(path: &Path) -> Result<(Topology, Frames)> {
    let meta = fs::metadata(path).map_err(|e| Error::io(path, e))?;
    let format = if meta.is_dir() {
        SequenceFormat::ObjFolder
    } else {
        SequenceFormat::of_file(path).ok_or_else(|| {
            Error::format(
                path,
                "not a sequence: expected a folder of .obj frames, an .npy file or a .glb/.gltf file",
            )
        })?
    };
    let source = plan_source(path, format, None)?;
    let topology_file = match format {
        SequenceFormat::ObjFolder | SequenceFormat::Gltf => None,
        SequenceFormat::Npy => {
            let here = path.parent().unwrap_or(Path::new("")).join(TOPOLOGY_FILE);
            let above = path
                .parent()
                .and_then(Path::parent)
                .map(|p| p.join(TOPOLOGY_FILE));
            let found = std::iter::once(&here)
                .chain(above.as_ref())
                .find(|p| p.is_file());
            let Some(found) = found else {
                let above = above.map_or_else(
                    || "(no parent folder)".to_owned(),
                    |p| p.display().to_string(),
                );
                return Err(Error::format(
                    path,
                    format!(
                        "an .npy sequence takes its faces from a {TOPOLOGY_FILE}, found none \
                         (looked at {} and {above})",
                        here.display()
                    ),
                ));
            };
            Some(found.clone())
        }
    };
    let (topology, topology_source) = resolve_topology(topology_file, &source)?;
    let mut frames = read_sources(&topology, &topology_source, &[&source])?;
    let frames = frames
        .pop()
        .ok_or_else(|| Error::format(path, "no frames read"))?;
    Ok((topology, frames))
}

/// Reads one obj mesh: its vertices in file order (`x, y, z` interleaved) and its faces.
pub fn read_obj(path: &Path) -> Result<(Topology, Vec<f32>)> {
    let bytes = fs::read(path).map_err(|e| Error::io(path, e))?;
    let mut positions = Vec::new();
    let mut faces = Vec::new();
    let vertex_count = parse_obj(
        &bytes,
        path,
        None,
        Positions::Grow(&mut positions),
        Some(&mut faces),
    )?;
    Ok((
        Topology {
            vertex_count,
            faces,
        },
        positions,
    ))
}

/// Natural order: runs of ASCII digits compare as numbers (`frame_2` < `frame_10`), everything
/// else byte-wise; names equal as numbers (`a01`, `a1`) fall back to byte order, so the order is
/// total and deterministic.
#[must_use]
pub fn natural_cmp(a: &str, b: &str) -> Ordering {
    let (mut x, mut y) = (a.as_bytes(), b.as_bytes());
    loop {
        match (x.first(), y.first()) {
            (None, None) => return a.cmp(b),
            (None, Some(_)) => return Ordering::Less,
            (Some(_), None) => return Ordering::Greater,
            (Some(p), Some(q)) if p.is_ascii_digit() && q.is_ascii_digit() => {
                let (dx, rx) = split_digits(x);
                let (dy, ry) = split_digits(y);
                let (nx, ny) = (trim_zeros(dx), trim_zeros(dy));
                let order = nx.len().cmp(&ny.len()).then_with(|| nx.cmp(ny));
                if order != Ordering::Equal {
                    return order;
                }
                (x, y) = (rx, ry);
            }
            (Some(p), Some(q)) => {
                if p != q {
                    return p.cmp(q);
                }
                (x, y) = (&x[1..], &y[1..]);
            }
        }
    }
}

fn split_digits(s: &[u8]) -> (&[u8], &[u8]) {
    let n = s.iter().take_while(|b| b.is_ascii_digit()).count();
    s.split_at(n)
}

fn trim_zeros(s: &[u8]) -> &[u8] {
    let n = s.iter().take_while(|&&b| b == b'0').count();
    &s[n..]
}

// ---------------------------------------------------------------------------------------------
// Finding the sequences

/// How one sequence is stored.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum SequenceFormat {
    /// A folder of `.obj` files, one per frame.
    ObjFolder,
    /// One `.npy` array (frames, vertices, 3).
    Npy,
    /// One `.glb` / `.gltf` morph-target animation ([`gltf`]).
    Gltf,
}

impl SequenceFormat {
    /// The format of a sequence *file*, by extension; `None` when it is not a sequence file.
    ///
    /// This match is the extension point for new formats: add a variant here, its header reader
    /// in [`plan_source`] and its frame reader in [`Job::run`].
    fn of_file(path: &Path) -> Option<Self> {
        match extension(path).as_deref() {
            Some("npy") => Some(Self::Npy),
            Some("glb" | "gltf") => Some(Self::Gltf),
            _ => None,
        }
    }
}

/// Where one sequence's frames come from, with what was learnt before reading them.
#[derive(Debug)]
enum Source {
    /// The frame files, in order.
    Obj(Vec<PathBuf>),
    Npy(NpyHeader),
    Gltf(gltf::GltfHeader),
}

impl Source {
    fn frame_count(&self) -> usize {
        match self {
            Source::Obj(paths) => paths.len(),
            Source::Npy(header) => header.frames,
            Source::Gltf(header) => header.frames,
        }
    }

    /// The frame rate the data itself states (a glTF file's evenly spaced keyframes).
    fn fps(&self) -> Option<f32> {
        match self {
            Source::Gltf(header) => header.fps,
            Source::Obj(_) | Source::Npy(_) => None,
        }
    }
}

/// One sequence to read, and its labels.
#[derive(Debug)]
struct Plan {
    person: String,
    expression: String,
    fps: Option<f32>,
    path: PathBuf,
    source: Source,
}

/// Lists a sequence's frames or reads its npy header or glTF file, and checks the frame count.
/// `fps`: the rate a glTF animation is sampled at (`None`: at its keyframes).
fn plan_source(path: &Path, format: SequenceFormat, fps: Option<f32>) -> Result<Source> {
    let source = match format {
        SequenceFormat::ObjFolder => Source::Obj(obj_frames(path)?),
        SequenceFormat::Npy => Source::Npy(NpyHeader::read(path)?),
        SequenceFormat::Gltf => Source::Gltf(gltf::GltfHeader::read(path, fps)?),
    };
    let n = source.frame_count();
    if n < MIN_FRAMES {
        return Err(Error::format(
            path,
            format!("a sequence needs at least {MIN_FRAMES} frames, found {n}"),
        ));
    }
    Ok(source)
}

/// What the messages say about ignored names.
const IGNORED: &str = "facegen ignores only hidden files, README*, LICENSE*, COPYING*, CHANGELOG*, \
                       .json, .md, .mtl and image files";

/// A folder entry that is not hidden.
struct Entry {
    name: OsString,
    path: PathBuf,
    is_dir: bool,
}

impl Entry {
    fn lossy(&self) -> String {
        self.name.to_string_lossy().into_owned()
    }

    /// The name as a person or expression label.
    fn label(&self) -> Result<String> {
        let name = if self.is_dir {
            Some(self.name.as_os_str())
        } else {
            self.path.file_stem()
        };
        name.and_then(|n| n.to_str())
            .map(str::to_owned)
            .ok_or_else(|| Error::format(&self.path, "the name is not valid UTF-8"))
    }
}

/// The entries of `dir` except hidden ones, in natural order of their names.
fn list_dir(dir: &Path) -> Result<Vec<Entry>> {
    let mut out = Vec::new();
    for entry in fs::read_dir(dir).map_err(|e| Error::io(dir, e))? {
        let entry = entry.map_err(|e| Error::io(dir, e))?;
        let name = entry.file_name();
        if name.as_encoded_bytes().starts_with(b".") {
            continue;
        }
        let path = entry.path();
        // Follows symbolic links: a linked data folder is data.
        let meta = fs::metadata(&path).map_err(|e| Error::io(&path, e))?;
        out.push(Entry {
            name,
            path,
            is_dir: meta.is_dir(),
        });
    }
    out.sort_by(|a, b| natural_cmp(&a.lossy(), &b.lossy()));
    Ok(out)
}

/// The lower-case extension of a path.
fn extension(path: &Path) -> Option<String> {
    path.extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
}

/// Names that are never data (see the module docs). Only asked about files whose extension is
/// not a data extension.
fn is_non_data_file(name: &str) -> bool {
    const PREFIXES: &[&str] = &["readme", "license", "licence", "copying", "changelog"];
    const NAMES: &[&str] = &["thumbs.db", "desktop.ini"];
    const EXTENSIONS: &[&str] = &["json", "md", "mtl", "png", "jpg", "jpeg"];
    let lower = name.to_ascii_lowercase();
    NAMES.contains(&lower.as_str())
        || PREFIXES.iter().any(|p| lower.starts_with(p))
        || lower
            .rsplit_once('.')
            .is_some_and(|(_, ext)| EXTENSIONS.contains(&ext))
}

/// The `.obj` frames of an expression folder, in natural order.
fn obj_frames(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut frames = Vec::new();
    for entry in list_dir(dir)? {
        if entry.is_dir {
            return Err(Error::format(
                &entry.path,
                "unexpected folder inside an expression folder, which should hold only .obj \
                 frames",
            ));
        }
        if extension(&entry.path).as_deref() == Some("obj") {
            frames.push(entry.path);
        } else if SequenceFormat::of_file(&entry.path).is_some() {
            return Err(Error::format(
                &entry.path,
                "a sequence file inside an expression folder, which should hold only .obj frames",
            ));
        } else if !is_non_data_file(&entry.lossy()) {
            return Err(Error::format(
                &entry.path,
                format!(
                    "unexpected file in an expression folder, which should hold only .obj \
                     frames ({IGNORED})"
                ),
            ));
        }
    }
    if frames.is_empty() {
        return Err(Error::format(
            dir,
            "no .obj frames in this expression folder",
        ));
    }
    Ok(frames)
}

/// The sequences of a dataset folder without a manifest, sorted by person, then expression.
fn plan_from_tree(root: &Path) -> Result<Vec<Plan>> {
    let mut plans = Vec::new();
    for entry in list_dir(root)? {
        if entry.is_dir {
            let person = entry.label()?;
            plans.extend(plan_person(&entry.path, &person)?);
            continue;
        }
        let name = entry.lossy();
        if name == TOPOLOGY_FILE || name == MANIFEST_FILE {
            continue;
        }
        let is_data = extension(&entry.path).as_deref() == Some("obj")
            || SequenceFormat::of_file(&entry.path).is_some();
        if is_data {
            return Err(Error::format(
                &entry.path,
                "sequence files belong in a person folder: <root>/<person>/<expression>/ for obj \
                 frames, <root>/<person>/<expression>.npy for arrays, \
                 <root>/<person>/<expression>.glb for glTF",
            ));
        }
        if !is_non_data_file(&name) {
            return Err(Error::format(
                &entry.path,
                format!(
                    "unexpected file at the dataset root, which should hold person folders, \
                     topology.obj and dataset.toml ({IGNORED})"
                ),
            ));
        }
    }
    Ok(plans)
}

/// The sequences of one person folder, sorted by expression.
fn plan_person(dir: &Path, person: &str) -> Result<Vec<Plan>> {
    let mut found: Vec<(String, PathBuf, SequenceFormat)> = Vec::new();
    for entry in list_dir(dir)? {
        let format = if entry.is_dir {
            SequenceFormat::ObjFolder
        } else if let Some(format) = SequenceFormat::of_file(&entry.path) {
            format
        } else if extension(&entry.path).as_deref() == Some("obj") {
            return Err(Error::format(
                &entry.path,
                "obj frames belong in an expression folder: <person>/<expression>/<frame>.obj",
            ));
        } else if is_non_data_file(&entry.lossy()) {
            continue;
        } else {
            return Err(Error::format(
                &entry.path,
                format!(
                    "unexpected file in a person folder, which should hold expression folders of \
                     .obj frames and .npy or .glb/.gltf sequences ({IGNORED})"
                ),
            ));
        };
        let expression = entry.label()?;
        if let Some((_, other, _)) = found.iter().find(|(e, _, _)| *e == expression) {
            return Err(Error::format(
                &entry.path,
                format!(
                    "person {person} has two sequences of expression {expression}: this and {}",
                    other.display()
                ),
            ));
        }
        found.push((expression, entry.path, format));
    }
    if found.is_empty() {
        return Err(Error::format(
            dir,
            "this person folder holds no sequences (expression folders of .obj frames, .npy or \
             .glb/.gltf files)",
        ));
    }
    found.sort_by(|a, b| natural_cmp(&a.0, &b.0));
    found
        .into_iter()
        .map(|(expression, path, format)| {
            let source = plan_source(&path, format, None)?;
            Ok(Plan {
                person: person.to_owned(),
                expression,
                fps: source.fps(),
                source,
                path,
            })
        })
        .collect()
}

/// `dataset.toml` (format in the module docs).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Manifest {
    fps: Option<f32>,
    topology: Option<PathBuf>,
    #[serde(rename = "sequence", default)]
    sequences: Vec<ManifestSequence>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ManifestSequence {
    person: String,
    expression: String,
    path: PathBuf,
    fps: Option<f32>,
}

/// The sequences a manifest names, in its order, and its topology file.
fn plan_from_manifest(root: &Path, manifest_path: &Path) -> Result<(Vec<Plan>, Option<PathBuf>)> {
    let text = fs::read_to_string(manifest_path).map_err(|e| Error::io(manifest_path, e))?;
    let manifest: Manifest =
        toml::from_str(&text).map_err(|e| Error::format(manifest_path, e.to_string()))?;
    let bad = |message: String| Error::format(manifest_path, message);
    let check_fps = |fps: Option<f32>, what: &str| match fps {
        Some(f) if !(f.is_finite() && f > 0.0) => Err(bad(format!(
            "{what}fps must be a positive number, found {f}"
        ))),
        _ => Ok(()),
    };
    check_fps(manifest.fps, "")?;
    if manifest.sequences.is_empty() {
        return Err(bad("no [[sequence]] tables".to_owned()));
    }

    let mut plans: Vec<Plan> = Vec::with_capacity(manifest.sequences.len());
    for (i, seq) in manifest.sequences.into_iter().enumerate() {
        let what = format!("sequence {} ({}/{}): ", i + 1, seq.person, seq.expression);
        if seq.person.trim().is_empty() || seq.expression.trim().is_empty() {
            return Err(bad(format!(
                "{what}person and expression must not be empty"
            )));
        }
        check_fps(seq.fps, &what)?;
        if plans
            .iter()
            .any(|p| p.person == seq.person && p.expression == seq.expression)
        {
            return Err(bad(format!(
                "{what}a second sequence of this person and expression"
            )));
        }
        let path = root.join(&seq.path);
        let meta = fs::metadata(&path)
            .map_err(|e| bad(format!("{what}cannot read {}: {e}", path.display())))?;
        let format = if meta.is_dir() {
            SequenceFormat::ObjFolder
        } else {
            SequenceFormat::of_file(&path).ok_or_else(|| {
                bad(format!(
                    "{what}{} is neither a folder of .obj frames nor an .npy or .glb/.gltf file",
                    path.display()
                ))
            })?
        };
        let fps = seq.fps.or(manifest.fps);
        let source = plan_source(&path, format, fps)?;
        plans.push(Plan {
            person: seq.person,
            expression: seq.expression,
            fps: fps.or(source.fps()),
            source,
            path,
        });
    }

    let topology = match manifest.topology {
        Some(t) => {
            let path = root.join(t);
            if !path.is_file() {
                return Err(bad(format!(
                    "topology file {} does not exist",
                    path.display()
                )));
            }
            Some(path)
        }
        None => Some(root.join(TOPOLOGY_FILE)).filter(|p| p.is_file()),
    };
    Ok((plans, topology))
}

// ---------------------------------------------------------------------------------------------
// Reading the frames

/// The shared topology, from `file` or else from the first frame of `first` (a glTF file: its
/// triangles), and the file it came from (for messages).
fn resolve_topology(file: Option<PathBuf>, first: &Source) -> Result<(Topology, PathBuf)> {
    let path = match (file, first) {
        (Some(path), _) => path,
        (None, Source::Gltf(header)) => return Ok((header.topology.clone(), header.path.clone())),
        (None, Source::Obj(frames)) => frames
            .first()
            .cloned()
            .ok_or_else(|| Error::Dataset("an obj sequence without frames".to_owned()))?,
        (None, Source::Npy(header)) => {
            return Err(Error::format(
                &header.path,
                format!("an .npy sequence needs a {TOPOLOGY_FILE} for its faces"),
            ));
        }
    };
    let (topology, _) = read_obj(&path)?;
    if topology.vertex_count == 0 {
        return Err(Error::format(&path, "no vertices (`v` lines)"));
    }
    Ok((topology, path))
}

/// Reads the frames of every source, in parallel over obj frames and npy files.
fn read_sources(
    topology: &Topology,
    topology_source: &Path,
    sources: &[&Source],
) -> Result<Vec<Frames>> {
    let v = topology.vertex_count;
    let floats_per_frame = 3 * v;
    for source in sources {
        let (path, vertices) = match source {
            Source::Npy(header) => (&header.path, header.vertices),
            Source::Gltf(header) => (&header.path, header.vertices),
            Source::Obj(_) => continue,
        };
        if vertices != v {
            return Err(Error::format(
                path,
                format!(
                    "has {vertices} vertices per frame, expected {v} (the vertex count of {})",
                    topology_source.display()
                ),
            ));
        }
    }

    // Zeroed allocations are lazy: pages are touched only when their frame is read.
    let mut buffers: Vec<Vec<f32>> = sources
        .iter()
        .map(|s| vec![0.0; s.frame_count() * floats_per_frame])
        .collect();
    let mut jobs = Vec::new();
    for (source, buffer) in sources.iter().zip(&mut buffers) {
        match source {
            Source::Obj(paths) => {
                for (frame, (path, out)) in paths
                    .iter()
                    .zip(buffer.chunks_exact_mut(floats_per_frame))
                    .enumerate()
                {
                    jobs.push(Job::Obj { path, frame, out });
                }
            }
            Source::Npy(header) => jobs.push(Job::Npy {
                header,
                out: buffer,
            }),
            Source::Gltf(header) => jobs.push(Job::Gltf {
                header,
                out: buffer,
            }),
        }
    }
    jobs.into_par_iter()
        .try_for_each_init(Vec::new, |bytes, job| job.run(bytes, v, topology_source))?;

    Ok(sources
        .iter()
        .zip(buffers)
        .map(|(source, positions)| Frames {
            count: source.frame_count(),
            vertex_count: v,
            positions,
        })
        .collect())
}

/// One unit of parallel reading: one obj frame, or one whole npy or glTF file.
enum Job<'a> {
    Obj {
        path: &'a Path,
        frame: usize,
        out: &'a mut [f32],
    },
    Npy {
        header: &'a NpyHeader,
        out: &'a mut [f32],
    },
    Gltf {
        header: &'a gltf::GltfHeader,
        out: &'a mut [f32],
    },
}

impl Job<'_> {
    /// `bytes` is a per-thread buffer reused across jobs.
    fn run(self, bytes: &mut Vec<u8>, vertex_count: usize, topology_source: &Path) -> Result<()> {
        match self {
            Job::Obj { path, frame, out } => {
                bytes.clear();
                File::open(path)
                    .and_then(|mut f| f.read_to_end(bytes))
                    .map_err(|e| Error::io(path, e))?;
                let found = parse_obj(bytes, path, Some(frame), Positions::Fill(out), None)?;
                if found != vertex_count {
                    return Err(Error::format(
                        path,
                        format!(
                            "has {found} vertices, expected {vertex_count} (the vertex count of \
                             {})",
                            topology_source.display()
                        ),
                    ));
                }
                Ok(())
            }
            Job::Npy { header, out } => header.read_into(out, bytes),
            Job::Gltf { header, out } => header.read_into(out),
        }
    }
}

// ---------------------------------------------------------------------------------------------
// npy

/// How many values an npy chunk converts at once.
const NPY_CHUNK: usize = 64 * 1024;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum NpyFloat {
    F32,
    F64,
}

/// What an npy header says, checked against the file's size.
#[derive(Debug)]
struct NpyHeader {
    path: PathBuf,
    float: NpyFloat,
    little_endian: bool,
    fortran: bool,
    frames: usize,
    vertices: usize,
    data_offset: u64,
}

impl NpyHeader {
    fn read(path: &Path) -> Result<Self> {
        let mut file = File::open(path).map_err(|e| Error::io(path, e))?;
        let header = NpyFileHeader::from_reader(&mut file)
            .map_err(|e| Error::format(path, format!("not a readable .npy file: {e}")))?;
        let data_offset = file.stream_position().map_err(|e| Error::io(path, e))?;
        let file_len = file.metadata().map_err(|e| Error::io(path, e))?.len();

        let descr = header.type_descriptor.as_string().map(String::as_str);
        let (order, float) = match descr.map(|d| d.split_at_checked(1)) {
            Some(Some((order @ ("<" | ">" | "="), "f4"))) => (order, NpyFloat::F32),
            Some(Some((order @ ("<" | ">" | "="), "f8"))) => (order, NpyFloat::F64),
            _ => {
                return Err(Error::format(
                    path,
                    format!(
                        "expected float32 or float64 values (dtype '<f4' or '<f8'), found dtype {}",
                        header.type_descriptor
                    ),
                ));
            }
        };
        let little_endian = match order {
            "<" => true,
            ">" => false,
            _ => cfg!(target_endian = "little"),
        };
        let [frames, vertices, 3] = header.shape[..] else {
            return Err(Error::format(
                path,
                format!(
                    "expected shape (frames, vertices, 3), found {:?}",
                    header.shape
                ),
            ));
        };
        let size = match float {
            NpyFloat::F32 => 4,
            NpyFloat::F64 => 8,
        };
        let data_len = frames
            .checked_mul(vertices)
            .and_then(|n| n.checked_mul(3 * size))
            .and_then(|n| u64::try_from(n).ok());
        let found = file_len.saturating_sub(data_offset);
        if data_len != Some(found) {
            return Err(Error::format(
                path,
                format!(
                    "the header announces shape ({frames}, {vertices}, 3), which needs {} bytes \
                     of data, but the file holds {found}",
                    data_len.map_or_else(|| "too many".to_owned(), |n| n.to_string())
                ),
            ));
        }
        if vertices == 0 {
            return Err(Error::format(path, "the frames have no vertices"));
        }
        Ok(Self {
            path: path.to_path_buf(),
            float,
            little_endian,
            fortran: header.layout.is_fortran(),
            frames,
            vertices,
            data_offset,
        })
    }

    /// Reads all values into `out` (C order, `f32`), converting chunk by chunk.
    fn read_into(&self, out: &mut [f32], buf: &mut Vec<u8>) -> Result<()> {
        let io = |e| Error::io(&self.path, e);
        let mut file = File::open(&self.path).map_err(io)?;
        file.seek(SeekFrom::Start(self.data_offset)).map_err(io)?;
        let little = self.little_endian;
        match self.float {
            NpyFloat::F32 => self.convert::<4>(&mut file, out, buf, |b| {
                f64::from(if little {
                    f32::from_le_bytes(b)
                } else {
                    f32::from_be_bytes(b)
                })
            }),
            NpyFloat::F64 => self.convert::<8>(&mut file, out, buf, |b| {
                if little {
                    f64::from_le_bytes(b)
                } else {
                    f64::from_be_bytes(b)
                }
            }),
        }
    }

    fn convert<const N: usize>(
        &self,
        file: &mut File,
        out: &mut [f32],
        buf: &mut Vec<u8>,
        decode: impl Fn([u8; N]) -> f64,
    ) -> Result<()> {
        let (frames, vertices) = (self.frames, self.vertices);
        let total = out.len();
        let mut done = 0;
        while done < total {
            let n = NPY_CHUNK.min(total - done);
            buf.resize(n * N, 0);
            file.read_exact(&mut buf[..n * N])
                .map_err(|e| Error::io(&self.path, e))?;
            let (values, _) = buf[..n * N].as_chunks::<N>();
            for (i, bytes) in values.iter().enumerate() {
                let index = done + i;
                // In file order; Fortran order runs the frame index fastest.
                let dest = if self.fortran {
                    let (t, rest) = (index % frames, index / frames);
                    let (v, k) = (rest % vertices, rest / vertices);
                    (t * vertices + v) * 3 + k
                } else {
                    index
                };
                let wide = decode(*bytes);
                let value = wide as f32;
                if !value.is_finite() {
                    return Err(self.non_finite(dest, wide));
                }
                out[dest] = value;
            }
            done += n;
        }
        Ok(())
    }

    fn non_finite(&self, dest: usize, value: f64) -> Error {
        let per_frame = 3 * self.vertices;
        let (frame, vertex, axis) = (
            dest / per_frame,
            dest % per_frame / 3,
            ["x", "y", "z"][dest % 3],
        );
        let what = if value.is_finite() {
            "is outside the float32 range"
        } else {
            "is not finite"
        };
        Error::format(
            &self.path,
            format!(
                "frame {frame}, vertex {vertex} (0-based): the {axis} coordinate {value} {what}"
            ),
        )
    }
}

// ---------------------------------------------------------------------------------------------
// obj

/// Where parsed vertex positions go.
enum Positions<'a> {
    /// Appended (a mesh of unknown size).
    Grow(&'a mut Vec<f32>),
    /// Written in place; vertices beyond its end are counted, not stored.
    Fill(&'a mut [f32]),
}

/// Parses obj `bytes` (the subset in the module docs): stores the `v` lines in file order and,
/// where `faces` is given, the faces. Returns the number of vertices in the file. `frame` names
/// the frame in messages.
fn parse_obj(
    bytes: &[u8],
    path: &Path,
    frame: Option<usize>,
    mut positions: Positions<'_>,
    mut faces: Option<&mut Vec<Vec<u32>>>,
) -> Result<usize> {
    let at = |line: usize, message: String| Error::format(path, format!("line {line}: {message}"));
    let mut vertices = 0_usize;
    // The largest positive face index (1-based) and its line, checked once all `v` lines are in.
    let mut furthest: Option<(u64, usize)> = None;

    for (line_index, line) in bytes.split(|&b| b == b'\n').enumerate() {
        let line_no = line_index + 1;
        let mut rest = line;
        let Some(keyword) = next_token(&mut rest) else {
            continue;
        };
        match keyword {
            b"v" => {
                let xyz = parse_vertex(rest, vertices, frame).map_err(|m| at(line_no, m))?;
                match &mut positions {
                    Positions::Grow(out) => out.extend_from_slice(&xyz),
                    Positions::Fill(out) => {
                        if let Some(dest) = out.get_mut(3 * vertices..3 * vertices + 3) {
                            dest.copy_from_slice(&xyz);
                        }
                    }
                }
                vertices += 1;
            }
            b"f" => {
                if let Some(faces) = faces.as_deref_mut() {
                    let (face, max) = parse_face(rest, vertices).map_err(|m| at(line_no, m))?;
                    if max.is_some_and(|m| furthest.is_none_or(|(f, _)| m > f)) {
                        furthest = max.map(|m| (m, line_no));
                    }
                    faces.push(face);
                }
            }
            b"vn" | b"vt" | b"vp" | b"o" | b"g" | b"s" | b"usemtl" | b"mtllib" => {}
            comment if comment.starts_with(b"#") => {}
            other => {
                return Err(at(
                    line_no,
                    format!(
                        "unsupported obj statement '{}' (facegen reads v and f, and ignores vn vt \
                         vp o g s usemtl mtllib and comments)",
                        shown(other)
                    ),
                ));
            }
        }
    }

    if let Some((index, line)) = furthest
        && index > vertices as u64
    {
        return Err(at(
            line,
            format!("face refers to vertex {index}, but the file has {vertices} vertices"),
        ));
    }
    Ok(vertices)
}

/// The coordinates of a `v` line (after the keyword) of vertex `vertex`; extra values (`w`,
/// colours) are ignored.
fn parse_vertex(mut rest: &[u8], vertex: usize, frame: Option<usize>) -> Result<[f32; 3], String> {
    let mut xyz = [0.0_f32; 3];
    for (axis, slot) in xyz.iter_mut().enumerate() {
        let name = ["x", "y", "z"][axis];
        let Some(token) = next_token(&mut rest) else {
            return Err(format!("a `v` line needs 3 coordinates, found {axis}"));
        };
        let value: f32 = fast_float2::parse(token).map_err(|_| {
            format!(
                "expected a number for the {name} coordinate of vertex {vertex}, found '{}'",
                shown(token)
            )
        })?;
        if !value.is_finite() {
            let frame = frame.map_or_else(String::new, |t| format!("frame {t}, "));
            return Err(format!(
                "{frame}vertex {vertex} (0-based): the {name} coordinate '{}' is not finite in \
                 float32",
                shown(token)
            ));
        }
        *slot = value;
    }
    Ok(xyz)
}

/// The zero-based vertex indices of an `f` line (after the keyword), `vertices` having been
/// defined so far, and its largest positive (1-based) index, which the caller checks against
/// the final vertex count.
fn parse_face(mut rest: &[u8], vertices: usize) -> Result<(Vec<u32>, Option<u64>), String> {
    let mut face = Vec::with_capacity(4);
    let mut max = None;
    while let Some(token) = next_token(&mut rest) {
        if token.starts_with(b"#") {
            break;
        }
        // `i`, `i/j`, `i//k`, `i/j/k`: the vertex index comes first.
        let first = token.split(|&b| b == b'/').next().unwrap_or(token);
        let index = match parse_index(first) {
            Some(i) if i > 0 => {
                let i = i.unsigned_abs();
                max = max.max(Some(i));
                i - 1
            }
            Some(i) if i < 0 => {
                let back = i.unsigned_abs();
                let so_far = vertices as u64;
                if back > so_far {
                    return Err(format!(
                        "relative vertex index {i} reaches before the first vertex ({so_far} \
                         vertices so far)"
                    ));
                }
                so_far - back
            }
            _ => {
                return Err(format!(
                    "expected a vertex index (1-based, or negative), found '{}'",
                    shown(token)
                ));
            }
        };
        let index =
            u32::try_from(index).map_err(|_| format!("vertex index {index} is too large"))?;
        face.push(index);
    }
    if face.len() < 3 {
        return Err(format!(
            "a face needs at least 3 vertices, found {}",
            face.len()
        ));
    }
    Ok((face, max))
}

/// The next whitespace-separated token of `s`, advancing `s` past it.
fn next_token<'a>(s: &mut &'a [u8]) -> Option<&'a [u8]> {
    let is_space = |b: &u8| matches!(b, b' ' | b'\t' | b'\r' | b'\x0b' | b'\x0c');
    let start = s.iter().position(|b| !is_space(b))?;
    let rest = &s[start..];
    let len = rest.iter().position(is_space).unwrap_or(rest.len());
    let (token, after) = rest.split_at(len);
    *s = after;
    Some(token)
}

/// A signed decimal integer, the whole of `s`; `None` when it is not one or overflows.
fn parse_index(s: &[u8]) -> Option<i64> {
    let (negative, digits) = match s {
        [b'-', rest @ ..] => (true, rest),
        [b'+', rest @ ..] => (false, rest),
        _ => (false, s),
    };
    if digits.is_empty() {
        return None;
    }
    let mut value: i64 = 0;
    for &b in digits {
        if !b.is_ascii_digit() {
            return None;
        }
        value = value.checked_mul(10)?.checked_add(i64::from(b - b'0'))?;
    }
    Some(if negative { -value } else { value })
}

/// A token as shown in messages (at most 40 characters).
fn shown(token: &[u8]) -> String {
    let text = String::from_utf8_lossy(token);
    if text.chars().count() > 40 {
        format!("{}...", text.chars().take(40).collect::<String>())
    } else {
        text.into_owned()
    }
}

// ---------------------------------------------------------------------------------------------

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::{Array3, ShapeBuilder};
    use ndarray_npy::WriteNpyExt;

    /// A quad over 4 vertices; vertex `i` of frame `t` is at `(i, t, 10 * t + i)`.
    fn frame_obj(t: usize, vertices: usize) -> String {
        let mut s = String::new();
        for i in 0..vertices {
            let _ = writeln!(s, "v {i} {t} {}", 10 * t + i);
        }
        s.push_str("f 1 2 3 4\n");
        s
    }

    fn write(path: &Path, text: &str) {
        fs::create_dir_all(path.parent().unwrap()).unwrap();
        fs::write(path, text).unwrap();
    }

    /// `<dir>/frame_<t>.obj` for `t` in `0..frames`.
    fn obj_folder(dir: &Path, frames: usize, vertices: usize) {
        for t in 0..frames {
            write(&dir.join(format!("frame_{t}.obj")), &frame_obj(t, vertices));
        }
    }

    fn npy(path: &Path, array: &Array3<impl ndarray_npy::WritableElement>) {
        fs::create_dir_all(path.parent().unwrap()).unwrap();
        array.write_npy(File::create(path).unwrap()).unwrap();
    }

    fn err_text<T: std::fmt::Debug>(r: Result<T>) -> String {
        r.expect_err("expected an error").to_string()
    }

    #[test]
    fn natural_order() {
        let mut names = vec![
            "frame_10",
            "frame_2",
            "frame_1",
            "frame_02",
            "a",
            "frame_100",
        ];
        names.sort_by(|a, b| natural_cmp(a, b));
        assert_eq!(
            names,
            [
                "a",
                "frame_1",
                "frame_02",
                "frame_2",
                "frame_10",
                "frame_100"
            ]
        );
        assert_eq!(natural_cmp("p9x", "p10"), Ordering::Less);
        assert_eq!(natural_cmp("same", "same"), Ordering::Equal);
    }

    #[test]
    fn frames_are_read_in_natural_order() {
        let dir = tempfile::tempdir().unwrap();
        // Created in an order that is neither natural nor lexicographic.
        for t in [10, 2, 1, 100] {
            write(&dir.path().join(format!("frame_{t}.obj")), &frame_obj(t, 4));
        }
        let (_, frames) = read_sequence(dir.path()).unwrap();
        assert_eq!(frames.count, 4);
        let ts: Vec<f32> = (0..4).map(|t| frames.frame(t)[1]).collect();
        assert_eq!(ts, [1.0, 2.0, 10.0, 100.0]);
    }

    #[test]
    fn vertex_order_is_the_file_order() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("m.obj");
        // Faces reference vertices out of order, and vertex 5 is referenced by no face.
        write(
            &path,
            "# comment\no mesh\nv 5 0 0\nv 4 0 0 1.0\nvn 0 0 1\nv 3 0 0 0.5 0.5 0.5\nvt 0 0\nv 2 0 \
             0\nv 1 0 0\nv 0 0 0\ns off\ng g\nusemtl m\nf 4 1 3\nf 2 4 1\n",
        );
        let (topology, positions) = read_obj(&path).unwrap();
        assert_eq!(topology.vertex_count, 6);
        let xs: Vec<f32> = positions.chunks_exact(3).map(|p| p[0]).collect();
        assert_eq!(xs, [5.0, 4.0, 3.0, 2.0, 1.0, 0.0]);
        assert_eq!(topology.faces, vec![vec![3, 0, 2], vec![1, 3, 0]]);
    }

    #[test]
    fn face_index_forms_and_negative_indices() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("m.obj");
        write(
            &path,
            "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\n\
             f 1/1/1 2/1/1 3/1/1\r\nf 1//1 3//1 4//1\nf 1/1 2/1 3/1 4/1\nf -4 -3 -1 # tail\n\
             v 5 5 5\nf -1/-1/-1 -5 -4/1\n",
        );
        let (topology, _) = read_obj(&path).unwrap();
        assert_eq!(
            topology.faces,
            vec![
                vec![0, 1, 2],
                vec![0, 2, 3],
                vec![0, 1, 2, 3],
                vec![0, 1, 3],
                vec![4, 0, 1],
            ]
        );
    }

    #[test]
    fn bad_obj_content_names_file_and_line() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bad.obj");
        write(&path, "v 0 0 0\nv 1 0 0\nv 1 1.5.3 0\n");
        let e = err_text(read_obj(&path));
        assert!(
            e.contains("bad.obj") && e.contains("line 3") && e.contains("1.5.3"),
            "{e}"
        );

        write(&path, "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 4\n");
        let e = err_text(read_obj(&path));
        assert!(e.contains("line 4") && e.contains("vertex 4"), "{e}");

        write(&path, "v 0 0 0\nf 1 -2 1\n");
        assert!(err_text(read_obj(&path)).contains("line 2"));

        write(&path, "v 0 0 0\nv 0 0\n");
        assert!(err_text(read_obj(&path)).contains("needs 3 coordinates"));

        write(&path, "v 0 0 0\nl 1 1\n");
        assert!(err_text(read_obj(&path)).contains("unsupported obj statement 'l'"));
    }

    #[test]
    fn non_finite_obj_coordinate_names_file_frame_and_vertex() {
        let dir = tempfile::tempdir().unwrap();
        let seq = dir.path().join("A/smile");
        obj_folder(&seq, 3, 4);
        write(
            &seq.join("frame_1.obj"),
            "v 0 0 0\nv 1 nan 0\nv 0 0 0\nv 0 0 0\n",
        );
        let e = err_text(read_dataset(dir.path()));
        assert!(
            e.contains("frame_1.obj") && e.contains("frame 1") && e.contains("vertex 1"),
            "{e}"
        );
    }

    #[test]
    fn dataset_layout_sort_and_ignored_files() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path();
        for person in ["p10", "p2"] {
            for expression in ["smile", "frown"] {
                obj_folder(&root.join(person).join(expression), 3, 4);
            }
        }
        write(&root.join("ground_truth.json"), "{}");
        write(&root.join("README.md"), "hello");
        write(&root.join(".hidden"), "x");
        write(&root.join("p2/smile/.DS_Store"), "x");
        write(&root.join("p2/smile/material.mtl"), "newmtl m");
        write(&root.join("p2/notes.json"), "{}");
        let data = read_dataset(root).unwrap();
        let labels: Vec<(&str, &str)> = data
            .sequences
            .iter()
            .map(|s| (s.person.as_str(), s.expression.as_str()))
            .collect();
        assert_eq!(
            labels,
            [
                ("p2", "frown"),
                ("p2", "smile"),
                ("p10", "frown"),
                ("p10", "smile")
            ]
        );
        assert_eq!(data.topology.faces, vec![vec![0, 1, 2, 3]]);
        assert!(data.sequences.iter().all(|s| s.fps.is_none()));
        assert_eq!(
            data.summary(),
            "4 sequences, 2 persons (p2, p10), 2 expressions (frown, smile), 12 frames, \
             4 vertices, 1 face"
        );
    }

    #[test]
    fn unexpected_files_are_errors_not_skipped() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path();
        obj_folder(&root.join("A/smile"), 3, 4);
        write(&root.join("A/smile/frames.txt"), "0 1 2");
        let e = err_text(read_dataset(root));
        assert!(
            e.contains("frames.txt") && e.contains("unexpected file"),
            "{e}"
        );

        fs::remove_file(root.join("A/smile/frames.txt")).unwrap();
        // A .glb is data, whatever it holds: a damaged one is an error, not a skip.
        write(&root.join("A/frown.glb"), "glTF");
        let e = err_text(read_dataset(root));
        assert!(
            e.contains("frown.glb") && e.contains("not a readable .glb file"),
            "{e}"
        );
    }

    #[test]
    fn npy_f32_f64_and_fortran_order_are_read() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path();
        write(&root.join(TOPOLOGY_FILE), &frame_obj(0, 4));
        let values = |t: usize, v: usize, k: usize| (t * 100 + v * 10 + k) as f64 + 0.25;
        let f64s = Array3::from_shape_fn((3, 4, 3), |(t, v, k)| values(t, v, k));
        let f32s = f64s.mapv(|x| x as f32);
        let fortran = Array3::from_shape_fn((3, 4, 3).f(), |(t, v, k)| values(t, v, k) as f32);
        assert!(!fortran.is_standard_layout());
        npy(&root.join("A/wide.npy"), &f64s);
        npy(&root.join("A/narrow.npy"), &f32s);
        npy(&root.join("A/fortran.npy"), &fortran);
        let data = read_dataset(root).unwrap();
        let expected = f32s.as_slice().unwrap();
        assert_eq!(data.sequences.len(), 3);
        for s in &data.sequences {
            assert_eq!((s.frames.count, s.frames.vertex_count), (3, 4));
            assert_eq!(s.frames.positions, expected, "{}", s.expression);
        }
        // Given directly, the topology is found in the parent folder.
        let (topology, frames) = read_sequence(&root.join("A/wide.npy")).unwrap();
        assert_eq!(topology.faces, vec![vec![0, 1, 2, 3]]);
        assert_eq!(frames.positions, expected);
    }

    #[test]
    fn npy_problems_are_errors() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path();
        let seq = Array3::<f32>::zeros((3, 4, 3));
        npy(&root.join("A/smile.npy"), &seq);
        let e = err_text(read_dataset(root));
        assert!(e.contains("smile.npy") && e.contains(TOPOLOGY_FILE), "{e}");
        let e = err_text(read_sequence(&root.join("A/smile.npy")));
        let here = root.join("A").join(TOPOLOGY_FILE);
        let above = root.join(TOPOLOGY_FILE);
        assert!(
            e.contains(&here.display().to_string()) && e.contains(&above.display().to_string()),
            "{e}"
        );

        write(&root.join(TOPOLOGY_FILE), &frame_obj(0, 5));
        let e = err_text(read_dataset(root));
        assert!(
            e.contains("smile.npy") && e.contains("has 4 vertices") && e.contains("expected 5"),
            "{e}"
        );

        write(&root.join(TOPOLOGY_FILE), &frame_obj(0, 4));
        let mut bad = Array3::<f64>::zeros((3, 4, 3));
        bad[[2, 1, 2]] = f64::NAN;
        npy(&root.join("A/smile.npy"), &bad);
        let e = err_text(read_dataset(root));
        assert!(
            e.contains("frame 2, vertex 1") && e.contains("z coordinate"),
            "{e}"
        );

        npy(&root.join("A/smile.npy"), &Array3::<f32>::zeros((2, 4, 3)));
        assert!(err_text(read_dataset(root)).contains("at least 3 frames, found 2"));
    }

    #[test]
    fn mismatched_vertex_count_names_file_and_counts() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path();
        obj_folder(&root.join("A/smile"), 3, 4);
        obj_folder(&root.join("B/smile"), 3, 4);
        write(&root.join("B/smile/frame_2.obj"), &frame_obj(2, 5));
        let e = err_text(read_dataset(root));
        assert!(
            e.contains("frame_2.obj") && e.contains("has 5 vertices") && e.contains("expected 4"),
            "{e}"
        );
    }

    #[test]
    fn empty_or_short_sequences_are_errors() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path();
        obj_folder(&root.join("A/smile"), 3, 4);
        fs::create_dir_all(root.join("A/frown")).unwrap();
        let e = err_text(read_dataset(root));
        assert!(e.contains("frown") && e.contains("no .obj frames"), "{e}");

        obj_folder(&root.join("A/frown"), 2, 4);
        assert!(err_text(read_dataset(root)).contains("at least 3 frames, found 2"));
    }

    #[test]
    fn manifest_labels_fps_and_order() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path();
        obj_folder(&root.join("raw/take1"), 3, 4);
        obj_folder(&root.join("raw/take2"), 4, 4);
        write(
            &root.join("faces.obj"),
            "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\n",
        );
        // Data the manifest does not name is not looked at.
        write(&root.join("raw/notes.txt"), "take 2 was better");
        write(
            &root.join(MANIFEST_FILE),
            r#"
fps = 30
topology = "faces.obj"

[[sequence]]
person = "zoe"
expression = "smile"
path = "raw/take2"
fps = 60

[[sequence]]
person = "adam"
expression = "smile"
path = "raw/take1"
"#,
        );
        let data = read_dataset(root).unwrap();
        assert_eq!(data.persons(), ["zoe", "adam"]);
        assert_eq!(data.sequences[0].fps, Some(60.0));
        assert_eq!(data.sequences[1].fps, Some(30.0));
        assert_eq!(data.sequences[0].frames.count, 4);
        assert_eq!(data.sequences[0].source, root.join("raw/take2"));
        assert_eq!(data.topology.faces, vec![vec![0, 1, 2], vec![0, 2, 3]]);
    }

    #[test]
    fn manifest_errors() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path();
        obj_folder(&root.join("A/smile"), 3, 4);
        let manifest = |text: &str| {
            write(&root.join(MANIFEST_FILE), text);
            err_text(read_dataset(root))
        };
        let e = manifest(
            "[[sequence]]\nperson = \"A\"\nexpression = \"s\"\npath = \"A/smile\"\ncolour = 1\n",
        );
        assert!(e.contains(MANIFEST_FILE) && e.contains("colour"), "{e}");
        let e = manifest("frames_per_second = 30\n");
        assert!(e.contains("frames_per_second"), "{e}");
        let e = manifest(
            "fps = -1\n[[sequence]]\nperson = \"A\"\nexpression = \"s\"\npath = \"A/smile\"\n",
        );
        assert!(e.contains("positive"), "{e}");
        let e = manifest("[[sequence]]\nperson = \"A\"\nexpression = \"s\"\npath = \"A/gone\"\n");
        assert!(e.contains("gone"), "{e}");
        let twice = "[[sequence]]\nperson = \"A\"\nexpression = \"s\"\npath = \"A/smile\"\n";
        let e = manifest(&format!("{twice}{twice}"));
        assert!(e.contains("second sequence"), "{e}");
    }
}
