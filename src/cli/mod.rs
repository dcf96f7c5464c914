//! The headless command line: `systems`, `simulate`, `equilibrium`, `linearize`, `lqr`,
//! `snapshot`, `record`. Bad input exits with code 2 and one line on stderr.

pub mod args;
mod output;

use std::io::Write;
use std::process::ExitCode;

use clap::Parser;

pub use args::{Cli, Command};

use crate::dynamics::Error;

/// Exit code for bad input.
pub const EXIT_BAD_INPUT: u8 = 2;

/// A failure of a command: bad input (exit 2) or a failure while running (exit 1).
#[derive(Debug)]
pub enum Failure {
    BadInput(String),
    Runtime(String),
}

impl From<Error> for Failure {
    fn from(e: Error) -> Self {
        match e {
            Error::Diverged { .. } => Self::Runtime(e.to_string()),
            other => Self::BadInput(other.to_string()),
        }
    }
}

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
                    // One line, like every other bad-input message.
                    let text = e.render().to_string();
                    let line = text.lines().next().unwrap_or("bad arguments").trim_start_matches("error: ");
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
    let result = output::dispatch(command, &mut out);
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
    }
}
