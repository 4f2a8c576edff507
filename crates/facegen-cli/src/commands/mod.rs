//! One module per subcommand: each turns its arguments into core calls.

mod add_person;
mod analyze;
mod crossval;
mod demo;
mod eval;
mod export;
mod info;
mod plot;
mod rig;
mod train;
mod view;

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use facegen_core::{Dataset, Model, Units};
use serde_json::{Value, json};

use crate::cli::{Command, GltfArgs};
use facegen_core::read::{DatasetFiles, GltfOptions, ReadReport};

pub fn run(command: Command) -> Result<()> {
    match command {
        Command::Train(args) => train::run(&args),
        Command::Info(args) => info::run(&args),
        Command::Eval(args) => eval::run(&args),
        Command::Export(args) => export::run(&args),
        Command::Demo(args) => demo::run(&args),
        Command::DemoData(args) => demo::write_data(&args),
        Command::View(args) => view::run(&args),
        Command::Analyze(args) => analyze::run(&args),
        Command::AddPerson(args) => add_person::run(&args),
        Command::Crossval(args) => crossval::run(&args),
        Command::Plot(args) => plot::run(&args),
    }
}

/// Reads a model file with the path in the error.
pub fn load_model(path: &Path) -> Result<Model> {
    Model::load(path).with_context(|| format!("cannot load model {}", path.display()))
}

/// Reads a dataset folder with the path in the error.
pub fn read_dataset(path: &Path) -> Result<Dataset> {
    facegen_core::read::read_dataset(path)
        .with_context(|| format!("cannot read dataset {}", path.display()))
}

/// Opens a dataset folder (headers only, frames read when asked: what `train` streams) with
/// glTF takes read as `--animation` / `--no-weld` say, and what reading them found.
pub fn open_dataset_gltf(path: &Path, gltf: &GltfArgs) -> Result<(DatasetFiles, ReadReport)> {
    let options = GltfOptions {
        weld: !gltf.no_weld,
        animations: gltf.animations.clone(),
    };
    DatasetFiles::open_with(path, &options)
        .with_context(|| format!("cannot read dataset {}", path.display()))
}

/// `glTF takes: animations 'KeyAction' (weights) + 'HeadAction'; 44576 vertices welded to 11248
/// (6 takes)`, one line per distinct description.
pub fn gltf_summary(report: &ReadReport) -> Vec<String> {
    let mut lines: Vec<(String, usize)> = Vec::new();
    for (_, import) in &report.gltf {
        let text = import.describe();
        match lines.iter_mut().find(|(t, _)| *t == text) {
            Some((_, n)) => *n += 1,
            None => lines.push((text, 1)),
        }
    }
    lines
        .into_iter()
        .map(|(text, n)| {
            let takes = if n == 1 { "take" } else { "takes" };
            format!("glTF: {text} ({n} {takes})")
        })
        .collect()
}

/// Reads a dataset folder and gives it the units of `--units` (an error when its dataset.toml
/// names others).
pub fn read_dataset_in(path: &Path, units: Option<Units>) -> Result<Dataset> {
    with_units(read_dataset(path)?, path, units)
}

/// `data` with the units of `--units` (an error when its dataset.toml named others).
pub fn with_units(data: Dataset, path: &Path, units: Option<Units>) -> Result<Dataset> {
    match units {
        None => Ok(data),
        Some(u) => data
            .with_units(u)
            .with_context(|| format!("--units {u} for dataset {}", path.display())),
    }
}

/// How a table headline names the units of its errors: `cm; in brackets, mm` or `data units`.
pub fn units_heading(units: Option<Units>) -> String {
    match units {
        None => "data units".to_owned(),
        Some(Units::Millimetres) => "mm".to_owned(),
        Some(u) => format!("{u}, and mm"),
    }
}

/// A length in millimetres for JSON (`null` when the units are unknown).
pub fn mm_json(value: f64, units: Option<Units>) -> Value {
    units.map_or(Value::Null, |u| json!(value * u.millimetres_per_unit()))
}

/// The units for JSON: `"m"`, `"cm"`, `"mm"` or `null`.
pub fn units_json(units: Option<Units>) -> Value {
    units.map_or(Value::Null, |u| json!(u.symbol()))
}

/// `30 fps (6 sequences), 60 fps (3 sequences)`, rates in order of first appearance; sequences
/// without a stated rate are `no stated fps (N)`.
pub fn rates_summary(rates: impl Iterator<Item = Option<f32>>) -> String {
    let mut counts: Vec<(Option<f32>, usize)> = Vec::new();
    for r in rates {
        match counts.iter_mut().find(|(x, _)| *x == r) {
            Some((_, n)) => *n += 1,
            None => counts.push((r, 1)),
        }
    }
    counts
        .iter()
        .map(|(r, n)| {
            let what = if *n == 1 { "sequence" } else { "sequences" };
            match r {
                Some(f) => format!("{f} fps ({n} {what})"),
                None => format!("no stated fps ({n} {what})"),
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// The built-in demo data shipped in the repository's `assets/demo`.
pub fn demo_data_dir() -> PathBuf {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/demo");
    dir.canonicalize().unwrap_or(dir)
}

/// Prints a value as pretty JSON on stdout.
pub fn print_json(value: &serde_json::Value) -> Result<()> {
    println!("{}", serde_json::to_string_pretty(value)?);
    Ok(())
}
