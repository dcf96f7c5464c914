//! One frame of the UI: steps the lab by the frame's time, lays out the panels, collects the
//! actions they return (and the keyboard's, which are the same actions) and applies them.

use egui::Ui;

use super::style::ERROR_COLOR;
use super::view::ViewState;
use super::{analysis, controls, plots, widgets};
use crate::dynamics::SystemKind;
use crate::lab::{Action, Lab, SPEED_RANGE};
use crate::render::Backend;

/// The scenario window's text and why the last load failed.
#[derive(Clone, Debug, Default)]
struct ScenarioEditor {
    text: String,
    error: Option<String>,
}

/// How long a notice stays over the view [s] (unless dismissed earlier).
const NOTICE_SECONDS: f64 = 8.0;

/// Frames slower than this [s] (15 a second) render the 3D view at half resolution...
const SLOW_FRAME: f64 = 1.0 / 15.0;
/// ...until they are faster than this again (30 a second).
const FAST_FRAME: f64 = 1.0 / 30.0;

/// Below this width [points] the layout is the phone's: the view across the width, the panels
/// in tabs under it.
const COMPACT_WIDTH: f32 = 700.0;
/// The share of the height the tabbed sheet takes in the narrow layout (the view keeps over 60 %).
const COMPACT_SHEET: f32 = 0.3;
/// ...and enlarged (its "larger sheet" button), for the maps and plots: the view keeps a third.
const COMPACT_SHEET_LARGE: f32 = 0.6;

/// Size of small text (legends, captions, hints) in the narrow layout [points]; egui's is 9.
const PHONE_SMALL_TEXT: f32 = 11.0;

/// The tab shown under the view in the narrow layout.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Sheet {
    Controls,
    Analysis,
    Plots,
    Run,
}

/// What only the UI keeps between frames.
pub struct UiState {
    backend: Backend,
    /// Whether a renderer is registered (false in UI tests without a GPU).
    has_renderer: bool,
    /// CPU time of the last frame's simulation and UI [ms].
    frame_ms: f64,
    /// Time between frames as they come, averaged over a few frames [s]: what the browser
    /// delivers, drawing included.
    frame_interval: f64,
    /// Fraction of the view's pixels the 3D scene is rendered at (below 1 while frames are
    /// slow: software rendering is bound by the pixels it fills).
    render_scale: f32,
    show_frame_time: bool,
    editor: Option<ScenarioEditor>,
    view: ViewState,
    /// A message over the 3D view (saves, links that could not be read), until dismissed or
    /// [`NOTICE_SECONDS`] after it was first shown (egui's time then).
    notice: Option<String>,
    notice_since: Option<f64>,
    /// The page links point to natively (in the page: the page itself).
    link_base: String,
    /// The narrow layout's tab.
    sheet: Sheet,
    /// Whether the narrow layout's sheet is enlarged.
    sheet_large: bool,
    /// Whether the wide layout shows the analysis panel (pole map, ghost, step metrics).
    analysis: bool,
    /// Whether the session's map was drawn last frame: a map switched on from outside the
    /// panel (a link, a loaded scenario) opens the panel on it.
    map_seen: bool,
    /// Frames left in which the analysis panel scrolls to the phase portrait (its layout
    /// settles over the first few).
    reveal_map: u8,
    /// The lab's scenario loads already applied ([`Lab::loads`]).
    loads_seen: u32,
    /// Whether the last frame had the narrow layout.
    compact: bool,
}

/// Width of the analysis panel in the wide layout [points].
const ANALYSIS_WIDTH: f32 = 330.0;

/// Registers the 3D renderer with egui-wgpu (when there is a GPU) and says which backend draws.
pub fn register_renderer(render_state: Option<&egui_wgpu::RenderState>) -> Backend {
    match render_state {
        Some(rs) => {
            let renderer = crate::render::Renderer::new(&rs.device, Some(rs.target_format));
            rs.renderer.write().callback_resources.insert(renderer);
            Backend::from_wgpu(rs.adapter.get_info().backend)
        }
        None => Backend::None,
    }
}

impl UiState {
    /// `has_renderer`: whether the caller registered a [`crate::render::Renderer`] in the
    /// egui-wgpu callback resources ([`register_renderer`]; UI tests do not).
    pub fn new(backend: Backend, has_renderer: bool) -> Self {
        Self {
            backend,
            has_renderer,
            frame_ms: 0.0,
            frame_interval: 0.0,
            render_scale: 1.0,
            show_frame_time: false,
            editor: None,
            view: ViewState::default(),
            notice: None,
            notice_since: None,
            sheet: Sheet::Controls,
            sheet_large: false,
            analysis: false,
            map_seen: false,
            reveal_map: 0,
            loads_seen: 0,
            compact: false,
            link_base: std::env::var("LAGRANGE_LAB_URL")
                .unwrap_or_else(|_| crate::platform::DEFAULT_LINK_BASE.to_string()),
        }
    }

    /// Whether the analysis panel is open (on a phone: its tab is the one shown).
    pub fn analysis_open(&self) -> bool {
        if self.compact { self.sheet == Sheet::Analysis } else { self.analysis }
    }

    /// The setup as a scenario with what is shown and the speed: what "Copy link" and the
    /// page's address hold.
    pub fn scenario(&self, lab: &Lab) -> crate::scenario::Scenario {
        lab.scenario_with(self.analysis_open())
    }

    /// The message shown over the 3D view, if any.
    pub fn notice(&self) -> Option<&str> {
        self.notice.as_deref()
    }

    /// Shows a message over the 3D view (for a while).
    pub fn set_notice(&mut self, notice: Option<String>) {
        self.notice = notice;
        self.notice_since = None;
    }

    /// The text of the scenario window, while it is open.
    pub fn scenario_text(&self) -> Option<&str> {
        self.editor.as_ref().map(|e| e.text.as_str())
    }

    /// Why the scenario window's last load failed.
    pub fn scenario_error(&self) -> Option<&str> {
        self.editor.as_ref().and_then(|e| e.error.as_deref())
    }

    /// Opens or closes the analysis panel of the wide layout.
    pub fn set_analysis(&mut self, open: bool) {
        self.analysis = open;
    }

    /// Where the 3D view was last drawn [points].
    pub fn view_rect(&self) -> Option<egui::Rect> {
        self.view.rect()
    }

    /// Draws one frame of the app and steps the lab by the frame's time.
    pub fn show(&mut self, lab: &mut Lab, ui: &mut Ui) {
        let started = web_time::Instant::now();
        let frame_dt = ui.input(|i| f64::from(i.unstable_dt));
        self.adapt_quality(frame_dt, lab.running());
        lab.tick(frame_dt);

        // A scenario loaded (a link, the Scenario window, back or forward) opens the panel
        // it asks for.
        if lab.loads() != self.loads_seen {
            self.loads_seen = lab.loads();
            if lab.session().view_asked().analysis {
                self.analysis = true;
                self.sheet = Sheet::Analysis;
            }
        }
        let map_on = lab.session().map_on();
        if map_on && !self.map_seen {
            self.analysis = true;
            // On a phone: the larger sheet, which has room for the map.
            self.sheet = Sheet::Analysis;
            self.sheet_large = true;
            self.reveal_map = 3;
        }
        self.map_seen = map_on;
        let reveal_map = self.reveal_map > 0;
        let mut actions = Vec::new();
        widgets::clear_rects(ui.ctx());
        shortcuts(ui.ctx(), lab, &mut actions);
        // Panels can leave a sliver uncovered at the edges; never show the raw framebuffer there.
        ui.painter().rect_filled(ui.max_rect(), 0.0, ui.visuals().panel_fill);
        let compact = ui.max_rect().width() < COMPACT_WIDTH;
        self.compact = compact;
        if compact {
            self.compact_layout(lab, ui, &mut actions);
        } else {
            egui::Panel::top("top").show(ui, |ui| self.top_bar(lab, ui, &mut actions));
            egui::Panel::left("controls").resizable(false).exact_size(350.0).show(ui, |ui| {
                egui::ScrollArea::vertical()
                    .show(ui, |ui| controls::controls_ui(lab.session(), ui, &mut actions));
            });
            egui::Panel::bottom("plots")
                .resizable(true)
                .default_size(230.0)
                .show(ui, |ui| plots::plots_ui(lab.session(), ui));
            if self.analysis {
                egui::Panel::right("analysis").resizable(false).exact_size(ANALYSIS_WIDTH).show(ui, |ui| {
                    // A scroll bar beside the map, not over its last column of cells.
                    ui.spacing_mut().scroll = egui::style::ScrollStyle::solid();
                    egui::ScrollArea::vertical()
                        .id_salt("analysis scroll")
                        .show(ui, |ui| analysis::analysis_ui(lab.session(), ui, &mut actions, reveal_map));
                });
            }
        }
        // On a phone the view goes edge to edge: every point of width counts.
        let mut frame = egui::Frame::central_panel(ui.style());
        if compact {
            frame = frame.inner_margin(0.0);
        }
        egui::CentralPanel::default().frame(frame).show(ui, |ui| {
            self.view.show(lab.session(), self.has_renderer, self.render_scale, ui, &mut actions);
            self.notice_ui(ui);
        });
        if let Some(saved) = self.view.take_png(lab.session(), ui.ctx()) {
            self.set_notice(Some(saved));
        }
        let load = self.scenario_window(ui.ctx());
        for action in actions {
            // Edits that the core rejects say why in the session; only speed can fail here.
            if let Err(e) = lab.apply(action) {
                self.set_notice(Some(e));
            }
        }
        if let Some(scenario) = load {
            let result = lab.apply(Action::LoadScenario(Box::new(scenario)));
            match (result, self.editor.as_mut()) {
                (Ok(()), _) => self.editor = None,
                (Err(e), Some(editor)) => editor.error = Some(e),
                (Err(e), None) => self.set_notice(Some(e)),
            }
        }
        self.frame_ms = started.elapsed().as_secs_f64() * 1e3;
        if self.reveal_map > 0 {
            self.reveal_map -= 1;
            ui.ctx().request_repaint();
        }
        if lab.running() {
            ui.ctx().request_repaint();
        }
    }

    /// Follows the time between frames; under slow frames (software rendering at a large size)
    /// the 3D view is rendered at half resolution, so that simulated time need not be dropped.
    fn adapt_quality(&mut self, frame_dt: f64, running: bool) {
        // Paused, the app draws frames only on input: their gaps say nothing.
        if !(running && frame_dt > 0.0 && frame_dt < 1.0) {
            return;
        }
        self.frame_interval =
            if self.frame_interval == 0.0 { frame_dt } else { 0.8 * self.frame_interval + 0.2 * frame_dt };
        if self.frame_interval > SLOW_FRAME {
            self.render_scale = 0.5;
        } else if self.frame_interval < FAST_FRAME {
            self.render_scale = 1.0;
        }
    }

    /// The page's test hook: `window.lagrangeLab.state()`. `widgets` maps labels of sliders and
    /// buttons to their `[x, y, width, height]` in CSS pixels (points); `frame` counts frames.
    pub fn state_json(&self, lab: &Lab, ctx: &egui::Context) -> String {
        let mut value = lab.state_json();
        let rects = widgets::rects(ctx);
        let widgets: serde_json::Map<String, serde_json::Value> = rects
            .0
            .iter()
            .map(|(label, r)| (label.clone(), serde_json::json!([r.min.x, r.min.y, r.width(), r.height()])))
            .collect();
        value["widgets"] = serde_json::Value::Object(widgets);
        let handles: serde_json::Map<String, serde_json::Value> = self
            .view
            .handles()
            .iter()
            .map(|(name, p)| ((*name).to_string(), serde_json::json!([p.x, p.y])))
            .collect();
        value["handles"] = serde_json::Value::Object(handles);
        value["backend"] = serde_json::json!(self.backend.as_str());
        value["frame"] = serde_json::json!(ctx.cumulative_frame_nr());
        value["frame_ms"] = serde_json::json!(self.frame_ms);
        value["frame_interval_ms"] = serde_json::json!(self.frame_interval * 1e3);
        value["render_scale"] = serde_json::json!(self.render_scale);
        value["speed"] = serde_json::json!(lab.speed());
        value["realtime_factor"] = serde_json::json!(lab.realtime_factor());
        value["notice"] = serde_json::json!(self.notice);
        value.to_string()
    }

    /// The wide layout's top bar: everything about the run in one (wrapped) row.
    fn top_bar(&mut self, lab: &Lab, ui: &mut Ui, actions: &mut Vec<Action>) {
        ui.horizontal_wrapped(|ui| {
            // A little closer than egui's 8 points: the bar holds one row at 1280 points, with
            // room for the slots of the time, the frame rate and the real-time factor.
            ui.spacing_mut().item_spacing.x = 6.0;
            ui.heading("lagrange-lab");
            bar_separator(ui);
            system_tabs(lab, ui, actions);
            bar_separator(ui);
            run_buttons(lab, ui, actions);
            let toggle = ui
                .selectable_label(self.analysis, "Analysis")
                .on_hover_text("the pole map with the LQR root locus, the linear ghost, step metrics");
            widgets::track(ui, "Analysis", &toggle);
            if toggle.clicked() {
                self.analysis = !self.analysis;
            }
            self.run_settings(lab, ui, actions);
        });
    }

    /// The speed, its honest factor, saving, the scenario window, time and the frame time.
    fn run_settings(&mut self, lab: &Lab, ui: &mut Ui, actions: &mut Vec<Action>) {
        let mut speed = lab.speed();
        let check = |v: f64| {
            if SPEED_RANGE.contains(&v) {
                Ok(())
            } else {
                Err(format!("speed must be in [{}, {}]", SPEED_RANGE.start(), SPEED_RANGE.end()))
            }
        };
        let range = (*SPEED_RANGE.start(), *SPEED_RANGE.end());
        // A short track: the top bar must hold in one row at 1280 points.
        let changed = ui
            .scope(|ui| {
                ui.set_max_width(166.0);
                widgets::number_slider_boxed(ui, "speed", &mut speed, range, true, None, None, &check, 44.0)
            })
            .inner;
        if changed {
            actions.push(Action::SetSpeed(speed));
        }
        // Honest time: say so when the run goes slower (or faster) than asked, in a slot of its
        // own width, so that nothing moves when it comes and goes.
        let factor = lab.realtime_factor().filter(|f| lab.running() && (f / lab.speed() - 1.0).abs() > 0.05);
        let slot = egui::vec2(text_width(ui, "runs at 0.00x"), ui.spacing().interact_size.y);
        match factor {
            Some(factor) => {
                let label = egui::Label::new(
                    egui::RichText::new(format!("runs at {factor:.2}x")).color(super::style::WARNING_COLOR),
                );
                let response = ui.add_sized(slot, label).on_hover_text(
                    "simulated seconds per second as the frames come: slower than asked when \
                     frames are slow or the simulation cannot keep up",
                );
                widgets::track(ui, "runs at", &response);
            }
            None => {
                ui.allocate_space(slot);
            }
        }
        bar_separator(ui);
        if widgets::button(ui, "Save PNG").on_hover_text("download the 3D view").clicked() {
            self.view.request_png(ui.ctx());
        }
        let export = ui.menu_button("Export", |ui| {
            for (label, ext, mime) in [("CSV", "csv", "text/csv"), ("JSON", "json", "application/json")] {
                if widgets::button(ui, label).clicked() {
                    self.export(lab, label, ext, mime);
                    ui.close();
                }
            }
        });
        let export = export.response.on_hover_text(
            "download the plotted history (states, inputs, energy, events, with units) as CSV or JSON",
        );
        widgets::track(ui, "Export", &export);
        if widgets::button(ui, "Scenario…")
            .on_hover_text("copy this setup as a scenario file, or load one")
            .clicked()
        {
            self.editor = Some(ScenarioEditor { text: self.scenario(lab).to_toml(), error: None });
        }
        bar_separator(ui);
        // The time and the frame rate in slots of their widest text, so that the bar keeps its
        // one row at 1280 points as they grow (a run past 100 s wrapped the bar, and every panel
        // below moved down a row).
        let height = ui.spacing().interact_size.y;
        let time = egui::Label::new(time_text(lab.session().sim().t())).halign(egui::Align::Min);
        ui.add_sized(egui::vec2(text_width(ui, TIME_WIDEST), height), time);
        // The toggle is the frame rate itself ("fps" alone read as a number missing); pressed,
        // it adds the frame time, the CPU time and the renderer.
        let interval = self.frame_interval * 1e3;
        // (Measured while running: paused, the page draws only on demand.)
        let fps = if interval > 0.0 {
            format!("{:.0} fps", (1e3 / interval).min(999.0))
        } else {
            "– fps".to_string()
        };
        let fps_width = text_width(ui, "999 fps") + 2.0 * ui.spacing().button_padding.x;
        let toggle = ui
            .add_sized(egui::vec2(fps_width, height), egui::Button::selectable(self.show_frame_time, fps))
            .on_hover_text("frames per second as the browser delivers them; click for the frame time, the CPU time and the renderer");
        widgets::track(ui, "fps", &toggle);
        if toggle.clicked() {
            self.show_frame_time = !self.show_frame_time;
        }
        if self.show_frame_time {
            // On a row of its own: at the end of the bar's row it was cut off at 1280 points.
            ui.end_row();
            let scale = if self.render_scale < 1.0 { " · 3D at half resolution" } else { "" };
            ui.label(format!(
                "{interval:.0} ms/frame, {:.2} ms CPU · {}{scale}",
                self.frame_ms,
                self.backend.as_str()
            ));
        }
    }

    /// Downloads (or natively writes) the plotted history as `ext`.
    fn export(&mut self, lab: &Lab, label: &str, ext: &str, mime: &str) {
        let session = lab.session();
        let table = session.history_table();
        let text = if ext == "csv" { table.to_csv() } else { format!("{:#}", table.to_json()) };
        let name = format!("lagrange-lab-{}-t{:.2}.{ext}", session.setup().spec().name, session.sim().t());
        let said = match crate::platform::save_text(&name, &text, mime) {
            Ok(where_) => format!("saved {where_}"),
            Err(e) => format!("{label} not saved: {e}"),
        };
        self.set_notice(Some(said));
    }

    /// The narrow layout (phones): the systems and the run buttons on top, the 3D view across
    /// the whole width, and below it a sheet with tabs for the controls, the plots and the rest.
    fn compact_layout(&mut self, lab: &Lab, ui: &mut Ui, actions: &mut Vec<Action>) {
        egui::Panel::top("top").show(ui, |ui| {
            ui.horizontal_wrapped(|ui| {
                system_tabs(lab, ui, actions);
                ui.separator();
                run_buttons(lab, ui, actions);
                ui.label(format!("t = {:.2} s", lab.session().sim().t()));
            });
        });
        let share = if self.sheet_large { COMPACT_SHEET_LARGE } else { COMPACT_SHEET };
        let height = ui.max_rect().height() * share;
        egui::Panel::bottom("sheet").resizable(false).exact_size(height).show(ui, |ui| {
            // egui's small text (legends, captions, hints) is 9 points: on a phone, at arm's
            // length, too small to read.
            ui.style_mut()
                .text_styles
                .insert(egui::TextStyle::Small, egui::FontId::proportional(PHONE_SMALL_TEXT));
            ui.horizontal(|ui| {
                for (sheet, label) in [
                    (Sheet::Controls, "Controls"),
                    (Sheet::Analysis, "Analysis"),
                    (Sheet::Plots, "Plots"),
                    (Sheet::Run, "Run"),
                ] {
                    let response = ui.selectable_label(self.sheet == sheet, label);
                    widgets::track(ui, &format!("tab {label}"), &response);
                    if response.clicked() {
                        self.sheet = sheet;
                    }
                }
                // A map or a plot wants more than a third of a phone's height.
                ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
                    let label = if self.sheet_large { "smaller sheet" } else { "larger sheet" };
                    let response = ui.button(label).on_hover_text("the sheet's share of the screen");
                    widgets::track(ui, "sheet size", &response);
                    if response.clicked() {
                        self.sheet_large = !self.sheet_large;
                    }
                });
            });
            ui.separator();
            match self.sheet {
                Sheet::Controls => {
                    egui::ScrollArea::vertical()
                        .show(ui, |ui| controls::controls_ui(lab.session(), ui, actions));
                }
                Sheet::Analysis => {
                    let reveal_map = self.reveal_map > 0;
                    egui::ScrollArea::vertical()
                        .id_salt("analysis scroll")
                        .show(ui, |ui| analysis::analysis_ui(lab.session(), ui, actions, reveal_map));
                }
                Sheet::Plots => plots::plots_ui(lab.session(), ui),
                Sheet::Run => {
                    egui::ScrollArea::vertical().show(ui, |ui| {
                        ui.horizontal_wrapped(|ui| self.run_settings(lab, ui, actions));
                    });
                }
            }
        });
    }

    /// A message over the view, not in a panel: it must not move the layout (nor get into the
    /// PNG).
    fn notice_ui(&mut self, ui: &Ui) {
        let (Some(rect), Some(text)) = (self.view.rect(), self.notice.clone()) else { return };
        let now = ui.input(|i| i.time);
        let since = *self.notice_since.get_or_insert(now);
        let left = NOTICE_SECONDS - (now - since);
        if left <= 0.0 {
            self.set_notice(None);
            return;
        }
        ui.ctx().request_repaint_after(std::time::Duration::from_secs_f64(left));
        if self.view.shot_pending() {
            return;
        }
        egui::Area::new(egui::Id::unique("lagrange-lab notice"))
            .fixed_pos(rect.left_top() + egui::vec2(8.0, 8.0))
            .order(egui::Order::Foreground)
            .show(ui.ctx(), |ui| {
                // Within the view, wrapped: a link's notice can name several keys, each with
                // its reason, and none may run off the screen.
                ui.set_max_width((rect.width() - 16.0).max(120.0));
                egui::Frame::popup(ui.style()).show(ui, |ui| {
                    for line in text.lines() {
                        ui.add(egui::Label::new(egui::RichText::new(line).italics()).wrap());
                    }
                    if widgets::button(ui, "Dismiss").clicked() {
                        self.notice = None;
                    }
                });
            });
    }

    /// The scenario window; returns a scenario to load when Load was pressed on valid text.
    fn scenario_window(&mut self, ctx: &egui::Context) -> Option<crate::scenario::Scenario> {
        let editor = self.editor.as_mut()?;
        let mut open = true;
        let mut load = false;
        let mut copied = None;
        egui::Window::new("Scenario").open(&mut open).default_width(420.0).show(ctx, |ui| {
            ui.label("The current setup as a scenario file (TOML). Edit or paste one, then Load.");
            ui.horizontal(|ui| {
                if ui.button("Copy").clicked() {
                    ui.ctx().copy_text(editor.text.clone());
                    copied = Some("scenario copied to the clipboard".to_string());
                }
                if ui.button("Copy link").on_hover_text("a URL that opens this setup").clicked() {
                    let base = crate::platform::page_address().unwrap_or_else(|| self.link_base.clone());
                    let link = crate::platform::scenario_link(&base, &editor.text);
                    copied = Some(format!("link copied to the clipboard ({} characters)", link.len()));
                    ui.ctx().copy_text(link);
                }
                load = ui.button("Load").clicked();
            });
            if crate::platform::page_address().is_none() {
                ui.horizontal(|ui| {
                    ui.label("links open");
                    ui.add(egui::TextEdit::singleline(&mut self.link_base).desired_width(260.0))
                        .on_hover_text(
                            "the address of the page that links open: where `cargo xtask serve` serves it",
                        );
                });
            }
            if let Some(e) = &editor.error {
                ui.colored_label(ERROR_COLOR, e);
            }
            egui::ScrollArea::vertical().max_height(400.0).show(ui, |ui| {
                ui.add(
                    egui::TextEdit::multiline(&mut editor.text).code_editor().desired_width(f32::INFINITY),
                );
            });
        });
        let scenario = if load {
            match crate::scenario::Scenario::from_toml(&editor.text) {
                Ok(s) => Some(s),
                Err(e) => {
                    editor.error = Some(e.to_string());
                    None
                }
            }
        } else {
            None
        };
        if copied.is_some() {
            self.set_notice(copied);
        }
        if !open {
            self.editor = None;
        }
        scenario
    }
}

/// Space plays and pauses, `.` steps once, `R` resets, `1`–`4` pick the system. Not while a
/// widget has the keyboard (typing in the scenario editor or a slider's value box, or a focused
/// button, which Space would also press).
fn shortcuts(ctx: &egui::Context, _lab: &Lab, actions: &mut Vec<Action>) {
    use egui::{Key, Modifiers};
    if ctx.egui_wants_keyboard_input() {
        return;
    }
    let digits = [Key::Num1, Key::Num2, Key::Num3, Key::Num4];
    ctx.input_mut(|i| {
        if i.consume_key(Modifiers::NONE, Key::Space) {
            actions.push(Action::TogglePlay);
        }
        if i.consume_key(Modifiers::NONE, Key::Period) {
            actions.push(Action::Step);
        }
        if i.consume_key(Modifiers::NONE, Key::R) {
            actions.push(Action::Reset);
        }
        if let Some(kind) = digits.iter().position(|&k| i.consume_key(Modifiers::NONE, k)) {
            actions.push(Action::Select(SystemKind::ALL[kind]));
        }
    });
}

/// One tab per system.
fn system_tabs(lab: &Lab, ui: &mut Ui, actions: &mut Vec<Action>) {
    for (i, kind) in SystemKind::ALL.into_iter().enumerate() {
        let name = kind.name();
        let mut label = String::with_capacity(name.len());
        label.extend(name.chars().next().map(|c| c.to_ascii_uppercase()));
        label.push_str(&name[1..]);
        let response = ui.selectable_label(lab.session().system() == kind, &label).on_hover_text(format!(
            "{} ({})",
            kind.spec().description,
            i + 1
        ));
        widgets::track(ui, &label, &response);
        if response.clicked() {
            actions.push(Action::Select(kind));
        }
    }
}

/// Play or Pause, Step and Reset.
fn run_buttons(lab: &Lab, ui: &mut Ui, actions: &mut Vec<Action>) {
    let play = if lab.running() { "Pause" } else { "Play" };
    if widgets::button(ui, play).on_hover_text("Space").clicked() {
        actions.push(Action::TogglePlay);
    }
    if widgets::button(ui, "Step").on_hover_text("one integrator step (.)").clicked() {
        actions.push(Action::Step);
    }
    if widgets::button(ui, "Reset").on_hover_text("back to the initial state (R)").clicked() {
        actions.push(Action::Reset);
    }
}

/// The simulated time for the top bar: hundredths up to 1000 s, then fewer decimals, so that
/// it never needs more room than [`TIME_WIDEST`] (up to 10^5 s, where it gains a digit).
fn time_text(t: f64) -> String {
    if t < 999.995 {
        format!("t = {t:.2} s")
    } else if t < 9999.95 {
        format!("t = {t:.1} s")
    } else {
        format!("t = {t:.0} s")
    }
}

/// The widest [`time_text`] (its digits as wide as the font's widest).
const TIME_WIDEST: &str = "t = 000.00 s";

/// The width [points] of `text` in the body font, with its digits the widest of the font's.
fn text_width(ui: &Ui, text: &str) -> f32 {
    let font = egui::TextStyle::Body.resolve(ui.style());
    let width = |t: String| ui.painter().layout_no_wrap(t, font.clone(), egui::Color32::WHITE).size().x;
    ('0'..='9')
        .map(|d| width(text.chars().map(|c| if c.is_ascii_digit() { d } else { c }).collect()))
        .fold(0.0, f32::max)
}

/// A separator between the top bar's groups, narrower than egui's (the bar holds one row at
/// 1280 points).
fn bar_separator(ui: &mut Ui) {
    ui.add(egui::Separator::default().spacing(2.0));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_time_never_needs_more_than_its_slot() {
        let ctx = egui::Context::default();
        let mut output = ctx.run_ui(egui::RawInput::default(), |ui| {
            let slot = text_width(ui, TIME_WIDEST);
            let mut t = 0.0;
            while t < 1e5 {
                let width = ui
                    .painter()
                    .layout_no_wrap(
                        time_text(t),
                        egui::TextStyle::Body.resolve(ui.style()),
                        egui::Color32::WHITE,
                    )
                    .size()
                    .x;
                assert!(width <= slot + 1e-3, "{}: {width} > {slot}", time_text(t));
                t = if t < 1.0 { t + 0.125 } else { t * 1.0137 + 0.0011 };
            }
            for (t, text) in [(999.99, "t = 999.99 s"), (999.996, "t = 1000.0 s"), (9999.96, "t = 10000 s")] {
                assert_eq!(time_text(t), text);
            }
        });
        output.textures_delta.clear();
    }
}
