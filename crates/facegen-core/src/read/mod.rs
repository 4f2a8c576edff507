//! Data in: tracked face-mesh sequences from a dataset folder.
//!
//! Every sequence of a dataset shares one [`Topology`]. Vertex correspondence is by the order of
//! the `v` lines of an obj file, the rows of a PLY file's `vertex` element, the rows of an npy
//! array or the `POSITION` accessor of a glTF mesh, and that order is preserved exactly.
//!
//! # Layouts
//!
//! Without a `dataset.toml`, [`read_dataset`] walks the folder:
//!
//! ```text
//! <root>/topology.obj                  optional: the faces (and vertex count) of every sequence
//!                                      (or topology.ply; both at once are an error)
//! <root>/<person>/<expression>/*.obj   one obj per frame, frames in natural sort order
//! <root>/<person>/<expression>/*.ply   one PLY per frame (`<expression>.000001.ply`, ...)
//! <root>/<person>/<expression>.npy     float32 or float64, shape (frames, vertices, 3) or
//!                                      (frames, 3 x vertices)
//! <root>/<person>/<expression>.glb     a morph-target animation (also .gltf)
//! ```
//!
//! Sequences are sorted by person, then expression, in natural order (`p2` before `p10`); frames
//! of an obj or PLY folder likewise (`frame_2.obj` before `frame_10.obj`). npy sequences take
//! their faces from `<root>/topology.obj` (or `topology.ply`), which must then exist; obj, PLY
//! and glTF sequences take them from it when it exists and otherwise from the first sequence
//! (its first frame; a glTF file's triangles). Of the other frames only the vertices are read
//! (the `f` lines of an obj are skipped, not checked; the face block of a PLY is walked to
//! check its length).
//!
//! A [`dataset.toml`](manifest) at the root sets the data's units and frame rates; when it has
//! `[[sequence]]` tables, exactly the sequences it names are read, otherwise the folder is
//! walked as above.
//!
//! # Formats
//!
//! Formats are told apart by their (lower-case) extension, in one table that every path goes
//! through: the walker, the manifest and [`read_sequence`]. Each has its own module, public for its
//! documentation, which is that format's reference:
//!
//! - [`obj`]: one file per frame, in an expression folder (the subset facegen parses);
//! - [`ply`]: one file per frame, ascii or binary (what is read, skipped and checked);
//! - [`npy`]: one array per sequence, its two shapes, byte orders and memory orders;
//! - [`gltf`]: one morph-target animation per sequence (`.glb`, `.gltf`), how it is sampled and
//!   where the head motion comes from.
//!
//! # What is read, what is ignored, what is an error
//!
//! Valid data is never silently dropped. While walking the folder facegen ignores only names that
//! are never data: hidden files and folders (`.*`), `README*`, `LICENSE*`, `LICENCE*`, `COPYING*`,
//! `CHANGELOG*`, `Thumbs.db`, `desktop.ini`, and files ending in `.json` (e.g.
//! `ground_truth.json`), `.md`, `.mtl`, `.png`, `.jpg`, `.jpeg` (obj materials and textures), plus
//! `dataset.toml`, `topology.obj` and `topology.ply` at the root. A name with a data extension
//! (`.obj`, `.ply`, `.npy`, `.glb`, `.gltf`) is always data, whatever its stem. Anything else (a `.txt` frame list, a
//! folder inside an expression folder, an `.npy` at the root) is an error that names it.
//!
//! # Cost
//!
//! Files and frames are read in parallel (rayon). Positions are stored once, as `f32`, in place:
//! each obj or PLY frame is parsed (a binary PLY's vertex block converted) straight into its slot
//! of the sequence's buffer, and a float64 npy is converted in chunks of 64 Ki values, so no
//! second full copy is ever held.

use std::borrow::Cow;
use std::cmp::Ordering;
use std::ffi::OsString;
use std::fs;
use std::path::{Path, PathBuf};

use crate::dataset::{
    Dataset, Frames, MIN_FRAMES, Sequence, Sequences, Take, Units, summary, units_of,
};
use crate::error::{Error, Result};
use crate::mesh::Topology;

use format::{FrameReader, Open, OpenFile, Reader, SequenceFormat, Source};
use frames::{check_vertex_counts, read_first_frame, read_sources};

mod format;
mod frames;
pub mod gltf;
pub mod manifest;
pub mod npy;
pub mod obj;
pub mod ply;

#[cfg(test)]
mod fixtures;

#[allow(
    unused_imports,
    reason = "rig input (issue 11); the rig module calls it"
)]
pub(crate) use gltf::read_morph_mesh as gltf_morph_mesh;
pub use gltf::{GltfImport, GltfOptions};
pub use manifest::MANIFEST_FILE;
pub use obj::read_obj;
pub use ply::read_ply;

/// Name of the file that holds the faces shared by the sequences of a folder; a `topology.ply`
/// may stand in for it (`topology.` and the extension of any frame format).
pub const TOPOLOGY_FILE: &str = "topology.obj";

/// Every format facegen reads, told apart by extension: the one dispatch. A new format is its
/// module plus one line here; the walker, the manifest, [`read_sequence`] and the messages that
/// list the formats all read this table.
static FORMATS: &[SequenceFormat] = &[
    SequenceFormat::frames("obj", "an", &["obj"], obj::FRAMES),
    SequenceFormat::frames("PLY", "a", &["ply"], ply::FRAMES),
    SequenceFormat::file("npy", "an", &["npy"], "arrays", npy::open),
    SequenceFormat::file("glTF", "a", &["glb", "gltf"], "glTF", gltf::open),
];

/// Reads every sequence of a dataset folder (layouts and rules in the [module docs](self)),
/// glTF takes with the default [`GltfOptions`].
pub fn read_dataset(root: &Path) -> Result<Dataset> {
    read_dataset_with(root, &GltfOptions::default()).map(|(data, _)| data)
}

/// What [`read_dataset_with`] found besides the frames: each glTF take and how it was read.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ReadReport {
    /// The glTF takes, in the dataset's order: file, and what reading it found.
    pub gltf: Vec<(PathBuf, GltfImport)>,
}

/// [`read_dataset`] with glTF takes read as `gltf` says (a `dataset.toml`'s `animation` and
/// `weld` keys take precedence), and what reading them found.
pub fn read_dataset_with(root: &Path, gltf: &GltfOptions) -> Result<(Dataset, ReadReport)> {
    let (files, report) = DatasetFiles::open_with(root, gltf)?;
    Ok((files.read_all()?, report))
}

/// A dataset folder with every sequence found and its header read, but no frames read: what
/// training reads one sequence at a time ([`Sequences`]), so that memory holds a few
/// sequences rather than the dataset. [`DatasetFiles::read_all`] reads them all (that is
/// [`read_dataset`]).
///
/// Everything that can be checked without the frames is checked on opening: the layout, the
/// topology, each file's header, its vertex count against the topology and its frame count. A
/// frame file that turns out unreadable is an error when its sequence is read.
#[derive(Debug)]
pub struct DatasetFiles {
    /// The folder it was opened from.
    pub root: PathBuf,
    /// The faces every sequence shares.
    pub topology: Topology,
    /// What one unit of the positions is, where the data says so (as [`Dataset::units`]).
    pub units: Option<Units>,
    takes: Vec<Take>,
    sources: Vec<Source>,
    topology_source: PathBuf,
}

impl DatasetFiles {
    /// Opens the dataset folder `root` (layouts and rules in the [module docs](self)), glTF
    /// takes read with the default [`GltfOptions`].
    ///
    /// # Errors
    /// As [`read_dataset`], for everything but the frames themselves.
    pub fn open(root: &Path) -> Result<Self> {
        Self::open_with(root, &GltfOptions::default()).map(|(files, _)| files)
    }

    /// [`DatasetFiles::open`] with glTF takes read as `gltf` says, and what reading them found.
    ///
    /// # Errors
    /// As [`read_dataset_with`], for everything but the frames themselves.
    pub fn open_with(root: &Path, gltf: &GltfOptions) -> Result<(Self, ReadReport)> {
        let meta = fs::metadata(root).map_err(|e| Error::io(root, e))?;
        if !meta.is_dir() {
            return Err(Error::format(root, "a dataset is a folder, this is a file"));
        }
        let manifest_path = root.join(MANIFEST_FILE);
        let (plans, topology_file, units) = if manifest_path.is_file() {
            plan_from_manifest(root, &manifest_path, gltf)?
        } else {
            (plan_from_tree(root, None, gltf)?, topology_in(root)?, None)
        };
        let report = ReadReport {
            gltf: plans
                .iter()
                .filter_map(|p| match &p.source {
                    Source::File { path, file, .. } => {
                        Some((path.clone(), file.gltf_import()?.clone()))
                    }
                    Source::Frames { .. } => None,
                })
                .collect(),
        };
        gltf::check_same_mesh(report.gltf.iter().map(|(p, i)| (p.as_path(), i)))?;

        if topology_file.is_none()
            && let Some((plan, format)) = plans
                .iter()
                .find_map(|p| Some((p, p.source.faces_from_topology_file()?)))
        {
            return Err(Error::format(
                &plan.path,
                format!(
                    "{} sequence takes its faces from {}, but neither exists",
                    format.a(),
                    or_list(topology_names().map(|n| root.join(n).display().to_string()))
                ),
            ));
        }
        let first = plans
            .first()
            .ok_or_else(|| Error::format(root, "no sequences found"))?;
        let (topology, topology_source) = resolve_topology(topology_file, &first.source)?;
        let sources: Vec<&Source> = plans.iter().map(|p| &p.source).collect();
        check_vertex_counts(&topology, &topology_source, &sources)?;
        let takes = plans
            .iter()
            .map(|plan| Take {
                person: plan.person.clone(),
                expression: plan.expression.clone(),
                fps: plan.fps,
                source: plan.path.clone(),
                frames: plan.source.frame_count(),
                vertices: topology.vertex_count,
            })
            .collect();
        let files = Self {
            root: root.to_path_buf(),
            topology,
            units,
            takes,
            sources: plans.into_iter().map(|p| p.source).collect(),
            topology_source,
        };
        Ok((files, report))
    }

    /// The same files with their units set to `units` (as [`Dataset::with_units`]).
    ///
    /// # Errors
    /// Where the data already names other units.
    pub fn with_units(mut self, units: Units) -> Result<Self> {
        self.units = Some(units_of(&self.root, self.units, units)?);
        Ok(self)
    }

    /// One line for people, as [`Dataset::summary`].
    #[must_use]
    pub fn summary(&self) -> String {
        summary(&self.takes, &self.topology)
    }

    /// Reads every sequence: the [`Dataset`].
    ///
    /// # Errors
    /// The first file that cannot be read, named; or more frames than this machine can hold.
    pub fn read_all(self) -> Result<Dataset> {
        let sources: Vec<&Source> = self.sources.iter().collect();
        let frames = read_sources(&self.topology, &self.topology_source, &sources)?;
        let sequences = self
            .takes
            .into_iter()
            .zip(frames)
            .map(|(take, frames)| Sequence {
                person: take.person,
                expression: take.expression,
                fps: take.fps,
                source: take.source,
                frames,
            })
            .collect();
        Ok(Dataset {
            root: self.root,
            topology: self.topology,
            sequences,
            units: self.units,
        })
    }
}

impl Sequences for DatasetFiles {
    fn root(&self) -> &Path {
        &self.root
    }

    fn topology(&self) -> &Topology {
        &self.topology
    }

    fn units(&self) -> Option<Units> {
        self.units
    }

    fn takes(&self) -> Cow<'_, [Take]> {
        Cow::Borrowed(&self.takes)
    }

    fn sequence(&self, i: usize) -> Result<Cow<'_, Sequence>> {
        let (take, source) = self.entry(i)?;
        let frames = read_sources(&self.topology, &self.topology_source, &[source])?
            .pop()
            .ok_or_else(|| Error::format(&take.source, "no frames read"))?;
        Ok(Cow::Owned(Sequence {
            person: take.person.clone(),
            expression: take.expression.clone(),
            fps: take.fps,
            source: take.source.clone(),
            frames,
        }))
    }

    fn first_frame(&self, i: usize) -> Result<Vec<f32>> {
        let (_, source) = self.entry(i)?;
        read_first_frame(&self.topology, &self.topology_source, source)
    }
}

impl DatasetFiles {
    /// Sequence `i`'s take and where its frames are.
    fn entry(&self, i: usize) -> Result<(&Take, &Source)> {
        let (Some(take), Some(source)) = (self.takes.get(i), self.sources.get(i)) else {
            return Err(Error::Dataset(format!(
                "{}: no sequence {i} (the dataset has {})",
                self.root.display(),
                self.takes.len()
            )));
        };
        Ok((take, source))
    }
}

/// Reads one sequence given directly: a folder of obj or PLY frames (faces from its first
/// frame), a glTF file (its triangles), or an `.npy` file whose faces come from `topology.obj`
/// (or `topology.ply`) in the same folder or, failing that, its parent.
pub fn read_sequence(path: &Path) -> Result<(Topology, Frames)> {
    let meta = fs::metadata(path).map_err(|e| Error::io(path, e))?;
    let stored = Stored::of(path, meta.is_dir()).ok_or_else(|| {
        Error::format(path, format!("not a sequence: expected {}", any_sequence()))
    })?;
    let source = plan_source(path, stored, &Open::default())?;
    let topology_file = match source.faces_from_topology_file() {
        None => None,
        Some(format) => {
            let here = path.parent().unwrap_or(Path::new(""));
            let above = here.parent();
            let mut found = topology_in(here)?;
            if found.is_none()
                && let Some(above) = above
            {
                found = topology_in(above)?;
            }
            let Some(found) = found else {
                let looked = std::iter::once(here)
                    .chain(above)
                    .flat_map(|dir| topology_names().map(|n| dir.join(n).display().to_string()));
                let above = if above.is_none() {
                    " (no parent folder)"
                } else {
                    ""
                };
                return Err(Error::format(
                    path,
                    format!(
                        "{} sequence takes its faces from a {}, found none (looked at {}){above}",
                        format.a(),
                        or_list(topology_names()),
                        listed(looked, "and")
                    ),
                ));
            };
            Some(found)
        }
    };
    let (topology, topology_source) = resolve_topology(topology_file, &source)?;
    let mut frames = read_sources(&topology, &topology_source, &[&source])?;
    let frames = frames
        .pop()
        .ok_or_else(|| Error::format(path, "no frames read"))?;
    Ok((topology, frames))
}

/// Natural order: runs of ASCII digits compare as numbers (`frame_2` < `frame_10`), everything
/// else byte-wise; names equal as numbers (`a01`, `a1`) fall back to byte order, so the order is
/// total and deterministic.
#[must_use]
pub(crate) fn natural_cmp(a: &str, b: &str) -> Ordering {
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
// The dispatch by extension, and the messages that list the formats

impl SequenceFormat {
    /// The format of a data file, by its extension; `None` when it is not a data file.
    fn of(path: &Path) -> Option<&'static Self> {
        let extension = path.extension()?.to_str()?.to_ascii_lowercase();
        FORMATS
            .iter()
            .find(|f| f.extensions.contains(&extension.as_str()))
    }
}

/// How a sequence given by its path is stored.
#[derive(Clone, Copy, Debug)]
enum Stored {
    /// A folder of frame files.
    Folder,
    /// One file of a one-sequence-per-file format.
    File(&'static SequenceFormat, OpenFile),
}

impl Stored {
    /// `None` when `path` (a folder when `is_dir`) is neither a folder nor a sequence file: a
    /// frame file, or not data.
    fn of(path: &Path, is_dir: bool) -> Option<Self> {
        if is_dir {
            return Some(Self::Folder);
        }
        let format = SequenceFormat::of(path)?;
        match format.reader {
            Reader::File { open, .. } => Some(Self::File(format, open)),
            Reader::Frames(_) => None,
        }
    }
}

/// `a, b or c`.
fn or_list(items: impl IntoIterator<Item = String>) -> String {
    listed(items, "or")
}

/// `a, b <conjunction> c`.
fn listed(items: impl IntoIterator<Item = String>, conjunction: &str) -> String {
    let mut items: Vec<String> = items.into_iter().collect();
    match items.pop() {
        None => String::new(),
        Some(last) if items.is_empty() => last,
        Some(last) => format!("{} {conjunction} {last}", items.join(", ")),
    }
}

fn frame_formats() -> impl Iterator<Item = &'static SequenceFormat> {
    FORMATS
        .iter()
        .filter(|f| matches!(f.reader, Reader::Frames(_)))
}

fn file_formats() -> impl Iterator<Item = &'static SequenceFormat> {
    FORMATS
        .iter()
        .filter(|f| matches!(f.reader, Reader::File { .. }))
}

/// The frame files an expression folder may hold: `.obj or .ply`.
fn frame_kinds() -> String {
    or_list(frame_formats().map(SequenceFormat::spelled))
}

/// The sequence files a person folder may hold: `.npy or .glb/.gltf`.
fn file_kinds() -> String {
    or_list(file_formats().map(SequenceFormat::spelled))
}

/// `an .npy or .glb/.gltf file`.
fn a_file_kind() -> String {
    let article = file_formats().next().map_or("a", |f| f.article);
    format!("{article} {} file", file_kinds())
}

/// What a sequence may be: `a folder of .obj or .ply frames, an .npy file or a .glb/.gltf file`.
fn any_sequence() -> String {
    or_list(
        std::iter::once(format!("a folder of {} frames", frame_kinds()))
            .chain(file_formats().map(|f| format!("{} file", f.a()))),
    )
}

/// Where each kind of sequence goes in a dataset folder.
fn layout_hint() -> String {
    let frames = or_list(frame_formats().map(|f| f.name.to_owned()));
    std::iter::once(format!("<root>/<person>/<expression>/ for {frames} frames"))
        .chain(file_formats().map(|f| {
            let holds = match f.reader {
                Reader::File { holds, .. } => holds,
                Reader::Frames(_) => f.name,
            };
            format!(
                "<root>/<person>/<expression>.{} for {holds}",
                f.extensions[0]
            )
        }))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The names a folder's topology file may have: `topology.` and the extension of a frame format
/// (`topology.obj`, `topology.ply`).
fn topology_names() -> impl Iterator<Item = String> {
    frame_formats().flat_map(|f| f.extensions.iter().map(|e| format!("topology.{e}")))
}

/// The topology file in `dir`, where there is one; two (`topology.obj` and `topology.ply`) are an
/// error that names both, since facegen cannot tell which one is meant.
fn topology_in(dir: &Path) -> Result<Option<PathBuf>> {
    let found: Vec<PathBuf> = topology_names()
        .map(|n| dir.join(n))
        .filter(|p| p.is_file())
        .collect();
    match found.as_slice() {
        [] => Ok(None),
        [one] => Ok(Some(one.clone())),
        several => Err(Error::format(
            dir,
            format!(
                "two topology files, {}: keep one (or name one in {MANIFEST_FILE})",
                listed(several.iter().map(|p| p.display().to_string()), "and")
            ),
        )),
    }
}

/// The faces (and vertex count) of a topology file, read by the frame format of its extension.
fn read_topology_file(path: &Path) -> Result<Topology> {
    match SequenceFormat::of(path).map(|f| f.reader) {
        Some(Reader::Frames(reader)) => (reader.topology)(path),
        _ => Err(Error::format(
            path,
            format!("a topology file is a mesh: {} file", frame_kinds()),
        )),
    }
}

// ---------------------------------------------------------------------------------------------
// Finding the sequences

/// One sequence to read, and its labels.
#[derive(Debug)]
struct Plan {
    person: String,
    expression: String,
    fps: Option<f32>,
    path: PathBuf,
    source: Source,
}

/// Lists a sequence's frames or reads its file's header, and checks the frame count.
/// `open`: what the dataset asks of a sequence file (a glTF animation's rate and options).
fn plan_source(path: &Path, stored: Stored, open: &Open) -> Result<Source> {
    let source = match stored {
        Stored::Folder => {
            let (reader, paths) = frame_files(path)?;
            Source::Frames { reader, paths }
        }
        Stored::File(format, open_file) => Source::File {
            format,
            path: path.to_path_buf(),
            file: open_file(path, open)?,
        },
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

/// The frame files of an expression folder, in natural order, and their format's reader.
fn frame_files(dir: &Path) -> Result<(FrameReader, Vec<PathBuf>)> {
    let mut format: Option<&'static SequenceFormat> = None;
    let mut reader = None;
    let mut frames = Vec::new();
    for entry in list_dir(dir)? {
        if entry.is_dir {
            return Err(Error::format(
                &entry.path,
                format!(
                    "unexpected folder inside an expression folder, which should hold only {} \
                     frames",
                    frame_kinds()
                ),
            ));
        }
        match SequenceFormat::of(&entry.path) {
            Some(found) => {
                let Reader::Frames(frame_reader) = found.reader else {
                    return Err(Error::format(
                        &entry.path,
                        format!(
                            "a sequence file inside an expression folder, which should hold \
                             only {} frames",
                            frame_kinds()
                        ),
                    ));
                };
                if let Some(first) = format
                    && first.name != found.name
                {
                    return Err(Error::format(
                        &entry.path,
                        format!(
                            "{} frame in an expression folder of {} frames: one folder holds \
                             the frames of one format",
                            found.name, first.name
                        ),
                    ));
                }
                format = Some(found);
                reader = Some(frame_reader);
                frames.push(entry.path);
            }
            None if is_non_data_file(&entry.lossy()) => {}
            None => {
                return Err(Error::format(
                    &entry.path,
                    format!(
                        "unexpected file in an expression folder, which should hold only {} \
                         frames ({IGNORED})",
                        frame_kinds()
                    ),
                ));
            }
        }
    }
    let Some(reader) = reader else {
        return Err(Error::format(
            dir,
            format!("no {} frames in this expression folder", frame_kinds()),
        ));
    };
    Ok((reader, frames))
}

/// The sequences of a dataset folder, sorted by person, then expression: without a manifest, or
/// with one that names no sequences but sets their fps (`settings`).
/// `gltf`: how glTF takes are read where the manifest does not say.
fn plan_from_tree(
    root: &Path,
    settings: Option<&manifest::Manifest>,
    gltf: &GltfOptions,
) -> Result<Vec<Plan>> {
    let mut plans = Vec::new();
    for entry in list_dir(root)? {
        if entry.is_dir {
            let person = entry.label()?;
            let open = Open {
                fps: settings.and_then(|m| m.fps_of(&person)),
                gltf: settings.map_or_else(|| gltf.clone(), |m| m.gltf_of(&person, gltf)),
            };
            plans.extend(plan_person(&entry.path, &person, &open)?);
            continue;
        }
        let name = entry.lossy();
        if name == MANIFEST_FILE || topology_names().any(|n| n == name) {
            continue;
        }
        if SequenceFormat::of(&entry.path).is_some() {
            return Err(Error::format(
                &entry.path,
                format!(
                    "sequence files belong in a person folder: {}",
                    layout_hint()
                ),
            ));
        }
        if !is_non_data_file(&name) {
            return Err(Error::format(
                &entry.path,
                format!(
                    "unexpected file at the dataset root, which should hold person folders, {} \
                     and {MANIFEST_FILE} ({IGNORED})",
                    or_list(topology_names())
                ),
            ));
        }
    }
    Ok(plans)
}

/// The sequences of one person folder, sorted by expression; `open.fps`: the manifest's for this
/// person (it also sets the rate a glTF file is sampled at).
fn plan_person(dir: &Path, person: &str, open: &Open) -> Result<Vec<Plan>> {
    let mut found: Vec<(String, PathBuf, Stored)> = Vec::new();
    for entry in list_dir(dir)? {
        let stored = if entry.is_dir {
            Stored::Folder
        } else {
            match SequenceFormat::of(&entry.path) {
                Some(format) => match format.reader {
                    Reader::File { open, .. } => Stored::File(format, open),
                    Reader::Frames(_) => {
                        return Err(Error::format(
                            &entry.path,
                            format!(
                                "{} frames belong in an expression folder: \
                                 <person>/<expression>/<frame>.{}",
                                format.name, format.extensions[0]
                            ),
                        ));
                    }
                },
                None if is_non_data_file(&entry.lossy()) => continue,
                None => {
                    return Err(Error::format(
                        &entry.path,
                        format!(
                            "unexpected file in a person folder, which should hold expression \
                             folders of {} frames and {} sequences ({IGNORED})",
                            frame_kinds(),
                            file_kinds()
                        ),
                    ));
                }
            }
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
        found.push((expression, entry.path, stored));
    }
    if found.is_empty() {
        return Err(Error::format(
            dir,
            format!(
                "this person folder holds no sequences (expression folders of {} frames, {} \
                 files)",
                frame_kinds(),
                file_kinds()
            ),
        ));
    }
    found.sort_by(|a, b| natural_cmp(&a.0, &b.0));
    found
        .into_iter()
        .map(|(expression, path, stored)| {
            let source = plan_source(&path, stored, open)?;
            Ok(Plan {
                person: person.to_owned(),
                expression,
                fps: open.fps.or(source.fps()),
                source,
                path,
            })
        })
        .collect()
}

/// The sequences a manifest names, in its order (or, when it names none, those of the tree with
/// its settings applied), its topology file (by default `<root>/topology.obj` or `<root>/topology.ply` where it
/// exists)
/// and its units.
fn plan_from_manifest(
    root: &Path,
    manifest_path: &Path,
    gltf: &GltfOptions,
) -> Result<(Vec<Plan>, Option<PathBuf>, Option<Units>)> {
    let mut manifest = manifest::read_manifest(root, manifest_path)?;
    let plans = if let Some(named) = manifest.sequences.take() {
        plan_named(manifest_path, named, &manifest, gltf)?
    } else {
        let plans = plan_from_tree(root, Some(&manifest), gltf)?;
        manifest.check_persons(plans.iter().map(|p| p.person.as_str()))?;
        plans
    };
    let topology = match manifest.topology {
        Some(path) => Some(path),
        None => topology_in(root)?,
    };
    Ok((plans, topology, manifest.units))
}

/// The `[[sequence]]` tables of the manifest at `manifest_path`, in its order.
fn plan_named(
    manifest_path: &Path,
    named: Vec<manifest::SequenceEntry>,
    manifest: &manifest::Manifest,
    gltf: &GltfOptions,
) -> Result<Vec<Plan>> {
    let mut plans = Vec::with_capacity(named.len());
    for seq in named {
        let stored = Stored::of(&seq.path, seq.is_dir).ok_or_else(|| {
            Error::format(
                manifest_path,
                format!(
                    "{}{} is neither a folder of {} frames nor {}",
                    seq.what,
                    seq.path.display(),
                    frame_kinds(),
                    a_file_kind()
                ),
            )
        })?;
        let mut options = manifest.gltf_of(&seq.person, gltf);
        if let Some(names) = &seq.animations {
            options.animations.clone_from(names);
        }
        let open = Open {
            fps: seq.fps,
            gltf: options,
        };
        let source = plan_source(&seq.path, stored, &open)?;
        plans.push(Plan {
            person: seq.person,
            expression: seq.expression,
            fps: seq.fps.or(source.fps()),
            source,
            path: seq.path,
        });
    }
    Ok(plans)
}

// ---------------------------------------------------------------------------------------------
// Reading the frames

/// The shared topology, from `file` or else from the first frame of `first` (a sequence file:
/// its faces), and the file it came from (for messages).
fn resolve_topology(file: Option<PathBuf>, first: &Source) -> Result<(Topology, PathBuf)> {
    match (file, first) {
        (Some(path), _) => Ok((read_topology_file(&path)?, path)),
        (None, Source::File { format, path, file }) => match file.topology() {
            Some(topology) => Ok((topology.clone(), path.clone())),
            None => Err(Error::format(
                path,
                format!(
                    "{} sequence needs a {} for its faces",
                    format.a(),
                    or_list(topology_names())
                ),
            )),
        },
        (None, Source::Frames { reader, paths }) => {
            let path = paths
                .first()
                .cloned()
                .ok_or_else(|| Error::Dataset("a sequence folder without frames".to_owned()))?;
            Ok(((reader.topology)(&path)?, path))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::fixtures::{err_text, frame_obj, obj_folder, write};
    use super::*;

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
    fn empty_or_short_sequences_are_errors() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path();
        obj_folder(&root.join("A/smile"), 3, 4);
        fs::create_dir_all(root.join("A/frown")).unwrap();
        let e = err_text(read_dataset(root));
        assert!(
            e.contains("frown") && e.contains("no .obj or .ply frames"),
            "{e}"
        );

        obj_folder(&root.join("A/frown"), 2, 4);
        assert!(err_text(read_dataset(root)).contains("at least 3 frames, found 2"));
    }

    #[test]
    fn the_format_table_is_the_one_dispatch_and_spells_the_messages() {
        for (i, f) in FORMATS.iter().enumerate() {
            for e in f.extensions {
                assert_eq!(*e, e.to_ascii_lowercase(), "{}", f.name);
                let path = PathBuf::from(format!("take.{}", e.to_ascii_uppercase()));
                let found = SequenceFormat::of(&path).map(|g| g.name);
                assert_eq!(found, Some(f.name), "{e} is claimed by one format only");
                assert!(
                    FORMATS[i + 1..].iter().all(|g| !g.extensions.contains(e)),
                    "{e} twice"
                );
            }
        }
        assert!(SequenceFormat::of(Path::new("notes.txt")).is_none());
        assert!(SequenceFormat::of(Path::new("obj")).is_none());
        // The messages list the formats from the table; with today's four they read so.
        assert_eq!(
            any_sequence(),
            "a folder of .obj or .ply frames, an .npy file or a .glb/.gltf file"
        );
        assert_eq!(frame_kinds(), ".obj or .ply");
        assert_eq!(file_kinds(), ".npy or .glb/.gltf");
        assert_eq!(a_file_kind(), "an .npy or .glb/.gltf file");
        assert_eq!(
            layout_hint(),
            "<root>/<person>/<expression>/ for obj or PLY frames, <root>/<person>/<expression>.npy \
             for arrays, <root>/<person>/<expression>.glb for glTF"
        );
        assert_eq!(
            topology_names().collect::<Vec<_>>(),
            ["topology.obj", "topology.ply"]
        );
        assert_eq!(or_list(["a".to_owned()]), "a");
    }
}
