//! One module per subcommand: each turns its arguments into core calls.

mod add_person;
mod analyze;
mod crossval;
mod demo;
mod eval;
mod export;
mod info;
mod plot;
mod train;
mod view;

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use facegen_core::{Dataset, Model};

use crate::cli::Command;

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
