//! The viewer's export button: the current mix as the same files `facegen export` writes
//! (through facegen-core's writers, atomically).

use std::path::Path;

use facegen_core::{Model, Synthesis};

use crate::Result;

/// Output format, as `facegen export --format`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExportFormat {
    /// A folder of `frame_0000.obj, ...`.
    Obj,
    /// One float32 array (frames, vertices, 3).
    Npy,
}

impl ExportFormat {
    /// Npy for a `.npy` path, obj frames otherwise (as `facegen export`).
    #[must_use]
    pub fn for_path(path: &Path) -> Self {
        match path.extension().and_then(|e| e.to_str()) {
            Some(e) if e.eq_ignore_ascii_case("npy") => Self::Npy,
            _ => Self::Obj,
        }
    }
}

/// Synthesizes `request` and writes it to `path`; returns a one-line summary.
pub fn export(model: &Model, request: &Synthesis, path: &Path) -> Result<String> {
    let frames = model.synthesize(request)?;
    let format = ExportFormat::for_path(path);
    match format {
        ExportFormat::Obj => {
            facegen_core::export::write_obj_frames(path, model.topology(), &frames)?
        }
        ExportFormat::Npy => facegen_core::export::write_npy(path, &frames)?,
    }
    let what = if format == ExportFormat::Obj {
        "obj frames"
    } else {
        "npy"
    };
    Ok(format!(
        "wrote {} frames of {} vertices ({what}) to {}",
        frames.count,
        frames.vertex_count,
        path.display()
    ))
}
