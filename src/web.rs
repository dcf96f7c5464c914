//! The browser entry: reads the query string, picks the graphics backend, starts eframe on the
//! page's canvas, and exposes the read-only test hook.

use wasm_bindgen::JsCast as _;
use wasm_bindgen::prelude::*;

use crate::dynamics::{ControlMode, SystemKind};
use crate::lab::{Lab, StartOptions};
use crate::ui::{App, UiState};

/// The app in the page, with the test hook's state published after each frame.
struct Page(App);

impl eframe::App for Page {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.0.show(ui);
        crate::platform::publish_state(ui.ctx(), || self.0.state_json(ui.ctx()));
    }
}

/// Shows a message in the page's error box (the canvas may be unusable).
fn show_error(message: &str) {
    if let Some(el) = web_sys::window().and_then(|w| w.document()).and_then(|d| d.get_element_by_id("error"))
    {
        el.set_text_content(Some(message));
        let _ = el.set_attribute("style", "display:block");
    }
}

/// `?system=robot&control=lqr&renderer=webgl&scenario=...&paused=1`
fn start_options(search: &str) -> (StartOptions, bool, Vec<String>) {
    let mut options = StartOptions::default();
    let mut force_webgl = false;
    let mut problems = Vec::new();
    for pair in search.trim_start_matches('?').split('&').filter(|p| !p.is_empty()) {
        let (key, value) = pair.split_once('=').unwrap_or((pair, ""));
        let Some(value) = crate::platform::percent_decode(value) else {
            problems.push(format!(
                "address parameter '{key}': not valid percent-encoding (%XX with two hex digits, UTF-8 text)"
            ));
            continue;
        };
        match key {
            "system" => match SystemKind::from_name(&value) {
                Ok(k) => options.system = k,
                Err(e) => problems.push(e.to_string()),
            },
            "control" => match value.parse::<ControlMode>() {
                Ok(c) => options.control = c,
                Err(e) => problems.push(e.to_string()),
            },
            "renderer" => force_webgl = value == "webgl",
            "paused" => options.paused = value != "0",
            "scenario" => match crate::scenario::Scenario::from_toml(&value) {
                Ok(s) => options.scenario = Some(s),
                Err(e) => problems.push(e.to_string()),
            },
            _ => {}
        }
    }
    (options, force_webgl, problems)
}

/// The latest app state as JSON (`window.lagrangeLab.state()` parses it).
#[wasm_bindgen]
pub fn lagrange_lab_state() -> String {
    crate::platform::state_json()
}

/// Starts the app on the canvas with id `canvas_id`.
#[wasm_bindgen]
pub async fn start(canvas_id: String) -> Result<(), JsValue> {
    let runner = eframe::WebRunner::new();
    // eframe's panic handler is installed by `WebRunner::new`; chain one that tells the user.
    let previous = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        previous(info);
        show_error(&format!("lagrange-lab stopped: {info}. Reload the page to start again."));
    }));
    let window = web_sys::window().ok_or("no window")?;
    let document = window.document().ok_or("no document")?;
    let canvas = document
        .get_element_by_id(&canvas_id)
        .ok_or_else(|| format!("no element with id '{canvas_id}'"))?
        .dyn_into::<web_sys::HtmlCanvasElement>()
        .map_err(|_| format!("'{canvas_id}' is not a canvas"))?;
    let search = window.location().search().unwrap_or_default();
    let (options, force_webgl, problems) = start_options(&search);

    let mut web_options = eframe::WebOptions::default();
    if force_webgl && let egui_wgpu::WgpuSetup::CreateNew(create) = &mut web_options.wgpu_options.wgpu_setup {
        create.instance_descriptor.backends = wgpu::Backends::GL;
    }
    let result = runner
        .start(
            canvas,
            web_options,
            Box::new(move |cc| {
                crate::ui::install_fonts(&cc.egui_ctx);
                let backend = crate::ui::register_renderer(cc.wgpu_render_state.as_ref());
                let (lab, problem) = Lab::new(options);
                let mut ui = UiState::new(backend, cc.wgpu_render_state.is_some());
                let mut notices = Vec::new();
                if !problems.is_empty() {
                    notices.push(format!("ignored in the link: {}", problems.join("; ")));
                }
                notices.extend(problem);
                if !notices.is_empty() {
                    ui.set_notice(Some(notices.join("; ")));
                }
                Ok(Box::new(Page(App::new(lab, ui))))
            }),
        )
        .await;
    if let Err(e) = &result {
        show_error(&format!("lagrange-lab could not start: {e:?}"));
    }
    if let Some(loading) = document.get_element_by_id("loading") {
        loading.remove();
    }
    result
}

/// Runs a scenario headless in the page to `t_end` and returns `{"t", "x": [...]}` (or
/// `{"error"}`): the same computation as `lagrange-lab simulate --every T --t-end T`, so tests
/// can check that wasm and native give bit-identical trajectories.
#[wasm_bindgen]
pub fn lagrange_lab_simulate(scenario: &str, t_end: f64) -> String {
    let run = || -> Result<serde_json::Value, String> {
        let scenario = crate::scenario::Scenario::from_toml(scenario).map_err(|e| e.to_string())?;
        let mut sim = scenario.setup.build().map_err(|e| e.to_string())?;
        sim.advance_to(t_end).map_err(|e| e.to_string())?;
        Ok(serde_json::json!({ "t": sim.t(), "x": sim.state(), "u": sim.input() }))
    };
    match run() {
        Ok(v) => v.to_string(),
        Err(e) => serde_json::json!({ "error": e }).to_string(),
    }
}
