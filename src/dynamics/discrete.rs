//! Sampled control and estimation: the zero-order-hold discretization of a linear model, the
//! discrete algebraic Riccati equation (DARE), the discrete LQR gain, observability, and the
//! steady-state Kalman gains (continuous and discrete) by duality with the regulator.
//!
//! The matrix exponential and the DARE are written here with additions, multiplications and
//! LU solves only (no transcendental function), so that the gains are the same bits natively and
//! in wasm. The DARE uses the structure-preserving doubling algorithm (Chu, Fan and Lin 2005),
//! which converges quadratically to the stabilizing solution.

use nalgebra::{Complex, DMatrix, DVector};

use super::error::{Error, Result};
use super::format::fmt_complex;
use super::lqr::{
    HiddenMode, lqr, mode_text, selection, uncontrollable_modes, undetectable_modes, unobservable_modes,
    unweighted_modes, unweighted_text,
};
use super::quantity::Quantity;
use super::spectrum::eigenvalues;

/// `e^A` by scaling and squaring: the Taylor series of `A / 2^s` (1-norm at most 1/2, where
/// 18 terms leave less than 1e-21 of relative error) squared `s` times.
pub fn expm(a: &DMatrix<f64>) -> DMatrix<f64> {
    let n = a.nrows();
    let norm = (0..n).map(|j| a.column(j).iter().map(|v| v.abs()).sum::<f64>()).fold(0.0, f64::max);
    let mut squarings = 0;
    let mut scale = 1.0;
    while norm * scale > 0.5 && squarings < 1100 {
        scale *= 0.5;
        squarings += 1;
    }
    let x = a * scale;
    let mut term = DMatrix::<f64>::identity(n, n);
    let mut sum = term.clone();
    for k in 1..=18 {
        term = &term * &x / k as f64;
        sum += &term;
    }
    for _ in 0..squarings {
        sum = &sum * &sum;
    }
    sum
}

/// The zero-order-hold discretization of `x' = A x + B u` with sample period `period` [s]:
/// `x[k+1] = Ad x[k] + Bd u[k]` with `Ad = e^(A T)` and `Bd = (integral_0^T e^(A s) ds) B`, both
/// read off the exponential of `[[A, B], [0, 0]] T`.
pub fn zoh(a: &DMatrix<f64>, b: &DMatrix<f64>, period: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let (n, m) = (a.nrows(), b.ncols());
    let mut block = DMatrix::<f64>::zeros(n + m, n + m);
    block.view_mut((0, 0), (n, n)).copy_from(&(a * period));
    block.view_mut((0, n), (n, m)).copy_from(&(b * period));
    let e = expm(&block);
    (e.view((0, 0), (n, n)).into_owned(), e.view((0, n), (n, m)).into_owned())
}

/// Solves the Stein (discrete Lyapunov) equation `F' X F - X = -C` through its Kronecker form
/// (n <= 16 here), where `F` is stable (every eigenvalue inside the unit circle).
pub(crate) fn stein(f: &DMatrix<f64>, c: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = f.nrows();
    let ft = f.transpose();
    // Column-major vec: vec(F' X F) = (F' ⊗ F') vec X.
    let big = ft.kronecker(&ft) - DMatrix::<f64>::identity(n * n, n * n);
    let rhs = DVector::from_iterator(n * n, c.iter().map(|v| -v));
    let x = big.lu().solve(&rhs)?;
    let x = DMatrix::from_column_slice(n, n, x.as_slice());
    let x = (&x + x.transpose()) * 0.5;
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// `A'XA - X - A'XB (R + B'XB)^-1 B'XA + Q`.
pub fn dare_residual(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    x: &DMatrix<f64>,
) -> Option<DMatrix<f64>> {
    let bxa = b.transpose() * x * a;
    let inner = (r + b.transpose() * x * b).lu().solve(&bxa)?;
    Some(a.transpose() * x * a - x - bxa.transpose() * inner + q)
}

/// The stabilizing solution `X` of the DARE `X = A'XA - A'XB (R + B'XB)^-1 B'XA + Q` (`Q`
/// symmetric positive semidefinite, `R` symmetric positive definite), by the doubling
/// algorithm: `A <- A (I + GH)^-1 A`, `G <- G + A (I + GH)^-1 G A'`, `H <- H + A' (I + HG)^-1 H A`
/// from `A, G = B R^-1 B', H = Q`; `H` converges to `X`. `None` where it does not converge (no
/// stabilizing solution) or the result does not satisfy the equation.
pub fn dare(a: &DMatrix<f64>, b: &DMatrix<f64>, q: &DMatrix<f64>, r: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = a.nrows();
    let eye = DMatrix::<f64>::identity(n, n);
    let r_inv_bt = r.clone().lu().solve(&b.transpose())?;
    let mut ak = a.clone();
    let mut gk = b * r_inv_bt;
    let mut hk = q.clone();
    for _ in 0..200 {
        let w = (&eye + &gk * &hk).lu();
        let w_a = w.solve(&ak)?;
        let w_g = w.solve(&gk)?;
        // (I + HG)^-1 H = H (I + GH)^-1, so H's update needs only W: A' H W^-1 A.
        let h_w_a = &hk * &w_a;
        let next_h = &hk + ak.transpose() * h_w_a;
        let next_g = &gk + &ak * w_g * ak.transpose();
        let next_a = &ak * w_a;
        let change = (&next_h - &hk).norm();
        let size = next_h.norm();
        if !size.is_finite() {
            return None;
        }
        hk = (&next_h + next_h.transpose()) * 0.5;
        gk = (&next_g + next_g.transpose()) * 0.5;
        ak = next_a;
        if change <= 1e-15 * size.max(f64::MIN_POSITIVE) {
            break;
        }
    }
    let residual = dare_residual(a, b, q, r, &hk)?;
    let scale = q.norm() + (a.transpose() * &hk * a).norm();
    (residual.norm() <= 1e-8 * scale.max(f64::MIN_POSITIVE)).then_some(hk)
}

/// A discrete LQR design: `u[k] = -K x[k]` minimizing `sum x'Qx + u'Ru`.
#[derive(Clone, Debug)]
pub struct DlqrDesign {
    pub ad: DMatrix<f64>,
    pub bd: DMatrix<f64>,
    /// Gain (one row per input).
    pub k: DMatrix<f64>,
    /// The DARE's stabilizing solution.
    pub p: DMatrix<f64>,
    /// Eigenvalues of `Ad - Bd K` (inside the unit circle).
    pub closed_loop: Vec<Complex<f64>>,
}

/// `diag(values)`.
pub(crate) fn diagonal(values: &[f64]) -> DMatrix<f64> {
    DMatrix::from_diagonal(&DVector::from_column_slice(values))
}

/// The discrete LQR for the zero-order-hold discretization of `(A, B)` at `period` [s], with
/// diagonal weights `q` (>= 0) and `r` (> 0) that the caller has checked. Fails when no
/// stabilizing solution exists, naming the cause, with the states by their names in
/// `coordinates` (by number where it is empty).
pub fn dlqr(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &[f64],
    r: &[f64],
    period: f64,
    coordinates: &[Quantity],
) -> Result<DlqrDesign> {
    let (ad, bd) = zoh(a, b, period);
    let (q_mat, r_mat) = (diagonal(q), diagonal(r));
    let fail = || {
        if let Some(l) = uncontrollable_modes(a, b, true).first() {
            return Error::Control(format!(
                "(A, B) is not stabilizable: the mode with eigenvalue {} is not reachable from the inputs",
                fmt_complex(l.re, l.im, 6)
            ));
        }
        let hidden = unweighted_modes(a, q);
        if !hidden.is_empty() {
            return Error::Control(format!(
                "no stabilizing discrete LQR: {}",
                unweighted_text(&hidden, coordinates, a.norm() + 1.0)
            ));
        }
        Error::Control(format!(
            "no stabilizing discrete LQR at {} Hz: the sample rate is too low for the dynamics",
            super::format::fmt_short(1.0 / period, 4)
        ))
    };
    let p = dare(&ad, &bd, &q_mat, &r_mat).ok_or_else(fail)?;
    let k = (&r_mat + bd.transpose() * &p * &bd).lu().solve(&(bd.transpose() * &p * &ad)).ok_or_else(fail)?;
    let closed_loop = eigenvalues(&(&ad - &bd * &k)).ok_or_else(fail)?;
    if closed_loop.iter().any(|l| libm::hypot(l.re, l.im) >= 1.0) {
        return Err(fail());
    }
    Ok(DlqrDesign { ad, bd, k, p, closed_loop })
}

/// A steady-state Kalman filter design.
#[derive(Clone, Debug)]
pub struct KalmanDesign {
    /// The measurement matrix (one row per measured coordinate).
    pub c: DMatrix<f64>,
    /// Gain: `x_hat' = A x_hat + B u + L (y - C x_hat)` (continuous), or the update
    /// `x_hat[k] = x_pred + L (y[k] - C x_pred)` (discrete, with `x_pred = Ad x_hat[k-1] + Bd u[k-1]`).
    pub l: DMatrix<f64>,
    /// Steady-state error covariance (discrete: before the update).
    pub p: DMatrix<f64>,
    /// Whether every mode is observable (a design exists as long as the hidden ones are stable).
    pub observable: bool,
    /// Eigenvalues of the estimation error's dynamics: `A - L C`, or `(I - L C) Ad`.
    pub eigenvalues: Vec<Complex<f64>>,
}

/// The error for a measurement from which a mode that does not decay by itself cannot be
/// estimated, naming the mode by its eigenvalue and dominant coordinate.
fn undetectable(hidden: &HiddenMode, coordinates: &[Quantity], measured: &[usize], scale: f64) -> Error {
    let names: Vec<&str> = measured.iter().map(|&i| coordinates[i].name).collect();
    Error::Control(format!(
        "not observable: measuring only {} leaves {} unseen, and it does not decay by itself, so no \
         observer can estimate it; measure '{}' too",
        names.join(", "),
        mode_text(hidden, coordinates, scale),
        coordinates[hidden.coordinate].name,
    ))
}

/// Why no steady-state filter was found (continuous, or sampled every `period` s): a state
/// without process noise can leave an unstable mode unexcited; with every state excited, the
/// Riccati equation was too ill-conditioned for the solver (noise levels far apart, or samples
/// so far apart that the unstable modes grow by many orders between them).
fn no_filter(w: &[f64], v: &[f64], period: Option<f64>) -> Error {
    let which = match period {
        Some(t) => format!("discrete Kalman filter at {} Hz", super::format::fmt_short(1.0 / t, 4)),
        None => "Kalman filter".to_string(),
    };
    if w.contains(&0.0) {
        return Error::Control(format!(
            "no steady-state {which}: the process noise W is zero on some states, which can leave an unstable mode \
             unexcited; give every state a positive process noise"
        ));
    }
    let span = |x: &[f64]| {
        let (lo, hi) = x.iter().fold((f64::INFINITY, 0.0_f64), |(lo, hi), &v| (lo.min(v), hi.max(v)));
        if lo == hi {
            super::format::fmt_short(lo, 3)
        } else {
            format!("{} to {}", super::format::fmt_short(lo, 3), super::format::fmt_short(hi, 3))
        }
    };
    let all = w.iter().chain(v);
    let (lo, hi) = all.fold((f64::INFINITY, 0.0_f64), |(lo, hi), &x| (lo.min(x), hi.max(x)));
    let mut remedies = Vec::new();
    if hi > 1e8 * lo {
        remedies.push("bring the noise levels closer together");
    }
    if period.is_some() {
        remedies.push("sample faster (the unstable modes grow between samples)");
    }
    if remedies.is_empty() {
        remedies.push("try other noise levels");
    }
    Error::Control(format!(
        "no steady-state {which}: its Riccati equation, with W {} and V {}, is too ill-conditioned to solve; {}",
        span(w),
        span(v),
        remedies.join(", or ")
    ))
}

/// The steady-state Kalman gain for `x' = A x + B u + w`, `y = C x + v` with `C` picking
/// `measured` of `coordinates`, process noise `diag(w)` on the state equations and measurement
/// noise `diag(v)`: continuous (`period` `None`, intensities) or for the zero-order-hold
/// discretization at `period` [s] (`w`, `v` the covariances per sample). The caller checks
/// `w >= 0`, `v > 0` and their lengths.
pub fn lqe(
    a: &DMatrix<f64>,
    coordinates: &[Quantity],
    measured: &[usize],
    w: &[f64],
    v: &[f64],
    period: Option<f64>,
) -> Result<KalmanDesign> {
    let n = a.nrows();
    let c = selection(n, measured);
    let scale = a.norm() + 1.0;
    if let Some(h) = undetectable_modes(a, measured).first() {
        return Err(undetectable(h, coordinates, measured, scale));
    }
    let observable = unobservable_modes(a, &c).is_empty();
    match period {
        None => {
            // Duality: the filter's Riccati equation is the regulator's for (A', C', W, V).
            let design = lqr(&a.transpose(), &c.transpose(), w, v, &[]).map_err(|_| no_filter(w, v, None))?;
            let l = design.k.transpose();
            let eigenvalues = eigenvalues(&(a - &l * &c)).unwrap_or_default();
            Ok(KalmanDesign { c, l, p: design.p, observable, eigenvalues })
        }
        Some(t) => {
            let (ad, _) = zoh(a, &DMatrix::zeros(n, 0), t);
            let (w_mat, v_mat) = (diagonal(w), diagonal(v));
            let p = dare(&ad.transpose(), &c.transpose(), &w_mat, &v_mat)
                .ok_or_else(|| no_filter(w, v, Some(t)))?;
            let s = &c * &p * c.transpose() + &v_mat;
            let l = s.lu().solve(&(&c * &p)).map(|x| x.transpose()).ok_or_else(|| {
                Error::Control("the discrete Kalman filter's innovation covariance is singular".into())
            })?;
            let eye = DMatrix::<f64>::identity(n, n);
            let eigenvalues = eigenvalues(&((eye - &l * &c) * &ad)).unwrap_or_default();
            Ok(KalmanDesign { c, l, p, observable, eigenvalues })
        }
    }
}
