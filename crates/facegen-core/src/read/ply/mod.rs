//! PLY frames: one Stanford PLY file per frame, in an expression folder
//! (`<person>/<expression>/<expression>.000001.ply`, as `FaMoS`, `CoMA` and the `D3DFACS`
//! registrations come).
//!
//! # The PLY subset
//!
//! The three encodings of PLY 1.0: `ascii`, `binary_little_endian` and `binary_big_endian`. The
//! `vertex` element must have scalar `x`, `y` and `z` properties of type `float` (`float32`) or
//! `double` (`float64`); its other properties (normals, colours, uv, confidences, lists) are
//! skipped by their declared types. Faces come from the `face` element's `vertex_indices` (or
//! `vertex_index`) list: any arity from 3 up, any integer count and index types. Every other
//! element (edges, materials, a camera) before or after the vertices is skipped by its declared
//! size, an element with list properties row by row. `comment` and `obj_info` lines are ignored.
//! Positions are stored as `f32`; a coordinate that is not finite in float32 is an error naming
//! its frame, vertex and axis.
//!
//! The vertex order is the order of the `vertex` element's rows, kept exactly.
//!
//! # What is checked
//!
//! The header (the `ply` magic, one `format` line, `element` and `property` lines, `end_header`),
//! then the data against it: a file that ends before its declared elements do is truncated, and
//! anything but white space after them is an error; each names the file. Only the first frame of
//! a sequence (or a `topology.ply`) has its faces stored; every file's faces are checked as they
//! are decoded (indices within the vertex count, at least 3 per face) and hashed, and the other
//! frames' hashes are compared with the topology's (a frame of another mesh with the same vertex
//! count is an error), without storing their faces.
//!
//! # Why facegen reads PLY itself
//!
//! The maintained PLY crate, `ply-rs-bw` 4.0 (a fork of the unmaintained `ply-rs` 0.1), keeps
//! the vertex order, but it decodes value by value from a `Read` stream into a new element per
//! row, looked up by property name, and it parses every frame's faces; it cannot write into the
//! sequence's buffer. facegen reads each file into a per-thread buffer and converts the vertex
//! block straight into the frame's slot of the sequence: one pass over the block when the rows
//! are `x y z` alone, one strided pass per coordinate otherwise. The comparison with the crate is
//! in `docs/design.md`, the speeds beside obj and npy in `docs/performance.md`.

use std::fs;
use std::path::Path;

use crate::error::{Error, Result};
use crate::mesh::Topology;

use super::format::{FaceSink, FrameRead, FrameReader};
use super::obj::{parse_index as parse_int, shown};

use header::{AXES, Element, Encoding, Ply, Role};

mod ascii;
mod binary;
mod header;

#[cfg(test)]
mod tests;

/// The PLY entry of the format table.
pub(super) const FRAMES: FrameReader = FrameReader {
    topology: read_topology,
    frame: read_frame,
};

/// Reads one PLY mesh: its vertices in file order (`x, y, z` interleaved) and its faces.
pub fn read_ply(path: &Path) -> Result<(Topology, Vec<f32>)> {
    let bytes = fs::read(path).map_err(|e| Error::io(path, e))?;
    let ply = Ply::parse(&bytes, path)?;
    let vertex_count = ply.vertex_count();
    // The header's counts were checked against the file's size, so this allocation is bounded.
    let mut positions = vec![0.0; 3 * vertex_count];
    let mut faces = Vec::new();
    ply.read(None, &mut positions, &mut FaceSink::storing(&mut faces))?;
    Ok((
        Topology {
            vertex_count,
            faces,
        },
        positions,
    ))
}

/// The faces of a PLY file that must have vertices: the first frame of a sequence, or a
/// `topology.ply`.
pub(super) fn read_topology(path: &Path) -> Result<Topology> {
    let (topology, _) = read_ply(path)?;
    if topology.vertex_count == 0 {
        return Err(Error::format(
            path,
            "no vertices (the vertex element is empty)",
        ));
    }
    Ok(topology)
}

/// Reads frame `frame` of a sequence: its vertices into `out`, its faces hashed, not stored. A
/// file whose vertex count differs from `out`'s is not read further: the caller reports it.
fn read_frame(bytes: &[u8], path: &Path, frame: usize, out: &mut [f32]) -> Result<FrameRead> {
    let ply = Ply::parse(bytes, path)?;
    let vertices = ply.vertex_count();
    let mut faces = FaceSink::default();
    if vertices.checked_mul(3) == Some(out.len()) {
        ply.read(Some(frame), out, &mut faces)?;
    }
    Ok(FrameRead {
        vertices,
        faces: faces.hash,
    })
}

impl Ply<'_> {
    /// Reads the vertices into `out` (`3 x vertex count` floats) and the faces into `faces`;
    /// walks everything else. `frame` names the frame in messages.
    fn read(&self, frame: Option<usize>, out: &mut [f32], faces: &mut FaceSink<'_>) -> Result<()> {
        debug_assert_eq!(out.len(), 3 * self.vertex_count());
        let role = |e: usize| match self.face {
            _ if e == self.vertex => Role::Vertex,
            Some((f, p)) if f == e => Role::Faces(p),
            _ => Role::Skip,
        };
        match self.encoding {
            Encoding::Ascii => self.read_ascii(frame, out, faces, role),
            Encoding::Binary { big_endian } => {
                self.read_binary(big_endian, frame, out, faces, role)
            }
        }
    }

    fn truncated(&self, element: &Element, row: usize) -> Error {
        Error::format(
            self.path,
            format!(
                "truncated: the file ends inside row {row} (0-based) of element '{}', which has \
                 {} rows",
                element.name, element.count
            ),
        )
    }

    fn non_finite(&self, frame: Option<usize>, vertex: usize, axis: usize, value: f64) -> Error {
        let frame = frame.map_or_else(String::new, |t| format!("frame {t}, "));
        let what = if value.is_finite() {
            "is outside the float32 range"
        } else {
            "is not finite"
        };
        Error::format(
            self.path,
            format!(
                "{frame}vertex {vertex} (0-based): the {} coordinate {value:e} {what}",
                AXES[axis]
            ),
        )
    }

    /// Vertex index `value` of face `row`, checked against the vertex count.
    fn face_index(&self, row: usize, value: i64) -> Result<u32> {
        let vertices = self.vertex_count();
        match usize::try_from(value) {
            Ok(i) if i < vertices => u32::try_from(i)
                .map_err(|_| Error::format(self.path, format!("vertex index {i} is too large"))),
            _ => Err(Error::format(
                self.path,
                format!(
                    "face {row} (0-based) refers to vertex {value}, but the file has {vertices} \
                     vertices"
                ),
            )),
        }
    }

    fn push_face(&self, row: usize, face: &[u32], faces: &mut FaceSink<'_>) -> Result<()> {
        if face.len() < 3 {
            return Err(Error::format(
                self.path,
                format!(
                    "face {row} (0-based) has {} vertices; a face needs at least 3",
                    face.len()
                ),
            ));
        }
        faces.push(face);
        Ok(())
    }

    /// Anything but white space after the last element is an error.
    fn check_end(&self, pos: usize) -> Result<()> {
        let rest = &self.bytes[pos..];
        if rest.iter().all(u8::is_ascii_whitespace) {
            return Ok(());
        }
        Err(Error::format(
            self.path,
            format!(
                "{} bytes after the last element that the header does not declare",
                rest.len()
            ),
        ))
    }
}
