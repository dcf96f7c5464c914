//! Sampled design against independent mathematics: the matrix exponential and the
//! zero-order hold against closed forms and a fine integration, the discrete Riccati equation
//! against its scalar closed form and against the Riccati difference equation iterated to its
//! fixed point, the Kalman gains against the filter's own Riccati equations, and the clear
//! error for a measurement that cannot see a mode.

// Tests unwrap freely: a failure is the report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use lagrange_lab::dynamics::discrete::{dare, dlqr, expm, lqe, zoh};
use lagrange_lab::dynamics::lqr::lqr;
use lagrange_lab::dynamics::lqr::{selection, unobservable_modes};
use lagrange_lab::dynamics::{ControlMode, Quantity, Range, Setup, SystemKind};
use nalgebra::{DMatrix, DVector, dmatrix};

fn diag(v: &[f64]) -> DMatrix<f64> {
    DMatrix::from_diagonal(&DVector::from_column_slice(v))
}

#[test]
fn the_exponential_of_a_rotation_is_cos_and_sin() {
    for (w, t) in [(1.0_f64, 0.3_f64), (7.0, 2.5), (50.0, 1.0), (1e-3, 1.0)] {
        let e = expm(&(dmatrix![0.0, w; -w, 0.0] * t));
        let (s, c) = (w * t).sin_cos();
        let want = dmatrix![c, s; -s, c];
        assert!((&e - &want).norm() < 1e-12 * (1.0 + w * t), "w t = {}: {e} vs {want}", w * t);
    }
    let e = expm(&dmatrix![-3.0, 0.0; 0.0, 2.0]);
    assert!((e[(0, 0)] - (-3.0_f64).exp()).abs() < 1e-15 && (e[(1, 1)] - 2.0_f64.exp()).abs() < 1e-13);
}

#[test]
fn zero_order_hold_matches_the_closed_forms() {
    // Scalar: Ad = e^(aT), Bd = (e^(aT) - 1) b / a.
    for (a, b, t) in [(-2.0_f64, 3.0_f64, 0.1_f64), (0.7, -1.0, 0.05), (5.0, 2.0, 0.5)] {
        let (ad, bd) = zoh(&dmatrix![a], &dmatrix![b], t);
        let e = (a * t).exp();
        assert!((ad[(0, 0)] - e).abs() < 1e-14 * e, "{a} {t}");
        assert!((bd[(0, 0)] - (e - 1.0) * b / a).abs() < 1e-13 * (e * b.abs()), "{a} {t}");
    }
    // Double integrator: Ad = [[1, T], [0, 1]], Bd = [T^2 / 2, T].
    let t = 0.01;
    let (ad, bd) = zoh(&dmatrix![0.0, 1.0; 0.0, 0.0], &dmatrix![0.0; 1.0], t);
    assert!((&ad - dmatrix![1.0, t; 0.0, 1.0]).norm() < 1e-16);
    assert!((&bd - dmatrix![t * t / 2.0; t]).norm() < 1e-17);
}

/// RK4 with many small steps of `x' = A x + B u` over one period from `x0` with `u` held.
fn integrate(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    x0: &DVector<f64>,
    u: &DVector<f64>,
    t: f64,
) -> DVector<f64> {
    let steps = 20_000;
    let h = t / steps as f64;
    let f = |x: &DVector<f64>| a * x + b * u;
    let mut x = x0.clone();
    for _ in 0..steps {
        let k1 = f(&x);
        let k2 = f(&(&x + &k1 * (h / 2.0)));
        let k3 = f(&(&x + &k2 * (h / 2.0)));
        let k4 = f(&(&x + &k3 * h));
        x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
    }
    x
}

#[test]
fn zero_order_hold_of_the_robot_is_one_period_of_its_linear_model() {
    let mut setup = Setup::new(SystemKind::Robot);
    setup.control.mode = ControlMode::Lqr;
    let lin = setup.linearize().unwrap();
    let t = 0.02;
    let (ad, bd) = zoh(&lin.a, &lin.b, t);
    let x0 = DVector::from_column_slice(&[0.1, -0.05, 0.3, 0.2]);
    let u = DVector::from_column_slice(&[0.4]);
    let want = integrate(&lin.a, &lin.b, &x0, &u, t);
    let got = &ad * &x0 + &bd * &u;
    assert!((&got - &want).norm() < 1e-12 * want.norm(), "{got} vs {want}");
}

#[test]
fn scalar_dare_matches_its_closed_form() {
    // x = a^2 x - a^2 b^2 x^2 / (r + b^2 x) + q, i.e. b^2 x^2 + (r (1 - a^2) - q b^2) x - q r = 0.
    for (a, b, q, r) in [(1.2_f64, 0.5_f64, 2.0_f64, 0.3_f64), (0.5, 1.0, 1.0, 1.0), (3.0, 0.1, 0.01, 5.0)] {
        let x = dare(&dmatrix![a], &dmatrix![b], &dmatrix![q], &dmatrix![r]).unwrap()[(0, 0)];
        let (qa, qb, qc) = (b * b, r * (1.0 - a * a) - q * b * b, -q * r);
        let want = (-qb + (qb * qb - 4.0 * qa * qc).sqrt()) / (2.0 * qa);
        assert!((x - want).abs() < 1e-10 * want, "{a} {b} {q} {r}: {x} vs {want}");
    }
}

/// The Riccati difference equation `P <- A'PA - A'PB (R + B'PB)^-1 B'PA + Q` from `P = Q`,
/// iterated until it stops moving: the fixed point is the DARE's stabilizing solution.
fn value_iteration(a: &DMatrix<f64>, b: &DMatrix<f64>, q: &DMatrix<f64>, r: &DMatrix<f64>) -> DMatrix<f64> {
    let mut p = q.clone();
    for _ in 0..2_000_000 {
        let s = r + b.transpose() * &p * b;
        let gain = s.try_inverse().unwrap() * b.transpose() * &p * a;
        let next = a.transpose() * &p * a - a.transpose() * &p * b * gain + q;
        let change = (&next - &p).norm();
        p = next;
        if change < 1e-13 * p.norm() {
            return p;
        }
    }
    panic!("the Riccati difference equation did not settle");
}

#[test]
fn dlqr_of_the_robot_is_the_fixed_point_of_the_riccati_recursion() {
    let mut setup = Setup::new(SystemKind::Robot);
    setup.control.mode = ControlMode::Lqr;
    let lin = setup.linearize().unwrap();
    let (q, r) = (setup.control.q.clone(), setup.control.r.clone());
    for rate in [50.0, 200.0] {
        let design = dlqr(&lin.a, &lin.b, &q, &r, 1.0 / rate, lin.coordinates).unwrap();
        let p = value_iteration(&design.ad, &design.bd, &diag(&q), &diag(&r));
        assert!((&design.p - &p).norm() < 1e-7 * p.norm(), "{rate} Hz: {} vs {p}", design.p);
        let s = diag(&r) + design.bd.transpose() * &p * &design.bd;
        let k = s.try_inverse().unwrap() * design.bd.transpose() * &p * &design.ad;
        assert!((&design.k - &k).norm() < 1e-7 * k.norm(), "{rate} Hz: {} vs {k}", design.k);
        let closed = &design.ad - &design.bd * &design.k;
        assert!(closed.complex_eigenvalues().iter().all(|l| l.re.hypot(l.im) < 1.0));
    }
}

#[test]
fn dlqr_tends_to_the_continuous_lqr_as_the_period_shrinks() {
    let a = dmatrix![0.0, 1.0; 2.0, -0.5];
    let b = dmatrix![0.0; 1.0];
    let (q, r) = ([3.0, 1.0], [0.5]);
    let k = lqr(&a, &b, &q, &r, &[]).unwrap().k;
    let mut last = f64::INFINITY;
    // With `Q T` and `R T` the sum approximates the integral: the gain's error shrinks like T.
    for t in [1e-1, 1e-2, 1e-3] {
        let qd: Vec<f64> = q.iter().map(|v| v * t).collect();
        let rd: Vec<f64> = r.iter().map(|v| v * t).collect();
        let kd = dlqr(&a, &b, &qd, &rd, t, &[]).unwrap().k;
        let err = (&kd - &k).norm() / k.norm();
        assert!(err < last / 5.0, "T = {t}: error {err} after {last}");
        last = err;
    }
    assert!(last < 1e-2);
}

#[test]
fn continuous_kalman_gain_solves_the_filter_riccati_equation() {
    // Scalar: 2 a p - p^2 / v + w = 0, p = v (a + sqrt(a^2 + w / v)), L = p / v.
    let q = Quantity::new("x", "m", 0.0, Range::any(), "");
    let (a, w, v) = (0.8_f64, 2.0_f64, 0.1_f64);
    let k = lqe(&dmatrix![a], &[q], &[0], &[w], &[v], None).unwrap();
    let p = v * (a + (a * a + w / v).sqrt());
    assert!((k.l[(0, 0)] - p / v).abs() < 1e-10 * p / v, "{} vs {}", k.l, p / v);

    // The robot measuring both angles: A P + P A' - P C' V^-1 C P + W = 0, A - L C stable.
    let mut setup = Setup::new(SystemKind::Robot);
    setup.control.mode = ControlMode::Lqr;
    let lin = setup.linearize().unwrap();
    let (w, v) = ([1e-3, 1e-3, 1e-2, 1e-2], [1e-4, 1e-4]);
    let k = lqe(&lin.a, lin.coordinates, &[0, 1], &w, &v, None).unwrap();
    let c = selection(4, &[0, 1]);
    let p = &k.p;
    let res = &lin.a * p + p * lin.a.transpose()
        - p * c.transpose() * diag(&v).try_inverse().unwrap() * &c * p
        + diag(&w);
    assert!(res.norm() < 1e-8 * (p.norm() * lin.a.norm()), "residual {}", res.norm());
    assert!((&k.l - p * c.transpose() * diag(&v).try_inverse().unwrap()).norm() < 1e-9 * k.l.norm());
    assert!(k.observable);
    assert!((&lin.a - &k.l * &c).complex_eigenvalues().iter().all(|l| l.re < 0.0));
}

#[test]
fn discrete_kalman_gain_is_the_fixed_point_of_the_covariance_recursion() {
    let mut setup = Setup::new(SystemKind::Drone);
    setup.control.mode = ControlMode::Lqr;
    let lin = setup.linearize().unwrap();
    let n = lin.a.nrows();
    let names: Vec<&str> = lin.coordinates.iter().map(|q| q.name).collect();
    let measured: Vec<usize> =
        ["omega", "x_m"].iter().map(|m| names.iter().position(|n| n == m).unwrap()).collect();
    let t = 0.005;
    let w: Vec<f64> = vec![1e-6; n];
    let v = [1e-2, 1e-8];
    let k = lqe(&lin.a, lin.coordinates, &measured, &w, &v, Some(t)).unwrap();
    // Predict-update recursion of the covariance before the update, from P = W.
    let (ad, _) = zoh(&lin.a, &DMatrix::zeros(n, 0), t);
    let c = selection(n, &measured);
    let mut p = diag(&w);
    for _ in 0..1_000_000 {
        let s = &c * &p * c.transpose() + diag(&v);
        let gain = &p * c.transpose() * s.try_inverse().unwrap();
        let updated = (DMatrix::identity(n, n) - &gain * &c) * &p;
        let next = &ad * updated * ad.transpose() + diag(&w);
        let change = (&next - &p).norm();
        p = next;
        if change < 1e-15 * p.norm() {
            break;
        }
    }
    assert!((&k.p - &p).norm() < 1e-6 * p.norm(), "{} vs {p}", k.p);
    let gain = &p * c.transpose() * (&c * &p * c.transpose() + diag(&v)).try_inverse().unwrap();
    assert!((&k.l - &gain).norm() < 1e-6 * gain.norm(), "{} vs {gain}", k.l);
    assert!(k.eigenvalues.iter().all(|l| l.re.hypot(l.im) < 1.0));
}

#[test]
fn a_measurement_that_cannot_see_the_wheel_angle_is_refused_naming_it() {
    let mut setup = Setup::new(SystemKind::Robot);
    setup.control.mode = ControlMode::Lqr;
    let lin = setup.linearize().unwrap();
    let theta2_dot = lin.coordinates.iter().position(|q| q.name == "theta2_dot").unwrap();
    let hidden = unobservable_modes(&lin.a, &selection(4, &[theta2_dot]));
    assert!(!hidden.is_empty());
    let err = lqe(&lin.a, lin.coordinates, &[theta2_dot], &[1.0; 4], &[1.0], None).unwrap_err().to_string();
    assert!(
        err.contains("not observable") && err.contains("'theta1'") && err.contains("theta2_dot"),
        "{err}"
    );
    // Measuring the angles sees everything.
    assert!(unobservable_modes(&lin.a, &selection(4, &[0, 1])).is_empty());
}
