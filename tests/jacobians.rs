//! Analytic Jacobians against central finite differences of the equations, at equilibria and
//! at generic points of the state space.

// Tests unwrap freely: a failure is the report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use lagrange_lab::dynamics::Model;
use lagrange_lab::dynamics::systems::{Drone, Pendulum, Pulleys, Robot};

/// Central differences of `public_rhs`, step scaled to each variable.
fn finite_difference<S: Model<N, M>, const N: usize, const M: usize>(
    model: &S,
    x: &[f64],
    u: &[f64],
) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let n = x.len();
    let column = |perturb: &dyn Fn(f64) -> (Vec<f64>, Vec<f64>), scale: f64| {
        let h = 1e-6 * scale.abs().max(1.0);
        let (xp, up) = perturb(h);
        let (xm, um) = perturb(-h);
        let fp = model.public_rhs(&xp, &up);
        let fm = model.public_rhs(&xm, &um);
        fp.iter().zip(&fm).map(|(a, b)| (a - b) / (2.0 * h)).collect::<Vec<f64>>()
    };
    let a = (0..n)
        .map(|j| {
            column(
                &|h| {
                    let mut x2 = x.to_vec();
                    x2[j] += h;
                    (x2, u.to_vec())
                },
                x[j],
            )
        })
        .collect();
    let b = (0..u.len())
        .map(|j| {
            column(
                &|h| {
                    let mut u2 = u.to_vec();
                    u2[j] += h;
                    (x.to_vec(), u2)
                },
                u[j],
            )
        })
        .collect();
    (a, b)
}

fn check<S: Model<N, M>, const N: usize, const M: usize>(model: &S, x: &[f64], u: &[f64]) {
    let (a, b) = model.jacobians(x, u);
    let (fa, fb) = finite_difference(model, x, u);
    let scale = a.iter().fold(1.0_f64, |m, v| m.max(v.abs()));
    for (j, col) in fa.iter().enumerate() {
        for (i, v) in col.iter().enumerate() {
            let err = (a[(i, j)] - v).abs();
            assert!(
                err <= 1e-6 * scale,
                "{}: A[{i}][{j}] = {} vs finite difference {v} at x = {x:?}",
                S::SPEC.name,
                a[(i, j)]
            );
        }
    }
    for (j, col) in fb.iter().enumerate() {
        for (i, v) in col.iter().enumerate() {
            let err = (b[(i, j)] - v).abs();
            assert!(
                err <= 1e-6 * scale.max(b[(i, j)].abs()),
                "{}: B[{i}][{j}] = {} vs {v}",
                S::SPEC.name,
                b[(i, j)]
            );
        }
    }
}

#[test]
fn pulleys_jacobians() {
    let m = Pulleys::default();
    let (x, u) = m.equilibrium(&[0.1]).unwrap();
    check(&m, &x, &u);
    check(&m, &[0.3, -1.0, 2.0, 0.5, -3.0, 4.0], &[1.5]);
}

#[test]
fn pendulum_jacobians_away_from_the_pole() {
    let m = Pendulum::default();
    check(&m, &[0.8, 0.3, 0.7, 2.0], &[]);
    check(&m, &[2.5, -1.0, -0.4, 0.9], &[]);
}

#[test]
fn pendulum_hanging_linearization_is_the_small_angle_oscillator() {
    let m = Pendulum::default();
    let (x, u) = m.equilibrium(&[]).unwrap();
    let (a, _) = m.jacobians(&x, &u);
    assert!((a[(2, 0)] + m.g / m.l).abs() < 1e-15);
    assert_eq!(a[(0, 2)], 1.0);
    assert_eq!(a[(1, 3)], 1.0);
}

#[test]
fn drone_jacobians() {
    let m = Drone::default();
    let (x, u) = m.equilibrium(&[1.0]).unwrap();
    check(&m, &x, &u);
    check(&m, &[800.0, 0.5, 0.2, 0.3, -0.1], &[10.0]);
}

#[test]
fn robot_jacobians() {
    let m = Robot::default();
    let (x, u) = m.equilibrium(&[0.0]).unwrap();
    check(&m, &x, &u);
    check(&m, &[1.0, 0.4, -2.0, 1.5], &[0.7]);
    check(&m, &[0.0, -1.2, 0.3, -0.8], &[-2.0]);
    // Hanging exists where the body clears the floor, r >= L.
    let mut p = Robot::default().params();
    p[5] = 0.5; // r
    let m = Robot::from_params(&p);
    let (x, u) = m.equilibrium(&[0.0, std::f64::consts::PI]).unwrap();
    check(&m, &x, &u);
}
