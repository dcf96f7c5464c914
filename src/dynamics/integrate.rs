//! One-step methods over fixed-size states: classic RK4 (what the app steps in real time) and
//! Dormand–Prince 5(4) with an embedded error estimate (the adaptive integrator).
//!
//! The input is evaluated at every stage, so feedback acts continuously, as the design assumed.

use std::fmt;
use std::str::FromStr;

use super::control::Controller;
use super::error::{Error, Field, Result, parse_choice};
use super::model::Model;

/// Which integrator steps the simulation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Method {
    /// Classic fixed-step fourth-order Runge–Kutta.
    #[default]
    Rk4,
    /// Adaptive Dormand–Prince 5(4).
    Dopri5,
}

impl Method {
    pub const ALL: [Self; 2] = [Self::Rk4, Self::Dopri5];

    pub fn as_str(self) -> &'static str {
        match self {
            Self::Rk4 => "rk4",
            Self::Dopri5 => "dopri5",
        }
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Method {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self> {
        parse_choice("integrator", s, &Self::ALL.map(|m| (m, m.as_str())))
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

/// `y + h * sum_j c_j k_j`
#[inline(always)]
fn combine<const N: usize, const K: usize>(y: &[f64; N], h: f64, terms: [(f64, &[f64; N]); K]) -> [f64; N] {
    let mut out = *y;
    for i in 0..N {
        let mut acc = 0.0;
        for (c, k) in &terms {
            acc += c * k[i];
        }
        out[i] += h * acc;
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
    combine(y, h / 6.0, [(1.0, &k1), (2.0, &k2), (2.0, &k3), (1.0, &k4)])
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
    let k1 = f(model, mode, ctrl, t, y);
    let k2 = f(model, mode, ctrl, t + h / 5.0, &combine(y, h, [(1.0 / 5.0, &k1)]));
    let k3 = f(model, mode, ctrl, t + 0.3 * h, &combine(y, h, [(3.0 / 40.0, &k1), (9.0 / 40.0, &k2)]));
    let k4 = f(
        model,
        mode,
        ctrl,
        t + 0.8 * h,
        &combine(y, h, [(44.0 / 45.0, &k1), (-56.0 / 15.0, &k2), (32.0 / 9.0, &k3)]),
    );
    let k5 = f(
        model,
        mode,
        ctrl,
        t + 8.0 / 9.0 * h,
        &combine(
            y,
            h,
            [
                (19372.0 / 6561.0, &k1),
                (-25360.0 / 2187.0, &k2),
                (64448.0 / 6561.0, &k3),
                (-212.0 / 729.0, &k4),
            ],
        ),
    );
    let k6 = f(
        model,
        mode,
        ctrl,
        t + h,
        &combine(
            y,
            h,
            [
                (9017.0 / 3168.0, &k1),
                (-355.0 / 33.0, &k2),
                (46732.0 / 5247.0, &k3),
                (49.0 / 176.0, &k4),
                (-5103.0 / 18656.0, &k5),
            ],
        ),
    );
    let y5 = combine(
        y,
        h,
        [
            (35.0 / 384.0, &k1),
            (500.0 / 1113.0, &k3),
            (125.0 / 192.0, &k4),
            (-2187.0 / 6784.0, &k5),
            (11.0 / 84.0, &k6),
        ],
    );
    let k7 = f(model, mode, ctrl, t + h, &y5);
    let zero = [0.0; N];
    let err = combine(
        &zero,
        h,
        [
            (71.0 / 57600.0, &k1),
            (-71.0 / 16695.0, &k3),
            (71.0 / 1920.0, &k4),
            (-17253.0 / 339200.0, &k5),
            (22.0 / 525.0, &k6),
            (-1.0 / 40.0, &k7),
        ],
    );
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
