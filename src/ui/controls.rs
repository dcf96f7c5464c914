//! The left panel. Every widget edits a copy and returns it as an action; the lab applies it
//! and, if the core rejects it, the session says why and keeps the last good value.

use egui::{CollapsingHeader, RichText, Ui};

use super::style::{ERROR_COLOR, WARNING_COLOR};
use super::widgets::{label, log_slider, number_slider, quantity_slider};
use crate::dynamics::control::{MAX_KICK, check_u_max};
use crate::dynamics::format::{fmt_complex, fmt_duration, fmt_num, fmt_short};
use crate::dynamics::spec::{check_value, check_weights};
use crate::dynamics::{
    ControlMode, Integrator, MatrixFormat, Method, QuantityKind, Signal, SystemSpec, Waveform,
};
use crate::lab::{Action, Session};

pub fn controls_ui(session: &Session, ui: &mut Ui, actions: &mut Vec<Action>) {
    let spec = session.setup().spec();
    ui.label(RichText::new(spec.description).italics());
    if let Some(e) = session.error() {
        ui.colored_label(ERROR_COLOR, format!("Not applied: {e}"));
    }
    if let Some(h) = session.halted() {
        ui.colored_label(ERROR_COLOR, format!("Stopped: {h}"));
    } else if let Some(why) = session.unstable_loop() {
        // (A halted run says it in its reason.)
        ui.colored_label(ERROR_COLOR, why);
    }
    if let Some((warning, dt)) = session.warning() {
        if session.blocked() {
            ui.colored_label(ERROR_COLOR, format!("Not running: {warning}"));
        } else if session.beyond_limit() {
            ui.colored_label(ERROR_COLOR, format!("Running beyond RK4's stability, as asked: {warning}"));
        } else {
            ui.colored_label(WARNING_COLOR, warning);
        }
        if let Some(dt) = dt {
            ui.horizontal_wrapped(|ui| {
                let integrator = Integrator { dt, ..session.setup().integrator };
                if super::widgets::button(ui, &format!("use dt = {}", fmt_duration(dt))).clicked() {
                    actions.push(Action::SetIntegrator(integrator));
                }
                if session.blocked()
                    && super::widgets::button(ui, "run anyway")
                        .on_hover_text(
                            "run RK4 beyond its stability, to see it fail: the numbers are the \
                             integrator's, not the model's",
                        )
                        .clicked()
                {
                    actions.push(Action::RunBeyondLimit);
                }
            });
        }
    }
    let mode = session.sim().mode_text();
    if !mode.is_empty() {
        ui.label(format!("mode: {mode}"));
    }
    for caveat in session.caveats() {
        ui.colored_label(WARNING_COLOR, caveat);
    }
    if let Some((stability, why)) = session.verdict() {
        ui.label(format!("equilibrium, open loop: {}", stability.describe()))
            .on_hover_text("the linearization at the setpoint's equilibrium");
        ui.label(RichText::new(why).weak());
    }
    if let Some(verdict) = session.stable_loop() {
        ui.label(verdict).on_hover_text(
            "the linearization of the loop at the setpoint's equilibrium: near it; how far from it the \
             loop still recovers (the saturation, the nonlinear model) is the region-of-attraction map's \
             question (Analysis, Phase portrait)",
        );
        // A robot on the floor is far outside what that verdict is about, and its controller
        // (for the upright body) drives on: said, lest the verdict read as the run's.
        if session.sim().is_down() {
            ui.colored_label(
                WARNING_COLOR,
                "the body is down: the verdict above is the upright loop's; the controller, designed for \
                 the body upright, keeps driving the wheel along the floor (Reset, or a start on the map)",
            );
        }
    }
    if let Some(model) = session.linear_model() {
        CollapsingHeader::new("Linear model")
            .default_open(false)
            .show(ui, |ui| linear_model_ui(session, model, ui));
    }
    // Each section's header is where the page's tests click to open or close it.
    let section = |ui: &mut Ui, name: &str, open: bool, body: &mut dyn FnMut(&mut Ui)| {
        let r = CollapsingHeader::new(name).default_open(open).show(ui, |ui| body(ui));
        super::widgets::track(ui, name, &r.header_response);
    };
    section(ui, "Parameters", true, &mut |ui| parameters_ui(session, ui, actions));
    section(ui, "Initial state", false, &mut |ui| initial_ui(session, ui, actions));
    if !spec.inputs.is_empty() {
        section(ui, "Control", true, &mut |ui| control_ui(session, ui, actions));
        let sampled = session.setup().control.sampling.is_sampled();
        section(ui, "Sampling, sensors, observer", sampled, &mut |ui| {
            super::sampling::sampling_ui(session, ui, actions)
        });
    }
    let disturbed = session.setup().control.disturbance.is_some();
    section(ui, "Disturbance", disturbed, &mut |ui| disturbance_ui(session, ui, actions));
    section(ui, "Integrator", false, &mut |ui| integrator_ui(session, ui, actions));
    CollapsingHeader::new("View").default_open(false).show(ui, |ui| {
        let mut follow = session.follow();
        if ui.checkbox(&mut follow, "follow the subject").changed() {
            actions.push(Action::SetFollow(follow));
        }
        if ui.button("reset view").clicked() {
            actions.push(Action::ResetCamera);
        }
        ui.label("drag to orbit, scroll or pinch to zoom");
        ui.label("keys: Space plays and pauses, . takes one step, R resets, 1–4 pick the system");
    });
}

fn parameters_ui(session: &Session, ui: &mut Ui, actions: &mut Vec<Action>) {
    let spec = session.setup().spec();
    let mut params = session.setup().params.clone();
    let mut changed = false;
    let now = params.clone();
    for (i, (q, v)) in spec.parameters.iter().zip(params.iter_mut()).enumerate() {
        let range = q.slider_range();
        // A typed value is checked as the run would take it, the controller's design included
        // (a feather of a body leaves LQR nothing to solve): refused beside its box.
        let check = |v: f64| {
            check_value(spec, QuantityKind::Parameter, q, v).map_err(|e| e.to_string())?;
            let mut trial = now.clone();
            trial[i] = v;
            session.sim().clone_box().set_params(&trial, &session.setup().control).map_err(|e| e.to_string())
        };
        changed |= quantity_slider(ui, q, v, range, q.is_positive_constant(), Some(q.default), &check);
    }
    // (A pendulum lengthened while it swings keeps its rate, so its energy jumps: say it.)
    ui.label(RichText::new("an edit while it runs keeps the state: positions and rates").small().weak());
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
        // Where the model allows less or more than that for these parameters (the robot's tilt
        // reaches the floor), the slider spans what it allows.
        if let Some(limits) = setup.system.state_limits(&setup.params, i) {
            range = limits;
        } else if spec.angles.contains(&i) {
            // An angle on a circle: one whole turn, about the setpoint's branch where there is
            // one (the robot hanging: 0 to 2 pi).
            let centre = spec
                .setpoints
                .iter()
                .position(|s| s.name == q.name)
                .and_then(|k| setup.control.setpoint.get(k).copied())
                .unwrap_or(0.0);
            range = (centre - std::f64::consts::PI, centre + std::f64::consts::PI);
        }
        let check = |v: f64| check_value(spec, QuantityKind::State, q, v).map_err(|e| e.to_string());
        if quantity_slider(ui, q, &mut values[i], range, false, Some(d), &check) {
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
            for (i, (slot, default)) in control.signals.iter_mut().zip(defaults).enumerate() {
                let mut signal = slot.unwrap_or_else(|| Signal::constant(default));
                if signal_ui(ui, spec, i, &mut signal, default) {
                    *slot = Some(signal);
                    changed = true;
                }
            }
        }
        ControlMode::Lqr => {
            ui.label("u = u_eq − K (x − x_ref)");
            for (i, q) in spec.setpoints.iter().enumerate() {
                let check =
                    |v: f64| check_value(spec, QuantityKind::Setpoint, q, v).map_err(|e| e.to_string());
                let range = q.level_slider_range();
                changed |=
                    quantity_slider(ui, q, &mut control.setpoint[i], range, false, Some(q.default), &check);
            }
            ui.label("State weights Q (diagonal)");
            let (q_now, r_now) = (control.q.clone(), control.r.clone());
            // A typed weight is checked by the design itself, so where it leaves no gain (a mode
            // left unweighted, weights too far apart) the reason shows under its own box, not
            // at the top of the panel.
            let designs = |q: &[f64], r: &[f64]| -> Result<(), String> {
                check_weights(spec, q, r).map_err(|e| e.to_string())?;
                let mut candidate = setup.clone();
                candidate.control.q = q.to_vec();
                candidate.control.r = r.to_vec();
                candidate.loop_gain().map(|_| ()).map_err(|e| e.to_string())
            };
            for (j, q) in spec.states.iter().enumerate() {
                let check = |v: f64| {
                    let mut weights = q_now.clone();
                    weights[j] = v;
                    designs(&weights, &r_now)
                };
                changed |= log_slider(ui, &format!("Q {}", q.name), &mut control.q[j], 1e-6, 1e6, &check);
            }
            ui.label("Input weights R (diagonal)");
            for (j, q) in spec.inputs.iter().enumerate() {
                let check = |v: f64| {
                    let mut weights = r_now.clone();
                    weights[j] = v;
                    designs(&q_now, &weights)
                };
                changed |= log_slider(ui, &format!("R {}", q.name), &mut control.r[j], 1e-6, 1e6, &check);
            }
            if let Some(lqr) = session.lqr() {
                for (q, row) in spec.inputs.iter().zip(&lqr.k) {
                    let gains: Vec<String> = row.iter().map(|k| format!("{k:.4}")).collect();
                    ui.label(format!("K ({}) = [{}]", q.name, gains.join(", ")));
                }
                copy_buttons(ui, "the design's A, B, Q, R, K and P to the clipboard", &|format| {
                    // (Designed the same way as the gain shown: it cannot fail where that did not.)
                    session.setup().loop_gain_source(format).ok()
                });
                let poles: Vec<String> = lqr.poles.iter().map(|(re, im)| pole_text(*re, *im)).collect();
                ui.label(format!("closed-loop poles: {}", poles.join(", ")));
                let open: Vec<String> =
                    session.poles().0.iter().map(|(re, im)| pole_text(*re, *im)).collect();
                ui.label(RichText::new(format!("open-loop: {}", open.join(", "))).weak());
            }
        }
    }
    let mut saturate = control.u_max.is_some();
    if ui.checkbox(&mut saturate, "saturate |u| ≤ u_max").changed() {
        control.u_max = saturate.then(|| spec.inputs.first().map_or(1.0, |q| q.range.max));
        changed = true;
    }
    // (On a line of its own: the reason a typed value was refused goes on the line below it,
    // which a row beside the checkbox would push out of the panel.)
    if let Some(limit) = control.u_max.as_mut() {
        let check = |v: f64| check_u_max(v).map_err(|e| e.to_string());
        changed |= log_slider(ui, "u_max", limit, 1e-3, 1e3, &check);
    }
    if changed {
        actions.push(Action::SetControl(Box::new(control)));
    }
}

fn pole_text(re: f64, im: f64) -> String {
    fmt_complex(re, im, 3)
}

/// The signal generator of input `input`. Returns whether it changed.
fn signal_ui(ui: &mut Ui, spec: &'static SystemSpec, input: usize, s: &mut Signal, default: f64) -> bool {
    let q = &spec.inputs[input];
    let check = |candidate: &Signal| candidate.check(spec, input).map_err(|e| e.to_string());
    signal_editor(ui, q, (q.range.min, q.range.max), s, default, &check)
}

/// A signal generator for a quantity `q` (its name and unit label the widgets) over `range`:
/// waveform, offset, amplitude, frequency, step time, seed. Each typed part is checked as the
/// signal would be with it. Returns whether it changed.
pub fn signal_editor(
    ui: &mut Ui,
    q: &crate::dynamics::Quantity,
    range: (f64, f64),
    s: &mut Signal,
    default: f64,
    check: &dyn Fn(&Signal) -> Result<(), String>,
) -> bool {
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
    // A waveform other than constant with no amplitude would do nothing: start it at a
    // twentieth of the range.
    if changed && s.waveform != Waveform::Constant && s.amplitude == 0.0 {
        s.amplitude = 0.05 * range.1.abs().max(range.0.abs());
    }
    let now = *s;
    let check_with = |set: fn(&mut Signal, f64)| {
        move |v: f64| {
            let mut candidate = now;
            set(&mut candidate, v);
            check(&candidate)
        }
    };
    let offset_label = crate::dynamics::Quantity { name: "offset", ..*q };
    let c = check_with(|s, v| s.offset = v);
    changed |= quantity_slider(ui, &offset_label, &mut s.offset, range, false, Some(default), &c);
    if s.waveform != Waveform::Constant {
        let amplitude_label = crate::dynamics::Quantity { name: "amplitude", ..*q };
        let c = check_with(|s, v| s.amplitude = v);
        let span = (-range.1, range.1);
        changed |= quantity_slider(ui, &amplitude_label, &mut s.amplitude, span, false, Some(0.0), &c);
    }
    match s.waveform {
        Waveform::Sine | Waveform::Square => {
            let c = check_with(|s, v| s.frequency = v);
            changed |= log_slider(ui, "frequency [Hz]", &mut s.frequency, 0.01, 50.0, &c);
        }
        Waveform::Noise => {
            let c = check_with(|s, v| s.frequency = v);
            changed |= log_slider(ui, "new value every 1/f, f [Hz]", &mut s.frequency, 0.1, 1000.0, &c);
            let name = format!("{} seed", q.name);
            ui.horizontal(|ui| {
                ui.label("seed");
                changed |=
                    super::widgets::whole_box(ui, &name, &mut s.seed, 0, crate::dynamics::control::MAX_SEED);
            });
            super::widgets::whole_box_refusal(ui, &name);
        }
        Waveform::Step => {
            let c = check_with(|s, v| s.delay = v);
            changed |= number_slider(ui, "step time [s]", &mut s.delay, (0.0, 20.0), false, None, None, &c);
        }
        Waveform::Constant => {}
    }
    changed
}

/// A force from outside on one coordinate, with its own signal generator: separate from the
/// control input, plotted with the inputs.
fn disturbance_ui(session: &Session, ui: &mut Ui, actions: &mut Vec<Action>) {
    let setup = session.setup();
    let system = setup.system;
    let forced = system.forced();
    let mut control = setup.control.clone();
    let mut changed = false;
    let selected = control.disturbance.map_or("none", |d| forced[d.coordinate].name);
    ui.horizontal(|ui| {
        egui::ComboBox::from_label("acts on").selected_text(selected).show_ui(ui, |ui| {
            if ui.selectable_label(control.disturbance.is_none(), "none").clicked() {
                changed |= control.disturbance.is_some();
                control.disturbance = None;
            }
            for (i, f) in forced.iter().enumerate() {
                let on = control.disturbance.is_some_and(|d| d.coordinate == i);
                if ui.selectable_label(on, format!("{} ({})", f.name, f.description)).clicked() && !on {
                    let signal = control.disturbance.map_or_else(Signal::default, |d| d.signal);
                    control.disturbance =
                        Some(crate::dynamics::control::Disturbance { coordinate: i, signal });
                    changed = true;
                }
            }
        });
    });
    if let Some(d) = control.disturbance.as_mut() {
        let f = &forced[d.coordinate];
        let span = if f.unit == "N" { 10.0 } else { 20.0 };
        let q = crate::dynamics::Quantity::new(
            "disturbance",
            f.unit,
            0.0,
            crate::dynamics::Range::closed(-span, span),
            f.description,
        );
        let coordinate = d.coordinate;
        let check = |candidate: &Signal| {
            let d = crate::dynamics::control::Disturbance { coordinate, signal: *candidate };
            d.check(system.name(), f.name).map_err(|e| e.to_string())
        };
        changed |= signal_editor(ui, &q, (-span, span), &mut d.signal, 0.0, &check);
        if let Some(now) = session.sim().disturbance_now() {
            ui.label(RichText::new(format!("now {} {}", fmt_short(now, 4), f.unit)).weak());
        }
    } else {
        ui.label(
            RichText::new("a force or torque from outside on one coordinate, beside the control input")
                .weak(),
        );
    }
    if changed {
        actions.push(Action::SetControl(Box::new(control)));
    }
    // A kick: an impulse on one coordinate, now.
    let id = ui.scope_id().with("kick");
    let (mut coordinate, mut impulse): (usize, f64) = ui.data(|d| d.get_temp(id)).unwrap_or((0, 0.0));
    coordinate = coordinate.min(forced.len().saturating_sub(1));
    if let Some(f) = forced.get(coordinate) {
        ui.horizontal_wrapped(|ui| {
            egui::ComboBox::from_label("kick on").selected_text(f.name).show_ui(ui, |ui| {
                for (i, g) in forced.iter().enumerate() {
                    ui.selectable_value(&mut coordinate, i, g.name);
                }
            });
            if impulse == 0.0 {
                impulse = if forced[coordinate].unit == "N" { 0.1 } else { 0.5 };
            }
            let check = |v: f64| {
                if v.is_finite() && v != 0.0 && v.abs() <= MAX_KICK {
                    Ok(())
                } else {
                    Err(format!(
                        "a kick's impulse must be a number other than 0 in [-{MAX_KICK}, {MAX_KICK}], got {}",
                        fmt_num(v)
                    ))
                }
            };
            super::widgets::value_box(ui, "kick impulse", &mut impulse, &check);
            ui.label(format!("{} s", forced[coordinate].unit));
            if super::widgets::button(ui, "kick").clicked() {
                actions.push(Action::Kick { coordinate, impulse });
            }
        });
        ui.data_mut(|d| d.insert_temp(id, (coordinate, impulse)));
    }
    // The kicks given are part of the setup: a restart and a link replay them.
    let kicks = &session.setup().control.kicks;
    if !kicks.is_empty() {
        let shown: Vec<String> = kicks
            .iter()
            .rev()
            .take(3)
            .filter_map(|k| {
                let f = forced.get(k.coordinate)?;
                Some(format!(
                    "{} {} s on {} at {} s",
                    fmt_short(k.impulse, 3),
                    f.unit,
                    f.name,
                    fmt_short(k.at, 4)
                ))
            })
            .collect();
        let more = if kicks.len() > 3 { format!(" and {} before", kicks.len() - 3) } else { String::new() };
        ui.horizontal_wrapped(|ui| {
            ui.label(
                RichText::new(format!(
                    "kicks (replayed on restart and in links): {}{more}",
                    shown.join("; ")
                ))
                .weak(),
            );
            if super::widgets::button(ui, "forget the kicks").clicked() {
                actions.push(Action::ClearKicks);
            }
        });
    }
}

fn integrator_ui(session: &Session, ui: &mut Ui, actions: &mut Vec<Action>) {
    let mut integrator: Integrator = session.setup().integrator;
    let mut changed = false;
    ui.horizontal_wrapped(|ui| {
        changed |= ui.radio_value(&mut integrator.method, Method::Rk4, "RK4 (fixed step)").changed();
        changed |= ui.radio_value(&mut integrator.method, Method::Dopri5, "Dormand–Prince 5(4)").changed();
    });
    let now = integrator;
    let check_with = |set: fn(&mut Integrator, f64)| {
        move |v: f64| {
            let mut candidate = now;
            set(&mut candidate, v);
            candidate.check().map_err(|e| e.to_string())
        }
    };
    changed |= log_slider(ui, "dt [s]", &mut integrator.dt, 1e-5, 1e-2, &check_with(|i, v| i.dt = v));
    if integrator.method == Method::Dopri5 {
        changed |= log_slider(ui, "rtol", &mut integrator.rtol, 1e-12, 1e-2, &check_with(|i, v| i.rtol = v));
        changed |= log_slider(ui, "atol", &mut integrator.atol, 1e-14, 1e-2, &check_with(|i, v| i.atol = v));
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

/// The linearization at the setpoint's equilibrium: `A` and `B` with named rows and columns, the
/// modes, what the inputs reach, and the matrices to copy into other tools.
fn linear_model_ui(session: &Session, model: &crate::dynamics::LinearModel, ui: &mut Ui) {
    let spec = session.setup().spec();
    let lin = &model.linearization;
    ui.label(
        RichText::new("x_dot = A x + B u, y = x (C = I, D = 0), in deviations from the equilibrium").weak(),
    );
    let matrix = |ui: &mut Ui,
                  id: &str,
                  name: &str,
                  mat: &nalgebra::DMatrix<f64>,
                  columns: &[crate::dynamics::Quantity]| {
        ui.label(name);
        egui::ScrollArea::horizontal().id_salt(id).show(ui, |ui| {
            egui::Grid::new(id).striped(true).show(ui, |ui| {
                ui.label("");
                for q in columns {
                    ui.label(RichText::new(q.name).weak());
                }
                ui.end_row();
                for (i, row_name) in lin.coordinates.iter().enumerate() {
                    ui.label(RichText::new(format!("d{}/dt", row_name.name)).weak());
                    for j in 0..mat.ncols() {
                        let v = mat[(i, j)];
                        ui.label(fmt_short(v, 4)).on_hover_text(format!("{v:?}"));
                    }
                    ui.end_row();
                }
            });
        });
    };
    matrix(ui, "linear model A", "A", &lin.a, lin.coordinates);
    if lin.b.ncols() > 0 {
        matrix(ui, "linear model B", "B", &lin.b, spec.inputs);
    }
    ui.label("modes");
    egui::Grid::new("linear model modes").striped(true).show(ui, |ui| {
        for head in ["eigenvalue", "zeta", "omega_n [rad/s]", "tau [s]"] {
            ui.label(RichText::new(head).weak());
        }
        ui.end_row();
        for mode in &model.modes {
            let l = mode.eigenvalue;
            ui.label(fmt_complex(l.re, l.im, 4));
            ui.label(mode.damping.map_or("-".into(), |z| fmt_short(z, 3)));
            ui.label(fmt_short(mode.natural_frequency, 4));
            ui.label(match mode.time_constant {
                Some(tau) => fmt_short(tau, 3),
                None if mode.grows() => "grows".into(),
                None => "none".into(),
            });
            ui.end_row();
        }
    });
    if spec.inputs.is_empty() {
        ui.label("no inputs: nothing to control");
    } else if model.uncontrollable.is_empty() {
        ui.label("controllable: the inputs reach every mode");
    } else {
        let modes: Vec<String> = model.uncontrollable.iter().map(|l| fmt_complex(l.re, l.im, 4)).collect();
        let verdict = if model.stabilizable { "stabilizable" } else { "not stabilizable" };
        ui.colored_label(
            WARNING_COLOR,
            format!("not controllable ({verdict}): the inputs cannot move the modes at {}", modes.join(", ")),
        );
    }
    copy_buttons(ui, "A, B, C, D to the clipboard", &|format| Some(model.matrices_text(spec.inputs, format)));
}

/// "copy as MATLAB NumPy LaTeX": each button puts `text` in its format on the clipboard.
fn copy_buttons(ui: &mut Ui, hover: &str, text: &dyn Fn(MatrixFormat) -> Option<String>) {
    ui.horizontal(|ui| {
        ui.label("copy as");
        for (label, format) in
            [("MATLAB", MatrixFormat::Matlab), ("NumPy", MatrixFormat::NumPy), ("LaTeX", MatrixFormat::Latex)]
        {
            if ui.button(label).on_hover_text(hover).clicked()
                && let Some(text) = text(format)
            {
                ui.ctx().copy_text(text);
            }
        }
    });
}
