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
