//! The controller as a real one runs: sample rate and delay, the gain design, what is measured
//! and how well, the Kalman observer, and the parameters the design was made on. Every widget
//! edits a copy of the control configuration and returns it as one action; the core checks it
//! (an unobservable choice is refused with the mode it cannot see, shown here and at the top).

use egui::{RichText, Ui};

use super::style::{ERROR_COLOR, WARNING_COLOR};
use super::widgets::{log_slider, number_slider, track, whole_box, whole_box_refusal};
use crate::dynamics::design::{MAX_COUNTS, MAX_DELAY, MAX_SEED};
use crate::dynamics::digital::SENSOR_RATE;
use crate::dynamics::format::{fmt_complex, fmt_num};
use crate::dynamics::{ControlMode, Error, Field, GainDesign, ObserverKind};
use crate::lab::{Action, Session};

/// Why the loop `sampling` cannot run `setup`'s controller, in the panel's words, if it cannot:
/// `observer_chosen` where the choice of what the controller sees just changed, else what is
/// measured. With the second, whether a Kalman estimate would make it run.
fn loop_refusal(
    setup: &crate::dynamics::Setup,
    sampling: &crate::dynamics::LoopConfig,
    observer_chosen: bool,
) -> Option<(String, bool)> {
    let spec = setup.spec();
    if sampling.observer == ObserverKind::None && sampling.measured().len() < spec.states.len() {
        let names: Vec<&str> = sampling.measured().iter().map(|&i| spec.states[i].name).collect();
        let which =
            if names.is_empty() { "nothing".to_string() } else { format!("only {}", names.join(", ")) };
        return Some(if observer_chosen {
            (
                format!(
                    "the controller sees the measurement alone only where every state is measured (now \
                     {which}): tick the others under Sensors first, or keep an estimate"
                ),
                false,
            )
        } else {
            (
                format!(
                    "measuring {which}, the controller needs an observer to estimate the rest: choose \
                     \"a Kalman estimate\" under \"the controller sees\" below"
                ),
                true,
            )
        });
    }
    let mut candidate = setup.clone();
    candidate.control.sampling = sampling.clone();
    candidate.build().err().map(|e| (e.to_string(), false))
}

/// Where a refusal of the choice of what the controller sees is shown (the others are under the
/// row of their state).
const OBSERVER_ROW: usize = usize::MAX;

/// The check a typed sample rate must pass: the core's, named as the slider names it (the
/// core's neutral spelling is the scenario key, `sample_rate`).
fn check_rate(v: f64) -> Result<(), String> {
    if v.is_finite() && v > 0.0 && v <= 1e5 {
        Ok(())
    } else {
        Err(format!("the sample rate must be in (0, 100000] Hz, got {}", fmt_num(v)))
    }
}

pub fn sampling_ui(session: &Session, ui: &mut Ui, actions: &mut Vec<Action>) {
    let setup = session.setup();
    let spec = setup.spec();
    let mut control = setup.control.clone();
    let lqr = control.mode == ControlMode::Lqr;
    let mut changed = false;
    let s = &mut control.sampling;

    let mut sampled = s.sample_rate.is_some();
    let response = ui.checkbox(&mut sampled, "sampled controller (zero-order hold)");
    track(ui, "sampled controller", &response);
    if response.changed() {
        s.sample_rate = sampled.then_some(100.0);
        if !sampled {
            // What only a sampled controller has.
            s.gain_design = GainDesign::Continuous;
            s.delay = 0;
        }
        changed = true;
    }
    if let Some(rate) = s.sample_rate.as_mut() {
        changed |= log_slider(ui, "sample rate [Hz]", rate, 1.0, 1e4, &check_rate);
        let period = 1.0 / *rate;
        ui.horizontal(|ui| {
            ui.label("delay");
            changed |= whole_box(ui, "delay", &mut s.delay, 0, MAX_DELAY);
            ui.label(if s.delay == 1 { "sample" } else { "samples" });
            ui.label(RichText::new(format!("= {} ms", fmt_num(1e3 * period * f64::from(s.delay)))).weak());
        });
        whole_box_refusal(ui, "delay");
        if lqr {
            ui.horizontal_wrapped(|ui| {
                ui.label("gain");
                let c = ui.radio_value(&mut s.gain_design, GainDesign::Continuous, "continuous design");
                track(ui, "continuous design", &c);
                let d = ui.radio_value(&mut s.gain_design, GainDesign::Discrete, "discrete (DARE)");
                track(ui, "discrete design", &d);
                changed |= c.changed() || d.changed();
            });
        }
    } else if s.is_sampled() {
        ui.label(RichText::new(format!("the sensor samples at {} Hz", fmt_num(SENSOR_RATE))).weak());
    }

    ui.label("Sensors: measured states, noise σ, encoder counts per turn");
    // Why the last tick or untick of a measured state was refused, and which (or the choice of
    // what the controller sees, `OBSERVER_ROW`): shown under its row (at the top of the panel it
    // was out of view, and moved the panel under the pointer). With whether a Kalman estimate
    // would take the untick.
    let refusal_id = egui::Id::unique(("measure refusal", spec.name));
    let mut refusal: Option<(usize, String, bool)> = ui.data(|d| d.get_temp(refusal_id)).flatten();
    for (i, q) in spec.states.iter().enumerate() {
        ui.horizontal(|ui| {
            let before = (s.noise[i], s.counts[i]);
            let response = ui.checkbox(&mut s.measure[i], q.name);
            track(ui, &format!("measure {}", q.name), &response);
            if response.changed() {
                if !s.measure[i] {
                    s.noise[i] = 0.0;
                    s.counts[i] = 0;
                }
                match loop_refusal(setup, s, false) {
                    Some((why, kalman_would)) => {
                        // Refused: the box and its noise stay as they were.
                        s.measure[i] = !s.measure[i];
                        (s.noise[i], s.counts[i]) = before;
                        refusal = Some((i, why, kalman_would && s.measure[i]));
                    }
                    None => {
                        refusal = None;
                        changed = true;
                    }
                }
            }
            if q.unit == "rad" && s.measure[i] {
                changed |= whole_box(ui, &format!("counts {}", q.name), &mut s.counts[i], 0, MAX_COUNTS);
                ui.label(RichText::new(if s.counts[i] == 0 { "counts (0: exact)" } else { "counts" }).weak());
            }
        });
        whole_box_refusal(ui, &format!("counts {}", q.name));
        if let Some((_, why, kalman_would)) = refusal.clone().filter(|(at, _, _)| *at == i) {
            ui.colored_label(ERROR_COLOR, format!("Not applied: {why}"));
            // What was meant, in one click: the untick with the estimate it needs.
            if kalman_would
                && super::widgets::button(ui, &format!("unmeasure {} with a Kalman estimate", q.name))
                    .clicked()
            {
                let mut wanted = s.clone();
                (wanted.measure[i], wanted.noise[i], wanted.counts[i]) = (false, 0.0, 0);
                wanted.observer = ObserverKind::Kalman;
                match loop_refusal(setup, &wanted, false) {
                    Some((why, _)) => refusal = Some((i, why, false)),
                    None => {
                        *s = wanted;
                        refusal = None;
                        changed = true;
                    }
                }
            }
        }
        if s.measure[i] {
            let hi = 0.05 * q.slider_range().1.abs().max(q.slider_range().0.abs()).max(1e-3);
            let bound = 10.0 * q.range.max.abs().max(q.range.min.abs()).min(1e6);
            let check = move |v: f64| {
                if v.is_finite() && (0.0..=bound).contains(&v) {
                    Ok(())
                } else {
                    Err(Error::setting(
                        Field::Noise { state: q.name },
                        format!("in [0, {bound}] {}", q.unit),
                        v,
                    )
                    .to_string())
                }
            };
            let text = format!("σ {} [{}]", q.name, q.unit);
            changed |= number_slider(ui, &text, &mut s.noise[i], (0.0, hi), false, Some(0.0), None, &check);
        }
    }
    if s.noise.iter().any(|v| *v > 0.0) {
        ui.horizontal(|ui| {
            ui.label("noise seed");
            changed |= whole_box(ui, "noise seed", &mut s.seed, 0, MAX_SEED);
        });
        whole_box_refusal(ui, "noise seed");
    }

    ui.horizontal_wrapped(|ui| {
        ui.label("the controller sees");
        let none = ui.radio_value(&mut s.observer, ObserverKind::None, "the measurement");
        track(ui, "no observer", &none);
        let kalman = ui.radio_value(&mut s.observer, ObserverKind::Kalman, "a Kalman estimate");
        track(ui, "Kalman observer", &kalman);
        let continuous =
            ui.radio_value(&mut s.observer, ObserverKind::KalmanContinuous, "a continuous Kalman estimate");
        track(ui, "continuous Kalman observer", &continuous);
        if none.changed() || kalman.changed() || continuous.changed() {
            // (A new choice makes the last refusal history, or is refused itself.)
            refusal = None;
            match loop_refusal(setup, s, true) {
                Some((why, _)) => {
                    s.observer = setup.control.sampling.observer;
                    refusal = Some((OBSERVER_ROW, why, false));
                }
                None => changed = true,
            }
        }
    });
    if let Some((_, why, _)) = refusal.as_ref().filter(|(at, _, _)| *at == OBSERVER_ROW) {
        ui.colored_label(ERROR_COLOR, format!("Not applied: {why}"));
    }
    ui.data_mut(|d| d.insert_temp(refusal_id, refusal));
    if s.observer != ObserverKind::None {
        // One weight for every state and one for every measurement (a scenario may hold more).
        let units = match s.observer {
            ObserverKind::KalmanContinuous => "spectral densities, per second",
            _ => "covariances per sample",
        };
        ui.label(RichText::new(format!("w: process noise per state, v: measurement noise ({units})")).weak());
        let check = |v: f64| {
            if v.is_finite() && v > 0.0 && v <= 1e6 { Ok(()) } else { Err("in (0, 1e6]".to_string()) }
        };
        // The sliders for all states show the first one's value; the weights per state differ
        // once one of them is set on its own.
        let mut w = s.w.first().copied().unwrap_or(1e-6);
        if log_slider(ui, "Kalman w", &mut w, 1e-12, 1.0, &check) {
            s.w.fill(w);
            changed = true;
        }
        let measured = s.measured();
        let mut v = measured.first().map_or(1e-6, |&i| s.v[i]);
        if log_slider(ui, "Kalman v", &mut v, 1e-12, 1.0, &check) {
            s.v.fill(v);
            changed = true;
        }
        let differ = s.w.iter().any(|x| *x != w) || measured.iter().any(|&i| s.v[i] != v);
        egui::CollapsingHeader::new("w and v per state").default_open(differ).show(ui, |ui| {
            for (i, q) in spec.states.iter().enumerate() {
                changed |= log_slider(ui, &format!("w {}", q.name), &mut s.w[i], 1e-12, 1.0, &check);
            }
            for &i in &measured {
                let name = spec.states[i].name;
                changed |= log_slider(ui, &format!("v {name}"), &mut s.v[i], 1e-12, 1.0, &check);
            }
        });
        match setup.loop_observer() {
            Ok((_, kalman, period)) => {
                let poles: Vec<String> =
                    kalman.eigenvalues.iter().map(|l| fmt_complex(l.re, l.im, 3)).collect();
                let plane = if period.is_some() { "z" } else { "s" };
                ui.label(format!("estimator poles ({plane}): {}", poles.join(", ")));
                if !kalman.observable {
                    ui.colored_label(WARNING_COLOR, "not every mode is observable (the hidden ones decay)");
                }
                ui.label(
                    RichText::new("the estimate is drawn orange in the view, dotted in the plots").weak(),
                );
            }
            Err(e) => {
                ui.colored_label(ERROR_COLOR, e.to_string());
            }
        }
    }

    if lqr {
        ui.horizontal_wrapped(|ui| {
            ui.label("design on");
            let mut frozen = s.design_params.is_some();
            let current = ui.radio_value(&mut frozen, false, "the plant's parameters");
            track(ui, "design on current", &current);
            let nominal = ui.radio_value(&mut frozen, true, "a frozen copy");
            track(ui, "design on frozen copy", &nominal);
            if current.changed() || nominal.changed() {
                s.design_params = frozen.then(|| setup.params.clone());
                changed = true;
            }
        });
        if let Some(p) = &s.design_params {
            let differ: Vec<String> = spec
                .parameters
                .iter()
                .zip(p.iter().zip(&setup.params))
                .filter(|(_, (a, b))| a != b)
                .map(|(q, (a, b))| format!("{} {} (plant {})", q.name, fmt_num(*a), fmt_num(*b)))
                .collect();
            if differ.is_empty() {
                ui.label(
                    RichText::new("frozen; now drag a parameter: the plant changes, the design does not")
                        .weak(),
                );
            } else {
                ui.colored_label(
                    WARNING_COLOR,
                    format!("plant differs from the design: {}", differ.join(", ")),
                );
            }
            if super::widgets::button(ui, "freeze the current parameters").clicked() {
                s.design_params = Some(setup.params.clone());
                changed = true;
            }
        }
    }
    if changed {
        actions.push(Action::SetControl(Box::new(control)));
    }
}
