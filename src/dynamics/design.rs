//! Controller design: what a configuration asks for ([`ControlConfig`]) and how it becomes a
//! [`Controller`] for a model: open-loop signals as they are, LQR designed on the linearization
//! at the setpoint's equilibrium.

use super::control::{Controller, Feedback, Law, Signal, check_u_max};
use super::error::{Error, Result, spelled_enum};
use super::linearize::Linearization;
use super::lqr::{LqrDesign, lqr};
use super::model::Model;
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
    /// Open loop with the default inputs; the declared default weights and setpoint for LQR.
    pub fn new(spec: &SystemSpec) -> Self {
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
            Law::Feedback(Feedback { k, x_ref, u_eq })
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
            let design = lqr(&lin.a, &lin.b, &c.q, &c.r).ok()?;
            Some(LocusPoint { value, closed_loop: design.closed_loop })
        })
        .collect()
}
