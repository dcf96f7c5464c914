//! egui panels: system tabs and run controls on top, parameters and control on the left,
//! plots and the event log at the bottom, the 3D view in the middle.

mod controls;
mod plots;
mod view;
pub mod widgets;

use egui::Ui;

use crate::app::LagrangeApp;
use crate::dynamics::SystemKind;

pub const ERROR_COLOR: egui::Color32 = egui::Color32::from_rgb(200, 40, 30);

/// The app's one font: a subset of egui's Ubuntu Light (Latin, Greek, punctuation, arrows and
/// mathematical symbols; `fonts/subset.py` makes it, under the Ubuntu Font Licence in
/// `fonts/UFL.txt`). A quarter of the size of the full font, the largest item in the web module.
const FONT: &[u8] = include_bytes!("fonts/UbuntuLight-derivative-lagrange-lab.ttf");

/// Installs the app's font for proportional and monospace text alike. Every place that draws the
/// UI (window, page, offscreen `--ui`, UI tests) installs the same set.
pub fn install_fonts(ctx: &egui::Context) {
    let mut fonts = egui::FontDefinitions::empty();
    let name = "Ubuntu Light derivative lagrange-lab".to_string();
    fonts.font_data.insert(name.clone(), std::sync::Arc::new(egui::FontData::from_static(FONT)));
    for family in [egui::FontFamily::Proportional, egui::FontFamily::Monospace] {
        fonts.families.insert(family, vec![name.clone()]);
    }
    ctx.set_fonts(fonts);
}

pub fn app_ui(app: &mut LagrangeApp, ui: &mut Ui) {
    widgets::clear_rects(ui.ctx());
    shortcuts(app, ui.ctx());
    // Panels can leave a sliver uncovered at the edges; never show the raw framebuffer there.
    ui.painter().rect_filled(ui.max_rect(), 0.0, ui.visuals().panel_fill);
    egui::Panel::top("top").show(ui, |ui| top_bar(app, ui));
    egui::Panel::left("controls").resizable(true).default_size(340.0).show(ui, |ui| {
        egui::ScrollArea::vertical().show(ui, |ui| controls::controls_ui(app, ui));
    });
    egui::Panel::bottom("plots")
        .resizable(true)
        .default_size(230.0)
        .show(ui, |ui| plots::plots_ui(app.session(), ui));
    egui::CentralPanel::default().show(ui, |ui| view::view_ui(app, ui));
    scenario_window(app, ui.ctx());
}

/// Space plays and pauses, `.` steps once, `R` resets, `1`–`4` pick the system. Not while a
/// widget has the keyboard (typing in the scenario editor or a slider's value box, or a focused
/// button, which Space would also press).
fn shortcuts(app: &mut LagrangeApp, ctx: &egui::Context) {
    use egui::{Key, Modifiers};
    if ctx.egui_wants_keyboard_input() {
        return;
    }
    let digits = [Key::Num1, Key::Num2, Key::Num3, Key::Num4];
    let (play, step, reset, system) = ctx.input_mut(|i| {
        let system = digits.iter().position(|&k| i.consume_key(Modifiers::NONE, k));
        (
            i.consume_key(Modifiers::NONE, Key::Space),
            i.consume_key(Modifiers::NONE, Key::Period),
            i.consume_key(Modifiers::NONE, Key::R),
            system,
        )
    });
    if play {
        toggle_running(app);
    }
    if step {
        app.running = false;
        app.session_mut().single_step();
    }
    if reset {
        app.session_mut().reset();
    }
    if let Some(kind) = system.and_then(|i| SystemKind::ALL.get(i)) {
        app.select(*kind);
    }
}

fn toggle_running(app: &mut LagrangeApp) {
    app.running = !app.running;
    if app.running {
        app.session_mut().halted = None;
    }
}

fn top_bar(app: &mut LagrangeApp, ui: &mut Ui) {
    ui.horizontal_wrapped(|ui| {
        ui.heading("lagrange-lab");
        ui.separator();
        for (i, kind) in SystemKind::ALL.into_iter().enumerate() {
            let name = kind.name();
            let mut label = String::with_capacity(name.len());
            label.extend(name.chars().next().map(|c| c.to_ascii_uppercase()));
            label.push_str(&name[1..]);
            let response = ui
                .selectable_label(app.session().system() == kind, &label)
                .on_hover_text(format!("{} ({})", kind.spec().description, i + 1));
            widgets::track(ui, &label, &response);
            if response.clicked() {
                app.select(kind);
            }
        }
        ui.separator();
        let play = if app.running { "Pause" } else { "Play" };
        if widgets::button(ui, play).on_hover_text("Space").clicked() {
            toggle_running(app);
        }
        if widgets::button(ui, "Step").on_hover_text("one integrator step (.)").clicked() {
            app.running = false;
            app.session_mut().single_step();
        }
        if widgets::button(ui, "Reset").on_hover_text("back to the initial state (R)").clicked() {
            app.session_mut().reset();
        }
        ui.add(
            egui::Slider::new(&mut app.speed, 0.1..=4.0)
                .logarithmic(true)
                .text("speed")
                .custom_formatter(|v, _| format!("{v:.2}x")),
        );
        ui.separator();
        if widgets::button(ui, "Save PNG").on_hover_text("download the 3D view").clicked() {
            view::request_png(app, ui.ctx());
        }
        if widgets::button(ui, "Scenario…")
            .on_hover_text("copy this setup as a scenario file, or load one")
            .clicked()
        {
            app.scenario_text = Some(app.session().scenario().to_toml());
            app.scenario_error = None;
        }
        ui.separator();
        let t = app.session().sim.t();
        ui.label(format!("t = {t:.2} s"));
        ui.checkbox(&mut app.show_frame_time, "frame time");
        if app.show_frame_time {
            ui.label(format!("{:.2} ms/frame · {}", app.frame_ms, app.backend.as_str()));
        }
    });
}

fn scenario_window(app: &mut LagrangeApp, ctx: &egui::Context) {
    let Some(mut text) = app.scenario_text.take() else { return };
    let mut open = true;
    let mut load = false;
    let mut copied = None;
    egui::Window::new("Scenario").open(&mut open).default_width(420.0).show(ctx, |ui| {
        ui.label("The current setup as a scenario file (TOML). Edit or paste one, then Load.");
        ui.horizontal(|ui| {
            if ui.button("Copy").clicked() {
                ui.ctx().copy_text(text.clone());
                copied = Some("scenario copied to the clipboard".to_string());
            }
            if ui.button("Copy link").on_hover_text("a URL that opens this setup").clicked() {
                let link = crate::platform::scenario_link(&text);
                copied = Some(format!("link copied to the clipboard ({} characters)", link.len()));
                ui.ctx().copy_text(link);
            }
            load = ui.button("Load").clicked();
        });
        if let Some(e) = &app.scenario_error {
            ui.colored_label(ERROR_COLOR, e);
        }
        egui::ScrollArea::vertical().max_height(400.0).show(ui, |ui| {
            ui.add(egui::TextEdit::multiline(&mut text).code_editor().desired_width(f32::INFINITY));
        });
    });
    if copied.is_some() {
        app.notice = copied;
    }
    if load {
        match crate::scenario::Scenario::from_toml(&text) {
            Ok(s) => match app.load_scenario(s) {
                Ok(()) => {
                    app.scenario_error = None;
                    open = false;
                }
                Err(e) => app.scenario_error = Some(e),
            },
            Err(e) => app.scenario_error = Some(e.to_string()),
        }
    }
    if open {
        app.scenario_text = Some(text);
    }
}
