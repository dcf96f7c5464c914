//! LQR: the Riccati residual, closed-loop stability, a closed form, and the clear errors.

// Tests unwrap freely: a failure is the report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use lagrange_lab::dynamics::lqr::{lqr, riccati_residual};
use lagrange_lab::dynamics::{ControlMode, Error, Setup, SystemKind};
use nalgebra::{DMatrix, dmatrix};

#[test]
fn double_integrator_matches_the_closed_form() {
    // x'' = u, Q = diag(q1, q2), R = r: K = [sqrt(q1/r), sqrt(q2/r + 2 sqrt(q1/r))].
    let a = dmatrix![0.0, 1.0; 0.0, 0.0];
    let b = dmatrix![0.0; 1.0];
    let (q1, q2, r) = (4.0_f64, 3.0_f64, 0.5_f64);
    let d = lqr(&a, &b, &[q1, q2], &[r], &[]).unwrap();
    let k1 = (q1 / r).sqrt();
    let k2 = (q2 / r + 2.0 * k1).sqrt();
    assert!((d.k[(0, 0)] - k1).abs() < 1e-12, "{}", d.k);
    assert!((d.k[(0, 1)] - k2).abs() < 1e-12, "{}", d.k);
}

#[test]
fn scalar_riccati_closed_form() {
    // a p + p a - p^2 b^2 / r + q = 0: p = r (a + sqrt(a^2 + b^2 q / r)) / b^2.
    let (a, b, q, r) = (1.5_f64, 2.0_f64, 3.0_f64, 0.7_f64);
    let d = lqr(&dmatrix![a], &dmatrix![b], &[q], &[r], &[]).unwrap();
    let p = r * (a + (a * a + b * b * q / r).sqrt()) / (b * b);
    assert!((d.p[(0, 0)] - p).abs() < 1e-12 * p);
}

fn check_design(kind: SystemKind) {
    let mut setup = Setup::new(kind);
    setup.control.mode = ControlMode::Lqr;
    let (lin, design) = setup.lqr().unwrap();
    let n = lin.a.nrows();
    let q = DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(&setup.control.q));
    let r_inv = DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(
        setup.control.r.len(),
        setup.control.r.iter().map(|r| 1.0 / r),
    ));
    let res = riccati_residual(&lin.a, &lin.b, &q, &r_inv, &design.p);
    let scale = q.norm() + (lin.a.transpose() * &design.p).norm();
    assert!(res.norm() <= 1e-10 * scale, "{}: residual {} (scale {scale})", kind.name(), res.norm());
    // P symmetric positive definite (Q > 0 here).
    assert!((&design.p - design.p.transpose()).norm() <= 1e-12 * design.p.norm());
    let eig = design.p.clone().symmetric_eigenvalues();
    assert!(eig.iter().all(|l| *l > 0.0), "{}: P eigenvalues {eig}", kind.name());
    // Closed loop A - BK is Hurwitz, computed here independently of the design's own list.
    let closed = &lin.a - &lin.b * &design.k;
    let poles = closed.complex_eigenvalues();
    assert!(poles.iter().all(|l| l.re < 0.0), "{}: closed-loop poles {poles}", kind.name());
    assert_eq!(poles.len(), n);
}

#[test]
fn default_designs_solve_the_riccati_equation_and_stabilize() {
    for kind in [SystemKind::Pulleys, SystemKind::Drone, SystemKind::Robot] {
        check_design(kind);
    }
}

#[test]
fn six_state_design_for_stiff_random_weights() {
    let mut setup = Setup::new(SystemKind::Pulleys);
    for (q, r) in [([1e4, 1e-3, 1.0, 1e2, 1e-2, 1.0], 1e-3), ([1e-6, 1.0, 1e3, 1.0, 1.0, 1e-4], 1e3)] {
        setup.control.q = q.to_vec();
        setup.control.r = vec![r];
        let (lin, design) = setup.lqr().unwrap();
        let closed = &lin.a - &lin.b * &design.k;
        assert!(closed.complex_eigenvalues().iter().all(|l| l.re < 0.0));
        assert!(design.residual < 1e-10, "residual {}", design.residual);
    }
}

#[test]
fn uncontrollable_unstable_mode_is_reported() {
    // Two decoupled unstable modes, one input reaching only the first.
    let a = dmatrix![1.0, 0.0; 0.0, 2.0];
    let b = dmatrix![1.0; 0.0];
    let e = lqr(&a, &b, &[1.0, 1.0], &[1.0], &[]).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("not stabilizable") && msg.contains("2.0"), "{msg}");
}

#[test]
fn unweighted_marginal_mode_is_reported() {
    // Double integrator with no weight at all on position: no stabilizing solution.
    let a = dmatrix![0.0, 1.0; 0.0, 0.0];
    let b = dmatrix![0.0; 1.0];
    let msg = lqr(&a, &b, &[0.0, 1.0], &[1.0], &[]).unwrap_err().to_string();
    assert!(msg.contains("unweighted") && msg.contains("#1"), "{msg}");
}

#[test]
fn invalid_weights_name_the_state() {
    let mut setup = Setup::new(SystemKind::Robot);
    setup.control.q = vec![1.0, -1.0, 1.0, 1.0];
    let msg = setup.lqr().unwrap_err().to_string();
    assert!(msg.contains("'theta2'") && msg.contains(">= 0"), "{msg}");
    setup.control.q = vec![1.0, 1.0];
    let msg = setup.lqr().unwrap_err().to_string();
    assert!(msg.contains("needs 4 weights"), "{msg}");
    setup.control.q = vec![1.0; 4];
    setup.control.r = vec![0.0];
    let msg = setup.lqr().unwrap_err().to_string();
    assert!(msg.contains("'tau'") && msg.contains("> 0"), "{msg}");
}

#[test]
fn pendulum_has_no_input_to_control() {
    let mut setup = Setup::new(SystemKind::Pendulum);
    setup.control.mode = ControlMode::Lqr;
    let e = setup.build().unwrap_err();
    assert!(matches!(e, Error::Unsupported(_)), "{e}");
    assert!(e.to_string().contains("no inputs"), "{e}");
}

#[test]
fn lqr_keeps_the_robot_upright_while_open_loop_falls() {
    let mut setup = Setup::new(SystemKind::Robot);
    let mut open = setup.build().unwrap();
    open.advance_to(5.0).unwrap();
    assert!(open.events().iter().any(|e| e.kind == lagrange_lab::dynamics::EventKind::Fell));

    setup.control.mode = ControlMode::Lqr;
    let mut closed = setup.build().unwrap();
    for k in 1..=50 {
        closed.advance_to(k as f64 * 0.1).unwrap();
        assert!(closed.state()[1].abs() < 0.11, "theta2 = {} at t = {}", closed.state()[1], closed.t());
    }
    assert!(closed.state()[1].abs() < 1e-3, "settles upright: {:?}", closed.state());
}

/// Closed loop at the default RK4 step from the default start, 30 s: it settles at the
/// equilibrium the design linearized about.
fn settles(setup: &Setup) -> f64 {
    let (lin, design) = setup.lqr().unwrap();
    let mut sim = setup.build().unwrap();
    sim.advance_to(30.0).unwrap();
    let x = sim.state();
    let miss = x.iter().zip(&lin.x_eq).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    let scale = lin.x_eq.iter().map(|v| v.abs()).fold(1.0, f64::max);
    assert!(miss < 1e-6 * scale, "{}: {x:?} is not x_eq {:?}", setup.spec().name, lin.x_eq);
    design.closed_loop.iter().map(|e| e.re).fold(f64::INFINITY, f64::min)
}

#[test]
fn every_default_lqr_settles_at_the_default_step() {
    for kind in [SystemKind::Pulleys, SystemKind::Drone, SystemKind::Robot] {
        let mut setup = Setup::new(kind);
        setup.control.mode = ControlMode::Lqr;
        settles(&setup);
    }
}

#[test]
fn stiff_drone_gains_stay_stable_at_the_default_step() {
    // R = 1e-4 puts the fastest closed-loop pole near -2500/s; RK4 at the drone's default step
    // (0.5 ms, |lambda| dt = 1.25, inside RK4's stability region of 2.78) must still settle.
    let mut setup = Setup::new(SystemKind::Drone);
    setup.control.mode = ControlMode::Lqr;
    setup.control.r = vec![1e-4];
    let fastest = settles(&setup);
    assert!((-2600.0..-2400.0).contains(&fastest), "fastest pole {fastest}");
}

/// The robot with a feather of a body (m2 = 1e-7 kg, in its range): the wheel is all but
/// decoupled from the tilt, and the failed design names that mode, not the weights.
#[test]
fn a_feather_of_a_body_is_blamed_on_the_plant_not_the_weights() {
    let mut robot = Setup::new(SystemKind::Robot);
    robot.set_param("m2", 1e-7).unwrap();
    let msg = robot.lqr().unwrap_err().to_string();
    assert!(msg.contains("barely reach") && !msg.contains("closer together"), "{msg}");
    // A body of 10 g is designed for.
    robot.set_param("m2", 1e-2).unwrap();
    assert!(robot.lqr().is_ok());
}

/// A weight of zero is the cause only where the mode it leaves unseen does not decay: the
/// robot's wheel angle (a pure integrator, eigenvalue 0) is named by its name; a zero on the
/// wheel's rate, whose mode the other weights see, still gives a design.
#[test]
fn an_unweighted_mode_is_named_by_its_state() {
    let mut setup = Setup::new(SystemKind::Robot);
    setup.control.q = vec![0.0, 1.0, 1.0, 1.0];
    let msg = setup.lqr().unwrap_err().to_string();
    assert!(
        msg.contains("eigenvalue 0 (mostly 'theta1')") && msg.contains("give 'theta1' a positive weight"),
        "{msg}"
    );
    setup.control.q = vec![1.0, 1.0, 0.0, 1.0];
    let (_, design) = setup.lqr().unwrap();
    assert!(design.closed_loop.iter().all(|l| l.re < 0.0));
    // The discrete design says the same, not that the sample rate is too low.
    setup.control.q = vec![0.0, 1.0, 1.0, 1.0];
    let msg = setup.dlqr(100.0).unwrap_err().to_string();
    assert!(msg.contains("discrete") && msg.contains("give 'theta1' a positive weight"), "{msg}");
    assert!(!msg.contains("sample rate"), "{msg}");
}
