//! Property tests over random parameters within each system's declared (slider) ranges: no
//! panic, and a finite state after 10 s.

// Tests unwrap freely: a failure is the report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use lagrange_lab::dynamics::{Error, Integrator, Setup, SystemKind};
use proptest::prelude::*;

/// Parameter vectors drawn log-uniformly over the slider range of each parameter (linearly
/// where a range includes zero or negative values).
fn params(kind: SystemKind) -> impl Strategy<Value = Vec<f64>> {
    let spec = kind.spec();
    spec.parameters
        .iter()
        .map(|q| {
            let (lo, hi) = q.slider_range();
            (0.0..=1.0_f64).prop_map(move |s| {
                let v = if lo > 0.0 { lo * (hi / lo).powf(s) } else { lo + (hi - lo) * s };
                q.range.clamp(v)
            })
        })
        .collect::<Vec<_>>()
}

fn run(kind: SystemKind, p: Vec<f64>, integrator: Integrator) -> Result<Vec<f64>, TestCaseError> {
    let mut setup = Setup::new(kind);
    setup.params = p;
    setup.set_integrator(integrator).unwrap();
    let mut sim = match setup.build() {
        Ok(sim) => sim,
        // Parameters can make the default start impossible; that must be an error, not a panic.
        Err(e) => return Err(TestCaseError::reject(e.to_string())),
    };
    match sim.advance_to(10.0) {
        Ok(()) => {}
        // A step too large for stiff parameters: reported, and the state is the last good one.
        Err(Error::Diverged { .. }) if integrator.method == lagrange_lab::dynamics::Method::Rk4 => {}
        Err(e) => return Err(TestCaseError::fail(e.to_string())),
    }
    let x = sim.state();
    prop_assert!(x.iter().all(|v| v.is_finite()), "non-finite state {x:?}");
    Ok(x)
}

fn check(kind: SystemKind) {
    let mut config = ProptestConfig::with_cases(12);
    config.failure_persistence = None;
    proptest!(config, |(p in params(kind))| {
        run(kind, p.clone(), Integrator::dopri5(1e-6, 1e-9))?;
        run(kind, p, Integrator::rk4(kind.spec().default_dt))?;
    });
}

#[test]
fn pulleys_random_parameters() {
    check(SystemKind::Pulleys);
}

#[test]
fn pendulum_random_parameters() {
    check(SystemKind::Pendulum);
}

#[test]
fn drone_random_parameters() {
    check(SystemKind::Drone);
}

#[test]
fn robot_random_parameters() {
    check(SystemKind::Robot);
}
