//! npy sequences: one array per sequence, `<person>/<expression>.npy`, float32 or float64, in
//! the data's units, of shape `(frames, vertices, 3)` or `(frames, 3 x vertices)`: the 2-D layout
//! of speech-animation sets (VOCASET, BIWI), each row one frame's `x y z` interleaved.
//!
//! npy files may be little- or big-endian, C or Fortran order; they must have exactly the
//! `frames x vertices x 3` values their header announces, and a 2-D row a multiple of 3 values.
//! The array holds no faces: they come from the dataset's `topology.obj` (or `topology.ply`),
//! which must exist. Values are stored once, as `f32`: a
//! float64 array is converted in chunks of 64 Ki values, so no second full copy is ever held;
//! a value that is not finite (or outside the float32 range) is an error naming its frame,
//! vertex and coordinate.

use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use ndarray_npy::npy::header::Header as NpyFileHeader;

use crate::dataset::Frames;
use crate::error::{Error, Result};

use super::format::{Open, SequenceFile, first_of_all};

/// Reads an npy header: the npy entry of the format table. An fps asked for does not change
/// what is read.
pub(super) fn open(path: &Path, _open: &Open) -> Result<Box<dyn SequenceFile>> {
    Ok(Box::new(NpyHeader::read(path)?))
}

/// Reads a whole npy array of shape `(n, vertices, 3)` or `(n, 3 x vertices)` as `n` meshes
/// with the checks a sequence gets (a rig's shape deltas, `expressions.npy`; ICT-FaceKit's
/// identity modes, `identities.npy`, which the `facegen-demo` capture generator reads).
pub fn read_meshes(path: &Path) -> Result<Frames> {
    let header = NpyHeader::read(path)?;
    let mut positions = vec![0.0_f32; header.frames * header.vertices * 3];
    header.read_into(&mut positions, &mut Vec::new())?;
    Ok(Frames {
        count: header.frames,
        vertex_count: header.vertices,
        positions,
    })
}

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
    /// `(frames, 3 x vertices)` rather than `(frames, vertices, 3)`.
    flat: bool,
    frames: usize,
    vertices: usize,
    data_offset: u64,
}

/// Checks the header length an npy file announces (2 bytes after the magic and version in
/// format 1, 4 in formats 2 and 3) against the file's length, before the npy parser allocates
/// a buffer of that length; leaves the file at its start.
fn check_header_len(file: &mut File, path: &Path) -> Result<()> {
    let file_len = file.metadata().map_err(|e| Error::io(path, e))?.len();
    let mut start = [0_u8; 12];
    let n = file.read(&mut start).map_err(|e| Error::io(path, e))?;
    file.seek(SeekFrom::Start(0))
        .map_err(|e| Error::io(path, e))?;
    if n < 12 || &start[..6] != b"\x93NUMPY" {
        // Too short or not npy: the parser says what is wrong.
        return Ok(());
    }
    let (prefix, header_len) = match start[6] {
        1 => (10, u64::from(u16::from_le_bytes([start[8], start[9]]))),
        _ => (
            12,
            u64::from(u32::from_le_bytes([
                start[8], start[9], start[10], start[11],
            ])),
        ),
    };
    if prefix + header_len > file_len {
        return Err(Error::format(
            path,
            format!(
                "not a readable .npy file: its header announces {header_len} bytes of header, \
                 but the file holds {file_len} bytes in all"
            ),
        ));
    }
    Ok(())
}

impl NpyHeader {
    fn read(path: &Path) -> Result<Self> {
        let mut file = File::open(path).map_err(|e| Error::io(path, e))?;
        check_header_len(&mut file, path)?;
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
        let (frames, vertices, flat) = match header.shape[..] {
            [frames, vertices, 3] => (frames, vertices, false),
            [frames, width] if width % 3 == 0 => (frames, width / 3, true),
            [_, width] => {
                return Err(Error::format(
                    path,
                    format!(
                        "a 2-D array has shape (frames, 3 x vertices): {width} values per frame \
                         is not a multiple of 3"
                    ),
                ));
            }
            _ => {
                return Err(Error::format(
                    path,
                    format!(
                        "expected shape (frames, vertices, 3) or (frames, 3 x vertices), found \
                         {}",
                        shape_text(&header.shape)
                    ),
                ));
            }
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
                    "the header announces shape {}, which needs {} bytes of data, but the file \
                     holds {found}",
                    shape_text(&header.shape),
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
            flat,
            frames,
            vertices,
            data_offset,
        })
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
                // In file order; Fortran order runs the frame index fastest, then the vertex
                // (3-D) or the value within the row (2-D).
                let dest = match (self.fortran, self.flat) {
                    (false, _) => index,
                    (true, false) => {
                        let (t, rest) = (index % frames, index / frames);
                        let (v, k) = (rest % vertices, rest / vertices);
                        (t * vertices + v) * 3 + k
                    }
                    (true, true) => {
                        let (t, j) = (index % frames, index / frames);
                        t * 3 * vertices + j
                    }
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

/// A shape as numpy prints it: `(3, 12)`.
fn shape_text(shape: &[usize]) -> String {
    match shape {
        [one] => format!("({one},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(ToString::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

impl SequenceFile for NpyHeader {
    fn frame_count(&self) -> usize {
        self.frames
    }

    fn vertex_count(&self) -> usize {
        self.vertices
    }

    /// C order keeps the first frame at the start of the data: only it is read.
    fn read_first_into(&self, out: &mut [f32], buf: &mut Vec<u8>) -> Result<()> {
        if self.fortran {
            return first_of_all(self, out, buf);
        }
        self.read_into(out, buf)
    }

    /// Reads all values into `out` (C order, `f32`), converting chunk by chunk.
    fn read_into(&self, out: &mut [f32], buf: &mut Vec<u8>) -> Result<()> {
        let io = |e| Error::io(&self.path, e);
        let mut file = File::open(&self.path).map_err(io)?;
        file.seek(SeekFrom::Start(self.data_offset)).map_err(io)?;
        let little = self.little_endian;
        if self.float == NpyFloat::F32 && !self.fortran && little == cfg!(target_endian = "little")
        {
            // The file's bytes are the values as they lie in memory: read them in place, then
            // check them.
            file.read_exact(bytemuck::cast_slice_mut(out)).map_err(io)?;
            return match out.iter().position(|x| !x.is_finite()) {
                Some(i) => Err(self.non_finite(i, f64::from(out[i]))),
                None => Ok(()),
            };
        }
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
}

#[cfg(test)]
mod tests {
    use ndarray::{Array2, Array3, ShapeBuilder};

    use crate::read::fixtures::{err_text, frame_obj, npy, write};
    use crate::read::{TOPOLOGY_FILE, read_dataset, read_sequence};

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
    fn a_streamed_first_frame_is_the_sequence_s_first_frame_and_reads_no_further() {
        use crate::dataset::Sequences;
        use crate::read::DatasetFiles;
        use crate::read::fixtures::obj_folder;
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path();
        write(&root.join(TOPOLOGY_FILE), &frame_obj(0, 4));
        let values = |t: usize, v: usize, k: usize| (t * 100 + v * 10 + k) as f32 + 0.25;
        let c = Array3::from_shape_fn((3, 4, 3), |(t, v, k)| values(t, v, k));
        let fortran = Array3::from_shape_fn((3, 4, 3).f(), |(t, v, k)| values(t, v, k));
        npy(&root.join("A/c.npy"), &c);
        npy(&root.join("A/fortran.npy"), &fortran);
        obj_folder(&root.join("B/frames"), 3, 4);
        let files = DatasetFiles::open(root).unwrap();
        for i in 0..3 {
            let first = files.first_frame(i).unwrap();
            let sequence = files.sequence(i).unwrap();
            assert_eq!(first, sequence.frames.frame(0), "{}", sequence.expression);
        }
        // A NaN in the C-order file's second frame: the whole sequence no longer reads, its
        // first frame still does (only it is read).
        let mut damaged = c.clone();
        damaged[[1, 2, 0]] = f32::NAN;
        npy(&root.join("A/c.npy"), &damaged);
        let files = DatasetFiles::open(root).unwrap();
        let i = files
            .takes()
            .iter()
            .position(|t| t.expression == "c")
            .unwrap();
        let e = files.sequence(i).unwrap_err().to_string();
        assert!(
            e.contains("c.npy") && e.contains("frame 1, vertex 2") && e.contains("x coordinate"),
            "{e}"
        );
        assert_eq!(files.first_frame(i).unwrap(), c.as_slice().unwrap()[..12]);
    }

    #[test]
    fn npy_2d_frames_by_3v_layout_is_read_like_the_3d_one() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path();
        write(&root.join(TOPOLOGY_FILE), &frame_obj(0, 4));
        // Row t holds frame t's x y z interleaved, as speech-animation sets store them.
        let values = |t: usize, j: usize| (t * 100 + j) as f64 + 0.25;
        let flat = Array2::from_shape_fn((3, 12), |(t, j)| values(t, j) as f32);
        let wide = Array2::from_shape_fn((3, 12), |(t, j)| values(t, j));
        let fortran = Array2::from_shape_fn((3, 12).f(), |(t, j)| values(t, j) as f32);
        assert!(!fortran.is_standard_layout());
        let cube = Array3::from_shape_fn((3, 4, 3), |(t, v, k)| values(t, 3 * v + k) as f32);
        npy(&root.join("A/flat.npy"), &flat);
        npy(&root.join("A/wide.npy"), &wide);
        npy(&root.join("A/fortran.npy"), &fortran);
        npy(&root.join("A/cube.npy"), &cube);
        let data = read_dataset(root).unwrap();
        assert_eq!(data.sequences.len(), 4);
        for s in &data.sequences {
            assert_eq!((s.frames.count, s.frames.vertex_count), (3, 4));
            assert_eq!(
                s.frames.positions,
                flat.as_slice().unwrap(),
                "{}",
                s.expression
            );
        }
    }

    #[test]
    fn npy_shapes_that_are_not_frames_are_errors_naming_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path();
        write(&root.join(TOPOLOGY_FILE), &frame_obj(0, 4));
        let path = root.join("A/smile.npy");
        npy(&path, &Array2::<f32>::zeros((3, 13)));
        let e = err_text(read_dataset(root));
        assert!(
            e.contains("smile.npy")
                && e.contains("(frames, 3 x vertices)")
                && e.contains("13 values per frame is not a multiple of 3"),
            "{e}"
        );
        npy(&path, &ndarray::Array1::<f32>::zeros(36));
        let e = err_text(read_dataset(root));
        assert!(
            e.contains("smile.npy")
                && e.contains(
                    "expected shape (frames, vertices, 3) or (frames, 3 x vertices), found (36,)"
                ),
            "{e}"
        );
        npy(&path, &Array2::<f32>::zeros((3, 0)));
        let e = err_text(read_dataset(root));
        assert!(e.contains("smile.npy") && e.contains("no vertices"), "{e}");
        npy(&path, &Array2::<f32>::zeros((3, 15)));
        let e = err_text(read_dataset(root));
        assert!(
            e.contains("smile.npy") && e.contains("has 5 vertices") && e.contains("expected 4"),
            "{e}"
        );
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

    /// An npy v1 (or v2) header for `shape` of little-endian float32, as numpy writes it.
    fn header(shape: &str, version: u8) -> Vec<u8> {
        let dict = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': {shape}, }}");
        let prefix = if version == 1 { 10 } else { 12 };
        let len = (prefix + dict.len() + 1).div_ceil(64) * 64 - prefix;
        let mut text = format!("{dict:<width$}", width = len - 1);
        text.push('\n');
        let mut out = b"\x93NUMPY".to_vec();
        out.extend([version, 0]);
        if version == 1 {
            out.extend(u16::try_from(len).unwrap().to_le_bytes());
        } else {
            out.extend(u32::try_from(len).unwrap().to_le_bytes());
        }
        out.extend(text.as_bytes());
        out
    }

    #[test]
    fn npy_headers_claiming_huge_sizes_fail_before_allocating() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path();
        write(&root.join(TOPOLOGY_FILE), &frame_obj(0, 4));
        let path = root.join("A/huge.npy");
        std::fs::create_dir_all(root.join("A")).unwrap();
        // The header as written reads (the helper is sound).
        let mut small = header("(3, 4, 3)", 1);
        small.extend(vec![0_u8; 3 * 4 * 3 * 4]);
        std::fs::write(&path, &small).unwrap();
        assert_eq!(read_sequence(&path).unwrap().1.count, 3);

        // A trillion frames in a file of a few bytes: its data is not there.
        let mut huge = header("(1000000000000, 4, 3)", 1);
        huge.extend([0_u8; 48]);
        std::fs::write(&path, &huge).unwrap();
        let e = err_text(read_sequence(&path));
        assert!(
            e.contains("huge.npy")
                && e.contains("48000000000000 bytes of data")
                && e.contains("holds 48"),
            "{e}"
        );
        // Dimensions whose product overflows.
        std::fs::write(&path, header("(18446744073709551615, 4, 3)", 1)).unwrap();
        let e = err_text(read_sequence(&path));
        assert!(
            e.contains("huge.npy") && e.contains("too many bytes"),
            "{e}"
        );
        // A version 2 header whose length field claims 4 GB: refused before the npy parser
        // allocates a buffer for it.
        let mut long = header("(3, 4, 3)", 2);
        long[8..12].copy_from_slice(&0xffff_fff0_u32.to_le_bytes());
        std::fs::write(&path, &long).unwrap();
        let e = err_text(read_sequence(&path));
        assert!(
            e.contains("huge.npy") && e.contains("announces 4294967280 bytes of header"),
            "{e}"
        );

        // A sparse file whose length matches a header of 92 billion frames (4.4 TB of
        // float32): the sizes agree, and what is refused is the buffer, by the memory it needs.
        let frames: u64 = 92_000_000_000;
        let head = header(&format!("({frames}, 4, 3)"), 1);
        std::fs::write(&path, &head).unwrap();
        let file = std::fs::OpenOptions::new().write(true).open(&path).unwrap();
        if let Err(e) = file.set_len(head.len() as u64 + frames * 48) {
            eprintln!("SKIPPED the sparse-file case: this file system refuses a 4.4 TB file ({e})");
            return;
        }
        drop(file);
        let e = err_text(read_dataset(root));
        assert!(
            e.contains("huge.npy")
                && e.contains(&format!("{frames} frames of 4 vertices"))
                && e.contains("TiB of memory, more than the"),
            "{e}"
        );
    }
}
