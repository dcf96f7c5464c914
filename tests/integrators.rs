//! Integrator accuracy against exact solutions: RK4's fourth order, Dormand–Prince meeting its
//! tolerance, and the pendulum's Cartesian form against the spherical equations of docs/physics.md.

// Tests unwrap freely: a failure is the report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use common::expm;
use lagrange_lab::dynamics::systems::{Pendulum, Pulleys};
use lagrange_lab::dynamics::{Controller, Integrator, Model, Sim};
use nalgebra::{DMatrix, DVector};

mod common;

/// The pulleys are linear: with the holding torque, x(t) = x_eq + exp(A t) (x0 - x_eq).
fn pulleys_exact(model: &Pulleys, x0: &[f64], t: f64) -> Vec<f64> {
    let (x_eq, u_eq) = model.equilibrium(&[0.0]).unwrap();
    let (a, _) = model.jacobians(&x_eq, &u_eq);
    let delta = DVector::from_iterator(6, x0.iter().zip(&x_eq).map(|(a, b)| a - b));
    let phi: DMatrix<f64> = expm(&(a * t));
    let d = phi * delta;
    x_eq.iter().zip(d.iter()).map(|(a, b)| a + b).collect()
}

fn pulleys_error(integrator: Integrator, t_end: f64) -> f64 {
    let model = Pulleys::default();
    // A livelier start than the default: every coordinate displaced, every rate nonzero.
    let (mut x0, _) = model.equilibrium(&[0.0]).unwrap();
    for (i, d) in [0.02, 0.1, -0.2, 0.05, 1.0, -2.0].iter().enumerate() {
        x0[i] += d;
    }
    let u = model.default_input();
    let mut sim = Sim::<Pulleys, 6, 1>::new(model.clone(), &x0, Controller::constant(u), integrator);
    sim.advance_to(t_end).unwrap();
    let exact = pulleys_exact(&model, &x0, t_end);
    sim.internal_state().iter().zip(&exact).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max)
}

#[test]
fn rk4_is_fourth_order_when_dt_halves() {
    let errors: Vec<f64> =
        [8e-3, 4e-3, 2e-3].iter().map(|&dt| pulleys_error(Integrator::rk4(dt), 2.0)).collect();
    for w in errors.windows(2) {
        let ratio = w[0] / w[1];
        assert!((14.0..18.5).contains(&ratio), "error ratio {ratio} (errors {errors:?}); expected ~16");
    }
}

#[test]
fn dopri5_meets_its_tolerance_and_tightens_with_it() {
    let loose = pulleys_error(Integrator::dopri5(1e-6, 1e-9), 3.0);
    let tight = pulleys_error(Integrator::dopri5(1e-10, 1e-13), 3.0);
    // States are O(1) to O(10); a global error within a few tens of rtol is the usual guarantee.
    assert!(loose < 1e-4, "rtol 1e-6 gave error {loose:e}");
    assert!(tight < 1e-8, "rtol 1e-10 gave error {tight:e}");
    assert!(
        tight < loose / 100.0,
        "tightening the tolerance 1e4x cut the error only to {tight:e} from {loose:e}"
    );
}

#[test]
fn pendulum_cartesian_form_agrees_with_the_spherical_equations() {
    // Away from the pole the spherical equations are regular: integrate them with a plain RK4
    // written here, and compare with the simulator's Cartesian integration.
    let model = Pendulum::default();
    let x0 = [0.9, 0.2, 0.3, 1.7];
    let rhs = |x: &[f64; 4]| -> [f64; 4] {
        let v = model.public_rhs(x, &[]);
        [v[0], v[1], v[2], v[3]]
    };
    let dt = 1e-4;
    let mut x = x0;
    for _ in 0..20_000 {
        let add = |a: &[f64; 4], h: f64, k: &[f64; 4]| std::array::from_fn::<f64, 4, _>(|i| a[i] + h * k[i]);
        let k1 = rhs(&x);
        let k2 = rhs(&add(&x, dt / 2.0, &k1));
        let k3 = rhs(&add(&x, dt / 2.0, &k2));
        let k4 = rhs(&add(&x, dt, &k3));
        x = std::array::from_fn(|i| x[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
    }
    let mut sim = Sim::<Pendulum, 6, 0>::new(model, &x0, Controller::constant([]), Integrator::rk4(1e-4));
    sim.advance_to(2.0).unwrap();
    let mut y = [0.0; 4];
    sim.public_state_into(&mut y);
    for i in 0..4 {
        assert!((x[i] - y[i]).abs() < 1e-8, "component {i}: spherical {} vs Cartesian {}", x[i], y[i]);
    }
}

/// The fixed step's steps lie on one grid of `dt`: single steps, one long span and spans cut
/// anywhere on the grid end in the same bits (the output times never change the run).
#[test]
fn single_steps_and_spans_cut_on_the_grid_end_in_the_same_bits() {
    let mut setup = lagrange_lab::dynamics::Setup::new(lagrange_lab::dynamics::SystemKind::Robot);
    setup.control.mode = lagrange_lab::dynamics::ControlMode::Lqr;
    let whole = {
        let mut sim = setup.build().unwrap();
        sim.advance_to(0.5).unwrap();
        sim.state()
    };
    let mut stepped = setup.build().unwrap();
    for _ in 0..500 {
        stepped.step().unwrap();
    }
    let mut cut = setup.build().unwrap();
    for t in [0.001, 0.25, 0.256, 0.3, 0.3 + 0.1, 0.5] {
        cut.advance_to(t).unwrap();
    }
    for (name, x) in
        [("500 single steps", stepped.state()), ("spans cut at 1, 250, 256, 300, 400 ms", cut.state())]
    {
        let same = x.iter().zip(&whole).all(|(a, b)| a.to_bits() == b.to_bits());
        assert!(same, "{name}: {x:?} against {whole:?}");
    }
    assert_eq!(stepped.t(), cut.t());
}

/// A jump of an input inside a step would make RK4 first order there (the drone below was off
/// by 0.5 % in `x_m` after 2 s at 1 ms). Its steps end on each jump, and the step onto one
/// sees at its end the value it spans: fourth order again. The drone under a 3 Hz square wave
/// of voltage (the rotor breaks free at 1/6 s, then a jump every sixth of a second), against
/// Dormand–Prince at a tolerance of 1e-13, which also has to get across the jumps.
#[test]
fn rk4_stays_fourth_order_across_the_jumps_of_an_input() {
    let scenario = "system = \"drone\"\n[control.input.V]\nwaveform = \"square\"\noffset = -5\namplitude = 5\nfrequency = 3\n";
    let run = |integrator: Integrator| {
        let mut setup = lagrange_lab::scenario::Scenario::from_toml(scenario).unwrap().setup;
        setup.set_integrator(integrator).unwrap();
        let mut sim = setup.build().unwrap();
        sim.advance_to(2.0).unwrap();
        sim.state()
    };
    let exact = run(Integrator::dopri5(1e-13, 1e-15));
    let error = |dt: f64| {
        let x = run(Integrator::rk4(dt));
        x.iter().zip(&exact).map(|(a, b)| (a - b).abs() / (1.0 + b.abs())).fold(0.0, f64::max)
    };
    let errors: Vec<f64> = [1e-3, 5e-4, 2.5e-4].into_iter().map(error).collect();
    assert!(errors[0] < 1e-8, "RK4 at 1 ms: {errors:?}");
    for pair in errors.windows(2) {
        let order = (pair[0] / pair[1]).log2();
        assert!(order > 3.5, "halving the step: order {order:.2} ({errors:?})");
    }
}
