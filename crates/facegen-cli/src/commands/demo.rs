//! `facegen demo`: the main job on the built-in data. `facegen demo-data`: regenerate that data.

use anyhow::{Context, Result};
use facegen_core::{Mix, Synthesis, TrainConfig};
use facegen_demo::{DemoConfig, demo_dataset};

use crate::cli::{DemoArgs, DemoDataArgs, FormatArg};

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
    for (name, expression, to) in mixes {
        let from = Mix::from_names(&model, &one(person), &expression, None)?;
        let to = to
            .map(|t| Mix::from_names(&model, &one(person), &t, None))
            .transpose()?;
        let frames = model.default_frames(&from);
        let request = Synthesis {
            from,
            to,
            frames,
            timing: None,
            head_motion: true,
        };
        let seq = model.synthesize(&request)?;
        let out = args.out.join(&name);
        super::export::write(&model, &seq, FormatArg::Obj, &out)?;
        println!("  {name}: {frames} obj frames in {}", out.display());
    }
    println!("done: outputs in {}", args.out.display());
    super::view::after_demo(model, &model_path);
    Ok(())
}

pub fn write_data(args: &DemoDataArgs) -> Result<()> {
    let dataset = demo_dataset(&DemoConfig::default());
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
