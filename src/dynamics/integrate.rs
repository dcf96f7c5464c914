//! One-step methods over fixed-size states: classic RK4 (what the app steps in real time) and
//! Dormand–Prince 5(4) with an embedded error estimate (the adaptive integrator).
//!
//! The input is evaluated at every stage, so feedback acts continuously, as the design assumed.

use super::control::{Controller, Disturbance};
use super::error::{Error, Field, Result, spelled_enum};
use super::model::{External, Model};
use super::trig;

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

/// What the integrators step: a model in one mode with its controller closed around it. The
/// input is evaluated at every stage, so feedback acts continuously, as the design assumed.
pub struct ClosedLoop<'a, S: Model<N, M>, const N: usize, const M: usize> {
    pub model: &'a S,
    pub mode: S::Mode,
    pub controller: &'a Controller<N, M>,
    /// A force from outside, where one acts.
    pub disturbance: Option<&'a Disturbance>,
    /// Constant forces from outside (a drag with the pointer), where they act.
    pub push: Option<External>,
    /// The signals (the open-loop inputs, the disturbance's) are taken at `min(t, until)` [s]:
    /// a step that ends on a jump of one has `until` just before the jump, so that its last
    /// stage sees the value the step spans (the left limit), not the next one. Infinite
    /// otherwise.
    pub until: f64,
}

impl<S: Model<N, M>, const N: usize, const M: usize> ClosedLoop<'_, S, N, M> {
    /// `dy/dt` at time `t` [s], and the power the inputs (and a disturbance) put in [W].
    #[inline(always)]
    pub fn derivative(&self, t: f64, y: &[f64; N]) -> ([f64; N], f64) {
        let t = t.min(self.until);
        let u = self.controller.eval(t, y);
        match (self.disturbance, self.push) {
            (None, None) => (self.model.rhs(self.mode, y, &u), self.model.input_power(y, &u)),
            (d, push) => {
                let external = external_at(d, push, t);
                let model = self.model.with_external(external);
                let power = model.input_power(y, &u) + model.external_power(y, external);
                (model.rhs(self.mode, y, &u), power)
            }
        }
    }
}

impl<S: Model<N, M>, const N: usize, const M: usize> ClosedLoop<'_, S, N, M> {
    /// [`ClosedLoop::derivative`] with `(sin, cos)` of the model's [`Model::trig_state`] given.
    #[inline(always)]
    pub fn derivative_at(&self, t: f64, y: &[f64; N], sin_cos: (f64, f64)) -> ([f64; N], f64) {
        let t = t.min(self.until);
        let u = self.controller.eval(t, y);
        match (self.disturbance, self.push) {
            (None, None) => (self.model.rhs_at(self.mode, y, &u, sin_cos), self.model.input_power(y, &u)),
            (d, push) => {
                let external = external_at(d, push, t);
                let model = self.model.with_external(external);
                let power = model.input_power(y, &u) + model.external_power(y, external);
                (model.rhs_at(self.mode, y, &u, sin_cos), power)
            }
        }
    }
}

/// The forces from outside at time `t` [s]: the disturbance's then, plus a constant push.
#[inline]
pub fn external_at(disturbance: Option<&Disturbance>, push: Option<External>, t: f64) -> External {
    let from_signal = disturbance.map_or(External::default(), |d| External::on(d.coordinate, d.signal.at(t)));
    push.map_or(from_signal, |p| from_signal.plus(p))
}

/// The result of one step: the new state and the work the inputs did over it [J] (integrated
/// with the same stages, so `T + V - W_in` is as accurate as the state).
pub type Step<const N: usize> = ([f64; N], f64);

/// One classic RK4 step of size `h` from `(t, y)`.
#[inline]
pub fn rk4_step<S: Model<N, M>, const N: usize, const M: usize>(
    f: &ClosedLoop<'_, S, N, M>,
    t: f64,
    y: &[f64; N],
    h: f64,
) -> Step<N> {
    if let Some(angle) = f.model.trig_state(f.mode) {
        return rk4_step_turning(f, t, y, h, angle);
    }
    let half = 0.5 * h;
    let (k1, p1) = f.derivative(t, y);
    let (k2, p2) = f.derivative(t + half, &add_scaled(y, half, &k1));
    let (k3, p3) = f.derivative(t + half, &add_scaled(y, half, &k2));
    let (k4, p4) = f.derivative(t + h, &add_scaled(y, h, &k3));
    let work = h / 6.0 * (p1 + 2.0 * p2 + 2.0 * p3 + p4);
    (weighted(y, h / 6.0, &[1.0, 2.0, 2.0, 1.0], &[k1, k2, k3, k4]), work)
}

/// [`rk4_step`] for a model whose equations take the sine and cosine of state `angle`: the
/// first stage takes them whole, the others turn them by their own increment of the angle
/// ([`trig::stage_sincos`]). The same stages and sums otherwise.
#[inline]
fn rk4_step_turning<S: Model<N, M>, const N: usize, const M: usize>(
    f: &ClosedLoop<'_, S, N, M>,
    t: f64,
    y: &[f64; N],
    h: f64,
    angle: usize,
) -> Step<N> {
    let half = 0.5 * h;
    let (s, c) = trig::sincos(y[angle]);
    let (k1, p1) = f.derivative_at(t, y, (s, c));
    let y2 = add_scaled(y, half, &k1);
    let (k2, p2) = f.derivative_at(t + half, &y2, trig::stage_sincos(s, c, half * k1[angle], y2[angle]));
    let y3 = add_scaled(y, half, &k2);
    let (k3, p3) = f.derivative_at(t + half, &y3, trig::stage_sincos(s, c, half * k2[angle], y3[angle]));
    let y4 = add_scaled(y, h, &k3);
    let (k4, p4) = f.derivative_at(t + h, &y4, trig::stage_sincos(s, c, h * k3[angle], y4[angle]));
    let work = h / 6.0 * (p1 + 2.0 * p2 + 2.0 * p3 + p4);
    (weighted(y, h / 6.0, &[1.0, 2.0, 2.0, 1.0], &[k1, k2, k3, k4]), work)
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

/// One Dormand–Prince 5(4) step: the fifth-order solution with the inputs' work, and the error
/// estimate (fifth minus embedded fourth order), per component.
#[inline]
pub fn dopri5_step<S: Model<N, M>, const N: usize, const M: usize>(
    f: &ClosedLoop<'_, S, N, M>,
    t: f64,
    y: &[f64; N],
    h: f64,
) -> (Step<N>, [f64; N]) {
    let mut k = [[0.0; N]; 7];
    let mut power = [0.0; 6];
    (k[0], power[0]) = f.derivative(t, y);
    for s in 1..6 {
        let stage = weighted(y, h, &DP_A[s][..s], &k);
        (k[s], power[s]) = f.derivative(t + DP_C[s] * h, &stage);
    }
    let y5 = weighted(y, h, &DP_B, &k);
    (k[6], _) = f.derivative(t + h, &y5);
    let err = weighted(&[0.0; N], h, &DP_E, &k);
    let work = weighted(&[0.0], h, &DP_B, &power.map(|p| [p]))[0];
    ((y5, work), err)
}

/// The largest RK4 step `dt` [s] for which the step stays stable for the mode `exp(lambda t)`
/// with `lambda = re + i im` (and for every shorter step): where `|R(lambda dt)| <= 1`, with
/// `R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24` RK4's stability function. About `2.785 / |lambda|` on
/// the negative real axis and `2.828 / |lambda|` on the imaginary axis; infinite for
/// `lambda = 0`. A growing mode (`re > 0`) grows for any step: the limit is infinite.
pub fn rk4_step_limit(re: f64, im: f64) -> f64 {
    let magnitude = libm::hypot(re, im);
    if magnitude == 0.0 || re > 1e-9 * magnitude {
        return f64::INFINITY;
    }
    // A real part of rounding size on an undamped mode is taken as zero.
    let re = re.min(0.0);
    let growth = |s: f64| {
        let (x, y) = (re * s, im * s);
        // R(z) by Horner: 1 + z (1 + z/2 (1 + z/3 (1 + z/4))).
        let mut p = (1.0 + x / 4.0, y / 4.0);
        for k in [3.0, 2.0, 1.0] {
            let (zr, zi) = (x / k, y / k);
            p = (1.0 + zr * p.0 - zi * p.1, zr * p.1 + zi * p.0);
        }
        libm::hypot(p.0, p.1)
    };
    // The region along this direction is an interval from 0; find its end on a grid, then bisect.
    let outer = 4.0 / magnitude;
    let grid = 256;
    let mut lo = 0.0;
    let mut hi = outer;
    for k in 1..=grid {
        let s = outer * k as f64 / grid as f64;
        if growth(s) > 1.0 + 1e-12 {
            hi = s;
            break;
        }
        lo = s;
    }
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if growth(mid) > 1.0 + 1e-12 { hi = mid } else { lo = mid }
    }
    lo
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
