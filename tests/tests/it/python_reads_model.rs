//! The model file is readable from Python with the `safetensors` package alone: a script
//! rebuilds a training cell's coefficients from the stored Tucker factors and they match, all
//! K x 3V of them.

use std::process::Command;

const SCRIPT: &str = r#"
import json, sys
import numpy as np
from safetensors import safe_open
from safetensors.numpy import load_file
path = sys.argv[1]
with safe_open(path, "np") as f:
    meta = f.metadata()
assert meta["format"] == "facegen-model", meta
info = json.loads(meta["model"])
t = load_file(path)
S, E, A, F = t["motion.style"], t["motion.expression"], t["motion.core"], t["motion.basis"]
p, e = 1, 2
w = np.einsum("i,j,ijk->k", S[p], E[e], A)
cell = w @ F.astype(np.float64)
# Every value, as little-endian float64 (JSON of all K x 3V values would be megabytes of text).
cell.astype("<f8").tofile(sys.argv[2])
print(json.dumps({"persons": info["persons"], "vertices": info["vertices"], "values": int(cell.size)}))
"#;

#[test]
fn python_rebuilds_a_training_cell_from_the_file() {
    let Some(python) = facegen_testing::needs(facegen_testing::python(&["numpy", "safetensors"]))
    else {
        return;
    };
    let model = facegen_demo::trained();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("demo.facegen");
    let cell_path = dir.path().join("cell.f64");
    model.save(&path).unwrap();
    let out = Command::new(&python)
        .args(["-c", SCRIPT])
        .arg(&path)
        .arg(&cell_path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "python failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["persons"], serde_json::json!(["alice", "bruno", "chen"]));
    assert_eq!(
        v["vertices"].as_u64().unwrap() as usize,
        model.vertex_count()
    );
    let rust = model.motion_decomposition().cell(1, 2);
    assert_eq!(
        rust.len(),
        model.kernel_len() * 3 * model.vertex_count(),
        "a cell holds K x 3V coefficients"
    );
    let bytes = std::fs::read(&cell_path).unwrap();
    let python_cell: Vec<f64> = bytes
        .chunks_exact(8)
        .map(|b| f64::from_le_bytes(b.try_into().unwrap()))
        .collect();
    assert_eq!(v["values"].as_u64().unwrap() as usize, rust.len());
    assert_eq!(python_cell.len(), rust.len(), "python wrote another count");
    for (i, &x) in python_cell.iter().enumerate() {
        assert!(
            (x - f64::from(rust[i])).abs() < 1e-5 * (1.0 + x.abs()),
            "value {i}: python {x} vs rust {}",
            rust[i]
        );
    }
}
