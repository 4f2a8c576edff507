//! Test support shared by the workspace's test crates, so that each of these decisions has one
//! home:
//!
//! - [`skip`] (and [`needs`]): a test that cannot run here (no GPU adapter, no Python packages,
//!   no node or glTF validator, no font, no `../shared`) says so loudly and returns. With
//!   `FACEGEN_REQUIRE_ALL=1`, which `.ci/run` sets, the same message is a failure instead: a CI
//!   run whose set-up broke (a Vulkan loader that finds no adapter, a missing package) fails
//!   rather than passing green having tested nothing.
//! - [`python`]: the interpreter `scripts/setup.sh` prepared (`target/py`, a virtual environment
//!   over Debian's numpy, where the system Python lacks the packages), checked for the modules a
//!   test needs.
//! - [`ict_npy`]: the ICT-FaceKit smiles (`../shared/tools/ict_smiles.json`, 4 persons x 3
//!   smiles, 11,248 vertices) baked as npy once into `target/bench-data/ict_npy`, where
//!   `scripts/bench.sh` looks too; later runs reuse it.

use std::fmt::Display;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Mutex;
use std::time::Instant;

/// The switch under which every skip is a failure (`.ci/run` sets it to 1).
pub const REQUIRE_ALL: &str = "FACEGEN_REQUIRE_ALL";

/// Whether [`REQUIRE_ALL`] is set (to anything but empty or `0`).
#[must_use]
pub fn require_all() -> bool {
    std::env::var_os(REQUIRE_ALL).is_some_and(|v| !v.is_empty() && v != "0")
}

/// Says loudly that the running test is skipped and why; the caller then returns. Panics with the
/// same message instead when [`REQUIRE_ALL`] is set.
pub fn skip(reason: impl Display) {
    // libtest names each test's thread after the test.
    let test = std::thread::current().name().unwrap_or("a test").to_owned();
    let message = format!("SKIPPED {test}: {reason}");
    assert!(
        !require_all(),
        "{message} ({REQUIRE_ALL} is set, so a skip is a failure)"
    );
    // Straight to stderr: the harness captures only the print macros, and a skip must be seen.
    writeln!(std::io::stderr(), "\n!!!!!!!! {message} !!!!!!!!\n").ok();
}

/// `Some(value)`, or `None` after [`skip`] with the error as the reason:
/// `let Some(x) = needs(thing()) else { return };`.
pub fn needs<T, E: Display>(what: Result<T, E>) -> Option<T> {
    match what {
        Ok(value) => Some(value),
        Err(why) => {
            skip(why);
            None
        }
    }
}

/// Every file under `dir`, recursively (folders left out), in `read_dir` order; panics on an
/// unreadable folder (test fixtures only).
#[must_use]
pub fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
        let path = entry
            .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
            .path();
        if path.is_dir() {
            out.extend(files_under(&path));
        } else {
            out.push(path);
        }
    }
    out
}

/// The repository's root folder (the workspace this crate was built in).
#[must_use]
pub fn repo_root() -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    std::fs::canonicalize(&root).unwrap_or(root)
}

/// The project's `shared/` folder: `FACEGEN_SHARED`, else `../shared` beside the repository (as
/// CI lays it out), if it holds the ICT tools.
pub fn shared() -> Result<PathBuf, String> {
    let dir = std::env::var_os("FACEGEN_SHARED")
        .map_or_else(|| repo_root().join("../shared"), PathBuf::from);
    let dir = std::fs::canonicalize(&dir).unwrap_or(dir);
    if dir.join("tools/ict_bake.py").is_file() {
        Ok(dir)
    } else {
        Err(format!(
            "no {} (the project's shared folder, beside the repository; or set FACEGEN_SHARED)",
            dir.join("tools/ict_bake.py").display()
        ))
    }
}

/// A Python interpreter that imports every one of `modules`: `FACEGEN_PYTHON` if set, else the
/// virtual environment `scripts/setup.sh` makes (`target/py`), else `python3` on the `PATH`.
pub fn python(modules: &[&str]) -> Result<PathBuf, String> {
    let candidates = match std::env::var_os("FACEGEN_PYTHON") {
        Some(p) => vec![PathBuf::from(p)],
        None => vec![
            repo_root().join("target/py/bin/python3"),
            PathBuf::from("python3"),
        ],
    };
    let import = format!("import {}", modules.join(", "));
    let mut tried = Vec::new();
    for python in candidates {
        match Command::new(&python).args(["-c", &import]).output() {
            Ok(out) if out.status.success() => return Ok(python),
            Ok(_) => tried.push(format!("{} lacks them", python.display())),
            Err(e) => tried.push(format!("{}: {e}", python.display())),
        }
    }
    Err(format!(
        "no Python with {} ({}; scripts/setup.sh installs them)",
        modules.join(", "),
        tried.join("; ")
    ))
}

/// One bake at a time within a test binary.
static BAKE: Mutex<()> = Mutex::new(());

/// The ICT-FaceKit smiles as an npy dataset folder: `FACEGEN_ICT_NPY` if set, else
/// `target/bench-data/ict_npy`, baked there from `../shared` on first use (about 15 s and 150 MB;
/// needs numpy). `Err` says why it cannot be had here (no `../shared`, no numpy); a bake that
/// starts and fails panics, since that is a bug, not a missing tool.
pub fn ict_npy() -> Result<PathBuf, String> {
    if let Some(dir) = std::env::var_os("FACEGEN_ICT_NPY").map(PathBuf::from) {
        return if dir.join("topology.obj").is_file() {
            Ok(dir)
        } else {
            Err(format!(
                "FACEGEN_ICT_NPY={} holds no topology.obj",
                dir.display()
            ))
        };
    }
    let dir = repo_root().join("target/bench-data/ict_npy");
    let _one = BAKE
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    // ict_bake.py writes ground_truth.json last: its presence means a whole bake.
    if dir.join("ground_truth.json").is_file() {
        return Ok(dir);
    }
    let shared = shared()?;
    let python = python(&["numpy"])?;
    let parent = dir.parent().expect("target/bench-data");
    std::fs::create_dir_all(parent)
        .unwrap_or_else(|e| panic!("cannot create {}: {e}", parent.display()));
    // Baked beside and renamed into place, so an interrupted bake never looks whole.
    let partial = parent.join(format!(".ict_npy-{}", std::process::id()));
    if partial.exists() {
        std::fs::remove_dir_all(&partial).ok();
    }
    let started = Instant::now();
    let out = Command::new(&python)
        .arg(shared.join("tools/ict_bake.py"))
        .arg(shared.join("tools/ict_smiles.json"))
        .arg(&partial)
        .args(["--format", "npy"])
        .output()
        .unwrap_or_else(|e| panic!("cannot run {}: {e}", python.display()));
    assert!(
        out.status.success(),
        "ict_bake.py failed ({}): {}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    if dir.exists() && !dir.join("ground_truth.json").is_file() {
        // A bake interrupted before ground_truth.json (scripts/bench.sh bakes in place).
        std::fs::remove_dir_all(&dir)
            .unwrap_or_else(|e| panic!("cannot remove the partial {}: {e}", dir.display()));
    }
    if let Err(e) = std::fs::rename(&partial, &dir) {
        // Another process may have won the race; its bake is as good as this one.
        std::fs::remove_dir_all(&partial).ok();
        assert!(
            dir.join("ground_truth.json").is_file(),
            "cannot move the bake into {}: {e}",
            dir.display()
        );
    }
    writeln!(
        std::io::stderr(),
        "baked the ICT smiles into {} in {:.1} s",
        dir.display(),
        started.elapsed().as_secs_f64()
    )
    .ok();
    Ok(dir)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ci_sets_the_switch() {
        let run = std::fs::read_to_string(repo_root().join(".ci/run")).unwrap();
        assert!(
            run.lines()
                .any(|l| !l.trim_start().starts_with('#') && l.contains("FACEGEN_REQUIRE_ALL=1")),
            ".ci/run must set FACEGEN_REQUIRE_ALL=1:\n{run}"
        );
    }

    #[test]
    fn needs_passes_values_through() {
        assert_eq!(needs::<_, String>(Ok(3)), Some(3));
    }
}
