//! The interactive app: owns one simulation session per system, steps the current one from
//! wall-clock time, and hands a scene to the renderer through a paint callback. The same code
//! runs in a native window and in the browser.

use std::sync::{Arc, Mutex};

use crate::dynamics::{ControlConfig, ControlMode, Integrator, Method, Setup, Simulation, SystemKind};
use crate::render::OrbitCamera;
use crate::scenario::Scenario;
use crate::scene::Visuals;
use crate::ui;

/// How many seconds of simulated time the plots keep.
pub const HISTORY_SECONDS: f64 = 10.0;
/// Plot samples are at least this far apart in simulated time [s]: 500 points per line over the
/// window, whatever the frame rate or speed (plot cost grows with points).
const HISTORY_SPACING: f64 = HISTORY_SECONDS / 500.0;
/// Most simulated time one frame may advance at 1x [s]: a slow frame drops time rather than
/// trying to catch up (no spiral of death).
const MAX_SIM_TIME_PER_FRAME: f64 = 0.1;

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

/// One sample of the plotted history.
#[derive(Clone, Debug)]
pub struct Sample {
    pub t: f64,
    pub x: Vec<f64>,
    pub u: Vec<f64>,
    pub energy: f64,
    /// The second conserved quantity, where there is one (`p_phi`).
    pub momentum: Option<f64>,
}

/// The LQR gain and poles shown in the UI.
#[derive(Clone, Debug)]
pub struct LqrSummary {
    pub k: Vec<Vec<f64>>,
    pub poles: Vec<(f64, f64)>,
    pub open_loop: Vec<(f64, f64)>,
}

/// Everything about one system's simulation in the app.
#[derive(Clone)]
pub struct Session {
    /// The configuration the running simulation was built from (always valid).
    pub setup: Setup,
    pub sim: Box<dyn Simulation>,
    pub camera: OrbitCamera,
    /// Keep the moving subject in view.
    pub follow: bool,
    pub history: std::collections::VecDeque<Sample>,
    pub visuals: Visuals,
    /// Energy at the last reset or change (for drift).
    pub energy_reference: f64,
    /// `p_phi` at the last reset or change.
    pub momentum_reference: Option<f64>,
    /// Why the last edit was rejected (shown inline; the previous value stays).
    pub error: Option<String>,
    /// Why the simulation stopped by itself (divergence).
    pub halted: Option<String>,
    pub lqr: Option<LqrSummary>,
    /// Events already written to the log.
    pub events_seen: usize,
    pub log: Vec<String>,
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
            history: Default::default(),
            visuals: Visuals::default(),
            energy_reference: 0.0,
            momentum_reference: None,
            error: None,
            halted: None,
            lqr: None,
            events_seen: 0,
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

    /// Advances to simulated time `t` in frames of at most `1 / fps` seconds, as the app would
    /// show it (the trail and the propeller are updated every frame).
    pub fn run_to(&mut self, t: f64, fps: f64) {
        while self.halted.is_none() && t - self.sim.t() > 1e-12 {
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
                self.log.clear();
                self.history.clear();
                self.visuals.clear();
                self.after_change(true);
            }
            Err(e) => self.error = Some(e.to_string()),
        }
    }

    fn after_change(&mut self, record: bool) {
        self.energy_reference = self.sim.energy();
        self.momentum_reference = self.sim.momentum().map(|(_, _, v)| v);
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
            }
            Err(e) => self.error = Some(e.to_string()),
        }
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
            }
            Err(e) => self.error = Some(e.to_string()),
        }
    }

    /// Advances by `span` seconds of simulated time; on divergence halts with the last good
    /// state.
    pub fn advance(&mut self, span: f64) {
        if self.halted.is_some() || span <= 0.0 {
            return;
        }
        let t_end = self.sim.t() + span;
        if let Err(e) = self.sim.advance_to(t_end) {
            self.halted = Some(e.to_string());
        }
        self.record(false);
    }

    /// One integrator step.
    pub fn single_step(&mut self) {
        if self.halted.is_none() {
            if let Err(e) = self.sim.step() {
                self.halted = Some(e.to_string());
            }
            self.record(true);
        }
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
        let due = self.history.back().is_none_or(|last| t - last.t >= HISTORY_SPACING || t < last.t);
        if always || due {
            let momentum = self.sim.momentum().map(|(_, _, v)| v);
            self.history.push_back(Sample { t, x, u, energy: self.sim.energy(), momentum });
        }
        while self.history.front().is_some_and(|s| t - s.t > HISTORY_SECONDS) {
            self.history.pop_front();
        }
        let events = self.sim.events();
        for e in &events[self.events_seen.min(events.len())..] {
            self.log.push(format!("t = {:.4} s  {} ({})", e.t, event_text(e.kind), e.detail));
        }
        self.events_seen = events.len();
    }

    /// The current setup as a scenario (with this camera).
    pub fn scenario(&self) -> Scenario {
        Scenario { setup: self.setup.clone(), camera: Some(self.camera), time: Default::default() }
    }
}

fn event_text(kind: crate::dynamics::EventKind) -> &'static str {
    use crate::dynamics::EventKind as K;
    match kind {
        K::Stick => "rotor stuck",
        K::Breakaway => "rotor broke free",
        K::Liftoff => "lift-off",
        K::Touchdown => "touch-down",
        K::Fell => "fell",
    }
}

/// Which graphics backend draws the page.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Backend {
    #[default]
    None,
    WebGpu,
    WebGl2,
    Vulkan,
    Gl,
    Metal,
    Dx12,
}

impl Backend {
    pub fn from_wgpu(b: wgpu::Backend) -> Self {
        match b {
            wgpu::Backend::BrowserWebGpu => Self::WebGpu,
            wgpu::Backend::Gl if cfg!(target_arch = "wasm32") => Self::WebGl2,
            wgpu::Backend::Gl => Self::Gl,
            wgpu::Backend::Vulkan => Self::Vulkan,
            wgpu::Backend::Metal => Self::Metal,
            wgpu::Backend::Dx12 => Self::Dx12,
            _ => Self::None,
        }
    }

    pub fn as_str(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::WebGpu => "webgpu",
            Self::WebGl2 => "webgl2",
            Self::Vulkan => "vulkan",
            Self::Gl => "gl",
            Self::Metal => "metal",
            Self::Dx12 => "dx12",
        }
    }
}

/// A screenshot requested by "Save PNG", delivered by egui a frame later.
pub type PendingShot = Arc<Mutex<Option<Arc<egui::ColorImage>>>>;

pub struct LagrangeApp {
    pub sessions: Vec<Session>,
    pub current: usize,
    pub running: bool,
    /// Simulated seconds per wall-clock second (0.1 to 4).
    pub speed: f64,
    accumulator: f64,
    pub backend: Backend,
    /// CPU time of the last frame's simulation and UI [ms].
    pub frame_ms: f64,
    pub show_frame_time: bool,
    /// Text of the scenario window (load / copy).
    pub scenario_text: Option<String>,
    pub scenario_error: Option<String>,
    /// Where the 3D view was last drawn (points).
    pub view_rect: Option<egui::Rect>,
    /// "Save PNG" was pressed this frame: the view records its rect for the crop.
    pub shot_wanted: bool,
    /// The view's rect in the frame the screenshot shows (the layout may move a frame later).
    pub shot_rect: Option<egui::Rect>,
    pub pending_shot: PendingShot,
    /// A message over the 3D view (saves, links that could not be read), until dismissed.
    pub notice: Option<String>,
    /// Whether a renderer is registered (false in UI tests without a GPU).
    pub has_renderer: bool,
}

impl LagrangeApp {
    /// Builds the app for eframe: registers the renderer with egui-wgpu when there is one.
    pub fn new(options: StartOptions, render_state: Option<&egui_wgpu::RenderState>) -> Self {
        let mut backend = Backend::None;
        if let Some(rs) = render_state {
            backend = Backend::from_wgpu(rs.adapter.get_info().backend);
            let renderer = crate::render::Renderer::new(&rs.device, Some(rs.target_format));
            rs.renderer.write().callback_resources.insert(renderer);
        }
        Self::headless(options, backend, render_state.is_some())
    }

    /// Builds the app without touching a GPU. `has_renderer`: whether the caller registered a
    /// [`crate::render::Renderer`] in the egui-wgpu callback resources (UI tests do not).
    pub fn headless(options: StartOptions, backend: Backend, has_renderer: bool) -> Self {
        let mut sessions: Vec<Session> = SystemKind::ALL
            .iter()
            .map(|&kind| {
                // The declared defaults are valid by construction (tests check it).
                Session::new(Setup::new(kind))
                    .unwrap_or_else(|e| panic!("default setup of {} failed: {e}", kind.name()))
            })
            .collect();
        let mut current = SystemKind::ALL.iter().position(|k| *k == options.system).unwrap_or(0);
        let mut notice = None;
        if let Some(scenario) = options.scenario {
            current = SystemKind::ALL.iter().position(|k| *k == scenario.setup.system).unwrap_or(0);
            match Session::from_scenario(&scenario) {
                Ok(s) => sessions[current] = s,
                Err(e) => notice = Some(format!("scenario not loaded: {e}")),
            }
        } else if options.control == ControlMode::Lqr {
            let session = &mut sessions[current];
            let mut control = session.setup.control.clone();
            control.mode = ControlMode::Lqr;
            session.set_control(control);
            session.reset();
        }
        Self {
            sessions,
            current,
            running: !options.paused,
            speed: 1.0,
            accumulator: 0.0,
            backend,
            frame_ms: 0.0,
            show_frame_time: false,
            scenario_text: None,
            scenario_error: None,
            view_rect: None,
            shot_wanted: false,
            shot_rect: None,
            pending_shot: Arc::default(),
            notice,
            has_renderer,
        }
    }

    pub fn session(&self) -> &Session {
        &self.sessions[self.current]
    }

    pub fn session_mut(&mut self) -> &mut Session {
        &mut self.sessions[self.current]
    }

    /// Switches to another system (its session keeps its state).
    pub fn select(&mut self, system: SystemKind) {
        if let Some(i) = SystemKind::ALL.iter().position(|k| *k == system) {
            self.current = i;
            self.accumulator = 0.0;
        }
    }

    /// Loads a scenario into its system's session and switches to it.
    pub fn load_scenario(&mut self, scenario: Scenario) -> Result<(), String> {
        self.install(Session::from_scenario(&scenario)?);
        Ok(())
    }

    /// Replaces the session of its system and switches to it.
    pub fn install(&mut self, session: Session) {
        let system = session.system();
        let index = SystemKind::ALL.iter().position(|k| *k == system).unwrap_or(0);
        self.sessions[index] = session;
        self.select(system);
    }

    /// Steps the current simulation by the wall-clock time `frame_dt` [s] of this frame.
    pub fn step_frame(&mut self, frame_dt: f64) {
        if !self.running {
            return;
        }
        // A long gap (hidden tab, debugger) is not simulated: the clamp drops it.
        let wanted = frame_dt.clamp(0.0, MAX_SIM_TIME_PER_FRAME) * self.speed;
        let session = &mut self.sessions[self.current];
        let integrator = session.sim.integrator();
        match integrator.method {
            Method::Rk4 => {
                self.accumulator += wanted;
                let steps = (self.accumulator / integrator.dt).floor();
                if steps >= 1.0 {
                    let span = steps * integrator.dt;
                    self.accumulator -= span;
                    session.advance(span);
                }
            }
            Method::Dopri5 => session.advance(wanted),
        }
        if session.halted.is_some() {
            self.running = false;
        }
    }

    /// The page's test hook: `window.lagrangeLab.state()`. `widgets` maps labels of sliders and
    /// buttons to their `[x, y, width, height]` in CSS pixels (points).
    pub fn state_json_with(&self, ctx: &egui::Context) -> String {
        let mut value: serde_json::Value = serde_json::from_str(&self.state_json()).unwrap_or_default();
        let rects = crate::ui::widgets::rects(ctx);
        let widgets: serde_json::Map<String, serde_json::Value> = rects
            .0
            .iter()
            .map(|(label, r)| (label.clone(), serde_json::json!([r.min.x, r.min.y, r.width(), r.height()])))
            .collect();
        value["widgets"] = serde_json::Value::Object(widgets);
        value.to_string()
    }

    /// The state part of the test hook (without widget positions).
    pub fn state_json(&self) -> String {
        let s = self.session();
        let spec = s.setup.spec();
        let named = |names: &[crate::dynamics::Quantity], v: &[f64]| {
            serde_json::Value::Object(
                names.iter().zip(v).map(|(q, v)| (q.name.to_string(), serde_json::json!(v))).collect(),
            )
        };
        serde_json::json!({
            "system": spec.name,
            "t": s.sim.t(),
            "x": named(spec.states, &s.sim.state()),
            "u": named(spec.inputs, &s.sim.input()),
            "control": s.setup.control.mode.as_str(),
            "params": named(spec.parameters, &s.setup.params),
            "backend": self.backend.as_str(),
            "frame_ms": self.frame_ms,
            "running": self.running,
            "halted": s.halted,
            "error": s.error,
            "notice": self.notice,
            "events": s.sim.events().iter().map(|e| serde_json::json!({"t": e.t, "kind": e.kind.as_str(), "detail": e.detail})).collect::<Vec<_>>(),
        })
        .to_string()
    }

    /// Draws the whole UI (and steps the simulation). Separate from `eframe::App` so UI tests
    /// can drive it without a window.
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        let started = web_time::Instant::now();
        let frame_dt = ui.input(|i| f64::from(i.unstable_dt));
        self.step_frame(frame_dt);
        ui::app_ui(self, ui);
        self.frame_ms = started.elapsed().as_secs_f64() * 1e3;
        if self.running {
            ui.ctx().request_repaint();
        }
    }
}

impl eframe::App for LagrangeApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        LagrangeApp::ui(self, ui);
        crate::platform::publish_state(self, ui.ctx());
    }
}

/// Opens the native window.
#[cfg(not(target_arch = "wasm32"))]
pub fn run_native() -> std::process::ExitCode {
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_inner_size([1280.0, 800.0])
            .with_title("lagrange-lab"),
        renderer: eframe::Renderer::Wgpu,
        ..Default::default()
    };
    let result = eframe::run_native(
        "lagrange-lab",
        options,
        Box::new(|cc| {
            crate::ui::install_fonts(&cc.egui_ctx);
            Ok(Box::new(LagrangeApp::new(StartOptions::default(), cc.wgpu_render_state.as_ref())))
        }),
    );
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: cannot open the window: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}
