//! glTF files from other tools, read as training takes: the small fixtures in `tests/data/gltf/`
//! were written by Blender 3.4.1's glTF exporter (`tools/fixtures/blender_conventions.py`),
//! three.js r187's `GLTFExporter` under Node and glTF Transform 4.5.1
//! (`tools/fixtures/three_conventions.mjs`) and gltfpack 1.3.0
//! (`tools/fixtures/gltfpack_conventions.sh`), and evaluated by the glTF rules by three.js r187's
//! `GLTFLoader` + `AnimationMixer` (`tools/fixtures/evaluate.mjs`, every animation played
//! together) into `<name>.expected.json`. Each test checks that the file holds its convention,
//! then that facegen samples it at the same times to the same positions. CI needs neither
//! Blender nor Node: the files and their evaluations are committed.

use std::path::{Path, PathBuf};

use facegen_core::read::{GltfOptions, read_dataset_with};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/gltf")
        .join(name)
}

/// The JSON chunk of a `.glb`.
fn glb_json(path: &Path) -> serde_json::Value {
    let bytes = std::fs::read(path).unwrap();
    let len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    serde_json::from_slice(&bytes[20..20 + len]).unwrap()
}

struct Expected {
    times: usize,
    vertices: usize,
    frames: Vec<Vec<f32>>,
}

fn expected(name: &str) -> Expected {
    let path = fixture(&name.replace(".glb", ".expected.json"));
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap();
    let frames: Vec<Vec<f32>> = v["frames"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| {
            f.as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap() as f32)
                .collect()
        })
        .collect();
    Expected {
        times: v["times"].as_array().unwrap().len(),
        vertices: v["vertices"].as_u64().unwrap() as usize,
        frames,
    }
}

/// The fixture read as the one take of a dataset sampled at `fps`, with `weld` as given; the
/// take's frames, and what reading it found.
fn read(
    name: &str,
    fps: u32,
    weld: bool,
) -> (facegen_core::Frames, facegen_core::read::GltfImport) {
    let dir = tempfile::tempdir().unwrap();
    let path = fixture(name);
    std::fs::write(
        dir.path().join("dataset.toml"),
        format!(
            "fps = {fps}\n[[sequence]]\nperson = \"p\"\nexpression = \"e\"\npath = {:?}\n",
            path.display().to_string()
        ),
    )
    .unwrap();
    let options = GltfOptions {
        weld,
        ..GltfOptions::default()
    };
    let (mut data, report) = read_dataset_with(dir.path(), &options).unwrap();
    let import = report.gltf[0].1.clone();
    (data.sequences.remove(0).frames, import)
}

/// Largest distance between facegen's unwelded frames and the expected ones.
fn worst_against_expected(name: &str) -> f32 {
    let want = expected(name);
    let (frames, _) = read(name, 48, false);
    assert_eq!(
        (frames.count, frames.vertex_count),
        (want.times, want.vertices),
        "{name}"
    );
    let mut worst = 0.0_f32;
    for (t, frame) in want.frames.iter().enumerate() {
        for (a, b) in frames.frame(t).chunks_exact(3).zip(frame.chunks_exact(3)) {
            let d = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
            worst = worst.max(d);
        }
    }
    println!(
        "{name}: {} frames of {} vertices, at most {worst:.2e} from three.js",
        want.times, want.vertices
    );
    worst
}

fn interpolations(doc: &serde_json::Value) -> Vec<String> {
    doc["animations"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|a| a["samplers"].as_array().unwrap().iter())
        .map(|s| s["interpolation"].as_str().unwrap_or("LINEAR").to_owned())
        .collect()
}

#[test]
fn blender_cubic_spline_weights_and_step_rotation_follow_the_gltf_rules() {
    let name = "blender_cubic_step.glb";
    let doc = glb_json(&fixture(name));
    let kinds = interpolations(&doc);
    assert!(
        kinds.iter().any(|k| k == "CUBICSPLINE") && kinds.iter().any(|k| k == "STEP"),
        "{kinds:?}"
    );
    assert_eq!(
        doc["animations"].as_array().unwrap().len(),
        2,
        "weights and head in two animations"
    );
    assert!(worst_against_expected(name) < 1e-5);
    let (_, import) = read(name, 48, true);
    assert_eq!(import.animations, ["'KeyAction'", "'headAction'"]);
}

#[test]
fn blender_root_scale_and_two_primitives_follow_the_gltf_rules() {
    let name = "blender_root_scale.glb";
    let doc = glb_json(&fixture(name));
    let root = doc["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|n| n["name"] == "root")
        .unwrap();
    assert!((root["scale"][0].as_f64().unwrap() - 0.01).abs() < 1e-6);
    assert_eq!(doc["meshes"][0]["primitives"].as_array().unwrap().len(), 2);
    assert!(
        worst_against_expected(name) < 1e-7,
        "positions are in metres (0.01 x the grid)"
    );
    // The two materials' primitives split the vertices on their border; welding merges them.
    let (frames, import) = read(name, 48, true);
    assert_eq!(
        (import.file_vertices, import.vertices),
        (expected(name).vertices, 16)
    );
    assert_eq!(frames.vertex_count, 16);
}

#[test]
fn three_primitives_sharing_one_quantized_vertex_set_follow_the_gltf_rules() {
    let name = "three_shared_quantized.glb";
    let doc = glb_json(&fixture(name));
    assert_eq!(
        doc["extensionsRequired"],
        serde_json::json!(["KHR_mesh_quantization"])
    );
    let primitives = doc["meshes"][0]["primitives"].as_array().unwrap();
    assert_eq!(primitives.len(), 2);
    assert_eq!(primitives[0]["attributes"], primitives[1]["attributes"]);
    assert_eq!(primitives[0]["targets"], primitives[1]["targets"]);
    let position =
        &doc["accessors"][primitives[0]["attributes"]["POSITION"].as_u64().unwrap() as usize];
    assert_eq!(
        (
            position["componentType"].as_u64(),
            position["normalized"].as_bool()
        ),
        (Some(5122), Some(true))
    );
    assert!(interpolations(&doc).iter().any(|k| k == "STEP"));
    // One vertex set, read once: 16 vertices, not 32.
    assert!(worst_against_expected(name) < 1e-5);
    let (_, import) = read(name, 48, true);
    assert_eq!((import.file_vertices, import.vertices), (16, 16));
}

#[test]
fn gltf_transform_sparse_targets_follow_the_gltf_rules() {
    let name = "gltf_transform_sparse.glb";
    let doc = glb_json(&fixture(name));
    let primitive = &doc["meshes"][0]["primitives"][0];
    for target in primitive["targets"].as_array().unwrap() {
        let accessor = &doc["accessors"][target["POSITION"].as_u64().unwrap() as usize];
        assert!(
            accessor["sparse"]["count"].as_u64().unwrap() > 0,
            "{accessor}"
        );
    }
    assert!(worst_against_expected(name) < 1e-5);
    // The same positions as the dense file it was rewritten from.
    let (dense, _) = read("three_shared_quantized.glb", 48, true);
    let (sparse, _) = read(name, 48, true);
    assert_eq!(dense, sparse);
}

#[test]
fn gltfpack_normalized_integer_weights_and_rotations_follow_the_gltf_rules() {
    // Blender's file repacked by gltfpack 1.3.0 (tools/fixtures/gltfpack_conventions.sh).
    let name = "gltfpack_quantized.glb";
    let doc = glb_json(&fixture(name));
    assert_eq!(
        doc["extensionsRequired"],
        serde_json::json!(["KHR_mesh_quantization"])
    );
    let output = |path: &str| {
        let (animation, channel) = doc["animations"]
            .as_array()
            .unwrap()
            .iter()
            .find_map(|a| {
                a["channels"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .find(|c| c["target"]["path"] == path)
                    .map(|c| (a, c))
            })
            .unwrap();
        let sampler = &animation["samplers"][channel["sampler"].as_u64().unwrap() as usize];
        let accessor = &doc["accessors"][sampler["output"].as_u64().unwrap() as usize];
        (
            accessor["componentType"].as_u64(),
            accessor["normalized"].as_bool(),
        )
    };
    // Weights as normalized unsigned bytes, rotations as normalized shorts.
    assert_eq!(output("weights"), (Some(5121), Some(true)));
    assert_eq!(output("rotation"), (Some(5122), Some(true)));
    let position = &doc["accessors"][doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"]
        .as_u64()
        .unwrap() as usize];
    assert_eq!(position["componentType"].as_u64(), Some(5123));
    assert!(worst_against_expected(name) < 1e-5);
}
