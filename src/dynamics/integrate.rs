//! One-step methods over fixed-size states: classic RK4 (what the app steps in real time) and
//! Dormand–Prince 5(4) with an embedded error estimate (the adaptive integrator).
//!
//! The input is evaluated at every stage, so feedback acts continuously, as the design assumed.

use super::control::Controller;
use super::error::{Error, Field, Result, spelled_enum};
use super::model::Model;

spelled_enum! {
    /// Which integrator steps the simulation.
    pub enum Method ("integrator") {
        /// Classic fixed-step fourth-order Runge–Kutta.
        #[default]
        Rk4 = "rk4",
        /// Adaptive Dormand–Prince 5(4).
        Dopri5 = "dopri5",
    }
}

/// Integrator settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Integrator {
    pub method: Method,
    /// RK4 step [s]; the first trial step of `dopri5` (default: the system's `default_dt`).
    pub dt: f64,
    /// Relative tolerance of `dopri5` (default 1e-8).
    pub rtol: f64,
    /// Absolute tolerance of `dopri5` (default 1e-10).
    pub atol: f64,
}

impl Integrator {
    pub const DEFAULT_RTOL: f64 = 1e-8;
    pub const DEFAULT_ATOL: f64 = 1e-10;

    pub fn rk4(dt: f64) -> Self {
        Self { method: Method::Rk4, dt, rtol: Self::DEFAULT_RTOL, atol: Self::DEFAULT_ATOL }
    }

    pub fn dopri5(rtol: f64, atol: f64) -> Self {
        Self { method: Method::Dopri5, dt: 1e-3, rtol, atol }
    }

    /// Checks the settings: `dt` in (0, 0.1] s; for Dormand–Prince `rtol` in [1e-14, 0.1] and
    /// `atol` in (0, 1].
    pub fn check(&self) -> Result<()> {
        let Self { method, dt, rtol, atol } = *self;
        if !(dt.is_finite() && dt > 0.0 && dt <= 0.1) {
            return Err(Error::setting(Field::Dt, "in (0, 0.1] s", dt));
        }
        if method == Method::Dopri5 {
            if !(rtol.is_finite() && (1e-14..=1e-1).contains(&rtol)) {
                return Err(Error::setting(Field::Rtol, "in [1e-14, 0.1]", rtol));
            }
            if !(atol.is_finite() && atol > 0.0 && atol <= 1.0) {
                return Err(Error::setting(Field::Atol, "in (0, 1]", atol));
            }
        }
        Ok(())
    }
}

#[inline(always)]
fn add_scaled<const N: usize>(y: &[f64; N], h: f64, k: &[f64; N]) -> [f64; N] {
    let mut out = *y;
    for i in 0..N {
        out[i] += h * k[i];
    }
    out
}

/// The derivative with the controller closed around it.
#[inline(always)]
fn f<S: Model<N, M>, const N: usize, const M: usize>(
    model: &S,
    mode: S::Mode,
    ctrl: &Controller<N, M>,
    t: f64,
    y: &[f64; N],
) -> [f64; N] {
    model.rhs(mode, y, &ctrl.eval(t, y))
}

/// One classic RK4 step of size `h` from `(t, y)`.
#[inline]
pub fn rk4_step<S: Model<N, M>, const N: usize, const M: usize>(
    model: &S,
    mode: S::Mode,
    ctrl: &Controller<N, M>,
    t: f64,
    y: &[f64; N],
    h: f64,
) -> [f64; N] {
    let half = 0.5 * h;
    let k1 = f(model, mode, ctrl, t, y);
    let k2 = f(model, mode, ctrl, t + half, &add_scaled(y, half, &k1));
    let k3 = f(model, mode, ctrl, t + half, &add_scaled(y, half, &k2));
    let k4 = f(model, mode, ctrl, t + h, &add_scaled(y, h, &k3));
    weighted(y, h / 6.0, &[1.0, 2.0, 2.0, 1.0], &[k1, k2, k3, k4])
}

/// Dormand–Prince 5(4) (Hairer, Nørsett and Wanner, table 5.2): the nodes, the stage
/// coefficients (row `s` weighs stages `0..s`), the fifth-order weights (which are also the last
/// stage's row: "first same as last"), and the error weights (fifth minus embedded fourth order).
const DP_C: [f64; 7] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];
const DP_A: [[f64; 6]; 6] = [
    [0.0; 6],
    [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0, 0.0, 0.0],
    [9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0, 0.0],
];
const DP_B: [f64; 6] = [35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0];
const DP_E: [f64; 7] =
    [71.0 / 57600.0, 0.0, -71.0 / 16695.0, 71.0 / 1920.0, -17253.0 / 339200.0, 22.0 / 525.0, -1.0 / 40.0];

/// `y + h * sum_j weights_j k_j`, skipping zero weights (they are constants: the compiler drops
/// them, and a zero times an infinite stage would be NaN).
#[inline(always)]
fn weighted<const N: usize, const K: usize>(
    y: &[f64; N],
    h: f64,
    weights: &[f64],
    k: &[[f64; N]; K],
) -> [f64; N] {
    let mut out = *y;
    for i in 0..N {
        let mut acc = 0.0;
        for (w, kj) in weights.iter().zip(k) {
            if *w != 0.0 {
                acc += w * kj[i];
            }
        }
        out[i] += h * acc;
    }
    out
}

/// One Dormand–Prince 5(4) step: the fifth-order solution and the error estimate
/// (fifth minus embedded fourth order), per component.
#[inline]
pub fn dopri5_step<S: Model<N, M>, const N: usize, const M: usize>(
    model: &S,
    mode: S::Mode,
    ctrl: &Controller<N, M>,
    t: f64,
    y: &[f64; N],
    h: f64,
) -> ([f64; N], [f64; N]) {
    let mut k = [[0.0; N]; 7];
    k[0] = f(model, mode, ctrl, t, y);
    for s in 1..6 {
        let stage = weighted(y, h, &DP_A[s][..s], &k);
        k[s] = f(model, mode, ctrl, t + DP_C[s] * h, &stage);
    }
    let y5 = weighted(y, h, &DP_B, &k);
    k[6] = f(model, mode, ctrl, t + h, &y5);
    let err = weighted(&[0.0; N], h, &DP_E, &k);
    (y5, err)
}

/// Root-mean-square of the error scaled by `atol + rtol * |y|`; a step is accepted at <= 1.
pub fn error_norm<const N: usize>(y0: &[f64; N], y1: &[f64; N], err: &[f64; N], rtol: f64, atol: f64) -> f64 {
    let mut sum = 0.0;
    for i in 0..N {
        let scale = atol + rtol * y0[i].abs().max(y1[i].abs());
        let e = err[i] / scale;
        sum += e * e;
    }
    libm::sqrt(sum / N as f64)
}
