//! Errors of the dynamics core. Each one is a single line that names the offending item and says
//! what is allowed, because that line is what the CLI prints and what the UI shows inline.
//! Settings that are not declared quantities carry a [`Field`], which each front end spells its
//! own way (`--u-max` on the command line, `control.u_max` in a scenario file, `u_max` in the UI).

use std::fmt;

use super::format::fmt_num;
use super::quantity::{Quantity, QuantityKind};

/// A setting of a run that is not a declared quantity of the system.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Field {
    /// The RK4 step, or the first trial step of Dormand–Prince [s].
    Dt,
    /// The relative tolerance of Dormand–Prince.
    Rtol,
    /// The absolute tolerance of Dormand–Prince.
    Atol,
    /// The input saturation `|u| <= u_max`.
    UMax,
    /// One part (`offset`, `amplitude`, `frequency`, `delay`) of an input's open-loop signal.
    Signal { system: &'static str, input: &'static str, part: &'static str },
    /// One part of a disturbance's signal.
    Disturbance { system: &'static str, coordinate: &'static str, part: &'static str },
    /// The impulse or the time of a kick.
    Kick { system: &'static str, coordinate: &'static str, part: &'static str },
    /// The controller's sample rate [Hz].
    SampleRate,
    /// The controller's delay in samples.
    Delay,
    /// The sensor noise's seed.
    Seed,
    /// The standard deviation of a state's sensor noise.
    Noise { state: &'static str },
    /// The Kalman filter's process noise on a state.
    ProcessNoise { state: &'static str },
    /// The Kalman filter's measurement noise on a state.
    MeasurementNoise { state: &'static str },
}

impl fmt::Display for Field {
    /// The neutral spelling, as the UI and messages without a front end say it.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Dt => f.write_str("dt"),
            Self::Rtol => f.write_str("rtol"),
            Self::Atol => f.write_str("atol"),
            Self::UMax => f.write_str("u_max"),
            Self::Signal { system, input, part } => write!(f, "{part} of input '{input}' of '{system}'"),
            Self::Disturbance { system, coordinate, part } => {
                write!(f, "{part} of the disturbance on '{coordinate}' of '{system}'")
            }
            Self::Kick { system, coordinate, part } => {
                write!(f, "{part} of the kick on '{coordinate}' of '{system}'")
            }
            Self::SampleRate => f.write_str("sample_rate"),
            Self::Delay => f.write_str("delay"),
            Self::Seed => f.write_str("seed"),
            Self::Noise { state } => write!(f, "noise on '{state}'"),
            Self::ProcessNoise { state } => write!(f, "process noise w on '{state}'"),
            Self::MeasurementNoise { state } => write!(f, "measurement noise v on '{state}'"),
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum Error {
    /// A system name that is not one of the four.
    UnknownSystem { name: String, allowed: Vec<&'static str> },
    /// A state, input, parameter or setpoint name the system does not declare.
    UnknownName { kind: QuantityKind, system: &'static str, name: String, allowed: Vec<&'static str> },
    /// A value outside the declared range, or not finite.
    OutOfRange { kind: QuantityKind, system: &'static str, quantity: &'static Quantity, value: f64 },
    /// A setting outside what is allowed: `requirement` completes "must be ...".
    Setting { field: Field, requirement: String, value: f64 },
    /// Text that should have been a number or a name.
    Malformed { what: String, text: String, expected: String },
    /// An initial state that no motion of the system can reach (below the ground, say).
    ImpossibleState { system: &'static str, reason: String },
    /// LQR weights of the wrong length or sign.
    Weights(String),
    /// No stabilizing controller exists, or the Riccati solver could not find one.
    Control(String),
    /// The request does not apply to this system (LQR for the pendulum, say).
    Unsupported(String),
    /// A scenario file that cannot be read, or a key in it that is unknown or has a bad value;
    /// `position` is the line and column (from 1), where known, and `file` the file's path
    /// when it came from one.
    Scenario { key: String, position: Option<(usize, usize)>, file: Option<String>, message: String },
    /// The run left its model's domain (see [`Breakdown`]); the simulation stopped at its last
    /// good state, at time `t` [s].
    Diverged {
        system: &'static str,
        t: f64,
        reason: Breakdown,
        /// Whether the run was of the linearization (then growth is what an unstable linear
        /// model does, not an integration failure).
        linear: bool,
        /// What the caller knows made it grow, where it knows (an unstable closed loop, see
        /// [`crate::dynamics::Setup::unstable_loop`]): said instead of the integrator hint.
        cause: Option<String>,
    },
    /// The fixed step is beyond RK4's stability limit for the fastest pole of the
    /// linearization: the run would blow up.
    Stiff { system: &'static str, closed_loop: bool, pole: (f64, f64), dt: f64, dt_max: f64 },
    /// The fastest pole holds even the adaptive integrator to steps so short that a simulated
    /// second takes more than [`MAX_STEPS_PER_SECOND`] of them: an explicit integrator is the
    /// wrong tool for it, and the run would take minutes.
    TooStiff { system: &'static str, closed_loop: bool, pole: (f64, f64), steps_per_second: f64 },
}

/// The most steps a simulated second may take before a setup counts as too stiff to run.
pub const MAX_STEPS_PER_SECOND: f64 = 1e6;

/// Why a run stopped by itself.
#[derive(Clone, Debug, PartialEq)]
pub enum Breakdown {
    /// A state became infinite or NaN.
    NonFinite,
    /// A state value went far outside its declared range.
    FarOutside { state: &'static str, value: f64, range: String },
    /// The model's own check failed (a body below the ground, say).
    Domain(String),
    /// More than `count` mode switches within `window` seconds of simulated time.
    Chatter { count: usize, window: f64 },
}

impl Error {
    /// A setting error: `field` must be `requirement`, got `value`.
    pub fn setting(field: Field, requirement: impl Into<String>, value: f64) -> Self {
        Self::Setting { field, requirement: requirement.into(), value }
    }
}

impl Error {
    /// A divergence with what made it grow (`cause`, where there is one), instead of the
    /// integrator hint; any other error as it is.
    pub fn because(self, cause: Option<String>) -> Self {
        match self {
            Self::Diverged { system, t, reason, linear, cause: None } => {
                Self::Diverged { system, t, reason, linear, cause }
            }
            other => other,
        }
    }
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
            Self::Setting { field, requirement, value } => {
                write!(f, "{field} must be {requirement}, got {}", fmt_num(*value))
            }
            Self::Malformed { what, text, expected } => {
                write!(f, "{what}: expected {expected}, got '{text}'")
            }
            Self::ImpossibleState { system, reason } => {
                write!(f, "impossible initial state of '{system}': {reason}")
            }
            Self::Scenario { key, position, file, message } => {
                if key.is_empty() {
                    write!(f, "scenario: {message}")?;
                } else {
                    write!(f, "scenario key '{key}': {message}")?;
                }
                match (file, position) {
                    (Some(file), Some((line, column))) => {
                        write!(f, " ({file}, line {line}, column {column})")
                    }
                    (Some(file), None) => write!(f, " (in {file})"),
                    (None, Some((line, column))) => write!(f, " (line {line}, column {column})"),
                    (None, None) => Ok(()),
                }
            }
            Self::Weights(msg) | Self::Control(msg) | Self::Unsupported(msg) => f.write_str(msg),
            Self::Diverged { system, t, reason, linear, cause } => {
                let t = fmt_num(*t);
                if *linear {
                    write!(f, "the linear model of '{system}' ")?;
                    match reason {
                        Breakdown::FarOutside { state, value, range } => write!(
                            f,
                            "grew out of range at t = {t} s ({state} = {} is far outside {range})",
                            fmt_num(*value)
                        )?,
                        _ => write!(f, "stopped at t = {t} s (its state became non-finite)")?,
                    }
                    return f.write_str(
                        "; an unstable linear model grows without bound (it has no floor or ground to stop it); \
                         stopped at its last good state",
                    );
                }
                match reason {
                    Breakdown::NonFinite => write!(
                        f,
                        "the '{system}' simulation diverged at t = {t} s (state became non-finite)"
                    )?,
                    Breakdown::FarOutside { state, value, range } => write!(
                        f,
                        "the '{system}' simulation diverged at t = {t} s ({state} = {} is far outside {range})",
                        fmt_num(*value)
                    )?,
                    Breakdown::Domain(what) => {
                        write!(f, "the '{system}' simulation left the model's domain at t = {t} s ({what})")?
                    }
                    Breakdown::Chatter { count, window } => write!(
                        f,
                        "the '{system}' simulation stopped at t = {t} s: events chatter (more than {count} mode \
                         switches within {} s)",
                        fmt_num(*window)
                    )?,
                }
                match cause {
                    Some(cause) => write!(f, "; stopped at the last good state — {cause}"),
                    None => f.write_str(
                        "; stopped at the last good state — try a smaller step or the adaptive integrator",
                    ),
                }
            }
            Self::TooStiff { system, closed_loop, pole, steps_per_second } => write!(
                f,
                "'{system}' is too stiff to simulate: the fastest {} pole is {} /s, which holds an \
                 explicit integrator to about {} steps a simulated second; {}change the parameters \
                 that make it so fast",
                if *closed_loop { "closed-loop" } else { "open-loop" },
                if pole.1 == 0.0 {
                    super::format::fmt_short(pole.0, 4)
                } else {
                    super::format::fmt_complex(pole.0, pole.1, 2)
                },
                super::format::fmt_short(*steps_per_second, 2),
                if *closed_loop { "lower the gains (a larger R) or " } else { "" }
            ),
            Self::Stiff { system, closed_loop, pole, dt, dt_max } => write!(
                f,
                "'{system}' is too stiff for this step: the fastest {} pole is {} /s, and RK4 needs \
                 dt < {} there (dt is {}): lower dt or use dopri5",
                if *closed_loop { "closed-loop" } else { "open-loop" },
                if pole.1 == 0.0 {
                    super::format::fmt_short(pole.0, 4)
                } else {
                    super::format::fmt_complex(pole.0, pole.1, 2)
                },
                super::format::fmt_duration(*dt_max),
                super::format::fmt_duration(*dt)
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
    // "-0" is zero: adding +0 turns -0 into +0 (and leaves every other value as it is), so a
    // box does not show "-0" back, nor a run carry a negative zero nobody meant.
    Ok(v + 0.0)
}

/// `a`, `a or b`, `a, b or c`: how a message lists the allowed spellings.
pub fn alternatives(names: &[&str]) -> String {
    match names {
        [] => String::new(),
        [one] => (*one).to_string(),
        [head @ .., last] => format!("{} or {last}", head.join(", ")),
    }
}

/// Parses one of a closed set of spellings (an enum's `FromStr`): the error says which were
/// allowed.
pub fn parse_choice<T: Copy>(what: &str, text: &str, choices: &[(T, &str)]) -> Result<T> {
    choices.iter().find(|(_, name)| *name == text).map(|(value, _)| *value).ok_or_else(|| {
        let names: Vec<&str> = choices.iter().map(|(_, n)| *n).collect();
        Error::Malformed { what: what.to_string(), text: text.to_string(), expected: alternatives(&names) }
    })
}

/// Declares an enum whose values have one spelling each: `ALL`, `as_str`, and the one
/// `Display` and `FromStr` that the CLI, scenario files, links and the UI share.
///
/// ```ignore
/// spelled_enum! {
///     /// Which integrator steps the simulation.
///     pub enum Method ("integrator") {
///         /// Fixed-step RK4.
///         #[default]
///         Rk4 = "rk4",
///         Dopri5 = "dopri5",
///     }
/// }
/// ```
macro_rules! spelled_enum {
    (
        $(#[$meta:meta])*
        pub enum $name:ident ($what:literal) {
            $( $(#[$vmeta:meta])* $variant:ident = $text:literal ),* $(,)?
        }
    ) => {
        $(#[$meta])*
        #[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
        pub enum $name {
            $( $(#[$vmeta])* $variant, )*
        }

        impl $name {
            /// Every value, in declaration order.
            pub const ALL: &'static [Self] = &[$( Self::$variant ),*];

            /// The one spelling of this value.
            pub fn as_str(self) -> &'static str {
                match self {
                    $( Self::$variant => $text, )*
                }
            }
        }

        impl std::fmt::Display for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.as_str())
            }
        }

        impl std::str::FromStr for $name {
            type Err = $crate::dynamics::error::Error;

            fn from_str(s: &str) -> $crate::dynamics::error::Result<Self> {
                $crate::dynamics::error::parse_choice($what, s, &[$( (Self::$variant, $text) ),*])
            }
        }
    };
}
pub(crate) use spelled_enum;
