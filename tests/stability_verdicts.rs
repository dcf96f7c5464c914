//! Every system's default equilibrium gets the verdict its physics says, with the reason: the
//! energy minimum of the hanging pendulum is stable (its `(theta, phi)` chart is singular there,
//! so it is linearized in the bob's horizontal coordinates); free rotations and free altitudes
//! drift (a Jordan block at 0); the upright robot falls (a positive eigenvalue).

// Tests unwrap freely: a failure is the report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::process::Command;

use serde_json::Value;

fn cli(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_lagrange-lab")).args(args).output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

fn linearize(args: &[&str]) -> Value {
    let mut all = vec!["linearize"];
    all.extend(args);
    let (code, out, err) = cli(&all);
    assert_eq!(code, 0, "{args:?}: {err}");
    serde_json::from_str(&out).unwrap()
}

#[test]
fn each_default_equilibrium_gets_its_verdict_and_reason() {
    let cases: &[(&[&str], &str, &[&str])] = &[
        // The whole chain can turn at constant rate: a double zero with one eigenvector.
        (&["pulleys"], "unstable", &["Jordan block", "0"]),
        // Two undamped oscillations of the bob, at sqrt(g / l) = 3.1321 rad/s.
        (&["pendulum"], "marginally stable", &["imaginary axis", "3.1321"]),
        // Altitude is free and nothing damps a common vertical velocity.
        (&["drone"], "unstable", &["Jordan block"]),
        (&["robot"], "unstable", &["positive real part"]),
        // Hanging below the axle (r >= L): the wheel angle is free but its rate is damped.
        (&["robot", "--setpoint", "theta2=pi", "--set", "r=0.5"], "marginally stable", &["imaginary axis"]),
    ];
    for (args, verdict, reasons) in cases {
        let v = linearize(args);
        assert_eq!(v["stability"], *verdict, "{args:?}: {v}");
        let reason = v["stability_reason"].as_str().unwrap();
        for r in *reasons {
            assert!(reason.contains(r), "{args:?}: {reason:?} does not mention {r:?}");
        }
        assert_eq!(v["stable"], false, "{args:?}: only asymptotic stability is 'stable'");
    }
}

#[test]
fn the_pendulum_is_linearized_in_the_bob_horizontal_coordinates() {
    let v = linearize(&["pendulum"]);
    assert_eq!(v["state_names"], serde_json::json!(["bob_x", "bob_y", "bob_x_dot", "bob_y_dot"]));
    let g_over_l: f64 = 9.81;
    assert_eq!(v["A"][2], serde_json::json!([-g_over_l, 0.0, 0.0, 0.0]));
    assert_eq!(v["A"][3], serde_json::json!([0.0, -g_over_l, 0.0, 0.0]));
    let omega = g_over_l.sqrt();
    for l in v["eigenvalues"].as_array().unwrap() {
        assert!(l["re"].as_f64().unwrap().abs() < 1e-12, "{l}");
        assert!((l["im"].as_f64().unwrap().abs() - omega).abs() < 1e-12, "{l}");
    }
}

#[test]
fn a_closed_loop_design_is_asymptotically_stable_and_says_how_fast() {
    let (code, out, err) = cli(&["lqr", "robot"]);
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    // The open-loop verdict is the plant's; the closed-loop poles all decay.
    assert_eq!(v["stability"], "unstable");
    assert!(v["closed_loop_eigenvalues"].as_array().unwrap().iter().all(|l| l["re"].as_f64().unwrap() < 0.0));
}

#[test]
fn the_hanging_robot_is_refused_where_the_body_would_be_inside_the_floor() {
    for command in ["equilibrium", "linearize", "lqr"] {
        let (code, out, err) = cli(&[command, "robot", "--setpoint", "theta2=pi"]);
        assert_eq!(code, 2, "{command}: {err}");
        assert!(out.is_empty());
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains("inside the floor") && err.contains("r >= L"), "{err}");
    }
    // With r >= L it hangs under the axle.
    let (code, out, err) = cli(&["equilibrium", "robot", "--setpoint", "theta2=pi", "--set", "r=0.5"]);
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["x_eq"]["theta2"], std::f64::consts::PI);
    assert_eq!(v["u_eq"]["tau"], 0.0);
}
