//! A complete, validated description of a run (system, parameters, initial state, controller,
//! integrator) and how it becomes a [`Simulation`]. The CLI, scenario files and the app all go
//! through here, so a value is checked once, in one place, with one kind of message.

use serde::{Deserialize, Serialize};

use super::control::{Controller, Feedback, Law, Signal};
use super::error::{Error, Result};
use super::integrate::{Integrator, Method};
use super::linearize::Linearization;
use super::lqr::{LqrDesign, lqr};
use super::model::Model;
use super::sim::{DescribeMode, Sim, Simulation};
use super::spec::{Quantity, QuantityKind, SpecJson, SystemSpec, fmt_num};
use super::systems::drone::{DroneMode, Rotor};
use super::systems::robot::Posture;
use super::systems::{Drone, Pendulum, Pulleys, Robot};

/// The four systems.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SystemKind {
    #[default]
    Pulleys,
    Pendulum,
    Drone,
    Robot,
}

impl SystemKind {
    pub const ALL: [Self; 4] = [Self::Pulleys, Self::Pendulum, Self::Drone, Self::Robot];

    pub fn spec(self) -> &'static SystemSpec {
        match self {
            Self::Pulleys => &super::systems::pulleys::SPEC,
            Self::Pendulum => &super::systems::pendulum::SPEC,
            Self::Drone => &super::systems::drone::SPEC,
            Self::Robot => &super::systems::robot::SPEC,
        }
    }

    pub fn name(self) -> &'static str {
        self.spec().name
    }

    pub fn from_name(name: &str) -> Result<Self> {
        Self::ALL.into_iter().find(|k| k.name() == name).ok_or_else(|| Error::UnknownSystem {
            name: name.to_string(),
            allowed: Self::ALL.iter().map(|k| k.name()).collect(),
        })
    }

    /// The default initial state for parameters `params` (public order).
    pub fn default_state(self, params: &[f64]) -> Vec<f64> {
        with_model!(self, |S, _N, _M| S::from_params(params).default_state())
    }

    /// The default input for parameters `params`.
    pub fn default_input(self, params: &[f64]) -> Vec<f64> {
        with_model!(self, |S, _N, _M| S::from_params(params).default_input().to_vec())
    }

    /// The declaration as `systems --format json` prints it.
    pub fn spec_json(self) -> SpecJson {
        SpecJson::new(self.spec(), &self.default_state(&self.spec().default_params()))
    }
}

/// Ties a model type to its [`SystemKind`].
pub trait Kind {
    const KIND: SystemKind;
}

impl Kind for Pulleys {
    const KIND: SystemKind = SystemKind::Pulleys;
}
impl Kind for Pendulum {
    const KIND: SystemKind = SystemKind::Pendulum;
}
impl Kind for Drone {
    const KIND: SystemKind = SystemKind::Drone;
}
impl Kind for Robot {
    const KIND: SystemKind = SystemKind::Robot;
}

impl DescribeMode for DroneMode {
    fn describe(&self) -> String {
        let mut parts = vec![match self.rotor {
            Rotor::Stuck => "rotor stuck",
            Rotor::Forward => "rotor turning",
            Rotor::Backward => "rotor turning backwards",
        }];
        if self.platform_grounded {
            parts.push("platform on the ground");
        }
        if self.load_grounded {
            parts.push("load on the ground");
        }
        parts.join(", ")
    }
}

impl DescribeMode for Posture {
    fn describe(&self) -> String {
        match self {
            Posture::Free => "upright or swinging".into(),
            Posture::Fallen { forward: true } => "fallen forward: lying on the floor".into(),
            Posture::Fallen { forward: false } => "fallen backward: lying on the floor".into(),
        }
    }
}

/// Runs `$body` with `$S` the model type and `$N`, `$M` its sizes for the system `$kind`.
macro_rules! with_model {
    ($kind:expr, |$S:ident, $N:ident, $M:ident| $body:expr) => {{
        use $crate::dynamics::setup::SystemKind as K;
        #[allow(non_upper_case_globals, unused)]
        match $kind {
            K::Pulleys => {
                type $S = $crate::dynamics::systems::Pulleys;
                const $N: usize = 6;
                const $M: usize = 1;
                $body
            }
            K::Pendulum => {
                type $S = $crate::dynamics::systems::Pendulum;
                const $N: usize = 6;
                const $M: usize = 0;
                $body
            }
            K::Drone => {
                type $S = $crate::dynamics::systems::Drone;
                const $N: usize = 5;
                const $M: usize = 1;
                $body
            }
            K::Robot => {
                type $S = $crate::dynamics::systems::Robot;
                const $N: usize = 4;
                const $M: usize = 1;
                $body
            }
        }
    }};
}
pub(crate) use with_model;

/// Open loop or LQR.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ControlMode {
    #[default]
    OpenLoop,
    Lqr,
}

impl ControlMode {
    pub fn as_str(self) -> &'static str {
        match self {
            Self::OpenLoop => "open-loop",
            Self::Lqr => "lqr",
        }
    }

    pub fn from_name(name: &str) -> Result<Self> {
        match name {
            "open-loop" => Ok(Self::OpenLoop),
            "lqr" => Ok(Self::Lqr),
            other => Err(Error::Malformed {
                what: "--control".into(),
                text: other.into(),
                expected: "one of: open-loop, lqr".into(),
            }),
        }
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
}

impl ControlConfig {
    pub fn new(kind: SystemKind) -> Self {
        let spec = kind.spec();
        Self {
            mode: ControlMode::OpenLoop,
            signals: vec![None; spec.inputs.len()],
            q: spec.default_q.to_vec(),
            r: spec.default_r.to_vec(),
            setpoint: spec.setpoints.iter().map(|q| q.default).collect(),
            u_max: None,
        }
    }
}

/// Checks one value against its declaration.
pub fn check_value(
    spec: &'static SystemSpec,
    kind: QuantityKind,
    q: &'static Quantity,
    value: f64,
) -> Result<()> {
    if value.is_finite() && q.range.contains(value) {
        Ok(())
    } else {
        Err(Error::OutOfRange { kind, system: spec.name, quantity: q, value })
    }
}

/// Checks every value of a list against its declaration.
pub fn check_values(spec: &'static SystemSpec, kind: QuantityKind, values: &[f64]) -> Result<()> {
    spec.list(kind).iter().zip(values).try_for_each(|(q, &v)| check_value(spec, kind, q, v))
}

/// Finds a declared name, or explains which names exist.
pub fn lookup(spec: &'static SystemSpec, kind: QuantityKind, name: &str) -> Result<usize> {
    spec.index(kind, name).ok_or_else(|| Error::UnknownName {
        kind,
        system: spec.name,
        name: name.to_string(),
        allowed: spec.names(kind),
    })
}

/// Checks the LQR weights: one per state and input, finite, `Q >= 0`, `R > 0`.
pub fn check_weights(spec: &'static SystemSpec, q: &[f64], r: &[f64]) -> Result<()> {
    let names = |kind| spec.names(kind).join(", ");
    if spec.inputs.is_empty() {
        return Err(Error::Unsupported(format!(
            "'{}' has no inputs, so it cannot be controlled; use --control open-loop",
            spec.name
        )));
    }
    if q.len() != spec.states.len() {
        return Err(Error::Weights(format!(
            "Q needs {} weights for '{}' (one per state: {}), got {}",
            spec.states.len(),
            spec.name,
            names(QuantityKind::State),
            q.len()
        )));
    }
    if r.len() != spec.inputs.len() {
        return Err(Error::Weights(format!(
            "R needs {} weights for '{}' (one per input: {}), got {}",
            spec.inputs.len(),
            spec.name,
            names(QuantityKind::Input),
            r.len()
        )));
    }
    for (w, s) in q.iter().zip(spec.states) {
        if !(w.is_finite() && *w >= 0.0) {
            return Err(Error::Weights(format!(
                "Q weight of state '{}' must be a finite number >= 0, got {}",
                s.name,
                fmt_num(*w)
            )));
        }
    }
    for (w, s) in r.iter().zip(spec.inputs) {
        if !(w.is_finite() && *w > 0.0) {
            return Err(Error::Weights(format!(
                "R weight of input '{}' must be a finite number > 0, got {}",
                s.name,
                fmt_num(*w)
            )));
        }
    }
    Ok(())
}

/// Linearization of a model at the equilibrium its setpoint picks.
pub fn linearize_model<S: Model<N, M>, const N: usize, const M: usize>(
    model: &S,
    setpoint: &[f64],
) -> Result<Linearization> {
    check_values(S::SPEC, QuantityKind::Setpoint, setpoint)?;
    let (x_eq, u_eq) = model.equilibrium(setpoint)?;
    let (a, b) = model.jacobians(&x_eq, &u_eq);
    Ok(Linearization::new(x_eq, u_eq, a, b))
}

/// LQR design for a model about the equilibrium its setpoint picks.
pub fn design_lqr<S: Model<N, M>, const N: usize, const M: usize>(
    model: &S,
    control: &ControlConfig,
) -> Result<(Linearization, LqrDesign)> {
    check_weights(S::SPEC, &control.q, &control.r)?;
    let lin = linearize_model(model, &control.setpoint)?;
    let design = lqr(&lin.a, &lin.b, &control.q, &control.r).map_err(|e| match e {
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
    if let Some(limit) = control.u_max
        && !(limit.is_finite() && limit > 0.0)
    {
        return Err(Error::Weights(format!("--u-max must be a finite number > 0, got {}", fmt_num(limit))));
    }
    let law = match control.mode {
        ControlMode::OpenLoop => {
            let defaults = model.default_input();
            let mut signals = defaults.map(Signal::constant);
            for (i, s) in control.signals.iter().enumerate().take(M) {
                if let Some(s) = s {
                    check_signal(S::SPEC, i, s)?;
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
            Law::Feedback(Feedback { k, x_ref, u_eq })
        }
    };
    Ok(Controller { law, u_max: control.u_max })
}

/// Checks an open-loop signal for one input (by index).
pub fn check_signal(spec: &'static SystemSpec, input: usize, s: &Signal) -> Result<()> {
    let q = &spec.inputs[input];
    let bad = |field: &str, allowed: &str, v: f64| {
        Err(Error::Weights(format!(
            "{field} of input '{}' of '{}' must be {allowed}, got {}",
            q.name,
            spec.name,
            fmt_num(v)
        )))
    };
    for (field, v) in [("offset", s.offset), ("amplitude", s.amplitude)] {
        if !v.is_finite() || v.abs() > 10.0 * q.range.max.abs().max(q.range.min.abs()) {
            return bad(field, &format!("finite, within ten times the input range {}", q.range_text()), v);
        }
    }
    if !(s.frequency.is_finite() && s.frequency > 0.0 && s.frequency <= 1e4) {
        return bad("frequency", "in (0, 10000] Hz", s.frequency);
    }
    if !s.delay.is_finite() || s.delay < 0.0 {
        return bad("delay", "a finite number >= 0 s", s.delay);
    }
    Ok(())
}

/// A full run description, every value validated where it is set.
#[derive(Clone, Debug, PartialEq)]
pub struct Setup {
    pub system: SystemKind,
    /// Parameter values in declaration order.
    pub params: Vec<f64>,
    /// Initial state overrides (public order); `None` takes the documented default.
    pub init: Vec<Option<f64>>,
    pub control: ControlConfig,
    pub integrator: Integrator,
}

impl Setup {
    pub fn new(system: SystemKind) -> Self {
        let spec = system.spec();
        Self {
            system,
            params: spec.default_params(),
            init: vec![None; spec.states.len()],
            control: ControlConfig::new(system),
            integrator: Integrator::rk4(spec.default_dt),
        }
    }

    pub fn spec(&self) -> &'static SystemSpec {
        self.system.spec()
    }

    /// Finds `name` among the declared quantities of `kind` and checks `value` against its range;
    /// returns its index.
    fn checked(&self, kind: QuantityKind, name: &str, value: f64) -> Result<usize> {
        let spec = self.spec();
        let i = lookup(spec, kind, name)?;
        check_value(spec, kind, &spec.list(kind)[i], value)?;
        Ok(i)
    }

    /// Sets one parameter by name, checked against its range.
    pub fn set_param(&mut self, name: &str, value: f64) -> Result<()> {
        let i = self.checked(QuantityKind::Parameter, name, value)?;
        self.params[i] = value;
        Ok(())
    }

    /// Sets one initial state value by name, checked against its range.
    pub fn set_init(&mut self, name: &str, value: f64) -> Result<()> {
        let i = self.checked(QuantityKind::State, name, value)?;
        self.init[i] = Some(value);
        Ok(())
    }

    /// Sets a constant open-loop input by name.
    pub fn set_input(&mut self, name: &str, value: f64) -> Result<()> {
        let i = self.checked(QuantityKind::Input, name, value)?;
        self.control.signals[i] = Some(Signal::constant(value));
        Ok(())
    }

    /// Sets one setpoint value by name.
    pub fn set_setpoint(&mut self, name: &str, value: f64) -> Result<()> {
        let i = self.checked(QuantityKind::Setpoint, name, value)?;
        self.control.setpoint[i] = value;
        Ok(())
    }

    /// Checks integrator settings.
    pub fn set_integrator(&mut self, integrator: Integrator) -> Result<()> {
        let Integrator { method, dt, rtol, atol } = integrator;
        if !(dt.is_finite() && dt > 0.0 && dt <= 0.1) {
            return Err(Error::Weights(format!("--dt must be in (0, 0.1] s, got {}", fmt_num(dt))));
        }
        if method == Method::Dopri5 {
            if !(rtol.is_finite() && (1e-14..=1e-1).contains(&rtol)) {
                return Err(Error::Weights(format!("--rtol must be in [1e-14, 0.1], got {}", fmt_num(rtol))));
            }
            if !(atol.is_finite() && atol > 0.0 && atol <= 1.0) {
                return Err(Error::Weights(format!("--atol must be in (0, 1], got {}", fmt_num(atol))));
            }
        }
        self.integrator = integrator;
        Ok(())
    }

    /// The initial state: defaults for these parameters, with the overrides applied.
    pub fn initial_state(&self) -> Vec<f64> {
        let mut x = self.system.default_state(&self.params);
        for (xi, o) in x.iter_mut().zip(&self.init) {
            if let Some(v) = o {
                *xi = *v;
            }
        }
        x
    }

    /// Validates everything together and starts the simulation at `t = 0`.
    pub fn build(&self) -> Result<Box<dyn Simulation>> {
        check_values(self.spec(), QuantityKind::Parameter, &self.params)?;
        let x = self.initial_state();
        check_values(self.spec(), QuantityKind::State, &x)?;
        with_model!(self.system, |S, N, M| {
            let model = S::from_params(&self.params);
            model
                .check_state(&x)
                .map_err(|reason| Error::ImpossibleState { system: self.spec().name, reason })?;
            let controller = build_controller(&model, &self.control)?;
            Ok(Box::new(Sim::<S, N, M>::new(model, &x, controller, self.integrator)) as Box<dyn Simulation>)
        })
    }

    /// Linearization at the setpoint's equilibrium.
    pub fn linearize(&self) -> Result<Linearization> {
        check_values(self.spec(), QuantityKind::Parameter, &self.params)?;
        with_model!(self.system, |S, N, M| linearize_model::<S, N, M>(
            &S::from_params(&self.params),
            &self.control.setpoint
        ))
    }

    /// LQR design at the setpoint's equilibrium with the configured weights.
    pub fn lqr(&self) -> Result<(Linearization, LqrDesign)> {
        check_values(self.spec(), QuantityKind::Parameter, &self.params)?;
        with_model!(self.system, |S, N, M| design_lqr::<S, N, M>(
            &S::from_params(&self.params),
            &self.control
        ))
    }
}
