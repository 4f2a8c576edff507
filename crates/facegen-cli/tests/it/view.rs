//! `facegen view`, the real binary: offscreen screenshots and benchmark (these need a GPU
//! adapter, lavapipe will do, and say SKIPPED without one), and bad input (no adapter needed).

use std::path::Path;

use crate::common::{demo, facegen, fails, s};

/// Runs an offscreen command; `None` (after [`facegen_testing::skip`], a failure under
/// `FACEGEN_REQUIRE_ALL`) when there is no adapter.
fn offscreen(args: &[&str]) -> Option<String> {
    let out = facegen(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    if !out.status.success() && stderr.contains("no GPU adapter") {
        facegen_testing::skip(format!(
            "no GPU adapter (install mesa-vulkan-drivers): {stderr}"
        ));
        return None;
    }
    assert!(out.status.success(), "facegen {args:?} failed: {stderr}");
    Some(String::from_utf8(out.stdout).unwrap())
}

#[test]
fn screenshot_writes_a_png_of_the_requested_size() {
    let (dir, model) = (&demo().dir, &demo().model);
    let png = dir.path().join("fig5_mix.png");
    let args = [
        "view",
        s(model),
        "--screenshot",
        s(&png),
        "--style",
        "alice=1",
        "--expression",
        "soft_affection=0.75,devious_smirk=0.25",
        "--phase",
        "0.4",
        "--size",
        "160x120",
        "--colormap",
    ];
    let Some(stdout) = offscreen(&args) else {
        return;
    };
    assert!(
        stdout.contains("fig5_mix.png") && stdout.contains("160x120"),
        "{stdout}"
    );
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "a PNG file");
    // IHDR: width and height, big-endian, at bytes 16..24.
    assert_eq!(u32::from_be_bytes(bytes[16..20].try_into().unwrap()), 160);
    assert_eq!(u32::from_be_bytes(bytes[20..24].try_into().unwrap()), 120);
}

#[test]
fn screenshot_of_a_transition_shows_its_target() {
    let (dir, model) = (&demo().dir, &demo().model);
    let shot = |name: &str, to: &[&str]| {
        let png = dir.path().join(name);
        let mut args = vec![
            "view",
            s(model),
            "--screenshot",
            s(&png),
            "--style",
            "alice=1",
            "--expression",
            "soft_affection=1",
            "--phase",
            "0.6",
            "--size",
            "96x72",
        ];
        args.extend_from_slice(to);
        offscreen(&args).map(|_| std::fs::read(&png).unwrap())
    };
    let Some(plain) = shot("plain.png", &[]) else {
        return;
    };
    // Late in the cycle a transition to another expression and person shows a different face
    // (the PNG encoder is deterministic: equal images give equal files).
    for (name, to) in [
        (
            "to_expression.png",
            &["--to-expression", "devious_smirk=1"][..],
        ),
        (
            "to_style.png",
            &[
                "--to-style",
                "chen=1",
                "--to-expression",
                "coy_flirtation=1",
            ],
        ),
    ] {
        let moved = shot(name, to).unwrap();
        assert_eq!(&moved[..8], b"\x89PNG\r\n\x1a\n", "{name}: a PNG file");
        assert_ne!(moved, plain, "{name}: the transition changed nothing");
    }
}

#[test]
fn bench_prints_adapter_frame_times_fps_and_compute_time() {
    let model = &demo().model;
    let Some(stdout) = offscreen(&[
        "view",
        s(model),
        "--bench",
        "--frames",
        "5",
        "--size",
        "64x48",
    ]) else {
        return;
    };
    for needle in [
        "adapter:",
        "frame (compute + draw",
        "p95",
        "fps",
        "compute only",
        "mix change",
    ] {
        assert!(
            stdout.contains(needle),
            "bench output lacks '{needle}':\n{stdout}"
        );
    }
}

#[test]
fn bad_options_are_clear_errors_and_write_nothing() {
    let (dir, model) = (&demo().dir, &demo().model);
    let png = dir.path().join("never.png");
    let cases: [(&[&str], &[&str]); 6] = [
        (&["--phase", "1.5"], &["--phase", "1.5"]),
        (&["--size", "640"], &["--size", "640"]),
        (&["--samples", "3"], &["--samples", "3"]),
        (&["--frames", "0"], &["--frames"]),
        (&["--style", "nobody=1"], &["nobody", "alice"]),
        (
            &["--expression", "soft_affection=x"],
            &["--expression", "not a number"],
        ),
    ];
    for (extra, needles) in cases {
        let mut args = vec!["view", s(model), "--screenshot", s(&png)];
        args.extend_from_slice(extra);
        let out = facegen(&args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{extra:?} should fail");
        assert!(
            stderr.starts_with("Error: ") && !stderr.contains("panicked"),
            "{extra:?}: {stderr}"
        );
        for n in needles {
            assert!(
                stderr.contains(n),
                "error for {extra:?} does not mention '{n}': {stderr}"
            );
        }
        assert!(!png.exists(), "{extra:?} left a file behind");
    }
    // A malformed weight is a usage error of one line that names the option and the bad item,
    // before the model is even read.
    for (option, value, needles) in [
        (
            "--to-expression",
            "devious_smirk",
            &["'devious_smirk' is not NAME=WEIGHT"][..],
        ),
        (
            "--to-style",
            "chen=lots",
            &["weight of 'chen' is not a number: 'lots'"],
        ),
        ("--geometry", ",", &["no weights given"]),
    ] {
        let out = facegen(&[
            "view",
            "no-such.facegen",
            "--screenshot",
            s(&png),
            option,
            value,
        ]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{option} {value} should fail");
        assert_eq!(stderr.lines().count(), 1, "{option} {value}: {stderr}");
        assert!(
            stderr.starts_with("Error: ")
                && stderr.contains(option)
                && !stderr.contains("panicked"),
            "{option} {value}: {stderr}"
        );
        for n in needles {
            assert!(stderr.contains(n), "{option} {value}: {stderr}");
        }
        assert!(!png.exists(), "{option} {value} left a file behind");
    }

    let missing = dir.path().join("missing.facegen");
    let out = facegen(&["view", s(&missing), "--screenshot", s(&png)]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && stderr.contains("missing.facegen"),
        "{stderr}"
    );
}

/// Owned arguments as the `&str`s the helpers take.
fn args(v: &[String]) -> Vec<&str> {
    v.iter().map(String::as_str).collect()
}

#[test]
fn view_reads_and_places_a_rig_before_it_opens() {
    let model = &demo().model;
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("never.png");
    let view = |rig: &Path, extra: &[&str]| {
        let mut args = vec!["view", s(model), "--rig", s(rig), "--screenshot", s(&png)];
        args.extend_from_slice(extra);
        args.extend(["--size", "96x72"]);
        args.into_iter().map(str::to_owned).collect::<Vec<_>>()
    };

    // A rig that is not there, and one that is not a rig: errors naming the file.
    let missing = dir.path().join("no-such-rig");
    fails(&args(&view(&missing, &[])), &["no-such-rig"]);
    let text = dir.path().join("rig.txt");
    std::fs::write(&text, "not a rig").unwrap();
    fails(&args(&view(&text, &[])), &["rig.txt", "folder"]);

    // A rig on another mesh: both vertex counts named.
    let small = dir.path().join("small");
    std::fs::create_dir(&small).unwrap();
    let triangle = |z: u8| format!("v 0 0 {z}\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    std::fs::write(small.join("neutral.obj"), triangle(0)).unwrap();
    std::fs::write(small.join("smile.obj"), triangle(1)).unwrap();
    let vertices = facegen_core::Model::load(model).unwrap().vertex_count();
    fails(
        &args(&view(&small, &[])),
        &["small", "3 vertices", &format!("the model {vertices}")],
    );

    // A name map that names a shape the rig lacks.
    let rig = crate::rig::demo_rig(dir.path());
    let map = dir.path().join("map.json");
    std::fs::write(&map, r#"{"tongueOut_X": "tongueOut"}"#).unwrap();
    fails(
        &args(&view(&rig, &["--rig-map", s(&map)])),
        &["tongueOut_X"],
    );
    assert!(!png.exists(), "nothing rendered");

    // A good rig: placed (the line `facegen export --rig` prints), then the screenshot.
    let Some(stdout) = offscreen(&args(&view(&rig, &[]))) else {
        return;
    };
    assert!(
        stdout.contains("2 shapes; placed on the model's mean neutral")
            && stdout.contains("never.png"),
        "{stdout}"
    );
}
