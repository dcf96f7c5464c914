//! Controller design: what a configuration asks for ([`ControlConfig`]) and how it becomes a
//! [`Controller`] for a model: open-loop signals as they are, LQR designed on the linearization
//! at the setpoint's equilibrium.

use super::control::{Controller, Disturbance, Feedback, Kick, Law, Signal, check_u_max};
use super::digital::{Channel, Digital, FilterForm, Observer, SENSOR_RATE};
use super::discrete::{DlqrDesign, KalmanDesign, diagonal, dlqr, lqe, zoh};
use super::error::{Error, Field, Result, spelled_enum};
use super::linearize::{Linearization, MatrixFormat, matrices_source, names, variables};
use super::lqr::{LqrDesign, lqr};
use super::model::Model;
use super::quantity::Quantity;
use super::spec::{QuantityKind, SystemSpec, check_values, check_weights};

spelled_enum! {
    /// Open loop or LQR.
    pub enum ControlMode ("control mode") {
        /// The inputs follow their signals.
        #[default]
        OpenLoop = "open-loop",
        /// `u = u_eq - K (x - x_ref)` about the setpoint's equilibrium.
        Lqr = "lqr",
    }
}

impl ControlMode {
    pub fn from_name(name: &str) -> Result<Self> {
        name.parse()
    }
}

spelled_enum! {
    /// Which LQR gain a sampled controller uses.
    pub enum GainDesign ("gain design") {
        /// The continuous design (CARE), applied at the sample rate.
        #[default]
        Continuous = "continuous",
        /// The discrete design (DARE) for the zero-order-hold model at the sample rate.
        Discrete = "discrete",
    }
}

spelled_enum! {
    /// What gives the controller the state.
    pub enum ObserverKind ("observer") {
        /// The measurement itself (every state measured).
        #[default]
        None = "none",
        /// A steady-state discrete Kalman filter from the measured states (LQG under LQR), at
        /// the sample rate (the sensor's without one).
        Kalman = "kalman",
        /// A steady-state continuous Kalman filter (the continuous Riccati equation), run
        /// exactly between the sensor's samples with the measurement held.
        KalmanContinuous = "kalman-continuous",
    }
}

/// The controller as a real one runs: sample rate and delay, what it measures and how well,
/// the observer, and which parameters it was designed on. The default is the ideal loop
/// (continuous, every state measured exactly, designed on the plant's own parameters).
#[derive(Clone, Debug, PartialEq)]
pub struct LoopConfig {
    /// The controller's rate [Hz]; `None` for continuous (the sensor and observer, if on, then
    /// sample at [`SENSOR_RATE`]).
    pub sample_rate: Option<f64>,
    /// Whole samples between a measurement and the input computed from it (default 0).
    pub delay: u32,
    /// Continuous or discrete LQR gain (discrete needs a sample rate).
    pub gain_design: GainDesign,
    /// Which public states are measured (default all).
    pub measure: Vec<bool>,
    /// Standard deviation of each state's sensor noise, in its unit (default 0: none).
    pub noise: Vec<f64>,
    /// An angle encoder's counts per turn, per state (0: not quantized; angles only).
    pub counts: Vec<u32>,
    /// Seed of the noise (default 1).
    pub seed: u64,
    pub observer: ObserverKind,
    /// The Kalman filter's process noise covariance per sample, per state (default 1e-6); for
    /// the continuous filter its spectral density [unit² / s].
    pub w: Vec<f64>,
    /// The Kalman filter's measurement noise covariance per sample, per state (default 1e-6;
    /// only the measured ones count); for the continuous filter its spectral density.
    pub v: Vec<f64>,
    /// Parameters the controller (and observer) is designed on; `None`: the plant's own.
    pub design_params: Option<Vec<f64>>,
}

/// Most samples of delay.
pub const MAX_DELAY: u32 = 1000;

/// The most encoder counts per turn an angle's sensor may have (far finer than any encoder:
/// the bound only keeps the quantum a normal float).
pub const MAX_COUNTS: u32 = 1_000_000_000;
pub use super::control::MAX_SEED;

/// One setting of a [`LoopConfig`], as [`LoopConfig::check_setting`] names the one a failure
/// is about (a scenario file's key, a CLI flag).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LoopSetting {
    SampleRate,
    Delay,
    GainDesign,
    Measure,
    /// The sensor noise on this state (its index); `0` also where the list has the wrong length.
    Noise(usize),
    /// The quantization of this state.
    Counts(usize),
    Seed,
    W,
    V,
    DesignParams,
}

impl LoopConfig {
    pub fn new(spec: &SystemSpec) -> Self {
        let n = spec.states.len();
        Self {
            sample_rate: None,
            delay: 0,
            gain_design: GainDesign::Continuous,
            measure: vec![true; n],
            noise: vec![0.0; n],
            counts: vec![0; n],
            seed: 1,
            observer: ObserverKind::None,
            w: vec![1e-6; n],
            v: vec![1e-6; n],
            design_params: None,
        }
    }

    /// Whether the controller runs at sample instants (anything but the ideal continuous loop
    /// on the exact state).
    pub fn is_sampled(&self) -> bool {
        self.sample_rate.is_some()
            || self.observer != ObserverKind::None
            || self.noise.iter().any(|v| *v != 0.0)
            || self.counts.iter().any(|c| *c != 0)
            || self.measure.iter().any(|m| !m)
    }

    /// Samples per second [Hz] (the sensor's where the controller is continuous).
    pub fn rate(&self) -> f64 {
        self.sample_rate.unwrap_or(SENSOR_RATE)
    }

    /// Indices of the measured states.
    pub fn measured(&self) -> Vec<usize> {
        self.measure.iter().enumerate().filter(|(_, m)| **m).map(|(i, _)| i).collect()
    }

    /// Checks every value against `spec` (its own rules; the design checks observability).
    pub fn check(&self, spec: &'static SystemSpec) -> Result<()> {
        self.check_setting(spec).map_err(|(_, e)| e)
    }

    /// [`LoopConfig::check`], with the setting a failure is about: where two settings
    /// disagree, the one that asks for more (noise on a state that is not measured: the
    /// noise), so that leaving that one out gives a loop that passes.
    pub fn check_setting(&self, spec: &'static SystemSpec) -> std::result::Result<(), (LoopSetting, Error)> {
        use LoopSetting as S;
        let n = spec.states.len();
        for (what, setting, len) in [
            ("measure", S::Measure, self.measure.len()),
            ("noise", S::Noise(0), self.noise.len()),
            ("counts", S::Counts(0), self.counts.len()),
            ("w", S::W, self.w.len()),
            ("v", S::V, self.v.len()),
        ] {
            if len != n {
                return Err((
                    setting,
                    Error::Unsupported(format!(
                        "{what} needs one value per state of '{}' ({n}), got {len}",
                        spec.name
                    )),
                ));
            }
        }
        if let Some(rate) = self.sample_rate
            && !(rate.is_finite() && rate > 0.0 && rate <= 1e5)
        {
            return Err((S::SampleRate, Error::setting(Field::SampleRate, "in (0, 100000] Hz", rate)));
        }
        if self.delay > MAX_DELAY {
            return Err((
                S::Delay,
                Error::setting(
                    Field::Delay,
                    format!("a whole number of samples in [0, {MAX_DELAY}]"),
                    self.delay as f64,
                ),
            ));
        }
        if self.seed > MAX_SEED {
            return Err((
                S::Seed,
                Error::setting(Field::Seed, format!("a whole number from 0 to {MAX_SEED}"), self.seed as f64),
            ));
        }
        if self.gain_design == GainDesign::Discrete && self.sample_rate.is_none() {
            return Err((S::GainDesign, Error::Control("a discrete LQR design needs a sample rate".into())));
        }
        // The delay counts the controller's samples: without a sample rate there are none (a
        // continuous loop would ignore it, and say nothing).
        if self.delay > 0 && self.sample_rate.is_none() {
            return Err((
                S::Delay,
                Error::Control(format!(
                    "a delay of {} sample{} needs a sample rate (the delay counts the controller's samples)",
                    self.delay,
                    if self.delay == 1 { "" } else { "s" }
                )),
            ));
        }
        let measured = self.measured();
        if measured.is_empty() {
            return Err((S::Measure, Error::Control("measure at least one state".into())));
        }
        for (i, q) in spec.states.iter().enumerate() {
            let noise = self.noise[i];
            let bound = 10.0 * q.range.max.abs().max(q.range.min.abs()).min(1e6);
            if !(noise.is_finite() && noise >= 0.0 && noise <= bound) {
                return Err((
                    S::Noise(i),
                    Error::setting(
                        Field::Noise { state: q.name },
                        format!("in [0, {bound}] {}", q.unit),
                        noise,
                    ),
                ));
            }
            let unmeasured = |what: &str| {
                Error::Control(format!(
                    "{what} on '{}', which is not measured: measure it or set it to 0",
                    q.name
                ))
            };
            if noise > 0.0 && !self.measure[i] {
                return Err((S::Noise(i), unmeasured("sensor noise")));
            }
            if self.counts[i] != 0 {
                if q.unit != "rad" {
                    return Err((
                        S::Counts(i),
                        Error::Control(format!(
                            "quantization in counts per turn is for angles; '{}' is in {}",
                            q.name, q.unit
                        )),
                    ));
                }
                if !self.measure[i] {
                    return Err((S::Counts(i), unmeasured("quantization")));
                }
            }
            let w = self.w[i];
            if !(w.is_finite() && (0.0..=1e6).contains(&w)) {
                return Err((S::W, Error::setting(Field::ProcessNoise { state: q.name }, "in [0, 1e6]", w)));
            }
            let v = self.v[i];
            if !(v.is_finite() && v > 0.0 && v <= 1e6) {
                return Err((
                    S::V,
                    Error::setting(Field::MeasurementNoise { state: q.name }, "in (0, 1e6]", v),
                ));
            }
        }
        if self.observer == ObserverKind::None && measured.len() < n {
            let names: Vec<&str> = measured.iter().map(|&i| spec.states[i].name).collect();
            return Err((
                S::Measure,
                Error::Control(format!(
                    "measuring only {} needs an observer to give the controller the whole state: choose the Kalman observer (--observer kalman)",
                    names.join(", ")
                )),
            ));
        }
        if let Some(p) = &self.design_params {
            check_values(spec, QuantityKind::Parameter, p).map_err(|e| (S::DesignParams, e))?;
        }
        Ok(())
    }
}

/// What drives the inputs, before it is designed into a [`Controller`].
#[derive(Clone, Debug, PartialEq)]
pub struct ControlConfig {
    pub mode: ControlMode,
    /// Open-loop signal per input; `None` holds the system's default input.
    pub signals: Vec<Option<Signal>>,
    /// Diagonal state weights (state order).
    pub q: Vec<f64>,
    /// Diagonal input weights (input order).
    pub r: Vec<f64>,
    /// Setpoint values (`SPEC.setpoints` order).
    pub setpoint: Vec<f64>,
    /// Saturation `|u| <= u_max`, if any.
    pub u_max: Option<f64>,
    /// Sampling, sensing, observer and design parameters (default: the ideal loop).
    pub sampling: LoopConfig,
    /// A force from outside on one of the system's forced coordinates, separate from the
    /// control input (default none). Kept here because it changes with the controls while a
    /// run goes on.
    pub disturbance: Option<Disturbance>,
    /// Kicks at given times, in the order given (default none); the app adds the ones given
    /// while a run goes on, so a restart or a link replays them.
    pub kicks: Vec<Kick>,
}

impl ControlConfig {
    /// Open loop with the default inputs; the declared default weights and setpoint for LQR.
    pub fn new(spec: &SystemSpec) -> Self {
        Self {
            mode: ControlMode::OpenLoop,
            signals: vec![None; spec.inputs.len()],
            q: spec.default_q.to_vec(),
            r: spec.default_r.to_vec(),
            setpoint: spec.setpoints.iter().map(|q| q.default).collect(),
            u_max: None,
            sampling: LoopConfig::new(spec),
            disturbance: None,
            kicks: Vec::new(),
        }
    }
}

/// Linearization of a model at the equilibrium its setpoint picks.
pub fn linearize_model<S: Model<N, M>, const N: usize, const M: usize>(
    model: &S,
    setpoint: &[f64],
) -> Result<Linearization> {
    check_values(S::SPEC, QuantityKind::Setpoint, setpoint)?;
    let (x_eq, u_eq) = model.equilibrium(setpoint)?;
    let (coordinates, origin, a, b) = model.linearize_at(&x_eq, &u_eq);
    let finite = |values: &[f64]| values.iter().all(|v| v.is_finite());
    if !(finite(a.as_slice()) && finite(b.as_slice()) && finite(&x_eq) && finite(&u_eq)) {
        return Err(Error::Control(format!(
            "the linearization of '{}' at this equilibrium is not finite: a parameter is too extreme \
             for the model's numbers",
            S::SPEC.name
        )));
    }
    Ok(Linearization { coordinates, origin, x_eq, u_eq, a, b })
}

/// LQR design for a model about the equilibrium its setpoint picks.
pub fn design_lqr<S: Model<N, M>, const N: usize, const M: usize>(
    model: &S,
    control: &ControlConfig,
) -> Result<(Linearization, LqrDesign)> {
    check_weights(S::SPEC, &control.q, &control.r)?;
    let lin = linearize_model(model, &control.setpoint)?;
    let design = lqr(&lin.a, &lin.b, &control.q, &control.r, lin.coordinates).map_err(|e| match e {
        Error::Control(msg) => Error::Control(format!("LQR for '{}': {msg}", S::SPEC.name)),
        other => other,
    })?;
    Ok((lin, design))
}

/// Designs the controller a configuration asks for.
pub fn build_controller<S: Model<N, M>, const N: usize, const M: usize>(
    model: &S,
    control: &ControlConfig,
) -> Result<Controller<N, M>> {
    if let Some(limit) = control.u_max {
        check_u_max(limit)?;
    }
    let law = match control.mode {
        ControlMode::OpenLoop => {
            let defaults = model.default_input();
            let mut signals = defaults.map(Signal::constant);
            for (i, s) in control.signals.iter().enumerate().take(M) {
                if let Some(s) = s {
                    s.check(S::SPEC, i)?;
                    signals[i] = *s;
                }
            }
            Law::OpenLoop(signals)
        }
        ControlMode::Lqr => {
            let (lin, design) = design_lqr(model, control)?;
            let x_ref = model.to_internal(&lin.x_eq);
            let mut k = [[0.0; N]; M];
            for (i, row) in k.iter_mut().enumerate() {
                for (j, kij) in row.iter_mut().enumerate() {
                    *kij = design.k[(i, j)];
                }
            }
            let mut u_eq = [0.0; M];
            u_eq.copy_from_slice(&lin.u_eq);
            let wrap = model.wrapped_errors(&x_ref);
            Law::Feedback(Feedback { k, x_ref, u_eq, wrap })
        }
    };
    Ok(Controller { law, u_max: control.u_max })
}

/// One diagonal weight of an LQR design, as a root locus sweeps it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Weight {
    /// `Q[i][i]` (0-based state index).
    Q(usize),
    /// `R[i][i]` (0-based input index).
    R(usize),
}

impl Weight {
    /// Reads `q1`..`qn` or `r1`..`rm` (1-based, as `--locus` takes them) for a system.
    pub fn parse(spec: &SystemSpec, text: &str) -> Result<Self> {
        let text = text.trim();
        let (n, m) = (spec.states.len(), spec.inputs.len());
        let allowed = || {
            let mut names: Vec<String> = (1..=n).map(|i| format!("q{i}")).collect();
            names.extend((1..=m).map(|i| format!("r{i}")));
            names.join(", ")
        };
        let bad = || {
            Error::Unsupported(format!(
                "unknown weight '{text}' for '{}': expected one of {}",
                spec.name,
                allowed()
            ))
        };
        let (kind, index) = text.split_at_checked(1).ok_or_else(bad)?;
        let index: usize = index.parse().map_err(|_| bad())?;
        match kind {
            "q" | "Q" if (1..=n).contains(&index) => Ok(Self::Q(index - 1)),
            "r" | "R" if (1..=m).contains(&index) => Ok(Self::R(index - 1)),
            _ => Err(bad()),
        }
    }

    /// `q1`, `r1`, ... (1-based).
    pub fn name(self) -> String {
        match self {
            Self::Q(i) => format!("q{}", i + 1),
            Self::R(i) => format!("r{}", i + 1),
        }
    }

    /// The weight's value in a configuration (`None` if out of range).
    pub fn get(self, control: &ControlConfig) -> Option<f64> {
        match self {
            Self::Q(i) => control.q.get(i).copied(),
            Self::R(i) => control.r.get(i).copied(),
        }
    }

    /// Sets the weight in a configuration (nothing if out of range).
    pub fn set(self, control: &mut ControlConfig, value: f64) {
        let slot = match self {
            Self::Q(i) => control.q.get_mut(i),
            Self::R(i) => control.r.get_mut(i),
        };
        if let Some(w) = slot {
            *w = value;
        }
    }
}

/// `n` values from `min` to `max`, evenly spaced in the logarithm (both ends exact).
pub fn log_space(min: f64, max: f64, n: usize) -> Vec<f64> {
    match n {
        0 => Vec::new(),
        1 => vec![min],
        _ => {
            let (a, b) = (libm::log(min), libm::log(max));
            (0..n)
                .map(|k| match k {
                    0 => min,
                    k if k == n - 1 => max,
                    k => libm::exp(a + (b - a) * k as f64 / (n - 1) as f64),
                })
                .collect()
        }
    }
}

/// One point of an LQR root locus: the weight's value and the closed-loop eigenvalues there.
#[derive(Clone, Debug, PartialEq)]
pub struct LocusPoint {
    pub value: f64,
    pub closed_loop: Vec<nalgebra::Complex<f64>>,
}

/// The closed-loop eigenvalues of the LQR design as one weight takes each of `values`
/// (the others as configured), about the same linearization. A value the design fails at
/// (a weight that makes it uncontrollable in effect) is left out.
pub fn lqr_locus(
    lin: &Linearization,
    control: &ControlConfig,
    weight: Weight,
    values: &[f64],
) -> Vec<LocusPoint> {
    values
        .iter()
        .filter_map(|&value| {
            let mut c = control.clone();
            weight.set(&mut c, value);
            let design = lqr(&lin.a, &lin.b, &c.q, &c.r, lin.coordinates).ok()?;
            Some(LocusPoint { value, closed_loop: design.closed_loop })
        })
        .collect()
}

/// The discrete LQR at `rate` [Hz] for the zero-order-hold model of `model` at the setpoint's
/// equilibrium, with the configured weights.
pub fn design_dlqr<S: Model<N, M>, const N: usize, const M: usize>(
    model: &S,
    control: &ControlConfig,
    rate: f64,
) -> Result<(Linearization, DlqrDesign)> {
    if !(rate.is_finite() && rate > 0.0 && rate <= 1e5) {
        return Err(Error::setting(Field::SampleRate, "in (0, 100000] Hz", rate));
    }
    check_weights(S::SPEC, &control.q, &control.r)?;
    let lin = linearize_model(model, &control.setpoint)?;
    let design = dlqr(&lin.a, &lin.b, &control.q, &control.r, 1.0 / rate, lin.coordinates)
        .map_err(|e| Error::Control(format!("discrete LQR for '{}': {e}", S::SPEC.name)))?;
    Ok((lin, design))
}

/// The steady-state Kalman filter for `model` at the equilibrium `setpoint` picks, from the
/// states `sampling` measures with its noise weights: discrete at `period` [s], continuous
/// without one. The caller has checked `sampling`.
pub fn design_kalman<S: Model<N, M>, const N: usize, const M: usize>(
    model: &S,
    sampling: &LoopConfig,
    setpoint: &[f64],
    period: Option<f64>,
) -> Result<(Linearization, KalmanDesign)> {
    let lin = linearize_model(model, setpoint)?;
    if lin.coordinates != S::SPEC.states {
        return Err(Error::Unsupported(format!(
            "a Kalman filter for '{}' at this equilibrium is not available: its linear model is not in the \
             public states",
            S::SPEC.name
        )));
    }
    let measured = sampling.measured();
    let v: Vec<f64> = measured.iter().map(|&i| sampling.v[i]).collect();
    let kalman = lqe(&lin.a, lin.coordinates, &measured, &sampling.w, &v, period)?;
    Ok((lin, kalman))
}

/// Checks a kick for model `S`: a forced coordinate of it, a sound impulse and time.
pub fn check_kick<S: Model<N, M>, const N: usize, const M: usize>(kick: &Kick) -> Result<()> {
    let Some(forced) = S::FORCED.get(kick.coordinate) else {
        return Err(Error::Unsupported(format!(
            "'{}' has no forced coordinate number {} to kick",
            S::SPEC.name,
            kick.coordinate
        )));
    };
    kick.check(S::SPEC.name, forced.name, forced.unit)
}

/// Checks a disturbance for model `S`: a forced coordinate of it, a sound signal.
pub fn check_disturbance<S: Model<N, M>, const N: usize, const M: usize>(d: &Disturbance) -> Result<()> {
    let Some(forced) = S::FORCED.get(d.coordinate) else {
        return Err(Error::Unsupported(format!(
            "'{}' has no forced coordinate number {}: it has {}",
            S::SPEC.name,
            d.coordinate,
            S::FORCED.iter().map(|f| f.name).collect::<Vec<_>>().join(", ")
        )));
    };
    d.check(S::SPEC.name, forced.name)
}

/// The controller a configuration asks for, as the simulation runs it: the law, and where the
/// loop is sampled ([`LoopConfig::is_sampled`]) its discrete part. The law is designed on
/// [`LoopConfig::design_params`] where set (model mismatch), else on `model`.
pub fn build_loop<S: Model<N, M>, const N: usize, const M: usize>(
    model: &S,
    control: &ControlConfig,
) -> Result<(Controller<N, M>, Option<Digital<N, M>>)> {
    let sampling = &control.sampling;
    sampling.check(S::SPEC)?;
    if let Some(d) = &control.disturbance {
        check_disturbance::<S, N, M>(d)?;
    }
    for kick in &control.kicks {
        check_kick::<S, N, M>(kick)?;
    }
    let designed_on = sampling.design_params.as_ref().map(|p| S::from_params(p));
    let design_model = designed_on.as_ref().unwrap_or(model);
    let mut law = match control.mode {
        // Open-loop signals belong to the plant (its default input), not to a design.
        ControlMode::OpenLoop => build_controller(model, control)?,
        ControlMode::Lqr => build_controller(design_model, control)?,
    };
    // The error wraps as the plant's angles can swing, whatever the design assumed.
    if let Law::Feedback(fb) = &mut law.law {
        fb.wrap = model.wrapped_errors(&fb.x_ref);
    }
    if !sampling.is_sampled() {
        return Ok((law, None));
    }
    let rate = sampling.rate();
    let period = 1.0 / rate;
    if sampling.gain_design == GainDesign::Discrete {
        if control.mode != ControlMode::Lqr {
            return Err(Error::Control("a discrete LQR design needs LQR control".into()));
        }
        let (_, design) = design_dlqr(design_model, control, rate)?;
        if let Law::Feedback(fb) = &mut law.law {
            for (i, row) in fb.k.iter_mut().enumerate() {
                for (j, kij) in row.iter_mut().enumerate() {
                    *kij = design.k[(i, j)];
                }
            }
        }
    }
    let spec = S::SPEC;
    let channels: Vec<Channel> = sampling
        .measured()
        .into_iter()
        .map(|i| Channel {
            state: i,
            noise: sampling.noise[i],
            quantum: match sampling.counts[i] {
                0 => 0.0,
                c => std::f64::consts::TAU / f64::from(c),
            },
        })
        .collect();
    let observer = match sampling.observer {
        ObserverKind::None => None,
        ObserverKind::Kalman | ObserverKind::KalmanContinuous => {
            let rows = |m: &nalgebra::DMatrix<f64>| -> Vec<Vec<f64>> {
                (0..m.nrows()).map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect()).collect()
            };
            let discrete = sampling.observer == ObserverKind::Kalman;
            let (lin, kalman) =
                design_kalman(design_model, sampling, &control.setpoint, discrete.then_some(period))?;
            let form = if discrete {
                let (ad, bd) = zoh(&lin.a, &lin.b, period);
                FilterForm::Discrete { ad: rows(&ad), bd: rows(&bd), l: rows(&kalman.l) }
            } else {
                let (n, m) = (lin.b.nrows(), lin.b.ncols());
                let p = kalman.l.ncols();
                let mut inputs = nalgebra::DMatrix::zeros(n, m + p);
                inputs.view_mut((0, 0), (n, m)).copy_from(&lin.b);
                inputs.view_mut((0, m), (n, p)).copy_from(&kalman.l);
                let (f, g) = zoh(&(&lin.a - &kalman.l * &kalman.c), &inputs, period);
                FilterForm::Continuous {
                    f: rows(&f),
                    gu: rows(&g.columns(0, m).into_owned()),
                    gy: rows(&g.columns(m, p).into_owned()),
                }
            };
            Some(Observer {
                x_eq: lin.x_eq.clone(),
                u_eq: lin.u_eq.clone(),
                form,
                start: lin.x_eq.clone(),
                angles: S::SPEC.angles,
            })
        }
    };
    let rest = law.rest(0.0);
    let digital = Digital::new(
        rate,
        sampling.delay as usize,
        law,
        rest,
        channels,
        sampling.seed,
        observer,
        spec.states.len(),
    );
    Ok((law, Some(digital)))
}

/// A continuous LQR design as MATLAB, NumPy or LaTeX source: `A`, `B` of the linearization it
/// was designed on, `Q`, `R`, the gain `K` and the Riccati solution `P`, with the law and the
/// call that checks it (MATLAB's `lqr`, SciPy's `solve_continuous_are`) in comments.
pub fn lqr_source(
    lin: &Linearization,
    inputs: &[Quantity],
    q: &[f64],
    r: &[f64],
    design: &LqrDesign,
    format: MatrixFormat,
) -> String {
    let (q, r) = (diagonal(q), diagonal(r));
    let comment = format!(
        "LQR about the setpoint's equilibrium, u = u_eq - K (x - x_eq), minimizing the integral of \
         x'Qx + u'Ru; {}, deviations from the equilibrium",
        variables(lin.coordinates, inputs)
    );
    let text = matrices_source(
        format,
        &comment,
        &[("A", &lin.a), ("B", &lin.b), ("Q", &q), ("R", &r), ("K", &design.k), ("P", &design.p)],
    );
    match format {
        MatrixFormat::Matlab => format!("{text}% check: [K2, P2] = lqr(A, B, Q, R)\n"),
        MatrixFormat::NumPy => format!(
            "{text}# check: import scipy.linalg; P2 = scipy.linalg.solve_continuous_are(A, B, Q, R); K2 = np.linalg.solve(R, B.T @ P2)\n"
        ),
        MatrixFormat::Latex => text,
    }
}

/// A discrete LQR design (sample time `period` [s]) as MATLAB, NumPy or LaTeX source: the
/// zero-order-hold `Ad`, `Bd`, `Q`, `R`, `K`, `P`, with the check (MATLAB's `dlqr`, SciPy's
/// `solve_discrete_are`) in comments.
pub fn dlqr_source(
    lin: &Linearization,
    inputs: &[Quantity],
    q: &[f64],
    r: &[f64],
    period: f64,
    design: &DlqrDesign,
    format: MatrixFormat,
) -> String {
    let (q, r) = (diagonal(q), diagonal(r));
    let comment = format!(
        "discrete LQR at the sample time Ts = {period:?} s (zero-order hold), u[k] = u_eq - K (x[k] - x_eq), \
         minimizing the sum of x'Qx + u'Ru; {}, deviations from the equilibrium",
        variables(lin.coordinates, inputs)
    );
    let text = matrices_source(
        format,
        &comment,
        &[("Ad", &design.ad), ("Bd", &design.bd), ("Q", &q), ("R", &r), ("K", &design.k), ("P", &design.p)],
    );
    match format {
        MatrixFormat::Matlab => format!("{text}% check: [K2, P2] = dlqr(Ad, Bd, Q, R)\n"),
        MatrixFormat::NumPy => format!(
            "{text}# check: import scipy.linalg; P2 = scipy.linalg.solve_discrete_are(Ad, Bd, Q, R); \
             K2 = np.linalg.solve(R + Bd.T @ P2 @ Bd, Bd.T @ P2 @ Ad)\n"
        ),
        MatrixFormat::Latex => text,
    }
}

/// A steady-state Kalman filter as MATLAB, NumPy or LaTeX source: `A` and `B` (or the sampled
/// `Ad`, `Bd` at the loop's sample rate), `C`, the noise weights `W` (one per state) and `V`
/// (one per measured state) of `sampling`, the gain `L` and the error covariance `P`, with the
/// filter's law and the check in comments.
pub fn lqe_source(
    lin: &Linearization,
    inputs: &[Quantity],
    sampling: &LoopConfig,
    design: &KalmanDesign,
    format: MatrixFormat,
) -> String {
    let measured = sampling.measured();
    let v: Vec<f64> = measured.iter().map(|&i| sampling.v[i]).collect();
    let period = sampling.sample_rate.map(|rate| 1.0 / rate);
    let (w, v) = (diagonal(&sampling.w), diagonal(&v));
    let measured: Vec<Quantity> = measured.iter().map(|&i| lin.coordinates[i]).collect();
    let (law, [a_name, b_name], (a, b)) = match period {
        None => (
            "x_hat' = A x_hat + B u + L (y - C x_hat), for x' = A x + B u + w, y = C x + v (W, V their intensities)"
                .to_string(),
            ["A", "B"],
            (lin.a.clone(), lin.b.clone()),
        ),
        Some(t) => (
            format!(
                "x_hat[k] = x_pred + L (y[k] - C x_pred), x_pred = Ad x_hat[k-1] + Bd u[k-1], at the sample time \
                 Ts = {t:?} s (W, V covariances per sample; P before the update)"
            ),
            ["Ad", "Bd"],
            zoh(&lin.a, &lin.b, t),
        ),
    };
    let comment = format!(
        "Kalman filter: {law}; {}, y = [{}], deviations from the equilibrium",
        variables(lin.coordinates, inputs),
        names(&measured)
    );
    let text = matrices_source(
        format,
        &comment,
        &[
            (a_name, &a),
            (b_name, &b),
            ("C", &design.c),
            ("W", &w),
            ("V", &v),
            ("L", &design.l),
            ("P", &design.p),
        ],
    );
    match (format, period) {
        (MatrixFormat::Matlab, None) => format!("{text}% check: L2 = lqe(A, eye({}), C, W, V)\n", a.nrows()),
        (MatrixFormat::Matlab, Some(_)) => {
            format!("{text}% check: P2 = idare(Ad', C', W, V); L2 = P2 * C' / (C * P2 * C' + V)\n")
        }
        (MatrixFormat::NumPy, None) => format!(
            "{text}# check: import scipy.linalg; P2 = scipy.linalg.solve_continuous_are(A.T, C.T, W, V); L2 = P2 @ C.T @ np.linalg.inv(V)\n"
        ),
        (MatrixFormat::NumPy, Some(_)) => format!(
            "{text}# check: import scipy.linalg; P2 = scipy.linalg.solve_discrete_are(Ad.T, C.T, W, V); \
             L2 = P2 @ C.T @ np.linalg.inv(C @ P2 @ C.T + V)\n"
        ),
        (MatrixFormat::Latex, _) => text,
    }
}
