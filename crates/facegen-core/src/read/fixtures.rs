//! Small datasets written by the reader's unit tests.

use std::fmt::Write as _;
use std::fs::{self, File};
use std::path::Path;

use ndarray_npy::WriteNpyExt;

use crate::error::Result;

/// A quad over 4 vertices; vertex `i` of frame `t` is at `(i, t, 10 * t + i)`.
pub(super) fn frame_obj(t: usize, vertices: usize) -> String {
    let mut s = String::new();
    for i in 0..vertices {
        let _ = writeln!(s, "v {i} {t} {}", 10 * t + i);
    }
    s.push_str("f 1 2 3 4\n");
    s
}

pub(super) fn write(path: &Path, text: &str) {
    fs::create_dir_all(path.parent().unwrap()).unwrap();
    fs::write(path, text).unwrap();
}

/// `<dir>/frame_<t>.obj` for `t` in `0..frames`.
pub(super) fn obj_folder(dir: &Path, frames: usize, vertices: usize) {
    for t in 0..frames {
        write(&dir.join(format!("frame_{t}.obj")), &frame_obj(t, vertices));
    }
}

/// Writes an array of any dimension (`(frames, vertices, 3)`, `(frames, 3 x vertices)`, ...).
pub(super) fn npy(path: &Path, array: &impl WriteNpyExt) {
    fs::create_dir_all(path.parent().unwrap()).unwrap();
    array.write_npy(File::create(path).unwrap()).unwrap();
}

pub(super) fn err_text<T: std::fmt::Debug>(r: Result<T>) -> String {
    r.expect_err("expected an error").to_string()
}
