//! A monkey in the app: a seeded random walk of thousands of UI actions (sliders dragged to
//! their ends, junk typed into the value boxes, system switches, control modes and
//! integrators, Reset, speed), through egui_kittest, with time passing in between. After each
//! action: no panic, a finite state or a halt that says why, plots with axes, a bounded frame.
//! A failure prints the seed and the actions to replay it
//! (`LAGRANGE_MONKEY_SEED=… cargo test --test monkey`).

// Tests unwrap freely: a failure is the report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::panic::{AssertUnwindSafe, catch_unwind};

use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::{NodeT as _, Queryable as _};
use lagrange_lab::lab::{Lab, StartOptions};
use lagrange_lab::render::Backend;
use lagrange_lab::ui::{App, PLOTS, UiState, plot_id};

/// splitmix64: small, seeded, the same everywhere.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }

    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }

    fn pick<'a, T>(&mut self, items: &'a [T]) -> Option<&'a T> {
        (!items.is_empty()).then(|| &items[self.below(items.len())])
    }
}

/// What a student types into a box.
const JUNK: &[&str] = &[
    "", "abc", "NaN", "nan", "inf", "-inf", "1e308", "-1e308", "0", "-0", "1e-320", " 5 ", "pi", "-pi",
    "1,5", "0x10", "--1", "1e", ".", "-", "1e-9", "1e9", "-1", "2", "0.5",
];

/// Buttons, tabs, radios and headers worth pressing.
const CLICKS: &[&str] = &[
    "Pulleys",
    "Pendulum",
    "Drone",
    "Robot",
    "Play",
    "Pause",
    "Step",
    "Reset",
    "Open loop",
    "LQR",
    "RK4 (fixed step)",
    "Dormand–Prince 5(4)",
    "upright",
    "hanging",
    "Parameters",
    "Initial state",
    "Control",
    "Integrator",
    "View",
    "saturate |u| ≤ u_max",
    "follow the subject",
    "reset view",
    "tau [N m] waveform",
    "V [V] waveform",
    "constant",
    "step",
    "sine",
    "square",
    "Dismiss",
    "Analysis",
    "Pole map",
    "Linear ghost",
    "run the linear model beside it",
    "Step response",
    "Equations",
    "Linear model",
];

fn harness() -> Harness<'static, App> {
    let (lab, _) = Lab::new(StartOptions::default());
    let app = App::new(lab, UiState::new(Backend::None, false));
    let mut h = Harness::builder()
        .with_size(egui::vec2(1280.0, 800.0))
        .build_ui_state(|ui, app: &mut App| app.show(ui), app);
    h.run_steps(2);
    h
}

/// One random action; returns what it did, for the replay log.
fn act(h: &mut Harness<'static, App>, rng: &mut Rng) -> String {
    match rng.below(100) {
        // A slider to an end of its track, or anywhere on it.
        0..=44 => {
            let sliders: Vec<(String, f64, f64)> = h
                .query_all_by_role(Role::Slider)
                .filter_map(|n| {
                    let a = n.accesskit_node();
                    Some((a.label()?, a.min_numeric_value()?, a.max_numeric_value()?))
                })
                .collect();
            let Some((label, lo, hi)) = rng.pick(&sliders).cloned() else { return "no slider".into() };
            let value = match rng.below(3) {
                0 => lo,
                1 => hi,
                _ => lo + (hi - lo) * rng.unit(),
            };
            if let Some(node) = h
                .query_all_by_role(Role::Slider)
                .find(|n| n.accesskit_node().label().as_deref() == Some(&label))
            {
                node.set_value_accesskit(value);
            }
            format!("slider {label:?} to {value}")
        }
        // Junk typed into a value box, then Enter.
        45..=64 => {
            let boxes: Vec<String> =
                h.query_all_by_role(Role::TextInput).filter_map(|n| n.accesskit_node().label()).collect();
            let Some(label) = rng.pick(&boxes).cloned() else { return "no box".into() };
            let text = if rng.below(3) == 0 {
                format!("{}", (rng.unit() - 0.5) * 10f64.powi(rng.below(12) as i32 - 4))
            } else {
                rng.pick(JUNK).unwrap().to_string()
            };
            let find = |h: &Harness<'static, App>| {
                h.query_all_by_role(Role::TextInput)
                    .find(|n| n.accesskit_node().label().as_deref() == Some(&label))
                    .is_some()
            };
            if find(h) {
                let node = h
                    .query_all_by_role(Role::TextInput)
                    .find(|n| n.accesskit_node().label().as_deref() == Some(&label));
                if let Some(node) = node {
                    node.focus();
                }
                h.run_steps(1);
                let node = h
                    .query_all_by_role(Role::TextInput)
                    .find(|n| n.accesskit_node().label().as_deref() == Some(&label));
                if let Some(node) = node {
                    node.set_text_value_accesskit(&text);
                }
                h.run_steps(1);
                h.key_press(egui::Key::Enter);
            }
            format!("type {text:?} into {label:?}")
        }
        // A button, tab, radio or header.
        65..=89 => {
            let label = rng.pick(CLICKS).unwrap();
            if let Some(node) = h.query_all_by_label(label).next() {
                node.click();
            }
            format!("click {label:?}")
        }
        // A key.
        90..=94 => {
            let key = *rng
                .pick(&[egui::Key::Space, egui::Key::Period, egui::Key::R, egui::Key::Num1, egui::Key::Num4])
                .unwrap();
            h.key_press(key);
            format!("key {key:?}")
        }
        // Time passes: frames of a fast machine or a slow one.
        _ => {
            let dt = *rng.pick(&[0.016, 0.05, 0.2, 0.25, 1.0]).unwrap();
            for _ in 0..3 {
                h.state_mut().lab.tick(dt);
            }
            format!("tick 3 x {dt} s")
        }
    }
}

/// What must hold after every action.
fn check(h: &Harness<'static, App>) -> Result<(), String> {
    let session = h.state().lab.session();
    let x = session.sim().state();
    if !x.iter().all(|v| v.is_finite()) && session.halted().is_none() {
        return Err(format!("non-finite state {x:?} and no halt"));
    }
    if !session.sim().t().is_finite() {
        return Err("non-finite time".into());
    }
    if let Some(h) = session.halted()
        && h.trim().is_empty()
    {
        return Err("halted without a reason".into());
    }
    for name in PLOTS {
        if let Some(memory) = egui_plot::PlotMemory::load(&h.ctx, plot_id(session, name)) {
            let b = memory.bounds();
            let (min, max) = (b.min(), b.max());
            let sane = min.iter().chain(&max).all(|v| v.is_finite()) && max[0] > min[0] && max[1] > min[1];
            if !sane {
                return Err(format!("plot '{name}' lost its axes: bounds {min:?} to {max:?}"));
            }
        }
    }
    // The 3D view keeps to its place between the panels: content wider than a side panel once
    // spread the view over the analysis panel, hiding its boxes under the picture.
    let rects = lagrange_lab::ui::widgets::rects(&h.ctx).0;
    if let Some((_, view)) = rects.iter().find(|(label, _)| label == "3D view") {
        if view.left() < 0.0 || view.right() > 1280.0 {
            return Err(format!("the 3D view {view:?} leaves the window"));
        }
        if let Some((label, r)) =
            rects.iter().find(|(label, r)| label != "3D view" && view.shrink(1.0).intersects(*r))
        {
            return Err(format!("the 3D view {view:?} covers '{label}' at {r:?}"));
        }
    }
    let json: serde_json::Value =
        serde_json::from_str(&h.state().state_json(&h.ctx)).map_err(|e| e.to_string())?;
    let frame_ms = json["frame_ms"].as_f64().unwrap_or(0.0);
    if frame_ms > 1500.0 {
        return Err(format!("a frame took {frame_ms} ms of CPU"));
    }
    Ok(())
}

fn monkey(seed: u64, actions: usize) {
    let mut h = harness();
    let mut rng = Rng(seed);
    let mut log: Vec<String> = Vec::new();
    for i in 0..actions {
        let step = catch_unwind(AssertUnwindSafe(|| {
            let t0 = std::time::Instant::now();
            let did = act(&mut h, &mut rng);
            let t1 = t0.elapsed();
            h.run_steps(1);
            let t2 = t0.elapsed();
            h.state_mut().lab.tick(0.02);
            let t3 = t0.elapsed();
            h.run_steps(1);
            let t4 = t0.elapsed();
            if std::env::var_os("LAGRANGE_MONKEY_TRACE").is_some() && t4.as_secs_f64() > 0.3 {
                eprintln!("SLOW {did}: act {t1:?} frame {t2:?} tick {t3:?} frame {t4:?}");
            }
            (did, check(&h))
        }));
        match step {
            Ok((did, Ok(()))) => {
                if std::env::var_os("LAGRANGE_MONKEY_TRACE").is_some() {
                    let scenario = h.state().lab.session().scenario().to_toml().replace('\n', " | ");
                    eprintln!("{i}: {did}\n    {scenario}");
                }
                log.push(did)
            }
            Ok((did, Err(problem))) => {
                log.push(did);
                panic!("seed {seed}, action {i}: {problem}\nactions:\n  {}", log.join("\n  "));
            }
            Err(_) => panic!("seed {seed}, action {i}: panicked\nactions:\n  {}", log.join("\n  ")),
        }
    }
    let s = h.state().lab.session();
    eprintln!("seed {seed}: {actions} actions, ended on {} at t = {} s", s.system().name(), s.sim().t());
}

#[test]
fn a_monkey_cannot_break_the_app() {
    if let Some(seed) = std::env::var("LAGRANGE_MONKEY_SEED").ok().and_then(|s| s.parse().ok()) {
        monkey(seed, 3000);
        return;
    }
    for seed in [1, 2, 3, 4] {
        monkey(seed, 1000);
    }
}
