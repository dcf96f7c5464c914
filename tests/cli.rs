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
    // The states' ranges (what `--init` takes) and descriptions too, as the text shows them.
    let x_p_dot = &drone["states"][2];
    assert_eq!((x_p_dot["min"].as_f64(), x_p_dot["max"].as_f64()), (Some(-1e4), Some(1e4)), "{x_p_dot}");
    assert!(x_p_dot["description"].as_str().is_some_and(|d| !d.is_empty()));
    assert!(drone["inputs"][0]["description"].as_str().is_some());
    let (code, _, err) = run(&["simulate", "drone", "--init", "x_p_dot=1.5e4", "--t-end", "1"]);
    assert_eq!(code, 2, "{err}");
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
    assert_eq!(lines.next().unwrap(), "t [s],theta [rad],phi [rad],theta_dot [rad/s],phi_dot [rad/s],events");
    let first: Vec<f64> =
        lines.next().unwrap().split(',').filter(|v| !v.is_empty()).map(|v| v.parse().unwrap()).collect();
    assert_eq!(first[0], 0.0);
    assert!((first[1] - 0.3).abs() < 1e-15);
    assert_eq!(out.lines().count(), 52);
}

/// The CSV and the JSON of one run hold the same numbers, bit for bit, and `--energy` is the
/// pendulum's `T + V` computed here from the printed state.
#[test]
fn csv_and_json_agree_and_the_energy_column_is_the_energy() {
    let args = [
        "simulate",
        "pendulum",
        "--init",
        "theta=1",
        "--init",
        "phi_dot=1",
        "--t-end",
        "1",
        "--every",
        "0.1",
    ];
    let (code, csv, err) = run(&[&args[..], &["--format", "csv", "--energy"]].concat());
    assert_eq!(code, 0, "{err}");
    let doc = json(&[&args[..], &["--energy"]].concat());
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header[5..], ["T+V [J]", "W_in [J]", "events"]);
    let samples = doc["samples"].as_array().unwrap();
    let (m, g, l) = (1.0, 9.81, 1.0);
    let mut rows = 0;
    for (line, sample) in lines.zip(samples) {
        let row: Vec<f64> = line.split(',').take(7).map(|v| v.parse().unwrap()).collect();
        assert_eq!(row[0], sample["t"].as_f64().unwrap());
        for i in 0..4 {
            assert_eq!(row[1 + i], sample["x"][i].as_f64().unwrap(), "{line}");
        }
        assert_eq!(row[5], sample["T+V"].as_f64().unwrap());
        let (theta, theta_dot, phi_dot) = (row[1], row[3], row[4]);
        let energy =
            0.5 * m * l * l * (theta_dot.powi(2) + (theta.sin() * phi_dot).powi(2)) - m * g * l * theta.cos();
        assert!((row[5] - energy).abs() < 1e-9, "T+V {} against {energy} at t = {}", row[5], row[0]);
        assert_eq!(row[6], 0.0, "the pendulum has no input");
        rows += 1;
    }
    assert_eq!(rows, samples.len());
    assert_eq!(rows, 11);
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
        "parameter 'm' of 'drone' must be in [1e-10, 100] kg, got -1",
    );
    rejects(
        &["simulate", "rocket", "--t-end", "1"],
        "invalid value 'rocket' for '[SYSTEM]' [possible values: pulleys, pendulum, drone, robot]",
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
    rejects(&["simulate", "robot", "--t-end", "1", "--control", "lqr", "--q", "1,2"], "Q needs 4 weights");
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
    // An `--out` that cannot be a file is refused before the work, not after it.
    let roa = ["roa", "robot", "--control", "lqr", "--x", "theta2=-0.3:0.3:3", "--y", "theta2_dot=0:0:1"];
    let missing = "/nonexistent-dir/map.json";
    rejects(&[&roa[..], &["--out", missing]].concat(), "there is no directory '/nonexistent-dir'");
    rejects(&[&roa[..], &["--format", "png", "--out", "/nonexistent-dir/map.png"]].concat(), "no directory");
    let tmp = env!("CARGO_TARGET_TMPDIR");
    rejects(&[&roa[..], &["--out", tmp]].concat(), "is a directory");
    rejects(&["snapshot", "robot", "--t", "0.1", "--out", "/nonexistent-dir/a.png"], "no directory");
    rejects(&["record", "robot", "--duration", "0.1", "--out", "/nonexistent-dir/a.gif"], "no directory");
}

#[test]
fn scenario_files_and_the_flags_that_override_them() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"));
    let file = dir.join("cli-robot.toml");
    std::fs::write(
        &file,
        "system = \"robot\"\n[parameters]\nm2 = 3\n[initial]\ntheta2 = 0.2\n[control]\nmode = \"lqr\"\n\
         [time]\nt_end = 0.5\nevery = 0.25\n",
    )
    .unwrap();
    let path = file.to_str().unwrap();
    // The scenario alone: its parameters, start, controller and times.
    let v = json(&["simulate", "--scenario", path]);
    assert_eq!(v["system"], "robot");
    assert_eq!(v["params"]["m2"], 3.0);
    assert_eq!(v["samples"][0]["x"][1], 0.2);
    assert_eq!(v["samples"].as_array().unwrap().len(), 3, "t_end 0.5 every 0.25: t = 0, 0.25, 0.5");
    assert!(v["final"]["x"]["theta2"].as_f64().unwrap().abs() < 0.2, "LQR from the scenario catches it");
    // Flags override it, one by one.
    let v = json(&[
        "simulate",
        "robot",
        "--scenario",
        path,
        "--set",
        "m2=4",
        "--init",
        "theta2=0.05",
        "--control",
        "open-loop",
        "--t-end",
        "0.3",
        "--every",
        "0.1",
    ]);
    assert_eq!(v["params"]["m2"], 4.0);
    assert_eq!(v["samples"][0]["x"][1], 0.05);
    assert_eq!(v["samples"].as_array().unwrap().len(), 4);
    assert_eq!(v["final"]["u"]["tau"], 0.0, "open loop from the flag");
    assert!(v["final"]["x"]["theta2"].as_f64().unwrap() > 0.05, "open loop: it falls");
    // A scenario for another system than the command names.
    rejects(&["simulate", "drone", "--scenario", path], "the scenario is for 'robot'");
    // A bad value in the file: exit 2, the key, what is allowed, and the file.
    let bad = dir.join("cli-bad.toml");
    std::fs::write(&bad, "system = \"robot\"\n[control]\nq = [1, 2]\n").unwrap();
    rejects(
        &["simulate", "--scenario", bad.to_str().unwrap(), "--t-end", "1"],
        "scenario key 'control.q': Q needs 4 weights for 'robot' (one per state: theta1, theta2, theta1_dot, theta2_dot), got 2",
    );
    rejects(
        &["snapshot", "--scenario", bad.to_str().unwrap(), "--t", "0", "--out", "/tmp/x.png"],
        "control.q",
    );
}

fn matrix(v: &Value) -> nalgebra::DMatrix<f64> {
    let rows: Vec<Vec<f64>> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect())
        .collect();
    let (n, m) = (rows.len(), rows.first().map_or(0, Vec::len));
    nalgebra::DMatrix::from_fn(n, m, |i, j| rows[i][j])
}

#[test]
fn dlqr_prints_the_gain_of_the_riccati_recursion_for_its_discretization() {
    let v = json(&["dlqr", "robot", "--sample-rate", "100", "--q", "1,100,1,10", "--r", "1"]);
    let (ad, bd, k) = (matrix(&v["Ad"]), matrix(&v["Bd"]), matrix(&v["K"]));
    let q = nalgebra::DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(&[1.0, 100.0, 1.0, 10.0]));
    let r = nalgebra::DMatrix::from_element(1, 1, 1.0);
    // Value iteration of the Riccati difference equation, independent of the command's solver.
    let mut p = q.clone();
    for _ in 0..200_000 {
        let gain = (&r + bd.transpose() * &p * &bd).try_inverse().unwrap() * bd.transpose() * &p * &ad;
        let next = ad.transpose() * &p * &ad - ad.transpose() * &p * &bd * gain + &q;
        let done = (&next - &p).norm() < 1e-13 * next.norm();
        p = next;
        if done {
            break;
        }
    }
    let want = (&r + bd.transpose() * &p * &bd).try_inverse().unwrap() * bd.transpose() * &p * &ad;
    assert!((&k - &want).norm() < 1e-7 * want.norm(), "{k} vs {want}");
    // Ad is e^(A T): its series from A in the same JSON, summed here.
    let a = matrix(&v["A"]) * 0.01;
    let (mut term, mut series) = (nalgebra::DMatrix::identity(4, 4), nalgebra::DMatrix::identity(4, 4));
    for k in 1..30 {
        term = term * &a / k as f64;
        series += &term;
    }
    assert!((&ad - series).norm() < 1e-14, "{ad}");
    let poles = v["closed_loop_eigenvalues"].as_array().unwrap();
    assert_eq!(poles.len(), 4);
    for l in poles {
        assert!(l["re"].as_f64().unwrap().hypot(l["im"].as_f64().unwrap()) < 1.0);
    }
}

#[test]
fn lqe_prints_the_kalman_gain_and_refuses_what_it_cannot_see() {
    let v = json(&[
        "lqe",
        "robot",
        "--measure",
        "theta1,theta2",
        "--w",
        "1e-3,1e-3,1e-2,1e-2",
        "--v",
        "1e-4,2e-4",
    ]);
    let (a, c, l, p) = (matrix(&v["A"]), matrix(&v["C"]), matrix(&v["L"]), matrix(&v["P"]));
    assert_eq!(c, nalgebra::dmatrix![1.0, 0.0, 0.0, 0.0; 0.0, 1.0, 0.0, 0.0]);
    let v_inv = nalgebra::DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(&[1e4, 5e3]));
    let w =
        nalgebra::DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(&[1e-3, 1e-3, 1e-2, 1e-2]));
    let residual = &a * &p + &p * a.transpose() - &p * c.transpose() * &v_inv * &c * &p + w;
    assert!(residual.norm() < 1e-8 * p.norm() * a.norm(), "{residual}");
    assert!((&l - &p * c.transpose() * &v_inv).norm() < 1e-9 * l.norm());
    assert_eq!(v["observable"], true);
    let discrete = json(&["lqe", "robot", "--measure", "theta1", "--sample-rate", "200"]);
    assert!(
        discrete["estimator_eigenvalues"]
            .as_array()
            .unwrap()
            .iter()
            .all(|l| { l["re"].as_f64().unwrap().hypot(l["im"].as_f64().unwrap()) < 1.0 })
    );
    rejects(&["lqe", "robot", "--measure", "theta2_dot"], "not observable: measuring only theta2_dot");
    rejects(&["lqe", "robot", "--measure", "theta2_dot"], "(mostly 'theta1')");
    rejects(&["lqe", "robot", "--measure", "theta3"], "unknown state 'theta3'");
    rejects(
        &["lqe", "robot", "--measure", "theta1", "--v", "1,2"],
        "--v needs one value per measured state (1), got 2",
    );
    rejects(&["dlqr", "robot", "--sample-rate", "0"], "--sample-rate must be in (0, 100000] Hz, got 0");
}

#[test]
fn a_noisy_sampled_lqg_run_repeats_and_reports_what_it_measured() {
    let args = [
        "simulate",
        "robot",
        "--control",
        "lqr",
        "--sample-rate",
        "100",
        "--delay",
        "1",
        "--measure",
        "theta1,theta2",
        "--observer",
        "kalman",
        "--noise",
        "theta2=0.001",
        "--counts",
        "theta1=2048",
        "--seed",
        "42",
        "--t-end",
        "3",
        "--format",
        "csv",
    ];
    let (code, first, err) = run(&args);
    assert_eq!(code, 0, "{err}");
    let (_, second, _) = run(&args);
    assert_eq!(first, second, "a seeded run repeats bit for bit");
    let header = first.lines().next().unwrap();
    assert!(
        header.contains("theta2_measured [rad]") && header.contains("theta2_dot_estimate [rad/s]"),
        "{header}"
    );
    assert!(!header.contains("theta1_dot_measured"), "{header}");
    let mut other = args.to_vec();
    let seed = other.iter().position(|a| *a == "42").unwrap();
    other[seed] = "43";
    let (_, third, _) = run(&other);
    assert_ne!(first, third, "another seed, other noise");
    rejects(&["simulate", "robot", "--delay", "1.5", "--t-end", "1"], "--delay: expected a whole number");
    rejects(&["simulate", "robot", "--seed", "-1", "--t-end", "1"], "--seed: expected a whole number");
    rejects(&["simulate", "robot", "--noise", "x=1", "--t-end", "1"], "unknown state 'x'");
    rejects(
        &["simulate", "robot", "--sample-rate", "abc", "--t-end", "1"],
        "--sample-rate: expected a number",
    );
    rejects(&["simulate", "robot", "--gain-design", "discrete", "--t-end", "1"], "needs a sample rate");
    rejects(
        &["simulate", "robot", "--control", "lqr", "--delay", "3", "--t-end", "1"],
        "needs a sample rate",
    );
    // A loop too slow for its gain grows until it stops: the reason is the loop, not the step.
    let (code, _, err) =
        run(&["simulate", "robot", "--control", "lqr", "--sample-rate", "5", "--t-end", "20"]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("sampled at 5 Hz is unstable") && !err.contains("smaller step"), "{err}");
    rejects(
        &["simulate", "robot", "--measure", "theta1,theta1", "--observer", "kalman", "--t-end", "1"],
        "--measure names 'theta1' twice",
    );
    rejects(&["lqr", "robot", "--locus", "r1=1:10:1"], "--locus with N = 1 needs MIN = MAX");
    rejects(&["simulate", "robot", "--measure", "theta1", "--t-end", "1"], "needs an observer");
    rejects(&["simulate", "robot", "--noise", "theta2=-1", "--t-end", "1"], "--noise theta2 must be in [0,");
}

#[test]
fn a_kick_on_the_command_line_gives_its_impulse() {
    // The bob at rest at the bottom, kicked sideways: it leaves at P / m (m = 1 kg, l = 1 m), up
    // to what gravity takes over the 10 ms of the kick. Its theta_dot 20 ms after kicks at 0:
    let speed_after = |kicks: &[&str]| {
        let mut args = vec!["simulate", "pendulum", "--init", "theta=1e-9", "--init", "phi_dot=0"];
        for kick in kicks {
            args.extend(["--kick", kick]);
        }
        args.extend(["--t-end", "0.02", "--every", "0.02"]);
        json(&args)["samples"].as_array().unwrap().last().unwrap()["x"][2].as_f64().unwrap()
    };
    let theta_dot = speed_after(&["x=0.3@0"]);
    assert!((theta_dot - 0.3).abs() < 0.003, "{theta_dot}");
    rejects(&["simulate", "robot", "--kick", "theta2=1", "--t-end", "1"], "expected NAME=IMPULSE@T");
    rejects(&["simulate", "robot", "--kick", "theta9=1@0.5", "--t-end", "1"], "theta1, theta2");
    rejects(
        &["simulate", "robot", "--kick", "theta2=1@-1", "--t-end", "1"],
        "--kick time must be in [0, 1e5] s",
    );
    // Kicks that overlap add their forces: two at once give their sum.
    let summed = speed_after(&["x=0.1@0", "x=0.2@0"]);
    assert!((summed - theta_dot).abs() < 1e-12, "{summed} vs {theta_dot}");
}

/// The rows asked for never change the run: with either integrator, `--every 2`, `0.5`,
/// `0.25`, `0.01` and `0.003` give the same bits at the times they share, for a smooth loop, a
/// hybrid run with a square-wave input (its jumps and the rotor's events), and a sampled loop.
/// Dormand–Prince takes the steps of the run to `--t-end`; a row between two of them is a
/// short step of a copy; its rows agree with a run at a much tighter tolerance.
#[test]
fn the_rows_asked_for_never_change_the_run() {
    let square = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("cli-square-drone.toml");
    std::fs::write(
        &square,
        "system = \"drone\"\n[control.input.V]\nwaveform = \"square\"\noffset = -5\namplitude = 5\nfrequency = 3\n",
    )
    .unwrap();
    let cases: [&[&str]; 3] = [
        &["robot", "--control", "lqr", "--init", "theta2=0.3"],
        &["--scenario", square.to_str().unwrap()],
        &["robot", "--control", "lqr", "--sample-rate", "100"],
    ];
    let rows = |case: &[&str], integrator: &[&str], every: &str| -> Vec<(f64, Vec<f64>)> {
        let mut args = vec!["simulate"];
        args.extend_from_slice(case);
        args.extend_from_slice(integrator);
        args.extend(["--t-end", "2", "--every", every, "--format", "json"]);
        let v = json(&args);
        v["samples"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| {
                let x = s["x"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
                (s["t"].as_f64().unwrap(), x)
            })
            .collect()
    };
    for case in cases {
        for integrator in [&["--integrator", "rk4"][..], &["--integrator", "dopri5"][..]] {
            let coarse = rows(case, integrator, "0.5");
            for every in ["2", "0.25", "0.01", "0.003"] {
                let fine = rows(case, integrator, every);
                for (t, x) in &coarse {
                    let Some((_, y)) = fine.iter().find(|(s, _)| (s - t).abs() < 1e-12) else {
                        assert!(every == "2" || every == "0.003", "{case:?} {integrator:?}: no row at {t} s");
                        continue;
                    };
                    let same = x.iter().zip(y).all(|(a, b)| a.to_bits() == b.to_bits());
                    assert!(same, "{case:?} {integrator:?} --every {every}: at {t} s {y:?}, with 0.5 {x:?}");
                }
            }
            if integrator[1] == "rk4" {
                continue;
            }
            // The copies' short steps are as good as the run's own.
            let reference =
                rows(case, &["--integrator", "dopri5", "--rtol", "1e-12", "--atol", "1e-14"], "0.003");
            for (t, x) in rows(case, integrator, "0.003") {
                let (_, r) = reference.iter().find(|(s, _)| (s - t).abs() < 1e-9).unwrap();
                for (a, b) in x.iter().zip(r) {
                    assert!(
                        (a - b).abs() <= 1e-6 * (1.0 + b.abs()),
                        "{case:?} at {t} s: {x:?} against {r:?}"
                    );
                }
            }
        }
    }
}

/// A controller that asks for more than its input's declared range says so on standard
/// error, with the largest value among the rows (read from the rows themselves here); a run
/// that then breaks down names that as its cause instead of advising a smaller step; and a
/// run within the range says nothing.
#[test]
fn an_input_beyond_its_declared_range_is_said_and_blamed() {
    let args =
        ["simulate", "drone", "--control", "lqr", "--setpoint", "x_m=5", "--t-end", "2", "--every", "0.01"];
    let (code, out, err) = run(&args);
    assert_eq!(code, 0, "{err}");
    let doc: Value = serde_json::from_str(&out).unwrap();
    let largest = doc["samples"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["u"][0].as_f64().unwrap())
        .fold(0.0_f64, |a, v| if v.abs() > a.abs() { v } else { a });
    assert!(largest.abs() > 50.0, "the drone's V stayed within its range: {largest}");
    let said: f64 = err
        .split("reached ")
        .nth(1)
        .and_then(|rest| rest.split(' ').next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no value in {err:?}"));
    assert!((said - largest).abs() <= 1e-3 * largest.abs(), "said {said}, the rows' largest {largest}");
    assert!(err.starts_with("warning: the controller's V") && err.contains("[-50, 50] V"), "{err}");
    assert!(err.contains("saturate |u| <= 50"), "{err}");
    // With a saturation above the range, the advice is to lower it.
    let (_, _, err) = run(&[&args[..], &["--u-max", "100"]].concat());
    assert!(err.contains("lower u_max (100) to 50 or less"), "{err}");
    // A setpoint a billion radians away: the torque, not the step, is why the body fell through.
    let (code, _, err) =
        run(&["simulate", "robot", "--control", "lqr", "--setpoint", "theta1=1e9", "--t-end", "1"]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("the controller's tau reached") && !err.contains("smaller step"), "{err}");
    // Within the range: nothing on standard error.
    for system in ["drone", "robot", "pulleys"] {
        let (code, _, err) = run(&["simulate", system, "--control", "lqr", "--t-end", "2"]);
        assert_eq!((code, err.as_str()), (0, ""), "{system}");
    }
}

/// `response` says it too, per run, beside the peak input it reports: the value it names is
/// that peak (read at every step), and a run saturated within the range says nothing.
#[test]
fn a_step_response_says_when_its_input_went_beyond_its_range() {
    let args = ["response", "drone", "--control", "lqr", "--setpoint", "x_m=5", "--t-end", "2"];
    let (code, out, err) = run(&args);
    assert_eq!(code, 0, "{err}");
    let doc: Value = serde_json::from_str(&out).unwrap();
    for part in ["nonlinear", "linear"] {
        let peak = doc[part]["peak_input"].as_f64().unwrap();
        let text = doc[part]["input_beyond_range"].as_str().unwrap_or_else(|| panic!("{part}: {doc}"));
        let said: f64 =
            text.split("reached ").nth(1).and_then(|r| r.split(' ').next()?.parse().ok()).unwrap();
        assert!(peak > 50.0 && (said - peak).abs() <= 1e-3 * peak, "{part}: said {said}, peak {peak}");
        assert!(err.contains(&format!("warning: the {part} run: the controller's V reached")), "{err}");
    }
    let (code, out, err) = run(&[&args[..], &["--u-max", "50"]].concat());
    assert_eq!((code, err.as_str()), (0, ""));
    let doc: Value = serde_json::from_str(&out).unwrap();
    assert!(doc["nonlinear"].get("input_beyond_range").is_none() && doc["nonlinear"]["peak_input"] == 50.0);
}

/// A robot that falls during its step response stops there, with the time `simulate` records
/// for the fall, and the metrics of lying on the floor are not given; a sample interval longer
/// than the run is refused (exit 2), and one too coarse for the times found is said.
#[test]
fn a_step_response_stops_where_the_robot_fell_and_says_when_it_is_sampled_too_coarsely() {
    let flags = ["robot", "--control", "lqr", "--setpoint", "theta1=1", "--u-max", "0.1"];
    let (code, out, err) = run(&[&["simulate"][..], &flags, &["--t-end", "2"]].concat());
    assert_eq!(code, 0, "{err}");
    let fell = serde_json::from_str::<Value>(&out).unwrap()["events"]
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["kind"] == "fell")
        .map(|e| e["t"].as_f64().unwrap())
        .expect("the robot falls with a tenth of a newton metre");
    let (code, out, err) = run(&[&["response"][..], &flags, &["--t-end", "10"]].concat());
    assert_eq!(code, 0, "{err}");
    let nonlinear = &serde_json::from_str::<Value>(&out).unwrap()["nonlinear"];
    let error = nonlinear["error"].as_str().unwrap_or_else(|| panic!("no error in {nonlinear}"));
    assert!(error.contains(&format!("the robot fell at t = {} s", fmt4(fell))), "{error} (fell at {fell})");
    let t_end = nonlinear["t_end"].as_f64().unwrap();
    assert!(t_end >= fell && t_end < fell + 0.01, "stopped at {t_end}, fell at {fell}");
    assert_eq!(nonlinear["settling_time"], Value::Null);

    let args = ["response", "robot", "--control", "lqr", "--setpoint", "theta1=1", "--t-end", "10"];
    let (code, _, err) = run(&[&args[..], &["--every", "100"]].concat());
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--every 100 is longer than the run (--t-end 10)"), "{err}");
    let (code, _, err) = run(&[&args[..], &["--every", "1"]].concat());
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("spans fewer than two samples (every 1 s)"), "{err}");
    let (_, _, err) = run(&args);
    assert_eq!(err, "", "the default sampling is every step");
}

/// `t` as the messages print it: four significant digits.
fn fmt4(t: f64) -> String {
    lagrange_lab::dynamics::format::fmt_short(t, 4)
}

/// An equilibrium held only by an input beyond its declared range is given, with a warning
/// naming the input: a propeller a million times weaker needs millions of volts to hover.
#[test]
fn an_equilibrium_held_beyond_the_input_range_is_said() {
    for command in ["equilibrium", "linearize"] {
        let (code, out, err) = run(&[command, "drone", "--set", "kt=1e-12"]);
        assert_eq!(code, 0, "{err}");
        let v = serde_json::from_str::<Value>(&out).unwrap()["u_eq"]["V"].as_f64().unwrap();
        assert!(v > 1e6, "{v}");
        assert!(
            err.contains(&format!("warning: holding this equilibrium takes V = {} V", fmt4(v)))
                && err.contains("[-50, 50] V"),
            "{err}"
        );
        let (_, _, err) = run(&[command, "drone"]);
        assert_eq!(err, "", "the default hover is within the range");
    }
}

/// A pattern of frames that does not name PNG files is refused before the run (exit 2).
#[test]
fn a_frame_pattern_must_name_png_files() {
    let (code, _, err) = run(&["record", "robot", "--duration", "0.2", "--out", "frames/f%04d"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("a pattern of frames must end in .png"), "{err}");
    let (code, _, err) = run(&["record", "robot", "--duration", "0.2", "--out", "frames/f%04d.jpg"]);
    assert_eq!(code, 2, "{err}");
}

/// A flag the run it describes would not use is refused, naming what it needs, as is a name
/// given twice to a repeatable flag and a waveform key the waveform does not read: each would
/// otherwise be left out without a word.
#[test]
fn flags_the_run_would_not_use_are_refused() {
    let run1 = ["simulate", "robot", "--t-end", "1"];
    let with = |extra: &[&'static str]| -> Vec<&'static str> { [&run1[..], extra].concat() };
    rejects(&with(&["--q", "1,1,1,1"]), "--q is an LQR weight: it needs --control lqr");
    rejects(&with(&["--r", "2"]), "--r is an LQR weight");
    rejects(&with(&["--control", "lqr", "--input", "tau=3"]), "under --control lqr the controller sets it");
    rejects(&with(&["--rtol", "1e-6"]), "they need --integrator dopri5");
    rejects(&with(&["--v", "1,1,1,1"]), "they need --observer kalman");
    rejects(&with(&["--set", "m1=1", "--set", "m1=3"]), "--set names 'm1' twice");
    rejects(&with(&["--init", "theta2=0.1", "--init", "theta2=0.2"]), "--init names 'theta2' twice");
    rejects(&with(&["--disturbance", "theta2:sine:seed=3"]), "'seed' does not shape a sine");
    rejects(&with(&["--disturbance", "theta2:sine:amplitude=1,amplitude=2"]), "'amplitude' is given twice");
    rejects(&["simulate", "pendulum", "--u-max", "3", "--t-end", "1"], "'pendulum' has no inputs: --u-max");
    // A run that would not end while anyone waits.
    rejects(&with(&["--dt", "1e-12"]), "is 1e12 RK4 steps, more than the 2e9 one run may take");
    // What they need, given: accepted.
    for ok in [
        with(&["--control", "lqr", "--q", "1,1,1,1"]),
        with(&["--integrator", "dopri5", "--rtol", "1e-6"]),
        with(&["--disturbance", "theta2:noise:amplitude=0.1,frequency=20,seed=3"]),
        with(&["--u-max", "3"]),
    ] {
        let (code, _, err) = run(&ok);
        assert_eq!((code, err.as_str()), (0, ""), "{ok:?}");
    }
    // A kick after the end is said, not refused (a scenario's kicks outlive a shorter run).
    let (code, _, err) = run(&with(&["--kick", "theta2=0.5@5"]));
    assert_eq!(code, 0, "{err}");
    assert!(
        err.contains("warning: the kick on theta2 at 5 s comes at or after the end of the run (1 s)"),
        "{err}"
    );
}

/// Where no steady-state Kalman filter is found, the reason given is the one that holds: a
/// state without process noise, noise levels far apart, or samples too far apart.
#[test]
fn lqe_names_the_cause_when_it_finds_no_filter() {
    let lqe = ["lqe", "robot", "--measure", "theta1"];
    rejects(&[&lqe[..], &["--w", "0,0,0,0"]].concat(), "the process noise W is zero on some states");
    rejects(&[&lqe[..], &["--v", "1e-300"]].concat(), "with W 1e-6 and V 1e-300, is too ill-conditioned");
    let (code, _, err) = run(&[&lqe[..], &["--v", "1e-300"]].concat());
    assert!(
        code == 2 && err.contains("bring the noise levels closer") && !err.contains("W is zero"),
        "{err}"
    );
    rejects(&[&lqe[..], &["--sample-rate", "1e-3"]].concat(), "at 0.001 Hz");
    let (_, _, err) = run(&[&lqe[..], &["--sample-rate", "1e-3"]].concat());
    assert!(err.contains("sample faster") && !err.contains("closer together"), "{err}");
}

/// The matrices of NumPy source, `NAME = np.array([[..], ..])`, by name.
fn numpy_matrices(text: &str) -> std::collections::HashMap<String, nalgebra::DMatrix<f64>> {
    let mut out = std::collections::HashMap::new();
    for line in text.lines() {
        let Some((name, rest)) = line.split_once(" = np.array([") else { continue };
        let body = rest.strip_suffix("])").unwrap();
        let rows: Vec<Vec<f64>> = body
            .trim_start_matches('[')
            .trim_end_matches(']')
            .split("], [")
            .map(|row| row.split(", ").filter(|t| !t.is_empty()).map(|t| t.parse().unwrap()).collect())
            .collect();
        let (n, m) = (rows.len(), rows[0].len());
        out.insert(name.to_string(), nalgebra::DMatrix::from_fn(n, m, |i, j| rows[i][j]));
    }
    out
}

/// `lqr`, `dlqr` and `lqe` print their designs as NumPy source that reads back to the JSON's
/// numbers bit for bit, and the matrices read back satisfy their Riccati equations: continuous
/// (`A'P + PA - P B R^-1 B' P + Q = 0`, `K = R^-1 B' P`), discrete
/// (`P = Ad'P Ad - Ad'P Bd (R + Bd'P Bd)^-1 Bd'P Ad + Q`, `K = (R + Bd'P Bd)^-1 Bd'P Ad`) and
/// the filter's dual (`A P + P A' - P C' V^-1 C P + W = 0`, `L = P C' V^-1`). MATLAB's text
/// has the same numbers; the locus, JSON only, refuses another format.
#[test]
fn the_designs_export_as_source_that_reads_back_exactly() {
    let close =
        |residual: f64, scale: f64, what: &str| assert!(residual <= 1e-9 * scale, "{what}: {residual:e}");
    for system in ["pulleys", "drone", "robot"] {
        let (code, text, err) = run(&["lqr", system, "--format", "numpy"]);
        assert_eq!(code, 0, "{err}");
        let m = numpy_matrices(&text);
        let doc = json(&["lqr", system]);
        for name in ["A", "B", "K", "P"] {
            assert_eq!(m[name], matrix(&doc[name]), "{system}: {name}");
        }
        let (a, b, q, r, k, p) = (&m["A"], &m["B"], &m["Q"], &m["R"], &m["K"], &m["P"]);
        let r_inv = r.clone().try_inverse().unwrap();
        let care = a.transpose() * p + p * a - p * b * &r_inv * b.transpose() * p + q;
        close(care.norm(), (a.transpose() * p).norm() + q.norm(), &format!("{system}: CARE"));
        close((k - &r_inv * b.transpose() * p).norm(), k.norm(), &format!("{system}: K"));
        let (code, matlab, _) = run(&["lqr", system, "--format", "matlab"]);
        assert_eq!(code, 0);
        let k_line = matlab.lines().find(|l| l.starts_with("K = [")).unwrap();
        let k_row: Vec<f64> =
            k_line[5..k_line.len() - 2].split([',', ';']).map(|t| t.trim().parse().unwrap()).collect();
        let k_flat: Vec<f64> = (0..k.nrows()).flat_map(|i| (0..k.ncols()).map(move |j| k[(i, j)])).collect();
        assert_eq!(k_row, k_flat, "{system}: MATLAB K");
    }

    let (code, text, err) = run(&["dlqr", "robot", "--sample-rate", "50", "--format", "numpy"]);
    assert_eq!(code, 0, "{err}");
    let m = numpy_matrices(&text);
    let doc = json(&["dlqr", "robot", "--sample-rate", "50"]);
    for name in ["Ad", "Bd", "K", "P"] {
        assert_eq!(m[name], matrix(&doc[name]), "dlqr: {name}");
    }
    let (ad, bd, q, r, k, p) = (&m["Ad"], &m["Bd"], &m["Q"], &m["R"], &m["K"], &m["P"]);
    let s = (r + bd.transpose() * p * bd).try_inverse().unwrap();
    let dare = ad.transpose() * p * ad - ad.transpose() * p * bd * &s * bd.transpose() * p * ad + q - p;
    close(dare.norm(), p.norm(), "DARE");
    close((k - &s * bd.transpose() * p * ad).norm(), k.norm(), "dlqr K");
    assert!(text.contains("Ts = 0.02 s"), "{text}");

    let (code, text, err) = run(&["lqe", "robot", "--measure", "theta1,theta2", "--format", "numpy"]);
    assert_eq!(code, 0, "{err}");
    let m = numpy_matrices(&text);
    let doc = json(&["lqe", "robot", "--measure", "theta1,theta2"]);
    for name in ["C", "L", "P"] {
        assert_eq!(m[name], matrix(&doc[name]), "lqe: {name}");
    }
    let (a, c, w, v, l, p) = (&m["A"], &m["C"], &m["W"], &m["V"], &m["L"], &m["P"]);
    let v_inv = v.clone().try_inverse().unwrap();
    let filter = a * p + p * a.transpose() - p * c.transpose() * &v_inv * c * p + w;
    close(filter.norm(), (a * p).norm() + w.norm(), "filter ARE");
    close((l - p * c.transpose() * &v_inv).norm(), l.norm(), "L");

    rejects(&["lqr", "robot", "--locus", "q2=1:10:3", "--format", "matlab"], "--locus prints JSON only");
}
