//! Hybrid parts: the drone's stuck rotor and ground contact, the robot's fall. Event times are
//! checked against closed forms; contact against penetration at every step.

// Tests unwrap freely: a failure is the report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use lagrange_lab::dynamics::control::Waveform;
use lagrange_lab::dynamics::systems::robot::Posture;
use lagrange_lab::dynamics::systems::{Drone, Robot};
use lagrange_lab::dynamics::{Controller, EventKind, Integrator, Model, Signal, Sim};

fn drone_sim(x0: &[f64], v: f64) -> Sim<Drone, 5, 1> {
    Sim::new(Drone::default(), x0, Controller::constant([v]), Integrator::rk4(5e-4))
}

#[test]
fn rotor_stays_stuck_below_the_breakaway_voltage() {
    let d = Drone::default();
    let x0 = d.default_state();
    let below = 0.999 * d.breakaway_voltage();
    let mut sim = drone_sim(&x0, below);
    sim.advance_to(2.0).unwrap();
    assert_eq!(sim.internal_state()[0], 0.0, "omega must stay exactly 0");
    assert!(sim.events().is_empty(), "{:?}", sim.events());
    for v in [-below, 0.0] {
        let mut sim = drone_sim(&x0, v);
        sim.advance_to(1.0).unwrap();
        assert_eq!(sim.internal_state()[0], 0.0);
    }
}

#[test]
fn rotor_breaks_away_above_it() {
    let d = Drone::default();
    let mut sim = drone_sim(&d.default_state(), 1.01 * d.breakaway_voltage());
    sim.advance_to(1.0).unwrap();
    // Starting above the breakaway voltage, the rotor turns from the first step (the mode at
    // t = 0 is derived from the state, so there is no event to report).
    assert!(sim.internal_state()[0] > 0.0);
    assert!(sim.events().iter().all(|e| e.kind != EventKind::Stick), "{:?}", sim.events());
}

#[test]
fn spin_down_sticks_once_at_the_closed_form_time() {
    // With V = 0 the rotor obeys omega' = -(c omega^2 + a omega + b) for omega > 0, whose time
    // to stop from omega0 is an integral in closed form.
    let d = Drone::default();
    let (a, b, c) = (d.kv * d.kv / (d.j * d.r), d.kv * d.i0 / d.j, d.kd / d.j);
    let omega0 = 300.0_f64;
    let disc = (a * a - 4.0 * b * c).sqrt();
    let (r1, r2) = ((-a + disc) / (2.0 * c), (-a - disc) / (2.0 * c));
    let primitive = |w: f64| ((w - r1) / (w - r2)).abs().ln() / (c * (r1 - r2));
    let t_stop = primitive(omega0) - primitive(0.0);

    let mut x0 = d.default_state();
    x0[0] = omega0;
    let mut sim = drone_sim(&x0, 0.0);
    sim.advance_to(t_stop + 1.0).unwrap();
    let sticks: Vec<_> = sim.events().iter().filter(|e| e.kind == EventKind::Stick).collect();
    assert_eq!(sticks.len(), 1, "exactly one stick, no chatter: {:?}", sim.events());
    assert!((sticks[0].t - t_stop).abs() < 1e-8, "stick at {} vs closed form {t_stop}", sticks[0].t);
    assert_eq!(sim.internal_state()[0], 0.0);
}

#[test]
fn dropped_drone_lands_at_the_free_fall_time_without_penetrating() {
    // Both bodies at rest, link at its rest length, rotor off: they fall together at g, so the
    // load lands at sqrt(2 h / g); then the platform rides the link down and stops above.
    let d = Drone::default();
    let h = 0.8;
    let x0 = [0.0, h + d.l, 0.0, h, 0.0];
    let mut sim = drone_sim(&x0, 0.0);
    let t_land = (2.0 * h / d.g).sqrt();
    for k in 1..=3000 {
        sim.advance_to(k as f64 * 1e-3).unwrap();
        let y = sim.internal_state();
        assert!(y[1] >= 0.0 && y[3] >= 0.0, "penetration at t = {}: {y:?}", sim.time());
    }
    let landing = sim.events().iter().find(|e| e.kind == EventKind::Touchdown && e.detail == "load").unwrap();
    assert!((landing.t - t_land).abs() < 1e-9, "touchdown at {} vs {t_land}", landing.t);
    assert_eq!(sim.internal_state()[3], 0.0);
    assert!(sim.mode().load_grounded);
}

#[test]
fn soft_link_lands_the_platform_too() {
    let mut p = lagrange_lab::dynamics::systems::drone::SPEC.default_params();
    p[8] = 1.0; // k: m g / k = 0.49 m > l, so the platform reaches the ground
    let d = Drone::from_params(&p);
    let x0 = [0.0, 0.5 + d.l, 0.0, 0.5, 0.0];
    let mut sim = Sim::<Drone, 5, 1>::new(d, &x0, Controller::constant([0.0]), Integrator::rk4(5e-4));
    for k in 1..=400 {
        sim.advance_to(k as f64 * 0.01).unwrap();
        let y = sim.internal_state();
        assert!(y[1] >= 0.0 && y[3] >= 0.0, "penetration: {y:?}");
    }
    let landed: Vec<_> =
        sim.events().iter().filter(|e| e.kind == EventKind::Touchdown).map(|e| e.detail).collect();
    assert!(landed.contains(&"load") && landed.contains(&"platform"), "{:?}", sim.events());
    assert_eq!(sim.internal_state()[1], 0.0);
}

#[test]
fn load_lifts_off_when_the_link_pulls_harder_than_its_weight() {
    let d = Drone::default();
    let signal =
        Signal { waveform: Waveform::Step, offset: 0.0, amplitude: 15.0, delay: 0.1, ..Signal::default() };
    let mut sim = Sim::<Drone, 5, 1>::new(
        d.clone(),
        &d.default_state(),
        Controller::open_loop([signal]),
        Integrator::rk4(5e-4),
    );
    sim.advance_to(3.0).unwrap();
    let kinds: Vec<_> = sim.events().iter().map(|e| (e.kind, e.detail)).collect();
    assert_eq!(kinds[0], (EventKind::Breakaway, "rotor"), "{kinds:?}");
    assert!((sim.events()[0].t - 0.1).abs() < 1e-9);
    let lift = *sim.events().iter().find(|e| e.kind == EventKind::Liftoff && e.detail == "load").unwrap();
    // Re-run to the lift-off time: the link force must just balance the load's weight there.
    let mut again = Sim::<Drone, 5, 1>::new(
        d.clone(),
        &d.default_state(),
        Controller::open_loop([signal]),
        Integrator::rk4(5e-4),
    );
    again.advance_to(lift.t).unwrap();
    let y = again.internal_state();
    let link = d.k * (y[1] - y[3] - d.l) + d.c * (y[2] - y[4]);
    assert!((link - d.big_m * d.g).abs() < 1e-6, "link {link} N vs weight {} N", d.big_m * d.g);
    assert!(sim.internal_state()[3] > 0.0, "the load is in the air at 3 s");
}

#[test]
fn robot_falls_and_lies_on_the_floor() {
    let robot = Robot::default();
    let floor = robot.floor_angle().unwrap();
    let mut sim = Sim::<Robot, 4, 1>::new(
        robot.clone(),
        &robot.default_state(),
        Controller::constant([0.0]),
        Integrator::rk4(1e-3),
    );
    for k in 1..=500 {
        sim.advance_to(k as f64 * 0.01).unwrap();
        assert!(sim.internal_state()[1].abs() <= floor, "through the floor: {:?}", sim.internal_state());
    }
    let fell: Vec<_> = sim.events().iter().filter(|e| e.kind == EventKind::Fell).collect();
    assert_eq!(fell.len(), 1, "{:?}", sim.events());
    assert_eq!(sim.mode(), Posture::Fallen { forward: true });
    assert_eq!(sim.internal_state()[1], floor);
    assert_eq!(sim.internal_state()[3], 0.0);
}

/// A body that falls twice left the floor in between, and the log says when: also where the
/// motor's torque lifts it in the very instant it lands (a sampled loop far too slow for its
/// gain, holding -341 N m as the body hits the floor, throws it over to the other side).
#[test]
fn between_two_falls_the_body_lifted_off() {
    let mut setup = lagrange_lab::dynamics::Setup::new(lagrange_lab::dynamics::SystemKind::Robot);
    setup.control.mode = lagrange_lab::dynamics::ControlMode::Lqr;
    setup.control.sampling.sample_rate = Some(5.0);
    let mut sim = setup.build().unwrap();
    // It grows until it leaves the model's range; what matters is what it logged by then.
    let _ = sim.advance_to(1.2);
    let kinds: Vec<EventKind> = sim.events().iter().map(|e| e.kind).collect();
    let falls = kinds.iter().filter(|k| **k == EventKind::Fell).count();
    assert!(falls >= 2, "{kinds:?}");
    for (i, k) in kinds.iter().enumerate().skip(1) {
        if *k == EventKind::Fell {
            let since = kinds[..i].iter().rposition(|k| *k == EventKind::Fell).unwrap();
            assert!(kinds[since..i].contains(&EventKind::Liftoff), "two falls without a lift-off: {kinds:?}");
        }
    }
    // Landing and lifting at once: the same instant.
    let events = sim.events();
    let fell = events.iter().position(|e| e.kind == EventKind::Fell).unwrap();
    assert_eq!(events[fell + 1].kind, EventKind::Liftoff);
    assert_eq!(events[fell + 1].t, events[fell].t);
}
