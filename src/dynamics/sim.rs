//! A running simulation: a model, its hybrid mode, a controller and an integrator, stepped with
//! event location. [`Sim`] is generic and monomorphic in the hot loop; [`Simulation`] is the
//! object-safe face the app, the CLI and the renderer use.

use super::control::Controller;
use super::design::{ControlConfig, build_controller};
use super::error::{Error, Result};
use super::integrate::{Integrator, Method, dopri5_step, error_norm, rk4_step};
use super::model::{Event, Model};
use super::spec::{QuantityKind, SystemSpec, check_values};
use super::systems::{Kind, SystemKind};

/// Guard crossings are located to within this time [s].
pub const EVENT_TIME_TOL: f64 = 5e-10;

/// At most this many mode switches inside one step; a further one waits for the next step
/// (protects against Zeno cascades).
const MAX_SWITCHES_PER_STEP: usize = 16;

/// Counters of work done.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    /// Accepted steps.
    pub steps: u64,
    /// Rejected trial steps (adaptive integrator).
    pub rejected: u64,
}

/// A simulation of model `S` with `N` integrated states and `M` inputs.
#[derive(Clone, Debug)]
pub struct Sim<S: Model<N, M>, const N: usize, const M: usize> {
    model: S,
    t: f64,
    y: [f64; N],
    mode: S::Mode,
    aux: S::Aux,
    controller: Controller<N, M>,
    integrator: Integrator,
    /// Proposed next step of the adaptive integrator [s].
    h_next: f64,
    events: Vec<Event>,
    stats: Stats,
}

impl<S: Model<N, M>, const N: usize, const M: usize> Sim<S, N, M> {
    /// Starts at public state `x` (validated by the caller) at `t = 0`.
    pub fn new(model: S, x: &[f64], controller: Controller<N, M>, integrator: Integrator) -> Self {
        let y = model.to_internal(x);
        let aux = model.initial_aux(x);
        let u = controller.eval(0.0, &y);
        let mode = model.mode_at(&y, &u);
        Self {
            model,
            t: 0.0,
            y,
            mode,
            aux,
            controller,
            h_next: integrator.dt,
            integrator,
            events: Vec::new(),
            stats: Stats::default(),
        }
    }

    pub fn time(&self) -> f64 {
        self.t
    }

    /// Integrated state.
    pub fn internal_state(&self) -> &[f64; N] {
        &self.y
    }

    pub fn mode(&self) -> S::Mode {
        self.mode
    }

    /// Swaps the controller; the state carries on.
    pub fn set_controller(&mut self, controller: Controller<N, M>) {
        self.controller = controller;
        self.resync_mode();
    }

    pub fn set_integrator(&mut self, integrator: Integrator) {
        self.integrator = integrator;
        self.h_next = integrator.dt;
    }

    /// Replaces the parameters, keeping the public state.
    pub fn set_model(&mut self, model: S) {
        let mut x = vec![0.0; S::SPEC.states.len()];
        self.model.to_public(&self.y, &self.aux, &mut x);
        self.y = model.to_internal(&x);
        self.model = model;
        self.resync_mode();
    }

    /// Re-derives the mode after an edit, so a change of input or parameters takes effect
    /// (a rotor that the new voltage frees, say) at the next step's event check.
    fn resync_mode(&mut self) {
        let u = self.controller.eval(self.t, &self.y);
        if self.model.guard(self.mode, &self.y, &u) < 0.0 {
            self.mode = self.model.switch(self.mode, self.t, &mut self.y, &u, &mut self.events);
        }
    }

    pub fn input_now(&self) -> [f64; M] {
        self.controller.eval(self.t, &self.y)
    }

    pub fn energy(&self) -> f64 {
        self.model.energy(&self.y, &self.input_now())
    }

    pub fn events(&self) -> &[Event] {
        &self.events
    }

    pub fn stats(&self) -> Stats {
        self.stats
    }

    pub fn public_state_into(&self, x: &mut [f64]) {
        self.model.to_public(&self.y, &self.aux, x);
    }

    /// Takes `n` RK4 steps of the configured `dt`. The hot loop of the app and benchmarks.
    pub fn rk4_steps(&mut self, n: usize) -> Result<()> {
        let h = self.integrator.dt;
        for _ in 0..n {
            self.rk4_step_with_events(h)?;
        }
        Ok(())
    }

    /// Advances to time `t_end` [s] exactly. RK4 takes equal steps no longer than `dt`;
    /// Dormand–Prince adapts its step to the tolerances. On divergence the state stays at the
    /// last good step and an error says when.
    pub fn advance_to(&mut self, t_end: f64) -> Result<()> {
        if t_end.is_nan() || t_end <= self.t {
            return Ok(());
        }
        match self.integrator.method {
            Method::Rk4 => {
                let span = t_end - self.t;
                let steps = ((span / self.integrator.dt) * (1.0 - 1e-12)).ceil().max(1.0);
                let h = span / steps;
                for _ in 0..steps as u64 {
                    self.rk4_step_with_events(h)?;
                }
            }
            Method::Dopri5 => self.dopri5_to(t_end)?,
        }
        self.t = t_end;
        Ok(())
    }

    /// One step of the configured integrator (RK4: `dt`; Dormand–Prince: one accepted step of
    /// at most `dt`).
    pub fn step(&mut self) -> Result<()> {
        match self.integrator.method {
            Method::Rk4 => self.rk4_step_with_events(self.integrator.dt),
            Method::Dopri5 => {
                let t_end = self.t + self.integrator.dt;
                self.dopri5_to(t_end)
            }
        }
    }

    #[inline]
    fn rk4_step_with_events(&mut self, h: f64) -> Result<()> {
        let y_new = rk4_step(&self.model, self.mode, &self.controller, self.t, &self.y, h);
        if !S::HYBRID {
            return self.accept(h, y_new);
        }
        self.finish_step_with_events(h, y_new, |sim, sub| {
            rk4_step(&sim.model, sim.mode, &sim.controller, sim.t, &sim.y, sub)
        })
    }

    fn dopri5_to(&mut self, t_end: f64) -> Result<()> {
        let Integrator { rtol, atol, .. } = self.integrator;
        while t_end - self.t > 1e-14 * t_end.abs().max(1.0) {
            let remaining = t_end - self.t;
            let truncated = self.h_next >= remaining;
            let h = self.h_next.min(remaining);
            let (y5, err) = dopri5_step(&self.model, self.mode, &self.controller, self.t, &self.y, h);
            let norm = error_norm(&self.y, &y5, &err, rtol, atol);
            // Step-size control with safety factor 0.9 and growth limited to [0.2, 5].
            let factor = if norm == 0.0 { 5.0 } else { (0.9 * libm::pow(norm, -0.2)).clamp(0.2, 5.0) };
            if norm <= 1.0 && y5.iter().all(|v| v.is_finite()) {
                if !(truncated && factor >= 1.0) {
                    self.h_next = h * factor;
                }
                if S::HYBRID {
                    self.finish_step_with_events(h, y5, |sim, sub| {
                        dopri5_step(&sim.model, sim.mode, &sim.controller, sim.t, &sim.y, sub).0
                    })?;
                } else {
                    self.accept(h, y5)?;
                }
            } else {
                self.stats.rejected += 1;
                self.h_next = h * factor.min(0.5);
                if self.h_next < 1e-14 * self.t.abs().max(1.0) {
                    return Err(Error::Diverged { system: S::SPEC.name, t: self.t });
                }
            }
        }
        Ok(())
    }

    /// Commits a step of size `h` ending at `y_new`, unless a guard fires inside it: then the
    /// crossing is bracketed by re-stepping from the step's start (`step(sim, sub)` gives the
    /// state after `sub` seconds), bisected to [`EVENT_TIME_TOL`], the mode switches there,
    /// and the rest of the step is integrated in the new mode.
    fn finish_step_with_events(
        &mut self,
        h: f64,
        mut y_new: [f64; N],
        step: impl Fn(&Self, f64) -> [f64; N],
    ) -> Result<()> {
        let mut remaining = h;
        for _ in 0..MAX_SWITCHES_PER_STEP {
            let u_new = if self.model.guard_reads_input(self.mode) {
                self.controller.eval(self.t + remaining, &y_new)
            } else {
                [0.0; M]
            };
            if self.model.guard(self.mode, &y_new, &u_new) >= 0.0 {
                return self.accept(remaining, y_new);
            }
            let (mut lo, mut hi, mut y_hi) = (0.0, remaining, y_new);
            while hi - lo > EVENT_TIME_TOL {
                let mid = 0.5 * (lo + hi);
                let y_mid = step(self, mid);
                let u_mid = self.controller.eval(self.t + mid, &y_mid);
                if self.model.guard(self.mode, &y_mid, &u_mid) < 0.0 {
                    hi = mid;
                    y_hi = y_mid;
                } else {
                    lo = mid;
                }
            }
            check_finite::<S, N, M>(&y_hi, self.t)?;
            self.t += hi;
            self.y = y_hi;
            self.model.project(&mut self.y);
            let u = self.controller.eval(self.t, &self.y);
            self.mode = self.model.switch(self.mode, self.t, &mut self.y, &u, &mut self.events);
            self.model.update_aux(&self.y, &mut self.aux);
            remaining -= hi;
            if remaining <= EVENT_TIME_TOL {
                self.stats.steps += 1;
                return Ok(());
            }
            y_new = step(self, remaining);
        }
        // Too many switches in one step: take the rest without further checks this step.
        self.accept(remaining, y_new)
    }

    #[inline]
    fn accept(&mut self, h: f64, mut y_new: [f64; N]) -> Result<()> {
        check_finite::<S, N, M>(&y_new, self.t)?;
        self.model.project(&mut y_new);
        self.y = y_new;
        self.t += h;
        self.model.update_aux(&self.y, &mut self.aux);
        self.stats.steps += 1;
        Ok(())
    }
}

#[inline]
fn check_finite<S: Model<N, M>, const N: usize, const M: usize>(y: &[f64; N], t: f64) -> Result<()> {
    if y.iter().all(|v| v.is_finite()) { Ok(()) } else { Err(Error::Diverged { system: S::SPEC.name, t }) }
}

/// The object-safe face of a running simulation.
pub trait Simulation: Send + Sync + std::fmt::Debug {
    fn system(&self) -> SystemKind;
    fn spec(&self) -> &'static SystemSpec {
        self.system().spec()
    }
    /// Simulated time [s].
    fn t(&self) -> f64;
    /// Public state, in `spec().states` order.
    fn state(&self) -> Vec<f64>;
    /// Inputs now, in `spec().inputs` order.
    fn input(&self) -> Vec<f64>;
    /// Parameter values in declaration order.
    fn params(&self) -> Vec<f64>;
    /// Energy [J] (see [`Model::energy`]).
    fn energy(&self) -> f64;
    /// Whether energy is conserved under the current parameters and controller.
    fn conserves_energy(&self) -> bool;
    /// A second conserved quantity `(name, unit, value)`, if the system has one.
    fn momentum(&self) -> Option<(&'static str, &'static str, f64)>;
    /// Mode switches so far.
    fn events(&self) -> &[Event];
    /// The hybrid mode in words (`"rotor stuck, load on the ground"`), empty when smooth.
    fn mode_text(&self) -> String;
    fn stats(&self) -> Stats;
    fn integrator(&self) -> Integrator;

    /// Advances to `t_end` [s] exactly.
    fn advance_to(&mut self, t_end: f64) -> Result<()>;
    /// One step of the configured integrator.
    fn step(&mut self) -> Result<()>;
    /// Swaps the controller (designing the LQR gain if asked); on error the old one stays.
    fn set_control(&mut self, control: &ControlConfig) -> Result<()>;
    /// Replaces the parameters (validated), keeping the state; the controller is redesigned.
    fn set_params(&mut self, params: &[f64], control: &ControlConfig) -> Result<()>;
    fn set_integrator(&mut self, integrator: Integrator);
    fn clone_box(&self) -> Box<dyn Simulation>;
    /// A fresh simulation with the same model, controller and integrator, at `t = 0` from
    /// public state `x` (unchecked: the caller validates it).
    fn restarted_at(&self, x: &[f64]) -> Box<dyn Simulation>;
}

impl Clone for Box<dyn Simulation> {
    fn clone(&self) -> Self {
        self.clone_box()
    }
}

impl<S, const N: usize, const M: usize> Simulation for Sim<S, N, M>
where
    S: Model<N, M> + Kind,
{
    fn system(&self) -> SystemKind {
        S::KIND
    }

    fn t(&self) -> f64 {
        self.t
    }

    fn state(&self) -> Vec<f64> {
        let mut x = vec![0.0; S::SPEC.states.len()];
        self.public_state_into(&mut x);
        x
    }

    fn input(&self) -> Vec<f64> {
        self.input_now().to_vec()
    }

    fn params(&self) -> Vec<f64> {
        self.model.params()
    }

    fn energy(&self) -> f64 {
        Sim::energy(self)
    }

    fn conserves_energy(&self) -> bool {
        self.model.conserves_energy() && self.controller.is_constant()
    }

    fn momentum(&self) -> Option<(&'static str, &'static str, f64)> {
        self.model.momentum(&self.y)
    }

    fn events(&self) -> &[Event] {
        &self.events
    }

    fn mode_text(&self) -> String {
        self.model.describe_mode(self.mode)
    }

    fn stats(&self) -> Stats {
        self.stats
    }

    fn integrator(&self) -> Integrator {
        self.integrator
    }

    fn advance_to(&mut self, t_end: f64) -> Result<()> {
        Sim::advance_to(self, t_end)
    }

    fn step(&mut self) -> Result<()> {
        Sim::step(self)
    }

    fn set_control(&mut self, control: &ControlConfig) -> Result<()> {
        let controller = build_controller(&self.model, control)?;
        self.set_controller(controller);
        Ok(())
    }

    fn set_params(&mut self, params: &[f64], control: &ControlConfig) -> Result<()> {
        check_values(S::SPEC, QuantityKind::Parameter, params)?;
        let model = S::from_params(params);
        let controller = build_controller(&model, control)?;
        self.set_model(model);
        self.set_controller(controller);
        Ok(())
    }

    fn set_integrator(&mut self, integrator: Integrator) {
        Sim::set_integrator(self, integrator);
    }

    fn clone_box(&self) -> Box<dyn Simulation> {
        Box::new(self.clone())
    }

    fn restarted_at(&self, x: &[f64]) -> Box<dyn Simulation> {
        Box::new(Sim::new(self.model.clone(), x, self.controller, self.integrator))
    }
}
