//! The analysis panel: the pole map (open-loop ×, closed-loop ○, lines of constant damping,
//! the LQR root locus of one weight), the linear ghost with how far it is from the run, and
//! the step metrics of the setpoint's state with a control to step the setpoint, the phase
//! portrait with the region-of-attraction map (`portrait.rs`), and the equations
//! (`equations.rs`). Everything
//! shown is the session's (the core's numbers); the panel only draws and returns actions.

use egui::{Color32, RichText, Ui};
use egui_plot::{HoverPosition, Legend, Line, MarkerShape, PlotPoints, Points, Text, VLine};

use super::style::{ERROR_COLOR, WARNING_COLOR};
use crate::dynamics::design::Weight;
use crate::dynamics::format::{fmt_complex, fmt_num, fmt_short};
use crate::dynamics::spec::check_value;
use crate::dynamics::{ControlMode, Mode, QuantityKind, StepMetrics};
use crate::lab::{Action, Session};

/// Damping ratios with a line on the pole map.
const DAMPING_LINES: [f64; 4] = [0.2, 0.4, 0.6, 0.8];

const OPEN_LOOP_COLOR: Color32 = Color32::from_rgb(200, 60, 50);
const CLOSED_LOOP_COLOR: Color32 = Color32::from_rgb(40, 110, 200);
const LOWER_COLOR: Color32 = Color32::from_rgb(90, 170, 230);
const HIGHER_COLOR: Color32 = Color32::from_rgb(230, 140, 30);

/// The analysis panel. `reveal_map`: scroll to the phase portrait (a link opened the map).
pub fn analysis_ui(session: &Session, ui: &mut Ui, actions: &mut Vec<Action>, reveal_map: bool) {
    // Each section's header is where the page's tests click to open or close it.
    let section = |ui: &mut Ui, name: &str, open: bool, body: &mut dyn FnMut(&mut Ui)| {
        let r = egui::CollapsingHeader::new(name).default_open(open).show(ui, |ui| body(ui));
        super::widgets::track(ui, name, &r.header_response);
        if reveal_map && name == "Phase portrait" {
            // At once (a snapshot has a few passes, not an animation's time).
            r.header_response
                .scroll_to_me_animation(Some(egui::Align::Min), egui::style::ScrollAnimation::none());
        }
    };
    section(ui, "Pole map", true, &mut |ui| pole_map_ui(session, ui, actions));
    section(ui, "Linear ghost", true, &mut |ui| ghost_ui(session, ui, actions));
    if session.setup().setpoint_output().is_some() {
        section(ui, "Step response", true, &mut |ui| step_ui(session, ui, actions));
    }
    // Open by itself where the map is on (a scenario or a picture that asks for it).
    let map_on = session.map_on();
    section(ui, "Phase portrait", map_on, &mut |ui| super::portrait::portrait_ui(session, ui, actions));
    section(ui, "Equations", false, &mut |ui| super::equations::equations_ui(session, ui));
}

/// `λ`, `ζ` and `ω_n` of a point of the map.
fn pole_hover(name: &str, re: f64, im: f64) -> String {
    let mode = Mode::of(nalgebra::Complex::new(re, im));
    let zeta = mode.damping.map_or("-".into(), |z| fmt_short(z, 3));
    let tau = match mode.time_constant {
        Some(tau) => format!(", τ = {} s", fmt_short(tau, 3)),
        None => String::new(),
    };
    format!(
        "{name}\nλ = {}\nζ = {zeta}, ω_n = {} rad/s{tau}",
        fmt_complex(re, im, 4),
        fmt_short(mode.natural_frequency, 4)
    )
}

fn pole_map_ui(session: &Session, ui: &mut Ui, actions: &mut Vec<Action>) {
    let spec = session.setup().spec();
    let control = &session.setup().control;
    let lqr = control.mode == ControlMode::Lqr;
    let (open, closed) = session.poles();
    ui.label(
        RichText::new("crosses: open loop (A); circles: closed loop (A − B K); hover a pole for ζ, ω_n")
            .weak(),
    );
    if lqr && !spec.inputs.is_empty() {
        ui.horizontal(|ui| {
            let label_id = ui.label("root locus of").id;
            let current = session.locus_weight();
            let name = |w: Option<Weight>| match w {
                None => "none".to_string(),
                Some(Weight::Q(i)) => format!("Q {}", spec.states[i].name),
                Some(Weight::R(i)) => format!("R {}", spec.inputs[i].name),
            };
            let combo =
                egui::ComboBox::from_id_salt("locus weight").selected_text(name(current)).show_ui(ui, |ui| {
                    let choices = std::iter::once(None)
                        .chain((0..spec.states.len()).map(|i| Some(Weight::Q(i))))
                        .chain((0..spec.inputs.len()).map(|i| Some(Weight::R(i))));
                    for w in choices {
                        let r = ui.selectable_label(w == current, name(w));
                        super::widgets::track(ui, &format!("locus {}", name(w)), &r);
                        if r.clicked() && w != current {
                            actions.push(Action::SetLocus(w));
                        }
                    }
                });
            let response = combo.response.labelled_by(label_id);
            super::widgets::track(ui, "locus weight", &response);
        });
        if let Some(value) = session.locus_weight().and_then(|w| w.get(control)) {
            ui.label(
                RichText::new(format!(
                    "from {} (blue) through {} (the circles) to {} (orange)",
                    fmt_short(value / 100.0, 3),
                    fmt_short(value, 3),
                    fmt_short(value * 100.0, 3)
                ))
                .weak(),
            );
        }
    }
    let locus = session.locus();
    let extent = open
        .iter()
        .chain(&closed)
        .map(|(re, im)| re.hypot(*im))
        .chain(locus.iter().flat_map(|p| p.closed_loop.iter().map(|l| l.re.hypot(l.im))))
        .filter(|r| r.is_finite())
        .fold(1.0_f64, f64::max)
        * 1.15;
    let plot = super::widgets::panel_plot(ui, "pole map", spec.name)
        .data_aspect(1.0)
        .x_axis_label("Re [1/s]")
        .y_axis_label("Im [rad/s]")
        // The corner poles least often reach (the right half plane, below the axis; the
        // damping lines' labels are at the top).
        .legend(
            Legend::default()
                .position(egui_plot::Corner::RightBottom)
                .text_style(egui::TextStyle::Small)
                .background_alpha(0.6),
        )
        .label_formatter(|pos| match pos {
            HoverPosition::NearDataPoint { plot_name, position, .. } if !plot_name.is_empty() => {
                Some(pole_hover(plot_name, position.x, position.y))
            }
            HoverPosition::NearDataPoint { .. } => None,
            HoverPosition::Elsewhere { position } => {
                Some(format!("{}, {}", fmt_short(position.x, 3), fmt_short(position.y, 3)))
            }
        });
    let response = plot.show(ui, |plot| {
        plot.vline(VLine::new("", 0.0).color(Color32::from_gray(120)));
        for zeta in DAMPING_LINES {
            let (c, s) = (-zeta * extent, (1.0 - zeta * zeta).sqrt() * extent);
            for sign in [1.0, -1.0] {
                plot.line(
                    Line::new("", PlotPoints::from(vec![[0.0, 0.0], [c, sign * s]]))
                        .color(Color32::from_gray(150))
                        .width(0.5),
                );
            }
            plot.text(
                Text::new("", [c, s].into(), RichText::new(format!("ζ={zeta}")).small())
                    .color(Color32::from_gray(120)),
            );
        }
        if let Some(value) = session.locus_weight().and_then(|w| w.get(control)) {
            let (mut lower, mut higher) = (Vec::new(), Vec::new());
            for p in locus {
                let side = if p.value < value { &mut lower } else { &mut higher };
                side.extend(p.closed_loop.iter().map(|l| [l.re, l.im]));
            }
            plot.points(
                Points::new("locus, lower weight", lower).color(LOWER_COLOR).radius(1.5).filled(true),
            );
            plot.points(
                Points::new("locus, higher weight", higher).color(HIGHER_COLOR).radius(1.5).filled(true),
            );
        }
        let points = |v: &[(f64, f64)]| v.iter().map(|(re, im)| [*re, *im]).collect::<Vec<_>>();
        plot.points(
            Points::new("open loop (crosses)", points(&open))
                .shape(MarkerShape::Cross)
                .radius(5.0)
                .color(OPEN_LOOP_COLOR),
        );
        if !closed.is_empty() {
            plot.points(
                Points::new("closed loop (circles)", points(&closed))
                    .shape(MarkerShape::Circle)
                    .filled(false)
                    .radius(5.0)
                    .color(CLOSED_LOOP_COLOR),
            );
        }
    });
    super::widgets::track(ui, "pole map", &response.response);
    if !lqr && !spec.inputs.is_empty() {
        ui.label(RichText::new("closed-loop poles and the root locus come with LQR (Control)").weak());
    }
}

fn ghost_ui(session: &Session, ui: &mut Ui, actions: &mut Vec<Action>) {
    let spec = session.setup().spec();
    let mut on = session.ghost_on();
    let toggle = ui
        .checkbox(&mut on, "run the linear model beside it")
        .on_hover_text("the linearization about the setpoint's equilibrium, with the same input or controller (saturation included), from where the run is: translucent in the view, dashed in the plots");
    super::widgets::track(ui, "linear ghost", &toggle);
    if toggle.changed() {
        actions.push(Action::SetGhost(on));
    }
    let Some(ghost) = session.ghost() else { return };
    if let Some(why) = &ghost.halted {
        ui.colored_label(WARNING_COLOR, format!("the linear model stopped: {why}"));
    }
    ui.label("largest difference so far");
    egui::Grid::new("ghost gap").striped(true).show(ui, |ui| {
        for (q, (gap, t)) in spec.states.iter().zip(&ghost.gap) {
            ui.label(RichText::new(q.name).weak());
            ui.label(format!("{} {}", fmt_short(*gap, 3), q.unit));
            ui.label(RichText::new(format!("at t = {:.2} s", t)).weak());
            ui.end_row();
        }
    });
    if session.setup().system == crate::dynamics::SystemKind::Pendulum {
        ui.label(
            RichText::new(
                "the pendulum's linear model is the bob's horizontal motion, two oscillators x'' = −(g/l) x \
                 in the plane through the bottom, started where the line from the pivot through the bob \
                 meets it (so both start at the same theta, phi and rates)",
            )
            .weak(),
        );
    }
}

/// A metric; one not reached reads "not yet" while the response goes on, "not reached" where
/// it has ended (`over`).
fn metric(v: Option<f64>, unit: &str, over: bool) -> String {
    match v {
        Some(v) => format!("{} {unit}", fmt_short(v, 3)),
        None if over => "not reached".into(),
        None => "not yet".into(),
    }
}

fn step_ui(session: &Session, ui: &mut Ui, actions: &mut Vec<Action>) {
    let setup = session.setup();
    let spec = setup.spec();
    if setup.control.mode != ControlMode::Lqr {
        ui.label(
            RichText::new("under LQR the setpoint is a target: switch Control to LQR to measure steps")
                .weak(),
        );
        return;
    }
    let Some(output) = setup.setpoint_output() else { return };
    let q = &spec.states[output];
    match session.step_watch() {
        Some(watch) => {
            let tracker = &watch.nonlinear;
            // At the step's own scale: a start a billionth of the step from zero (5.351e-17
            // rad after a run settled) reads 0, as four digits of the step would show it.
            let scale = (tracker.target - tracker.initial).abs().max(tracker.target.abs());
            let show = |v: f64| if v.abs() < 1e-9 * scale { "0".to_string() } else { fmt_short(v, 4) };
            ui.label(format!(
                "{} from {} to {} {} (since t = {:.2} s)",
                q.name,
                show(tracker.initial),
                show(tracker.target),
                q.unit,
                tracker.t0
            ));
            let nonlinear = tracker.metrics();
            let linear = watch.linear.as_ref().map(|t| t.metrics());
            let unit = spec.inputs.first().map_or("", |q| q.unit);
            egui::Grid::new("step metrics").striped(true).show(ui, |ui| {
                ui.label("");
                ui.label(RichText::new("nonlinear").weak());
                if linear.is_some() {
                    ui.label(RichText::new("linear").weak());
                }
                ui.end_row();
                type Row<'a> = (&'a str, &'a dyn Fn(&StepMetrics, bool) -> String);
                let rows: [Row<'_>; 4] = [
                    ("rise time (10–90 %)", &|m, over| metric(m.rise_time, "s", over)),
                    ("overshoot", &|m, over| metric(m.overshoot, "%", over)),
                    ("settling time (2 %)", &|m, over| metric(m.settling_time, "s", over)),
                    ("peak |u|", &|m, over| metric(m.peak_input, unit, over)),
                ];
                let over = session.step_over();
                let ghost_over = session.ghost().is_some_and(|g| g.halted.is_some());
                for (name, value) in rows {
                    ui.label(name);
                    ui.label(value(&nonlinear, over));
                    if let Some(l) = &linear {
                        ui.label(value(l, ghost_over));
                    }
                    ui.end_row();
                }
            });
            // Numbers that are not the loop's response to the step say so beside them.
            for caveat in session.step_caveats() {
                ui.colored_label(WARNING_COLOR, caveat);
            }
        }
        None => {
            ui.label(
                RichText::new(format!("no step: {} starts at its target; step the setpoint", q.name)).weak(),
            );
        }
    }
    // Step the setpoint: a new target while the run goes on.
    let Some(setpoint) = spec.setpoints.first() else { return };
    // The typed target and why the last one was refused, kept between frames.
    let id = egui::Id::unique(("lagrange-lab step to", spec.name));
    let (mut text, mut error): (String, Option<String>) =
        ui.data(|d| d.get_temp(id)).unwrap_or_else(|| (fmt_num(setup.control.setpoint[0] + 1.0), None));
    ui.horizontal(|ui| {
        let label = ui.label(format!("step {} to", setpoint.name));
        let edit = ui.add(egui::TextEdit::singleline(&mut text).desired_width(70.0)).labelled_by(label.id);
        super::widgets::track(ui, "step to", &edit);
        ui.label(setpoint.unit);
        let go = super::widgets::button(ui, "step");
        let enter = edit.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
        if go.clicked() || enter {
            match crate::dynamics::error::parse_number(setpoint.name, &text)
                .and_then(|v| check_value(spec, QuantityKind::Setpoint, setpoint, v).map(|()| v))
            {
                Ok(v) => {
                    let mut control = setup.control.clone();
                    control.setpoint[0] = v;
                    actions.push(Action::SetControl(Box::new(control)));
                    // The box keeps the target it applied (it used to offer the next step of
                    // the same size, a number nobody typed).
                    text = fmt_num(v);
                    error = None;
                }
                Err(e) => error = Some(e.to_string()),
            }
        }
    });
    if let Some(e) = &error {
        ui.colored_label(ERROR_COLOR, format!("Not applied: {e}"));
    }
    ui.data_mut(|d| d.insert_temp(id, (text, error)));
}
