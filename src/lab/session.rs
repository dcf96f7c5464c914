//! One system's run as the app shows it: the validated setup, the simulation built from it,
//! the camera, the plotted history, the drawing memory and the event log. Its fields are
//! private: the setup is always one the core accepted, and a halted run always says why.

use std::collections::VecDeque;

use crate::dynamics::control::Kick;
use crate::dynamics::design::{LocusPoint, Weight, log_space, lqr_locus};
use crate::dynamics::format::fmt_short;
use crate::dynamics::{
    ControlConfig, ControlMode, EventKind, Integrator, Setup, Simulation, Stability, StepTracker, SystemKind,
};
use crate::render::{OrbitCamera, Scene};
use crate::scenario::{MapView, Scenario};
use crate::scene::{View, Visuals};

use super::map::{Map, MapSettings};

/// How many seconds of simulated time the plots keep.
pub const HISTORY_SECONDS: f64 = 10.0;
/// Plot samples are at least this far apart in simulated time [s]: 500 points per line over the
/// window, whatever the frame rate or speed (plot cost grows with points).
const HISTORY_SPACING: f64 = HISTORY_SECONDS / 500.0;

/// Whether [`Session::record`] adds a plot sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Keep {
    /// Always: after a reset or a single step, which the user wants to see, and at the fixed
    /// step's sample times.
    Always,
    /// Where the last is [`HISTORY_SPACING`] ago (the adaptive integrator's runs).
    IfDue,
    /// Not: a frame of the fixed step that ended between its sample times.
    Never,
}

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
    /// The linear ghost's state and inputs at the same time, while it runs.
    pub ghost: Option<(Vec<f64>, Vec<f64>)>,
    /// The controller's last measurement (NaN where not measured), where the loop is sampled.
    pub measured: Option<Vec<f64>>,
    /// The observer's estimate, where one runs.
    pub estimate: Option<Vec<f64>>,
    /// The force from outside, where one acts (in its coordinate's unit).
    pub disturbance: Option<f64>,
    /// The size of a drag's force [N], while a body is dragged.
    pub drag: Option<f64>,
}

/// A drag with the pointer: a spring from a body's handle to a point.
#[derive(Clone, Debug, PartialEq)]
pub struct Drag {
    /// Which handle ([`crate::scene::Handle::name`]).
    pub handle: &'static str,
    /// Where the pointer holds it [m].
    pub target: glam::Vec3,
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
}

/// The linear model run beside the nonlinear one from the same start ("the ghost"): the
/// linearization about the setpoint's equilibrium with the same controller, saturation
/// included.
#[derive(Clone, Debug)]
pub struct Ghost {
    sim: Box<dyn Simulation>,
    /// Why it stopped (it grew out of every range: a linear model has no floor).
    pub halted: Option<String>,
    /// The largest `|x - x_ghost|` of each state since the start, and when it was reached [s].
    pub gap: Vec<(f64, f64)>,
}

impl Ghost {
    /// The ghost's simulation.
    pub fn sim(&self) -> &dyn Simulation {
        self.sim.as_ref()
    }
}

/// Step metrics of the setpoint's state since the last step (a reset or a setpoint change,
/// under LQR), for the nonlinear run and the ghost.
#[derive(Clone, Debug)]
pub struct StepWatch {
    /// The state measured (public order).
    pub output: usize,
    pub nonlinear: StepTracker,
    pub linear: Option<StepTracker>,
    /// When the body fell after the step [s] (the robot; the step's time where it started
    /// down): from there the output is not the upright loop's response.
    pub fell_at: Option<f64>,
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
    /// The setup is too stiff to simulate, or RK4's step is beyond its stability for it (see
    /// the warning): the run waits for an edit, or (the latter) for [`Session::run_beyond_limit`].
    blocked: bool,
    /// The user asked to run RK4 beyond its stability anyway (until the step is fine again).
    beyond_limit: bool,
    /// Why the last edit was rejected (shown inline; the previous value stays).
    error: Option<String>,
    /// Why the simulation stopped by itself (divergence).
    halted: Option<String>,
    lqr: Option<LqrSummary>,
    /// Why the loop as it runs is unstable, where it is ([`Setup::unstable_loop`]).
    unstable: Option<String>,
    /// The view the scenario this session was loaded from asked for (the panel and speed are
    /// the app's to apply).
    view_asked: crate::scenario::AppView,
    /// The controller's input furthest beyond its declared range since the last change (seen
    /// at the ends of the run's pieces, a few milliseconds apart).
    input_excess: crate::dynamics::control::InputExcess,
    /// Events already written to the log.
    events_seen: usize,
    /// Kicks that start before this time [s] are in the log.
    kicks_logged_to: f64,
    /// Counts the resets: a new history each time (the plots start afresh with it).
    generation: u32,
    log: Vec<String>,
    /// Whether the linear ghost runs, and the ghost itself.
    ghost_on: bool,
    ghost: Option<Ghost>,
    /// The step being measured (`None` in open loop, without a setpoint, or for a zero step).
    step: Option<StepWatch>,
    /// The weight the root locus sweeps, and the locus about the current design.
    locus_weight: Option<Weight>,
    locus: Vec<LocusPoint>,
    /// The phase portrait's axes and the region-of-attraction map behind it.
    map: Map,
    /// Whether the map is computed and drawn.
    map_on: bool,
    /// A body held by the pointer, and the force its spring pulls with [N].
    drag: Option<Drag>,
    drag_force: Option<glam::Vec3>,
}

/// The pole map's points `(re, im)`: open loop, closed loop.
pub type PoleMap = (Vec<(f64, f64)>, Vec<(f64, f64)>);

/// The linear ghost in the 3D view: translucent pale blue (linear RGBA).
const GHOST_COLOR: crate::render::Color = [0.15, 0.4, 1.0, 0.45];

/// A drag's spring in the 3D view: red.
const DRAG_COLOR: crate::render::Color = [0.85, 0.1, 0.1, 1.0];
/// The observer's estimate in the 3D view: translucent orange.
const ESTIMATE_COLOR: crate::render::Color = [1.0, 0.45, 0.05, 0.45];

/// How many points the root locus has over its four decades.
pub const LOCUS_POINTS: usize = 81;

impl Session {
    pub fn new(setup: Setup) -> Result<Self, String> {
        let sim = setup.build().map_err(|e| e.to_string())?;
        let setup_system = setup.system;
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
            beyond_limit: false,
            error: None,
            halted: None,
            lqr: None,
            unstable: None,
            input_excess: Default::default(),
            view_asked: Default::default(),
            events_seen: 0,
            kicks_logged_to: 0.0,
            generation: 0,
            log: Vec::new(),
            ghost_on: false,
            ghost: None,
            step: None,
            locus_weight: None,
            locus: Vec::new(),
            map: Map::new(MapSettings::default_for(setup_system)),
            map_on: false,
            drag: None,
            drag_force: None,
        };
        session.after_change();
        session.restart_step();
        session.record(Keep::Always);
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
        if let Some(view) = &scenario.map {
            session.set_map_settings(view.settings.clone());
            session.set_map_on(view.on);
        }
        session.set_ghost(scenario.view.ghost);
        session.set_locus(scenario.view.locus);
        // What the app makes of the rest (the panel, the speed).
        session.view_asked = scenario.view.clone();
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

    /// The open-loop linear model at the setpoint's equilibrium.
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
        // an edit instead. RK4 beyond its stability waits too: its numbers are the
        // integrator's, not the model's, and need not blow up to be wrong (they can settle
        // on a state no motion reaches, a platform resting in mid-air). Unless asked to run
        // anyway: to see how RK4 fails.
        use crate::dynamics::Error;
        if !matches!(check, Err(Error::Stiff { .. })) {
            self.beyond_limit = false;
        }
        self.blocked = match &check {
            Err(Error::TooStiff { .. }) => true,
            Err(Error::Stiff { .. }) => !self.beyond_limit,
            _ => false,
        };
        self.warning = match check {
            Err(e @ crate::dynamics::Error::Stiff { dt_max, .. }) => {
                Some((e.to_string(), Some(nice_step_below(dt_max))))
            }
            Err(e) => Some((e.to_string(), None)),
            Ok(()) => None,
        };
    }

    /// Runs RK4 beyond its stability for this setup after all, where that is what stops the
    /// run (to see the integrator fail); the warning stays.
    pub fn run_beyond_limit(&mut self) {
        self.beyond_limit = true;
        self.check_step();
    }

    /// Whether the run waits for an edit (too stiff, or a step beyond RK4's stability that
    /// [`Session::run_beyond_limit`] would run anyway).
    pub fn blocked(&self) -> bool {
        self.blocked
    }

    /// Whether RK4 runs beyond its stability because the user asked for it.
    pub fn beyond_limit(&self) -> bool {
        self.beyond_limit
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

    /// Why the loop as it runs is unstable (a sampled one too slow for its gain), where it is.
    pub fn unstable_loop(&self) -> Option<&str> {
        self.unstable.as_deref()
    }

    /// The view the scenario this session came from asked for (default where it came from
    /// none).
    pub fn view_asked(&self) -> &crate::scenario::AppView {
        &self.view_asked
    }

    /// Under LQR, the loop's verdict where it does not grow ([`Setup::stable_loop`]).
    pub fn stable_loop(&self) -> Option<String> {
        self.lqr.as_ref().and_then(|l| self.setup.stable_loop(&l.poles))
    }

    /// The event log, one line per event.
    pub fn log(&self) -> &[String] {
        &self.log
    }

    /// The pole map's points: the open-loop poles (eigenvalues of `A` at the setpoint's
    /// equilibrium) and, under LQR, the closed-loop ones (of `A - B K`), as `(re, im)`.
    pub fn poles(&self) -> PoleMap {
        let open = self
            .linear
            .as_ref()
            .map(|m| m.analysis.eigenvalues.iter().map(|l| (l.re, l.im)).collect())
            .unwrap_or_default();
        let closed = self.lqr.as_ref().map(|l| l.poles.clone()).unwrap_or_default();
        (open, closed)
    }

    /// Whether the linear ghost is switched on.
    pub fn ghost_on(&self) -> bool {
        self.ghost_on
    }

    /// The linear ghost, while it is on (and could be built).
    pub fn ghost(&self) -> Option<&Ghost> {
        self.ghost.as_ref()
    }

    /// The step being measured.
    pub fn step_watch(&self) -> Option<&StepWatch> {
        self.step.as_ref()
    }

    /// Why the step's metrics are not, or no longer, those of the loop's response to the
    /// step: the run stopped, the body fell, the loop as it runs is unstable, the linear model
    /// stopped. Empty where they are.
    pub fn step_caveats(&self) -> Vec<String> {
        let Some(watch) = &self.step else { return Vec::new() };
        let mut caveats = Vec::new();
        if let Some(why) = &self.halted {
            caveats.push(format!(
                "the run stopped at t = {} s ({why}): the metrics are of the response up to then",
                fmt_short(self.sim.t(), 4)
            ));
        }
        if let Some(t) = watch.fell_at {
            caveats.push(format!(
                "the body fell at t = {} s: from there the output is the fallen robot's, not the \
                 upright loop's response",
                fmt_short(t, 4)
            ));
        }
        if let Some(why) = &self.unstable {
            caveats.push(format!("the loop as it runs is unstable ({why}): the response will not settle"));
        }
        if let (Some(_), Some(ghost)) = (&watch.linear, &self.ghost)
            && let Some(why) = &ghost.halted
        {
            caveats.push(format!(
                "the linear model stopped at t = {} s ({why}): its column ends there",
                fmt_short(ghost.sim.t(), 4)
            ));
        }
        caveats
    }

    /// Whether the nonlinear run's step can no longer reach what it has not reached: the run
    /// stopped, or the body fell.
    pub fn step_over(&self) -> bool {
        self.halted.is_some() || self.step.as_ref().is_some_and(|w| w.fell_at.is_some())
    }

    /// The weight the root locus sweeps.
    pub fn locus_weight(&self) -> Option<Weight> {
        self.locus_weight
    }

    /// The root locus: the closed-loop poles as the weight takes values over four decades
    /// around its current one (empty without a weight or outside LQR).
    pub fn locus(&self) -> &[LocusPoint] {
        &self.locus
    }

    /// Switches the linear ghost on (from the current state, at the current time) or off.
    pub fn set_ghost(&mut self, on: bool) {
        self.ghost_on = on;
        self.ghost = None;
        if on {
            self.start_ghost();
            self.restart_step();
        } else if let Some(watch) = self.step.as_mut() {
            // No ghost, no ghost metrics (not the last ones, frozen).
            watch.linear = None;
        }
    }

    /// Starts the ghost from the nonlinear run's state now.
    fn start_ghost(&mut self) {
        // Where the run is, time included, so that the two stay in step.
        let t = self.sim.t();
        self.ghost = match self.setup.build_linear_from(t, &self.sim.state()) {
            Ok(sim) => {
                let n = self.setup.spec().states.len();
                Some(Ghost { sim, halted: None, gap: vec![(0.0, t); n] })
            }
            Err(e) => {
                self.error = Some(format!("no linear ghost: {e}"));
                None
            }
        };
    }

    /// The phase portrait's axes and the map's settings.
    pub fn map(&self) -> &Map {
        &self.map
    }

    pub fn map_on(&self) -> bool {
        self.map_on
    }

    /// New axes or map settings (checked; on error the old ones stay and the error shows).
    pub fn set_map_settings(&mut self, settings: MapSettings) {
        match settings.check(&self.setup) {
            Ok(()) => {
                self.map.set_settings(settings);
                self.error = None;
            }
            Err(e) => self.error = Some(e.to_string()),
        }
    }

    /// Draws the region-of-attraction map behind the phase portrait (computing it) or not.
    pub fn set_map_on(&mut self, on: bool) {
        self.map_on = on;
    }

    /// Computes more of the map, while `more()` says so (a frame's slice of time).
    pub fn work_on_map(&mut self, more: &mut dyn FnMut() -> bool) {
        if self.map_on {
            self.map.work(&self.setup, more);
        }
    }

    /// Chooses the weight the root locus sweeps.
    pub fn set_locus(&mut self, weight: Option<Weight>) {
        self.locus_weight = weight;
        self.update_locus();
    }

    fn update_locus(&mut self) {
        self.locus.clear();
        let Some(weight) = self.locus_weight else { return };
        if self.setup.control.mode != ControlMode::Lqr {
            return;
        }
        let (Some(value), Ok(lin)) = (weight.get(&self.setup.control), self.setup.linearize()) else {
            return;
        };
        let values = log_space(value / 100.0, value * 100.0, LOCUS_POINTS);
        self.locus = lqr_locus(&lin, &self.setup.control, weight, &values);
    }

    /// Begins measuring a step of the setpoint's state from where it is now (under LQR).
    fn restart_step(&mut self) {
        self.step = None;
        if self.setup.control.mode != ControlMode::Lqr {
            return;
        }
        let (Some(output), Some(model)) = (self.setup.setpoint_output(), self.linear.as_ref()) else {
            return;
        };
        let target = model.linearization.x_eq[output];
        let t = self.sim.t();
        let Some(nonlinear) = StepTracker::new(t, self.sim.state()[output], target) else { return };
        let linear = self.ghost.as_ref().and_then(|g| StepTracker::new(t, g.sim.state()[output], target));
        let fell_at = self.sim.is_down().then_some(t);
        self.step = Some(StepWatch { output, nonlinear, linear, fell_at });
        self.push_step();
    }

    /// Feeds the step metrics the current moment.
    fn push_step(&mut self) {
        let Some(watch) = self.step.as_mut() else { return };
        let (t, x, u) = (self.sim.t(), self.sim.state(), self.sim.input());
        watch.nonlinear.push(t, x[watch.output], &u);
        if watch.fell_at.is_none() && self.sim.is_down() {
            watch.fell_at = Some(t);
        }
        if let (Some(tracker), Some(ghost)) = (watch.linear.as_mut(), self.ghost.as_ref())
            && ghost.halted.is_none()
        {
            tracker.push(ghost.sim.t(), ghost.sim.state()[watch.output], &ghost.sim.input());
        }
    }

    /// Brings the ghost to the run's time and measures how far apart they are.
    fn advance_ghost(&mut self) {
        let Some(ghost) = self.ghost.as_mut() else { return };
        if ghost.halted.is_some() {
            return;
        }
        let t = self.sim.t();
        if let Err(e) = ghost.sim.advance_to(t) {
            ghost.halted = Some(e.to_string());
            return;
        }
        for ((gap, a), b) in ghost.gap.iter_mut().zip(self.sim.state()).zip(ghost.sim.state()) {
            let d = (a - b).abs();
            if d > gap.0 {
                *gap = (d, t);
            }
        }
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
        // Drawn about a point near the subject: the camera is moved with it, so the picture is
        // the same (see `render_origin`).
        let origin = crate::scene::render_origin(self.setup.system, &self.setup.params, &x);
        let shift = glam::DVec3::from_array(origin).as_vec3();
        let camera = OrbitCamera { target: self.camera.target - shift, ..self.camera };
        let view = View {
            system: self.setup.system,
            params: &self.setup.params,
            state: &x,
            input: &u,
            trail: &trail,
            propeller_angle: self.visuals.propeller_angle,
            origin,
        };
        let mut scene = crate::scene::build(&view, camera);
        let mut ghosts = Vec::new();
        if let Some(ghost) = self.ghost.as_ref().filter(|g| g.halted.is_none()) {
            ghosts.push((ghost.sim.state(), ghost.sim.input(), GHOST_COLOR));
        }
        if let Some(estimate) = self.sim.estimate() {
            ghosts.push((estimate, u.clone(), ESTIMATE_COLOR));
        }
        if let (Some(drag), Some(force)) = (&self.drag, self.drag_force) {
            let handles = crate::scene::handles(self.setup.system, &self.setup.params, &x);
            if let Some(h) = handles.iter().find(|h| h.name == drag.handle) {
                // The spring as an arrow along its force, to the point held.
                scene.sphere(drag.target - shift, 0.012, DRAG_COLOR);
                if force.length() > 1e-6 {
                    scene.arrow(h.position - shift, drag.target - shift, 0.006, DRAG_COLOR);
                }
            }
        }
        for (gx, gu, color) in ghosts {
            let view = View { state: &gx, input: &gu, trail: &[], ..view };
            let ghost_scene = crate::scene::build(&view, camera);
            // Only what moved: the fixed parts would be drawn twice in the same place.
            let moved: Vec<_> = ghost_scene
                .instances
                .into_iter()
                .filter(|g| {
                    !scene
                        .instances
                        .iter()
                        .any(|i| i.shape == g.shape && i.world_from_local == g.world_from_local)
                })
                .map(|mut g| {
                    g.color = color;
                    g
                })
                .collect();
            scene.instances.extend(moved);
        }
        scene
    }

    /// What the run shows now that its model does not describe, in a sentence each (a rope that
    /// would be slack, the pulleys' mass through its pulley): the physics goes on, and this says
    /// what it means.
    pub fn caveats(&self) -> Vec<String> {
        let mut out = self.sim.caveats();
        out.extend(self.input_excess_text());
        let (x, u) = (self.sim.state(), self.sim.input());
        let view = View {
            system: self.setup.system,
            params: &self.setup.params,
            state: &x,
            input: &u,
            trail: &[],
            propeller_angle: 0.0,
            origin: [0.0; 3],
        };
        out.extend(crate::scene::caveats(&view));
        out
    }

    /// The plotted history as a table (time, states, inputs, `T+V`, `W_in`, and the events
    /// within it), as "Export" writes it.
    pub fn history_table(&self) -> crate::dynamics::Table {
        let spec = self.setup.spec();
        let sampling = &self.setup.control.sampling;
        let measured = if sampling.is_sampled() { sampling.measured() } else { Vec::new() };
        let observed = self.history.iter().any(|s| s.estimate.is_some());
        let mut table = crate::dynamics::Table::new(spec, true).with_sensing(spec, &measured, observed);
        for sample in &self.history {
            let sensed = crate::dynamics::table::Sensed {
                measurement: sample.measured.as_deref(),
                estimate: sample.estimate.as_deref(),
            };
            table.push_sensed(sample.t, &sample.x, &sample.u, [sample.mechanical, sample.work], sensed);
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
        // The map's settings where they are not the system's default or the map is drawn: a
        // link to a map opens on it.
        let settings = &self.map.settings;
        let map = (self.map_on || *settings != MapSettings::default_for(self.setup.system))
            .then(|| MapView { settings: settings.clone(), on: self.map_on });
        let view =
            crate::scenario::AppView { ghost: self.ghost_on, locus: self.locus_weight, ..Default::default() };
        Scenario { setup: self.setup.clone(), camera: Some(self.camera), time: Default::default(), map, view }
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
                self.kicks_logged_to = 0.0;
                self.generation += 1;
                self.log.clear();
                self.history.clear();
                self.marks.clear();
                self.visuals.clear();
                self.after_change();
                if self.ghost_on {
                    self.start_ghost();
                }
                self.restart_step();
                self.record(Keep::Always);
            }
            Err(e) => self.error = Some(e.to_string()),
        }
    }

    /// After a reset or an edit: a new segment of the drift plot, the LQR summary, the step
    /// check.
    fn after_change(&mut self) {
        self.energy_reference = self.sim.energy();
        self.momentum_reference = self.sim.momentum().map(|(_, _, v)| v);
        self.segment += 1;
        self.linear = self.setup.linearize().ok().map(crate::dynamics::LinearModel::new);
        self.verdict =
            self.linear.as_ref().map(|m| (m.analysis.stability, m.analysis.stability_reason.clone()));
        self.check_step();
        self.lqr = match self.setup.control.mode {
            ControlMode::Lqr => self.setup.loop_gain().ok().map(|(k, poles)| LqrSummary {
                k: (0..k.nrows()).map(|i| k.row(i).iter().copied().collect()).collect(),
                poles: poles.iter().map(|l| (l.re, l.im)).collect(),
            }),
            ControlMode::OpenLoop => None,
        };
        self.unstable = self.lqr.as_ref().and_then(|l| self.setup.unstable_loop(&l.poles));
        self.input_excess = Default::default();
        self.note_inputs();
        self.update_locus();
    }

    /// Notes the inputs of the state reached against their declared ranges.
    fn note_inputs(&mut self) {
        let spec = self.setup.spec();
        self.input_excess.note(spec, self.sim.t(), &self.sim.input());
    }

    /// The controller's input beyond its declared range since the last change, in words.
    fn input_excess_text(&self) -> Option<String> {
        self.input_excess.describe(
            self.setup.spec(),
            self.setup.control.u_max,
            self.setup.control.mode == ControlMode::Lqr,
        )
    }

    /// Why a run that broke down did: an unstable loop, else an input beyond its range (the
    /// state it stopped at included), else nothing known (the integrator is blamed).
    fn cause(&mut self) -> Option<String> {
        self.note_inputs();
        self.unstable.clone().or_else(|| self.input_excess_text())
    }

    /// Applies new parameter values; on error keeps the old ones and says why.
    pub fn set_params(&mut self, params: Vec<f64>) {
        match self.sim.set_params(&params, &self.setup.control) {
            Ok(()) => {
                self.setup.params = params;
                self.error = None;
                if let Some(ghost) = self.ghost.as_mut()
                    && let Err(e) = ghost.sim.set_params(&self.setup.params, &self.setup.control)
                {
                    ghost.halted = Some(e.to_string());
                }
                self.after_change();
                // The equilibrium may have moved: a new step from here.
                self.restart_step();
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
                let restep = control.setpoint != self.setup.control.setpoint
                    || control.mode != self.setup.control.mode;
                self.setup.control = control;
                self.error = None;
                if let Some(ghost) = self.ghost.as_mut()
                    && let Err(e) = ghost.sim.set_control(&self.setup.control)
                {
                    ghost.halted = Some(e.to_string());
                }
                self.after_change();
                if restep {
                    self.restart_step();
                }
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
                if let Some(ghost) = self.ghost.as_mut() {
                    ghost.sim.set_integrator(integrator);
                }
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
        let integrator = self.sim.integrator();
        if integrator.method != crate::dynamics::Method::Rk4 {
            return self.advance_adaptive(span, piece, deadline);
        }
        // The fixed step: pieces that end at multiples of `piece` counted from t = 0, and
        // history samples at multiples of `HISTORY_SPACING` in whole pieces, so that the
        // pieces, the samples and (the steps being on their own grid) the trajectory are the
        // same whatever the frames: the page's history is `simulate --every` of the same
        // spacing, bit for bit.
        let dt = integrator.dt;
        let piece_steps = libm::round(piece / dt).max(1.0);
        let sample_steps = piece_steps * libm::round(HISTORY_SPACING / (piece_steps * dt)).max(1.0);
        let start = self.sim.t();
        let end = start + span;
        let tol = crate::dynamics::sim::grid_tol(dt);
        loop {
            let t = self.sim.t();
            let next = (libm::floor((t / dt + 1e-6) / piece_steps) + 1.0) * piece_steps * dt;
            // A drag's spring follows the body piece by piece (the simulation itself stops
            // where a kick starts and ends).
            self.apply_push();
            if let Err(e) = self.sim.advance_to(next.min(end)) {
                self.halted = Some(e.because(self.cause()).to_string());
                break;
            }
            // The ghost and the step metrics follow every piece (a few ms of simulated
            // time), so the metrics do not depend on the frame rate.
            self.note_inputs();
            self.advance_ghost();
            self.push_step();
            let t = self.sim.t();
            let n = libm::round(t / dt);
            let on_sample = (t - n * dt).abs() <= tol && n % sample_steps == 0.0;
            if on_sample {
                self.record(Keep::Always);
            }
            if t >= end - tol || deadline.is_some_and(|d| web_time::Instant::now() >= d) {
                break;
            }
        }
        // The view, the camera and the log at the state reached (a halted run's last good one
        // included), between samples too.
        self.record(Keep::Never);
        self.sim.t() - start
    }

    /// [`Session::advance_within`] for the adaptive integrator, whose steps are its own: pieces
    /// of the span, a history sample at the end where one is due.
    fn advance_adaptive(&mut self, span: f64, piece: f64, deadline: Option<web_time::Instant>) -> f64 {
        let (start, end) = (self.sim.t(), self.sim.t() + span);
        let pieces = (span / piece.max(span * 1e-6)).round().max(1.0);
        for k in 1..=pieces as u64 {
            let t = if k == pieces as u64 { end } else { start + span * k as f64 / pieces };
            self.apply_push();
            if let Err(e) = self.sim.advance_to(t) {
                self.halted = Some(e.because(self.cause()).to_string());
                break;
            }
            self.note_inputs();
            self.advance_ghost();
            self.push_step();
            if deadline.is_some_and(|d| web_time::Instant::now() >= d) {
                break;
            }
        }
        self.record(Keep::IfDue);
        self.sim.t() - start
    }

    /// Holds a body with the pointer (a spring to the target, updated every few milliseconds
    /// of simulated time), or lets go.
    pub fn set_drag(&mut self, drag: Option<Drag>) {
        self.drag = drag;
        if self.drag.is_some() {
            self.apply_push();
        } else {
            self.sim.set_push(None);
            self.drag_force = None;
        }
    }

    /// The body held, where one is.
    pub fn drag(&self) -> Option<&Drag> {
        self.drag.as_ref()
    }

    /// The drag's force now [N], while a body is held.
    pub fn drag_force(&self) -> Option<glam::Vec3> {
        self.drag_force
    }

    /// Gives forced coordinate `coordinate` a kick now: the generalized impulse `impulse` [N s
    /// or N m s] as a constant force over the next 10 ms of simulated time
    /// ([`crate::dynamics::control::KICK_DURATION`]). The kick joins the setup's
    /// (`control.kicks`): a restart, a scenario file and a link replay it.
    pub fn kick(&mut self, coordinate: usize, impulse: f64) -> Result<(), String> {
        let mut kicks = self.setup.control.kicks.clone();
        kicks.push(Kick { coordinate, impulse, at: self.sim.t() });
        self.set_kicks(kicks)
    }

    /// Replaces the kicks of the run, in the simulation, the ghost and the setup. The core
    /// checks them (coordinates, impulses, times, at most
    /// [`crate::dynamics::control::MAX_KICKS`]); refused, the run keeps the ones it had.
    pub fn set_kicks(&mut self, kicks: Vec<Kick>) -> Result<(), String> {
        self.setup.check_kicks(&kicks).map_err(|e| e.to_string())?;
        self.sim.set_kicks(&kicks);
        if let Some(ghost) = self.ghost.as_mut() {
            ghost.sim.set_kicks(&kicks);
        }
        self.setup.control.kicks = kicks;
        Ok(())
    }

    /// Sets the forces from outside for the state now: the drag's spring.
    fn apply_push(&mut self) {
        let mut forces: Option<Vec<f64>> = None;
        self.drag_force = None;
        if let Some(drag) = &self.drag {
            let handles = crate::scene::handles(self.setup.system, &self.setup.params, &self.sim.state());
            if let Some(h) = handles.iter().find(|h| h.name == drag.handle) {
                // The spring's limit is three times the body's weight under this system's gravity.
                let spec = self.setup.spec();
                let g =
                    spec.parameters.iter().position(|q| q.name == "g").map_or(9.81, |i| self.setup.params[i]);
                let (generalized, force) = crate::scene::drag_forces(h, drag.target, g);
                forces = Some(generalized);
                self.drag_force = Some(force);
            }
        }
        self.sim.set_push(forces.as_deref());
    }

    /// One integrator step.
    pub fn single_step(&mut self) {
        if self.can_run() {
            if let Err(e) = self.sim.step() {
                self.halted = Some(e.because(self.cause()).to_string());
            }
            self.note_inputs();
            self.advance_ghost();
            self.push_step();
            self.record(Keep::Always);
        }
    }

    /// Lets a halted run go on from its last good state.
    pub fn resume(&mut self) {
        self.halted = None;
    }

    /// Updates the drawing memory, the camera and the log, and adds a plot sample as `keep`
    /// says.
    fn record(&mut self, keep: Keep) {
        let t = self.sim.t();
        let x = self.sim.state();
        let u = self.sim.input();
        self.visuals.update(self.setup.system, &self.setup.params, &x, t);
        // While a body is held the camera stays put: the point under the pointer must not
        // move with the body it pulls.
        if self.follow
            && self.drag.is_none()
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
        // The kicks as they start (a restart replays them, and says so).
        let forced = self.setup.system.forced();
        for k in &self.setup.control.kicks {
            if self.kicks_logged_to <= k.at
                && k.at < t
                && let Some(f) = forced.get(k.coordinate)
            {
                self.log.push(format!(
                    "t = {:.4} s  kick of {} {} s on {}",
                    k.at,
                    fmt_short(k.impulse, 4),
                    f.unit,
                    f.name
                ));
            }
        }
        self.kicks_logged_to = self.kicks_logged_to.max(t);
        let due = self.history.back().is_none_or(|last| t - last.t >= HISTORY_SPACING || t < last.t);
        if keep == Keep::Always || (keep == Keep::IfDue && due) {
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
                ghost: self
                    .ghost
                    .as_ref()
                    .filter(|g| g.halted.is_none())
                    .map(|g| (g.sim.state(), g.sim.input())),
                measured: self.sim.measurement(),
                estimate: self.sim.estimate(),
                disturbance: self.sim.disturbance_now(),
                drag: self.drag_force.map(|f| f64::from(f.length())),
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
