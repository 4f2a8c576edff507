//! obj frames: one Wavefront obj file per frame, in an expression folder.
//!
//! # The obj subset
//!
//! `v x y z` lines in file order (a 4th `w` or colour values are ignored); `f` lines with `i`,
//! `i/j`, `i//k` and `i/j/k` vertices, negative (relative) indices included; `vn vt vp o g s
//! usemtl mtllib` lines and `#` comments are ignored; any other statement (e.g. `l`, `cstype`)
//! is an error. Line continuations (`\` at the end of a line) are not supported.
//!
//! The vertex order is the order of the `v` lines, kept exactly: general obj loaders (tobj)
//! reorder vertices by first use in faces and drop unreferenced ones, so facegen parses obj
//! itself. The faces of a sequence come from its first frame (or the dataset's `topology.obj`);
//! the other frames' `v` lines are read straight into their slots of the sequence's buffer, and
//! their `f` lines, where they have any, are hashed as they are parsed and compared with the
//! topology's (a frame of another mesh with the same vertex count is an error).

use std::fs;
use std::path::Path;

use crate::error::{Error, Result};
use crate::mesh::Topology;

use super::format::{FaceSink, FrameRead, FrameReader};

/// The obj entry of the format table.
pub(super) const FRAMES: FrameReader = FrameReader {
    topology: read_topology,
    frame: read_frame,
};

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
        &mut FaceSink::storing(&mut faces),
    )?;
    Ok((
        Topology {
            vertex_count,
            faces,
        },
        positions,
    ))
}

/// The faces of an obj file that must have vertices: the first frame of a sequence, or a
/// `topology.obj`.
pub(super) fn read_topology(path: &Path) -> Result<Topology> {
    let (topology, _) = read_obj(path)?;
    if topology.vertex_count == 0 {
        return Err(Error::format(path, "no vertices (`v` lines)"));
    }
    Ok(topology)
}

/// Parses frame `frame` of a sequence: its `v` lines into `out`, its `f` lines hashed.
fn read_frame(bytes: &[u8], path: &Path, frame: usize, out: &mut [f32]) -> Result<FrameRead> {
    let mut faces = FaceSink::default();
    let vertices = parse_obj(bytes, path, Some(frame), Positions::Fill(out), &mut faces)?;
    Ok(FrameRead {
        vertices,
        faces: faces.hash,
    })
}

/// Where parsed vertex positions go.
enum Positions<'a> {
    /// Appended (a mesh of unknown size).
    Grow(&'a mut Vec<f32>),
    /// Written in place; vertices beyond its end are counted, not stored.
    Fill(&'a mut [f32]),
}

/// Parses obj `bytes` (the subset in the module docs): stores the `v` lines in file order and
/// hands the faces to `faces`. Returns the number of vertices in the file. `frame` names the
/// frame in messages.
fn parse_obj(
    bytes: &[u8],
    path: &Path,
    frame: Option<usize>,
    mut positions: Positions<'_>,
    faces: &mut FaceSink<'_>,
) -> Result<usize> {
    let at = |line: usize, message: String| Error::format(path, format!("line {line}: {message}"));
    let mut vertices = 0_usize;
    // The largest positive face index (1-based) and its line, checked once all `v` lines are in.
    let mut furthest: Option<(u64, usize)> = None;
    let mut face = Vec::with_capacity(8);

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
                let max = parse_face(rest, vertices, &mut face).map_err(|m| at(line_no, m))?;
                if max.is_some_and(|m| furthest.is_none_or(|(f, _)| m > f)) {
                    furthest = max.map(|m| (m, line_no));
                }
                faces.push(&face);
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

/// The zero-based vertex indices of an `f` line (after the keyword) into `face`, `vertices`
/// having been defined so far; returns its largest positive (1-based) index, which the caller
/// checks against the final vertex count.
fn parse_face(
    mut rest: &[u8],
    vertices: usize,
    face: &mut Vec<u32>,
) -> Result<Option<u64>, String> {
    face.clear();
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
    Ok(max)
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
pub(super) fn parse_index(s: &[u8]) -> Option<i64> {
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
pub(super) fn shown(token: &[u8]) -> String {
    let text = String::from_utf8_lossy(token);
    if text.chars().count() > 40 {
        format!("{}...", text.chars().take(40).collect::<String>())
    } else {
        text.into_owned()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::read::fixtures::{err_text, frame_obj, obj_folder, write};
    use crate::read::read_dataset;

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
    fn a_frame_of_another_mesh_with_the_same_vertex_count_is_an_error_naming_it() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path();
        let seq = root.join("A/smile");
        obj_folder(&seq, 3, 5);
        let with_faces = |t: usize, faces: &str| {
            let mut text = frame_obj(t, 5).replace("f 1 2 3 4\n", "");
            text.push_str(faces);
            text
        };
        // Same 5 vertices, another face.
        write(&seq.join("frame_1.obj"), &with_faces(1, "f 1 2 3 5\n"));
        let e = err_text(read_dataset(root));
        assert!(
            e.contains("frame_1.obj")
                && e.contains("frame 1 (0-based) is another mesh")
                && e.contains("frame_0.obj"),
            "{e}"
        );
        // The same quad written with relative indices and texture / normal indices is the
        // same face list.
        write(
            &seq.join("frame_1.obj"),
            &with_faces(1, "vt 0 0\nvn 0 0 1\nf -5/1/1 -4/1/1 3//1 4\n"),
        );
        assert!(read_dataset(root).is_ok());
        // One face more.
        write(
            &seq.join("frame_2.obj"),
            &with_faces(2, "f 1 2 3 4\nf 2 3 5\n"),
        );
        let e = err_text(read_dataset(root));
        assert!(
            e.contains("frame_2.obj") && e.contains("its 2 faces differ from the 1 faces"),
            "{e}"
        );
        // A frame of `v` lines only takes the topology's faces.
        write(&seq.join("frame_2.obj"), &with_faces(2, ""));
        let data = read_dataset(root).unwrap();
        assert_eq!(data.sequences[0].frames.count, 3);
        // Against a topology.obj: every frame differs from it.
        write(&root.join("topology.obj"), &with_faces(0, "f 5 4 3 2\n"));
        let e = err_text(read_dataset(root));
        assert!(
            e.contains("is another mesh") && e.contains("topology.obj"),
            "{e}"
        );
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
}
