//! PLY files written byte by byte here, in every encoding, read back exactly.

use std::fs;
use std::path::Path;

use ndarray::Array3;

use super::read_ply;
use crate::read::fixtures::{err_text, frame_obj, npy, write};
use crate::read::{read_dataset, read_sequence};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Enc {
    Ascii,
    Le,
    Be,
}

const ENCODINGS: [Enc; 3] = [Enc::Ascii, Enc::Le, Enc::Be];

/// A PLY file under construction: header lines, then values in the file's encoding.
struct PlyBytes {
    enc: Enc,
    header: String,
    data: Vec<u8>,
}

impl PlyBytes {
    fn new(enc: Enc) -> Self {
        let format = match enc {
            Enc::Ascii => "ascii",
            Enc::Le => "binary_little_endian",
            Enc::Be => "binary_big_endian",
        };
        Self {
            enc,
            header: format!("ply\nformat {format} 1.0\ncomment written by a test\n"),
            data: Vec::new(),
        }
    }

    fn line(mut self, line: &str) -> Self {
        self.header.push_str(line);
        self.header.push('\n');
        self
    }

    /// Appends `value` as PLY type `ty`.
    fn put(&mut self, ty: &str, value: f64) {
        macro_rules! binary {
            ($t:ty) => {{
                let x = value as $t;
                if self.enc == Enc::Be {
                    self.data.extend_from_slice(&x.to_be_bytes());
                } else {
                    self.data.extend_from_slice(&x.to_le_bytes());
                }
            }};
        }
        if self.enc == Enc::Ascii {
            let text = match ty {
                "float" | "float32" => format!("{}", value as f32),
                "double" | "float64" => format!("{value}"),
                _ => format!("{}", value as i64),
            };
            self.data.extend_from_slice(text.as_bytes());
            self.data.push(b' ');
            return;
        }
        match ty {
            "char" | "int8" => binary!(i8),
            "uchar" | "uint8" => binary!(u8),
            "short" | "int16" => binary!(i16),
            "ushort" | "uint16" => binary!(u16),
            "int" | "int32" => binary!(i32),
            "uint" | "uint32" => binary!(u32),
            "float" | "float32" => binary!(f32),
            "double" | "float64" => binary!(f64),
            other => panic!("not a PLY type: {other}"),
        }
    }

    /// Appends a list: its length as `count`, its items as `item`.
    fn list(&mut self, count: &str, item: &str, values: &[f64]) {
        self.put(count, values.len() as f64);
        for &v in values {
            self.put(item, v);
        }
    }

    /// Ends an ascii row (binary rows need no separator).
    fn end_row(&mut self) {
        if self.enc == Enc::Ascii {
            self.data.pop();
            self.data.push(b'\n');
        }
    }

    fn bytes(&self) -> Vec<u8> {
        let mut out = format!("{}end_header\n", self.header).into_bytes();
        out.extend_from_slice(&self.data);
        out
    }

    fn write(&self, path: &Path) {
        fs::create_dir_all(path.parent().unwrap()).unwrap();
        fs::write(path, self.bytes()).unwrap();
    }
}

/// Vertex `i` of frame `t`: coordinates that encode both, not exact in float32.
fn position(t: usize, i: usize) -> [f64; 3] {
    [
        i as f64 + 0.1,
        t as f64 - 0.3,
        -10.0 * t as f64 - i as f64 - 1e-9,
    ]
}

/// What facegen should read for `position(t, i)`: a float written as float, a double narrowed
/// once (not rounded through float32 text or bytes first).
fn expected(t: usize, vertices: usize) -> Vec<f32> {
    (0..vertices)
        .flat_map(|i| position(t, i))
        .map(|v| v as f32)
        .collect()
}

/// The faces of [`plain`]: a triangle and a quad, out of vertex order.
const PLAIN_FACES: [&[f64]; 2] = [&[3.0, 0.0, 2.0], &[1.0, 3.0, 2.0, 0.0]];

/// A mesh of `vertices` x y z rows (vertex `i` at `position(t, i)`, coordinates of type
/// `coordinate`) and [`PLAIN_FACES`], in `enc`.
fn plain(enc: Enc, t: usize, vertices: usize, coordinate: &str) -> PlyBytes {
    plain_with(enc, vertices, coordinate, &PLAIN_FACES, |i| position(t, i))
}

fn plain_with(
    enc: Enc,
    vertices: usize,
    coordinate: &str,
    faces: &[&[f64]],
    position: impl Fn(usize) -> [f64; 3],
) -> PlyBytes {
    let mut ply = PlyBytes::new(enc)
        .line(&format!("element vertex {vertices}"))
        .line(&format!("property {coordinate} x"))
        .line(&format!("property {coordinate} y"))
        .line(&format!("property {coordinate} z"))
        .line(&format!("element face {}", faces.len()))
        .line("property list uchar int vertex_indices");
    for i in 0..vertices {
        for v in position(i) {
            ply.put(coordinate, v);
        }
        ply.end_row();
    }
    for face in faces {
        ply.list("uchar", "int", face);
        ply.end_row();
    }
    ply
}

/// The vertex layouts a registration may use: `x y z` alone (one pass), with normals and
/// colours around them (fixed-size rows, strided), and with a list on every vertex (row by row).
#[derive(Clone, Copy, Debug)]
enum Layout {
    Packed,
    Strided,
    WithList,
}

/// Five vertices in `layout`, an element before them, faces with an extra property, and a list
/// element after the faces.
fn rich(enc: Enc, layout: Layout, coordinate: &str) -> PlyBytes {
    rich_with(enc, layout, coordinate, |i| position(0, i))
}

fn rich_with(
    enc: Enc,
    layout: Layout,
    coordinate: &str,
    position: impl Fn(usize) -> [f64; 3],
) -> PlyBytes {
    let c = coordinate;
    let mut ply = PlyBytes::new(enc)
        .line("obj_info scanner 3")
        .line("element camera 1")
        .line("property float view_px")
        .line("property uchar kind")
        .line("element vertex 5");
    ply = match layout {
        Layout::Packed => ply
            .line(&format!("property {c} x"))
            .line(&format!("property {c} y"))
            .line(&format!("property {c} z")),
        Layout::Strided => ply
            .line("property float nx")
            .line(&format!("property {c} x"))
            .line("property uchar red")
            .line(&format!("property {c} y"))
            .line(&format!("property {c} z"))
            .line("property ushort label")
            .line("property double confidence"),
        Layout::WithList => ply
            .line(&format!("property {c} x"))
            .line(&format!("property {c} y"))
            .line("property list uchar float texcoord")
            .line(&format!("property {c} z"))
            .line("property char flag"),
    };
    ply = ply
        .line("element face 3")
        .line("property list uchar int vertex_indices")
        .line("property uchar flags")
        .line("element edge 2")
        .line("property list int uint vertex_pair")
        .line("property float crease");
    ply.put("float", 35.5);
    ply.put("uchar", 7.0);
    ply.end_row();
    for i in 0..5 {
        let [x, y, z] = position(i);
        match layout {
            Layout::Packed => [x, y, z].iter().for_each(|&v| ply.put(c, v)),
            Layout::Strided => {
                ply.put("float", -0.5);
                ply.put(c, x);
                ply.put("uchar", 200.0 + i as f64);
                ply.put(c, y);
                ply.put(c, z);
                ply.put("ushort", 60_000.0);
                ply.put("double", 0.25);
            }
            Layout::WithList => {
                ply.put(c, x);
                ply.put(c, y);
                // Rows of different lengths, one empty.
                let uv: Vec<f64> = (0..i % 3).map(|k| k as f64 * 0.5).collect();
                ply.list("uchar", "float", &uv);
                ply.put(c, z);
                ply.put("char", -3.0);
            }
        }
        ply.end_row();
    }
    for face in [
        &[4.0, 0.0, 2.0][..],
        &[1.0, 3.0, 4.0, 0.0],
        &[0.0, 1.0, 2.0, 3.0, 4.0],
    ] {
        ply.list("uchar", "int", face);
        ply.put("uchar", 1.0);
        ply.end_row();
    }
    for edge in [[0.0, 1.0], [3.0, 4.0]] {
        ply.list("int", "uint", &edge);
        ply.put("float", 0.0);
        ply.end_row();
    }
    ply
}

#[test]
fn every_encoding_layout_and_precision_reads_back_exactly_in_vertex_order() {
    let dir = tempfile::tempdir().unwrap();
    for enc in ENCODINGS {
        for layout in [Layout::Packed, Layout::Strided, Layout::WithList] {
            for coordinate in ["float", "double", "float32", "float64"] {
                let path = dir
                    .path()
                    .join(format!("{enc:?}_{layout:?}_{coordinate}.ply"));
                rich(enc, layout, coordinate).write(&path);
                let (topology, positions) =
                    read_ply(&path).unwrap_or_else(|e| panic!("{enc:?} {layout:?}: {e}"));
                let what = format!("{enc:?} {layout:?} {coordinate}");
                assert_eq!(topology.vertex_count, 5, "{what}");
                assert_eq!(positions, expected(0, 5), "{what}");
                assert_eq!(
                    topology.faces,
                    vec![vec![4, 0, 2], vec![1, 3, 4, 0], vec![0, 1, 2, 3, 4]],
                    "{what}"
                );
            }
        }
    }
    // The double-precision values really are narrowed once, not read as float32.
    let [x, ..] = position(0, 1);
    assert!((f64::from(x as f32) - x).abs() > 1e-9);
}

#[test]
fn face_lists_of_any_integer_type_named_vertex_index_or_vertex_indices() {
    let dir = tempfile::tempdir().unwrap();
    for enc in ENCODINGS {
        for (count, item, name) in [
            ("uint8", "uint32", "vertex_index"),
            ("int", "ushort", "vertex_indices"),
            ("ushort", "char", "vertex_index"),
            ("uint", "short", "vertex_indices"),
        ] {
            let mut ply = PlyBytes::new(enc)
                .line("element vertex 5")
                .line("property float x")
                .line("property float y")
                .line("property float z")
                .line("element face 3")
                .line("property uchar flags")
                .line(&format!("property list {count} {item} {name}"));
            for i in 0..5 {
                for v in position(0, i) {
                    ply.put("float", v);
                }
                ply.end_row();
            }
            for face in [
                &[2.0, 1.0, 0.0][..],
                &[4.0, 3.0, 2.0, 1.0],
                &[0.0, 1.0, 2.0, 3.0, 4.0],
            ] {
                ply.put("uchar", 0.0);
                ply.list(count, item, face);
                ply.end_row();
            }
            let path = dir.path().join("f.ply");
            ply.write(&path);
            let (topology, positions) = read_ply(&path).unwrap();
            assert_eq!(
                topology.faces,
                vec![vec![2, 1, 0], vec![4, 3, 2, 1], vec![0, 1, 2, 3, 4]],
                "{enc:?} {count} {item} {name}"
            );
            assert_eq!(positions, expected(0, 5));
        }
    }
}

#[test]
fn a_ply_sequence_reads_frames_in_natural_order_and_faces_from_its_first_frame() {
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("A/smile");
    // Written out of order, each frame in another encoding. (Until issue 12 frame 1's face
    // block referred to a vertex that does not exist, and was accepted because only the first
    // frame's faces were parsed; every frame's faces are now checked against the topology.)
    let frames = [(10, Enc::Be, 2), (1, Enc::Ascii, 0), (2, Enc::Le, 1)];
    for (number, enc, t) in frames {
        plain_with(enc, 4, "float", &PLAIN_FACES, |i| position(t, i))
            .write(&seq.join(format!("smile.{number:06}.ply")));
    }
    let data = read_dataset(dir.path()).unwrap();
    assert_eq!(data.topology.faces, vec![vec![3, 0, 2], vec![1, 3, 2, 0]]);
    let frames = &data.sequences[0].frames;
    assert_eq!((frames.count, frames.vertex_count), (3, 4));
    for t in 0..3 {
        assert_eq!(frames.frame(t), expected(t, 4), "frame {t}");
    }
    // Given directly, too.
    let (topology, frames) = read_sequence(&seq).unwrap();
    assert_eq!(topology, data.topology);
    assert_eq!(frames.positions, data.sequences[0].frames.positions);
}

#[test]
fn topology_ply_gives_the_faces_and_two_topology_files_are_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let topology = plain(Enc::Le, 0, 4, "float");
    topology.write(&root.join("topology.ply"));
    // PLY frames without faces, and an npy sequence, both take theirs from topology.ply.
    for t in 0..3 {
        let mut ply = PlyBytes::new(Enc::Be)
            .line("element vertex 4")
            .line("property double x")
            .line("property double y")
            .line("property double z");
        (0..4).for_each(|i| position(t, i).iter().for_each(|&v| ply.put("double", v)));
        ply.write(&root.join(format!("A/smile/smile.{:06}.ply", t + 1)));
    }
    let array = Array3::from_shape_fn((3, 4, 3), |(t, i, k)| position(t, i)[k] as f32);
    npy(&root.join("A/frown.npy"), &array);
    let data = read_dataset(root).unwrap();
    assert_eq!(data.topology.faces, vec![vec![3, 0, 2], vec![1, 3, 2, 0]]);
    for s in &data.sequences {
        assert_eq!(s.frames.frame(2), expected(2, 4), "{}", s.expression);
    }
    let (found, _) = read_sequence(&root.join("A/frown.npy")).unwrap();
    assert_eq!(found.faces, data.topology.faces);

    write(&root.join("topology.obj"), &frame_obj(0, 4));
    let e = err_text(read_dataset(root));
    assert!(
        e.contains("topology.obj") && e.contains("topology.ply") && e.contains("two topology"),
        "{e}"
    );
    let e = err_text(read_sequence(&root.join("A/frown.npy")));
    assert!(e.contains("two topology"), "{e}");
}

#[test]
fn obj_and_ply_frames_do_not_mix_in_one_folder() {
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("A/smile");
    write(&seq.join("frame_0.obj"), &frame_obj(0, 4));
    plain(Enc::Le, 1, 4, "float").write(&seq.join("frame_1.ply"));
    write(&seq.join("frame_2.obj"), &frame_obj(2, 4));
    let e = err_text(read_dataset(dir.path()));
    assert!(
        e.contains("frame_1.ply") && e.contains("PLY frame in an expression folder of obj"),
        "{e}"
    );
}

/// A three-frame PLY sequence in `<root>/A/smile`, returning the path of frame `t`.
fn sequence(root: &Path, enc: Enc) -> impl Fn(usize) -> std::path::PathBuf {
    let seq = root.join("A/smile");
    for t in 0..3 {
        plain(enc, t, 4, "float").write(&seq.join(format!("smile.{:06}.ply", t + 1)));
    }
    move |t| seq.join(format!("smile.{:06}.ply", t + 1))
}

#[test]
fn truncated_files_are_errors_naming_the_file() {
    for enc in ENCODINGS {
        let dir = tempfile::tempdir().unwrap();
        let frame = sequence(dir.path(), enc);
        assert!(read_dataset(dir.path()).is_ok(), "{enc:?}");
        let whole = fs::read(frame(1)).unwrap();
        // Cut inside the last face (a frame whose faces are walked, not stored), then inside the
        // vertex block, then inside the header.
        let in_faces = whole.len() - 3;
        let header_end = whole
            .windows(11)
            .position(|w| w == b"end_header\n")
            .unwrap()
            + 11;
        for cut in [in_faces, header_end + 13, header_end - 4] {
            fs::write(frame(1), &whole[..cut]).unwrap();
            let e = err_text(read_dataset(dir.path()));
            let name = "smile.000002.ply";
            let said = if cut < header_end {
                "no end_header"
            } else {
                "truncated"
            };
            assert!(
                e.contains(name) && e.contains(said),
                "{enc:?} cut at {cut}: {e}"
            );
        }
        // The first frame gives the faces: cut there too.
        let first = fs::read(frame(0)).unwrap();
        fs::write(frame(0), &first[..first.len() - 2]).unwrap();
        let e = err_text(read_dataset(dir.path()));
        assert!(
            e.contains("smile.000001.ply") && e.contains("truncated"),
            "{enc:?}: {e}"
        );
    }
    // Where the walk stops: in which row of which element.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("m.ply");
    let bytes = plain(Enc::Le, 0, 4, "float").bytes();
    fs::write(&path, &bytes[..bytes.len() - 3]).unwrap();
    let e = err_text(read_ply(&path));
    assert!(
        e.contains("m.ply") && e.contains("row 1 (0-based) of element 'face'"),
        "{e}"
    );
}

#[test]
fn bad_headers_are_errors_naming_the_file_and_what_is_wrong() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.ply");
    let check = |text: &str, says: &[&str]| {
        fs::write(&path, text).unwrap();
        let e = err_text(read_ply(&path));
        assert!(e.contains("bad.ply"), "{e}");
        for s in says {
            assert!(e.contains(s), "expected '{s}' in: {e}");
        }
    };
    let xyz = "property float x\nproperty float y\nproperty float z\n";
    check("v 0 0 0\n", &["not a PLY file", "'v 0 0 0'"]);
    check(
        &format!("ply\nformat binary_middle_endian 1.0\nelement vertex 1\n{xyz}end_header\n"),
        &[
            "header line 2",
            "unsupported PLY format 'binary_middle_endian'",
        ],
    );
    check(
        &format!("ply\nformat ascii 2.0\nelement vertex 1\n{xyz}end_header\n0 0 0\n"),
        &["unsupported PLY version '2.0'"],
    );
    check(
        "ply\nformat ascii 1.0\nelement vertex 1\nproperty flaot x\nend_header\n",
        &["header line 4", "unknown property type 'flaot'"],
    );
    check(
        &format!("ply\nformat ascii 1.0\nelement vertex 1\n{xyz}"),
        &["no end_header line"],
    );
    check(
        &format!("ply\nelement vertex 1\n{xyz}end_header\n0 0 0\n"),
        &["no format line"],
    );
    check(
        "ply\nformat ascii 1.0\nproperty float x\nend_header\n",
        &["header line 3", "a property before any element"],
    );
    check(
        "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n0 0\n",
        &["no 'z' property", "it has: x y"],
    );
    check(
        "ply\nformat ascii 1.0\nelement vertex 1\nproperty int x\nproperty float y\nproperty \
         float z\nend_header\n0 0 0\n",
        &["vertex property 'x' is of type int, expected float or double"],
    );
    check(
        &format!(
            "ply\nformat ascii 1.0\nelement vertex 3\n{xyz}element face 1\nproperty list uchar \
             int corners\nend_header\n0 0 0\n0 0 0\n0 0 0\n3 0 1 2\n"
        ),
        &["no vertex_indices or vertex_index list"],
    );
    check(
        &format!(
            "ply\nformat ascii 1.0\nelement vertex 3\n{xyz}element face 1\nproperty list uchar \
             float vertex_indices\nend_header\n0 0 0\n0 0 0\n0 0 0\n3 0 1 2\n"
        ),
        &["face property 'vertex_indices' is a list of float, expected a list of integers"],
    );
    check(
        "ply\nformat ascii 1.0\nelement face 0\nproperty list uchar int vertex_indices\n\
         end_header\n",
        &["no vertex element"],
    );
    check(
        "ply\nformat ascii 1.0\nelement vertex x\nend_header\n",
        &["header line 3", "row count of element 'vertex'", "'x'"],
    );
    check(
        &format!("ply\nformat ascii 1.0\nelement vertex 1\n{xyz}property float x\nend_header\n"),
        &["header line 7", "a second property 'x'"],
    );
    check(
        &format!("ply\nformat ascii 1.0\nelement vertex 1\n{xyz}vertex 3\nend_header\n"),
        &["header line 7", "unexpected header line 'vertex 3'"],
    );
}

#[test]
fn bad_data_is_an_error_naming_the_file_and_the_place() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.ply");
    let check = |bytes: &[u8], says: &[&str]| {
        fs::write(&path, bytes).unwrap();
        let e = err_text(read_ply(&path));
        assert!(e.contains("bad.ply"), "{e}");
        for s in says {
            assert!(e.contains(s), "expected '{s}' in: {e}");
        }
    };
    let header = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
                  property float z\nelement face 1\nproperty list uchar int vertex_indices\n\
                  end_header\n";
    check(
        format!("{header}0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n").as_bytes(),
        &["face 0 (0-based) refers to vertex 3, but the file has 3 vertices"],
    );
    check(
        format!("{header}0 0 0\n1 0 0\n0 1 0\n3 0 -1 2\n").as_bytes(),
        &["refers to vertex -1"],
    );
    check(
        format!("{header}0 0 0\n1 0 0\n0 1 0\n2 0 1\n").as_bytes(),
        &["face 0 (0-based) has 2 vertices; a face needs at least 3"],
    );
    check(
        format!("{header}0 0 0\n1 0.5.1 0\n0 1 0\n3 0 1 2\n").as_bytes(),
        &["line 11", "y coordinate of vertex 1", "'0.5.1'"],
    );
    check(
        format!("{header}0 0 0\n1 0 0\n0 1 0\nthree 0 1 2\n").as_bytes(),
        &["line 13", "length of list 'vertex_indices'", "'three'"],
    );
    check(
        format!("{header}0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n4\n").as_bytes(),
        &["line 14", "unexpected '4' after the last element"],
    );
    let mut binary = plain(Enc::Le, 0, 4, "float").bytes();
    binary.extend_from_slice(b"\x01\x02 trailing");
    check(
        &binary,
        &["11 bytes after the last element that the header does not declare"],
    );
    // White space after the last element is not data.
    let mut binary = plain(Enc::Be, 0, 4, "float").bytes();
    binary.extend_from_slice(b"\n");
    fs::write(&path, &binary).unwrap();
    assert!(read_ply(&path).is_ok());
}

#[test]
fn non_finite_coordinates_name_the_file_frame_vertex_and_axis() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("nan.ply");
    let poisoned = |i: usize, bad: f64| {
        let mut p = position(0, i);
        if i == 2 {
            p[1] = bad;
        }
        p
    };
    for enc in ENCODINGS {
        // Vertex 2, y: a NaN or an infinity, in every vertex layout (each has its own check).
        for layout in [Layout::Packed, Layout::Strided, Layout::WithList] {
            for bad in [f64::NAN, f64::NEG_INFINITY] {
                rich_with(enc, layout, "float", |i| poisoned(i, bad)).write(&path);
                let e = err_text(read_ply(&path));
                assert!(
                    e.contains("nan.ply")
                        && e.contains("vertex 2 (0-based): the y coordinate")
                        && e.contains("not finite"),
                    "{enc:?} {layout:?}: {e}"
                );
            }
        }
        // A double beyond the float32 range.
        for layout in [Layout::Packed, Layout::Strided, Layout::WithList] {
            rich_with(enc, layout, "double", |i| poisoned(i, 1e300)).write(&path);
            let e = err_text(read_ply(&path));
            let said = if enc == Enc::Ascii {
                "' is not finite in float32"
            } else {
                "1e300 is outside the float32 range"
            };
            assert!(e.contains(said), "{enc:?} {layout:?}: {e}");
        }
        // In a sequence, the message names the frame.
        let dir = tempfile::tempdir().unwrap();
        let frame = sequence(dir.path(), enc);
        plain_with(enc, 4, "float", &PLAIN_FACES, |i| {
            let mut p = position(1, i);
            if i == 3 {
                p[2] = f64::NAN;
            }
            p
        })
        .write(&frame(1));
        let e = err_text(read_dataset(dir.path()));
        assert!(
            e.contains("smile.000002.ply")
                && e.contains("frame 1, vertex 3 (0-based): the z coordinate"),
            "{enc:?}: {e}"
        );
    }
}

#[test]
fn a_frame_with_another_vertex_count_is_an_error_naming_it() {
    for enc in ENCODINGS {
        let dir = tempfile::tempdir().unwrap();
        let frame = sequence(dir.path(), enc);
        plain(enc, 2, 5, "float").write(&frame(2));
        let e = err_text(read_dataset(dir.path()));
        assert!(
            e.contains("smile.000003.ply")
                && e.contains("has 5 vertices")
                && e.contains("expected 4"),
            "{enc:?}: {e}"
        );
        // And against a topology.ply.
        plain(enc, 2, 4, "float").write(&frame(2));
        plain(Enc::Ascii, 0, 6, "float").write(&dir.path().join("topology.ply"));
        let e = err_text(read_dataset(dir.path()));
        // Every frame differs from it; whichever is read first is named.
        assert!(
            e.contains("smile.00000")
                && e.contains("has 4 vertices")
                && e.contains("expected 6")
                && e.contains("topology.ply"),
            "{enc:?}: {e}"
        );
    }
}

#[test]
fn later_frames_face_blocks_are_length_checked_whether_uniform_or_mixed() {
    const QUADS: [&[f64]; 2] = [&[0.0, 1.0, 2.0, 3.0], &[3.0, 2.0, 1.0, 0.0]];
    for enc in [Enc::Le, Enc::Be] {
        let dir = tempfile::tempdir().unwrap();
        let seq = dir.path().join("A/smile");
        let frame = |t: usize| seq.join(format!("smile.{:06}.ply", t + 1));
        let quads = |t: usize| plain_with(enc, 4, "float", &QUADS, |i| position(t, i));
        for t in 0..3 {
            quads(t).write(&frame(t));
        }
        let data = read_dataset(dir.path()).unwrap();
        assert_eq!(
            data.topology.faces,
            vec![vec![0, 1, 2, 3], vec![3, 2, 1, 0]]
        );
        assert_eq!(data.sequences[0].frames.frame(2), expected(2, 4));

        // One byte short: neither the uniform check nor the walk accepts it.
        let whole = quads(1).bytes();
        fs::write(frame(1), &whole[..whole.len() - 1]).unwrap();
        let e = err_text(read_dataset(dir.path()));
        assert!(
            e.contains("smile.000002.ply") && e.contains("row 1 (0-based) of element 'face'"),
            "{enc:?}: {e}"
        );
        // A face more than the header declares.
        let mut longer = whole.clone();
        longer.extend_from_slice(&whole[whole.len() - 17..]);
        fs::write(frame(1), &longer).unwrap();
        let e = err_text(read_dataset(dir.path()));
        assert!(
            e.contains("smile.000002.ply") && e.contains("17 bytes after the last element"),
            "{enc:?}: {e}"
        );
        // Mixed arity in every frame: walked row by row, and fine. (Until issue 12 only frame
        // 1 had it, against the quads of the others; faces must now agree between frames.)
        for t in 0..3 {
            plain_with(
                enc,
                4,
                "float",
                &[&[0.0, 1.0, 2.0], &[0.0, 1.0, 2.0, 3.0]],
                |i| position(t, i),
            )
            .write(&frame(t));
        }
        assert_eq!(
            read_dataset(dir.path()).unwrap().sequences[0]
                .frames
                .frame(1),
            expected(1, 4)
        );
        // Scalars beside the list, and a list length that is not a uchar.
        for (before, count) in [(true, "uchar"), (false, "int"), (true, "ushort")] {
            let mut ply = PlyBytes::new(enc)
                .line("element vertex 4")
                .line("property float x")
                .line("property float y")
                .line("property float z")
                .line("element face 2");
            if before {
                ply = ply.line("property uchar flags");
            }
            ply = ply
                .line(&format!("property list {count} int vertex_indices"))
                .line("property float quality");
            for i in 0..4 {
                for v in position(1, i) {
                    ply.put("float", v);
                }
            }
            for face in QUADS {
                if before {
                    ply.put("uchar", 1.0);
                }
                ply.list(count, "int", face);
                ply.put("float", 0.5);
            }
            ply.write(&frame(1));
            for t in [0, 2] {
                quads(t).write(&frame(t));
            }
            let read = read_dataset(dir.path()).unwrap();
            assert_eq!(read.sequences[0].frames.frame(1), expected(1, 4), "{count}");
            let whole = ply.bytes();
            fs::write(frame(1), &whole[..whole.len() - 2]).unwrap();
            let e = err_text(read_dataset(dir.path()));
            assert!(
                e.contains("smile.000002.ply") && e.contains("truncated"),
                "{enc:?} {count}: {e}"
            );
        }
    }
}

#[test]
fn a_manifest_may_name_a_ply_topology_and_only_a_mesh() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    for t in 0..3 {
        let mut ply = PlyBytes::new(Enc::Le)
            .line("element vertex 4")
            .line("property float x")
            .line("property float y")
            .line("property float z");
        for i in 0..4 {
            for v in position(t, i) {
                ply.put("float", v);
            }
        }
        ply.write(&root.join(format!("raw/take/frame{t}.ply")));
    }
    plain(Enc::Ascii, 0, 4, "float").write(&root.join("faces.ply"));
    let manifest = |topology: &str| {
        write(
            &root.join("dataset.toml"),
            &format!(
                "topology = \"{topology}\"\n[[sequence]]\nperson = \"A\"\nexpression = \"smile\"\n\
                 path = \"raw/take\"\n"
            ),
        );
    };
    manifest("faces.ply");
    let data = read_dataset(root).unwrap();
    assert_eq!(data.topology.faces, vec![vec![3, 0, 2], vec![1, 3, 2, 0]]);
    assert_eq!(data.sequences[0].frames.frame(1), expected(1, 4));

    npy(&root.join("faces.npy"), &Array3::<f32>::zeros((3, 4, 3)));
    manifest("faces.npy");
    let e = err_text(read_dataset(root));
    assert!(
        e.contains("faces.npy") && e.contains("a topology file is a mesh: .obj or .ply file"),
        "{e}"
    );
}

#[test]
fn a_frame_of_another_mesh_with_the_same_vertex_count_is_an_error_naming_it() {
    const OTHER: [&[f64]; 2] = [&[0.0, 2.0, 3.0], &[1.0, 3.0, 2.0, 0.0]];
    for enc in ENCODINGS {
        let dir = tempfile::tempdir().unwrap();
        let frame = sequence(dir.path(), enc);
        // Same vertex count, one face different.
        plain_with(enc, 4, "float", &OTHER, |i| position(1, i)).write(&frame(1));
        let e = err_text(read_dataset(dir.path()));
        assert!(
            e.contains("smile.000002.ply")
                && e.contains("frame 1 (0-based) is another mesh")
                && e.contains("smile.000001.ply"),
            "{enc:?}: {e}"
        );
        // The same faces in another order are another face list too.
        let swapped: [&[f64]; 2] = [PLAIN_FACES[1], PLAIN_FACES[0]];
        plain_with(enc, 4, "float", &swapped, |i| position(2, i)).write(&frame(2));
        plain(enc, 1, 4, "float").write(&frame(1));
        let e = err_text(read_dataset(dir.path()));
        assert!(
            e.contains("smile.000003.ply") && e.contains("frame 2 (0-based) is another mesh"),
            "{enc:?}: {e}"
        );
        // A face index beyond the vertices in a later frame is an error too, naming the file
        // (binary face blocks are hashed without checking their indices: another mesh).
        plain_with(enc, 4, "float", &[&[9.0, 0.0, 1.0], PLAIN_FACES[1]], |i| {
            position(2, i)
        })
        .write(&frame(2));
        let e = err_text(read_dataset(dir.path()));
        assert!(
            e.contains("smile.000003.ply")
                && (e.contains("refers to vertex 9") || e.contains("is another mesh")),
            "{enc:?}: {e}"
        );
        // A frame without a face element takes the topology's.
        let mut bare = PlyBytes::new(enc)
            .line("element vertex 4")
            .line("property float x")
            .line("property float y")
            .line("property float z");
        for i in 0..4 {
            for v in position(2, i) {
                bare.put("float", v);
            }
            bare.end_row();
        }
        bare.write(&frame(2));
        let data = read_dataset(dir.path()).unwrap();
        assert_eq!(data.sequences[0].frames.frame(2), expected(2, 4), "{enc:?}");
        // And against a topology.ply with other faces.
        plain_with(Enc::Ascii, 4, "float", &OTHER, |i| position(0, i))
            .write(&dir.path().join("topology.ply"));
        let e = err_text(read_dataset(dir.path()));
        assert!(
            e.contains("is another mesh") && e.contains("topology.ply"),
            "{enc:?}: {e}"
        );
    }
}

#[test]
fn headers_claiming_huge_counts_fail_before_allocating() {
    for enc in ENCODINGS {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("huge.ply");
        for count in ["1000000000000", "18446744073709551615"] {
            let mut ply = PlyBytes::new(enc)
                .line(&format!("element vertex {count}"))
                .line("property float x")
                .line("property float y")
                .line("property float z");
            for v in position(0, 0) {
                ply.put("float", v);
            }
            ply.write(&path);
            let e = err_text(read_ply(&path));
            assert!(
                e.contains("huge.ply")
                    && e.contains(&format!("the header declares {count} vertex"))
                    && e.contains("truncated"),
                "{enc:?} {count}: {e}"
            );
        }
        // A face block claiming a trillion faces.
        let mut ply = plain(enc, 0, 4, "float");
        ply.header = ply
            .header
            .replace("element face 2", "element face 1000000000000");
        ply.write(&path);
        let e = err_text(read_ply(&path));
        assert!(
            e.contains("huge.ply") && e.contains("1000000000000 face") && e.contains("truncated"),
            "{enc:?}: {e}"
        );
    }
}
