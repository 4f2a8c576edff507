//! Files written atomically: the one home of the temporary-file-and-rename pattern that every
//! writer (model files, exports, figures, screenshots) goes through.
//!
//! A file is written to a hidden temporary sibling (`.{name}.facegen-tmp-{pid}-{n}`, which a
//! dataset reader skips), flushed, synced, and renamed over the target; the folder is then synced
//! so that the new name survives a crash. On any failure the temporary file is removed and the
//! target is left as it was.
//!
//! Public because the `facegen` binary and the viewer write their own outputs (figures,
//! screenshots) through [`write_atomically`] too, with the same guarantee.

use std::ffi::OsString;
use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::error::{Error, Result};

/// Writes `path` atomically: `write` fills a buffered temporary file in the same folder, which is
/// flushed, synced and renamed over `path`. If anything fails the temporary file is removed and
/// `path` is left as it was.
pub fn write_atomically(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> io::Result<()>,
) -> Result<()> {
    let (temp, file) = create_temp_file(path).map_err(|e| Error::io(path, e))?;
    let written = write_to(file, write)
        .and_then(|()| fs::rename(&temp, path))
        .and_then(|()| sync_parent(path));
    if let Err(e) = written {
        let _ = fs::remove_file(&temp);
        return Err(Error::io(path, e));
    }
    Ok(())
}

/// Buffers `write` into `file`, then flushes and syncs it.
pub(crate) fn write_to(
    file: File,
    write: impl FnOnce(&mut dyn Write) -> io::Result<()>,
) -> io::Result<()> {
    let mut buffered = BufWriter::with_capacity(256 * 1024, file);
    write(&mut buffered)?;
    let file = buffered
        .into_inner()
        .map_err(io::IntoInnerError::into_error)?;
    file.sync_all()
}

/// Distinguishes the temporary names of concurrent writers in one process.
static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// `.{name}.{tag}-{pid}-{n}` beside `path`: hidden, so a dataset reader skips it.
pub(crate) fn sibling(path: &Path, tag: &str) -> io::Result<PathBuf> {
    let name = path
        .file_name()
        .ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "the path has no file name"))?;
    let n = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
    let mut temp = OsString::from(".");
    temp.push(name);
    temp.push(format!(".{tag}-{}-{n}", std::process::id()));
    Ok(path.with_file_name(temp))
}

fn create_temp_file(path: &Path) -> io::Result<(PathBuf, File)> {
    loop {
        let temp = sibling(path, "facegen-tmp")?;
        match OpenOptions::new().write(true).create_new(true).open(&temp) {
            Ok(file) => return Ok((temp, file)),
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => {}
            Err(e) => return Err(e),
        }
    }
}

pub(crate) fn create_temp_dir(dir: &Path) -> io::Result<PathBuf> {
    loop {
        let temp = sibling(dir, "facegen-tmp")?;
        match fs::create_dir(&temp) {
            Ok(()) => return Ok(temp),
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => {}
            Err(e) => return Err(e),
        }
    }
}

/// Syncs the folder that holds `path`, so that a rename into it is durable.
pub(crate) fn sync_parent(path: &Path) -> io::Result<()> {
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    File::open(parent)?.sync_all()
}
