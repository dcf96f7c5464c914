//! A body on a circle: the robot's tilt where no floor stops it (`r >= L`). Its equations take
//! the tilt only through `sin` and `cos`, so a start and the same start a whole turn away are one
//! configuration, and the loop must treat them alike: the controller's error, the observer's
//! linear model and its readings, the map's tolerance and its settle zone take the short way
//! round. Checked against that periodicity and against the mirror symmetry of the equations,
//! not against earlier output.

// Tests unwrap freely: a failure is the report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::f64::consts::{PI, TAU};
use std::process::Command;

use lagrange_lab::dynamics::{ControlMode, ObserverKind, Setup, SystemKind};
use serde_json::Value;

/// The robot with `r = 0.5 m >= L = 0.4 m` (the body swings under the axle) under LQR, |tau| <=
/// `u_max`, about the equilibrium `theta2 = setpoint` (0 upright, pi hanging).
fn swinging(setpoint: f64, u_max: f64) -> Setup {
    let mut s = Setup::new(SystemKind::Robot);
    s.set_param("r", 0.5).unwrap();
    s.set_setpoint("theta2", setpoint).unwrap();
    s.control.mode = ControlMode::Lqr;
    s.control.u_max = Some(u_max);
    s
}

/// The public state every 10 ms for `t_end` seconds from tilt `theta2` and rate `rate`.
fn run(setup: &Setup, theta2: f64, rate: f64, t_end: f64) -> Vec<Vec<f64>> {
    let mut s = setup.clone();
    s.set_init("theta2", theta2).unwrap();
    s.set_init("theta2_dot", rate).unwrap();
    let mut sim = s.build().unwrap();
    (1..=(t_end * 100.0) as usize)
        .map(|k| {
            sim.advance_to(k as f64 * 0.01).unwrap();
            sim.state()
        })
        .collect()
}

/// The largest difference between two runs, the first taken `turns` whole turns of the tilt
/// back.
fn apart(a: &[Vec<f64>], b: &[Vec<f64>], turns: f64) -> f64 {
    a.iter()
        .zip(b)
        .flat_map(|(x, y)| {
            let mut x = x.clone();
            x[1] -= turns * TAU;
            x.into_iter().zip(y.clone()).map(|(p, q)| (p - q).abs())
        })
        .fold(0.0, f64::max)
}

#[test]
fn a_start_a_turn_away_is_the_same_motion() {
    // Hanging: 0.3 rad past pi, written once as pi + 0.3 and once as -pi + 0.3. Before the
    // error wrapped, the second one's error was -2 pi + 0.3 and the motor drove it round the
    // long way. The starts differ by rounding only, and the loop is stable.
    let hanging = swinging(PI, 5.0);
    let d = apart(&run(&hanging, PI + 0.3, 0.0, 10.0), &run(&hanging, -PI + 0.3, 0.0, 10.0), 1.0);
    assert!(d < 1e-9, "hanging: {d}");
    // Upright, a start a turn before it.
    let upright = swinging(0.0, 5.0);
    let d = apart(&run(&upright, TAU - 0.1, 0.5, 5.0), &run(&upright, -0.1, 0.5, 5.0), 1.0);
    assert!(d < 1e-9, "upright: {d}");
    // Sampled at 100 Hz with a Kalman observer reading the two angles. The filter starts at the
    // equilibrium, a turn from the second start: its linear model and its readings take the
    // copy nearest its estimate.
    let mut observed = swinging(PI, 5.0);
    let sampling = &mut observed.control.sampling;
    sampling.sample_rate = Some(100.0);
    sampling.measure = vec![true, true, false, false];
    sampling.observer = ObserverKind::Kalman;
    let d = apart(&run(&observed, PI + 0.3, 0.0, 10.0), &run(&observed, -PI + 0.3, 0.0, 10.0), 1.0);
    assert!(d < 1e-9, "hanging, observed: {d}");
    observed.control.sampling.observer = ObserverKind::KalmanContinuous;
    let d = apart(&run(&observed, PI + 0.3, 0.0, 10.0), &run(&observed, -PI + 0.3, 0.0, 10.0), 1.0);
    assert!(d < 1e-9, "hanging, continuous observer: {d}");
}

/// `lagrange-lab roa ARGS` (split at white space), its JSON.
fn roa(args: &str) -> Value {
    let out = Command::new(env!("CARGO_BIN_EXE_lagrange-lab"))
        .arg("roa")
        .args(args.split_whitespace())
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn a_body_that_swung_round_and_came_to_rest_upright_is_recovered() {
    // Upright, |tau| <= 8 N m, a push of 8 rad/s: the body goes over once and the loop
    // catches it a turn on. The scalar core's run, checked here against the whole turn.
    let upright = swinging(0.0, 8.0);
    let path = run(&upright, 0.0, 8.0, 20.0);
    let end = path.last().unwrap();
    assert!((end[1] - TAU).abs() < 1e-3 && end[3].abs() < 1e-3, "it should rest a turn on: {end:?}");
    // The map's one cell there: recovered, as the body is upright (before, it was 2 pi from
    // the equilibrium and "not settled").
    let v =
        roa("robot --set r=0.5 --control lqr --u-max 8 --x theta2=0:0:1 --y theta2_dot=8:8:1 --horizon 20 \
         --tol theta2=0.01 --tol theta2_dot=0.01 --format json");
    assert_eq!(v["outcome"][0][0], "recovered", "{v}");
}

#[test]
fn a_map_past_pi_is_symmetric_about_the_hanging_equilibrium() {
    // The map spans a whole turn about hanging (before, starts past pi were refused). The
    // equations are symmetric under (theta1, theta2 - pi, rates) -> their negatives, and the
    // starts have theta1 = 0: the outcome at (pi + a, w) is the outcome at (pi - a, -w).
    let v = roa(&format!(
        "robot --set r=0.5 --setpoint theta2=pi --control lqr --u-max 5 --x theta2={}:{}:17 \
         --y theta2_dot=-30:30:9 --tol theta2=0.01 --tol theta2_dot=0.01 --format json",
        PI - PI,
        PI + PI
    ));
    let outcome = v["outcome"].as_array().unwrap();
    assert_eq!(outcome.len(), 9);
    let cell = |row: usize, col: usize| outcome[row][col].as_str().unwrap().to_string();
    for row in 0..9 {
        for col in 0..17 {
            assert_eq!(cell(row, col), cell(8 - row, 16 - col), "cell ({row}, {col}) against its mirror");
        }
    }
    // Recovered starts on both sides of pi, and both copies of hanging's neighbours at rest.
    let recovered =
        |row: usize, cols: std::ops::Range<usize>| cols.filter(|&c| cell(row, c) == "recovered").count();
    assert!(recovered(4, 9..17) > 0 && recovered(4, 0..8) > 0, "{v}");
    assert_eq!(cell(4, 0), "recovered", "balanced upright at rest falls and hangs: {v}");
}
