//! Helpers shared by the CLI end-to-end tests: run the real binary, check its failures, and a
//! demo dataset with a model trained on it, made once for the test binary.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

/// Runs `facegen ARGS`.
pub fn facegen(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_facegen"))
        .args(args)
        .env("XDG_RUNTIME_DIR", std::env::temp_dir())
        .output()
        .expect("the facegen binary runs")
}

/// Runs `facegen ARGS`, which must succeed; returns its stdout.
pub fn ok(args: &[&str]) -> String {
    let out = facegen(args);
    assert!(
        out.status.success(),
        "facegen {args:?} failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// `facegen ARGS` fails, without a panic, with one `Error: ...` message that contains every
/// one of `needles`.
pub fn fails(args: &[&str], needles: &[&str]) {
    let out = facegen(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "facegen {args:?} should fail");
    assert!(
        stderr.starts_with("Error: "),
        "no 'Error:' line for {args:?}: {stderr}"
    );
    assert!(
        !stderr.contains("panicked"),
        "facegen {args:?} panicked: {stderr}"
    );
    for n in needles {
        assert!(
            stderr.contains(n),
            "error for {args:?} does not mention '{n}': {stderr}"
        );
    }
}

/// A path as a command-line argument.
pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

pub fn json(text: &str) -> serde_json::Value {
    serde_json::from_str(text).unwrap_or_else(|e| panic!("not JSON ({e}): {text}"))
}

/// The demo data (`facegen demo-data`) and a model trained on it (`facegen train`).
pub struct Demo {
    pub dir: tempfile::TempDir,
    pub data: PathBuf,
    pub model: PathBuf,
}

/// Made once per test binary.
pub fn demo() -> &'static Demo {
    static DEMO: OnceLock<Demo> = OnceLock::new();
    DEMO.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let data = dir.path().join("data");
        let model = dir.path().join("demo.facegen");
        ok(&["demo-data", s(&data)]);
        ok(&["train", s(&data), "-o", s(&model)]);
        Demo { dir, data, model }
    })
}
