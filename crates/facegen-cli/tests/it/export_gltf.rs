//! `facegen export` to glb / gltf, end to end with the real binary: the file read back as a
//! sequence reproduces `facegen export --format npy` with the same options (1e-4 cm at every
//! vertex of every frame), for a fixed mix, an expression transition and a geometry transition.

use crate::common::{demo, facegen, ok, s};

use std::path::Path;

use facegen_core::read::read_sequence;

fn max_distance(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.chunks_exact(3)
        .zip(b.chunks_exact(3))
        .map(|(p, q)| {
            ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
        })
        .fold(0.0, f32::max)
}

#[test]
fn glb_and_gltf_exports_reproduce_the_npy_export() {
    let model = &demo().model;
    let dir = tempfile::tempdir().unwrap();
    let mix = [
        "--style",
        "alice=0.6,chen=0.4",
        "--expression",
        "soft_affection=0.7,coy_flirtation=0.3",
    ];
    let cases: [(&str, &[&str]); 3] = [
        ("fixed", &[]),
        ("expression", &["--to-expression", "devious_smirk=1"]),
        ("geometry", &["--to-geometry", "bruno=1", "--frames", "25"]),
    ];
    for (name, extra) in cases {
        let npy_dir = dir.path().join(name);
        std::fs::create_dir(&npy_dir).unwrap();
        let npy = npy_dir.join("frames.npy");
        let glb = dir.path().join(format!("{name}.glb"));
        let gltf = dir.path().join(format!("{name}.json"));
        let with = |out: &Path, more: &[&str]| {
            let mut args = vec!["export", s(model)];
            args.extend_from_slice(&mix);
            args.extend_from_slice(extra);
            args.extend_from_slice(more);
            args.extend_from_slice(&["-o", s(out)]);
            ok(&args.iter().map(|a| &**a).collect::<Vec<_>>())
        };
        with(&npy, &[]);
        // Format from the extension; and given explicitly for an unusual name.
        let said = with(&glb, &["--fps", "24"]);
        assert!(
            said.contains("morph targets (glb") && said.contains("24 fps"),
            "{said}"
        );
        with(&gltf, &["--format", "gltf"]);
        assert!(
            std::fs::read(&gltf).unwrap().starts_with(b"{"),
            "a .gltf is JSON"
        );

        let (topology, from_glb) = read_sequence(&glb).unwrap();
        // The npy reader takes its faces from a topology.obj beside the file.
        facegen_core::export::write_topology_obj(
            &npy_dir.join("topology.obj"),
            &topology,
            from_glb.frame(0),
        )
        .unwrap();
        let (_, from_npy) = read_sequence(&npy).unwrap();
        // The reader goes by extension: a `.json` is no sequence.
        std::fs::copy(&gltf, gltf.with_extension("gltf")).unwrap();
        let (_, from_gltf) = read_sequence(&gltf.with_extension("gltf")).unwrap();
        assert_eq!(from_glb.count, from_npy.count, "{name}");
        let worst = max_distance(&from_glb.positions, &from_npy.positions);
        assert!(worst < 1e-4, "{name}: glb is {worst} from the npy export");
        let worst = max_distance(&from_gltf.positions, &from_npy.positions);
        assert!(worst < 1e-4, "{name}: gltf is {worst} from the npy export");
    }
}

#[test]
fn bad_fps_and_unwritable_outputs_fail_cleanly() {
    let model = &demo().model;
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("a.glb");
    let args = |fps: &str, out: &Path| {
        let fps = format!("--fps={fps}");
        facegen(&[
            "export",
            s(model),
            "--style",
            "alice=1",
            "--expression",
            "soft_affection=1",
            &fps,
            "-o",
            s(out),
        ])
    };
    for fps in ["0", "-3", "NaN"] {
        let r = args(fps, &out);
        let stderr = String::from_utf8_lossy(&r.stderr);
        assert!(
            !r.status.success() && stderr.starts_with("Error: ") && stderr.contains("--fps"),
            "{fps}: {stderr}"
        );
    }
    let missing = dir.path().join("no/such/dir/a.glb");
    let r = args("30", &missing);
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success() && stderr.contains("a.glb") && !stderr.contains("panicked"),
        "{stderr}"
    );
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        0,
        "nothing is left behind"
    );
}
