//! The app's state: one session per system, which one is shown, whether time runs and how
//! fast. Front ends read it and change it only through [`Action`]s ([`Lab::apply`]); it knows
//! nothing of egui, the GPU or the platform, so the window, the page, offscreen rendering and
//! the UI tests drive the same lab.

mod action;
mod map;
mod session;

pub use action::Action;
pub use map::{Batch, MAX_CELLS, Map, MapSettings, Remote, cells_from_words, job_text, run_job, set_remote};
pub use session::{Drag, Ghost, HISTORY_SECONDS, LOCUS_POINTS, LqrSummary, Sample, Session, StepWatch};

use crate::dynamics::{ControlMode, Method, Setup, SystemKind};
use crate::scenario::Scenario;

/// Most wall-clock time one frame may stand for [s]: a longer gap (a hidden tab, a debugger) is
/// dropped rather than simulated. Software rendering draws 4–5 frames a second, so a frame of
/// 0.2 s must still count in full.
const MAX_FRAME_TIME: f64 = 0.25;

/// Wall-clock time a frame may spend simulating [s]: beyond it, the rest of the frame's
/// simulated time is dropped (the run goes slower than asked, and the UI says so), so a run
/// that the CPU cannot carry in real time does not freeze the page.
const SIMULATION_BUDGET: f64 = 0.012;

/// Wall-clock time a frame may spend on the region-of-attraction map [s], so that a frame's
/// CPU stays under 8 ms where drawing takes 1–2 (runs under way finish: one 10 s robot run is
/// under a millisecond).
const MAP_BUDGET: f64 = 0.006;

/// Simulated time between checks of the budget [s].
const BUDGET_PIECE: f64 = 0.004;

/// How long the real-time factor's average remembers [s]: long enough to hold steady at four
/// frames a second (software rendering), short enough to follow a change of speed.
const REALTIME_MEMORY: f64 = 3.0;

/// How long frames must have come since the measurement began (a start, play, a change of
/// system or speed) before the real-time factor is told [s]: the first frames after a change
/// of speed are too few to tell it by (it read 0.91x at once on a switch to 4x).
const REALTIME_SETTLE: f64 = 1.0;

/// Speeds the lab runs at (simulated seconds per wall-clock second).
pub use crate::scenario::SPEED_RANGE;

/// What the page or the command line asks the app to start with.
#[derive(Clone, Debug, Default)]
pub struct StartOptions {
    pub system: SystemKind,
    pub control: ControlMode,
    /// A scenario to load (overrides `system` and `control`).
    pub scenario: Option<Scenario>,
    /// Start paused.
    pub paused: bool,
}

#[derive(Clone)]
pub struct Lab {
    /// One per system, in [`SystemKind::ALL`] order.
    sessions: Vec<Session>,
    current: SystemKind,
    running: bool,
    /// Simulated seconds per wall-clock second, in [`SPEED_RANGE`].
    speed: f64,
    /// Scenarios loaded so far: the UI applies the view each new one asks for.
    loads: u32,
    /// Wall-clock time not yet simulated, at speed [s] (RK4 advances in whole steps).
    accumulator: f64,
    /// Simulated and wall-clock seconds of the recent frames, exponentially weighted: their
    /// ratio is the real-time factor.
    simulated: f64,
    elapsed: f64,
}

impl Lab {
    /// The lab a start asks for, and a message if part of it could not be honoured (a
    /// scenario that does not load).
    pub fn new(options: StartOptions) -> (Self, Option<String>) {
        let sessions: Vec<Session> = SystemKind::ALL
            .iter()
            .map(|&kind| {
                // The declared defaults are valid by construction (tests check it).
                Session::new(Setup::new(kind))
                    .unwrap_or_else(|e| panic!("default setup of {} failed: {e}", kind.name()))
            })
            .collect();
        let mut lab = Self {
            sessions,
            current: options.system,
            running: !options.paused,
            speed: 1.0,
            loads: 0,
            accumulator: 0.0,
            simulated: 0.0,
            elapsed: 0.0,
        };
        let mut problem = None;
        if let Some(scenario) = options.scenario {
            lab.current = scenario.setup.system;
            if let Err(e) = lab.apply(Action::LoadScenario(Box::new(scenario))) {
                problem = Some(format!("scenario not loaded: {e}"));
            }
        } else if options.control == ControlMode::Lqr {
            let mut control = lab.session().setup().control.clone();
            control.mode = ControlMode::Lqr;
            let session = lab.session_mut();
            session.set_control(control);
            session.reset();
        }
        (lab, problem)
    }

    /// A paused lab showing `session` (offscreen pictures of the app).
    pub fn showing(session: Session) -> Self {
        let (mut lab, _) = Self::new(StartOptions { paused: true, ..StartOptions::default() });
        lab.install(session);
        lab
    }

    /// The session shown now.
    pub fn session(&self) -> &Session {
        &self.sessions[self.current.index()]
    }

    /// The session of a system.
    pub fn session_of(&self, system: SystemKind) -> &Session {
        &self.sessions[system.index()]
    }

    fn session_mut(&mut self) -> &mut Session {
        &mut self.sessions[self.current.index()]
    }

    /// Whether simulated time runs: playing, and the shown session not halted (the others
    /// play on when shown).
    pub fn running(&self) -> bool {
        self.running && self.session().can_run()
    }

    /// Simulated seconds per wall-clock second over the last few seconds, as the frames came:
    /// below the asked speed where frames are slow or the simulation cannot keep up. `None`
    /// until frames have come for a second since the run started, played, or changed system
    /// or speed.
    pub fn realtime_factor(&self) -> Option<f64> {
        (self.elapsed >= REALTIME_SETTLE).then(|| self.simulated / self.elapsed)
    }

    /// Simulated seconds per wall-clock second.
    pub fn speed(&self) -> f64 {
        self.speed
    }

    /// How many scenarios were loaded (a link at the start, the Scenario window, back and
    /// forward): each asks the UI for its view ([`Session::view_asked`]).
    pub fn loads(&self) -> u32 {
        self.loads
    }

    /// The setup as a scenario, with what the UI shows (`analysis`: the analysis panel is open)
    /// and the speed: what "Copy link" and the page's address hold.
    pub fn scenario_with(&self, analysis: bool) -> crate::scenario::Scenario {
        let mut scenario = self.session().scenario();
        scenario.view.analysis = analysis;
        scenario.view.speed = self.speed;
        scenario
    }

    /// Replaces the session of its system and switches to it.
    fn install(&mut self, session: Session) {
        let system = session.system();
        self.sessions[system.index()] = session;
        self.select(system);
    }

    fn select(&mut self, system: SystemKind) {
        self.current = system;
        self.accumulator = 0.0;
        self.simulated = 0.0;
        self.elapsed = 0.0;
    }

    /// Carries out one action. An edit the core rejects leaves everything as it was and says
    /// why in the session ([`Session::error`]); a scenario that does not load is returned.
    pub fn apply(&mut self, action: Action) -> Result<(), String> {
        match action {
            Action::Select(system) => self.select(system),
            Action::TogglePlay => {
                // Play on a halted run goes on from its last good state (which may stop again).
                let playing = self.running();
                self.running = !playing;
                if self.running {
                    self.session_mut().resume();
                }
                self.simulated = 0.0;
                self.elapsed = 0.0;
            }
            Action::Step => {
                self.running = false;
                self.session_mut().single_step();
            }
            Action::Reset => self.session_mut().reset(),
            Action::SetSpeed(speed) => {
                if !SPEED_RANGE.contains(&speed) {
                    return Err(format!(
                        "speed must be in [{}, {}], got {speed}",
                        SPEED_RANGE.start(),
                        SPEED_RANGE.end()
                    ));
                }
                if speed != self.speed {
                    // The factor measured so far is the old speed's.
                    self.simulated = 0.0;
                    self.elapsed = 0.0;
                }
                self.speed = speed;
            }
            Action::SetParams(params) => self.session_mut().set_params(params),
            Action::SetInit(init) => self.session_mut().set_init(init),
            Action::SetControl(control) => self.session_mut().set_control(*control),
            Action::SetIntegrator(integrator) => self.session_mut().set_integrator(integrator),
            Action::RunBeyondLimit => self.session_mut().run_beyond_limit(),
            Action::SetFollow(follow) => self.session_mut().set_follow(follow),
            Action::ResetCamera => self.session_mut().reset_camera(),
            Action::Orbit { yaw, pitch } => self.session_mut().orbit(yaw, pitch),
            Action::Zoom(factor) => self.session_mut().zoom(factor),
            Action::SetGhost(on) => self.session_mut().set_ghost(on),
            Action::Drag(drag) => self.session_mut().set_drag(drag),
            Action::Kick { coordinate, impulse } => return self.session_mut().kick(coordinate, impulse),
            Action::ClearKicks => return self.session_mut().set_kicks(Vec::new()),
            Action::SetLocus(weight) => self.session_mut().set_locus(weight),
            Action::SetMapSettings(settings) => self.session_mut().set_map_settings(settings),
            Action::SetMapOn(on) => self.session_mut().set_map_on(on),
            Action::LoadScenario(scenario) => {
                self.install(Session::from_scenario(&scenario)?);
                // (Checked when it was read: in SPEED_RANGE.)
                self.speed = scenario.view.speed;
                self.loads += 1;
            }
        }
        Ok(())
    }

    /// Steps the current simulation by the wall-clock time `frame_dt` [s] of one frame, at the
    /// lab's speed, within the frame's simulation budget.
    pub fn tick(&mut self, frame_dt: f64) {
        // The map computes paused too: a student edits a gain and looks.
        let map_deadline = web_time::Instant::now() + web_time::Duration::from_secs_f64(MAP_BUDGET);
        self.session_mut().work_on_map(&mut || web_time::Instant::now() < map_deadline);
        if !self.running() {
            return;
        }
        let wall = frame_dt.clamp(0.0, MAX_FRAME_TIME);
        let wanted = wall * self.speed;
        let integrator = self.session().sim().integrator();
        let span = match integrator.method {
            // Whole steps, so the trajectory is the same whatever the frame rate.
            Method::Rk4 => {
                self.accumulator += wanted;
                let steps = (self.accumulator / integrator.dt).floor();
                self.accumulator -= steps * integrator.dt;
                steps * integrator.dt
            }
            Method::Dopri5 => wanted,
        };
        // Pieces of a few milliseconds of simulated time, and of at most a thousand steps.
        let piece = match integrator.method {
            Method::Rk4 => (BUDGET_PIECE / integrator.dt).ceil().min(1000.0) * integrator.dt,
            Method::Dopri5 => BUDGET_PIECE,
        };
        let deadline = web_time::Instant::now() + web_time::Duration::from_secs_f64(SIMULATION_BUDGET);
        let advanced = self.session_mut().advance_within(span, piece, Some(deadline));
        if advanced < span * (1.0 - 1e-9) {
            // Over budget: what was not simulated is dropped, not owed.
            self.accumulator = 0.0;
        }
        let keep = libm::exp(-frame_dt.max(0.0) / REALTIME_MEMORY);
        self.simulated = self.simulated * keep + advanced;
        self.elapsed = self.elapsed * keep + frame_dt.max(0.0);
    }

    /// What the page's test hook reports of the lab (`window.lagrangeLab.state()`).
    pub fn state_json(&self) -> serde_json::Value {
        let s = self.session();
        let spec = s.setup().spec();
        let named = |names: &[crate::dynamics::Quantity], v: &[f64]| {
            serde_json::Value::Object(
                names.iter().zip(v).map(|(q, v)| (q.name.to_string(), serde_json::json!(v))).collect(),
            )
        };
        let events: Vec<serde_json::Value> = s
            .sim()
            .events()
            .iter()
            .map(|e| serde_json::json!({"t": e.t, "kind": e.kind.as_str(), "detail": e.detail}))
            .collect();
        serde_json::json!({
            "system": spec.name,
            "t": s.sim().t(),
            "x": named(spec.states, &s.sim().state()),
            "u": named(spec.inputs, &s.sim().input()),
            "control": s.setup().control.mode.as_str(),
            "params": named(spec.parameters, &s.setup().params),
            "running": self.running(),
            "halted": s.halted(),
            "error": s.error(),
            "events": events,
            "history": s.history().len(),
            "analysis": analysis_json(s),
            "camera": { "yaw": s.camera().yaw, "pitch": s.camera().pitch, "distance": s.camera().distance },
            "drag": s.drag().map(|d| serde_json::json!({
                "handle": d.handle,
                "force": s.drag_force().map(|f| f.length()),
            })),
            "disturbance": s.sim().disturbance_now(),
            "estimate": s.sim().estimate(),
        })
    }
}

/// What the analysis panel shows, for the page's test hook: the pole map's points, the
/// verdict, the root locus, the ghost's distance from the run and the step metrics.
fn analysis_json(s: &Session) -> serde_json::Value {
    use serde_json::json;
    let complex = |v: &[(f64, f64)]| v.iter().map(|(re, im)| json!({"re": re, "im": im})).collect::<Vec<_>>();
    let (open, closed) = s.poles();
    let metrics = |m: crate::dynamics::StepMetrics| {
        json!({
            "rise_time": m.rise_time,
            "overshoot": m.overshoot,
            "settling_time": m.settling_time,
            "peak_input": m.peak_input,
        })
    };
    let spec = s.setup().spec();
    let map = s.map();
    let job = map.job();
    json!({
        "map": {
            "on": s.map_on(),
            "x": spec.states[map.settings.x].name,
            "y": spec.states[map.settings.y].name,
            "x_span": map.settings.x_span,
            "y_span": map.settings.y_span,
            "cells": map.settings.cells,
            "horizon": map.settings.horizon,
            "x_tol": map.settings.x_tol,
            "y_tol": map.settings.y_tol,
            "generation": map.generation,
            "compute_ms": 1e3 * map.compute_s,
            "error": map.error,
            "remote_failed": map.remote_failed,
            "progress": job.map(|j| j.progress().0),
            "total": job.map(|j| j.progress().1),
            "coarse_done": job.map(|j| j.coarse_done()),
            "done": job.map(|j| j.done()),
            "recovered_fraction": job.and_then(|j| j.map()).map(|m| m.recovered_fraction()),
            "digest": job.and_then(|j| j.map()).map(|m| format!("{:016x}", m.digest)),
        },
        "open_loop_poles": complex(&open),
        "closed_loop_poles": complex(&closed),
        "stability": s.verdict().map(|(v, _)| v.describe()),
        "locus": {
            "weight": s.locus_weight().map(|w| w.name()),
            "points": s.locus().len(),
        },
        "ghost": s.ghost().map(|g| json!({
            "t": g.sim().t(),
            "x": g.sim().state(),
            "halted": g.halted,
            "gap": spec.states.iter().zip(&g.gap).map(|(q, (d, _))| (q.name.to_string(), json!(d))).collect::<serde_json::Map<_, _>>(),
        })),
        "step": s.step_watch().map(|w| json!({
            "output": spec.states[w.output].name,
            "t0": w.nonlinear.t0,
            "initial": w.nonlinear.initial,
            "target": w.nonlinear.target,
            "nonlinear": metrics(w.nonlinear.metrics()),
            "linear": w.linear.as_ref().map(|t| metrics(t.metrics())),
            "fell_at": w.fell_at,
            "caveats": s.step_caveats(),
        })),
    })
}
