//! `facegen demo`: the main job on the built-in data. `facegen demo-data`: regenerate that data
//! (the generator is the `facegen-demo` crate).

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use facegen_core::export::{ExportOptions, Format};
use facegen_core::{Mix, Model, Synthesis, TrainConfig};
use facegen_demo::capture::{Capture, CaptureConfig, CaptureRig, Take};
use facegen_demo::{DemoConfig, demo_dataset};
use indicatif::{ProgressBar, ProgressStyle};

use crate::cli::{DemoArgs, DemoDataArgs};

/// Named weights, as `--expression` takes them.
type Weights = Vec<(String, f32)>;

pub fn run(args: &DemoArgs) -> Result<()> {
    let dataset = match &args.data {
        Some(dir) => super::read_dataset(dir)?,
        None if super::demo_data_dir().exists() => super::read_dataset(&super::demo_data_dir())?,
        // An installed binary far from its repository: the same data, built in memory.
        None => demo_dataset(&DemoConfig::default()),
    };
    println!(
        "demo data {}: {}",
        dataset.root.display(),
        dataset.summary()
    );
    let (model, report) = super::train::train_with_bar(&dataset, &TrainConfig::default())?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let model_path = args.out.join("demo.facegen");
    model
        .save(&model_path)
        .with_context(|| format!("cannot write {}", model_path.display()))?;
    for warning in &report.warnings {
        eprintln!("warning: {warning}");
    }
    let worst = report
        .sequences
        .iter()
        .map(|s| s.error.mean)
        .fold(0.0, f64::max);
    println!(
        "trained: {} sequences, mean reconstruction error at most {worst:.4} cm; model {}",
        report.sequences.len(),
        model_path.display()
    );

    let (glb, [first, last]) = export_sequences(&model, &args.out)?;
    println!("done: outputs in {}", args.out.display());
    print_next_steps(&model, &model_path, &glb, [first.as_str(), last.as_str()]);
    super::view::after_demo(model);
    Ok(())
}

/// Fig. 5 and 6 of the paper on the demo model: one person's smile types, mixes between them
/// and a transition, as obj frames in `out`, the transition also as one glb. Returns the glb's
/// path and the two expression types used.
fn export_sequences(model: &Model, out: &Path) -> Result<(PathBuf, [String; 2])> {
    // Fig. 5 of the paper: one person's smile types and mixes between them, plus a transition
    // within one cycle (Fig. 6).
    let person = &model.persons()[0];
    let exprs = model.expressions();
    // The paper's pair where the data has it, else the first and last types.
    let pick = |name: &str, fallback: usize| {
        exprs
            .iter()
            .find(|e| *e == name)
            .unwrap_or(&exprs[fallback])
    };
    let (first, last) = (
        pick("soft_affection", 0),
        pick("devious_smirk", exprs.len() - 1),
    );
    let one = |name: &str| vec![(name.to_owned(), 1.0_f32)];
    // (output name, expression weights, expression weights at the end of a transition)
    let mixes: Vec<(String, Weights, Option<Weights>)> = vec![
        (format!("{person}_{first}"), one(first), None),
        (
            format!("{person}_75_25"),
            vec![(first.clone(), 0.75), (last.clone(), 0.25)],
            None,
        ),
        (
            format!("{person}_25_75"),
            vec![(first.clone(), 0.25), (last.clone(), 0.75)],
            None,
        ),
        (format!("{person}_{last}"), one(last), None),
        (
            format!("{person}_{first}_to_{last}"),
            one(first),
            Some(one(last)),
        ),
    ];
    let mut transition = None;
    for (name, expression, to) in mixes {
        let from = Mix::from_names(model, &one(person), &expression, None)?;
        let to = to
            .map(|t| Mix::from_names(model, &one(person), &t, None))
            .transpose()?;
        let frames = model.default_frames(&from);
        let request = Synthesis {
            from,
            to,
            frames,
            timing: None,
            head_motion: true,
        };
        let out = out.join(&name);
        let options = ExportOptions {
            format: Some(Format::ObjFrames),
            ..ExportOptions::default()
        };
        facegen_core::export::write(&out, model, &request, &options)
            .with_context(|| format!("cannot write {}", out.display()))?;
        println!("  {name}: {frames} obj frames in {}", out.display());
        if request.to.is_some() {
            transition = Some((name, request));
        }
    }
    // The transition once more as one file for any glTF viewer: a mesh with morph targets and
    // an animation of their weights and of the head.
    let (name, request) = transition.context("the demo's mixes include a transition")?;
    let glb = out.join(format!("{name}.glb"));
    let options = ExportOptions {
        format: Some(Format::Glb),
        fps: model.default_fps(&request.from),
        ..ExportOptions::default()
    };
    let summary = facegen_core::export::write(&glb, model, &request, &options)
        .with_context(|| format!("cannot write {}", glb.display()))?;
    let targets = summary.gltf.map_or(0, |g| g.file.targets);
    println!(
        "  {name}.glb: {} keyframes, {targets} morph targets (one file for glTF viewers) in {}",
        summary.frames,
        glb.display()
    );
    Ok((glb, [first.clone(), last.clone()]))
}

/// The commands to go on with, as the user can type them in this shell: `cargo run` in the
/// repository this binary was built from (with `--manifest-path` from outside it), or the
/// binary's own name when that checkout is gone (an installed binary).
fn print_next_steps(model: &Model, model_path: &Path, glb: &Path, [first, last]: [&str; 2]) {
    let crate_dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let checkout = crate_dir.join("Cargo.toml").is_file();
    let cwd = std::env::current_dir().unwrap_or_default();
    let root = crate_dir
        .parent()
        .and_then(Path::parent)
        .unwrap_or(crate_dir);
    let facegen = if !checkout {
        "facegen".to_owned()
    } else if cwd.starts_with(root) {
        "cargo run --release -p facegen-cli --".to_owned()
    } else {
        format!(
            "cargo run --release --manifest-path {} -p facegen-cli --",
            shell_word(&root.join("Cargo.toml"))
        )
    };
    let persons = model.persons();
    let style = match persons {
        [a, b, ..] => format!("{a}=0.5,{b}=0.5"),
        _ => format!("{}=1", persons[0]),
    };
    let model_arg = shell_word(model_path);
    println!("next:");
    println!("  view the model live:    {facegen} view {model_arg}");
    println!(
        "  export another mix:     {facegen} export {model_arg} --style {style} --expression {first}=1 --to-expression {last}=1 -o {}",
        shell_word(&glb.with_file_name("mix.glb"))
    );
    println!(
        "  open in a glTF viewer:  {} (Blender, the three.js editor, any glTF 2.0 viewer)",
        shell_word(glb)
    );
    if checkout {
        let install = match crate_dir.strip_prefix(&cwd) {
            Ok(rel) if rel.as_os_str().is_empty() => PathBuf::from("."),
            Ok(rel) => rel.to_path_buf(),
            Err(_) => crate_dir.to_path_buf(),
        };
        println!(
            "  install the binary:     cargo install --path {}   (then `facegen view ...`)",
            shell_word(&install)
        );
    }
}

/// A path as one shell word: as it is when it has no characters the shell treats specially,
/// else in single quotes.
fn shell_word(path: &Path) -> String {
    let text = path.display().to_string();
    let plain = |c: char| c.is_ascii_alphanumeric() || "/._-+:=,@%".contains(c);
    if !text.is_empty() && text.chars().all(plain) {
        text
    } else {
        format!("'{}'", text.replace('\'', "'\\''"))
    }
}

pub fn write_data(args: &DemoDataArgs) -> Result<()> {
    if let Some(rig) = &args.rig {
        return write_capture(rig, args);
    }
    let rig_only = [
        ("--persons", args.persons.is_some()),
        ("--expressions", args.expressions.is_some()),
        ("--seconds", args.seconds.is_some()),
        ("--fps", args.fps.is_some()),
        ("--threads", args.threads.is_some()),
        ("--dry-run", args.dry_run),
    ];
    if let Some((flag, _)) = rig_only.iter().find(|(_, given)| *given) {
        bail!(
            "{flag} needs --rig (an ICT-FaceKit folder to bake capture-like data from); the \
             built-in demo data is fixed at 3 persons x 3 smile types, 30 fps"
        );
    }
    let defaults = DemoConfig::default();
    let config = DemoConfig {
        noise_cm: args.noise.unwrap_or(defaults.noise_cm),
        seed: args.seed.unwrap_or(defaults.seed),
    };
    let dataset = demo_dataset(&config);
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let first = &dataset.sequences[0].frames;
    facegen_core::export::write_topology_obj(
        &args.out.join("topology.obj"),
        &dataset.topology,
        first.frame(0),
    )?;
    for s in &dataset.sequences {
        let dir = args.out.join(&s.person);
        std::fs::create_dir_all(&dir)
            .with_context(|| format!("cannot create {}", dir.display()))?;
        facegen_core::export::write_npy(&dir.join(format!("{}.npy", s.expression)), &s.frames)?;
    }
    println!("wrote {} ({})", args.out.display(), dataset.summary());
    Ok(())
}

/// `demo-data --rig`: capture-like data from the ICT-FaceKit rig (`facegen_demo::capture`).
fn write_capture(rig: &Path, args: &DemoDataArgs) -> Result<()> {
    let defaults = CaptureConfig::default();
    let config = CaptureConfig {
        persons: args.persons.unwrap_or(defaults.persons),
        expressions: args.expressions.unwrap_or(defaults.expressions),
        seconds: args.seconds.unwrap_or(defaults.seconds),
        fps: args.fps.unwrap_or(defaults.fps),
        seed: args.seed.unwrap_or(defaults.seed),
        noise_cm: args.noise.unwrap_or(defaults.noise_cm),
        threads: args.threads.unwrap_or(defaults.threads),
    };
    let rig =
        CaptureRig::read(rig).with_context(|| format!("cannot read the rig {}", rig.display()))?;
    let capture = Capture::new(rig, config)?;
    let takes = capture.takes().len();
    let frames = capture.total_frames();
    let payload = capture.payload_bytes();
    println!(
        "{} persons x {} types: {takes} takes, {frames} frames, {} of float32 positions ({payload} bytes)",
        capture.config().persons,
        capture.config().expressions,
        gigabytes(payload),
    );
    if args.dry_run {
        return Ok(());
    }
    let bar = ProgressBar::new(takes as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} {msg:<28} [{bar:30}] {pos}/{len} {elapsed} (eta {eta})",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    // Where the bar is hidden (stderr is no terminal: a log), a line every 5% instead.
    let step = (takes / 20).max(1) as u64;
    let started = Instant::now();
    let progress = |take: &Take| {
        bar.set_message(take.path.display().to_string());
        bar.inc(1);
        let done = bar.position();
        if bar.is_hidden() && (done.is_multiple_of(step) || done == takes as u64) {
            eprintln!(
                "  {done}/{takes} takes ({}) after {:.1} s",
                take.path.display(),
                started.elapsed().as_secs_f64()
            );
        }
    };
    let written = capture.write(&args.out, &progress);
    bar.finish_and_clear();
    let summary = written.with_context(|| format!("cannot write {}", args.out.display()))?;
    let secs = started.elapsed().as_secs_f64();
    println!(
        "wrote {}: {} takes, {} frames, {} bytes ({}) in {secs:.1} s: {:.3} GB/s",
        args.out.display(),
        summary.takes,
        summary.frames,
        summary.bytes,
        gigabytes(summary.bytes),
        summary.bytes as f64 / 1e9 / secs.max(1e-9),
    );
    Ok(())
}

/// Bytes as decimal gigabytes, `24.31 GB`.
fn gigabytes(bytes: u64) -> String {
    format!("{:.2} GB", bytes as f64 / 1e9)
}
