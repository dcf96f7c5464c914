//! Regression: a robot balanced under LQR decays towards zero, and after some hundred seconds
//! its state would be subnormal floats, each operation ten to a hundred times slower (measured:
//! 1.4 µs a step instead of 80 ns). Values far below any physical scale are flushed to exactly
//! zero, the same way natively and in wasm.

// Tests unwrap freely: a failure is the report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use lagrange_lab::dynamics::sim::step_factor;
use lagrange_lab::dynamics::{ControlMode, Setup, SystemKind};

#[test]
fn a_balanced_robot_settles_to_exact_zeros_not_subnormals() {
    let mut setup = Setup::new(SystemKind::Robot);
    setup.control.mode = ControlMode::Lqr;
    setup.set_init("theta2", 0.2).unwrap();
    let mut sim = setup.build().unwrap();
    for k in 1..=20 {
        sim.advance_to(k as f64 * 100.0).unwrap();
        let x = sim.state();
        assert!(x.iter().chain(&sim.input()).all(|v| *v == 0.0 || v.is_normal()), "t = {}: {x:?}", sim.t());
    }
    assert!(sim.state().iter().all(|v| *v == 0.0), "after 2000 s the deviation is gone: {:?}", sim.state());
}

#[test]
fn a_rejected_step_shrinks_by_the_controller_factor() {
    // Just over the tolerance: about 0.89 of the step, not "at least halved".
    assert!((step_factor(1.05) - 0.9 * 1.05_f64.powf(-0.2)).abs() < 1e-15);
    assert!(step_factor(1.05) > 0.85);
    assert_eq!(step_factor(1e9), 0.2, "bounded below");
    assert_eq!(step_factor(1e-9), 5.0, "bounded above");
    assert_eq!(step_factor(f64::NAN), 0.2);
}
