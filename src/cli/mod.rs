//! The headless command line: `systems`, `simulate`, `equilibrium`, `linearize`, `lqr`,
//! `snapshot`, `record`. Bad input exits with code 2 and one line on stderr.

pub mod args;
mod commands;
mod failure;
mod render;

use std::io::Write;
use std::process::ExitCode;

use clap::Parser;

pub use args::{Cli, Command};
pub use failure::{EXIT_BAD_INPUT, Failure};

/// Parses the arguments; with no subcommand returns `None` (the caller opens the window).
pub fn parse() -> Result<Option<Command>, ExitCode> {
    match Cli::try_parse() {
        Ok(cli) => Ok(cli.command),
        Err(e) => {
            use clap::error::ErrorKind;
            match e.kind() {
                ErrorKind::DisplayHelp
                | ErrorKind::DisplayVersion
                | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
                    let _ = e.print();
                    Err(ExitCode::SUCCESS)
                }
                _ => {
                    // One line, like every other bad-input message: clap's first paragraph
                    // (the problem, and the possible values where it lists them).
                    let text = e.render().to_string();
                    let first: Vec<&str> =
                        text.lines().take_while(|l| !l.trim().is_empty()).map(str::trim).collect();
                    let line = first.join(" ");
                    let line = line.trim_start_matches("error: ");
                    let line = if line.is_empty() { "bad arguments" } else { line };
                    eprintln!("error: {line} (see --help)");
                    Err(ExitCode::from(EXIT_BAD_INPUT))
                }
            }
        }
    }
}

/// Runs one command and maps failures to exit codes.
pub fn run(command: Command) -> ExitCode {
    let mut out = std::io::stdout().lock();
    let result = commands::dispatch(command, &mut out);
    let _ = out.flush();
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::BadInput(msg)) => {
            eprintln!("error: {msg}");
            ExitCode::from(EXIT_BAD_INPUT)
        }
        Err(Failure::Runtime(msg)) => {
            eprintln!("error: {msg}");
            ExitCode::FAILURE
        }
        Err(Failure::Closed) => ExitCode::SUCCESS,
    }
}
