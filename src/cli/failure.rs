//! How a command fails: bad input (exit 2) or a failure while running (exit 1), with the one
//! line the user sees. Settings are spelled as the flags that set them.

use crate::dynamics::{Error, Field};

/// Exit code for bad input.
pub const EXIT_BAD_INPUT: u8 = 2;

/// A failure of a command: bad input (exit 2) or a failure while running (exit 1).
#[derive(Debug)]
pub enum Failure {
    BadInput(String),
    Runtime(String),
    /// Whoever read the output went away (`| head`): nothing more to say.
    Closed,
}

/// A core error in the command line's words: a setting by the flag that sets it.
pub fn message(e: &Error) -> String {
    match e {
        Error::Setting { field, requirement, value } => {
            let flag = match field {
                Field::Dt => "--dt".to_string(),
                Field::Rtol => "--rtol".to_string(),
                Field::Atol => "--atol".to_string(),
                Field::UMax => "--u-max".to_string(),
                Field::SampleRate => "--sample-rate".to_string(),
                Field::Delay => "--delay".to_string(),
                Field::Seed => "--seed".to_string(),
                Field::Noise { state } => format!("--noise {state}"),
                other => other.to_string(),
            };
            format!("{flag} must be {requirement}, got {}", crate::dynamics::format::fmt_num(*value))
        }
        other => other.to_string(),
    }
}

impl From<Error> for Failure {
    fn from(e: Error) -> Self {
        match e {
            Error::Diverged { .. } => Self::Runtime(message(&e)),
            other => Self::BadInput(message(&other)),
        }
    }
}

/// Checks before any work that `--out` can be a file: not a directory, and in a directory that
/// exists (a long map or recording should not fail at its end for a mistyped path). Bad input.
pub fn check_out_file(path: &std::path::Path) -> Result<(), Failure> {
    if path.is_dir() {
        return Err(Failure::BadInput(format!("--out '{}' is a directory; name a file", path.display())));
    }
    match path.parent().filter(|p| !p.as_os_str().is_empty()) {
        Some(dir) if !dir.is_dir() => Err(Failure::BadInput(format!(
            "--out '{}': there is no directory '{}'",
            path.display(),
            dir.display()
        ))),
        _ => Ok(()),
    }
}
