//! The fuzz harness: one function per reader of facegen-core, each feeding arbitrary bytes to the
//! public reading function and discarding the result. An error is a correct answer to bad input;
//! only a panic or an abort (out-of-memory included) is a finding.
//!
//! The fuzz targets (`fuzz_targets/*.rs`, nightly, libFuzzer) call these functions, and so does
//! the stable test `crates/facegen-core/tests/it/fuzz_corpus.rs`, which includes this file by
//! path and replays the committed corpus (`fuzz/corpus/<target>/`) and crash inputs
//! (`fuzz/crashes/<target>/`) through them on every `cargo test`.
//!
//! The readers take paths, so each input is written to a scratch folder (one per process, under
//! `/dev/shm` where it exists) beside the small valid files a reader needs around it: the other
//! frames of a sequence, a `topology.obj`, a dataset for a manifest to describe.

use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use facegen_core::Model;
use facegen_core::read::{read_dataset, read_obj, read_ply, read_sequence};

/// Vertices of the fixed meshes beside a fuzzed file.
const VERTICES: usize = 6;

/// An obj frame of [`VERTICES`] vertices; `t` moves it.
fn obj_frame(t: usize) -> String {
    let mut s = String::new();
    for i in 0..VERTICES {
        let _ = writeln!(s, "v {i} {} {}", i % 2, t + i);
    }
    s.push_str("f 1 2 3\nf 1 3 4\nf 2 5 6 3\n");
    s
}

/// The same mesh as a binary little-endian PLY frame.
fn ply_frame(t: usize) -> Vec<u8> {
    let mut b = format!(
        "ply\nformat binary_little_endian 1.0\nelement vertex {VERTICES}\nproperty float x\n\
         property float y\nproperty float z\nelement face 3\n\
         property list uchar int vertex_indices\nend_header\n"
    )
    .into_bytes();
    for i in 0..VERTICES {
        for c in [i as f32, (i % 2) as f32, (t + i) as f32] {
            b.extend_from_slice(&c.to_le_bytes());
        }
    }
    for face in [&[0_i32, 1, 2][..], &[0, 2, 3], &[1, 4, 5, 2]] {
        b.push(face.len() as u8);
        for i in face {
            b.extend_from_slice(&i.to_le_bytes());
        }
    }
    b
}

/// This process's scratch folder, with the fixed files every target reads beside its input:
///
/// ```text
/// obj/f_0.obj, obj/f_2.obj     frames 0 and 2 of an obj sequence (frame 1: the input)
/// ply/f_0.ply, ply/f_2.ply     the same as PLY
/// npy/topology.obj             the faces of an npy sequence (npy/seq.npy: the input)
/// data/<p>/<e>/f_<t>.obj       a dataset of 2 persons x 2 expressions x 3 frames
///                              (data/dataset.toml: the input)
/// ```
fn scratch() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let shm = Path::new("/dev/shm");
        let base = if shm.is_dir() {
            shm.to_path_buf()
        } else {
            std::env::temp_dir()
        };
        let dir = base.join(format!("facegen-fuzz-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        for sub in ["obj", "ply", "npy", "gltf", "data"] {
            fs::create_dir_all(dir.join(sub)).expect("creating the fuzz scratch folder");
        }
        for t in [0, 2] {
            write(&dir.join(format!("obj/f_{t}.obj")), obj_frame(t).as_bytes());
            write(&dir.join(format!("ply/f_{t}.ply")), &ply_frame(t));
        }
        write(&dir.join("npy/topology.obj"), obj_frame(0).as_bytes());
        for p in 0..2 {
            for e in 0..2 {
                let folder = dir.join(format!("data/p{p}/e{e}"));
                fs::create_dir_all(&folder).expect("creating the fuzz scratch folder");
                for t in 0..3 {
                    let frame = obj_frame(t + p + 2 * e);
                    write(&folder.join(format!("f_{t}.obj")), frame.as_bytes());
                }
            }
        }
        dir
    })
}

/// Removes this process's scratch folder (the replay test calls it when done).
pub fn remove_scratch() {
    let _ = fs::remove_dir_all(scratch());
}

fn write(path: &Path, bytes: &[u8]) {
    fs::write(path, bytes).expect("writing a fuzz input to the scratch folder");
}

/// An obj file: read alone ([`read_obj`], the topology path) and as the middle frame of a
/// sequence ([`read_sequence`], the in-place frame path with its face hash).
pub fn obj(data: &[u8]) {
    let dir = scratch();
    let alone = dir.join("alone.obj");
    write(&alone, data);
    let _ = read_obj(&alone);
    write(&dir.join("obj/f_1.obj"), data);
    let _ = read_sequence(&dir.join("obj"));
}

/// A PLY file: read alone ([`read_ply`]) and as the middle frame of a sequence.
pub fn ply(data: &[u8]) {
    let dir = scratch();
    let alone = dir.join("alone.ply");
    write(&alone, data);
    let _ = read_ply(&alone);
    write(&dir.join("ply/f_1.ply"), data);
    let _ = read_sequence(&dir.join("ply"));
}

/// An npy array read as a sequence, its faces from a fixed `topology.obj` beside it.
pub fn npy(data: &[u8]) {
    let path = scratch().join("npy/seq.npy");
    write(&path, data);
    let _ = read_sequence(&path);
}

/// A glTF sequence: `.glb` when the input starts with the binary magic, `.gltf` otherwise (the
/// reader tells them apart by the magic either way; the extension only routes it).
pub fn gltf(data: &[u8]) {
    let name = if data.starts_with(b"glTF") {
        "gltf/seq.glb"
    } else {
        "gltf/seq.gltf"
    };
    let path = scratch().join(name);
    write(&path, data);
    let _ = read_sequence(&path);
}

/// A `dataset.toml` at the root of a small valid dataset, read with [`read_dataset`].
pub fn manifest(data: &[u8]) {
    let root = scratch().join("data");
    write(&root.join("dataset.toml"), data);
    let _ = read_dataset(&root);
}

/// A model file's bytes ([`Model::from_bytes`]).
pub fn model(data: &[u8]) {
    let _ = Model::from_bytes(data);
}

/// A harness function: one input through one reader.
pub type Harness = fn(&[u8]);

/// Each target's name and function, for replaying a corpus.
pub const TARGETS: &[(&str, Harness)] = &[
    ("obj", obj),
    ("ply", ply),
    ("npy", npy),
    ("gltf", gltf),
    ("manifest", manifest),
    ("model", model),
];
