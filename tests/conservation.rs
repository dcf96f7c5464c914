//! Conserved quantities: energy of every conservative configuration, and the pendulum's
//! `p_phi`, checked along long runs against their initial values.

// Tests unwrap freely: a failure is the report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use lagrange_lab::dynamics::systems::{Pendulum, Pulleys, Robot};
use lagrange_lab::dynamics::{Controller, Integrator, Model, Sim};

#[test]
fn pendulum_energy_and_p_phi_are_conserved_over_20_s() {
    let model = Pendulum::default();
    let x0 = model.default_state();
    let mut sim =
        Sim::<Pendulum, 6, 0>::new(model.clone(), &x0, Controller::constant([]), Integrator::rk4(1e-3));
    let e0 = sim.energy();
    let p0 = model.p_phi(sim.internal_state());
    let mut worst_e: f64 = 0.0;
    let mut worst_p: f64 = 0.0;
    for k in 1..=200 {
        sim.advance_to(k as f64 * 0.1).unwrap();
        worst_e = worst_e.max((sim.energy() - e0).abs());
        worst_p = worst_p.max((model.p_phi(sim.internal_state()) - p0).abs());
    }
    // |E| is about 8 J and p_phi about 1 kg m^2/s; RK4 at 1 ms keeps both to ~1e-9 relative.
    assert!(worst_e < 1e-8 * e0.abs(), "energy drift {worst_e:e} J from {e0}");
    assert!(worst_p < 1e-8 * p0.abs(), "p_phi drift {worst_p:e} from {p0}");
}

#[test]
fn pulleys_energy_with_constant_torque_is_conserved() {
    let model = Pulleys::default();
    let x0 = model.default_state();
    let u = model.default_input();
    let mut sim = Sim::<Pulleys, 6, 1>::new(model, &x0, Controller::constant(u), Integrator::rk4(1e-3));
    let e0 = sim.energy();
    // RK4 on an oscillator of frequency w changes its energy by about (w h)^6 / 72 of itself per
    // step. Bound the drift by that for the fastest mode and the whole oscillation energy.
    let (x_eq, u_eq) = Pulleys::default().equilibrium(&[0.0]).unwrap();
    let (a, _) = Pulleys::default().jacobians(&x_eq, &u_eq);
    let w_max = a.complex_eigenvalues().iter().map(|l| l.im.abs()).fold(0.0, f64::max);
    let mut at_hold =
        Sim::<Pulleys, 6, 1>::new(Pulleys::default(), &x_eq, Controller::constant(u), Integrator::rk4(1e-3));
    let oscillation_energy = e0 - at_hold.energy();
    let steps = 10_000.0;
    let bound = 3.0 * oscillation_energy * steps * (w_max * 1e-3_f64).powi(6) / 72.0;
    let mut worst: f64 = 0.0;
    for k in 1..=100 {
        sim.advance_to(k as f64 * 0.1).unwrap();
        worst = worst.max((sim.energy() - e0).abs());
    }
    at_hold.advance_to(1.0).unwrap();
    assert!(worst < bound, "energy drift {worst:e} J, RK4 bound {bound:e} J (w_max {w_max})");
}

#[test]
fn robot_without_friction_conserves_energy_while_it_swings() {
    // Hanging-side swing: no floor contact if the body starts below the floor angle and has
    // too little energy to reach it... so use r >= L, where the body clears the floor.
    let mut p = lagrange_lab::dynamics::systems::robot::SPEC.default_params();
    p[6] = 0.0; // b
    p[5] = 0.5; // r >= L: the body never touches the floor
    let model = Robot::from_params(&p);
    let x0 = [0.0, 1.0, 0.5, -0.3];
    let mut sim = Sim::<Robot, 4, 1>::new(model, &x0, Controller::constant([0.3]), Integrator::rk4(1e-3));
    let e0 = sim.energy();
    let mut worst: f64 = 0.0;
    for k in 1..=100 {
        sim.advance_to(k as f64 * 0.1).unwrap();
        worst = worst.max((sim.energy() - e0).abs());
    }
    assert!(sim.events().is_empty(), "no floor contact expected: {:?}", sim.events());
    assert!(worst < 1e-8, "energy drift {worst:e} J (E0 = {e0})");
}

#[test]
fn robot_friction_only_removes_energy() {
    let model = Robot::default();
    let mut sim = Sim::<Robot, 4, 1>::new(
        model.clone(),
        &[0.0, 0.3, 1.0, 0.0],
        Controller::constant([0.0]),
        Integrator::rk4(1e-3),
    );
    let mut last = sim.energy();
    for k in 1..=50 {
        sim.advance_to(k as f64 * 0.01).unwrap();
        let e = sim.energy();
        assert!(e <= last + 1e-12, "energy rose from {last} to {e} at t = {}", sim.time());
        last = e;
    }
}
