//! Never a wrong answer reported as a success. A run that the fixed step cannot carry is refused
//! up front with the numbers; one that leaves its model's domain while running stops at its
//! last good state and says why; and across the declared ranges of parameters, weights and
//! steps no run returns success with a body below the ground, a non-finite value, or events
//! that chatter. The default designs keep their inputs inside the declared ranges.

// Tests unwrap freely: a failure is the report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::process::Command;

use lagrange_lab::dynamics::sim::{CHATTER_EVENTS, CHATTER_WINDOW};
use lagrange_lab::dynamics::systems::{Robot, drone, robot};
use lagrange_lab::dynamics::{ControlMode, Error, Integrator, Setup, SystemKind};
use proptest::prelude::*;

fn cli(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_lagrange-lab")).args(args).output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

#[test]
fn stiff_corners_are_refused_up_front_with_the_numbers() {
    // The drone's rotor pole -kv^2/(J R) is -25000/s at J = 2e-8; the robot with R = 3e-6
    // has a closed-loop pole near -4250/s. RK4 is stable to |lambda| dt = 2.785 on the real axis.
    for (args, pole) in [
        (&["simulate", "drone", "--set", "J=2e-8", "--control", "lqr", "--t-end", "1"][..], "-43890"),
        (&["simulate", "robot", "--control", "lqr", "--r", "3e-6", "--t-end", "1"][..], "-4249"),
    ] {
        let (code, out, err) = cli(args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(out.is_empty());
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains("fastest closed-loop pole") && err.contains(pole), "{err}");
        assert!(err.contains("RK4 needs dt <") && err.contains("dopri5"), "{err}");
    }
    // With a step below the limit, or the adaptive integrator, they run and stay sane.
    for args in [
        &["simulate", "drone", "--set", "J=2e-8", "--control", "lqr", "--t-end", "1", "--dt", "2e-5"][..],
        &[
            "simulate",
            "drone",
            "--set",
            "J=2e-8",
            "--control",
            "lqr",
            "--t-end",
            "1",
            "--integrator",
            "dopri5",
        ][..],
        &["simulate", "robot", "--control", "lqr", "--r", "3e-6", "--t-end", "1", "--dt", "2e-4"][..],
    ] {
        let (code, out, err) = cli(args);
        assert_eq!(code, 0, "{args:?}: {err}");
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        for sample in v["samples"].as_array().unwrap() {
            for x in sample["x"].as_array().unwrap() {
                assert!(x.as_f64().unwrap().abs() < 1e6, "{args:?}: {sample}");
            }
        }
        if args[1] == "drone" {
            let x_m = v["final"]["x"]["x_m"].as_f64().unwrap();
            assert!(x_m >= 0.0, "load below the ground: {x_m}");
        }
    }
}

#[test]
fn the_rk4_stability_limit_is_the_closed_form_on_the_axes() {
    use lagrange_lab::dynamics::integrate::rk4_step_limit;
    // |R(z)| = 1: z = -2.7853 on the real axis, z = i 2 sqrt(2) on the imaginary axis.
    assert!((rk4_step_limit(-1.0, 0.0) - 2.785_293_563_405_282).abs() < 1e-9);
    assert!((rk4_step_limit(0.0, 1.0) - 2.0 * 2.0_f64.sqrt()).abs() < 1e-9);
    assert!((rk4_step_limit(-100.0, 0.0) * 100.0 - 2.785_293_563_405_282).abs() < 1e-9);
    assert_eq!(rk4_step_limit(0.0, 0.0), f64::INFINITY);
    assert_eq!(rk4_step_limit(1.0, 0.0), f64::INFINITY, "a growing mode grows at any step");
}

#[test]
fn every_default_design_keeps_its_input_inside_the_declared_range() {
    for kind in SystemKind::ALL {
        let spec = kind.spec();
        for mode in [ControlMode::OpenLoop, ControlMode::Lqr] {
            if spec.inputs.is_empty() && mode == ControlMode::Lqr {
                continue;
            }
            let mut setup = Setup::new(kind);
            setup.control.mode = mode;
            let mut sim = setup.build().unwrap();
            let dt = spec.default_dt;
            let mut worst = vec![0.0_f64; spec.inputs.len()];
            for k in 1..=(10.0 / dt) as usize {
                // Each step, from the first instant on (the drone's ground start asked 280 V).
                let u = sim.input();
                for ((w, u), q) in worst.iter_mut().zip(&u).zip(spec.inputs) {
                    *w = w.max(u.abs());
                    assert!(
                        q.range.contains(*u),
                        "{} {mode}: {} = {u} at t = {}",
                        spec.name,
                        q.name,
                        sim.t()
                    );
                }
                sim.advance_to(k as f64 * dt).unwrap();
            }
            eprintln!("{} {mode}: largest |u| {worst:?}", spec.name);
        }
    }
}

#[test]
fn a_fallen_robot_lies_on_the_new_floor_when_its_length_changes() {
    let mut setup = Setup::new(SystemKind::Robot);
    let mut sim = setup.build().unwrap();
    sim.advance_to(2.0).unwrap();
    let floor = |p: &[f64]| Robot::from_params(p).floor_angle().unwrap();
    assert_eq!(sim.state()[robot::state::THETA2], floor(&setup.params));
    setup.params[4] = 0.3; // L: the floor angle moves
    sim.set_params(&setup.params, &setup.control).unwrap();
    assert_eq!(sim.state()[robot::state::THETA2], floor(&setup.params));
    assert_eq!(sim.state()[robot::state::THETA2_DOT], 0.0);
    sim.advance_to(3.0).unwrap();
    assert_eq!(sim.state()[robot::state::THETA2], floor(&setup.params), "it stays down");
}

#[test]
fn a_body_resting_on_the_ground_loses_the_velocity_the_ground_forbids() {
    // The platform on the ground, moving down: the contact holds it (no stale velocity).
    let mut setup = Setup::new(SystemKind::Drone);
    setup.params[8] = 1.0; // k [N/m]: too soft to hold the platform up
    setup.set_init("x_p", 0.0).unwrap();
    setup.set_init("x_p_dot", 0.0).unwrap();
    let sim = setup.build().unwrap();
    assert_eq!(sim.state()[drone::state::X_P_DOT], 0.0);
    assert!(sim.mode_text().contains("platform on the ground"), "{}", sim.mode_text());
}

/// Log-uniform in `[lo, hi]`.
fn log_uniform(lo: f64, hi: f64) -> impl Strategy<Value = f64> {
    (0.0..=1.0_f64).prop_map(move |s| lo * (hi / lo).powf(s))
}

/// A setup anywhere in the declared ranges: parameters over their sliders, the control mode,
/// weights over six decades, saturation or not, and RK4 at any allowed step or Dormand–Prince.
fn any_setup(kind: SystemKind) -> impl Strategy<Value = Setup> {
    let spec = kind.spec();
    let params: Vec<_> = spec
        .parameters
        .iter()
        .map(|q| {
            let (lo, hi) = q.slider_range();
            (0.0..=1.0_f64).prop_map(move |s| {
                q.range.clamp(if lo > 0.0 { lo * (hi / lo).powf(s) } else { lo + (hi - lo) * s })
            })
        })
        .collect();
    let q = prop::collection::vec(log_uniform(1e-3, 1e3), spec.states.len());
    let r = prop::collection::vec(log_uniform(1e-3, 1e3), spec.inputs.len());
    let lqr = !spec.inputs.is_empty();
    let step =
        prop_oneof![log_uniform(1e-5, 0.1).prop_map(Integrator::rk4), Just(Integrator::dopri5(1e-6, 1e-9)),];
    (params, q, r, any::<bool>(), prop::option::of(log_uniform(0.1, 50.0)), step).prop_map(
        move |(params, q, r, feedback, u_max, integrator)| {
            let mut setup = Setup::new(kind);
            setup.params = params;
            if lqr && feedback {
                setup.control.mode = ControlMode::Lqr;
                setup.control.q = q;
                setup.control.r = r;
                setup.control.u_max = u_max;
            }
            setup.integrator = integrator;
            setup
        },
    )
}

/// What the CLI would do: refuse up front (fine), stop with a reason (fine), or succeed, and
/// then the answer must be sane.
fn never_a_wrong_success(setup: Setup) -> Result<(), TestCaseError> {
    if setup.check_step().is_err() {
        return Ok(());
    }
    let Ok(mut sim) = setup.build() else { return Ok(()) };
    let t_end = 2.0;
    match sim.advance_to(t_end) {
        Err(Error::Diverged { .. }) => return Ok(()),
        Err(e) => return Err(TestCaseError::fail(format!("unexpected error {e}"))),
        Ok(()) => {}
    }
    let x = sim.state();
    prop_assert!(x.iter().all(|v| v.is_finite()), "non-finite state {x:?}");
    let chatter = CHATTER_EVENTS as f64 * (t_end / CHATTER_WINDOW + 1.0);
    prop_assert!((sim.events().len() as f64) <= chatter, "{} events", sim.events().len());
    match setup.system {
        SystemKind::Drone => {
            prop_assert!(
                x[drone::state::X_P] >= -1e-6 && x[drone::state::X_M] >= -1e-6,
                "below the ground: {x:?}"
            );
        }
        SystemKind::Robot => {
            if let Some(floor) = Robot::from_params(&setup.params).floor_angle() {
                prop_assert!(x[robot::state::THETA2].abs() <= floor + 1e-6, "through the floor: {x:?}");
            }
        }
        _ => {}
    }
    Ok(())
}

fn check(kind: SystemKind) {
    let mut config = ProptestConfig::with_cases(24);
    config.failure_persistence = None;
    proptest!(config, |(setup in any_setup(kind))| never_a_wrong_success(setup)?);
}

#[test]
fn random_pulleys_never_succeed_wrongly() {
    check(SystemKind::Pulleys);
}

#[test]
fn random_pendulums_never_succeed_wrongly() {
    check(SystemKind::Pendulum);
}

#[test]
fn random_drones_never_succeed_wrongly() {
    check(SystemKind::Drone);
}

#[test]
fn random_robots_never_succeed_wrongly() {
    check(SystemKind::Robot);
}

#[test]
fn a_pendulum_stepped_far_beyond_rk4s_limit_stops_before_its_reported_state_overflows() {
    // l = 1e-6 m: g/l = 1e7, the swing's frequency 3e3 rad/s, RK4 at 1 ms is unstable (the
    // app warns and runs it). The speed grows; the run must stop while every reported value
    // is still a number, not report an infinite rate from a finite internal state.
    // Near RK4's limit (|lambda| dt = 2.83 at l = 1.23e-6) the growth is slow and the speed
    // overflows long before the integrated state does; further out it blows up at once.
    let stopped = [1e-6, 1.1e-6, 1.15e-6, 1.18e-6, 1.2e-6, 1.25e-6].map(check_pendulum_blow_up);
    assert!(stopped[..5].iter().all(|s| *s), "the unstable ones stop: {stopped:?}");
}

/// Runs the pendulum with string length `l` for up to 200 s; whether it stopped.
fn check_pendulum_blow_up(l: f64) -> bool {
    let mut setup = Setup::new(SystemKind::Pendulum);
    setup.set_param("l", l).unwrap();
    let mut sim = setup.build().unwrap();
    let mut stopped = None;
    for k in 1..=200_000 {
        match sim.advance_to(k as f64 * 1e-3) {
            Ok(()) => {
                let x = sim.state();
                assert!(
                    x.iter().all(|v| v.is_finite()),
                    "l = {l}, t = {}: reported {x:?} without stopping",
                    sim.t()
                );
            }
            Err(e) => {
                stopped = Some(e);
                break;
            }
        }
    }
    let Some(e) = stopped else { return false };
    assert!(matches!(e, Error::Diverged { .. }), "{e}");
    assert!(sim.state().iter().all(|v| v.is_finite()), "the last good state is finite: {:?}", sim.state());
    true
}
