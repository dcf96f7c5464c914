//! The CLI contract, run as a user runs it: the real binary, its stdout, stderr and exit code.

// Tests unwrap freely: a failure is the report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::process::Command;

use serde_json::Value;

fn run(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_lagrange-lab")).args(args).output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

fn json(args: &[&str]) -> Value {
    let (code, out, err) = run(args);
    assert_eq!(code, 0, "{args:?} failed: {err}");
    serde_json::from_str(&out).unwrap()
}

/// Bad input: exit 2, one line on stderr that contains `needle`, no panic.
fn rejects(args: &[&str], needle: &str) {
    let (code, out, err) = run(args);
    assert_eq!(code, 2, "{args:?}: exit {code}, stderr {err}");
    assert!(out.is_empty(), "{args:?} printed to stdout: {out}");
    assert_eq!(err.lines().count(), 1, "{args:?}: stderr is not one line: {err}");
    assert!(err.contains(needle), "{args:?}: {err:?} does not mention {needle:?}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn systems_json_is_the_declaration() {
    let v = json(&["systems", "--format", "json"]);
    let names: Vec<_> = v.as_array().unwrap().iter().map(|s| s["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["pulleys", "pendulum", "drone", "robot"]);
    let drone = &v[2];
    let states: Vec<_> =
        drone["states"].as_array().unwrap().iter().map(|s| s["name"].as_str().unwrap()).collect();
    assert_eq!(states, ["omega", "x_p", "x_p_dot", "x_m", "x_m_dot"]);
    let m = drone["parameters"].as_array().unwrap().iter().find(|p| p["name"] == "m").unwrap();
    for key in ["unit", "default", "min", "max", "description"] {
        assert!(m.get(key).is_some(), "parameter lacks {key}");
    }
    assert_eq!(drone["inputs"][0]["name"], "V");
    let (code, text, _) = run(&["systems"]);
    assert_eq!(code, 0);
    assert!(text.contains("theta1_dot"));
}

#[test]
fn simulate_json_has_the_contract_fields() {
    let v = json(&["simulate", "robot", "--t-end", "1", "--every", "0.1", "--control", "lqr"]);
    assert_eq!(v["system"], "robot");
    assert_eq!(v["state_names"].as_array().unwrap().len(), 4);
    assert_eq!(v["input_names"][0], "tau");
    let samples = v["samples"].as_array().unwrap();
    assert_eq!(samples.len(), 11);
    assert_eq!(samples[10]["t"], 1.0);
    assert_eq!(samples[0]["x"][1], 0.1);
    assert!(v["final"]["x"]["theta2"].as_f64().unwrap().abs() < 0.1);
    assert!(v["params"]["m2"].as_f64().unwrap() == 3.5);
    assert!(v["events"].as_array().unwrap().is_empty());
}

#[test]
fn simulate_reports_events() {
    let v = json(&["simulate", "robot", "--t-end", "3"]);
    let events = v["events"].as_array().unwrap();
    assert_eq!(events[0]["kind"], "fell");
    let v = json(&["simulate", "drone", "--input", "V=14", "--t-end", "2"]);
    let events = v["events"].as_array().unwrap();
    assert_eq!(events[0]["kind"], "liftoff");
    assert_eq!(events[0]["detail"], "load");
    assert!(events[0]["t"].as_f64().unwrap() > 0.0);
}

#[test]
fn simulate_csv_and_sets() {
    let (code, out, err) = run(&[
        "simulate",
        "pendulum",
        "--set",
        "l=2",
        "--init",
        "theta=0.3",
        "--t-end",
        "0.5",
        "--format",
        "csv",
        "--integrator",
        "dopri5",
        "--rtol",
        "1e-9",
    ]);
    assert_eq!(code, 0, "{err}");
    let mut lines = out.lines();
    assert_eq!(lines.next().unwrap(), "t,theta,phi,theta_dot,phi_dot");
    let first: Vec<f64> = lines.next().unwrap().split(',').map(|v| v.parse().unwrap()).collect();
    assert_eq!(first[0], 0.0);
    assert!((first[1] - 0.3).abs() < 1e-15);
    assert_eq!(out.lines().count(), 52);
}

#[test]
fn equilibrium_linearize_and_lqr() {
    let v = json(&["equilibrium", "drone", "--setpoint", "x_m=2"]);
    assert!((v["u_eq"]["V"].as_f64().unwrap() - 13.63).abs() < 0.01);
    assert_eq!(v["x_eq"]["x_m"], 2.0);
    let v = json(&["equilibrium", "pulleys", "--set", "m=2"]);
    assert!((v["u_eq"]["tau"].as_f64().unwrap() - 2.0 * 9.81 * 0.05).abs() < 1e-12);

    let v = json(&["linearize", "robot"]);
    assert_eq!(v["A"].as_array().unwrap().len(), 4);
    assert_eq!(v["B"][2].as_array().unwrap().len(), 1);
    assert_eq!(v["C"][0], serde_json::json!([1.0, 0.0, 0.0, 0.0]));
    assert_eq!(v["D"].as_array().unwrap().len(), 4);
    assert_eq!(v["controllable"], true);
    assert_eq!(v["stable"], false);
    assert!(v["eigenvalues"].as_array().unwrap().iter().any(|l| l["re"].as_f64().unwrap() > 1.0));

    let v = json(&["lqr", "robot", "--q", "1,100,1,10", "--r", "1"]);
    assert_eq!(v["K"].as_array().unwrap().len(), 1);
    assert_eq!(v["K"][0].as_array().unwrap().len(), 4);
    assert!(v["closed_loop_eigenvalues"].as_array().unwrap().iter().all(|l| l["re"].as_f64().unwrap() < 0.0));
    let v = json(&["lqr", "pulleys", "--setpoint", "x=0.1"]);
    assert_eq!(v["x_eq"]["x"], 0.1);
}

#[test]
fn bad_input_exits_2_with_one_line_naming_it() {
    rejects(
        &["simulate", "drone", "--set", "m=-1", "--t-end", "1"],
        "parameter 'm' of 'drone' must be in (0, 100] kg, got -1",
    );
    rejects(
        &["simulate", "rocket", "--t-end", "1"],
        "unknown system 'rocket'; expected one of: pulleys, pendulum, drone, robot",
    );
    rejects(&["simulate", "drone", "--set", "mass=1", "--t-end", "1"], "unknown parameter 'mass' of 'drone'");
    rejects(&["simulate", "drone", "--set", "m=abc", "--t-end", "1"], "'abc'");
    rejects(&["simulate", "drone", "--set", "m", "--t-end", "1"], "NAME=VALUE");
    rejects(
        &["simulate", "drone", "--set", "m=NaN", "--t-end", "1"],
        "parameter 'm' of 'drone' must be a finite number",
    );
    rejects(&["simulate", "drone", "--set", "k=inf", "--t-end", "1"], "parameter 'k'");
    rejects(
        &["simulate", "drone", "--init", "x_m=-1", "--t-end", "1"],
        "state 'x_m' of 'drone' must be in [0, 10000] m",
    );
    rejects(&["simulate", "robot", "--init", "theta2=2", "--t-end", "1"], "below the floor");
    rejects(
        &["simulate", "drone", "--init", "x_p=0", "--init", "x_p_dot=-1", "--t-end", "1"],
        "cannot move down",
    );
    rejects(&["simulate", "robot", "--input", "tau=1e9", "--t-end", "1"], "input 'tau' of 'robot'");
    rejects(&["simulate", "robot", "--t-end", "1", "--control", "lqr", "--q", "1,2"], "--q needs 4 weights");
    rejects(&["simulate", "robot", "--t-end", "1", "--control", "pid"], "open-loop, lqr");
    rejects(&["simulate", "robot", "--t-end", "-1"], "--t-end must be in (0, 1e6] s, got -1");
    rejects(
        &["simulate", "robot", "--t-end", "1", "--u-max", "-2"],
        "--u-max must be a finite number > 0, got -2",
    );
    rejects(&["simulate", "robot"], "--t-end");
    rejects(&["simulate", "robot", "--t-end", "1", "--dt", "0"], "--dt");
    rejects(&["simulate", "pendulum", "--t-end", "1", "--control", "lqr"], "no inputs");
    rejects(&["lqr", "robot", "--r", "0"], "R weight of input 'tau'");
    rejects(
        &["equilibrium", "drone", "--setpoint", "x_p=1"],
        "unknown setpoint 'x_p' of 'drone'; expected one of: x_m",
    );
    rejects(&["equilibrium", "robot", "--setpoint", "theta2=1"], "0 (upright) or pi");
    rejects(&["simulate", "robot", "--t-end", "1", "--bogus"], "--bogus");
    rejects(&["simulate", "robot", "--t-end", "1", "--scenario", "/nonexistent.toml"], "cannot read");
}
