//! Regression: the spherical coordinates are singular at theta = 0; a planar swing goes straight
//! through it and a near-planar one passes arbitrarily close. Both must stay finite and exact.

// Tests unwrap freely: a failure is the report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use lagrange_lab::dynamics::systems::Pendulum;
use lagrange_lab::dynamics::{Controller, Integrator, Sim, Simulation as _};

#[test]
fn planar_swing_through_the_pole_matches_the_planar_pendulum() {
    let model = Pendulum::default();
    let theta0 = 0.5_f64;
    let mut sim = Sim::<Pendulum, 6, 0>::new(
        model.clone(),
        &[theta0, 0.0, 0.0, 0.0],
        Controller::constant([]),
        Integrator::rk4(1e-3),
    );
    // The planar pendulum alpha'' = -(g/l) sin(alpha) with its own RK4, at a finer step.
    let (mut alpha, mut alpha_dot) = (theta0, 0.0_f64);
    let h = 1e-4;
    let f = |a: f64| -(model.g / model.l) * a.sin();
    let e0 = sim.energy();
    let mut x = [0.0; 4];
    for k in 1..=300 {
        for _ in 0..100 {
            let (k1a, k1v) = (alpha_dot, f(alpha));
            let (k2a, k2v) = (alpha_dot + h / 2.0 * k1v, f(alpha + h / 2.0 * k1a));
            let (k3a, k3v) = (alpha_dot + h / 2.0 * k2v, f(alpha + h / 2.0 * k2a));
            let (k4a, k4v) = (alpha_dot + h * k3v, f(alpha + h * k3a));
            alpha += h / 6.0 * (k1a + 2.0 * k2a + 2.0 * k3a + k4a);
            alpha_dot += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        }
        sim.advance_to(k as f64 * 0.01).unwrap();
        let y = sim.internal_state();
        assert!(y.iter().all(|v| v.is_finite()));
        assert!(y[1].abs() < 1e-12, "left the plane: y = {}", y[1]);
        assert!(
            (y[0] - model.l * alpha.sin()).abs() < 1e-8,
            "x {} vs planar {}",
            y[0],
            model.l * alpha.sin()
        );
        sim.public_state_into(&mut x);
        assert!(x.iter().all(|v| v.is_finite()), "public state {x:?}");
        assert!((x[0] - alpha.abs()).abs() < 1e-7, "theta {} vs |alpha| {}", x[0], alpha.abs());
    }
    assert!((sim.energy() - e0).abs() < 1e-9 * e0.abs());
}

#[test]
fn near_planar_swing_passes_the_pole_with_finite_accurate_motion() {
    let model = Pendulum::default();
    let x0 = [0.7, 0.0, 0.0, 1e-7];
    let mut sim =
        Sim::<Pendulum, 6, 0>::new(model.clone(), &x0, Controller::constant([]), Integrator::rk4(1e-3));
    let e0 = sim.energy();
    let p0 = model.p_phi(sim.internal_state());
    // p_phi = m rho v: at the bottom (speed v_max) the bob passes rho = p_phi / (m v_max) from
    // the axis, about 2e-8 m here; each passage swings phi through almost exactly pi.
    let v_max = (2.0 * model.g * model.l * (1.0 - x0[0].cos())).sqrt();
    let rho_min = p0 / (model.m * v_max);
    assert!(rho_min < 3e-8, "{rho_min}");
    let mut x = [0.0; 4];
    for k in 1..=1000 {
        sim.advance_to(k as f64 * 0.005).unwrap();
        sim.public_state_into(&mut x);
        assert!(x.iter().all(|v| v.is_finite()), "t = {}: {x:?}", sim.time());
        // Quarter period ~0.52 s: passages near 0.52, 1.55, 2.59, ... s.
        if k == 200 {
            assert!((x[1] - std::f64::consts::PI).abs() < 1e-2, "phi after one passage: {}", x[1]);
        }
        if k == 400 {
            assert!((x[1] - 2.0 * std::f64::consts::PI).abs() < 2e-2, "phi after two passages: {}", x[1]);
        }
    }
    assert!((sim.energy() - e0).abs() < 1e-9 * e0.abs());
    assert!((model.p_phi(sim.internal_state()) - p0).abs() < 1e-15, "p_phi {p0} drifted");
}

#[test]
fn theta_dot_points_away_from_the_top_at_the_top() {
    // Exactly at the top theta = pi is at its largest: moving away from it, theta decreases.
    let model = Pendulum::default();
    for rate in [0.5, 2.0] {
        let sim = Sim::<Pendulum, 6, 0>::new(
            model.clone(),
            &[std::f64::consts::PI, 0.3, -rate, 0.0],
            Controller::constant([]),
            Integrator::rk4(1e-3),
        );
        let x = sim.state();
        assert!((x[0] - std::f64::consts::PI).abs() < 1e-12, "theta {}", x[0]);
        assert!((x[2] + rate).abs() < 1e-12, "theta_dot {} for a start at -{rate}", x[2]);
    }
    // And at the bottom, away from it theta grows.
    let sim = Sim::<Pendulum, 6, 0>::new(
        model,
        &[0.0, 0.0, 1.5, 0.0],
        Controller::constant([]),
        Integrator::rk4(1e-3),
    );
    assert!((sim.state()[2] - 1.5).abs() < 1e-12);
}
