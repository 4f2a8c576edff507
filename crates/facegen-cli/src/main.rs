//! `facegen`: train expression models from tracked face sequences, synthesize and export new
//! ones, view them live, analyze new performances. Run `facegen --help`.

mod cli;
mod commands;
mod mix;

use std::process::ExitCode;

use clap::Parser as _;
use clap::error::ErrorKind;

fn main() -> ExitCode {
    quiet_broken_pipe();
    let cli = match cli::Cli::try_parse() {
        Ok(cli) => cli,
        Err(err) => return usage_error(&err),
    };
    match commands::run(cli.command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("Error: {err:#}");
            ExitCode::FAILURE
        }
    }
}

/// clap's errors as clap prints them (and `--help` / `--version`), except a malformed option
/// value (`--style alice`, `--frames x`): that is one `Error:` line naming the option, the bad
/// value and what is wrong with it, like every other error of the command.
fn usage_error(err: &clap::Error) -> ExitCode {
    if err.kind() != ErrorKind::ValueValidation {
        err.exit();
    }
    let text = err.render().to_string();
    let line = text.lines().next().unwrap_or_default();
    eprintln!("Error: {}", line.strip_prefix("error: ").unwrap_or(line));
    ExitCode::from(u8::try_from(err.exit_code()).unwrap_or(2))
}

/// `facegen info ... | head` closes stdout early; `println!` then panics. Exit quietly instead,
/// with the status a SIGPIPE would give, like other command-line tools.
fn quiet_broken_pipe() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let message = info
            .payload()
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| info.payload().downcast_ref::<&str>().copied())
            .unwrap_or("");
        if message.contains("failed printing to stdout") && message.contains("Broken pipe") {
            std::process::exit(141);
        }
        default(info);
    }));
}
