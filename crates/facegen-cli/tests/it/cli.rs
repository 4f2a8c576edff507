//! The real `facegen` binary, end to end, in temporary folders, on the built-in demo data.

use crate::common::{demo, fails, json, ok, s};

#[test]
fn train_prints_a_summary_and_info_describes_the_model() {
    let (dir, data) = (&demo().dir, &demo().data);
    let model = dir.path().join("again.facegen");
    let out = ok(&[
        "train",
        s(data),
        "-o",
        s(&model),
        "--centers",
        "12",
        "--kernel",
        "thin-plate",
    ]);
    assert!(
        out.contains("9 sequences") && out.contains("reconstruction error"),
        "{out}"
    );
    let info = json(&ok(&["info", s(&model), "--json"]));
    assert_eq!(
        info["persons"],
        serde_json::json!(["alice", "bruno", "chen"])
    );
    // A folder without dataset.toml is read in natural name order.
    assert_eq!(
        info["expressions"],
        serde_json::json!(["coy_flirtation", "devious_smirk", "soft_affection"])
    );
    assert!(info["vertices"].as_u64().unwrap() >= 2000);
    assert!(info["faces"].as_u64().unwrap() > 0);
    assert_eq!(info["centers"], 12);
    assert_eq!(info["kernel"], "thin-plate");
    assert_eq!(info["ranks"]["style"], 3);
    let text = ok(&["info", s(&model)]);
    assert!(text.contains("alice, bruno, chen"), "{text}");
}

#[test]
fn eval_reports_small_errors_on_the_training_data() {
    let (data, model) = (&demo().data, &demo().model);
    let report = json(&ok(&["eval", s(model), s(data), "--json"]));
    let rows = report["sequences"].as_array().unwrap();
    assert_eq!(rows.len(), 9);
    for r in rows {
        let mean = r["mean_error"].as_f64().unwrap();
        let max = r["max_error"].as_f64().unwrap();
        assert!(r["person"].is_string() && r["expression"].is_string());
        // Demo rig in cm: the fit is within a tenth of a millimetre on average.
        assert!(mean > 0.0 && mean < 0.01 && max >= mean, "{r}");
    }
}

#[test]
fn export_writes_obj_frames_and_npy_in_the_training_vertex_order() {
    let (dir, data, model) = (&demo().dir, &demo().data, &demo().model);
    let obj = dir.path().join("alice_soft");
    let out = ok(&[
        "export",
        s(model),
        "--style",
        "alice=1",
        "--expression",
        "soft_affection=1",
        "-o",
        s(&obj),
    ]);
    assert!(out.contains("32 frames"), "{out}");
    let (topology, frames) = facegen_core::read::read_sequence(&obj).unwrap();
    let training = facegen_core::read::read_dataset(data).unwrap();
    let real = training.sequence("alice", "soft_affection").unwrap();
    assert_eq!(topology, training.topology);
    assert_eq!(frames.count, real.frames.count);
    let n = 3 * topology.vertex_count;
    let (mut mean, mut worst) = (0.0, 0.0_f64);
    for t in 0..frames.count {
        let (m, x) = facegen_core::mesh::vertex_errors(
            &frames.positions[t * n..(t + 1) * n],
            real.frames.frame(t),
        );
        mean += m / frames.count as f64;
        worst = worst.max(x);
    }
    assert!(
        mean < 0.01 && worst < 0.1,
        "export differs from the training sequence: mean {mean} max {worst} cm"
    );

    let npy = dir.path().join("mix.npy");
    ok(&[
        "export",
        s(model),
        "--style",
        "alice=1,bruno=1",
        "--expression",
        "soft_affection=3,devious_smirk=1",
        "--frames",
        "17",
        "--no-head-motion",
        "-o",
        s(&npy),
    ]);
    let bytes = std::fs::read(&npy).unwrap();
    let header = String::from_utf8_lossy(&bytes[..128]);
    assert!(
        header.contains("'<f4'") && header.contains(&format!("(17, {}, 3)", topology.vertex_count)),
        "{header}"
    );

    let transition = dir.path().join("transition.npy");
    ok(&[
        "export",
        s(model),
        "--style",
        "chen=1",
        "--expression",
        "soft_affection=1",
        "--to-expression",
        "devious_smirk=1",
        "--to-geometry",
        "alice=1",
        "-o",
        s(&transition),
    ]);
    assert!(transition.exists());
    check_transition_file(model, &transition);
}

/// The file holds the transition: every frame core synthesizes for the same request, from
/// chen's soft affection on chen's face to his devious smirk on alice's.
fn check_transition_file(model: &std::path::Path, transition: &std::path::Path) {
    let m = facegen_core::Model::load(model).unwrap();
    let w = |n: &str| vec![(n.to_owned(), 1.0_f32)];
    let from = facegen_core::Mix::from_names(&m, &w("chen"), &w("soft_affection"), None).unwrap();
    let to = facegen_core::Mix::from_names(&m, &w("chen"), &w("devious_smirk"), Some(&w("alice")))
        .unwrap();
    let request =
        |from: &facegen_core::Mix, to: Option<facegen_core::Mix>| facegen_core::Synthesis {
            from: from.clone(),
            to,
            frames: m.frames_at(from, m.default_fps(from)),
            timing: None,
            head_motion: true,
        };
    let want = m.synthesize(&request(&from, Some(to.clone()))).unwrap();
    let bytes = std::fs::read(transition).unwrap();
    let header_end = bytes.iter().position(|&b| b == b'\n').unwrap() + 1;
    let header = String::from_utf8_lossy(&bytes[..header_end]).into_owned();
    assert!(
        header.contains("'<f4'")
            && header.contains(&format!("({}, {}, 3)", want.count, m.vertex_count())),
        "{header}"
    );
    let got: Vec<f32> = bytes[header_end..]
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes(b.try_into().unwrap()))
        .collect();
    assert_eq!(got.len(), want.positions.len());
    assert!(
        got == want.positions,
        "the file is not the transition's frames"
    );
    // Its ends are the two mixes on their own (timing: the transition's, blended from both).
    let n = 3 * m.vertex_count();
    let timing = Some(m.request_timing(&request(&from, Some(to.clone()))));
    let alone = |mix: &facegen_core::Mix| {
        let mut r = request(mix, None);
        r.frames = want.count;
        r.timing.clone_from(&timing);
        m.synthesize(&r).unwrap()
    };
    let (start, end) = (alone(&from), alone(&to));
    let last = (want.count - 1) * n;
    let first_off = facegen_core::mesh::vertex_errors(&got[..n], &start.positions[..n]).1;
    let last_off = facegen_core::mesh::vertex_errors(&got[last..], &end.positions[last..]).1;
    assert!(
        first_off < 1e-4 && last_off < 1e-4,
        "the transition's ends are off its mixes by {first_off} / {last_off} cm"
    );
    let middle = (want.count / 2) * n..(want.count / 2 + 1) * n;
    assert!(
        facegen_core::mesh::vertex_errors(&got[middle.clone()], &start.positions[middle]).1 > 1e-3,
        "the transition never leaves its start"
    );
}

#[test]
fn bad_input_gets_one_clear_error_and_leaves_nothing_behind() {
    let (dir, model) = (&demo().dir, &demo().model);
    let out = dir.path().join("never");
    let m = s(model);
    fails(
        &[
            "export",
            m,
            "--style",
            "nobody=1",
            "--expression",
            "soft_affection=1",
            "-o",
            s(&out),
        ],
        &["nobody", "alice"],
    );
    fails(
        &[
            "export",
            m,
            "--style",
            "alice=-1",
            "--expression",
            "soft_affection=1",
            "-o",
            s(&out),
        ],
        &["non-negative"],
    );
    fails(
        &[
            "export",
            m,
            "--style",
            "alice=0",
            "--expression",
            "soft_affection=1",
            "-o",
            s(&out),
        ],
        &["all zero"],
    );
    fails(
        &[
            "export",
            m,
            "--style",
            "alice",
            "--expression",
            "soft_affection=1",
            "-o",
            s(&out),
        ],
        &["NAME=WEIGHT"],
    );
    fails(
        &[
            "export",
            m,
            "--style",
            "alice=1",
            "--expression",
            "soft_affection=1",
            "--frames",
            "1",
            "-o",
            s(&out),
        ],
        &["--frames"],
    );
    assert!(!out.exists(), "a failed export left {}", out.display());
}

#[test]
fn bad_data_and_model_files_get_one_clear_error() {
    let dir = &demo().dir;
    let out = dir.path().join("never-trained");
    let missing = dir.path().join("no-such-folder");
    fails(&["train", s(&missing), "-o", s(&out)], &["no-such-folder"]);
    let broken = dir.path().join("broken.facegen");
    std::fs::write(
        &broken,
        b"\x10\x00\x00\x00\x00\x00\x00\x00{not json at all}",
    )
    .unwrap();
    fails(&["info", s(&broken)], &["broken.facegen"]);

    // A dataset with a missing (person, expression) cell names it: since issue 9 it trains and
    // names the cell it filled; one whose sequences no longer link every person and type is
    // the error, and names the groups.
    let partial = dir.path().join("partial");
    ok(&["demo-data", s(&partial)]);
    std::fs::remove_file(partial.join("bruno").join("coy_flirtation.npy")).unwrap();
    let filled = dir.path().join("partial.facegen");
    let summary = ok(&["train", s(&partial), "-o", s(&filled)]);
    assert!(summary.contains("bruno/coy_flirtation"), "{summary}");
    for cell in [
        "alice/soft_affection",
        "bruno/soft_affection",
        "chen/coy_flirtation",
        "chen/devious_smirk",
    ] {
        std::fs::remove_file(partial.join(format!("{cell}.npy"))).unwrap();
    }
    fails(
        &["train", s(&partial), "-o", s(&out)],
        &["2 groups", "{chen} x {soft_affection}"],
    );
    // A sequence with another vertex count names the file.
    let other = dir.path().join("other");
    ok(&["demo-data", s(&other)]);
    let bad = other.join("chen").join("soft_affection.npy");
    let mut bytes = std::fs::read(&bad).unwrap();
    let header_end = bytes.iter().position(|&b| b == b'\n').unwrap();
    // The npy header text follows 10 bytes of magic, version and length.
    let header = String::from_utf8(bytes[10..header_end].to_vec()).unwrap();
    let shape = header.split("'shape': (").nth(1).unwrap();
    let vertices = shape.split(", ").nth(1).unwrap().to_owned();
    let fewer = (vertices.parse::<usize>().unwrap() - 1).to_string();
    let new_header = header.replacen(&format!(", {vertices}, "), &format!(", {fewer}, "), 1);
    // Same length (one digit fewer, one more padding space), so the file stays well-formed.
    let new_header = format!("{new_header:<width$}", width = header.len());
    bytes.splice(10..header_end, new_header.into_bytes());
    std::fs::write(&bad, bytes).unwrap();
    fails(
        &["train", s(&other), "-o", s(&out)],
        &["soft_affection.npy"],
    );
    assert!(!out.exists(), "a failed training left {}", out.display());
}

#[test]
fn demo_trains_and_exports_the_fig5_sequences() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    ok(&["demo-data", s(&data)]);
    let out_dir = dir.path().join("out");
    let out = ok(&["demo", "--data", s(&data), "--out", s(&out_dir)]);
    assert!(out.contains("done"), "{out}");
    assert!(out_dir.join("demo.facegen").exists());
    let exported: Vec<_> = std::fs::read_dir(&out_dir)
        .unwrap()
        .filter_map(Result::ok)
        .filter(|e| e.path().is_dir())
        .collect();
    assert_eq!(exported.len(), 5, "{out}");
    for e in exported {
        let (_, frames) = facegen_core::read::read_sequence(&e.path()).unwrap();
        assert!(
            frames.count >= 30,
            "{}: {} frames",
            e.path().display(),
            frames.count
        );
    }

    // One glb of the transition, for any glTF viewer: it loads, with morph targets and an
    // animation, and holds the transition's frames.
    let glb = out_dir.join("alice_soft_affection_to_devious_smirk.glb");
    assert!(out.contains(s(&glb)), "the glb is not named:\n{out}");
    let (document, buffers, _) = gltf::import(&glb).unwrap();
    let mesh = document.meshes().next().expect("a mesh");
    let primitive = mesh.primitives().next().expect("a primitive");
    assert_ne!(primitive.morph_targets().len(), 0, "no morph targets");
    assert_eq!(document.animations().count(), 1);
    assert!(!buffers.is_empty());
    let (_, frames) = facegen_core::read::read_sequence(&glb).unwrap();
    let (_, objs) =
        facegen_core::read::read_sequence(&out_dir.join("alice_soft_affection_to_devious_smirk"))
            .unwrap();
    assert_eq!(frames.count, objs.count);

    // The printed commands work as printed: the paths they name exist, and the export runs
    // (with this binary in place of `cargo run --release -p facegen-cli --`).
    let command = |label: &str| -> Vec<String> {
        let line = out
            .lines()
            .find(|l| l.trim_start().starts_with(label))
            .unwrap_or_else(|| panic!("no '{label}' line in:\n{out}"));
        let cargo = "cargo run --release -p facegen-cli -- ";
        let at = line
            .find(cargo)
            .unwrap_or_else(|| panic!("'{line}' is not a cargo run command"));
        line[at + cargo.len()..]
            .split_whitespace()
            .map(str::to_owned)
            .collect()
    };
    let view = command("view the model live:");
    assert_eq!(view, ["view", s(&out_dir.join("demo.facegen"))]);
    let export = command("export another mix:");
    assert_eq!(&export[..2], ["export", s(&out_dir.join("demo.facegen"))]);
    let args: Vec<&str> = export.iter().map(String::as_str).collect();
    ok(&args);
    let mix = out_dir.join("mix.glb");
    assert_eq!(export.last().map(String::as_str), Some(s(&mix)));
    assert!(
        gltf::import(&mix).is_ok(),
        "{} does not load",
        mix.display()
    );
    let viewer_line = out
        .lines()
        .find(|l| l.contains("open in a glTF viewer:"))
        .unwrap_or_else(|| panic!("no glTF viewer line in:\n{out}"));
    assert!(viewer_line.contains(s(&glb)), "{viewer_line}");
    let install = out
        .lines()
        .find_map(|l| l.split("cargo install --path ").nth(1))
        .unwrap_or_else(|| panic!("no install line in:\n{out}"));
    let crate_dir = install.split_whitespace().next().unwrap();
    // Relative to where the command ran (the test's working directory).
    let manifest = std::env::current_dir()
        .unwrap()
        .join(crate_dir)
        .join("Cargo.toml");
    let manifest = std::fs::read_to_string(&manifest)
        .unwrap_or_else(|e| panic!("{}: {e}", manifest.display()));
    assert!(manifest.contains("name = \"facegen-cli\""), "{manifest}");
}

#[test]
fn help_has_an_example_for_each_subcommand() {
    for sub in [
        "train",
        "info",
        "eval",
        "export",
        "demo",
        "demo-data",
        "view",
        "analyze",
        "add-person",
        "crossval",
        "plot",
    ] {
        let out = ok(&[sub, "--help"]);
        assert!(
            out.contains("Example"),
            "`facegen {sub} --help` has no example:\n{out}"
        );
    }
}

/// The model file's bytes with `from` replaced by `to` once in its safetensors header (the
/// JSON text of the first 8 + n bytes), the header's length rewritten to match.
fn with_header_text(bytes: &[u8], from: &str, to: &str) -> Vec<u8> {
    let n = usize::try_from(u64::from_le_bytes(bytes[..8].try_into().unwrap())).unwrap();
    let header = std::str::from_utf8(&bytes[8..8 + n]).unwrap();
    assert!(
        header.contains(from),
        "'{from}' not in the header: {header:.300}"
    );
    let mut edited = header.replacen(from, to, 1);
    // safetensors keeps the data 8-byte aligned: pad the JSON with spaces.
    while !edited.len().is_multiple_of(8) {
        edited.push(' ');
    }
    let mut out = (edited.len() as u64).to_le_bytes().to_vec();
    out.extend(edited.as_bytes());
    out.extend(&bytes[8 + n..]);
    out
}

#[test]
fn export_of_a_model_with_a_damaged_header_fails_and_writes_nothing() {
    let (dir, model) = (&demo().dir, &demo().model);
    let bytes = std::fs::read(model).unwrap();
    // The model description is a JSON string inside the header's JSON: its quotes are escaped.
    let n = usize::try_from(u64::from_le_bytes(bytes[..8].try_into().unwrap())).unwrap();
    let header = std::str::from_utf8(&bytes[8..8 + n]).unwrap();
    let at = header.find("\\\"fps\\\":").expect("the header holds fps");
    let fps = &header[at..at + header[at..].find(',').unwrap()];
    let negative = dir.path().join("negative_fps.facegen");
    std::fs::write(&negative, with_header_text(&bytes, fps, "\\\"fps\\\":-30")).unwrap();
    let out = dir.path().join("never_exported");
    fails(
        &[
            "export",
            s(&negative),
            "--style",
            "alice=1",
            "--expression",
            "soft_affection=1",
            "-o",
            s(&out),
        ],
        &["negative_fps.facegen", "`fps`", "positive", "found -30"],
    );
    assert!(!out.exists(), "a failed export left {}", out.display());
    let listed: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .filter_map(Result::ok)
        .filter(|e| e.file_name().to_string_lossy().contains("never_exported"))
        .collect();
    assert!(listed.is_empty(), "left behind: {listed:?}");
}

#[test]
fn weights_near_the_f32_limit_mix_like_their_ratios() {
    // 3e38 + 3e38 overflows f32: normalized in f32 every weight became 0 / inf = 0.
    let (dir, model) = (&demo().dir, &demo().model);
    let export = |style: &str, expression: &str, name: &str| {
        let out = dir.path().join(name);
        ok(&[
            "export",
            s(model),
            "--style",
            style,
            "--expression",
            expression,
            "--geometry",
            style,
            "--frames",
            "5",
            "-o",
            s(&out),
        ]);
        std::fs::read(out).unwrap()
    };
    let huge = export(
        "alice=3e38,bruno=3e38",
        "soft_affection=3.4e38,devious_smirk=1.7e38",
        "huge_weights.npy",
    );
    let plain = export(
        "alice=1,bruno=1",
        "soft_affection=2,devious_smirk=1",
        "plain_weights.npy",
    );
    assert_eq!(huge.len(), plain.len());
    assert!(
        huge == plain,
        "3e38-scale weights do not mix like 1:1 and 2:1"
    );
    // A weight beyond f32 is refused by name, not taken as infinity.
    fails(
        &[
            "export",
            s(model),
            "--style",
            "alice=1e39",
            "--expression",
            "soft_affection=1",
            "-o",
            s(&dir.path().join("never_inf")),
        ],
        &["alice", "non-negative number", "inf"],
    );
}

#[test]
fn train_warns_about_a_sequence_without_motion() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("still");
    ok(&["demo-data", s(&data)]);
    // chen's soft affection held at its first frame: every frame a copy of frame 0.
    let still = data.join("chen").join("soft_affection.npy");
    let mut bytes = std::fs::read(&still).unwrap();
    let header_end = bytes.iter().position(|&b| b == b'\n').unwrap() + 1;
    let header = String::from_utf8_lossy(&bytes[..header_end]).into_owned();
    assert!(header.contains("'<f4'"), "{header}");
    let shape = header.split("'shape': (").nth(1).unwrap();
    let dims: Vec<usize> = shape
        .split(')')
        .next()
        .unwrap()
        .split(',')
        .filter_map(|d| d.trim().parse().ok())
        .collect();
    let frame = 4 * dims[1..].iter().product::<usize>();
    let first = bytes[header_end..header_end + frame].to_vec();
    for chunk in bytes[header_end..].chunks_exact_mut(frame) {
        chunk.copy_from_slice(&first);
    }
    std::fs::write(&still, bytes).unwrap();
    let model = dir.path().join("still.facegen");
    let out = crate::common::facegen(&["train", s(&data), "-o", s(&model)]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("warning: chen/soft_affection") && stderr.contains("no motion"),
        "{stderr}"
    );
    assert_eq!(stderr.matches("warning:").count(), 1, "{stderr}");
    let summary = json(&ok(&["train", s(&data), "-o", s(&model), "--json"]));
    let warnings = summary["warnings"].as_array().unwrap();
    assert_eq!(warnings.len(), 1, "{summary}");
    assert!(
        warnings[0]
            .as_str()
            .unwrap()
            .contains("chen/soft_affection")
    );
}

#[test]
fn sizes_beyond_the_machine_are_one_clear_error_not_an_abort() {
    let (dir, model) = (&demo().dir, &demo().model);
    let mix = ["--style", "alice=1", "--expression", "soft_affection=1"];
    let export = |size: &[&str], name: &str| {
        let out = dir.path().join(name);
        let mut args = vec!["export", s(model)];
        args.extend(mix);
        args.extend(size);
        args.extend(["-o", s(&out)]);
        (
            args.iter().map(|a| (*a).to_owned()).collect::<Vec<_>>(),
            out,
        )
    };
    for (size, name, needles) in [
        (
            &["--frames", "2000000000"][..],
            "frames.npy",
            &["2000000000 frames of", "of memory, more than the"][..],
        ),
        (
            &["--frames", "2000000000"],
            "frames_dir",
            &["2000000000 frames of", "more than the"],
        ),
        (
            &["--frames", "2000000000"],
            "frames.glb",
            &["2000000000 keyframes", "more than the"],
        ),
        // --seconds x --fps: 1e12 s at 30 fps.
        (
            &["--seconds", "1e12", "--fps", "30"],
            "seconds.npy",
            &["30000000000001 frames of", "more than the"],
        ),
        (
            &["--seconds", "1", "--fps", "1e30"],
            "fps.npy",
            &[
                "18446744073709551615 frames of",
                "than this machine can address",
            ],
        ),
    ] {
        let (args, out) = export(size, name);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let mut all = vec![name];
        all.extend(needles);
        fails(&args, &all);
        assert!(!out.exists(), "a refused export left {}", out.display());
    }
}

#[test]
fn a_memory_budget_below_the_coefficients_spills_them_and_trains_the_same_model() {
    let (data, model) = (&demo().data, &demo().model);
    let out_dir = tempfile::tempdir().unwrap();
    let spilled = out_dir.path().join("spilled.facegen");
    // The demo's coefficients are about 2 MB: a 1 MB budget spills them (more than half).
    let summary = json(&ok(&[
        "train",
        s(data),
        "-o",
        s(&spilled),
        "--memory",
        "1M",
        "--json",
    ]));
    assert_eq!(
        summary["spilled_to"],
        s(out_dir.path()),
        "the model's folder"
    );
    let in_memory = json(&ok(&["eval", s(model), s(data), "--json"]));
    let from_file = json(&ok(&["eval", s(&spilled), s(data), "--json"]));
    let rows = |v: &serde_json::Value| v["sequences"].as_array().unwrap().clone();
    assert_eq!(rows(&in_memory).len(), 9);
    for (a, b) in rows(&in_memory).iter().zip(&rows(&from_file)) {
        let (a, b) = (
            a["mean_error"].as_f64().unwrap(),
            b["mean_error"].as_f64().unwrap(),
        );
        assert!((a - b).abs() <= 1e-6 * a, "{a} in memory, {b} spilled");
    }
    // The spill file had no name: the model is all that is left.
    let left: Vec<_> = std::fs::read_dir(out_dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left, [std::ffi::OsString::from("spilled.facegen")]);
    // A default budget holds the demo in memory.
    let summary = json(&ok(&["train", s(data), "-o", s(&spilled), "--json"]));
    assert!(summary["spilled_to"].is_null(), "{}", summary["spilled_to"]);

    let missing = out_dir.path().join("no-such-folder");
    let other = out_dir.path().join("other.facegen");
    let args = ["train", s(data), "-o", s(&other), "--memory", "1M"];
    fails(
        &[&args[..], &["--spill-dir", s(&missing)]].concat(),
        &[s(&missing)],
    );
    assert!(!other.exists());
    fails(
        &["train", s(data), "-o", s(&other), "--memory", "8X"],
        &["unknown unit 'X'"],
    );
    fails(
        &["train", s(data), "-o", s(&other), "--memory", "0G"],
        &["not a size"],
    );
}
