//! Forces from outside (disturbances) against what they must do: the energy balance takes
//! their work, a constant force shifts a linear system's equilibrium by the static solve, a
//! pendulum pushed sideways hangs at `atan(F / m g)`, a grounded body lifts off when the push
//! beats its weight, the linear ghost feels the same force, and seeded noise is reproducible
//! white noise held over its sample time.

// Tests unwrap freely: a failure is the report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use lagrange_lab::dynamics::control::{Disturbance, Kick, Signal};
use lagrange_lab::dynamics::{ControlMode, EventKind, Integrator, Setup, SystemKind, Waveform};
use nalgebra::DVector;

fn push(system: SystemKind, coordinate: &str, signal: Signal) -> Disturbance {
    Disturbance { coordinate: system.forced_coordinate(coordinate).unwrap(), signal }
}

#[test]
fn the_energy_balance_takes_the_work_of_a_force_from_outside() {
    let mut s = Setup::new(SystemKind::Pulleys);
    s.set_init("x", 0.02).unwrap();
    let sine = Signal { waveform: Waveform::Sine, amplitude: 3.0, frequency: 2.0, ..Signal::default() };
    s.control.disturbance = Some(push(SystemKind::Pulleys, "x", sine));
    s.integrator = Integrator::rk4(1e-4);
    let mut sim = s.build().unwrap();
    assert!(sim.conserves_energy());
    let start = sim.energy();
    let mut worked = 0.0_f64;
    for k in 1..=40 {
        sim.advance_to(k as f64 * 0.05).unwrap();
        worked = worked.max(sim.input_work().abs());
        assert!((sim.energy() - start).abs() < 1e-9, "t = {}: drift {}", sim.t(), sim.energy() - start);
    }
    assert!(worked > 1e-3, "the force did work ({worked} J)");
}

#[test]
fn a_constant_force_moves_the_controlled_equilibrium_by_the_static_solve() {
    // The pulleys are linear: under LQR with a constant force F on the mass, the state settles at
    // x_eq - (A - B K)^-1 b F, with b = e_(x_dot) / m.
    let mut s = Setup::new(SystemKind::Pulleys);
    s.control.mode = ControlMode::Lqr;
    let force = 1.5;
    s.control.disturbance = Some(push(SystemKind::Pulleys, "x", Signal::constant(force)));
    let (lin, design) = s.lqr().unwrap();
    let closed = &lin.a - &lin.b * &design.k;
    let mut b = DVector::zeros(6);
    b[3] = 1.0 / s.params[0];
    let shift = -closed.lu().solve(&(b * force)).unwrap();
    let mut sim = s.build().unwrap();
    sim.advance_to(60.0).unwrap();
    let x = DVector::from_column_slice(&sim.state()) - DVector::from_column_slice(&lin.x_eq);
    assert!((&x - &shift).norm() < 1e-6 * shift.norm(), "{x} vs {shift}");
    // The linear model feels the same force: for a linear system it is the same run.
    let mut ghost = s.build_linear().unwrap();
    ghost.advance_to(60.0).unwrap();
    let g = DVector::from_column_slice(&ghost.state()) - DVector::from_column_slice(&lin.x_eq);
    assert!((&g - &shift).norm() < 1e-6 * shift.norm(), "{g} vs {shift}");
}

#[test]
fn a_pendulum_pushed_sideways_hangs_at_the_angle_of_the_forces() {
    let mut s = Setup::new(SystemKind::Pendulum);
    let (m, g) = (s.params[0], s.params[2]);
    let force = 4.0;
    let theta = (force / (m * g)).atan();
    s.set_init("theta", theta).unwrap();
    s.set_init("phi", 0.0).unwrap();
    s.set_init("theta_dot", 0.0).unwrap();
    s.set_init("phi_dot", 0.0).unwrap();
    s.control.disturbance = Some(push(SystemKind::Pendulum, "x", Signal::constant(force)));
    let mut sim = s.build().unwrap();
    sim.advance_to(5.0).unwrap();
    let x = sim.state();
    assert!((x[0] - theta).abs() < 1e-9 && x[2].abs() < 1e-9, "{x:?} (theta {theta})");
    // Without the force it swings.
    s.control.disturbance = None;
    let mut free = s.build().unwrap();
    free.advance_to(0.5).unwrap();
    assert!((free.state()[0] - theta).abs() > 0.05);
}

#[test]
fn a_push_that_beats_the_weight_lifts_a_grounded_body() {
    // The drone's load rests on the ground, the rotor stuck: 3 N up from 0.5 s beats its weight
    // (1.96 N) and the link's push (0.49 N).
    let mut s = Setup::new(SystemKind::Drone);
    let step = Signal { waveform: Waveform::Step, amplitude: 3.0, delay: 0.5, ..Signal::default() };
    s.control.disturbance = Some(push(SystemKind::Drone, "x_m", step));
    let mut sim = s.build().unwrap();
    sim.advance_to(1.0).unwrap();
    let lift = sim.events().iter().find(|e| e.kind == EventKind::Liftoff && e.detail == "load").unwrap();
    assert!((lift.t - 0.5).abs() < 1e-6, "{:?}", sim.events());
    assert!(sim.state()[3] > 0.0);
    // 2 N does not.
    let weak = Signal { amplitude: 2.0, ..step };
    s.control.disturbance = Some(push(SystemKind::Drone, "x_m", weak));
    let mut sim = s.build().unwrap();
    sim.advance_to(1.0).unwrap();
    assert!(sim.events().iter().all(|e| e.kind != EventKind::Liftoff), "{:?}", sim.events());

    // The robot lying on the floor: a torque on the body that beats gravity's lifts it.
    let mut s = Setup::new(SystemKind::Robot);
    let floor = (-s.params[5] / s.params[4]).acos();
    s.set_init("theta2", floor).unwrap();
    let lift = Signal { waveform: Waveform::Step, amplitude: -20.0, delay: 0.2, ..Signal::default() };
    s.control.disturbance = Some(push(SystemKind::Robot, "theta2", lift));
    let mut sim = s.build().unwrap();
    assert!(sim.mode_text().contains("lying on the floor"), "{}", sim.mode_text());
    sim.advance_to(0.5).unwrap();
    let up = sim.events().iter().find(|e| e.kind == EventKind::Liftoff).unwrap();
    assert!((up.t - 0.2).abs() < 1e-6, "{:?}", sim.events());
    assert!(sim.state()[1] < floor);
}

#[test]
fn seeded_noise_is_held_over_its_sample_time_and_repeats() {
    let noise = Signal {
        waveform: Waveform::Noise,
        offset: 0.5,
        amplitude: 2.0,
        frequency: 50.0,
        seed: 77,
        ..Signal::default()
    };
    let values: Vec<f64> = (0..20_000).map(|k| noise.at(k as f64 / 50.0 + 0.01)).collect();
    // Held between edges, a new value at each multiple of 1 / f.
    assert_eq!(noise.at(0.2), noise.at(0.2 + 0.0199));
    assert_eq!(noise.next_edge(0.2 + 0.005), Some(0.22));
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let sd = (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();
    assert!((mean - 0.5).abs() < 4.0 * 2.0 / n.sqrt() && (sd - 2.0).abs() < 0.05, "mean {mean}, sd {sd}");
    // Neighbouring values are uncorrelated.
    let lag: f64 = values.windows(2).map(|w| (w[0] - mean) * (w[1] - mean)).sum::<f64>() / (n - 1.0);
    assert!(lag.abs() < 0.05 * sd * sd, "lag-1 covariance {lag}");
    // The same seed, the same numbers; another seed, others.
    assert_eq!(noise.at(3.3), Signal { ..noise }.at(3.3));
    assert_ne!(noise.at(3.3), Signal { seed: 78, ..noise }.at(3.3));

    // A noisy push on the robot's body under LQR: the run repeats bit for bit, and the
    // controller holds it.
    let mut s = Setup::new(SystemKind::Robot);
    s.control.mode = ControlMode::Lqr;
    let shove = Signal { amplitude: 1.0, frequency: 20.0, offset: 0.0, ..noise };
    s.control.disturbance = Some(push(SystemKind::Robot, "theta2", shove));
    let run = || {
        let mut sim = s.build().unwrap();
        sim.advance_to(4.0).unwrap();
        sim.state()
    };
    let (a, b) = (run(), run());
    assert_eq!(a, b);
    assert!(a[1].abs() < 0.1, "{a:?}");
}

#[test]
fn a_bad_disturbance_is_refused_naming_it() {
    let mut s = Setup::new(SystemKind::Robot);
    assert!(
        SystemKind::Robot.forced_coordinate("theta3").unwrap_err().to_string().contains("theta1, theta2")
    );
    s.control.disturbance = Some(Disturbance { coordinate: 0, signal: Signal::constant(f64::NAN) });
    let e = s.build().unwrap_err().to_string();
    assert!(e.contains("offset of the disturbance on 'theta1' of 'robot'"), "{e}");
    s.control.disturbance = Some(Disturbance { coordinate: 5, signal: Signal::constant(1.0) });
    assert!(s.build().unwrap_err().to_string().contains("no forced coordinate"));
}

#[test]
fn a_scheduled_kick_starts_and_ends_on_time_and_a_restart_replays_it() {
    // The bob at rest at the bottom, kicked sideways by 0.3 N s at t = 0.5 s: nothing moves
    // before (the same bits as without the kick), and it leaves at P / m after.
    let mut s = Setup::new(SystemKind::Pendulum);
    for (name, v) in [("theta", 1e-9), ("theta_dot", 0.0), ("phi_dot", 0.0)] {
        s.set_init(name, v).unwrap();
    }
    let x = SystemKind::Pendulum.forced_coordinate("x").unwrap();
    let quiet = s.clone();
    s.control.kicks = vec![Kick { coordinate: x, impulse: 0.3, at: 0.5 }];
    let (mut kicked, mut still) = (s.build().unwrap(), quiet.build().unwrap());
    kicked.advance_to(0.5).unwrap();
    still.advance_to(0.5).unwrap();
    assert_eq!(kicked.state(), still.state(), "nothing before the kick");
    kicked.advance_to(0.52).unwrap();
    let (m, l) = (s.params[0], s.params[1]);
    let v = l * kicked.state()[2];
    assert!((v - 0.3 / m).abs() < 0.01 * 0.3 / m, "bob speed {v}");
    // It stops at both edges: stepping across them by hand gives the same bits.
    let mut stepped = s.build().unwrap();
    while stepped.t() < 0.52 - 1e-12 {
        stepped.step().unwrap();
    }
    assert_eq!(stepped.t(), 0.52);
    let mut again = s.build().unwrap();
    again.advance_to(0.52).unwrap();
    assert!(
        stepped.state().iter().zip(again.state()).all(|(a, b)| (a - b).abs() < 1e-12),
        "{:?} vs {:?}",
        stepped.state(),
        again.state()
    );
    // A restart replays it.
    let mut replay = kicked.restarted_at(&s.initial_state());
    replay.advance_to(0.52).unwrap();
    assert_eq!(replay.state(), kicked.state());
    // Bad kicks are refused, naming what is wrong.
    s.control.kicks = vec![Kick { coordinate: x, impulse: f64::INFINITY, at: 0.0 }];
    let e = s.build().unwrap_err().to_string();
    assert!(e.contains("impulse of the kick on 'x' of 'pendulum'"), "{e}");
    s.control.kicks = vec![Kick { coordinate: 7, impulse: 1.0, at: 0.0 }];
    assert!(s.build().unwrap_err().to_string().contains("no forced coordinate number 7"));
}

#[test]
fn a_kick_given_in_the_app_joins_the_setup_and_a_restart_replays_it() {
    use lagrange_lab::lab::{Action, Lab, StartOptions};
    let (mut lab, _) = Lab::new(StartOptions { system: SystemKind::Robot, ..StartOptions::default() });
    let mut control = lab.session().setup().control.clone();
    control.mode = ControlMode::Lqr;
    lab.apply(Action::SetControl(Box::new(control))).unwrap();
    lab.tick(0.1);
    let theta2 = SystemKind::Robot.forced_coordinate("theta2").unwrap();
    let at = lab.session().sim().t();
    lab.apply(Action::Kick { coordinate: theta2, impulse: 0.5 }).unwrap();
    assert_eq!(lab.session().setup().control.kicks, vec![Kick { coordinate: theta2, impulse: 0.5, at }]);
    lab.tick(0.3);
    let (t, first) = (lab.session().sim().t(), lab.session().sim().state());
    // The scenario carries it, and a restart gives the same run.
    let text = lab.session().scenario().to_toml();
    assert!(text.contains("[[control.kick]]"), "{text}");
    lab.apply(Action::Reset).unwrap();
    lab.tick(0.1);
    lab.tick(0.3);
    assert_eq!(lab.session().sim().t(), t);
    let logged: Vec<&String> =
        lab.session().log().iter().filter(|l| l.contains("kick of 0.5 N m s on theta2")).collect();
    assert_eq!(logged.len(), 1, "the replayed kick is in the log once: {:?}", lab.session().log());
    let replay = lab.session().sim().state();
    assert!(replay.iter().zip(&first).all(|(a, b)| (a - b).abs() < 1e-9), "{replay:?} vs {first:?}");
    // Forgotten, a restart runs without it.
    lab.apply(Action::ClearKicks).unwrap();
    lab.apply(Action::Reset).unwrap();
    lab.tick(0.1);
    lab.tick(0.3);
    let unkicked = lab.session().sim().state();
    assert!((unkicked[1] - first[1]).abs() > 1e-3, "{unkicked:?} vs {first:?}");
    assert!(lab.session().setup().control.kicks.is_empty());
}

#[test]
fn a_kick_gives_the_impulse_and_a_drag_pulls_the_body_towards_the_pointer() {
    use lagrange_lab::lab::{Action, Drag, Lab, StartOptions};
    // The pendulum at rest at the bottom, kicked sideways by P: the bob leaves at P / m (gravity
    // takes a part of order (g / l) tau^2 over the 10 ms kick).
    let (mut lab, _) = Lab::new(StartOptions { system: SystemKind::Pendulum, ..StartOptions::default() });
    let mut setup = lab.session().setup().clone();
    for (name, v) in [("theta", 1e-9), ("theta_dot", 0.0), ("phi_dot", 0.0)] {
        setup.set_init(name, v).unwrap();
    }
    lab.apply(Action::SetInit(setup.init.clone())).unwrap();
    let (m, l) = (setup.params[0], setup.params[1]);
    let impulse = 0.3;
    let x = SystemKind::Pendulum.forced_coordinate("x").unwrap();
    lab.apply(Action::Kick { coordinate: x, impulse }).unwrap();
    lab.tick(0.02);
    let v = l * lab.session().sim().state()[2];
    assert!((v - impulse / m).abs() < 0.01 * impulse / m, "bob speed {v} after a kick of {impulse} N s");
    assert!(
        lab.apply(Action::Kick { coordinate: x, impulse: f64::NAN })
            .unwrap_err()
            .contains("impulse of the kick on 'x' of 'pendulum' must be finite, within ±1e4 N s")
    );

    // The robot under LQR: held by the body and pulled 0.2 m forward, the body gives a little (the
    // controller holds the wheel's setpoint and leans against the pull); let go, it stands again.
    let (mut lab, _) = Lab::new(StartOptions { system: SystemKind::Robot, ..StartOptions::default() });
    let mut control = lab.session().setup().control.clone();
    control.mode = ControlMode::Lqr;
    lab.apply(Action::SetControl(Box::new(control))).unwrap();
    let handle = lagrange_lab::scene::handles(
        SystemKind::Robot,
        &lab.session().setup().params,
        &lab.session().sim().state(),
    )
    .remove(0);
    let target = handle.position + glam::Vec3::new(0.2, 0.0, 0.0);
    lab.apply(Action::Drag(Some(Drag { handle: "body", target }))).unwrap();
    for _ in 0..100 {
        lab.tick(0.02);
    }
    let pulled = lagrange_lab::scene::handles(
        SystemKind::Robot,
        &lab.session().setup().params,
        &lab.session().sim().state(),
    )
    .remove(0);
    assert!(
        pulled.position.x - handle.position.x > 0.01,
        "the body followed the pull: {} -> {}",
        handle.position,
        pulled.position
    );
    assert!(lab.session().sim().state()[0].abs() > 0.5, "the wheel moved: {:?}", lab.session().sim().state());
    assert!(lab.session().drag_force().is_some());
    lab.apply(Action::Drag(None)).unwrap();
    for _ in 0..400 {
        lab.tick(0.02);
    }
    assert!(lab.session().sim().state()[1].abs() < 0.01, "{:?}", lab.session().sim().state());
    assert!(lab.session().halted().is_none());
}

/// A signal's next edge is the first time at which it has its new value: the float just
/// before it still has the old one (6 times the float below 5/6 rounds to 5, so a square wave of
/// 3 Hz switches there already), over many frequencies and times. A step that ends on the
/// edge then sees, at its end, the value it spans.
#[test]
fn a_signals_edge_is_the_first_time_of_its_new_value() {
    let before = |t: f64| f64::from_bits(t.to_bits() - 1);
    for waveform in [Waveform::Square, Waveform::Noise] {
        for frequency in [0.3, 0.5, 1.0, 3.0, 7.0, 10.0, 12.5, 50.0, 1.0 / 3.0, 333.0] {
            let signal = Signal { waveform, amplitude: 1.0, frequency, seed: 5, ..Signal::default() };
            let mut t = 0.0;
            for _ in 0..400 {
                let edge = signal.next_edge(t).unwrap();
                assert!(edge > t, "{waveform:?} {frequency} Hz: the edge after {t} is {edge}");
                // The value over (t, edge) is the one just after t; it changes at the edge
                // (noise may draw the same value twice: compare the periods).
                let period = |s: f64| {
                    libm::floor(s * frequency * if waveform == Waveform::Square { 2.0 } else { 1.0 })
                };
                assert_eq!(
                    period(before(edge)),
                    period(f64::from_bits(t.to_bits() + 1)),
                    "{waveform:?} {frequency} Hz before {edge}"
                );
                assert!(period(edge) > period(before(edge)), "{waveform:?} {frequency} Hz at {edge}");
                if waveform == Waveform::Square {
                    assert_ne!(signal.at(edge), signal.at(before(edge)));
                }
                t = edge;
            }
        }
    }
}
