//! The left panel. Every widget edits a copy and returns it as an action; the lab applies it
//! and, if the core rejects it, the session says why and keeps the last good value.

use egui::{CollapsingHeader, RichText, Ui};

use super::style::{ERROR_COLOR, WARNING_COLOR};
use super::widgets::{label, log_slider, quantity_slider};
use crate::dynamics::format::{fmt_complex, fmt_duration, fmt_num};
use crate::dynamics::{ControlMode, Integrator, Method, Signal, Waveform};
use crate::lab::{Action, Session};

pub fn controls_ui(session: &Session, ui: &mut Ui, actions: &mut Vec<Action>) {
    let spec = session.setup().spec();
    ui.label(RichText::new(spec.description).italics());
    if let Some(e) = session.error() {
        ui.colored_label(ERROR_COLOR, format!("Not applied: {e}"));
    }
    if let Some(h) = session.halted() {
        ui.colored_label(ERROR_COLOR, format!("Stopped: {h}"));
    }
    if let Some((warning, dt)) = session.warning() {
        ui.colored_label(WARNING_COLOR, warning);
        let integrator = Integrator { dt, ..session.setup().integrator };
        if super::widgets::button(ui, &format!("use dt = {}", fmt_duration(dt))).clicked() {
            actions.push(Action::SetIntegrator(integrator));
        }
    }
    let mode = session.sim().mode_text();
    if !mode.is_empty() {
        ui.label(format!("mode: {mode}"));
    }
    if let Some((stability, why)) = session.verdict() {
        ui.label(format!("equilibrium, open loop: {}", stability.describe()))
            .on_hover_text("the linearization at the setpoint's equilibrium");
        ui.label(RichText::new(why).weak());
    }
    CollapsingHeader::new("Parameters").default_open(true).show(ui, |ui| parameters_ui(session, ui, actions));
    CollapsingHeader::new("Initial state")
        .default_open(false)
        .show(ui, |ui| initial_ui(session, ui, actions));
    if !spec.inputs.is_empty() {
        CollapsingHeader::new("Control").default_open(true).show(ui, |ui| control_ui(session, ui, actions));
    }
    CollapsingHeader::new("Integrator")
        .default_open(false)
        .show(ui, |ui| integrator_ui(session, ui, actions));
    CollapsingHeader::new("View").default_open(false).show(ui, |ui| {
        let mut follow = session.follow();
        if ui.checkbox(&mut follow, "follow the subject").changed() {
            actions.push(Action::SetFollow(follow));
        }
        if ui.button("reset view").clicked() {
            actions.push(Action::ResetCamera);
        }
        ui.label("drag to orbit, scroll or pinch to zoom");
    });
}

fn parameters_ui(session: &Session, ui: &mut Ui, actions: &mut Vec<Action>) {
    let spec = session.setup().spec();
    let mut params = session.setup().params.clone();
    let mut changed = false;
    for (q, v) in spec.parameters.iter().zip(params.iter_mut()) {
        let range = q.slider_range();
        changed |= quantity_slider(ui, q, v, range, q.is_positive_constant(), Some(q.default));
    }
    if changed {
        actions.push(Action::SetParams(params));
    }
}

fn initial_ui(session: &Session, ui: &mut Ui, actions: &mut Vec<Action>) {
    let setup = session.setup();
    let spec = setup.spec();
    let defaults = setup.system.default_state(&setup.params);
    let mut values = setup.initial_state();
    let mut init = setup.init.clone();
    let mut changed = false;
    for (i, q) in spec.states.iter().enumerate() {
        let mut range = q.slider_range();
        // Centre the slider on this parameter set's default (the pulleys' hold moves with m).
        let d = defaults[i];
        if !(range.0..=range.1).contains(&d) || range.1 - range.0 > 1e3 {
            let span = if d.abs() > 0.0 { 10.0 * d.abs() } else { 10.0 };
            range = (q.range.clamp(d - span), q.range.clamp(d + span));
        }
        if quantity_slider(ui, q, &mut values[i], range, false, Some(d)) {
            init[i] = if values[i] == d { None } else { Some(values[i]) };
            changed = true;
        }
    }
    ui.label("Changing the initial state restarts the simulation.");
    if changed {
        actions.push(Action::SetInit(init));
    }
}

fn control_ui(session: &Session, ui: &mut Ui, actions: &mut Vec<Action>) {
    let setup = session.setup();
    let spec = setup.spec();
    let mut control = setup.control.clone();
    let mut changed = false;
    ui.horizontal(|ui| {
        let open = ui.radio_value(&mut control.mode, ControlMode::OpenLoop, "Open loop");
        super::widgets::track(ui, "Open loop", &open);
        let lqr = ui.radio_value(&mut control.mode, ControlMode::Lqr, "LQR");
        super::widgets::track(ui, "LQR", &lqr);
        changed |= open.changed() || lqr.changed();
    });
    match control.mode {
        ControlMode::OpenLoop => {
            let defaults = setup.system.default_input(&setup.params);
            for (i, q) in spec.inputs.iter().enumerate() {
                let mut signal = control.signals[i].unwrap_or_else(|| Signal::constant(defaults[i]));
                if signal_ui(ui, q, &mut signal, defaults[i]) {
                    control.signals[i] = Some(signal);
                    changed = true;
                }
            }
        }
        ControlMode::Lqr => {
            ui.label("u = u_eq − K (x − x_ref)");
            for (i, q) in spec.setpoints.iter().enumerate() {
                changed |= quantity_slider(
                    ui,
                    q,
                    &mut control.setpoint[i],
                    q.slider_range(),
                    false,
                    Some(q.default),
                );
            }
            ui.label("State weights Q (diagonal)");
            for (q, w) in spec.states.iter().zip(control.q.iter_mut()) {
                changed |= log_slider(ui, &format!("Q {}", q.name), w, 1e-6, 1e6);
            }
            ui.label("Input weights R (diagonal)");
            for (q, w) in spec.inputs.iter().zip(control.r.iter_mut()) {
                changed |= log_slider(ui, &format!("R {}", q.name), w, 1e-6, 1e6);
            }
            if let Some(lqr) = session.lqr() {
                for (q, row) in spec.inputs.iter().zip(&lqr.k) {
                    let gains: Vec<String> = row.iter().map(|k| format!("{k:.4}")).collect();
                    ui.label(format!("K ({}) = [{}]", q.name, gains.join(", ")));
                }
                let poles: Vec<String> = lqr.poles.iter().map(|(re, im)| pole_text(*re, *im)).collect();
                ui.label(format!("closed-loop poles: {}", poles.join(", ")));
                let open: Vec<String> = lqr.open_loop.iter().map(|(re, im)| pole_text(*re, *im)).collect();
                ui.label(RichText::new(format!("open-loop: {}", open.join(", "))).weak());
            }
        }
    }
    let mut saturate = control.u_max.is_some();
    ui.horizontal(|ui| {
        if ui.checkbox(&mut saturate, "saturate |u| ≤").changed() {
            control.u_max = saturate.then(|| spec.inputs.first().map_or(1.0, |q| q.range.max));
            changed = true;
        }
        if let Some(limit) = control.u_max.as_mut() {
            changed |= log_slider(ui, "u_max", limit, 1e-3, 1e3);
        }
    });
    if changed {
        actions.push(Action::SetControl(control));
    }
}

fn pole_text(re: f64, im: f64) -> String {
    fmt_complex(re, im, 3)
}

/// The signal generator of one input. Returns whether it changed.
fn signal_ui(ui: &mut Ui, q: &crate::dynamics::Quantity, s: &mut Signal, default: f64) -> bool {
    let mut changed = false;
    ui.horizontal(|ui| {
        egui::ComboBox::from_label(format!("{} waveform", label(q)))
            .selected_text(s.waveform.as_str())
            .show_ui(ui, |ui| {
                for &w in Waveform::ALL {
                    changed |= ui.selectable_value(&mut s.waveform, w, w.as_str()).changed();
                }
            });
    });
    let range = (q.range.min, q.range.max);
    let offset_label = crate::dynamics::Quantity { name: "offset", ..*q };
    changed |= quantity_slider(ui, &offset_label, &mut s.offset, range, false, Some(default));
    if s.waveform != Waveform::Constant {
        let amplitude_label = crate::dynamics::Quantity { name: "amplitude", ..*q };
        changed |=
            quantity_slider(ui, &amplitude_label, &mut s.amplitude, (-range.1, range.1), false, Some(0.0));
    }
    match s.waveform {
        Waveform::Sine | Waveform::Square => {
            changed |= log_slider(ui, "frequency [Hz]", &mut s.frequency, 0.01, 50.0)
        }
        Waveform::Step => {
            changed |= ui.add(egui::Slider::new(&mut s.delay, 0.0..=20.0).text("step time [s]")).changed();
        }
        Waveform::Constant => {}
    }
    changed
}

fn integrator_ui(session: &Session, ui: &mut Ui, actions: &mut Vec<Action>) {
    let mut integrator: Integrator = session.setup().integrator;
    let mut changed = false;
    ui.horizontal(|ui| {
        changed |= ui.radio_value(&mut integrator.method, Method::Rk4, "RK4 (fixed step)").changed();
        changed |= ui.radio_value(&mut integrator.method, Method::Dopri5, "Dormand–Prince 5(4)").changed();
    });
    changed |= log_slider(ui, "dt [s]", &mut integrator.dt, 1e-5, 1e-2);
    if integrator.method == Method::Dopri5 {
        changed |= log_slider(ui, "rtol", &mut integrator.rtol, 1e-12, 1e-2);
        changed |= log_slider(ui, "atol", &mut integrator.atol, 1e-14, 1e-2);
    }
    let stats = session.sim().stats();
    ui.label(format!(
        "{} steps, {} rejected; default dt {}",
        stats.steps,
        stats.rejected,
        fmt_num(session.setup().spec().default_dt)
    ));
    if changed {
        actions.push(Action::SetIntegrator(integrator));
    }
}
