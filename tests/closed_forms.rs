//! Closed-form special cases, computed independently of the simulator.

// Tests unwrap freely: a failure is the report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::f64::consts::PI;

use lagrange_lab::dynamics::systems::{Drone, Pendulum, Pulleys};
use lagrange_lab::dynamics::{Controller, Integrator, Method, Model, Setup, Sim, SystemKind};

/// Complete elliptic integral of the first kind K(k) by the arithmetic–geometric mean.
fn elliptic_k(k: f64) -> f64 {
    let (mut a, mut g) = (1.0_f64, (1.0 - k * k).sqrt());
    // Quadratic convergence: 8 rounds reach full precision for any k < 1 - 1e-12.
    for _ in 0..8 {
        (a, g) = (0.5 * (a + g), (a * g).sqrt());
    }
    PI / (2.0 * a)
}

#[test]
fn conical_orbit_keeps_theta_fixed() {
    let model = Pendulum::default();
    let theta0 = 0.6_f64;
    let phi_dot = (model.g / (model.l * theta0.cos())).sqrt();
    let x0 = [theta0, 0.0, 0.0, phi_dot];
    let mut sim = Sim::<Pendulum, 6, 0>::new(model, &x0, Controller::constant([]), Integrator::rk4(1e-3));
    let mut x = [0.0; 4];
    for k in 1..=100 {
        sim.advance_to(k as f64 * 0.1).unwrap();
        sim.public_state_into(&mut x);
        assert!((x[0] - theta0).abs() < 1e-9, "theta {} at t = {}", x[0], sim.time());
        assert!((x[3] - phi_dot).abs() < 1e-8, "phi_dot {} vs {phi_dot}", x[3]);
    }
    // phi advances uniformly (and is unwrapped, not folded into (-pi, pi]).
    assert!((x[1] - phi_dot * 10.0).abs() < 1e-7, "phi {} vs {}", x[1], phi_dot * 10.0);
}

#[test]
fn planar_swing_period_matches_the_elliptic_integral() {
    let model = Pendulum::default();
    let theta0 = 1.2_f64;
    let period = 4.0 * (model.l / model.g).sqrt() * elliptic_k((theta0 / 2.0).sin());
    // Start at the turning point; theta returns to theta0 with zero rate after one period.
    // Locate the return by the sign change of theta_dot after half a period.
    let x0 = [theta0, 0.0, 0.0, 0.0];
    let mut sim = Sim::<Pendulum, 6, 0>::new(model, &x0, Controller::constant([]), Integrator::rk4(1e-4));
    sim.advance_to(0.9 * period).unwrap();
    // The bob is back on the start side (y = 0 plane, x > 0) moving toward the turning point:
    // its horizontal velocity along x crosses zero at the period. Find it by bisection on time.
    let vx_at = |t: f64| {
        let mut s = sim.clone();
        s.advance_to(t).unwrap();
        s.internal_state()[3]
    };
    let (mut lo, mut hi) = (0.9 * period, 1.1 * period);
    assert!(vx_at(lo) > 0.0 && vx_at(hi) < 0.0, "bracket");
    for _ in 0..50 {
        let mid = 0.5 * (lo + hi);
        if vx_at(mid) > 0.0 { lo = mid } else { hi = mid }
    }
    let measured = 0.5 * (lo + hi);
    assert!((measured - period).abs() < 1e-8, "period {measured} vs elliptic {period}");
}

#[test]
fn holding_torque_is_m_g_r2_and_holds_the_mass() {
    let model = Pulleys::default();
    let (x_eq, u_eq) = model.equilibrium(&[0.3]).unwrap();
    assert!((u_eq[0] - model.m * model.g * model.r2).abs() < 1e-15);
    // The spring and string stretches of docs/physics.md.
    assert!(((x_eq[0] - model.r1 * x_eq[1]) + model.m * model.g / model.k1).abs() < 1e-12);
    assert!(((model.r1 * x_eq[1] - model.r2 * x_eq[2]) + model.m * model.g / model.k2).abs() < 1e-12);
    // Every derivative vanishes there.
    let f = model.public_rhs(&x_eq, &u_eq);
    assert!(f.iter().all(|v| v.abs() < 1e-12), "{f:?}");
    // And a simulation started there stays there.
    let mut sim =
        Sim::<Pulleys, 6, 1>::new(model, &x_eq, Controller::constant([u_eq[0]]), Integrator::rk4(1e-3));
    sim.advance_to(5.0).unwrap();
    let mut x = [0.0; 6];
    sim.public_state_into(&mut x);
    for (a, b) in x.iter().zip(&x_eq) {
        assert!((a - b).abs() < 1e-9, "{x:?} vs {x_eq:?}");
    }
}

#[test]
fn hover_speed_and_voltage_match_the_formulas() {
    let d = Drone::default();
    let omega = ((d.m + d.big_m) * d.g / d.kt).sqrt();
    let voltage = d.kv * omega + d.r * d.i0 + d.r * d.kd * omega * omega / d.kv;
    assert!((d.hover_omega() - omega).abs() < 1e-9);
    assert!((d.hover_voltage() - voltage).abs() < 1e-12);
    // docs/physics.md quotes about 1107 rad/s and 13.6 V for the defaults.
    assert!((omega - 1107.4).abs() < 0.1, "{omega}");
    assert!((voltage - 13.63).abs() < 0.01, "{voltage}");
    let (x_eq, u_eq) = d.equilibrium(&[2.0]).unwrap();
    assert!((x_eq[1] - x_eq[3] - (d.l + d.big_m * d.g / d.k)).abs() < 1e-12);
    let f = d.public_rhs(&x_eq, &u_eq);
    assert!(f.iter().all(|v| v.abs() < 1e-9), "{f:?}");
}

#[test]
fn drone_hovers_at_the_hover_voltage_open_loop() {
    // Open loop the hover is only marginally stable in altitude, but from the exact hover state
    // at the exact voltage nothing moves.
    let mut setup = Setup::new(SystemKind::Drone);
    let d = Drone::default();
    let (x_eq, u_eq) = d.equilibrium(&[1.0]).unwrap();
    for (q, v) in setup.spec().states.iter().zip(&x_eq) {
        setup.set_init(q.name, *v).unwrap();
    }
    setup.set_input("V", u_eq[0]).unwrap();
    let mut integrator = Integrator::dopri5(1e-10, 1e-12);
    integrator.method = Method::Dopri5;
    setup.set_integrator(integrator).unwrap();
    let mut sim = setup.build().unwrap();
    sim.advance_to(2.0).unwrap();
    let x = sim.state();
    assert!((x[3] - 1.0).abs() < 1e-6, "load height {} after 2 s", x[3]);
    assert!(sim.events().is_empty());
}

#[test]
fn drone_rest_on_the_ground_matches_systems_md() {
    let d = Drone::default();
    let x0 = d.default_state();
    assert_eq!(x0[3], 0.0);
    assert!((x0[1] - (d.l - d.m * d.g / d.k)).abs() < 1e-15);
    let mut sim = Sim::<Drone, 5, 1>::new(d, &x0, Controller::constant([0.0]), Integrator::rk4(5e-4));
    sim.advance_to(3.0).unwrap();
    let x = sim.internal_state();
    assert_eq!(x[0], 0.0, "rotor stays stuck at V = 0");
    assert_eq!(x[3], 0.0, "load stays on the ground");
    assert!((x[1] - x0[1]).abs() < 1e-12, "platform stays on its spring");
}

#[test]
fn display_formatting_rounds_only_the_text() {
    use lagrange_lab::dynamics::spec::fmt_short;
    assert_eq!(fmt_short(9.81 * 0.05, 6), "0.4905");
    assert_eq!(fmt_short(2e-5, 6), "2e-5");
    assert_eq!(fmt_short(1107.3622, 6), "1107.36");
    assert_eq!(fmt_short(-0.1, 6), "-0.1");
    assert_eq!(fmt_short(100000.0, 6), "100000");
    assert_eq!(fmt_short(0.0, 6), "0");
    // A negative zero (a product with zero, a reflected rest) reads as zero.
    assert_eq!(fmt_short(-0.0, 6), "0");
    assert_eq!(lagrange_lab::dynamics::format::fmt_fixed(-0.0, 3), "0.000");
}
