//! What a format module provides to the reader: the entry a format has in the one dispatch
//! table ([`FORMATS`](super::FORMATS)), and the two shapes a format's reader takes.
//!
//! A format stores a sequence either as one file per frame in an expression folder (obj; a
//! [`FrameReader`] parses one frame) or as one file per sequence (npy, glTF; its `open` reads the
//! header into a [`SequenceFile`], which then reads every frame). The walker, the manifest,
//! `read_sequence` and every message that lists the formats go through the table, so a new
//! format is its module plus one line there.

use std::fmt;
use std::path::{Path, PathBuf};

use crate::error::Result;
use crate::mesh::{FaceHash, Topology};

use super::gltf::{GltfImport, GltfOptions};

/// One format: how messages name it, its extensions, and its reader.
#[derive(Debug)]
pub(super) struct SequenceFormat {
    /// As prose names it: `obj`, `npy`, `glTF`.
    pub name: &'static str,
    /// `a` or `an`, as said before the extension (`an .npy file`, `a .glb/.gltf file`).
    pub article: &'static str,
    /// Lower-case extensions, the usual one first.
    pub extensions: &'static [&'static str],
    pub reader: Reader,
}

/// How a format stores a sequence, and the functions that read it.
#[derive(Clone, Copy, Debug)]
pub(super) enum Reader {
    /// One file per frame, in an expression folder.
    Frames(FrameReader),
    /// One file per sequence. `holds` says what such a file holds, for messages (`arrays`).
    File { holds: &'static str, open: OpenFile },
}

/// What the dataset asks of a sequence file as it is opened.
#[derive(Clone, Debug, Default, PartialEq)]
pub(super) struct Open {
    /// The rate to sample a glTF animation at (`None`: the file's own frames).
    pub fps: Option<f32>,
    /// How a glTF take is read: which animations, and whether it is welded.
    pub gltf: GltfOptions,
}

/// Reads a sequence file's header, given its path and what the dataset asks of it.
pub(super) type OpenFile = fn(&Path, &Open) -> Result<Box<dyn SequenceFile>>;

/// The readers of a format that stores one frame per file.
#[derive(Clone, Copy, Debug)]
pub(super) struct FrameReader {
    /// The faces of one frame file (the first frame of a sequence), which must have vertices.
    pub topology: fn(&Path) -> Result<Topology>,
    /// Parses the bytes of the file at `path`, frame `frame` of its sequence (for messages), into
    /// `out` (`3 x vertex count` floats) and returns how many vertices the file holds (vertices
    /// beyond the end of `out` are counted, not stored) and the hash of its faces: the caller
    /// checks both against the topology.
    pub frame: fn(&[u8], &Path, usize, &mut [f32]) -> Result<FrameRead>,
}

/// What reading one frame file found besides its positions.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct FrameRead {
    /// Vertices in the file.
    pub vertices: usize,
    /// The file's faces, hashed as read; no faces at all (a frame of `v` lines only) hash to
    /// zero faces, which the caller accepts for any topology.
    pub faces: FaceHash,
}

/// Where a mesh reader puts the faces it parses: into `store` where given (a topology), and
/// always into `hash` (a frame, compared with the topology).
#[derive(Debug, Default)]
pub(super) struct FaceSink<'a> {
    pub store: Option<&'a mut Vec<Vec<u32>>>,
    pub hash: FaceHash,
}

impl<'a> FaceSink<'a> {
    pub fn storing(faces: &'a mut Vec<Vec<u32>>) -> Self {
        Self {
            store: Some(faces),
            hash: FaceHash::new(),
        }
    }

    pub fn push(&mut self, face: &[u32]) {
        self.hash.push(face);
        if let Some(store) = self.store.as_deref_mut() {
            store.push(face.to_vec());
        }
    }
}

/// A sequence file whose header has been read: what is known before its frames are.
pub(super) trait SequenceFile: fmt::Debug + Send + Sync {
    fn frame_count(&self) -> usize;

    fn vertex_count(&self) -> usize;

    /// The frame rate the file itself states, where it does.
    fn fps(&self) -> Option<f32> {
        None
    }

    /// The faces the file holds; `None`: they come from the dataset's `topology.obj`.
    fn topology(&self) -> Option<&Topology> {
        None
    }

    /// What reading a glTF take found (its animations, its weld); `None` for other formats.
    fn gltf_import(&self) -> Option<&GltfImport> {
        None
    }

    /// Reads every frame into `out` (`frame_count x 3 x vertex_count` floats, frame-major).
    /// `scratch` is a per-thread buffer the caller reuses across files.
    fn read_into(&self, out: &mut [f32], scratch: &mut Vec<u8>) -> Result<()>;

    /// Reads the first frame into `out` (`3 x vertex_count` floats); by default by reading
    /// them all ([`first_of_all`]).
    fn read_first_into(&self, out: &mut [f32], scratch: &mut Vec<u8>) -> Result<()> {
        first_of_all(self, out, scratch)
    }
}

/// The first frame of `file` into `out`, by reading every frame.
pub(super) fn first_of_all<F: SequenceFile + ?Sized>(
    file: &F,
    out: &mut [f32],
    scratch: &mut Vec<u8>,
) -> Result<()> {
    let mut all = vec![0.0; file.frame_count() * out.len()];
    file.read_into(&mut all, scratch)?;
    let n = out.len();
    out.copy_from_slice(&all[..n]);
    Ok(())
}

impl SequenceFormat {
    /// A format that stores one frame per file.
    pub const fn frames(
        name: &'static str,
        article: &'static str,
        extensions: &'static [&'static str],
        reader: FrameReader,
    ) -> Self {
        Self {
            name,
            article,
            extensions,
            reader: Reader::Frames(reader),
        }
    }

    /// A format that stores one sequence per file.
    pub const fn file(
        name: &'static str,
        article: &'static str,
        extensions: &'static [&'static str],
        holds: &'static str,
        open: OpenFile,
    ) -> Self {
        Self {
            name,
            article,
            extensions,
            reader: Reader::File { holds, open },
        }
    }

    /// The extensions as messages spell them: `.glb/.gltf`.
    pub fn spelled(&self) -> String {
        self.extensions
            .iter()
            .map(|e| format!(".{e}"))
            .collect::<Vec<_>>()
            .join("/")
    }

    /// With its article: `an .npy`.
    pub fn a(&self) -> String {
        format!("{} {}", self.article, self.spelled())
    }
}

/// Where one sequence's frames come from, with what was learnt before reading them.
#[derive(Debug)]
pub(super) enum Source {
    /// One file per frame, in order, and their format's reader.
    Frames {
        reader: FrameReader,
        paths: Vec<PathBuf>,
    },
    /// One file holding the whole sequence, its header read.
    File {
        format: &'static SequenceFormat,
        path: PathBuf,
        file: Box<dyn SequenceFile>,
    },
}

impl Source {
    /// The file a message about the whole source names: the sequence file, or the folder of
    /// its frames.
    pub fn path(&self) -> &Path {
        match self {
            Source::Frames { paths, .. } => paths
                .first()
                .and_then(|p| p.parent())
                .unwrap_or_else(|| Path::new("")),
            Source::File { path, .. } => path,
        }
    }

    pub fn frame_count(&self) -> usize {
        match self {
            Source::Frames { paths, .. } => paths.len(),
            Source::File { file, .. } => file.frame_count(),
        }
    }

    /// The frame rate the data itself states (a glTF file's evenly spaced keyframes).
    pub fn fps(&self) -> Option<f32> {
        match self {
            Source::Frames { .. } => None,
            Source::File { file, .. } => file.fps(),
        }
    }

    /// The format of a sequence file that holds no faces and takes them from `topology.obj`.
    pub fn faces_from_topology_file(&self) -> Option<&'static SequenceFormat> {
        match self {
            Source::File { format, file, .. } if file.topology().is_none() => Some(format),
            _ => None,
        }
    }
}
