//! A running simulation: a model, its hybrid mode, a controller and an integrator, stepped with
//! event location. [`Sim`] is generic and monomorphic in the hot loop; [`Simulation`] is the
//! object-safe face the app, the CLI and the renderer use.
//!
//! A run never reports a wrong answer as a success: it stops with its last good state and the
//! reason ([`Error::Diverged`]) when a state becomes non-finite or leaves its declared range by
//! far, when the model finds the state outside its domain (a body below the ground), or when
//! events chatter.

use std::borrow::Cow;

use super::control::{Controller, Disturbance, Kick};
use super::design::ControlConfig;
use super::digital::Digital;
use super::error::{Breakdown, Error, Result};
use super::integrate::{
    ClosedLoop, Integrator, Method, Step, dopri5_step, error_norm, external_at, rk4_step,
};
use super::model::{Event, External, Model};
use super::spec::SystemSpec;
use super::systems::SystemKind;

/// Guard crossings are located to within this time [s].
pub const EVENT_TIME_TOL: f64 = 5e-10;

/// At most this many mode switches inside one step: the step then ends at the last of them,
/// and the next one goes on from there (a Zeno cascade cannot hold a step forever).
const MAX_SWITCHES_PER_STEP: usize = 16;

/// More than this many mode switches within [`CHATTER_WINDOW`] of simulated time stop the run:
/// the events chatter (a Zeno cascade, or a step too large for a contact).
pub const CHATTER_EVENTS: usize = 200;
/// The window over which chattering events are counted [s].
pub const CHATTER_WINDOW: f64 = 0.1;

/// A state value beyond this many times the larger bound of its declared range has left the
/// model's domain (a blow-up caught before it overflows).
const FAR_OUTSIDE: f64 = 1e3;

/// What [`Sim::lane_state`] hands a batch: time, integrated state, work, steps, whether an input
/// was beyond its range.
pub(crate) type LaneState<const N: usize> = (f64, [f64; N], f64, u64, bool);

/// Integrated values below [`NEAR_ZERO`] decay towards zero; once all of them are below
/// `FLUSH_BELOW`, they are set to exactly zero together, after the step. A state that decays
/// (a balanced robot) would otherwise become subnormal floats after some hundred seconds,
/// where each operation costs ten to a hundred times more; wasm has no flush-to-zero mode, so
/// it is done here, the same way everywhere. Nothing in these systems is meaningful at this
/// scale, products of three such values stay normal, and since the decaying part vanishes as a
/// whole, no flushed value is one that another tiny value would still have driven.
const FLUSH_BELOW: f64 = 1e-100;
const NEAR_ZERO: f64 = 1e-50;
/// Whether a run of a batch has settled (see [`super::batch::Jobs::settled`]): the time [s]
/// and the loop's state ([`Sim::loop_state_into`]: the public state, then in a sampled loop
/// with a delay the inputs on their way).
pub type Settled<'a> = dyn Fn(f64, &[f64]) -> bool + 'a;

/// How often a batch's [`super::batch::Jobs::settled`] is asked, in accepted steps (by the
/// run's step count, so a lane and the scalar path ask at the same steps); a sampled run asks
/// at sample instants about as often.
pub const SETTLE_EVERY: u64 = 32;

/// The flush looks every this many accepted steps (the decay between looks is far too small to
/// reach subnormal numbers from `FLUSH_BELOW`).
pub(crate) const FLUSH_EVERY: u64 = 64;

/// The adaptive step's next size relative to this one, from the error norm of this one (at most
/// 1 accepts it): the fifth-order controller `0.9 norm^(-1/5)`, bounded to [0.2, 5], for
/// rejected steps too (a step just over the tolerance shrinks by about a tenth, not a half).
pub fn step_factor(norm: f64) -> f64 {
    if norm == 0.0 {
        5.0
    } else if norm.is_finite() {
        (0.9 * libm::pow(norm, -0.2)).clamp(0.2, 5.0)
    } else {
        0.2
    }
}

/// Sets the decaying part of a state to exactly zero once all of it is negligible (see
/// [`FLUSH_BELOW`]).
#[inline]
pub(crate) fn flush_tiny<const N: usize>(y: &mut [f64; N]) {
    let mut largest = 0.0;
    for v in y.iter() {
        let a = v.abs();
        if a < NEAR_ZERO && a > largest {
            largest = a;
        }
    }
    if largest != 0.0 && largest < FLUSH_BELOW {
        for v in y.iter_mut() {
            if v.abs() < NEAR_ZERO {
                *v = 0.0;
            }
        }
    }
}

/// `model` as it acts at time `t` [s]: with `disturbance`'s force then, where one acts.
fn acting<'a, S: Model<N, M>, const N: usize, const M: usize>(
    model: &'a S,
    disturbance: Option<&Disturbance>,
    push: Option<External>,
    t: f64,
) -> Cow<'a, S> {
    match (disturbance, push) {
        (None, None) => Cow::Borrowed(model),
        (d, p) => Cow::Owned(model.with_external(external_at(d, p, t))),
    }
}

/// What a step that meets an event does with the rest of its interval.
#[derive(Clone, Copy, PartialEq, Eq)]
enum AfterEvent {
    /// Integrate the rest in the new mode (fixed step).
    Continue,
    /// End the step at the event: the adaptive integrator chooses its next step with its error
    /// control, in the new mode.
    Stop,
}

/// How [`Sim::advance_to`] divides a span into RK4 steps: to the points `n dt` of one grid,
/// counted from `t = 0`, that lie in between, then to `t_end` (where an output asked for a
/// grid point, [`on_grid`] made `t_end` that point). A run stopped and resumed at grid points
/// (an output row, a frame of the page) thus takes the very steps of a run that never
/// stopped, and ends in the same bits: the output times do not change the trajectory.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Rk4Plan {
    /// The grid index before the first step's end, as a float (exact: far below 2^53).
    pub first: f64,
    pub dt: f64,
    pub t_end: f64,
    pub steps: u64,
}

/// The largest float below `t` (`t` finite and positive): where a signal that jumps at `t`
/// still has its earlier value.
fn just_before(t: f64) -> f64 {
    if t > 0.0 { f64::from_bits(t.to_bits() - 1) } else { t }
}

/// How near a grid point a time counts as that point: far below a step, far above the
/// rounding of `n dt` (1e-6 of a step; at least [`EVENT_TIME_TOL`]).
pub fn grid_tol(dt: f64) -> f64 {
    (1e-6 * dt).max(EVENT_TIME_TOL)
}

/// `t` as the grid point `n dt` it is within [`grid_tol`] of (as that point's own bits), or
/// `t` itself.
pub fn on_grid(t: f64, dt: f64) -> f64 {
    let n = libm::round(t / dt);
    let point = n * dt;
    if (t - point).abs() <= grid_tol(dt) { point } else { t }
}

/// The last grid point at or before `t` (to within [`grid_tol`]).
pub fn grid_point_before(t: f64, dt: f64) -> f64 {
    libm::floor((t + grid_tol(dt)) / dt) * dt
}

/// The first grid point past `t` (beyond [`grid_tol`]).
pub fn next_grid_point(t: f64, dt: f64) -> f64 {
    (libm::floor((t + grid_tol(dt)) / dt) + 1.0) * dt
}

impl Rk4Plan {
    pub fn new(t0: f64, t_end: f64, dt: f64) -> Self {
        let tol = grid_tol(dt);
        // The grid points strictly inside, clear of both ends.
        let lo = libm::floor((t0 + tol) / dt) + 1.0;
        let hi = libm::ceil((t_end - tol) / dt) - 1.0;
        let inner = (hi - lo + 1.0).max(0.0);
        Self { first: lo - 1.0, dt, t_end, steps: inner as u64 + 1 }
    }

    /// Where step `k` (from 1) ends [s].
    #[inline]
    pub fn target(&self, k: u64) -> f64 {
        if k == self.steps { self.t_end } else { (self.first + k as f64) * self.dt }
    }
}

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
    /// While [`Sim::advance_naturally`] runs, the time no adaptive step may end after [s]: the
    /// run stops before such a step instead of cutting it short (infinite otherwise).
    pause_after: f64,
    /// While a step that ends on a jump of a signal is taken, the time just before the jump
    /// ([`ClosedLoop::until`]); infinite otherwise.
    signals_until: f64,
    events: Vec<Event>,
    stats: Stats,
    /// Work the inputs did on the mechanics since the start [J].
    work: f64,
    /// Per integrated value, the magnitude beyond which it has left its declared range by far.
    far: [f64; N],
    /// Start of the current chatter window [s] and the number of events before it.
    chatter_since: f64,
    chatter_base: usize,
    /// The discrete part of a sampled loop; then `controller` holds its output.
    digital: Option<Box<Digital<N, M>>>,
    /// A force from outside on one of the model's forced coordinates.
    disturbance: Option<Disturbance>,
    /// The forces from outside besides the disturbance: the hand's and the kicks' acting now.
    push: Option<External>,
    /// Constant forces from outside, one per forced coordinate (a drag with the pointer).
    hand: Option<External>,
    /// Kicks to give (all of them: those past, acting and to come).
    kicks: Vec<Kick>,
    /// Whether each accepted step's input is held against the inputs' declared ranges (see
    /// [`Sim::watch_inputs`]); off by default, so that a step costs nothing for it.
    watch_inputs: bool,
    /// Whether an input was beyond its declared range at the start or at the end of an
    /// accepted step, while watched.
    input_beyond: bool,
}

impl<S: Model<N, M>, const N: usize, const M: usize> Sim<S, N, M> {
    /// Starts at public state `x` (validated by the caller) at `t = 0`.
    pub fn new(model: S, x: &[f64], controller: Controller<N, M>, integrator: Integrator) -> Self {
        let mut y = model.to_internal(x);
        let aux = model.initial_aux(x);
        let u = controller.eval(0.0, &y);
        let mode = model.settle(None, &mut y, &u);
        // The bounds apply where the integrated state is the public one (all but the pendulum,
        // whose Cartesian state the sphere keeps bounded).
        let mut far = [f64::INFINITY; N];
        if S::SPEC.states.len() == N {
            for (bound, q) in far.iter_mut().zip(S::SPEC.states) {
                *bound = FAR_OUTSIDE * q.range.min.abs().max(q.range.max.abs());
            }
        }
        Self {
            model,
            t: 0.0,
            y,
            mode,
            aux,
            controller,
            h_next: integrator.dt,
            pause_after: f64::INFINITY,
            signals_until: f64::INFINITY,
            integrator,
            events: Vec::new(),
            stats: Stats::default(),
            work: 0.0,
            far,
            chatter_since: 0.0,
            chatter_base: 0,
            digital: None,
            disturbance: None,
            push: None,
            hand: None,
            kicks: Vec::new(),
            watch_inputs: false,
            input_beyond: false,
        }
    }

    /// Sets the force from outside (validated by the caller), or none; the mode is re-derived
    /// with it (a push that lifts a grounded body).
    pub fn set_disturbance(&mut self, disturbance: Option<Disturbance>) {
        if self.disturbance != disturbance {
            self.disturbance = disturbance;
            self.resync_mode();
        }
    }

    /// Sets constant forces from outside (one per forced coordinate, N or N m; missing ones 0),
    /// or none: what a drag with the pointer applies until the next call. Non-finite values
    /// count as none.
    pub fn set_push(&mut self, forces: Option<&[f64]>) {
        let push = forces
            .map(|f| External { forces: std::array::from_fn(|i| f.get(i).copied().unwrap_or(0.0)) })
            .filter(|p| p.forces.iter().all(|f| f.is_finite()));
        if self.hand != push {
            self.hand = push;
            self.update_push();
        }
    }

    /// Sets the kicks to give (validated by the caller: see [`super::design::check_kick`]);
    /// one acting now acts at once. The integration stops where each starts and ends.
    pub fn set_kicks(&mut self, kicks: &[Kick]) {
        if self.kicks != kicks {
            self.kicks = kicks.to_vec();
            self.update_push();
        }
    }

    /// The kicks given and to give.
    pub fn kicks(&self) -> &[Kick] {
        &self.kicks
    }

    /// The first start or end of a kick after now [s] (infinite where none is left).
    fn next_kick_edge(&self) -> f64 {
        self.kicks.iter().flat_map(|k| [k.at, k.end()]).filter(|e| *e > self.t).fold(f64::INFINITY, f64::min)
    }

    /// The first jump after now of a signal in the equations (an open-loop input's, the
    /// disturbance's) [s], if any: infinite where there is none.
    pub fn next_signal_edge(&self) -> f64 {
        let pushed = self.disturbance.as_ref().and_then(|d| d.signal.next_edge(self.t));
        match (self.controller.next_edge(self.t), pushed) {
            (Some(a), Some(b)) => a.min(b),
            (a, b) => a.or(b).unwrap_or(f64::INFINITY),
        }
    }

    /// The forces from outside now besides the disturbance: the hand's and the kicks' acting
    /// now, summed; the mode is re-derived when they change.
    fn update_push(&mut self) {
        let t = self.t;
        let kicked = self
            .kicks
            .iter()
            .filter(|k| k.acts_at(t))
            .map(|k| External::on(k.coordinate, k.force()))
            .reduce(External::plus);
        let push = match (self.hand, kicked) {
            (Some(h), Some(k)) => Some(h.plus(k)),
            (h, k) => h.or(k),
        };
        if self.push != push {
            self.push = push;
            self.resync_mode();
        }
    }

    /// The constant forces from outside acting now (the hand's and the kicks'), where some act.
    pub fn push(&self) -> Option<External> {
        self.push
    }

    /// The force from outside, where one acts.
    pub fn disturbance(&self) -> Option<&Disturbance> {
        self.disturbance.as_ref()
    }

    /// The disturbance's force now, where one acts (in its coordinate's unit).
    pub fn disturbance_now(&self) -> Option<f64> {
        self.disturbance.map(|d| d.signal.at(self.t))
    }

    /// The model as it acts at time `t` [s]: with the disturbance's force then, where one acts.
    fn model_at(&self, t: f64) -> Cow<'_, S> {
        acting(&self.model, self.disturbance.as_ref(), self.push, t)
    }

    /// Starts at public state `x` at `t = 0` under `law`, sampled by `digital` where given
    /// (see [`super::design::build_loop`]): its first sample is taken now.
    pub fn with_loop(
        model: S,
        x: &[f64],
        law: Controller<N, M>,
        digital: Option<Digital<N, M>>,
        integrator: Integrator,
    ) -> Self {
        let Some(mut digital) = digital else { return Self::new(model, x, law, integrator) };
        let u = digital.sample(0.0, x, |p| model.to_internal(p));
        let mut sim = Self::new(model, x, Controller::constant(u), integrator);
        sim.digital = Some(Box::new(digital));
        sim
    }

    /// A fresh run like this one from public state `x` at `t = 0`: the same model, law,
    /// integrator, disturbance and kicks, the sampled loop from its start (no hand's push).
    pub fn restarted(&self, x: &[f64]) -> Self {
        self.restarted_carrying(x, &[])
    }

    /// [`Sim::restarted`] with `inputs` on their way (see [`Digital::preload`]: the first
    /// sample, taken at the start, applies the first of them); without a delay the same as
    /// `restarted`.
    pub fn restarted_carrying(&self, x: &[f64], inputs: &[f64]) -> Self {
        let digital = self.digital().map(|d| {
            let mut d = d.fresh();
            d.preload(inputs);
            d
        });
        let mut sim = Self::with_loop(self.model.clone(), x, *self.law(), digital, self.integrator);
        sim.set_disturbance(self.disturbance);
        sim.set_kicks(&self.kicks);
        sim.watch_inputs(self.watch_inputs);
        sim
    }

    /// Holds the input against the inputs' declared ranges from now on (at the current state,
    /// then at the end of each accepted step and at each event), or stops: what a
    /// region-of-attraction map asks of its runs, whose controller may need more than the
    /// actuator was declared for. [`Sim::input_beyond`] says whether it did.
    pub fn watch_inputs(&mut self, on: bool) {
        self.watch_inputs = on;
        if on {
            self.note_input(&self.controller.eval(self.t, &self.y));
        }
    }

    /// Whether the input was beyond an input's declared range while watched
    /// ([`Sim::watch_inputs`]).
    pub fn input_beyond(&self) -> bool {
        self.input_beyond
    }

    /// Notes whether input `u` lies beyond a declared range (a non-finite input is the run's
    /// own failure, not this).
    #[inline]
    fn note_input(&mut self, u: &[f64; M]) {
        for (q, &v) in S::SPEC.inputs.iter().zip(u) {
            self.input_beyond |= super::control::beyond_range(q, v);
        }
    }

    /// The loop's state in the public states, then the inputs on their way where a delay
    /// holds some ([`Digital::on_the_way_into`]), into `x` (its contents replaced).
    pub fn loop_state_into(&self, x: &mut Vec<f64>) {
        x.clear();
        x.resize(S::SPEC.states.len(), 0.0);
        self.public_state_into(x);
        if let Some(d) = self.digital() {
            d.on_the_way_into(x);
        }
    }

    /// The observer's estimate of the public state, where one runs.
    pub fn estimate(&self) -> Option<Vec<f64>> {
        self.digital().and_then(|d| d.estimate()).map(<[f64]>::to_vec)
    }

    /// The controller's last measurement (public states, NaN where not measured), where the
    /// loop is sampled.
    pub fn measurement(&self) -> Option<Vec<f64>> {
        self.digital().map(|d| d.measurement().to_vec())
    }

    /// The discrete part of the loop, where it is sampled.
    pub fn digital(&self) -> Option<&Digital<N, M>> {
        self.digital.as_deref()
    }

    /// The law the controller evaluates (at each sample, where the loop is sampled).
    pub fn law(&self) -> &Controller<N, M> {
        self.digital.as_ref().map_or(&self.controller, |d| d.law())
    }

    /// Swaps the law and the loop's discrete part; the state carries on, and so do the noise,
    /// the estimate and the inputs on their way when the loop stays sampled.
    pub fn set_loop(&mut self, law: Controller<N, M>, digital: Option<Digital<N, M>>) {
        match digital {
            None => {
                self.digital = None;
                self.set_controller(law);
            }
            Some(mut d) => {
                match &self.digital {
                    Some(old) => d.carry_on_from(old, self.t),
                    None => d.start_at(self.t),
                }
                // The input applied now stays until the next sample.
                let held = self.input_now();
                self.digital = Some(Box::new(d));
                self.set_controller(Controller::constant(held));
            }
        }
    }

    /// Takes the sample that is due: the controller's new input is held from now.
    fn take_sample(&mut self) {
        let Some(digital) = self.digital.as_mut() else { return };
        let mut x = vec![0.0; S::SPEC.states.len()];
        self.model.to_public(&self.y, &self.aux, &mut x);
        let model = &self.model;
        let t = digital.next_time();
        let u = digital.sample(t, &x, |p| model.to_internal(p));
        self.controller = Controller::constant(u);
        self.resync_mode();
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

    /// Replaces the model keeping the integrated state as it is (the linear ghost, whose
    /// integrated state is its own coordinates, when it is re-linearized).
    pub fn set_model_keeping_internal(&mut self, model: S) {
        self.model = model;
        let u = self.controller.eval(self.t, &self.y);
        self.mode = acting(&self.model, self.disturbance.as_ref(), self.push, self.t).settle(
            Some(self.mode),
            &mut self.y,
            &u,
        );
    }

    /// Moves the start to time `t` [s] (a run begun where another one is).
    pub fn start_at(&mut self, t: f64) {
        self.t = t;
        self.chatter_since = t;
        if let Some(d) = self.digital.as_mut() {
            d.start_at(t);
        }
        self.update_push();
    }

    /// The part of the state a batch keeps in its arrays while a lane steps there: time,
    /// integrated state, the inputs' work, accepted steps, whether an input was beyond its
    /// range.
    pub(crate) fn lane_state(&self) -> LaneState<N> {
        (self.t, self.y, self.work, self.stats.steps, self.input_beyond)
    }

    /// Puts back what [`Sim::lane_state`] gave, after the batch stepped it.
    pub(crate) fn set_lane_state(&mut self, (t, y, work, steps, beyond): LaneState<N>) {
        (self.t, self.y, self.work, self.stats.steps, self.input_beyond) = (t, y, work, steps, beyond);
    }

    /// Whether the inputs are watched ([`Sim::watch_inputs`]).
    pub(crate) fn watches_inputs(&self) -> bool {
        self.watch_inputs
    }

    /// What [`Sim::accept`] checks a stepped state against: the bound of each value.
    pub(crate) fn far(&self) -> &[f64; N] {
        &self.far
    }

    /// Updates the reporting memory after a step the batch accepted (see [`Sim::accept`]).
    #[inline(always)]
    pub(crate) fn update_aux_at(&mut self, y: &[f64; N]) {
        self.model.update_aux(y, &mut self.aux);
    }

    /// Sets the clock to the end of a span the steps reached to within [`EVENT_TIME_TOL`] (what
    /// [`Sim::advance_to`] does at its end).
    pub(crate) fn end_at(&mut self, t_end: f64) {
        self.t = t_end;
    }

    pub fn model(&self) -> &S {
        &self.model
    }

    pub fn controller(&self) -> &Controller<N, M> {
        &self.controller
    }

    pub fn integrator(&self) -> Integrator {
        self.integrator
    }

    /// Replaces the parameters, keeping the public state; the state is made consistent with
    /// the new parameters' contacts (a fallen robot lies on the new floor angle).
    pub fn set_model(&mut self, model: S) {
        let mut x = vec![0.0; S::SPEC.states.len()];
        self.model.to_public(&self.y, &self.aux, &mut x);
        self.y = model.to_internal(&x);
        self.model = model;
        let u = self.controller.eval(self.t, &self.y);
        self.mode = acting(&self.model, self.disturbance.as_ref(), self.push, self.t).settle(
            Some(self.mode),
            &mut self.y,
            &u,
        );
    }

    /// Re-derives the mode after an edit, so a change of input or parameters takes effect
    /// (a rotor that the new voltage frees, say) at the next step's event check.
    fn resync_mode(&mut self) {
        let u = self.controller.eval(self.t, &self.y);
        if self.model_at(self.t).guard(self.mode, &self.y, &u) < 0.0 {
            self.switch(&u);
        }
    }

    pub fn input_now(&self) -> [f64; M] {
        self.controller.eval(self.t, &self.y)
    }

    /// The energy balance [J]: mechanical energy less the work the inputs did, `T + V - W_in`.
    /// Constant where nothing dissipates, whatever the inputs do (at a plastic impact it drops
    /// by the loss, recorded with the event).
    pub fn energy(&self) -> f64 {
        self.mechanical_energy() - self.work
    }

    /// Mechanical energy `T + V` [J].
    pub fn mechanical_energy(&self) -> f64 {
        self.model.energy(&self.y)
    }

    /// Work the inputs did on the mechanics since the start, `W_in` [J].
    pub fn input_work(&self) -> f64 {
        self.work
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

    pub(crate) fn closed_loop(&self) -> ClosedLoop<'_, S, N, M> {
        ClosedLoop {
            model: &self.model,
            mode: self.mode,
            controller: &self.controller,
            disturbance: self.disturbance.as_ref(),
            push: self.push,
            until: self.signals_until,
        }
    }

    /// Takes `n` RK4 steps of the configured `dt`. The hot loop of the benchmarks.
    pub fn rk4_steps(&mut self, n: usize) -> Result<()> {
        let h = self.integrator.dt;
        for _ in 0..n {
            self.rk4_step_with_events(h)?;
        }
        Ok(())
    }

    /// Advances to time `t_end` [s] exactly (RK4: to the grid point it is within
    /// [`grid_tol`] of, if any). RK4 steps to the points of its grid of `dt` (`Rk4Plan`);
    /// Dormand–Prince adapts its step to the tolerances. When the run leaves its domain the
    /// state stays at the last good step and the error says when and why.
    pub fn advance_to(&mut self, t_end: f64) -> Result<()> {
        self.advance_until(t_end, &|_| false).map(drop)
    }

    /// Advances with the steps that a run to `bound` [s] takes, up to the last of them that
    /// ends at or before `t` [s] (`t <= bound`), and says whether that is `t` itself: so the
    /// times a caller looks at never change the run's steps. A state between two steps is then
    /// one short step from the earlier, taken by a copy ([`Simulation::clone_box`], then
    /// [`Sim::advance_to`]). RK4's steps are on their grid (`Rk4Plan`) whatever the end;
    /// Dormand–Prince's would otherwise be cut short at every `t` asked for, which changes the
    /// step sizes after it.
    pub fn advance_naturally(&mut self, t: f64, bound: f64) -> Result<bool> {
        if self.integrator.method == Method::Rk4 {
            let dt = self.integrator.dt;
            let grid = grid_point_before(t, dt);
            self.advance_to(grid)?;
            return Ok(on_grid(t, dt) == grid);
        }
        self.pause_after = t;
        let result = self.advance_sampled_until(bound, &|_| false, None);
        self.pause_after = f64::INFINITY;
        result?;
        Ok(self.t == t)
    }

    /// [`Sim::advance_to`], stopped early after the first step whose events `stop` accepts
    /// (asked after each step that recorded events, with all of them so far: a map's run whose
    /// robot fell need not go on). `Ok(true)` where it stopped. The steps are `advance_to`'s,
    /// so a run that does not stop ends in the same bits.
    pub fn advance_until(&mut self, t_end: f64, stop: &dyn Fn(&[Event]) -> bool) -> Result<bool> {
        self.advance_sampled_until(t_end, stop, None)
    }

    /// [`Sim::advance_until`] that, in a sampled loop, also asks `settled` (the time and the
    /// loop's state, [`Sim::loop_state_into`]) at sample instants, just after the sample is
    /// taken: every [`Sim::settle_samples`]-th sample, by the sample's number (so the same
    /// samples wherever it runs). `Ok(true)` where `stop` or `settled` stopped it. Without
    /// samples `settled` is not asked.
    pub(crate) fn advance_sampled_until(
        &mut self,
        t_end: f64,
        stop: &dyn Fn(&[Event]) -> bool,
        settled: Option<&Settled<'_>>,
    ) -> Result<bool> {
        // An end asked for at a grid point is that point (the fixed step's steps do not depend
        // on where a run is stopped and resumed; see `Rk4Plan`).
        let fixed = self.integrator.method == Method::Rk4;
        let mut t_end = if fixed { on_grid(t_end, self.integrator.dt) } else { t_end };
        // (The adaptive integrator meets the signals' jumps by itself.)
        let signal_edge = |sim: &Self| if fixed { sim.next_signal_edge() } else { f64::INFINITY };
        if self.digital.is_none() && self.kicks.is_empty() && signal_edge(self) == f64::INFINITY {
            return self.advance_continuous(t_end, stop);
        }
        if t_end.is_nan() || t_end <= self.t {
            return Ok(false);
        }
        let every = self.settle_samples();
        let mut public = Vec::new();
        // The integration stops at every sample time, where the held input changes, where a
        // kick starts or ends, and (RK4) where a signal jumps: a step across a jump would be
        // first order there.
        loop {
            let sample = self.digital.as_ref().map_or(f64::INFINITY, |d| d.next_time());
            let kick = self.next_kick_edge();
            let jump = signal_edge(self);
            let next = sample.min(kick).min(jump);
            if fixed && (next - t_end).abs() <= grid_tol(self.integrator.dt) {
                // An end at a sample or a kick's edge, to rounding, is that instant: stopping
                // there takes the steps an unbroken run takes.
                t_end = next;
            }
            if next > t_end {
                return self.advance_continuous(t_end, stop);
            }
            if jump <= next {
                self.signals_until = just_before(jump);
            }
            let stopped = self.advance_continuous(next, stop);
            self.signals_until = f64::INFINITY;
            if stopped? {
                return Ok(true);
            }
            if sample <= next {
                self.take_sample();
                if let Some(settled) = settled
                    && self.digital.as_ref().is_some_and(|d| d.samples_taken().is_multiple_of(every))
                {
                    self.loop_state_into(&mut public);
                    if settled(self.t, &public) {
                        return Ok(true);
                    }
                }
            }
            if kick <= next {
                self.update_push();
            }
        }
    }

    /// How many samples apart a sampled run asks whether it settled: about
    /// [`SETTLE_EVERY`] steps' time, at least every sample.
    fn settle_samples(&self) -> u64 {
        let rate = self.digital.as_ref().map_or(1.0, |d| d.rate());
        let samples = SETTLE_EVERY as f64 * self.integrator.dt * rate;
        if samples >= 1.0 { samples as u64 } else { 1 }
    }

    /// [`Sim::advance_until`] with the input as the controller gives it, no sample in between.
    fn advance_continuous(&mut self, t_end: f64, stop: &dyn Fn(&[Event]) -> bool) -> Result<bool> {
        if t_end.is_nan() || t_end <= self.t {
            return Ok(false);
        }
        match self.integrator.method {
            Method::Rk4 => {
                let plan = Rk4Plan::new(self.t, t_end, self.integrator.dt);
                for k in 1..=plan.steps {
                    let target = plan.target(k);
                    // One step, or more where a cascade of events ended one early.
                    while target - self.t > EVENT_TIME_TOL {
                        let events_before = self.events.len();
                        self.rk4_step_with_events(target - self.t)?;
                        if self.events.len() != events_before && stop(&self.events) {
                            return Ok(true);
                        }
                    }
                    // On the grid point itself, not its rounding by `t + h`: the next step
                    // starts from the same bits however the span was divided.
                    self.t = target;
                }
            }
            Method::Dopri5 => {
                if self.dopri5_to(t_end, stop)? {
                    return Ok(true);
                }
            }
        }
        self.t = t_end;
        Ok(false)
    }

    /// One step of the configured integrator (RK4: `dt`; Dormand–Prince: one accepted step of
    /// at most `dt`).
    pub fn step(&mut self) -> Result<()> {
        let fixed = self.integrator.method == Method::Rk4;
        let jump = if fixed { self.next_signal_edge() } else { f64::INFINITY };
        if self.digital.is_some() || !self.kicks.is_empty() || jump.is_finite() {
            // Up to the next sample, kick's edge or (RK4) jump of a signal at most, and a
            // sample due taken.
            if self.digital.as_ref().is_some_and(|d| d.next_time() <= self.t) {
                self.take_sample();
            }
            let sample = self.digital.as_ref().map_or(f64::INFINITY, |d| d.next_time());
            let next = sample.min(self.next_kick_edge()).min(jump);
            let step_end = match self.integrator.method {
                Method::Rk4 => next_grid_point(self.t, self.integrator.dt),
                Method::Dopri5 => self.t + self.integrator.dt,
            };
            return self.advance_to(step_end.min(next));
        }
        match self.integrator.method {
            // To the next grid point (a whole step from one), as `advance_continuous` steps.
            Method::Rk4 => {
                let target = next_grid_point(self.t, self.integrator.dt);
                while target - self.t > EVENT_TIME_TOL {
                    self.rk4_step_with_events(target - self.t)?;
                }
                self.t = target;
                Ok(())
            }
            Method::Dopri5 => {
                let t_end = self.t + self.integrator.dt;
                self.dopri5_to(t_end, &|_| false).map(drop)
            }
        }
    }

    #[inline]
    pub(crate) fn rk4_step_with_events(&mut self, h: f64) -> Result<()> {
        let stepped = rk4_step(&self.closed_loop(), self.t, &self.y, h);
        self.finish_rk4_step(h, stepped)
    }

    /// The rest of an RK4 step of size `h` whose plain step `stepped` (what [`rk4_step`] gives
    /// from the current state) is known: events, checks, acceptance. The batched path computes
    /// `stepped` for many lanes at once and finishes each lane here.
    #[inline]
    pub(crate) fn finish_rk4_step(&mut self, h: f64, stepped: Step<N>) -> Result<()> {
        if !S::HYBRID {
            return self.accept(h, stepped);
        }
        self.finish_step_with_events(h, stepped, AfterEvent::Continue, |sim, sub| {
            rk4_step(&sim.closed_loop(), sim.t, &sim.y, sub)
        })
        .map(|_| ())
    }

    /// Dormand–Prince steps to `t_end`, or to the first step whose events `stop` accepts, or
    /// to before the first step that would end after `pause_after` (both `Ok(true)`).
    fn dopri5_to(&mut self, t_end: f64, stop: &dyn Fn(&[Event]) -> bool) -> Result<bool> {
        let result = self.dopri5_steps_to(t_end, stop);
        self.signals_until = f64::INFINITY;
        result
    }

    /// [`Sim::dopri5_to`]'s steps (each sets `signals_until` for itself).
    fn dopri5_steps_to(&mut self, t_end: f64, stop: &dyn Fn(&[Event]) -> bool) -> Result<bool> {
        let Integrator { rtol, atol, dt, .. } = self.integrator;
        while t_end - self.t > 1e-14 * t_end.abs().max(1.0) {
            let remaining = t_end - self.t;
            // The error estimate cannot see an input that the state has not felt yet: no step
            // longer than the inputs' time scale, and none across a jump of a signal.
            let pushed = self.disturbance.as_ref().map(|d| d.signal);
            let longest = remaining
                .min(self.controller.time_scale())
                .min(pushed.map_or(f64::INFINITY, |s| s.time_scale()));
            let mut h = self.h_next.min(longest);
            let truncated = h < self.h_next;
            let next_edge =
                match (self.controller.next_edge(self.t), pushed.and_then(|s| s.next_edge(self.t))) {
                    (Some(a), Some(b)) => Some(a.min(b)),
                    (a, b) => a.or(b),
                };
            let edge = next_edge.filter(|e| e - self.t <= h);
            if let Some(e) = edge {
                h = e - self.t;
            }
            if self.t + h > self.pause_after {
                // `advance_naturally`: this step is for a later call to take, whole.
                return Ok(true);
            }
            // A step onto a jump sees the value before it at its end.
            self.signals_until = edge.map_or(f64::INFINITY, just_before);
            let (stepped, err) = dopri5_step(&self.closed_loop(), self.t, &self.y, h);
            let norm = error_norm(&self.y, &stepped.0, &err, rtol, atol);
            let factor = step_factor(norm);
            if norm <= 1.0 && stepped.0.iter().all(|v| v.is_finite()) {
                // A step cut short (by the end time or an input) says nothing about growing.
                if !((truncated || edge.is_some()) && factor >= 1.0) {
                    self.h_next = h * factor;
                }
                let met_event = if S::HYBRID {
                    self.finish_step_with_events(h, stepped, AfterEvent::Stop, |sim, sub| {
                        dopri5_step(&sim.closed_loop(), sim.t, &sim.y, sub).0
                    })?
                } else {
                    self.accept(h, stepped)?;
                    false
                };
                if let Some(e) = edge
                    && !met_event
                {
                    // Exactly onto the jump, so the next step starts with the new value.
                    self.t = e;
                }
                if met_event || edge.is_some() {
                    // After a jump of the dynamics, start again from a modest step.
                    self.h_next = self.h_next.min(dt);
                }
                if met_event && stop(&self.events) {
                    return Ok(true);
                }
            } else {
                self.stats.rejected += 1;
                self.h_next = h * factor;
                if self.h_next < 1e-14 * self.t.abs().max(1.0) {
                    return Err(self.breakdown(Breakdown::NonFinite));
                }
            }
        }
        Ok(false)
    }

    /// Commits a step of size `h` ending at `y_new`, unless a guard fires inside it: then the
    /// crossing is bracketed by re-stepping from the step's start (`step(sim, sub)` gives the
    /// state after `sub` seconds), bisected to [`EVENT_TIME_TOL`], the mode switches there, and
    /// the rest of the step is integrated in the new mode ([`AfterEvent::Continue`]) or left to
    /// the caller ([`AfterEvent::Stop`]). Returns whether an event happened.
    fn finish_step_with_events(
        &mut self,
        h: f64,
        mut stepped: Step<N>,
        after: AfterEvent,
        step: impl Fn(&Self, f64) -> Step<N>,
    ) -> Result<bool> {
        let mut remaining = h;
        for _ in 0..MAX_SWITCHES_PER_STEP {
            let u_new = if self.model.guard_reads_input(self.mode) {
                self.controller.eval(self.t + remaining, &stepped.0)
            } else {
                [0.0; M]
            };
            if self.model_at(self.t + remaining).guard(self.mode, &stepped.0, &u_new) >= 0.0 {
                self.accept(remaining, stepped)?;
                return Ok(remaining < h);
            }
            let (mut lo, mut hi, mut at_hi) = (0.0, remaining, stepped);
            while hi - lo > EVENT_TIME_TOL {
                let mid = 0.5 * (lo + hi);
                let at_mid = step(self, mid);
                let u_mid = self.controller.eval(self.t + mid, &at_mid.0);
                if self.model_at(self.t + mid).guard(self.mode, &at_mid.0, &u_mid) < 0.0 {
                    hi = mid;
                    at_hi = at_mid;
                } else {
                    lo = mid;
                }
            }
            self.check(&at_hi.0)?;
            self.t += hi;
            self.y = at_hi.0;
            self.work += at_hi.1;
            self.model.project(&mut self.y);
            let u = self.controller.eval(self.t, &self.y);
            if self.watch_inputs {
                self.note_input(&u);
            }
            self.switch(&u);
            self.model.update_aux(&self.y, &mut self.aux);
            self.check_chatter()?;
            remaining -= hi;
            if remaining <= EVENT_TIME_TOL || after == AfterEvent::Stop {
                self.stats.steps += 1;
                return Ok(true);
            }
            stepped = step(self, remaining);
        }
        // Too many switches in one step: it ends at the last of them; the caller goes on.
        self.stats.steps += 1;
        Ok(true)
    }

    /// Switches the mode at the current state and records the energy the switch changed.
    fn switch(&mut self, u: &[f64; M]) {
        let before = self.events.len();
        let energy = self.model.energy(&self.y);
        let model = acting(&self.model, self.disturbance.as_ref(), self.push, self.t);
        self.mode = model.switch(self.mode, self.t, &mut self.y, u, &mut self.events);
        if let Some(first) = self.events.get_mut(before) {
            first.energy_change = self.model.energy(&self.y) - energy;
        }
    }

    #[inline]
    fn accept(&mut self, h: f64, (mut y_new, work): Step<N>) -> Result<()> {
        // The projection is part of the step, and can itself break a state that looked
        // fine (the pendulum's bob at the pivot, or a speed whose square overflows): check
        // what the step ends with.
        self.model.project(&mut y_new);
        self.check(&y_new)?;
        self.y = y_new;
        self.t += h;
        self.work += work;
        if self.watch_inputs {
            // Before the flush below (the batch's lanes note it there too).
            self.note_input(&self.controller.eval(self.t, &self.y));
        }
        self.model.update_aux(&self.y, &mut self.aux);
        self.stats.steps += 1;
        // Values decay by little over a few dozen steps, so the flush need not look every step.
        if self.stats.steps.is_multiple_of(FLUSH_EVERY) {
            flush_tiny(&mut self.y);
        }
        Ok(())
    }

    /// Whether a state the integrator produced is still inside the model's domain; if not,
    /// the error (the state stays the last good one).
    #[inline]
    fn check(&self, y: &[f64; N]) -> Result<()> {
        let mut inside = true;
        for (v, far) in y.iter().zip(&self.far) {
            // NaN fails this comparison too.
            inside &= v.abs() <= *far;
        }
        if inside && self.model.in_domain(self.mode, y) { Ok(()) } else { Err(self.outside(y)) }
    }

    /// Why a state that failed [`Sim::check`] is outside the domain.
    #[cold]
    #[inline(never)]
    fn outside(&self, y: &[f64; N]) -> Error {
        for (i, (v, far)) in y.iter().zip(&self.far).enumerate() {
            let inside = v.abs() <= *far;
            if !inside {
                return self.breakdown(match S::SPEC.states.get(i) {
                    Some(q) if v.is_finite() => {
                        Breakdown::FarOutside { state: q.name, value: *v, range: q.range_text() }
                    }
                    _ => Breakdown::NonFinite,
                });
            }
        }
        let what = self.model.domain_violation(self.mode, y);
        self.breakdown(Breakdown::Domain(what.unwrap_or_else(|| "outside the model's domain".into())))
    }

    /// Counts events in the current window; too many stop the run.
    fn check_chatter(&mut self) -> Result<()> {
        if self.t - self.chatter_since > CHATTER_WINDOW {
            self.chatter_since = self.t;
            self.chatter_base = self.events.len().saturating_sub(1);
        }
        if self.events.len() - self.chatter_base > CHATTER_EVENTS {
            return Err(self.breakdown(Breakdown::Chatter { count: CHATTER_EVENTS, window: CHATTER_WINDOW }));
        }
        Ok(())
    }

    fn breakdown(&self, reason: Breakdown) -> Error {
        Error::Diverged { system: S::SPEC.name, t: self.t, reason, linear: S::LINEARIZED, cause: None }
    }
}

/// What receives each run of [`Simulation::run_batch`]: its number, the simulation, its result.
pub type RunDone<'a> = dyn FnMut(usize, &dyn Simulation, Result<()>) + 'a;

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
    /// The public state, then in a sampled loop with a delay the inputs on their way (see
    /// [`Sim::loop_state_into`]): all the loop's future depends on just after a sample, where
    /// it has neither noise nor observer.
    fn loop_state(&self) -> Vec<f64>;
    /// Inputs now, in `spec().inputs` order.
    fn input(&self) -> Vec<f64>;
    /// Parameter values in declaration order.
    fn params(&self) -> Vec<f64>;
    /// The energy balance `T + V - W_in` [J] (see [`Sim::energy`]).
    fn energy(&self) -> f64;
    /// Mechanical energy `T + V` [J].
    fn mechanical_energy(&self) -> f64;
    /// Work the inputs did since the start, `W_in` [J].
    fn input_work(&self) -> f64;
    /// Holds the inputs against their declared ranges from now on, or stops (see
    /// [`Sim::watch_inputs`]).
    fn watch_inputs(&mut self, on: bool);
    /// Whether an input was beyond its declared range while watched.
    fn input_beyond(&self) -> bool;
    /// Whether the energy balance is conserved with these parameters (nothing dissipates).
    fn conserves_energy(&self) -> bool;
    /// A second conserved quantity `(name, unit, value)`, if the system has one.
    fn momentum(&self) -> Option<(&'static str, &'static str, f64)>;
    /// Mode switches so far.
    fn events(&self) -> &[Event];
    /// The hybrid mode in words (`"rotor stuck, load on the ground"`), empty when smooth.
    fn mode_text(&self) -> String;
    /// Whether the system is down (the robot lying on the floor; [`Model::is_down`]).
    fn is_down(&self) -> bool {
        false
    }
    /// What the model computes now that its physics would not do (see [`Model::caveats`]).
    fn caveats(&self) -> Vec<String>;
    fn stats(&self) -> Stats;
    fn integrator(&self) -> Integrator;

    /// Advances to `t_end` [s] exactly.
    fn advance_to(&mut self, t_end: f64) -> Result<()>;
    /// Advances with a run's own steps to the last one that ends by `t` [s]; whether that is
    /// `t` ([`Sim::advance_naturally`]).
    fn advance_naturally(&mut self, t: f64, bound: f64) -> Result<bool>;
    /// One step of the configured integrator.
    fn step(&mut self) -> Result<()>;
    /// The disturbance's force now, where one acts.
    fn disturbance_now(&self) -> Option<f64> {
        None
    }
    /// Sets constant forces from outside, one per forced coordinate of
    /// [`SystemKind::forced`] (N or N m), until the next call; `None` for none.
    fn set_push(&mut self, _forces: Option<&[f64]>) {}
    /// Sets the kicks of the run (validated by the caller; see [`super::design::check_kick`]),
    /// those past, acting and to come.
    fn set_kicks(&mut self, _kicks: &[Kick]) {}
    /// The observer's estimate of the public state, where one runs.
    fn estimate(&self) -> Option<Vec<f64>> {
        None
    }
    /// The controller's last measurement (public states, NaN where not measured), where the
    /// loop is sampled.
    fn measurement(&self) -> Option<Vec<f64>> {
        None
    }
    /// Swaps the controller (designing the LQR gain if asked); on error the old one stays.
    fn set_control(&mut self, control: &ControlConfig) -> Result<()>;
    /// Replaces the parameters (validated), keeping the state; the controller is redesigned.
    fn set_params(&mut self, params: &[f64], control: &ControlConfig) -> Result<()>;
    fn set_integrator(&mut self, integrator: Integrator);
    fn clone_box(&self) -> Box<dyn Simulation>;
    /// A fresh simulation with the same model, controller and integrator, at `t = 0` from
    /// public state `x` (unchecked: the caller validates it).
    fn restarted_at(&self, x: &[f64]) -> Box<dyn Simulation>;
    /// [`Simulation::restarted_at`] with inputs on their way ([`Sim::restarted_carrying`]).
    fn restarted_carrying(&self, x: &[f64], inputs: &[f64]) -> Box<dyn Simulation>;
    /// Runs many fresh simulations like [`Simulation::restarted_at`] to `t_end` [s], side by
    /// side in `width` lanes (0: as wide as the machine runs well; see [`super::batch`]). Each
    /// start `(number, public state)` that `next` gives ends in `done` with its simulation and
    /// result; `stop` may end a run early after a step that recorded events, and `settled`
    /// when its public state says its end is known (asked every
    /// [`super::batch::SETTLE_EVERY`] steps of a fixed-step run without samples or kicks, and
    /// in a sampled loop at sample instants, about as often).
    /// Every run is the one [`Simulation::advance_to`] gives, bit for bit, up to where it stopped.
    fn run_batch(
        &self,
        t_end: f64,
        width: usize,
        next: &mut dyn FnMut() -> Option<(usize, Vec<f64>)>,
        stop: &dyn Fn(&[Event]) -> bool,
        settled: Option<&Settled<'_>>,
        done: &mut RunDone<'_>,
    );
}

impl Clone for Box<dyn Simulation> {
    fn clone(&self) -> Self {
        self.clone_box()
    }
}
