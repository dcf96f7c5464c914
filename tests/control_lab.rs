//! The control-design lab's numbers against independent mathematics: the linear ghost against
//! the matrix exponential of the closed loop, ghost and nonlinear run against each other (they
//! agree to second order in the start's distance, and part for a large tilt under a saturated
//! motor), step metrics against closed forms, and the LQR root locus against `lqr` itself.

// Tests unwrap freely: a failure is the report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::process::Command;

use common::expm;
use lagrange_lab::dynamics::design::{Weight, log_space, lqr_locus};
use lagrange_lab::dynamics::response::step_metrics;
use lagrange_lab::dynamics::{ControlMode, Integrator, Setup, Simulation, SystemKind};
use nalgebra::{Complex, DMatrix, DVector};

mod common;
use serde_json::Value;

/// An LQR setup started at the equilibrium plus `offset` (public states).
fn lqr_setup(kind: SystemKind, offset: &[f64]) -> Setup {
    let mut setup = Setup::new(kind);
    setup.control.mode = ControlMode::Lqr;
    let x_eq = setup.linearize().unwrap().x_eq;
    setup.init = x_eq.iter().zip(offset).map(|(x, d)| Some(x + d)).collect();
    setup
}

/// `x_eq + expm((A - B K) t) (x0 - x_eq)`.
fn expm_solution(setup: &Setup, t: f64) -> DVector<f64> {
    let (lin, design) = setup.lqr().unwrap();
    let closed = &lin.a - &lin.b * &design.k;
    let x_eq = DVector::from_vec(lin.x_eq.clone());
    let x0 = DVector::from_vec(setup.initial_state());
    &x_eq + expm(&(closed * t)) * (x0 - &x_eq)
}

#[test]
fn the_linear_model_follows_the_matrix_exponential_of_the_closed_loop() {
    let cases: [(SystemKind, &[f64]); 3] = [
        (SystemKind::Robot, &[0.01, 0.02, 0.0, -0.01]),
        (SystemKind::Drone, &[0.5, 0.001, 0.0, 0.002, 0.0]),
        (SystemKind::Pulleys, &[0.01, 0.02, 0.0, 0.0, 0.01, 0.0]),
    ];
    // With the default RK4 step from a start 1e-3 away (the error scales with the start), and
    // with Dormand–Prince at a tight tolerance from 1e-2 away.
    let integrators = [(1e-1, None), (1.0, Some(Integrator::dopri5(1e-12, 1e-14)))];
    for ((kind, offset), (scale, integrator)) in
        cases.iter().flat_map(|c| integrators.iter().map(move |i| (c, i)))
    {
        let kind = *kind;
        let offset: Vec<f64> = offset.iter().map(|d| d * scale).collect();
        let mut setup = lqr_setup(kind, &offset);
        if let Some(integrator) = integrator {
            setup.integrator = *integrator;
        }
        let mut sim = setup.build_linear().unwrap();
        for t in [0.25, 0.5, 1.0, 2.0] {
            sim.advance_to(t).unwrap();
            let exact = expm_solution(&setup, t);
            let x = sim.state();
            for (i, (got, want)) in x.iter().zip(exact.iter()).enumerate() {
                assert!(
                    (got - want).abs() <= 1e-9,
                    "{kind:?} state {i} at t = {t}: linear model {got}, expm {want}"
                );
            }
        }
    }
}

/// Largest difference of any state between the nonlinear run and the ghost over `t_end`.
fn largest_difference(setup: &Setup, t_end: f64, states: &[usize]) -> f64 {
    let mut a = setup.build().unwrap();
    let mut b = setup.build_linear().unwrap();
    let mut worst = 0.0_f64;
    for k in 1..=(t_end / 0.01) as usize {
        let t = k as f64 * 0.01;
        if a.advance_to(t).is_err() || b.advance_to(t).is_err() {
            break;
        }
        let (xa, xb) = (a.state(), b.state());
        for &i in states {
            worst = worst.max((xa[i] - xb[i]).abs());
        }
    }
    worst
}

#[test]
fn ghost_and_nonlinear_run_agree_to_second_order_and_part_for_large_tilts() {
    // Halving the start at least quarters the difference: the error of a linearization is of
    // second order. (The upright robot is symmetric, `sin` has no square term, so here it is
    // third order: an eighth.)
    let small =
        |eps: f64| largest_difference(&lqr_setup(SystemKind::Robot, &[0.0, eps, 0.0, 0.0]), 5.0, &[0, 1]);
    let (d1, d2) = (small(0.02), small(0.01));
    let ratio = d1 / d2;
    assert!(d1 < 1e-4, "difference {d1} from 0.02 rad");
    assert!((3.5..8.5).contains(&ratio), "differences {d1}, {d2}: ratio {ratio}, expected 4 to 8");
    // The drone's aerodynamics are not symmetric about hover: second order there.
    let drone =
        |eps: f64| largest_difference(&lqr_setup(SystemKind::Drone, &[0.0, 0.0, 0.0, eps, 0.0]), 3.0, &[3]);
    let ratio = drone(0.02) / drone(0.01);
    assert!((3.5..8.5).contains(&ratio), "drone: ratio {ratio}");

    // With |tau| <= 5 N m both recover from 0.3 rad, nearly together (sin 0.3 is 1.5 % below
    // 0.3); from 0.4 rad the saturated motor cannot hold either, and they part: the robot
    // falls onto the floor, the linear model (which has none) grows without bound.
    let tilted = |theta2: f64| {
        let mut setup = lqr_setup(SystemKind::Robot, &[0.0, theta2, 0.0, 0.0]);
        setup.control.u_max = Some(5.0);
        setup
    };
    let d = largest_difference(&tilted(0.3), 5.0, &[0, 1]);
    assert!(d < 0.01, "from 0.3 rad they differ by {d} rad");
    let d = largest_difference(&tilted(0.4), 5.0, &[0, 1]);
    assert!(d > 0.1, "the ghost stays within {d} rad of the nonlinear run");
    // The linear model grows until it leaves every range, and the stop says what that means
    // (not advice about the step, which would not help).
    let mut ghost = tilted(0.4).build_linear().unwrap();
    let why = ghost.advance_to(10.0).unwrap_err().to_string();
    assert!(why.starts_with("the linear model of 'robot' grew out of range"), "{why}");
    assert!(why.contains("unstable linear model") && !why.contains("smaller step"), "{why}");
}

#[test]
fn the_pendulum_ghost_is_the_linear_oscillator_of_the_bob() {
    // Bob coordinates: x'' = -(g/l) x from a small planar swing, started where the line from
    // the pivot through the bob meets the plane through the bottom (l tan theta0); theta =
    // atan(rho / l).
    let mut setup = Setup::new(SystemKind::Pendulum);
    setup.init = vec![Some(0.01), Some(0.0), Some(0.0), Some(0.0)];
    let mut sim = setup.build_linear().unwrap();
    let w = 9.81_f64.sqrt();
    for t in [0.3, 1.1, 2.0] {
        sim.advance_to(t).unwrap();
        let bob_x = 0.01_f64.tan() * (w * t).cos();
        let theta = (bob_x.abs()).atan2(1.0);
        assert!((sim.state()[0] - theta).abs() < 1e-9, "theta {} against {theta}", sim.state()[0]);
    }
}

/// First time in `[a, b]` where `f` reaches `level` from below, by bisection (`f(a) < level`).
fn bisect(f: &dyn Fn(f64) -> f64, level: f64, mut a: f64, mut b: f64) -> f64 {
    for _ in 0..100 {
        let m = 0.5 * (a + b);
        if f(m) >= level { b = m } else { a = m }
    }
    0.5 * (a + b)
}

fn samples(f: &dyn Fn(f64) -> f64, t_end: f64, dt: f64) -> Vec<(f64, f64, Vec<f64>)> {
    (0..=(t_end / dt).round() as usize).map(|k| (k as f64 * dt, f(k as f64 * dt), vec![0.0])).collect()
}

#[test]
fn step_metrics_of_a_first_order_loop_are_its_closed_forms() {
    // y = 2 + 3 (1 - exp(-t/tau)): rise tau ln 9, settling tau ln 50, no overshoot.
    let tau = 0.7;
    let y = |t: f64| 2.0 + 3.0 * (1.0 - (-t / tau).exp());
    let s = samples(&y, 10.0, 1e-3);
    let m = step_metrics(s.iter().map(|(t, y, u)| (*t, *y, u.as_slice())), 2.0, 5.0).unwrap();
    assert!((m.rise_time.unwrap() - tau * 9f64.ln()).abs() < 1e-6, "{m:?}");
    assert!((m.settling_time.unwrap() - tau * 50f64.ln()).abs() < 1e-6, "{m:?}");
    assert_eq!(m.overshoot, Some(0.0));
    // A step down is measured the same way.
    let down = |t: f64| 5.0 - 3.0 * (1.0 - (-t / tau).exp());
    let s = samples(&down, 10.0, 1e-3);
    let m = step_metrics(s.iter().map(|(t, y, u)| (*t, *y, u.as_slice())), 5.0, 2.0).unwrap();
    assert!((m.rise_time.unwrap() - tau * 9f64.ln()).abs() < 1e-6, "{m:?}");
    // Not reached by the end: null, not a number.
    let short = samples(&y, 0.5, 1e-3);
    let m = step_metrics(short.iter().map(|(t, y, u)| (*t, *y, u.as_slice())), 2.0, 5.0).unwrap();
    assert_eq!((m.rise_time, m.settling_time), (None, None));
    // A "step" of round-off (what a settled run leaves) is none; a small real one is one.
    let flat = samples(&|_| 0.0, 1.0, 1e-3);
    assert!(step_metrics(flat.iter().map(|(t, y, u)| (*t, *y, u.as_slice())), 5.351e-17, 0.0).is_none());
    assert!(step_metrics(flat.iter().map(|(t, y, u)| (*t, *y, u.as_slice())), 3.0, 3.0 + 1e-15).is_none());
    let small = |t: f64| 1e-6 * (1.0 - (-t / tau).exp());
    let s = samples(&small, 10.0, 1e-3);
    let m = step_metrics(s.iter().map(|(t, y, u)| (*t, *y, u.as_slice())), 0.0, 1e-6).unwrap();
    assert!((m.rise_time.unwrap() - tau * 9f64.ln()).abs() < 1e-6, "{m:?}");
}

#[test]
fn step_metrics_of_a_second_order_loop_match_its_closed_form() {
    // y = 1 - exp(-zeta w t) (cos(wd t) + zeta / sqrt(1 - zeta^2) sin(wd t)).
    let (zeta, w) = (0.4_f64, 3.0_f64);
    let wd = w * (1.0 - zeta * zeta).sqrt();
    let y = |t: f64| {
        1.0 - (-zeta * w * t).exp() * ((wd * t).cos() + zeta / (1.0 - zeta * zeta).sqrt() * (wd * t).sin())
    };
    let overshoot = 100.0 * (-zeta * std::f64::consts::PI / (1.0 - zeta * zeta).sqrt()).exp();
    let rise = bisect(&y, 0.9, 0.0, 1.0) - bisect(&y, 0.1, 0.0, 1.0);
    // Settling: the last time |y - 1| = 0.02, found from a fine scan backwards, then bisection.
    let outside = |t: f64| (y(t) - 1.0).abs() - 0.02;
    let mut t = 20.0;
    while outside(t) < 0.0 {
        t -= 1e-4;
    }
    let (mut a, mut b) = (t, t + 1e-4);
    for _ in 0..100 {
        let m = 0.5 * (a + b);
        if outside(m) >= 0.0 { a = m } else { b = m }
    }
    let settling = 0.5 * (a + b);
    let s = samples(&y, 20.0, 1e-3);
    let m = step_metrics(s.iter().map(|(t, y, u)| (*t, *y, u.as_slice())), 0.0, 1.0).unwrap();
    assert!((m.overshoot.unwrap() - overshoot).abs() < 1e-3, "{m:?} against {overshoot} %");
    assert!((m.rise_time.unwrap() - rise).abs() < 1e-6, "{m:?} against rise {rise}");
    assert!((m.settling_time.unwrap() - settling).abs() < 1e-6, "{m:?} against settling {settling}");
}

#[test]
fn the_response_command_measures_the_linear_loop_as_the_matrix_exponential_does() {
    let out = Command::new(env!("CARGO_BIN_EXE_lagrange-lab"))
        .args([
            "response",
            "robot",
            "--control",
            "lqr",
            "--init",
            "theta1=-1",
            "--init",
            "theta2=0",
            "--t-end",
            "20",
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["output"], "theta1");
    assert_eq!((v["initial"].as_f64(), v["target"].as_f64()), (Some(-1.0), Some(0.0)));
    let mut setup = lqr_setup(SystemKind::Robot, &[-1.0, 0.0, 0.0, 0.0]);
    setup.init[1] = Some(0.0);
    let y = |t: f64| expm_solution(&setup, t)[0];
    // theta1 rises from -1 to 0: fraction covered is y + 1.
    let rise = bisect(&|t| y(t) + 1.0, 0.9, 0.0, 20.0) - bisect(&|t| y(t) + 1.0, 0.1, 0.0, 20.0);
    let linear = &v["linear"];
    assert!((linear["rise_time"].as_f64().unwrap() - rise).abs() < 1e-5, "{linear} against rise {rise}");
    let (lin, design) = setup.lqr().unwrap();
    let _ = lin;
    let k1 = design.k[(0, 0)];
    // At t = 0 the input is -K (x0 - x_eq) = K11 (the largest it gets on this smooth approach).
    assert!((linear["peak_input"].as_f64().unwrap() - k1.abs()).abs() < 1e-9);
    // The nonlinear run from upright agrees closely (theta2 stays small).
    let nl = &v["nonlinear"];
    assert!((nl["rise_time"].as_f64().unwrap() - rise).abs() < 1e-2, "{nl}");

    // Not settled within a short horizon: null.
    let out = Command::new(env!("CARGO_BIN_EXE_lagrange-lab"))
        .args(["response", "robot", "--control", "lqr", "--init", "theta1=-1", "--t-end", "1"])
        .output()
        .unwrap();
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["linear"]["settling_time"].is_null(), "{v}");
    assert!(v["linear"]["rise_time"].is_null(), "{v}");
}

#[test]
fn the_locus_at_the_current_weight_is_the_lqr_design_and_moves_continuously() {
    let mut setup = Setup::new(SystemKind::Robot);
    setup.control.mode = ControlMode::Lqr;
    let (lin, design) = setup.lqr().unwrap();
    let weight = Weight::parse(setup.spec(), "q2").unwrap();
    let current = weight.get(&setup.control).unwrap();
    let here = lqr_locus(&lin, &setup.control, weight, &[current]);
    assert_eq!(here[0].closed_loop, design.closed_loop, "same design, same bits");

    // Four decades around the current value, densely: neighbouring points are close.
    let values = log_space(current / 100.0, current * 100.0, 400);
    let locus = lqr_locus(&lin, &setup.control, weight, &values);
    assert_eq!(locus.len(), 400);
    let scale = locus.iter().flat_map(|p| p.closed_loop.iter().map(|l| l.re.hypot(l.im))).fold(0.0, f64::max);
    for pair in locus.windows(2) {
        for l in &pair[1].closed_loop {
            let nearest = pair[0]
                .closed_loop
                .iter()
                .map(|m| (l - m).re.hypot((l - m).im))
                .fold(f64::INFINITY, f64::min);
            assert!(
                nearest < 0.05 * scale,
                "a jump of {nearest} between {} and {}",
                pair[0].value,
                pair[1].value
            );
        }
    }
    // Every point is a stabilizing design.
    assert!(locus.iter().all(|p| p.closed_loop.iter().all(|l: &Complex<f64>| l.re < 0.0)));
    let _ = DMatrix::<f64>::zeros(1, 1);
}

#[test]
fn the_lqr_command_prints_the_locus_and_the_closed_loop_modes() {
    let out = Command::new(env!("CARGO_BIN_EXE_lagrange-lab"))
        .args(["lqr", "robot", "--locus", "r1=0.01:100:5"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let locus = v["locus"].as_array().unwrap();
    let values: Vec<f64> = locus.iter().map(|p| p["value"].as_f64().unwrap()).collect();
    assert_eq!(values.len(), 5);
    assert_eq!((values[0], values[4]), (0.01, 100.0));
    assert!((values[2] - 1.0).abs() < 1e-12);
    // At r1 = 1 (the default) the locus point is the design printed beside it.
    let mid: Vec<f64> = locus[2]["closed_loop_eigenvalues"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| l["re"].as_f64().unwrap())
        .collect();
    let design: Vec<f64> =
        v["closed_loop_eigenvalues"].as_array().unwrap().iter().map(|l| l["re"].as_f64().unwrap()).collect();
    for (a, b) in mid.iter().zip(&design) {
        assert!((a - b).abs() < 1e-9 * b.abs().max(1.0), "{a} against {b}");
    }
    let modes = v["closed_loop_modes"].as_array().unwrap();
    assert_eq!(modes.len(), 4);
    for m in modes {
        let (re, im) = (m["re"].as_f64().unwrap(), m["im"].as_f64().unwrap());
        let wn = m["natural_frequency"].as_f64().unwrap();
        assert!((wn - re.hypot(im)).abs() < 1e-12);
        assert!((m["damping_ratio"].as_f64().unwrap() + re / wn).abs() < 1e-12);
        assert!((m["time_constant"].as_f64().unwrap() + 1.0 / re).abs() < 1e-12);
    }
}

#[test]
fn the_simulate_command_runs_the_linear_model() {
    let args =
        ["simulate", "robot", "--control", "lqr", "--init", "theta2=0.01", "--t-end", "1", "--every", "0.5"];
    let run = |extra: &[&str]| -> Value {
        let out = Command::new(env!("CARGO_BIN_EXE_lagrange-lab")).args(args).args(extra).output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        serde_json::from_slice(&out.stdout).unwrap()
    };
    let linear = run(&["--model", "linear"]);
    assert_eq!(linear["model"], "linear");
    let setup = lqr_setup(SystemKind::Robot, &[0.0, 0.01, 0.0, 0.0]);
    let exact = expm_solution(&setup, 1.0);
    let last = linear["samples"].as_array().unwrap().last().unwrap()["x"].as_array().unwrap().clone();
    for (got, want) in last.iter().zip(exact.iter()) {
        assert!((got.as_f64().unwrap() - want).abs() < 1e-9);
    }
    assert_eq!(run(&[])["model"], "nonlinear");
    let out = Command::new(env!("CARGO_BIN_EXE_lagrange-lab"))
        .args(args)
        .args(["--model", "affine"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn a_simulation_object_of_the_linear_model_survives_edits() {
    // Re-linearizing at a new setpoint carries the state on (no jump), and the run goes on.
    let setup = lqr_setup(SystemKind::Robot, &[0.0, 0.05, 0.0, 0.0]);
    let mut sim: Box<dyn Simulation> = setup.build_linear().unwrap();
    sim.advance_to(0.5).unwrap();
    let before = sim.state();
    let mut control = setup.control.clone();
    control.setpoint[0] = 1.0;
    sim.set_control(&control).unwrap();
    assert_eq!(sim.state(), before);
    sim.advance_to(10.0).unwrap();
    assert!((sim.state()[0] - 1.0).abs() < 0.05, "the ghost goes to the new setpoint: {:?}", sim.state());
    let mut params = setup.params.clone();
    params[0] *= 1.5;
    sim.set_params(&params, &control).unwrap();
    assert_eq!(sim.params(), params);
}

/// The advice "saturate |u| <= bound" holds an input within its range only where the
/// range is symmetric (the saturation is): every declared input range is.
#[test]
fn input_excess_keeps_the_furthest_and_its_advice_fits_every_input_range() {
    for kind in SystemKind::ALL {
        for q in kind.spec().inputs {
            assert_eq!(q.range.min, -q.range.max, "{} {}", kind.name(), q.name);
        }
    }
    let spec = SystemKind::Drone.spec();
    let mut excess = lagrange_lab::dynamics::control::InputExcess::default();
    excess.note(spec, 0.0, &[49.0]);
    assert!(!excess.is_some(), "within the range");
    excess.note(spec, 0.5, &[-80.0]);
    excess.note(spec, 1.0, &[70.0]);
    excess.note(spec, 1.5, &[f64::NAN]);
    let text = excess.describe(spec, None, true).unwrap();
    assert!(text.contains("reached -80 V at t = 0.5 s") && text.contains("saturate |u| <= 50"), "{text}");
    assert!(text.starts_with("the controller's V"), "{text}");
    // In open loop no controller asked for it: the signal did.
    let text = excess.describe(spec, None, false).unwrap();
    assert!(text.starts_with("the open-loop V reached -80 V"), "{text}");
}
