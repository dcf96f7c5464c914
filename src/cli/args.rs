//! Flags. Values are taken as text and parsed by the core, so every malformed or out-of-range
//! value gets the same one-line message that names it.

use std::path::PathBuf;

use clap::builder::{PossibleValuesParser, TypedValueParser};
use clap::{Args, Parser, Subcommand, ValueEnum};

use crate::dynamics::control::{Disturbance, Kick, MAX_KICK, MAX_KICK_TIME, Signal};
use crate::dynamics::error::parse_number;
use crate::dynamics::spec::lookup;
use crate::dynamics::{
    ControlMode, Error, GainDesign, Method, ModelKind, ObserverKind, QuantityKind, Result, Setup, SystemKind,
};

/// A flag that takes one of an enum's spellings: `--help` lists them, and the enum's own
/// `FromStr` (the one scenario files and the page use) reads them.
fn choice<T>(names: impl IntoIterator<Item = &'static str>) -> impl TypedValueParser<Value = T>
where
    T: std::str::FromStr<Err = Error> + Clone + Send + Sync + 'static,
{
    PossibleValuesParser::new(names.into_iter().collect::<Vec<_>>()).try_map(|s| s.parse::<T>())
}

const EXAMPLES: &str = "\
Systems: pulleys, pendulum, drone, robot (`lagrange-lab systems` lists their quantities and units).

Examples:
  lagrange-lab simulate robot --control lqr --t-end 5 --every 0.1
  lagrange-lab simulate drone --input V=14 --t-end 2 --format csv --energy
  lagrange-lab simulate pendulum --set l=2 --init theta=0.3 --integrator dopri5 --t-end 10
  lagrange-lab equilibrium drone --setpoint x_m=2
  lagrange-lab lqr robot --q 1,100,1,10 --r 1
  lagrange-lab lqr robot --locus q2=1:10000:41
  lagrange-lab linearize robot --format matlab
  lagrange-lab simulate robot --control lqr --init theta2=0.3 --u-max 5 --model linear --t-end 3
  lagrange-lab response robot --control lqr --init theta1=-1 --init theta2=0 --t-end 20
  lagrange-lab simulate robot --control lqr --sample-rate 50 --delay 1 --noise theta2=0.002 --seed 7 --t-end 5
  lagrange-lab simulate robot --control lqr --measure theta1,theta2 --observer kalman --t-end 5
  lagrange-lab simulate robot --control lqr --disturbance theta2:step:amplitude=-3,delay=1 --t-end 4
  lagrange-lab dlqr robot --sample-rate 100
  lagrange-lab lqe robot --measure theta1,theta2 --v 1e-4,1e-4 --sample-rate 100
  lagrange-lab roa robot --control lqr --u-max 5 --x theta2=-0.6:0.6:121 --y theta2_dot=0:0:1 --refine
  lagrange-lab snapshot robot --control lqr --t 1.5 --out robot.png
  lagrange-lab record pendulum --duration 4 --fps 25 --out pendulum.gif";

#[derive(Parser, Debug)]
#[command(
    name = "lagrange-lab",
    version,
    about = "Four Lagrangian-mechanics systems: simulate, analyse, control, render.\nWith no command, opens the interactive window.",
    after_help = EXAMPLES
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// List the systems with their states, inputs and parameters.
    Systems {
        #[arg(long, value_enum, default_value_t = SystemsFormat::Text)]
        format: SystemsFormat,
    },
    /// Simulate a system and print samples of its trajectory.
    Simulate(SimulateArgs),
    /// Print the equilibrium picked by the setpoint.
    Equilibrium(AnalysisArgs),
    /// Print the linearization (A, B, C, D, eigenvalues) about the equilibrium.
    Linearize(LinearizeArgs),
    /// Design an LQR controller about the equilibrium.
    Lqr(LqrArgs),
    /// Discrete LQR for the zero-order-hold model at a sample rate: Ad, Bd, K and the
    /// closed-loop eigenvalues (discrete Riccati equation).
    Dlqr(DlqrArgs),
    /// Steady-state Kalman filter from the measured states: C, the gain L, observability and
    /// the estimator's eigenvalues (continuous, or discrete with --sample-rate).
    Lqe(LqeArgs),
    /// Step-response metrics of the setpoint's state, for the nonlinear model and its
    /// linearization: rise time, overshoot, settling time, peak input.
    Response(ResponseArgs),
    /// Region of attraction: from which starts over two state coordinates the controller
    /// recovers (within a tolerance of the equilibrium at the horizon, never fallen).
    Roa(RoaArgs),
    /// Simulate to a time and render that frame to a PNG, offscreen.
    Snapshot(SnapshotArgs),
    /// Simulate and render an animation (GIF, APNG or a numbered PNG sequence), offscreen.
    Record(RecordArgs),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum SystemsFormat {
    Json,
    Text,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum SimulateFormat {
    Json,
    Csv,
}

/// The system and its parameters, as every command takes them.
#[derive(Args, Debug, Clone)]
pub struct SystemArgs {
    /// The system: pulleys, pendulum, drone or robot (optional with --scenario).
    #[arg(value_name = "SYSTEM", value_parser = PossibleValuesParser::new(SystemKind::ALL.map(SystemKind::name)))]
    pub system: Option<String>,
    /// A scenario file (TOML); flags override it.
    #[arg(long, value_name = "FILE", allow_hyphen_values = true)]
    pub scenario: Option<PathBuf>,
    /// Set a parameter.
    #[arg(long = "set", value_name = "NAME=VALUE", allow_hyphen_values = true)]
    pub set: Vec<String>,
    /// Pick the equilibrium (pulleys x, drone x_m, robot theta1).
    #[arg(long, value_name = "NAME=VALUE", allow_hyphen_values = true)]
    pub setpoint: Vec<String>,
}

#[derive(Args, Debug, Clone)]
pub struct AnalysisArgs {
    #[command(flatten)]
    pub system: SystemArgs,
    /// Output format (JSON is the one there is).
    #[arg(long, value_parser = ["json"], default_value = "json")]
    pub format: String,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum MatrixOutput {
    /// Everything: matrices, equilibrium, modes, verdicts.
    Json,
    /// `A = [...]; B = [...]; ...` (every digit)
    Matlab,
    /// `A = np.array([...])`, ... (every digit)
    Numpy,
    /// `A = \begin{bmatrix} ... \end{bmatrix}`, ... (six digits)
    Latex,
}

impl MatrixOutput {
    /// The source format, `None` for JSON.
    pub fn source(self) -> Option<crate::dynamics::MatrixFormat> {
        use crate::dynamics::MatrixFormat;
        match self {
            Self::Json => None,
            Self::Matlab => Some(MatrixFormat::Matlab),
            Self::Numpy => Some(MatrixFormat::NumPy),
            Self::Latex => Some(MatrixFormat::Latex),
        }
    }
}

#[derive(Args, Debug, Clone)]
pub struct LinearizeArgs {
    #[command(flatten)]
    pub system: SystemArgs,
    /// Output format: JSON, or the matrices as MATLAB, NumPy or LaTeX source.
    #[arg(long, value_enum, default_value_t = MatrixOutput::Json)]
    pub format: MatrixOutput,
}

#[derive(Args, Debug, Clone)]
pub struct LqrArgs {
    #[command(flatten)]
    pub system: SystemArgs,
    /// Diagonal state weights, in state order (default: the system's).
    #[arg(long, value_name = "W,W,...", allow_hyphen_values = true)]
    pub q: Option<String>,
    /// Diagonal input weights, in input order (default: the system's).
    #[arg(long, value_name = "W,...", allow_hyphen_values = true)]
    pub r: Option<String>,
    /// Root locus: sweep one weight (q1..qn, r1..rm) over N log-spaced values from MIN to MAX
    /// and print the closed-loop eigenvalues at each.
    #[arg(long, value_name = "WEIGHT=MIN:MAX:N", allow_hyphen_values = true)]
    pub locus: Option<String>,
    /// Output format: JSON (the locus only there), or A, B, Q, R, the gain K and the Riccati
    /// solution P as MATLAB, NumPy or LaTeX source.
    #[arg(long, value_enum, default_value_t = MatrixOutput::Json)]
    pub format: MatrixOutput,
}

#[derive(Args, Debug, Clone)]
pub struct DlqrArgs {
    #[command(flatten)]
    pub system: SystemArgs,
    /// Diagonal state weights, in state order (default: the system's).
    #[arg(long, value_name = "W,W,...", allow_hyphen_values = true)]
    pub q: Option<String>,
    /// Diagonal input weights, in input order (default: the system's).
    #[arg(long, value_name = "W,...", allow_hyphen_values = true)]
    pub r: Option<String>,
    /// The controller's sample rate [Hz].
    #[arg(long = "sample-rate", value_name = "HZ", allow_hyphen_values = true, required = true)]
    pub sample_rate: String,
    /// Output format: JSON, or Ad, Bd, Q, R, K and P as MATLAB, NumPy or LaTeX source.
    #[arg(long, value_enum, default_value_t = MatrixOutput::Json)]
    pub format: MatrixOutput,
}

#[derive(Args, Debug, Clone)]
pub struct LqeArgs {
    #[command(flatten)]
    pub system: SystemArgs,
    /// The measured states, by name.
    #[arg(long, value_name = "NAME,NAME,...", allow_hyphen_values = true, required = true)]
    pub measure: String,
    /// Process noise covariance diag(w) on the state equations, one per state (default 1e-6).
    #[arg(long, value_name = "W,W,...", allow_hyphen_values = true)]
    pub w: Option<String>,
    /// Measurement noise covariance diag(v), one per measured state in --measure order
    /// (default 1e-6).
    #[arg(long, value_name = "V,...", allow_hyphen_values = true)]
    pub v: Option<String>,
    /// Discrete filter at this rate [Hz] (w and v then per sample); continuous without it.
    #[arg(long = "sample-rate", value_name = "HZ", allow_hyphen_values = true)]
    pub sample_rate: Option<String>,
    /// Output format: JSON, or A (Ad with a sample rate), C, W, V, the gain L and P as MATLAB,
    /// NumPy or LaTeX source.
    #[arg(long, value_enum, default_value_t = MatrixOutput::Json)]
    pub format: MatrixOutput,
}

/// How the controller meets the plant: sampling, sensors, observer, design parameters.
#[derive(Args, Debug, Clone, Default)]
pub struct SamplingArgs {
    /// Run the controller at this rate [Hz] with zero-order hold (continuous without it).
    #[arg(long = "sample-rate", value_name = "HZ", allow_hyphen_values = true)]
    pub sample_rate: Option<String>,
    /// Apply each computed input this many whole samples late.
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    pub delay: Option<String>,
    /// With --sample-rate and LQR: the continuous gain at the sample rate, or the discrete
    /// design (DARE) for that rate.
    #[arg(long = "gain-design", value_name = "DESIGN", value_parser = choice::<GainDesign>(GainDesign::ALL.iter().map(|m| m.as_str())))]
    pub gain_design: Option<GainDesign>,
    /// The measured states (default all); measuring fewer needs --observer kalman.
    #[arg(long, value_name = "NAME,NAME,...", allow_hyphen_values = true)]
    pub measure: Option<String>,
    /// Gaussian sensor noise on a measured state: its standard deviation (repeatable).
    #[arg(long, value_name = "NAME=STD", allow_hyphen_values = true)]
    pub noise: Vec<String>,
    /// Quantize a measured angle like an encoder with this many counts per turn (0: exact;
    /// repeatable).
    #[arg(long, value_name = "NAME=COUNTS", allow_hyphen_values = true)]
    pub counts: Vec<String>,
    /// Seed of the sensor noise (default 1).
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    pub seed: Option<String>,
    /// What the controller sees: the measurement itself, or a Kalman filter's estimate (LQG),
    /// discrete at the sample rate or continuous (run exactly between samples).
    #[arg(long, value_name = "OBSERVER", value_parser = choice::<ObserverKind>(ObserverKind::ALL.iter().map(|m| m.as_str())))]
    pub observer: Option<ObserverKind>,
    /// The Kalman filter's process noise covariance per sample, one per state (spectral density
    /// for the continuous filter).
    #[arg(long, value_name = "W,W,...", allow_hyphen_values = true)]
    pub w: Option<String>,
    /// The Kalman filter's measurement noise covariance per sample, one per measured state
    /// (spectral density for the continuous filter).
    #[arg(long, value_name = "V,...", allow_hyphen_values = true)]
    pub v: Option<String>,
    /// Design the controller and observer on the system's nominal (default) parameters while
    /// the plant uses --set, or on the current ones (default).
    #[arg(long = "design-params", value_name = "PARAMS", value_parser = ["current", "nominal"])]
    pub design_params: Option<String>,
}

/// A whole number in `[0, max]` for `flag`.
fn parse_count(flag: &str, text: &str, max: f64) -> Result<u64> {
    let v = parse_number(flag, text)?;
    if v.fract() != 0.0 || !(0.0..=max).contains(&v) {
        return Err(Error::Malformed {
            what: flag.to_string(),
            text: text.trim().to_string(),
            expected: format!("a whole number from 0 to {max}"),
        });
    }
    Ok(v as u64)
}

/// `--disturbance NAME=VALUE` or `NAME:WAVEFORM[:KEY=V,...]`.
pub fn parse_disturbance(system: SystemKind, text: &str) -> Result<Disturbance> {
    let flag = "--disturbance";
    let malformed = |expected: &str| Error::Malformed {
        what: flag.to_string(),
        text: text.to_string(),
        expected: expected.to_string(),
    };
    let mut signal = Signal::default();
    let name = match text.split_once(':') {
        None => {
            let (name, value) = split_assignment(flag, text)?;
            signal.offset = value;
            name
        }
        Some((name, rest)) => {
            let (waveform, keys) = rest.split_once(':').unwrap_or((rest, ""));
            signal.waveform =
                waveform.trim().parse().map_err(|e| Error::Unsupported(format!("{flag}: {e}")))?;
            let mut seen = Vec::new();
            for item in keys.split(',').filter(|k| !k.trim().is_empty()) {
                let (key, value) =
                    item.split_once('=').ok_or_else(|| malformed("NAME:WAVEFORM:KEY=VALUE,..."))?;
                let what = format!("{flag} {}", key.trim());
                let applies = signal.waveform.keys();
                if ["offset", "amplitude", "frequency", "delay", "seed"].contains(&key.trim())
                    && !applies.contains(&key.trim())
                {
                    return Err(Error::Unsupported(format!(
                        "{flag}: '{}' does not shape a {} (its keys: {})",
                        key.trim(),
                        signal.waveform.as_str(),
                        applies.join(", ")
                    )));
                }
                if seen.contains(&key.trim()) {
                    return Err(Error::Unsupported(format!("{flag}: '{}' is given twice", key.trim())));
                }
                seen.push(key.trim());
                match key.trim() {
                    "offset" => signal.offset = parse_number(&what, value)?,
                    "amplitude" => signal.amplitude = parse_number(&what, value)?,
                    "frequency" => signal.frequency = parse_number(&what, value)?,
                    "delay" => signal.delay = parse_number(&what, value)?,
                    "seed" => {
                        signal.seed = value.trim().parse().map_err(|_| Error::Malformed {
                            what,
                            text: value.to_string(),
                            expected: "a whole number".into(),
                        })?
                    }
                    other => {
                        return Err(Error::Unsupported(format!(
                            "{flag}: unknown key '{other}'; expected offset, amplitude, frequency, delay or seed"
                        )));
                    }
                }
            }
            name.trim().to_string()
        }
    };
    let d = Disturbance { coordinate: system.forced_coordinate(&name)?, signal };
    d.check(system.name(), system.forced()[d.coordinate].name)?;
    Ok(d)
}

/// `--kick NAME=IMPULSE@T` (repeatable), in the order given; kicks that overlap add their
/// forces (each lasts [`crate::dynamics::control::KICK_DURATION`]).
pub fn parse_kicks(system: SystemKind, texts: &[String]) -> Result<Vec<Kick>> {
    let mut out = Vec::new();
    for text in texts {
        let (what, at) = text.rsplit_once('@').ok_or_else(|| Error::Malformed {
            what: "--kick".into(),
            text: text.clone(),
            expected: "NAME=IMPULSE@T".into(),
        })?;
        let (name, impulse) = split_assignment("--kick", what)?;
        let t = parse_number("--kick time", at)?;
        if !(t.is_finite() && (0.0..=MAX_KICK_TIME).contains(&t)) {
            return Err(Error::Unsupported(format!(
                "--kick time must be in [0, {MAX_KICK_TIME:e}] s, got {}",
                at.trim()
            )));
        }
        if !(impulse.is_finite() && impulse.abs() <= MAX_KICK) {
            return Err(Error::Unsupported(format!(
                "--kick impulse must be finite, within ±{MAX_KICK:e}, got {impulse}"
            )));
        }
        out.push(Kick { coordinate: system.forced_coordinate(&name)?, impulse, at: t });
    }
    Ok(out)
}

/// State names into indices.
fn parse_states(setup: &Setup, text: &str) -> Result<Vec<usize>> {
    let states: Vec<usize> = text
        .split(',')
        .map(|name| lookup(setup.spec(), QuantityKind::State, name.trim()))
        .collect::<Result<_>>()?;
    for (k, i) in states.iter().enumerate() {
        if states[..k].contains(i) {
            // (`--v` goes by this order: a name twice would shift its values.)
            return Err(Error::Unsupported(format!(
                "--measure names '{}' twice",
                setup.spec().states[*i].name
            )));
        }
    }
    Ok(states)
}

impl SamplingArgs {
    /// Applies the flags to `setup`'s loop.
    pub fn apply(&self, setup: &mut Setup) -> Result<()> {
        let n = setup.spec().states.len();
        let measured = self.measure.as_deref().map(|m| parse_states(setup, m)).transpose()?;
        let spec = setup.spec();
        let sampling = &mut setup.control.sampling;
        if let Some(rate) = parse_opt("--sample-rate", &self.sample_rate)? {
            sampling.sample_rate = Some(rate);
        }
        if let Some(d) = &self.delay {
            sampling.delay = parse_count("--delay", d, f64::from(crate::dynamics::design::MAX_DELAY))? as u32;
        }
        if let Some(g) = self.gain_design {
            sampling.gain_design = g;
        }
        if let Some(m) = &measured {
            sampling.measure = (0..n).map(|i| m.contains(&i)).collect();
        }
        for text in &self.noise {
            let (name, value) = split_assignment("--noise", text)?;
            sampling.noise[lookup(spec, QuantityKind::State, &name)?] = value;
        }
        for text in &self.counts {
            let (name, _) = split_assignment("--counts", text)?;
            let count = text.split_once('=').map_or("", |(_, c)| c);
            sampling.counts[lookup(spec, QuantityKind::State, &name)?] = parse_count(
                &format!("--counts {name}"),
                count,
                f64::from(crate::dynamics::design::MAX_COUNTS),
            )? as u32;
        }
        if let Some(seed) = &self.seed {
            sampling.seed = seed.trim().parse().map_err(|_| Error::Malformed {
                what: "--seed".into(),
                text: seed.clone(),
                expected: format!("a whole number from 0 to {}", crate::dynamics::design::MAX_SEED),
            })?;
        }
        if let Some(o) = self.observer {
            sampling.observer = o;
        }
        if let Some(w) = &self.w {
            sampling.w = parse_list("--w", w)?;
        }
        if let Some(v) = &self.v {
            let values = parse_list("--v", v)?;
            let order = measured.clone().unwrap_or_else(|| (0..n).collect());
            if values.len() != order.len() {
                return Err(Error::Unsupported(format!(
                    "--v needs one value per measured state ({}), got {}",
                    order.len(),
                    values.len()
                )));
            }
            for (i, v) in order.into_iter().zip(values) {
                sampling.v[i] = v;
            }
        }
        match self.design_params.as_deref() {
            Some("nominal") => sampling.design_params = Some(spec.default_params()),
            Some(_) => sampling.design_params = None,
            None => {}
        }
        Ok(())
    }
}

/// Everything that defines a run.
#[derive(Args, Debug, Clone)]
pub struct RunArgs {
    #[command(flatten)]
    pub system: SystemArgs,
    /// Set an initial state value (others take the documented default).
    #[arg(long, value_name = "NAME=VALUE", allow_hyphen_values = true)]
    pub init: Vec<String>,
    /// A constant open-loop input.
    #[arg(long, value_name = "NAME=VALUE", allow_hyphen_values = true)]
    pub input: Vec<String>,
    /// Open loop (the inputs' signals) or LQR about the setpoint's equilibrium.
    #[arg(long, value_name = "MODE", value_parser = choice::<ControlMode>(ControlMode::ALL.iter().map(|m| m.as_str())))]
    pub control: Option<ControlMode>,
    /// Diagonal state weights for LQR, in state order.
    #[arg(long, value_name = "W,W,...", allow_hyphen_values = true)]
    pub q: Option<String>,
    /// Diagonal input weights for LQR, in input order.
    #[arg(long, value_name = "W,...", allow_hyphen_values = true)]
    pub r: Option<String>,
    /// Input saturation |u| <= VALUE.
    #[arg(long = "u-max", value_name = "VALUE", allow_hyphen_values = true)]
    pub u_max: Option<String>,
    /// Fixed-step RK4 or adaptive Dormand–Prince 5(4).
    #[arg(long, value_name = "METHOD", value_parser = choice::<Method>(Method::ALL.iter().map(|m| m.as_str())))]
    pub integrator: Option<Method>,
    /// RK4 step [s] (dopri5 takes it as its first step).
    #[arg(long, value_name = "S", allow_hyphen_values = true)]
    pub dt: Option<String>,
    /// Relative tolerance of dopri5.
    #[arg(long, value_name = "R", allow_hyphen_values = true)]
    pub rtol: Option<String>,
    /// Absolute tolerance of dopri5.
    #[arg(long, value_name = "A", allow_hyphen_values = true)]
    pub atol: Option<String>,
    #[command(flatten)]
    pub sampling: SamplingArgs,
    /// A force from outside on a coordinate, separate from the control input: NAME=VALUE
    /// (constant), or NAME:WAVEFORM[:offset=..,amplitude=..,frequency=..,delay=..,seed=..] with
    /// WAVEFORM constant, step, sine, square or noise (N or N m, as the coordinate takes).
    #[arg(long, value_name = "NAME=VALUE | NAME:WAVEFORM:KEY=V,...", allow_hyphen_values = true)]
    pub disturbance: Option<String>,
}

/// How long a run goes and how often it is sampled.
#[derive(Args, Debug, Clone)]
pub struct TimeArgs {
    /// End time [s].
    #[arg(long = "t-end", value_name = "S", allow_hyphen_values = true)]
    pub t_end: Option<String>,
    /// Sample interval [s] (simulate: default 0.01, or dt if larger; response: default the
    /// RK4 step, or 1 ms).
    #[arg(long, value_name = "S", allow_hyphen_values = true)]
    pub every: Option<String>,
}

#[derive(Args, Debug, Clone)]
pub struct SimulateArgs {
    #[command(flatten)]
    pub run: RunArgs,
    #[command(flatten)]
    pub time: TimeArgs,
    #[arg(long, value_enum, default_value_t = SimulateFormat::Json)]
    pub format: SimulateFormat,
    /// Add the mechanical energy `T+V` and the inputs' mechanical work `W_in` [J] to each sample
    /// (0 for the drone, whose input is a voltage).
    #[arg(long)]
    pub energy: bool,
    /// Kick a coordinate (`systems` lists them) at a time: a generalized impulse [N s or N m s]
    /// over 10 ms, as the app's Kick button gives (repeatable).
    #[arg(long, value_name = "NAME=IMPULSE@T", allow_hyphen_values = true)]
    pub kick: Vec<String>,
    /// The equations of motion (nonlinear) or their linearization about the setpoint's
    /// equilibrium (linear), with the same controller and integrator.
    #[arg(long, value_name = "MODEL", value_parser = choice::<ModelKind>(ModelKind::ALL.iter().map(|m| m.as_str())))]
    pub model: Option<ModelKind>,
}

#[derive(Args, Debug, Clone)]
pub struct ResponseArgs {
    #[command(flatten)]
    pub run: RunArgs,
    #[command(flatten)]
    pub time: TimeArgs,
    /// Output format (JSON is the one there is).
    #[arg(long, value_parser = ["json"], default_value = "json")]
    pub format: String,
}

#[derive(Args, Debug, Clone)]
pub struct ImageArgs {
    /// Output width [px].
    #[arg(long, value_name = "W", allow_hyphen_values = true)]
    pub width: Option<String>,
    /// Output height [px].
    #[arg(long, value_name = "H", allow_hyphen_values = true)]
    pub height: Option<String>,
    /// Include the egui panels as the page shows them.
    #[arg(long)]
    pub ui: bool,
    /// Draw the linear ghost: the linearization run beside the model from the same start (as
    /// does a scenario's `[view] ghost = true`).
    #[arg(long)]
    pub ghost: bool,
    /// With --ui: open the analysis panel (pole map, ghost, step metrics), as a scenario's
    /// `[view] analysis = true` or `[map] on = true` does.
    #[arg(long)]
    pub analysis: bool,
    /// With --analysis: the LQR weight whose root locus the pole map draws (q1..qn, r1..rm);
    /// it replaces a scenario's `[view] locus`.
    #[arg(long, value_name = "WEIGHT", allow_hyphen_values = true)]
    pub locus: Option<String>,
    /// With --analysis: open the phase portrait with the region-of-attraction map behind it
    /// (computed in full before the picture is taken), over a scenario's `[map]` axes if it
    /// has them.
    #[arg(long)]
    pub map: bool,
    /// Kick a coordinate (`systems` lists them) at a time: a generalized impulse [N s or N m s]
    /// over 10 ms, as the app's Kick button gives (repeatable).
    #[arg(long, value_name = "NAME=IMPULSE@T", allow_hyphen_values = true)]
    pub kick: Vec<String>,
}

#[derive(Args, Debug, Clone)]
pub struct SnapshotArgs {
    #[command(flatten)]
    pub run: RunArgs,
    #[command(flatten)]
    pub image: ImageArgs,
    /// Time of the frame [s].
    #[arg(long, value_name = "SECONDS", allow_hyphen_values = true)]
    pub t: Option<String>,
    /// Output PNG.
    #[arg(long, value_name = "FILE.png", allow_hyphen_values = true)]
    pub out: PathBuf,
}

#[derive(Args, Debug, Clone)]
pub struct RecordArgs {
    #[command(flatten)]
    pub run: RunArgs,
    #[command(flatten)]
    pub image: ImageArgs,
    /// Length [s].
    #[arg(long, value_name = "S", allow_hyphen_values = true)]
    pub duration: Option<String>,
    /// Frames per second.
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    pub fps: Option<String>,
    /// Output: a .gif or a .png (APNG), in a folder that exists; or a PNG sequence: a folder, or
    /// a pattern like frames/f%04d.png, whose folder is made where it is missing (it is the
    /// output).
    #[arg(long, value_name = "FILE", allow_hyphen_values = true)]
    pub out: PathBuf,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum RoaFormat {
    Json,
    Csv,
    /// The map as a picture with its axes (needs --out FILE.png).
    Png,
}

#[derive(Args, Debug, Clone)]
pub struct RoaArgs {
    #[command(flatten)]
    pub run: RunArgs,
    /// The first axis: a state and N evenly spaced start values from MIN to MAX.
    #[arg(long, value_name = "NAME=MIN:MAX:N", allow_hyphen_values = true)]
    pub x: Option<String>,
    /// The second axis (N = 1 for a line scan).
    #[arg(long, value_name = "NAME=MIN:MAX:N", allow_hyphen_values = true)]
    pub y: Option<String>,
    /// Simulated time each start runs [s] (default 10).
    #[arg(long, value_name = "S", allow_hyphen_values = true)]
    pub horizon: Option<String>,
    /// What counts as recovered: T bounds every state's distance from the equilibrium at the
    /// horizon (default 0.01), NAME=T only the named ones (repeatable).
    #[arg(long, value_name = "T | NAME=T", allow_hyphen_values = true)]
    pub tol: Vec<String>,
    /// Bisect each boundary point along its grid line to 1e-6 in the coordinate.
    #[arg(long)]
    pub refine: bool,
    #[arg(long, value_enum, default_value_t = RoaFormat::Json)]
    pub format: RoaFormat,
    /// Write to this file instead of standard output (`-`: standard output).
    #[arg(long, value_name = "FILE", allow_hyphen_values = true)]
    pub out: Option<PathBuf>,
    /// Threads to run on (default: every core).
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    pub threads: Option<String>,
    /// Runs each thread steps side by side: 1 (one at a time), 2, 4, 8, 16, 24 or 32 (default:
    /// 24 with AVX-512, 16 with AVX2, 8 otherwise). The outcome is the same bits whatever the choice.
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    pub lanes: Option<String>,
}

/// `NAME=VALUE` into its parts.
pub fn split_assignment(flag: &str, text: &str) -> Result<(String, f64)> {
    let Some((name, value)) = text.split_once('=') else {
        return Err(Error::Malformed {
            what: flag.to_string(),
            text: text.to_string(),
            expected: "NAME=VALUE".into(),
        });
    };
    let name = name.trim().to_string();
    let value = parse_number(&format!("{flag} {name}"), value)?;
    Ok((name, value))
}

/// `W,W,...` into numbers.
pub fn parse_list(flag: &str, text: &str) -> Result<Vec<f64>> {
    text.split(',').map(|w| parse_number(flag, w)).collect()
}

pub fn parse_opt(flag: &str, text: &Option<String>) -> Result<Option<f64>> {
    text.as_deref().map(|t| parse_number(flag, t)).transpose()
}

impl SystemArgs {
    /// The setup these flags describe, starting from the scenario file if one is given.
    pub fn setup(&self) -> Result<(Setup, Option<crate::scenario::Scenario>)> {
        let scenario = match &self.scenario {
            Some(path) => Some(crate::scenario::Scenario::load(path)?),
            None => None,
        };
        let system = match (&self.system, &scenario) {
            (Some(name), Some(s)) => {
                let kind = SystemKind::from_name(name)?;
                if kind != s.setup.system {
                    return Err(Error::Unsupported(format!(
                        "the command names system '{}' but the scenario is for '{}'",
                        kind.name(),
                        s.setup.system.name()
                    )));
                }
                kind
            }
            (Some(name), None) => SystemKind::from_name(name)?,
            (None, Some(s)) => s.setup.system,
            (None, None) => {
                return Err(Error::Unsupported(
                    "missing SYSTEM: give one of pulleys, pendulum, drone, robot (or --scenario FILE)".into(),
                ));
            }
        };
        let mut setup = scenario.as_ref().map(|s| s.setup.clone()).unwrap_or_else(|| Setup::new(system));
        once_each("--set", &self.set)?;
        for s in &self.set {
            let (name, value) = split_assignment("--set", s)?;
            setup.set_param(&name, value)?;
        }
        once_each("--setpoint", &self.setpoint)?;
        for s in &self.setpoint {
            let (name, value) = split_assignment("--setpoint", s)?;
            setup.set_setpoint(&name, value)?;
        }
        Ok((setup, scenario))
    }
}

impl RunArgs {
    pub fn setup(&self) -> Result<(Setup, Option<crate::scenario::Scenario>)> {
        let (mut setup, scenario) = self.system.setup()?;
        once_each("--init", &self.init)?;
        once_each("--input", &self.input)?;
        once_each("--noise", &self.sampling.noise)?;
        once_each("--counts", &self.sampling.counts)?;
        for s in &self.init {
            let (name, value) = split_assignment("--init", s)?;
            setup.set_init(&name, value)?;
        }
        for s in &self.input {
            let (name, value) = split_assignment("--input", s)?;
            setup.set_input(&name, value)?;
        }
        if let Some(mode) = self.control {
            setup.control.mode = mode;
        }
        if let Some(q) = &self.q {
            setup.control.q = parse_list("--q", q)?;
        }
        if let Some(r) = &self.r {
            setup.control.r = parse_list("--r", r)?;
        }
        if let Some(u_max) = parse_opt("--u-max", &self.u_max)? {
            setup.control.u_max = Some(u_max);
        }
        let mut integrator = setup.integrator;
        if let Some(method) = self.integrator {
            integrator.method = method;
        }
        if let Some(dt) = parse_opt("--dt", &self.dt)? {
            integrator.dt = dt;
        }
        if let Some(rtol) = parse_opt("--rtol", &self.rtol)? {
            integrator.rtol = rtol;
        }
        if let Some(atol) = parse_opt("--atol", &self.atol)? {
            integrator.atol = atol;
        }
        setup.set_integrator(integrator)?;
        self.sampling.apply(&mut setup)?;
        setup.control.sampling.check(setup.spec())?;
        if let Some(text) = &self.disturbance {
            setup.control.disturbance = Some(parse_disturbance(setup.system, text)?);
        }
        self.check_used(&setup)?;
        Ok((setup, scenario))
    }

    /// Refuses flags that the setup they make would not use: a run that leaves a flag out
    /// without a word is not the run asked for.
    fn check_used(&self, setup: &Setup) -> Result<()> {
        let spec = setup.spec();
        let refuse = |message: String| Err(Error::Unsupported(message));
        if spec.inputs.is_empty() {
            let given =
                [("--q", self.q.is_some()), ("--r", self.r.is_some()), ("--u-max", self.u_max.is_some())];
            if let Some((flag, _)) = given.iter().find(|(_, g)| *g) {
                return refuse(format!(
                    "'{}' has no inputs: {flag} shapes a controller it cannot have",
                    spec.name
                ));
            }
        }
        let lqr = setup.control.mode == ControlMode::Lqr;
        if lqr && !self.input.is_empty() {
            return refuse(
                "--input sets an open-loop input, but under --control lqr the controller sets it: drop --input, or run open loop"
                    .into(),
            );
        }
        if !lqr && (self.q.is_some() || self.r.is_some()) {
            let flag = if self.q.is_some() { "--q" } else { "--r" };
            return refuse(format!("{flag} is an LQR weight: it needs --control lqr"));
        }
        if setup.integrator.method == Method::Rk4 && (self.rtol.is_some() || self.atol.is_some()) {
            return refuse(
                "--rtol and --atol are dopri5's error tolerances: they need --integrator dopri5 (RK4 takes fixed steps of --dt)"
                    .into(),
            );
        }
        let kalman = setup.control.sampling.observer == ObserverKind::Kalman;
        if !kalman && (self.sampling.w.is_some() || self.sampling.v.is_some()) {
            return refuse(
                "--w and --v are the Kalman observer's noise covariances: they need --observer kalman".into(),
            );
        }
        Ok(())
    }
}

/// Refuses a name given twice to a repeatable `NAME=VALUE` flag (which one would count?).
fn once_each(flag: &str, assignments: &[String]) -> Result<()> {
    let mut seen = std::collections::HashSet::new();
    for text in assignments {
        let name = text.split_once('=').map_or(text.as_str(), |(n, _)| n).trim();
        if !seen.insert(name) {
            return Err(Error::Unsupported(format!("{flag} names '{name}' twice; give each once")));
        }
    }
    Ok(())
}
