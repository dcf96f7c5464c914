//! The browser entry: reads the query string, picks the graphics backend, starts eframe on the
//! page's canvas, and exposes the read-only test hook.

use std::cell::RefCell;
use std::collections::{HashMap, HashSet};
use std::rc::Rc;

use wasm_bindgen::JsCast as _;
use wasm_bindgen::prelude::*;

use crate::lab::Batch;

use crate::dynamics::{ControlMode, SystemKind};
use crate::lab::{Lab, StartOptions};
use crate::ui::{App, UiState};

/// The app in the page, with the test hook's state published after each frame and the
/// address bar following the setup.
struct Page {
    app: App,
    address: Address,
}

impl eframe::App for Page {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.app.show(ui);
        self.address.follow(&mut self.app, ui.ctx());
        crate::platform::publish_state(ui.ctx(), || self.app.state_json(ui.ctx()));
    }
}

/// How often the setup is compared with the address [ms].
const ADDRESS_CHECK_MS: f64 = 250.0;
/// How long a changed setup must stay unchanged before the address follows it [ms]: a drag
/// writes the address once, when it ends.
const ADDRESS_SETTLE_MS: f64 = 400.0;
/// Changes further apart than this [ms] make separate history entries (back and forward step
/// through them); closer ones replace the entry they follow.
const ADDRESS_ENTRY_MS: f64 = 2000.0;

/// The address bar as a record of the setup: a moment after each change the scenario (as
/// "Copy link" writes it) goes into the address, and back and forward load the setups of
/// earlier entries.
struct Address {
    /// The scenario file the current entry stands for.
    written: String,
    /// A setup that differs from `written`, and when it was first seen [ms].
    pending: Option<(String, f64)>,
    last_check: f64,
    last_write: f64,
    /// The query string of an entry that back or forward went to, until the next frame loads it.
    popped: std::rc::Rc<std::cell::RefCell<Option<String>>>,
}

/// The setup the address holds: a camera that follows the subject moves every frame, so it is
/// left out (a page opened from the address follows again); a camera the user placed is kept.
fn setup_text(app: &App) -> String {
    let session = app.lab.session();
    let mut scenario = app.ui.scenario(&app.lab);
    if session.follow() {
        scenario.camera = None;
    }
    scenario.to_toml()
}

fn now_ms() -> f64 {
    web_sys::window().and_then(|w| w.performance()).map_or(0.0, |p| p.now())
}

impl Address {
    fn new(app: &App, ctx: &egui::Context) -> Self {
        let popped = std::rc::Rc::new(std::cell::RefCell::new(None));
        if let Some(window) = web_sys::window() {
            let sink = popped.clone();
            let ctx = ctx.clone();
            let on_pop = Closure::<dyn FnMut()>::new(move || {
                let search = web_sys::window().and_then(|w| w.location().search().ok()).unwrap_or_default();
                *sink.borrow_mut() = Some(search);
                ctx.request_repaint();
            });
            let _ = window.add_event_listener_with_callback("popstate", on_pop.as_ref().unchecked_ref());
            // The listener lives as long as the page.
            on_pop.forget();
        }
        Self {
            written: setup_text(app),
            pending: None,
            last_check: 0.0,
            last_write: f64::NEG_INFINITY,
            popped,
        }
    }

    fn follow(&mut self, app: &mut App, ctx: &egui::Context) {
        let now = now_ms();
        let popped = self.popped.borrow_mut().take();
        if let Some(search) = popped {
            self.restore(app, &search);
            return;
        }
        if now - self.last_check >= ADDRESS_CHECK_MS {
            self.last_check = now;
            let toml = setup_text(app);
            if toml == self.written {
                self.pending = None;
            } else if self.pending.as_ref().is_none_or(|(p, _)| *p != toml) {
                self.pending = Some((toml, now));
            }
        } else if self.pending.is_none() {
            // A frame between two looks (an input's): look when the next is due, even if
            // nothing else draws then. A paused page draws only on input, and a switch of
            // system clicked just after a look never reached the address.
            let wait = ADDRESS_CHECK_MS - (now - self.last_check);
            ctx.request_repaint_after(std::time::Duration::from_millis(wait.max(1.0).ceil() as u64));
        }
        match &self.pending {
            Some((toml, since)) if now - since >= ADDRESS_SETTLE_MS => {
                let toml = toml.clone();
                self.write(&toml, now - self.last_write > ADDRESS_ENTRY_MS);
                self.written = toml;
                self.pending = None;
                self.last_write = now;
            }
            // Come back to look once the change has settled, even if nothing else draws.
            Some(_) => ctx.request_repaint_after(std::time::Duration::from_millis(ADDRESS_CHECK_MS as u64)),
            None => {}
        }
    }

    /// Writes the setup into the address: a new history entry or in place of the current one.
    fn write(&self, toml: &str, new_entry: bool) {
        let Some(window) = web_sys::window() else { return };
        let Some(base) = crate::platform::page_address() else { return };
        // What the address says besides the setup (the renderer) stays.
        let search = window.location().search().unwrap_or_default();
        let mut query: Vec<String> = search
            .trim_start_matches('?')
            .split('&')
            .filter(|p| p.starts_with("renderer="))
            .map(str::to_string)
            .collect();
        query.push(format!("scenario={}", crate::platform::percent_encode(toml)));
        let url = format!("{base}?{}", query.join("&"));
        let Ok(history) = window.history() else { return };
        let _ = if new_entry {
            history.push_state_with_url(&JsValue::NULL, "", Some(&url))
        } else {
            history.replace_state_with_url(&JsValue::NULL, "", Some(&url))
        };
    }

    /// Back or forward: loads the setup of the entry (its scenario, or the system and control
    /// it names), leaving the other systems as they are.
    fn restore(&mut self, app: &mut App, search: &str) {
        let (options, _, problems) = start_options(search);
        let scenario = match options.scenario {
            Some(scenario) => scenario,
            None => {
                let (fresh, _) = Lab::new(StartOptions { paused: true, ..options });
                // The entry named no camera: the restored one follows the subject, as at the start.
                let mut scenario = fresh.session().scenario();
                scenario.camera = None;
                scenario
            }
        };
        let mut notices = problems;
        if let Err(e) = app.lab.apply(crate::lab::Action::LoadScenario(Box::new(scenario))) {
            notices.push(format!("this entry's setup was not loaded: {e}"));
        }
        if !notices.is_empty() {
            app.ui.set_notice(Some(notices.join("\n")));
        }
        self.written = setup_text(app);
        self.pending = None;
    }
}

/// Tells the UI, at each press, whether it is a finger's (`pointerType` "touch"): the window
/// hears a `pointerdown` (capture phase) before eframe's listener on the canvas, which runs a
/// frame at once, with the press but before the touch that follows it.
fn listen_for_fingers(ctx: &egui::Context) {
    let ctx = ctx.clone();
    let on_press = Closure::<dyn FnMut(web_sys::PointerEvent)>::new(move |event: web_sys::PointerEvent| {
        crate::ui::widgets::set_press_by_finger(&ctx, event.pointer_type() == "touch");
    });
    let listening = web_sys::window().is_some_and(|w| {
        w.add_event_listener_with_callback_and_bool("pointerdown", on_press.as_ref().unchecked_ref(), true)
            .is_ok()
    });
    if listening {
        // The page's whole life.
        on_press.forget();
    }
}

/// The page's web workers for the region-of-attraction map (`web/map-worker.js`): each loads
/// the dynamics core's module (`lagrange_lab_core`, this library without its app, built for
/// speed; this page's own module where that one does not load) and runs batches of cells with
/// [`crate::lab::run_job`], so a map computes beside the frames, on more cores, to the
/// same bits.
struct Workers {
    workers: Vec<web_sys::Worker>,
    /// Batches back, by ticket.
    inbox: Rc<RefCell<HashMap<u64, Batch>>>,
    /// Tickets whose batches are no longer wanted.
    forgotten: Rc<RefCell<HashSet<u64>>>,
    /// Why a worker failed, once one has.
    failed: Rc<RefCell<Option<String>>>,
}

/// Most map workers (one per core but the page's, up to this).
const MAX_WORKERS: usize = 4;

impl Workers {
    /// Starts the workers on this module (`name`: the glue the page loaded), or says why not.
    fn start(ctx: &egui::Context) -> Result<Self, String> {
        let window = web_sys::window().ok_or("no window")?;
        let cores = window.navigator().hardware_concurrency() as usize;
        let count = cores.saturating_sub(1).clamp(1, MAX_WORKERS);
        let hook =
            js_sys::Reflect::get(&window, &JsValue::from_str("lagrangeLab")).map_err(|_| "no page hook")?;
        let name = js_sys::Reflect::get(&hook, &JsValue::from_str("module"))
            .ok()
            .and_then(|n| n.as_string())
            .ok_or("the page did not say which module it loaded")?;
        let inbox: Rc<RefCell<HashMap<u64, Batch>>> = Rc::default();
        let forgotten: Rc<RefCell<HashSet<u64>>> = Rc::default();
        let failed: Rc<RefCell<Option<String>>> = Rc::default();
        let mut workers = Vec::new();
        for _ in 0..count {
            let options = web_sys::WorkerOptions::new();
            options.set_type(web_sys::WorkerType::Module);
            let worker = web_sys::Worker::new_with_options("./map-worker.js", &options)
                .map_err(|e| format!("no web worker: {e:?}"))?;
            let (sink, dropped, ctx_in) = (inbox.clone(), forgotten.clone(), ctx.clone());
            let on_message =
                Closure::<dyn FnMut(web_sys::MessageEvent)>::new(move |event: web_sys::MessageEvent| {
                    let data = event.data();
                    let get = |key: &str| js_sys::Reflect::get(&data, &JsValue::from_str(key)).ok();
                    let Some(ticket) = get("ticket").and_then(|t| t.as_f64()) else { return };
                    let ticket = ticket as u64;
                    if dropped.borrow_mut().remove(&ticket) || get("dropped").is_some_and(|d| d.is_truthy()) {
                        return;
                    }
                    let batch = match get("error").and_then(|e| e.as_string()) {
                        Some(e) => Err(e),
                        None => get("result")
                            .ok_or_else(|| "a batch came back without its result".to_string())
                            .and_then(|r| {
                                crate::lab::cells_from_words(&js_sys::Uint32Array::new(&r).to_vec())
                                    .ok_or_else(|| "a batch came back malformed".to_string())
                            }),
                    };
                    sink.borrow_mut().insert(ticket, batch);
                    ctx_in.request_repaint();
                });
            worker.set_onmessage(Some(on_message.as_ref().unchecked_ref()));
            // The handlers live as long as the page.
            on_message.forget();
            let (broken, ctx_err) = (failed.clone(), ctx.clone());
            let on_error =
                Closure::<dyn FnMut(web_sys::ErrorEvent)>::new(move |event: web_sys::ErrorEvent| {
                    let message = event.message();
                    *broken.borrow_mut() =
                        Some(if message.is_empty() { "it did not start".into() } else { message });
                    ctx_err.request_repaint();
                });
            worker.set_onerror(Some(on_error.as_ref().unchecked_ref()));
            on_error.forget();
            let init = js_sys::Object::new();
            let set =
                |key: &str, value: &JsValue| js_sys::Reflect::set(&init, &JsValue::from_str(key), value);
            set("init", &JsValue::TRUE).map_err(|_| "cannot post to a worker")?;
            set("name", &JsValue::from_str(&name)).map_err(|_| "cannot post to a worker")?;
            set("module", &wasm_bindgen::module()).map_err(|_| "cannot post to a worker")?;
            worker.post_message(&init).map_err(|e| format!("cannot post to a worker: {e:?}"))?;
            workers.push(worker);
        }
        Ok(Self { workers, inbox, forgotten, failed })
    }
}

impl crate::lab::Remote for Workers {
    fn send(&self, ticket: u64, job: &str, cells: &[usize]) -> bool {
        let Some(worker) = self.workers.get(ticket as usize % self.workers.len().max(1)) else {
            return false;
        };
        let message = js_sys::Object::new();
        let cells: Vec<u32> = cells.iter().map(|&c| c as u32).collect();
        let parts = [
            ("ticket", JsValue::from_f64(ticket as f64)),
            ("job", JsValue::from_str(job)),
            ("cells", js_sys::Uint32Array::from(&cells[..]).into()),
        ];
        parts
            .iter()
            .all(|(key, value)| js_sys::Reflect::set(&message, &JsValue::from_str(key), value).is_ok())
            && worker.post_message(&message).is_ok()
    }

    fn take(&self, ticket: u64) -> Option<Batch> {
        if let Some(e) = self.failed.borrow().as_ref() {
            return Some(Err(e.clone()));
        }
        self.inbox.borrow_mut().remove(&ticket)
    }

    fn forget(&self, ticket: u64) {
        if self.inbox.borrow_mut().remove(&ticket).is_some() {
            return;
        }
        // Not back yet: the worker drops it if it has not run it, and its answer is dropped here.
        self.forgotten.borrow_mut().insert(ticket);
        if let Some(worker) = self.workers.get(ticket as usize % self.workers.len().max(1)) {
            let message = js_sys::Object::new();
            if js_sys::Reflect::set(&message, &JsValue::from_str("forget"), &JsValue::from_f64(ticket as f64))
                .is_ok()
            {
                let _ = worker.post_message(&message);
            }
        }
    }

    /// The whole map at once (a 64 x 64 map is 35 batches): the workers queue them and drop the
    /// ones forgotten before they run, so the frames' pace does not hold the map back.
    fn capacity(&self) -> usize {
        256
    }
}

/// Fills the page's error box (see `web/index.html`) and shows it over the canvas, which may be
/// unusable.
fn show_error(title: &str, text: &str, detail: &str) {
    let Some(document) = web_sys::window().and_then(|w| w.document()) else { return };
    for (id, content) in [("error-title", title), ("error-text", text), ("error-detail", detail)] {
        if let Some(el) = document.get_element_by_id(id) {
            el.set_text_content(Some(content));
        }
    }
    if let Some(el) = document.get_element_by_id("error") {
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
            "scenario" => {
                // A wrong key leaves that key out, not the whole setup (the notice names it).
                let (scenario, errors) = crate::scenario::Scenario::from_toml_lenient(&value);
                let rest = if scenario.is_some() { " (the rest of the scenario applies)" } else { "" };
                problems.extend(errors.iter().map(|e| format!("{e}{rest}")));
                if scenario.is_some() {
                    options.scenario = scenario;
                }
            }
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
        show_error(
            "lagrange-lab stopped",
            "An internal error stopped the app. Reload the page to start again: the address keeps \
             the setup. If it happens again, the details below say where.",
            &info.to_string(),
        );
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

    // eframe listens to touchmove on the document, where browsers make listeners passive: a
    // preventDefault there only logs a warning on every move. The canvas's `touch-action: none`
    // (web/index.html) already keeps the browser from scrolling or zooming the page.
    let mut web_options = eframe::WebOptions {
        should_prevent_default: Box::new(|event| !matches!(event, egui::Event::PointerMoved(_))),
        ..Default::default()
    };
    if force_webgl && let egui_wgpu::WgpuSetup::CreateNew(create) = &mut web_options.wgpu_options.wgpu_setup {
        create.instance_descriptor.backends = wgpu::Backends::GL;
    }
    let result = runner
        .start(
            canvas,
            web_options,
            Box::new(move |cc| {
                crate::ui::install_fonts(&cc.egui_ctx);
                listen_for_fingers(&cc.egui_ctx);
                let backend = crate::ui::register_renderer(cc.wgpu_render_state.as_ref());
                let (lab, problem) = Lab::new(options);
                let mut ui = UiState::new(backend, cc.wgpu_render_state.is_some());
                let mut notices = Vec::new();
                if !problems.is_empty() {
                    // One line a key: each names the key and why.
                    notices.push(format!("ignored in the link:\n{}", problems.join("\n")));
                }
                notices.extend(problem);
                if !notices.is_empty() {
                    ui.set_notice(Some(notices.join("\n")));
                }
                // The map's cells in web workers where the page can start them; else in the
                // frames' time slices.
                match Workers::start(&cc.egui_ctx) {
                    Ok(workers) => crate::lab::set_remote(Some(Box::new(workers))),
                    Err(e) => web_sys::console::warn_1(&format!("maps compute in the page: {e}").into()),
                }
                let app = App::new(lab, ui);
                let address = Address::new(&app, &cc.egui_ctx);
                Ok(Box::new(Page { app, address }))
            }),
        )
        .await;
    // A failure goes back to the page, which explains it (and may load the WebGL2 build).
    if result.is_ok()
        && let Some(loading) = document.get_element_by_id("loading")
    {
        loading.remove();
    }
    result
}

/// Runs a scenario headless in the page to `t_end` and returns `{"t", "x": [...], "u",
/// "estimate"}` (or
/// `{"error"}`): the same computation as `lagrange-lab simulate --every T --t-end T`, so tests
/// can check that wasm and native give bit-identical trajectories.
#[wasm_bindgen]
pub fn lagrange_lab_simulate(scenario: &str, t_end: f64) -> String {
    let run = || -> Result<serde_json::Value, String> {
        let scenario = crate::scenario::Scenario::from_toml(scenario).map_err(|e| e.to_string())?;
        let mut sim = scenario.setup.build().map_err(|e| e.to_string())?;
        sim.advance_to(t_end).map_err(|e| e.to_string())?;
        Ok(
            serde_json::json!({ "t": sim.t(), "x": sim.state(), "u": sim.input(), "estimate": sim.estimate() }),
        )
    };
    match run() {
        Ok(v) => v.to_string(),
        Err(e) => serde_json::json!({ "error": e }).to_string(),
    }
}
