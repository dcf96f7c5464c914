//! One system's run as the app shows it: the validated setup, the simulation built from it,
//! the camera, the plotted history, the drawing memory and the event log. Its fields are
//! private: the setup is always one the core accepted, and a halted run always says why.

use std::collections::VecDeque;

use crate::dynamics::format::fmt_short;
use crate::dynamics::{
    ControlConfig, ControlMode, EventKind, Integrator, Setup, Simulation, Stability, SystemKind,
};
use crate::render::{OrbitCamera, Scene};
use crate::scenario::Scenario;
use crate::scene::{View, Visuals};

/// How many seconds of simulated time the plots keep.
pub const HISTORY_SECONDS: f64 = 10.0;
/// Plot samples are at least this far apart in simulated time [s]: 500 points per line over the
/// window, whatever the frame rate or speed (plot cost grows with points).
const HISTORY_SPACING: f64 = HISTORY_SECONDS / 500.0;

/// One sample of the plotted history. What is derived (the drifts) is computed when the sample
/// is taken, so an edit later never rewrites the past.
#[derive(Clone, Debug)]
pub struct Sample {
    pub t: f64,
    pub x: Vec<f64>,
    pub u: Vec<f64>,
    /// Mechanical energy `T + V` [J].
    pub mechanical: f64,
    /// Work the inputs did since the start, `W_in` [J].
    pub work: f64,
    /// Drift of the energy balance `T + V - W_in` since the segment began [J], where it is
    /// conserved; impact losses are not drift.
    pub drift: Option<f64>,
    /// Drift of the second conserved quantity (`p_phi`) since the segment began.
    pub momentum_drift: Option<f64>,
    /// Which stretch of the history: a new one begins at each edit that changes the energy.
    pub segment: u32,
}

/// A moment worth a mark in the energy plot: an edit that began a new segment, or an impact.
#[derive(Clone, Debug, PartialEq)]
pub struct Mark {
    pub t: f64,
    pub text: String,
}

/// The LQR gain and poles shown in the UI.
#[derive(Clone, Debug, PartialEq)]
pub struct LqrSummary {
    pub k: Vec<Vec<f64>>,
    pub poles: Vec<(f64, f64)>,
    pub open_loop: Vec<(f64, f64)>,
}

#[derive(Clone)]
pub struct Session {
    /// The configuration the running simulation was built from (always valid).
    setup: Setup,
    sim: Box<dyn Simulation>,
    camera: OrbitCamera,
    /// Keep the moving subject in view.
    follow: bool,
    history: VecDeque<Sample>,
    visuals: Visuals,
    /// The energy balance the drift is measured from [J]: its value at the last reset or edit,
    /// plus the energy changes of the impacts since.
    energy_reference: f64,
    /// `p_phi` at the last reset or change.
    momentum_reference: Option<f64>,
    /// The current segment of the history, and the marks of the history shown.
    segment: u32,
    marks: VecDeque<Mark>,
    /// Why the current setup will not run well (a step beyond RK4's stability limit, poles
    /// too fast for any explicit integrator), and a step that would, where one would.
    warning: Option<(String, Option<f64>)>,
    /// The stability verdict of the linearization at the setpoint's equilibrium, and why.
    verdict: Option<(Stability, String)>,
    /// The linear model at that equilibrium (`None` where it cannot be computed).
    linear: Option<crate::dynamics::LinearModel>,
    /// The setup is too stiff to simulate (see the warning): the run waits for an edit.
    blocked: bool,
    /// Why the last edit was rejected (shown inline; the previous value stays).
    error: Option<String>,
    /// Why the simulation stopped by itself (divergence).
    halted: Option<String>,
    lqr: Option<LqrSummary>,
    /// Events already written to the log.
    events_seen: usize,
    /// Counts the resets: a new history each time (the plots start afresh with it).
    generation: u32,
    log: Vec<String>,
}

impl Session {
    pub fn new(setup: Setup) -> Result<Self, String> {
        let sim = setup.build().map_err(|e| e.to_string())?;
        let camera = crate::scene::default_camera(setup.system, &setup.params);
        let mut session = Self {
            setup,
            sim,
            camera,
            follow: true,
            history: VecDeque::new(),
            visuals: Visuals::default(),
            energy_reference: 0.0,
            momentum_reference: None,
            segment: 0,
            marks: VecDeque::new(),
            warning: None,
            verdict: None,
            linear: None,
            blocked: false,
            error: None,
            halted: None,
            lqr: None,
            events_seen: 0,
            generation: 0,
            log: Vec::new(),
        };
        session.after_change(true);
        Ok(session)
    }

    /// A session for a scenario: its setup, and its camera if it gives one (then the camera
    /// stays put instead of following).
    pub fn from_scenario(scenario: &Scenario) -> Result<Self, String> {
        let mut session = Self::new(scenario.setup.clone())?;
        if let Some(cam) = scenario.camera {
            session.camera = cam;
            session.follow = false;
        }
        Ok(session)
    }

    pub fn system(&self) -> SystemKind {
        self.setup.system
    }

    /// The setup the simulation was built from.
    pub fn setup(&self) -> &Setup {
        &self.setup
    }

    /// The running simulation.
    pub fn sim(&self) -> &dyn Simulation {
        self.sim.as_ref()
    }

    pub fn camera(&self) -> OrbitCamera {
        self.camera
    }

    /// Whether the camera follows the moving subject.
    pub fn follow(&self) -> bool {
        self.follow
    }

    /// The plotted samples, oldest first (the last [`HISTORY_SECONDS`]).
    pub fn history(&self) -> &VecDeque<Sample> {
        &self.history
    }

    /// How many times the session was reset (each reset starts a new history).
    pub fn generation(&self) -> u32 {
        self.generation
    }

    /// Edits and impacts in the plotted window, oldest first.
    pub fn marks(&self) -> &VecDeque<Mark> {
        &self.marks
    }

    /// The stability verdict of the open-loop linearization at the setpoint's equilibrium,
    /// and why.
    pub fn linear_model(&self) -> Option<&crate::dynamics::LinearModel> {
        self.linear.as_ref()
    }

    /// The stability verdict of the open-loop linearization at the setpoint's equilibrium,
    /// and why.
    pub fn verdict(&self) -> Option<(Stability, &str)> {
        self.verdict.as_ref().map(|(s, why)| (*s, why.as_str()))
    }

    /// Why the setup will not run well, and a fixed step that would [s], where one would.
    pub fn warning(&self) -> Option<(&str, Option<f64>)> {
        self.warning.as_ref().map(|(text, dt)| (text.as_str(), *dt))
    }

    fn check_step(&mut self) {
        let check = self.setup.check_step();
        // Too stiff for any explicit integrator: a frame would take seconds, so it waits for
        // an edit instead (RK4 beyond its limit runs, and stops when it blows up).
        self.blocked = matches!(check, Err(crate::dynamics::Error::TooStiff { .. }));
        self.warning = match check {
            Err(e @ crate::dynamics::Error::Stiff { dt_max, .. }) => {
                Some((e.to_string(), Some(nice_step_below(dt_max))))
            }
            Err(e) => Some((e.to_string(), None)),
            Ok(()) => None,
        };
    }

    /// Whether the run can go on: not halted, and not too stiff to simulate.
    pub fn can_run(&self) -> bool {
        self.halted.is_none() && !self.blocked
    }

    /// Why the last edit was rejected.
    pub fn error(&self) -> Option<&str> {
        self.error.as_deref()
    }

    /// Why the simulation stopped by itself.
    pub fn halted(&self) -> Option<&str> {
        self.halted.as_deref()
    }

    /// The LQR design in use (LQR mode only).
    pub fn lqr(&self) -> Option<&LqrSummary> {
        self.lqr.as_ref()
    }

    /// The event log, one line per event.
    pub fn log(&self) -> &[String] {
        &self.log
    }

    /// The 3D scene of this moment, seen from the session's camera.
    pub fn scene(&self) -> Scene {
        let x = self.sim.state();
        let u = self.sim.input();
        let bob = match self.setup.system {
            SystemKind::Pendulum => crate::scene::bob_position(&self.setup.params, &x),
            _ => glam::Vec3::ZERO,
        };
        let trail = self.visuals.trail(bob);
        let view = View {
            system: self.setup.system,
            params: &self.setup.params,
            state: &x,
            input: &u,
            trail: &trail,
            propeller_angle: self.visuals.propeller_angle,
        };
        crate::scene::build(&view, self.camera)
    }

    /// What the run shows now that its model does not describe, in a sentence each (a rope that
    /// would be slack, the pulleys' mass through its pulley): the physics goes on, and this says
    /// what it means.
    pub fn caveats(&self) -> Vec<String> {
        let mut out = self.sim.caveats();
        let (x, u) = (self.sim.state(), self.sim.input());
        let view = View {
            system: self.setup.system,
            params: &self.setup.params,
            state: &x,
            input: &u,
            trail: &[],
            propeller_angle: 0.0,
        };
        out.extend(crate::scene::caveats(&view));
        out
    }

    /// The plotted history as a table (time, states, inputs, `T+V`, `W_in`, and the events
    /// within it), as "Export" writes it.
    pub fn history_table(&self) -> crate::dynamics::Table {
        let mut table = crate::dynamics::Table::new(self.setup.spec(), true);
        for sample in &self.history {
            table.push(sample.t, &sample.x, &sample.u, [sample.mechanical, sample.work]);
        }
        let span = match (self.history.front(), self.history.back()) {
            (Some(first), Some(last)) => first.t..=last.t,
            _ => 0.0..=-1.0,
        };
        table.events = self.sim.events().iter().filter(|e| span.contains(&e.t)).cloned().collect();
        table
    }

    /// The current setup as a scenario (with this camera).
    pub fn scenario(&self) -> Scenario {
        Scenario { setup: self.setup.clone(), camera: Some(self.camera), time: Default::default() }
    }

    /// Advances to simulated time `t` in frames of at most `1 / fps` seconds, as the app would
    /// show it (the trail and the propeller are updated every frame).
    pub fn run_to(&mut self, t: f64, fps: f64) {
        while self.can_run() && t - self.sim.t() > 1e-12 {
            let span = (t - self.sim.t()).min(1.0 / fps);
            self.advance(span);
        }
    }

    /// Restarts from the setup's initial state.
    pub fn reset(&mut self) {
        match self.setup.build() {
            Ok(sim) => {
                self.sim = sim;
                self.halted = None;
                self.events_seen = 0;
                self.generation += 1;
                self.log.clear();
                self.history.clear();
                self.marks.clear();
                self.visuals.clear();
                self.after_change(true);
            }
            Err(e) => self.error = Some(e.to_string()),
        }
    }

    /// After a reset or an edit: a new segment of the drift plot, the LQR summary, the step
    /// check.
    fn after_change(&mut self, record: bool) {
        self.energy_reference = self.sim.energy();
        self.momentum_reference = self.sim.momentum().map(|(_, _, v)| v);
        self.segment += 1;
        self.linear = self.setup.linearize().ok().map(crate::dynamics::LinearModel::new);
        self.verdict =
            self.linear.as_ref().map(|m| (m.analysis.stability, m.analysis.stability_reason.clone()));
        self.check_step();
        self.lqr = match self.setup.control.mode {
            ControlMode::Lqr => self.setup.lqr().ok().map(|(lin, design)| LqrSummary {
                k: (0..design.k.nrows()).map(|i| design.k.row(i).iter().copied().collect()).collect(),
                poles: design.closed_loop.iter().map(|l| (l.re, l.im)).collect(),
                open_loop: lin.analyze().eigenvalues.iter().map(|l| (l.re, l.im)).collect(),
            }),
            ControlMode::OpenLoop => None,
        };
        if record {
            self.record(true);
        }
    }

    /// Applies new parameter values; on error keeps the old ones and says why.
    pub fn set_params(&mut self, params: Vec<f64>) {
        match self.sim.set_params(&params, &self.setup.control) {
            Ok(()) => {
                self.setup.params = params;
                self.error = None;
                self.after_change(false);
                self.mark("edit".into());
            }
            Err(e) => self.error = Some(e.to_string()),
        }
    }

    fn mark(&mut self, text: String) {
        self.marks.push_back(Mark { t: self.sim.t(), text });
    }

    /// Applies a new controller configuration while the simulation runs.
    pub fn set_control(&mut self, control: ControlConfig) {
        match self.sim.set_control(&control) {
            Ok(()) => {
                self.setup.control = control;
                self.error = None;
                self.after_change(false);
            }
            Err(e) => self.error = Some(e.to_string()),
        }
    }

    /// Sets the initial state and restarts from it.
    pub fn set_init(&mut self, init: Vec<Option<f64>>) {
        let mut candidate = self.setup.clone();
        candidate.init = init;
        match candidate.build() {
            Ok(_) => {
                self.setup = candidate;
                self.error = None;
                self.reset();
            }
            Err(e) => self.error = Some(e.to_string()),
        }
    }

    pub fn set_integrator(&mut self, integrator: Integrator) {
        match self.setup.set_integrator(integrator) {
            Ok(()) => {
                self.sim.set_integrator(integrator);
                self.error = None;
                self.check_step();
            }
            Err(e) => self.error = Some(e.to_string()),
        }
    }

    pub fn set_follow(&mut self, follow: bool) {
        self.follow = follow;
    }

    /// Back to the system's default view.
    pub fn reset_camera(&mut self) {
        self.camera = crate::scene::default_camera(self.setup.system, &self.setup.params);
    }

    /// Turns the camera by a drag [rad].
    pub fn orbit(&mut self, yaw: f32, pitch: f32) {
        self.camera.orbit(yaw, pitch);
    }

    /// Zooms the camera by a factor (below 1 moves closer).
    pub fn zoom(&mut self, factor: f32) {
        self.camera.zoom(factor);
    }

    /// Advances by `span` seconds of simulated time; on divergence halts with the last good
    /// state.
    pub fn advance(&mut self, span: f64) {
        self.advance_within(span, span, None);
    }

    /// Advances by up to `span` seconds of simulated time in pieces of `piece` seconds, until
    /// the wall clock passes `deadline` (a frame's budget: a run that simulates slower than real
    /// time must not freeze the page); returns the simulated time advanced [s]. On divergence
    /// halts with the last good state.
    pub fn advance_within(&mut self, span: f64, piece: f64, deadline: Option<web_time::Instant>) -> f64 {
        if !self.can_run() || span <= 0.0 {
            return 0.0;
        }
        let (start, end) = (self.sim.t(), self.sim.t() + span);
        let pieces = (span / piece.max(span * 1e-6)).round().max(1.0);
        for k in 1..=pieces as u64 {
            let t = if k == pieces as u64 { end } else { start + span * k as f64 / pieces };
            if let Err(e) = self.sim.advance_to(t) {
                self.halted = Some(e.to_string());
                break;
            }
            if deadline.is_some_and(|d| web_time::Instant::now() >= d) {
                break;
            }
        }
        self.record(false);
        self.sim.t() - start
    }

    /// One integrator step.
    pub fn single_step(&mut self) {
        if self.can_run() {
            if let Err(e) = self.sim.step() {
                self.halted = Some(e.to_string());
            }
            self.record(true);
        }
    }

    /// Lets a halted run go on from its last good state.
    pub fn resume(&mut self) {
        self.halted = None;
    }

    /// Updates the drawing memory and the camera, and adds a plot sample when one is due (or
    /// `always`: after a reset or a single step, which the user wants to see).
    fn record(&mut self, always: bool) {
        let t = self.sim.t();
        let x = self.sim.state();
        let u = self.sim.input();
        self.visuals.update(self.setup.system, &self.setup.params, &x, t);
        if self.follow
            && let Some(target) = crate::scene::follow_target(self.setup.system, &self.setup.params, &x)
        {
            self.camera.target = target;
        }
        // Impacts change the energy by what they lose: that is not drift.
        let events = self.sim.events();
        for e in &events[self.events_seen.min(events.len())..] {
            self.log.push(format!("t = {:.4} s  {} ({})", e.t, event_text(e.kind), e.detail));
            if e.energy_change != 0.0 {
                self.energy_reference += e.energy_change;
                let text = format!("{} {} J", event_text(e.kind), fmt_short(e.energy_change, 3));
                self.marks.push_back(Mark { t: e.t, text });
            }
        }
        self.events_seen = events.len();
        let due = self.history.back().is_none_or(|last| t - last.t >= HISTORY_SPACING || t < last.t);
        if always || due {
            let conserved = self.sim.conserves_energy();
            let momentum_drift = match (self.sim.momentum(), self.momentum_reference) {
                (Some((_, _, p)), Some(reference)) => Some(p - reference),
                _ => None,
            };
            self.history.push_back(Sample {
                t,
                x,
                u,
                mechanical: self.sim.mechanical_energy(),
                work: self.sim.input_work(),
                drift: conserved.then(|| self.sim.energy() - self.energy_reference),
                momentum_drift,
                segment: self.segment,
            });
        }
        while self.history.front().is_some_and(|s| t - s.t > HISTORY_SECONDS) {
            self.history.pop_front();
        }
        while self.marks.front().is_some_and(|m| t - m.t > HISTORY_SECONDS) {
            self.marks.pop_front();
        }
    }
}

/// A round step a little below `dt_max` [s]: 1, 2 or 5 times a power of ten.
fn nice_step_below(dt_max: f64) -> f64 {
    let decade = libm::pow(10.0, libm::floor(libm::log10(0.9 * dt_max)));
    [5.0, 2.0, 1.0].into_iter().map(|m| m * decade).find(|&s| s <= 0.9 * dt_max).unwrap_or(decade)
}

fn event_text(kind: EventKind) -> &'static str {
    match kind {
        EventKind::Stick => "rotor stuck",
        EventKind::Breakaway => "rotor broke free",
        EventKind::Liftoff => "lift-off",
        EventKind::Touchdown => "touch-down",
        EventKind::Fell => "fell",
    }
}
