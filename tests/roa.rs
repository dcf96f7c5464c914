//! Region-of-attraction maps against independent runs of the scalar core: the robot's largest
//! recoverable tilt found by `roa --refine` against a bisection written here, and the map's
//! cells against single runs.

// Tests unwrap freely: a failure is the report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::process::Command;

use lagrange_lab::dynamics::{ControlMode, EventKind, Setup, SystemKind};
use serde_json::Value;

/// The robot under the default LQR (Q = diag(1, 100, 1, 10), R = 1) with |tau| <= 5 N m.
fn robot() -> Setup {
    let mut setup = Setup::new(SystemKind::Robot);
    setup.control.mode = ControlMode::Lqr;
    setup.control.u_max = Some(5.0);
    setup
}

/// What becomes of the robot started at rest except for `theta2`, `theta2_dot`: after 10 s,
/// `recovered` if `|theta2| <= 0.01` and `|theta2_dot| <= 0.01` and it never fell. One plain
/// run of the scalar core.
fn outcome(theta2: f64, theta2_dot: f64) -> &'static str {
    let mut setup = robot();
    setup.init = vec![Some(0.0), Some(theta2), Some(0.0), Some(theta2_dot)];
    let mut sim = setup.build().unwrap();
    if sim.advance_to(10.0).is_err() || sim.events().iter().any(|e| e.kind == EventKind::Fell) {
        return "fell";
    }
    let x = sim.state();
    if x[1].abs() <= 0.01 && x[3].abs() <= 0.01 { "recovered" } else { "not_settled" }
}

fn recovers(theta2: f64) -> bool {
    outcome(theta2, 0.0) == "recovered"
}

/// `roa` of [`robot`]'s setup with `args` (the axes and the rest).
fn robot_roa(args: &[&str]) -> Value {
    roa(&[&["robot", "--control", "lqr", "--u-max", "5"][..], args].concat())
}

fn roa(args: &[&str]) -> Value {
    let out = Command::new(env!("CARGO_BIN_EXE_lagrange-lab")).arg("roa").args(args).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn the_largest_recoverable_tilt_matches_an_independent_bisection() {
    let v = roa(&[
        "robot",
        "--control",
        "lqr",
        "--u-max",
        "5",
        "--x",
        "theta2=-0.6:0.6:121",
        "--y",
        "theta2_dot=0:0:1",
        "--horizon",
        "10",
        "--tol",
        "theta2=0.01",
        "--tol",
        "theta2_dot=0.01",
        "--refine",
    ]);
    assert_eq!((v["x_name"].as_str(), v["y_name"].as_str()), (Some("theta2"), Some("theta2_dot")));
    let boundary: Vec<f64> =
        v["boundary"].as_array().unwrap().iter().map(|p| p["x"].as_f64().unwrap()).collect();
    let largest = boundary.iter().copied().filter(|x| *x > 0.0).fold(f64::NAN, f64::max);
    // The independent search: from a tilt that recovers to one that does not.
    let (mut lo, mut hi) = (0.1, 0.6);
    assert!(recovers(lo) && !recovers(hi));
    while hi - lo > 1e-8 {
        let mid = 0.5 * (lo + hi);
        if recovers(mid) { lo = mid } else { hi = mid }
    }
    assert!((largest - lo).abs() < 1e-5, "roa --refine {largest}, bisection {lo}");
    // Symmetric: the robot is.
    let smallest = boundary.iter().copied().filter(|x| *x < 0.0).fold(f64::NAN, f64::min);
    assert!((smallest + lo).abs() < 1e-5, "negative side {smallest}");
    let fraction = v["recovered_fraction"].as_f64().unwrap();
    assert!(fraction > 0.3 && fraction < 1.0, "{fraction}");
}

#[test]
fn each_cell_is_the_outcome_of_its_own_run() {
    let v = roa(&[
        "robot",
        "--control",
        "lqr",
        "--u-max",
        "5",
        "--x",
        "theta2=-0.5:0.5:5",
        "--y",
        "theta2_dot=-1:1:3",
        "--horizon",
        "10",
        "--tol",
        "theta2=0.01",
        "--tol",
        "theta2_dot=0.01",
    ]);
    let (xs, ys) = (v["x"].as_array().unwrap(), v["y"].as_array().unwrap());
    assert_eq!((xs.len(), ys.len()), (5, 3));
    for (j, row) in v["outcome"].as_array().unwrap().iter().enumerate() {
        for (i, cell) in row.as_array().unwrap().iter().enumerate() {
            let (a, b) = (xs[i].as_f64().unwrap(), ys[j].as_f64().unwrap());
            let want = outcome(a, b);
            assert_eq!(cell.as_str(), Some(want), "start theta2 = {a}, theta2_dot = {b}");
        }
    }
    // The upright start recovers, the extreme corners fall.
    assert_eq!(v["outcome"][1][2], "recovered");
    assert_eq!(v["outcome"][0][0], "fell");
}

/// `count` starts in random directions from `x_eq` (a linear congruential generator from
/// `seed`): on the zone's valid ellipsoid, or inside it at a half, a tenth, a hundredth of it.
fn zone_starts(
    zone: &lagrange_lab::dynamics::roa::SettleZone,
    x_eq: &[f64],
    seed: u64,
    count: usize,
) -> Vec<Vec<f64>> {
    let mut seed = seed;
    (0..count)
        .map(|k| {
            let dir: Vec<f64> = x_eq
                .iter()
                .map(|_| {
                    seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                    (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
                })
                .collect();
            let unit: Vec<f64> = x_eq.iter().zip(&dir).map(|(e, d)| e + d).collect();
            let scale = (zone.valid() / zone.value(&unit)).sqrt() * [1.0, 0.5, 0.1, 0.01][k % 4];
            x_eq.iter().zip(&dir).map(|(e, d)| e + scale * d).collect()
        })
        .collect()
}

/// Checks a settle zone against whole runs of the scalar core: from random points on the valid
/// ellipsoid's surface (and inside it), `V` falls at least at the zone's rate all the way to the
/// horizon; and every start the zone calls settled at a time `t` (the loop does not depend on
/// time, so a start at `t` is a run of `T - t`) ends within the tolerance at the horizon.
/// Returns how many starts it called settled.
fn check_settle_zone(setup: &Setup, tol: &lagrange_lab::dynamics::roa::Tolerance) -> usize {
    use lagrange_lab::dynamics::roa::SettleZone;
    let name = setup.system.name();
    let horizon = 10.0;
    let zone =
        SettleZone::new(setup, tol, horizon).unwrap_or_else(|| panic!("{name}'s LQR loop has a settle zone"));
    let x_eq = setup.linearize().unwrap().x_eq;
    let template = setup.build().unwrap();
    let mut settled = 0;
    for x in zone_starts(&zone, &x_eq, 7, 40) {
        let v0 = zone.value(&x);
        let mut sim = template.restarted_at(&x);
        for step in 1..=100 {
            let t = horizon * step as f64 / 100.0;
            sim.advance_to(t).unwrap();
            let v = zone.value(&sim.state());
            // (Down to where the state's rounding dominates its distance from the equilibrium.)
            assert!(v <= v0 * ((-zone.rate() * t).exp() + 1e-12), "{name} from {x:?}: V {v} at {t}");
            // Started at `horizon - t`, the zone's verdict then must hold at the horizon.
            if zone.settles(horizon - t, &x) {
                settled += 1;
                let end = sim.state();
                for (i, tol) in tol.0.iter().enumerate() {
                    if let Some(tol) = tol {
                        assert!((end[i] - x_eq[i]).abs() <= *tol, "{name}: from {x:?} for {t} s to {end:?}");
                    }
                }
            }
        }
        assert!(sim.events().is_empty(), "{name} from {x:?}: {:?}", sim.events());
    }
    settled
}

#[test]
fn a_run_stopped_in_the_settle_zone_recovers_when_run_to_the_horizon() {
    use lagrange_lab::dynamics::roa::{SettleZone, Tolerance};
    let tol = Tolerance(vec![None, Some(0.01), None, Some(0.01)]);
    assert!(check_settle_zone(&robot(), &tol) > 500);
    for (system, u_max) in [(SystemKind::Drone, None), (SystemKind::Pulleys, Some(1.0))] {
        let mut setup = Setup::new(system);
        setup.control.mode = ControlMode::Lqr;
        setup.control.u_max = u_max;
        let n = setup.spec().states.len();
        assert!(check_settle_zone(&setup, &Tolerance(vec![Some(0.01); n])) > 500, "{}", system.name());
    }
    // No zone where the loop is not the linear model's, or its state is more than the public
    // state and the inputs on their way: an estimate, noise; disturbed; open loop; nor where
    // the inputs on their way are too many (13 samples of delay: 17 states).
    let mut late = robot();
    late.control.sampling.sample_rate = Some(1000.0);
    late.control.sampling.delay = 13;
    assert!(SettleZone::new(&late, &tol, 10.0).is_none());
    late.control.sampling.delay = 12;
    assert!(SettleZone::new(&late, &tol, 10.0).is_some());
    let mut noisy = robot();
    noisy.control.sampling.sample_rate = Some(100.0);
    noisy.control.sampling.noise[1] = 1e-3;
    assert!(SettleZone::new(&noisy, &tol, 10.0).is_none());
    let mut observed = robot();
    observed.control.sampling.observer = lagrange_lab::dynamics::ObserverKind::Kalman;
    assert!(SettleZone::new(&observed, &tol, 10.0).is_none());
    let mut pushed = robot();
    pushed.control.disturbance = Some(lagrange_lab::dynamics::control::Disturbance {
        coordinate: 1,
        signal: lagrange_lab::dynamics::Signal::constant(0.1),
    });
    assert!(SettleZone::new(&pushed, &tol, 10.0).is_none());
    let mut open = robot();
    open.control.mode = ControlMode::OpenLoop;
    assert!(SettleZone::new(&open, &tol, 10.0).is_none());
}

/// A sampled loop's settle zone against whole runs of the scalar core (its samples, its held
/// inputs): from random points on and in the valid ellipsoid, `V` at every sample instant falls
/// at least at the zone's rate; and every start the zone calls settled, at a sample instant
/// `H - t` for a horizon `H` that is not one (`t` ends 0.37 of a period past a sample), ends
/// within the tolerance at `H`, between samples. Returns how many it called settled.
fn check_sampled_settle_zone(setup: &Setup, tol: &lagrange_lab::dynamics::roa::Tolerance) -> usize {
    use lagrange_lab::dynamics::roa::SettleZone;
    let rate = setup.control.sampling.sample_rate.unwrap();
    let what = format!("{} at {rate} Hz", setup.system.name());
    let period = 1.0 / rate;
    let x_eq = setup.linearize().unwrap().x_eq;
    let n = x_eq.len();
    // Samples one tenth of a second apart, and the horizon between two samples.
    let every = (0.1 * rate).round() as u64;
    let horizon = 10.0 + 0.37 * period;
    let zone = SettleZone::new(setup, tol, horizon).unwrap_or_else(|| panic!("{what} has a settle zone"));
    assert!(zone.spread() >= 1.0, "{what}: spread {}", zone.spread());
    // The loop's state: the plant's, then the inputs on their way.
    let delay = setup.control.sampling.delay as usize;
    let inputs = setup.spec().inputs.len();
    assert_eq!(zone.equilibrium().len(), n + delay * inputs, "{what}");
    let template = setup.build().unwrap();
    let mut settled = 0;
    for x in zone_starts(&zone, zone.equilibrium(), 11, 24) {
        let v0 = zone.value(&x);
        // The inputs on their way go in first: the first sample applies the first of them.
        let mut sim = template.restarted_carrying(&x[..n], &x[n..]);
        for step in 1..=100u64 {
            let samples = step * every;
            let t = samples as f64 / rate;
            sim.advance_to(t).unwrap();
            let v = zone.value(&sim.loop_state());
            assert!(v <= v0 * ((-zone.rate() * t).exp() + 1e-12), "{what} from {x:?}: V {v} at {t}");
            // A run from `x` for `t + 0.37 h`: started at the sample instant `H - that`.
            let run = t + 0.37 * period;
            if zone.settles(horizon - run, &x) {
                settled += 1;
                sim.advance_to(run).unwrap();
                let end = sim.state();
                for (i, tol) in tol.0.iter().enumerate() {
                    if let Some(tol) = tol {
                        assert!(
                            (end[i] - x_eq[i]).abs() <= *tol,
                            "{what}: from {x:?} for {run} s to {end:?}"
                        );
                    }
                }
            }
        }
        assert!(sim.events().is_empty(), "{what} from {x:?}: {:?}", sim.events());
    }
    settled
}

#[test]
fn a_sampled_run_stopped_in_its_settle_zone_recovers_when_run_to_the_horizon() {
    use lagrange_lab::dynamics::GainDesign;
    use lagrange_lab::dynamics::roa::Tolerance;
    let tol = Tolerance(vec![None, Some(0.01), None, Some(0.01)]);
    for (rate, gain, delay) in [
        (100.0, GainDesign::Continuous, 0),
        (50.0, GainDesign::Discrete, 0),
        (20.0, GainDesign::Discrete, 0),
        (100.0, GainDesign::Continuous, 1),
        (50.0, GainDesign::Discrete, 3),
    ] {
        let mut setup = robot();
        setup.control.sampling.sample_rate = Some(rate);
        setup.control.sampling.gain_design = gain;
        setup.control.sampling.delay = delay;
        let settled = check_sampled_settle_zone(&setup, &tol);
        assert!(settled > 300, "robot at {rate} Hz, {delay} samples late: {settled}");
    }
    for delay in [0, 2] {
        let mut drone = Setup::new(SystemKind::Drone);
        drone.control.mode = ControlMode::Lqr;
        drone.control.sampling.sample_rate = Some(200.0);
        drone.control.sampling.delay = delay;
        let n = drone.spec().states.len();
        let settled = check_sampled_settle_zone(&drone, &Tolerance(vec![Some(0.01); n]));
        assert!(settled > 300, "drone {delay} samples late: {settled}");
    }
}

/// A sampled map stops its recovered runs early, at sample instants, in the zone; each cell is
/// still the outcome of its own whole run (a plain `advance_to` of the scalar core to the
/// horizon), and each early end is that run's state at that instant, bit for bit: without delay
/// and with one sample of it.
#[test]
fn a_sampled_map_stops_where_it_settled_and_keeps_each_cells_outcome() {
    use lagrange_lab::dynamics::roa::{SettleZone, Tolerance};
    use lagrange_lab::dynamics::{Event, Simulation};
    for delay in [0, 1] {
        let mut setup = robot();
        setup.control.sampling.sample_rate = Some(100.0);
        setup.control.sampling.delay = delay;
        let horizon = 10.0;
        let tol = Tolerance(vec![None, Some(0.01), None, Some(0.01)]);
        let zone = SettleZone::new(&setup, &tol, horizon).unwrap();
        let template = setup.build().unwrap();
        let starts: Vec<Vec<f64>> = (0..7)
            .flat_map(|i| (0..3).map(move |j| vec![0.0, -0.45 + 0.15 * i as f64, 0.0, -0.5 + 0.5 * j as f64]))
            .collect();
        let mut ends = vec![None; starts.len()];
        let mut queue = starts.clone().into_iter().enumerate();
        let mut next = || queue.next();
        let stop = |events: &[Event]| events.iter().any(|e| e.kind == EventKind::Fell);
        let settles = |t: f64, x: &[f64]| zone.settles(t, x);
        let mut done = |i: usize, sim: &dyn Simulation, result: lagrange_lab::dynamics::Result<()>| {
            assert!(result.is_ok(), "{result:?}");
            ends[i] = Some((sim.t(), sim.loop_state(), zone.settles(sim.t(), &sim.loop_state())));
        };
        template.run_batch(horizon, 0, &mut next, &stop, Some(&settles), &mut done);
        let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        let mut early = 0;
        for (start, end) in starts.iter().zip(ends) {
            let (t, state, in_zone) = end.unwrap();
            let mut sim = template.restarted_at(start);
            if t < horizon {
                if !in_zone {
                    sim.advance_to(horizon).unwrap();
                    assert!(stop(sim.events()), "{start:?} stopped at {t} without falling or settling");
                    continue;
                }
                early += 1;
                // At a sample instant (100 Hz), and the whole run's state there, with the inputs
                // on their way.
                assert_eq!((t * 100.0).round() / 100.0, t, "{start:?} stopped at {t}");
                sim.advance_to(t).unwrap();
                assert_eq!(bits(&state), bits(&sim.loop_state()), "{start:?} at {t}");
            }
            sim.advance_to(horizon).unwrap();
            let x = sim.state();
            let recovered = !stop(sim.events()) && x[1].abs() <= 0.01 && x[3].abs() <= 0.01;
            assert_eq!(in_zone || (t == horizon && recovered), recovered, "{start:?} ended at {t}");
        }
        assert!(early >= 5, "{delay} samples late: only {early} runs stopped in the zone");
    }
}

/// A sampled loop's runs go one at a time through the whole simulation (its samples, its
/// adaptive or fixed steps); in a map they stop at the step where the robot falls, and are the
/// whole run's up to there: the same fall, at the same time, and the same end where it does not
/// fall. The whole runs here are plain `advance_to` runs of the scalar core.
#[test]
fn a_sampled_loops_map_stops_a_run_where_it_fell_and_is_the_whole_run_up_to_there() {
    use lagrange_lab::dynamics::{Event, Method, Simulation};
    let fell = |events: &[Event]| events.iter().find(|e| e.kind == EventKind::Fell).map(|e| e.t);
    for method in [Method::Rk4, Method::Dopri5] {
        let mut setup = robot();
        setup.control.sampling.sample_rate = Some(50.0);
        setup.integrator.method = method;
        let template = setup.build().unwrap();
        let starts: Vec<Vec<f64>> = (0..9).map(|k| vec![0.0, -0.8 + 0.2 * k as f64, 0.0, 1.0]).collect();
        let mut ends = vec![None; starts.len()];
        let mut queue = starts.clone().into_iter().enumerate();
        let mut next = || queue.next();
        let stop = |events: &[Event]| fell(events).is_some();
        let mut done = |i: usize, sim: &dyn Simulation, result: lagrange_lab::dynamics::Result<()>| {
            assert!(result.is_ok(), "{result:?}");
            ends[i] = Some((sim.t(), fell(sim.events()), sim.state()));
        };
        template.run_batch(10.0, 0, &mut next, &stop, None, &mut done);
        let mut falls = 0;
        for (start, end) in starts.iter().zip(ends) {
            let (t, fell_at, state) = end.unwrap();
            let mut whole = setup.clone();
            whole.init = start.iter().map(|&v| Some(v)).collect();
            let mut sim = whole.build().unwrap();
            sim.advance_to(10.0).unwrap();
            match fell(sim.events()) {
                Some(at) => {
                    falls += 1;
                    assert_eq!(fell_at.map(f64::to_bits), Some(at.to_bits()), "{method:?} {start:?}");
                    assert!(t < at + 0.1 && t < 10.0, "{method:?} {start:?}: it ran on to t = {t}");
                }
                None => {
                    assert_eq!(fell_at, None, "{method:?} {start:?}");
                    assert_eq!(t, 10.0);
                    let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                    assert_eq!(bits(&state), bits(&sim.state()), "{method:?} {start:?}");
                }
            }
        }
        assert!((1..starts.len()).contains(&falls), "{method:?}: {falls} of {} fell", starts.len());
    }
}

#[test]
fn out_dash_is_standard_output() {
    let dir = std::env::temp_dir().join(format!("lagrange-roa-out-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let run = |format: &str| {
        Command::new(env!("CARGO_BIN_EXE_lagrange-lab"))
            .current_dir(&dir)
            .args(["roa", "robot", "--x", "theta2=0:0.1:2", "--y", "theta2_dot=0:0:1", "--format", format])
            .args(["--out", "-"])
            .output()
            .unwrap()
    };
    let json = run("json");
    assert!(json.status.success(), "{}", String::from_utf8_lossy(&json.stderr));
    let v: Value = serde_json::from_slice(&json.stdout).unwrap();
    assert_eq!(v["x"].as_array().map(Vec::len), Some(2));
    // A picture is not written to standard output: refused, and no file named '-' either way.
    let png = run("png");
    assert_eq!(png.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&png.stderr).contains("--out FILE.png"));
    assert!(!dir.join("-").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_maps_are_refused_by_name() {
    let bad = |args: &[&str], needle: &str| {
        let out = Command::new(env!("CARGO_BIN_EXE_lagrange-lab")).arg("roa").args(args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr).to_string();
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    };
    bad(&["robot", "--x", "theta9=0:1:3", "--y", "theta2_dot=0:0:1"], "theta9");
    bad(&["robot", "--x", "theta2=0:1", "--y", "theta2_dot=0:0:1"], "NAME=MIN:MAX:N");
    bad(&["robot", "--x", "theta2=1:0:3", "--y", "theta2_dot=0:0:1"], "MIN <= MAX");
    bad(&["robot", "--x", "theta2=0:1:3", "--y", "theta2_dot=0:0:1", "--horizon", "-1"], "--horizon");
    bad(&["robot", "--x", "theta2=0:1:3", "--y", "theta2_dot=0:0:1", "--tol", "0"], "--tol");
    bad(&["robot", "--x", "theta2=0:1:3"], "--y");
    bad(&["robot", "--x", "foo=0:1:3", "--y", "theta2_dot=0:0:1"], "--x: unknown state 'foo'");
    bad(
        &["robot", "--x", "theta2=0:1:3", "--y", "theta2_dot=0:0:1", "--tol", "foo=1"],
        "--tol: unknown state",
    );
    // The same state on both axes, even as a line scan (its one value would overwrite the
    // other axis's in every start).
    bad(&["robot", "--x", "theta2=-0.5:0.5:3", "--y", "theta2=0:0:1"], "--x and --y both name theta2");
    // One point is one value; a span too wide for its spacing; more steps than a map may take.
    bad(&["robot", "--x", "theta2=0.1:0.2:1", "--y", "theta2_dot=0:0:1"], "one point needs MIN = MAX");
    bad(&["robot", "--x", "theta2=0:0:1", "--y", "theta2_dot=-1e308:1e308:3"], "beyond what a number holds");
    bad(
        &["robot", "--x", "theta2=0:0:1", "--y", "theta2_dot=0:1:3", "--dt", "1e-9", "--horizon", "10000"],
        "are 3e13 RK4 steps; at most 2e10",
    );
    // Starts the model does not allow: the body inside the floor (|theta2| > acos(-r/L) =
    // 1.7239 rad here; the tilt itself may be any angle), a state out of its range (the
    // pendulum's theta is in [0, pi]).
    bad(
        &["robot", "--x", "theta2=-5:5:8", "--y", "theta2_dot=0:0:1"],
        "theta2 = -5 puts the body below the floor",
    );
    bad(
        &["robot", "--x", "theta2=0:1.8:3", "--y", "theta2_dot=0:0:1"],
        "theta2 = 1.8 puts the body below the floor",
    );
    bad(
        &["pendulum", "--x", "theta=-1:1:5", "--y", "theta_dot=0:0:1"],
        "'theta' of 'pendulum' must be in [0,",
    );
    // Several points on one value; a horizon under a step; a tolerance given twice; a
    // picture's name for text.
    bad(&["robot", "--x", "theta2=0.1:0.1:3", "--y", "theta2_dot=0:0:1"], "3 points need MIN < MAX");
    bad(
        &["robot", "--x", "theta2=0:1:3", "--y", "theta2_dot=0:0:1", "--horizon", "1e-9"],
        "shorter than one step",
    );
    let line = ["robot", "--x", "theta2=0:1:3", "--y", "theta2_dot=0:0:1"];
    bad(&[&line[..], &["--tol", "theta2=0.1", "--tol", "theta2=0.2"]].concat(), "--tol names theta2 twice");
    bad(&[&line[..], &["--tol", "0.1", "--tol", "0.2"]].concat(), "--tol T is given twice");
    bad(&[&line[..], &["--out", "map.png"]].concat(), "names a picture");
    // A bare tolerance bounds the states not named, in either order.
    for tols in [["--tol", "theta2=0.1", "--tol", "0.5"], ["--tol", "0.5", "--tol", "theta2=0.1"]] {
        let v = roa(&[&line[..], &tols[..]].concat());
        assert_eq!(
            (v["tolerance"]["theta2"].as_f64(), v["tolerance"]["theta1"].as_f64()),
            (Some(0.1), Some(0.5))
        );
    }
    // At the floor is a start (lying there).
    let at_floor = format!("theta2=0:{}:3", (-0.061f64 / 0.4).acos());
    roa(&["robot", "--x", &at_floor, "--y", "theta2_dot=0:0:1"]);
}

#[test]
fn csv_has_one_row_per_start() {
    let out = Command::new(env!("CARGO_BIN_EXE_lagrange-lab"))
        .args(["roa", "robot", "--control", "lqr", "--x", "theta2=-0.2:0.2:3", "--y", "theta2_dot=0:1:2"])
        .args(["--format", "csv"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "theta2 [rad],theta2_dot [rad/s],outcome,input_beyond_range");
    assert_eq!(lines.len(), 1 + 6);
    assert!(
        lines[1..].iter().all(|l| [",recovered,", ",fell,", ",not_settled,"].iter().any(|o| l.contains(o))
            && (l.ends_with(",0") || l.ends_with(",1")))
    );
}

/// `--lanes` changes the speed only: one run at a time, every lane width, and the machine's own
/// choice give the same digest of every run's end; a width it does not have is refused (exit 2).
#[test]
fn every_lane_width_gives_the_same_map() {
    let map = |lanes: Option<&str>| {
        let mut args = vec![
            "robot",
            "--control",
            "lqr",
            "--u-max",
            "5",
            "--x",
            "theta2=-0.6:0.6:12",
            "--y",
            "theta2_dot=-3:3:10",
            "--horizon",
            "4",
        ];
        if let Some(lanes) = lanes {
            args.extend(["--lanes", lanes]);
        }
        let v = roa(&args);
        (v["digest"].as_str().unwrap().to_string(), v["outcome"].clone())
    };
    let reference = map(Some("1"));
    for lanes in [None, Some("2"), Some("4"), Some("8"), Some("16"), Some("24"), Some("32")] {
        assert_eq!(map(lanes), reference, "--lanes {lanes:?}");
    }
    for wrong in ["3", "0", "64", "x"] {
        let out = Command::new(env!("CARGO_BIN_EXE_lagrange-lab"))
            .args(["roa", "robot", "--x", "theta2=-0.1:0.1:3", "--y", "theta2_dot=0:0:1", "--lanes", wrong])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "--lanes {wrong}: {err}");
        assert!(err.contains("--lanes"), "--lanes {wrong}: {err}");
    }
}

/// A start on the floor rising from it swings up (it froze there, its rate counted as motion);
/// one lying there at rest is down, "fell", though it never fell.
#[test]
fn a_start_on_the_floor_rises_or_lies_there_fallen() {
    let setup = robot();
    let floor = (-setup.params[5] / setup.params[4]).acos();
    let spec = setup.spec();
    assert_eq!((spec.parameters[5].name, spec.parameters[4].name), ("r", "L"));
    for (theta2, rate) in [(floor, -3.0), (-floor, 3.0)] {
        let mut s = setup.clone();
        s.init = vec![Some(0.0), Some(theta2), Some(0.0), Some(rate)];
        let mut sim = s.build().unwrap();
        sim.advance_to(0.05).unwrap();
        let x = sim.state();
        // Off the floor and on its way up: the angle follows the rate.
        assert!(x[1].abs() < floor - 0.05 && x[1] * theta2 > 0.0, "from {theta2} at {rate} rad/s: {x:?}");
        assert!(!sim.is_down());
    }
    let map = robot_roa(&["--x", &format!("theta2={floor}:{floor}:1"), "--y", "theta2_dot=0:0:1"]);
    assert_eq!(map["outcome"][0][0], "fell", "{map}");
}

/// A constant disturbance moves the state the loop holds (no integral action): the map measures
/// from there, which for a small force is the linear loop's `x_eq - (A - B K)^-1 b F` to first
/// order, and says so. The undisturbed map is unchanged; a varying disturbance says it has no
/// such state.
#[test]
fn a_constant_disturbance_moves_the_state_the_map_measures_from() {
    use lagrange_lab::dynamics::control::{Disturbance, Signal};
    use lagrange_lab::dynamics::roa::{Tolerance, target_state};
    let mut setup = robot();
    let torque = 0.05;
    let body = SystemKind::Robot.forced_coordinate("theta2").unwrap();
    setup.control.disturbance = Some(Disturbance { coordinate: body, signal: Signal::constant(torque) });
    let (lin, design) = setup.lqr().unwrap();
    let closed = &lin.a - &lin.b * &design.k;
    // The disturbance's column: the rate of the linearization with the torque less without.
    let mut pushed = setup.clone();
    pushed.control.mode = ControlMode::OpenLoop;
    let b_force = {
        let mut free = pushed.clone();
        free.control.disturbance = None;
        let rate = |s: &Setup| {
            let mut sim = s.build().unwrap();
            let x0 = sim.state();
            sim.advance_to(1e-6).unwrap();
            sim.state().iter().zip(&x0).map(|(a, b)| (a - b) / 1e-6).collect::<Vec<_>>()
        };
        let (a, b) = (rate(&pushed), rate(&free));
        nalgebra::DVector::from_iterator(4, a.iter().zip(&b).map(|(a, b)| a - b))
    };
    let shift = -closed.lu().solve(&b_force).unwrap();
    let tol = Tolerance(vec![None, Some(0.01), None, Some(0.01)]);
    let (target, note) = target_state(&setup, &lin.x_eq, &tol);
    assert!(
        (target[1] - shift[1]).abs() < 0.02 * shift[1].abs(),
        "theta2 held at {} against {}",
        target[1],
        shift[1]
    );
    assert!(note.as_deref().is_some_and(|n| n.contains("theta2 = ")), "{note:?}");
    // The CLI's map with the push recovers about as much as the one without.
    let line = [
        "--x",
        "theta2=-0.4:0.4:9",
        "--y",
        "theta2_dot=0:0:1",
        "--tol",
        "theta2=0.01",
        "--tol",
        "theta2_dot=0.01",
    ];
    let plain = robot_roa(&line);
    assert!(plain.get("target_note").is_none());
    let disturbed = robot_roa(&[&line[..], &["--disturbance", "theta2=0.05"]].concat());
    assert!(disturbed["target_note"].as_str().is_some_and(|n| n.contains("constant disturbance")));
    let share = |v: &Value| v["recovered_fraction"].as_f64().unwrap();
    assert!(
        share(&disturbed) > 0.5 * share(&plain) && share(&plain) > 0.5,
        "{} / {}",
        share(&disturbed),
        share(&plain)
    );
    // With sensor noise the held state is not found: measured from the equilibrium, and said.
    let mut noisy = setup.clone();
    noisy.control.sampling.sample_rate = Some(100.0);
    noisy.control.sampling.noise[1] = 1e-3;
    let (target, note) = target_state(&noisy, &lin.x_eq, &tol);
    assert_eq!(target, lin.x_eq);
    assert!(note.is_some_and(|n| n.contains("sensor noise")));
    // A varying push holds no state: measured from the equilibrium, and said.
    setup.control.disturbance = Some(Disturbance {
        coordinate: body,
        signal: Signal {
            waveform: lagrange_lab::dynamics::Waveform::Sine,
            amplitude: 0.05,
            ..Signal::default()
        },
    });
    let (target, note) = target_state(&setup, &lin.x_eq, &tol);
    assert_eq!(target, lin.x_eq);
    assert!(note.is_some_and(|n| n.contains("varying")));
}

/// Unsaturated, the controller asks the robot's motor for more than its declared ±50 N m from
/// the map's far corners: `roa` marks exactly the starts whose torque, read at every 1 ms step
/// of a plain run of the whole horizon (the settle zone's early ends included: a run stopped
/// there must not go beyond later), was beyond it, and says so on standard error. Saturated
/// within the range, none.
#[test]
fn the_map_marks_the_starts_whose_input_went_beyond_its_declared_range() {
    let args = ["--x", "theta2=-0.6:0.6:12", "--y", "theta2_dot=-3:3:12", "--tol", "0.01"];
    let cmd = |extra: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_lagrange-lab"))
            .args(["roa", "robot", "--control", "lqr"])
            .args(args)
            .args(extra)
            .output()
            .unwrap()
    };
    let out = cmd(&[]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let map: Value = serde_json::from_slice(&out.stdout).unwrap();
    let (xs, ys) = (map["x"].as_array().unwrap(), map["y"].as_array().unwrap());
    let mut marked = 0;
    for (j, y) in ys.iter().enumerate() {
        for (i, x) in xs.iter().enumerate() {
            let beyond = map["input_beyond_range"][j][i].as_bool().unwrap();
            marked += usize::from(beyond);
            if map["outcome"][j][i] != "recovered" {
                continue;
            }
            let mut setup = Setup::new(SystemKind::Robot);
            setup.control.mode = ControlMode::Lqr;
            setup.init = vec![Some(0.0), x.as_f64(), Some(0.0), y.as_f64()];
            let mut sim = setup.build().unwrap();
            let mut peak = sim.input()[0].abs();
            for k in 1..=10_000 {
                sim.advance_to(k as f64 * 1e-3).unwrap();
                peak = peak.max(sim.input()[0].abs());
            }
            assert_eq!(beyond, peak > 50.0, "start ({x}, {y}): |tau| reached {peak} N m");
        }
    }
    assert!((2..40).contains(&marked), "{marked} of 144 starts marked");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(&format!("warning: in {marked} of the 144 starts"))
            && err.contains("(tau: [-50, 50] N m); saturate |u| <= 50"),
        "{err}"
    );

    let out = cmd(&["--u-max", "50"]);
    let map: Value = serde_json::from_slice(&out.stdout).unwrap();
    let rows = map["input_beyond_range"].as_array().unwrap();
    assert!(rows.iter().flat_map(|r| r.as_array().unwrap()).all(|b| b == false));
    assert!(!String::from_utf8_lossy(&out.stderr).contains("warning"));
    // A saturation beyond the range: the advice is to lower it.
    let out = cmd(&["--u-max", "80"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("lower u_max (80) to 50 or less"));
}
