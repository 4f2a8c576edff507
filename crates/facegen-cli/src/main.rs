//! `facegen`: train expression models from tracked face sequences, synthesize and export new
//! ones, view them live, analyze new performances. Run `facegen --help`.

mod cli;
mod commands;
mod weights;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let cli = cli::Cli::parse();
    match commands::run(cli.command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("Error: {err:#}");
            ExitCode::FAILURE
        }
    }
}
