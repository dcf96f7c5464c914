//! Errors of the dynamics core. Each one is a single line that names the offending item and says
//! what is allowed, because that line is what the CLI prints and what the UI shows inline.

use std::fmt;

use super::spec::{Quantity, QuantityKind, fmt_num};

#[derive(Clone, Debug, PartialEq)]
pub enum Error {
    /// A system name that is not one of the four.
    UnknownSystem { name: String, allowed: Vec<&'static str> },
    /// A state, input, parameter or setpoint name the system does not declare.
    UnknownName { kind: QuantityKind, system: &'static str, name: String, allowed: Vec<&'static str> },
    /// A value outside the declared range, or not finite.
    OutOfRange { kind: QuantityKind, system: &'static str, quantity: &'static Quantity, value: f64 },
    /// Text that should have been a number.
    Malformed { what: String, text: String, expected: String },
    /// An initial state that no motion of the system can reach (below the ground, say).
    ImpossibleState { system: &'static str, reason: String },
    /// LQR weights of the wrong length or sign.
    Weights(String),
    /// No stabilizing controller exists, or the Riccati solver could not find one.
    Control(String),
    /// The request does not apply to this system (LQR for the pendulum, say).
    Unsupported(String),
    /// A scenario file that cannot be read, or a key in it that is unknown or has a bad value.
    Scenario { key: String, message: String },
    /// The state became non-finite; the simulation stopped at its last good state.
    Diverged { system: &'static str, t: f64 },
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::UnknownSystem { name, allowed } => {
                write!(f, "unknown system '{name}'; expected one of: {}", allowed.join(", "))
            }
            Self::UnknownName { kind, system, name, allowed } => {
                let noun = kind.noun();
                if allowed.is_empty() {
                    write!(f, "unknown {noun} '{name}': '{system}' has no {noun}s")
                } else {
                    write!(
                        f,
                        "unknown {noun} '{name}' of '{system}'; expected one of: {}",
                        allowed.join(", ")
                    )
                }
            }
            Self::OutOfRange { kind, system, quantity, value } => {
                let what = if value.is_finite() { "" } else { "a finite number " };
                write!(
                    f,
                    "{} '{}' of '{system}' must be {what}in {}, got {}",
                    kind.noun(),
                    quantity.name,
                    quantity.range_text(),
                    fmt_num(*value)
                )
            }
            Self::Malformed { what, text, expected } => {
                write!(f, "{what}: expected {expected}, got '{text}'")
            }
            Self::ImpossibleState { system, reason } => {
                write!(f, "impossible initial state of '{system}': {reason}")
            }
            Self::Scenario { key, message } => {
                if key.is_empty() {
                    write!(f, "scenario: {message}")
                } else {
                    write!(f, "scenario key '{key}': {message}")
                }
            }
            Self::Weights(msg) | Self::Control(msg) | Self::Unsupported(msg) => f.write_str(msg),
            Self::Diverged { system, t } => write!(
                f,
                "the '{system}' simulation diverged at t = {} s (state became non-finite); \
                 stopped at the last good state — try a smaller step or the adaptive integrator",
                fmt_num(*t)
            ),
        }
    }
}

impl std::error::Error for Error {}

pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Parses a number the way users type them; `pi` is accepted (setpoints are often angles).
pub fn parse_number(what: &str, text: &str) -> Result<f64> {
    let t = text.trim();
    let v = match t {
        "pi" => std::f64::consts::PI,
        "-pi" => -std::f64::consts::PI,
        _ => t.parse::<f64>().map_err(|_| Error::Malformed {
            what: what.to_string(),
            text: text.to_string(),
            expected: "a number".into(),
        })?,
    };
    Ok(v)
}
