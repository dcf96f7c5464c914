//! Region-of-attraction maps: from which starts does the configured controller bring the system
//! back to the setpoint's equilibrium? A grid over two state coordinates (the others at the
//! setup's initial state), each start run for a horizon and classified; the boundary between
//! recovered and not located along each grid line, optionally refined by bisection.
//!
//! The runs go through [`Simulation::run_batch`]: lanes side by side on every core.

use nalgebra::DMatrix;

use super::design::{ControlMode, ObserverKind};
use super::discrete::{stein, zoh};
use super::error::{Error, Result};
use super::format::{fmt_num, fmt_short};
use super::integrate::Method;
use super::lqr::lyapunov;
use super::model::EventKind;
use super::quantity::QuantityKind;
use super::setup::{Setup, delayed_loop};
use super::sim::{Settled, Simulation};
use super::spec::{SystemSpec, lookup};
use super::spectrum::eigenvalues;
use super::systems::SystemKind;
use super::trig::wrap_angle;

/// Most starts one map may have (a 500 x 500 map of 10 s robot runs is about a minute).
pub const MAX_STARTS: usize = 250_000;

/// What became of one start.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Outcome {
    /// Within the tolerance of the equilibrium at the horizon, and never fell.
    Recovered,
    /// Fell (the robot's body hit the floor) or left the model's range (the run diverged).
    Fell,
    /// Neither: still outside the tolerance at the horizon.
    #[default]
    NotSettled,
}

impl Outcome {
    /// A small number for each outcome (what a web worker sends back), and back.
    pub fn code(self) -> u32 {
        match self {
            Self::Recovered => 0,
            Self::Fell => 1,
            Self::NotSettled => 2,
        }
    }

    pub fn from_code(code: u32) -> Option<Self> {
        [Self::Recovered, Self::Fell, Self::NotSettled].get(code as usize).copied()
    }

    pub fn as_str(self) -> &'static str {
        match self {
            Self::Recovered => "recovered",
            Self::Fell => "fell",
            Self::NotSettled => "not_settled",
        }
    }
}

/// What one start's run came to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CellEnd {
    /// The start's number (a map's cell `j * nx + i`).
    pub cell: usize,
    pub outcome: Outcome,
    /// The controller asked for an input beyond its declared range on the way (at the start,
    /// at the end of a step or at an event; only where the saturation does not keep every
    /// input within its range: see [`inputs_may_leave_range`]).
    pub beyond: bool,
    /// The run's end digest ([`end_digest`]).
    pub digest: u64,
}

/// What the map covers and what counts as recovered.
#[derive(Clone, Debug, PartialEq)]
pub struct MapSettings {
    /// The states along the axes (public order).
    pub x: usize,
    pub y: usize,
    /// Half-widths of the axes about the equilibrium, in each state's unit.
    pub x_span: f64,
    pub y_span: f64,
    /// Cells along each axis.
    pub cells: usize,
    /// Simulated time each start runs [s].
    pub horizon: f64,
    /// Recovered: the x state within `x_tol` and the y state within `y_tol` of the equilibrium
    /// at the horizon, each in its own unit, and never fell. One number for both served the
    /// drone's load height in metres and its rotor speed in rad/s alike.
    pub x_tol: f64,
    pub y_tol: f64,
}

/// The tolerance a mapped state starts with, in its unit (also when an axis is given a new
/// state).
pub const DEFAULT_TOL: f64 = 0.01;

/// Most cells along an axis the app maps (a 64 x 64 map is a few seconds of time slices).
pub const MAX_CELLS: usize = 64;

/// The smallest span of a live map's axis (either side of the equilibrium), in the state's SI
/// unit: its cells stay apart in the plot's f64 coordinates around values up to 1e4.
pub const MIN_SPAN: f64 = 1e-9;

impl MapSettings {
    /// The map each system opens with: the robot's tilt and its rate, the drone's load height
    /// and rotor speed, the first coordinate and its rate for the others.
    pub fn default_for(system: SystemKind) -> Self {
        let (x, y, x_span, y_span) = match system {
            SystemKind::Robot => (1, 3, 0.6, 3.0),
            SystemKind::Drone => (3, 0, 0.05, 300.0),
            SystemKind::Pulleys => (0, 3, 0.05, 0.5),
            SystemKind::Pendulum => (0, 2, 1.0, 2.0),
        };
        Self { x, y, x_span, y_span, cells: 32, horizon: 10.0, x_tol: DEFAULT_TOL, y_tol: DEFAULT_TOL }
    }

    /// Checks the settings for `setup`'s system: distinct known states, spans and tolerances
    /// above zero, 2 to [`MAX_CELLS`] cells, a horizon in (0, 100] s and of at least a step.
    pub fn check(&self, setup: &Setup) -> Result<()> {
        self.check_key(setup).map_err(|(_, e)| e)
    }

    /// [`MapSettings::check`], naming the setting it refuses (a link then leaves out that key
    /// alone, not the whole map).
    pub fn check_key(&self, setup: &Setup) -> std::result::Result<(), (MapKey, Error)> {
        let n = setup.spec().states.len();
        let bad = |key: MapKey, what: String| Err((key, Error::Unsupported(what)));
        if self.x >= n {
            return bad(MapKey::X, format!("the map's x must be one of the {n} states"));
        }
        if self.y >= n || self.x == self.y {
            return bad(MapKey::Y, "the map needs two different states".into());
        }
        let states = setup.spec().states;
        let (x, y) = (&states[self.x], &states[self.y]);
        for (key, v, q) in [
            (MapKey::XSpan, self.x_span, x),
            (MapKey::YSpan, self.y_span, y),
            (MapKey::XTol, self.x_tol, x),
            (MapKey::YTol, self.y_tol, y),
        ] {
            // Named as the panel names it: the span or the tolerance of a state, in its unit.
            let what = match key {
                MapKey::XTol | MapKey::YTol => format!("tolerance on {} [{}]", q.name, q.unit),
                _ => format!("span ± {} [{}]", q.name, q.unit),
            };
            if !(v.is_finite() && v > 0.0) {
                return bad(key, format!("the map's {what} must be a finite number > 0, got {}", fmt_num(v)));
            }
            // A map finer than this has cells its plot cannot tell apart (1e-300 drew nothing).
            let spans = matches!(key, MapKey::XSpan | MapKey::YSpan);
            if spans && v < MIN_SPAN {
                return bad(
                    key,
                    format!("the map's {what} must be at least {}, got {}", fmt_num(MIN_SPAN), fmt_num(v)),
                );
            }
        }
        if !(2..=MAX_CELLS).contains(&self.cells) {
            return bad(
                MapKey::Cells,
                format!("the map has 2 to {MAX_CELLS} cells per axis, got {}", self.cells),
            );
        }
        if !(self.horizon.is_finite() && self.horizon > 0.0 && self.horizon <= 100.0) {
            return bad(
                MapKey::Horizon,
                format!(
                    "the map's horizon must be in (0, 100] s (live; the command line's roa takes up to 1e4 s), got {}",
                    fmt_num(self.horizon)
                ),
            );
        }
        let dt = setup.integrator.dt;
        if setup.integrator.method == Method::Rk4 && self.horizon < dt {
            return bad(
                MapKey::Horizon,
                format!(
                    "the map's horizon ({} s) is shorter than one step ({} s): no run would move",
                    fmt_num(self.horizon),
                    fmt_num(dt)
                ),
            );
        }
        Ok(())
    }
}

/// One of the map's settings (the keys of a scenario's `[map]` table).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MapKey {
    X,
    Y,
    XSpan,
    YSpan,
    Cells,
    Horizon,
    XTol,
    YTol,
}

impl MapKey {
    /// Its key in a scenario's `[map]` table.
    pub fn name(self) -> &'static str {
        match self {
            Self::X => "x",
            Self::Y => "y",
            Self::XSpan => "x_span",
            Self::YSpan => "y_span",
            Self::Cells => "cells",
            Self::Horizon => "horizon",
            Self::XTol => "x_tol",
            Self::YTol => "y_tol",
        }
    }
}

/// One axis of the map: a state coordinate and `n` evenly spaced start values.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// The state (public order).
    pub state: usize,
    pub min: f64,
    pub max: f64,
    pub n: usize,
}

impl Axis {
    /// The start values, `min` and `max` included (`min` alone for `n = 1`).
    pub fn values(&self) -> Vec<f64> {
        match self.n {
            1 => vec![self.min],
            n => (0..n).map(|i| self.min + (self.max - self.min) * i as f64 / (n - 1) as f64).collect(),
        }
    }
}

/// What counts as recovered: `|x_i - x_eq,i| <= tol_i` at the horizon for each bounded state.
#[derive(Clone, Debug, PartialEq)]
pub struct Tolerance(pub Vec<Option<f64>>);

/// A map to compute.
#[derive(Clone, Debug, PartialEq)]
pub struct RoaSpec {
    pub x: Axis,
    pub y: Axis,
    /// Simulated time each start runs [s].
    pub horizon: f64,
    pub tol: Tolerance,
}

/// Where the outcome changes between two neighbouring starts on a grid line: the start of
/// the boundary in both coordinates (refined along the line's coordinate, if asked).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoundaryPoint {
    pub x: f64,
    pub y: f64,
    /// Along which coordinate it was located (`true`: x).
    pub along_x: bool,
}

/// A computed map. `outcome[j][i]` is the start `(x[i], y[j])`.
#[derive(Clone, Debug, PartialEq)]
pub struct RoaMap {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub outcome: Vec<Vec<Outcome>>,
    /// `beyond[j][i]`: the controller asked for an input beyond its declared range on the way
    /// (see [`CellEnd::beyond`]).
    pub beyond: Vec<Vec<bool>>,
    pub boundary: Vec<BoundaryPoint>,
    /// The sum of the cells' end digests (see [`end_digest`]; cell `j * nx + i`).
    pub digest: u64,
    /// The state the runs must end near (public order; see [`target_state`]), and what it is
    /// where it is not simply the setpoint's equilibrium.
    pub target: Vec<f64>,
    pub target_note: Option<String>,
}

impl RoaMap {
    /// The share of starts that recovered.
    pub fn recovered_fraction(&self) -> f64 {
        let all = self.outcome.iter().map(Vec::len).sum::<usize>().max(1);
        let recovered = self.outcome.iter().flatten().filter(|o| **o == Outcome::Recovered).count();
        recovered as f64 / all as f64
    }
}

/// Whether a run of `setup` may ask for an input beyond its declared range: where no
/// saturation holds every input within it (none, or a `u_max` beyond a range's end). A map then
/// watches its runs' inputs ([`Simulation::watch_inputs`]); elsewhere that would cost steps
/// for nothing.
pub fn inputs_may_leave_range(setup: &Setup) -> bool {
    let inputs = setup.spec().inputs;
    !inputs.is_empty()
        && setup
            .control
            .u_max
            .is_none_or(|limit| inputs.iter().any(|q| !(q.range.min <= -limit && limit <= q.range.max)))
}

/// The cells beyond the inputs' ranges in words, where any are: "in 36 of the 1024 starts (36
/// of them recovered) the controller asked for more than the range declared for its input
/// (tau: [-50, 50] N m); saturate |u| <= 50 to map what the actuator can do". `cells`: each
/// start's outcome and whether it went beyond.
pub fn beyond_text(setup: &Setup, cells: impl Iterator<Item = (Outcome, bool)>) -> Option<String> {
    let (mut all, mut beyond, mut recovered) = (0usize, 0usize, 0usize);
    for (outcome, b) in cells {
        all += 1;
        if b {
            beyond += 1;
            recovered += usize::from(outcome == Outcome::Recovered);
        }
    }
    if beyond == 0 {
        return None;
    }
    let spec = setup.spec();
    let ranges: Vec<String> = spec.inputs.iter().map(|q| format!("{}: {}", q.name, q.range_text())).collect();
    // Every declared input range is symmetric about zero (a test holds it): `|u| <=` its end.
    let bound = spec.inputs.iter().map(|q| q.range.max).fold(f64::INFINITY, f64::min);
    let remedy = match setup.control.u_max {
        Some(limit) => format!("lower u_max ({}) to {} or less", fmt_short(limit, 4), fmt_short(bound, 4)),
        None => format!("saturate |u| <= {} to map what the actuator can do", fmt_short(bound, 4)),
    };
    Some(format!(
        "in {beyond} of the {all} starts ({recovered} of them recovered) the controller asked for more than the range declared for {} ({}); {remedy}",
        if spec.inputs.len() == 1 { "its input" } else { "its inputs" },
        ranges.join(", ")
    ))
}

/// Reads a state's name for an axis or a tolerance.
pub fn state_index(setup: &Setup, name: &str) -> Result<usize> {
    lookup(setup.spec(), QuantityKind::State, name)
}

/// How a map is computed: on how many threads, each running how many lanes side by side
/// (0: as wide as the machine runs well; 1: one run at a time, the scalar path).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Engine {
    pub threads: usize,
    pub lanes: usize,
}

impl Engine {
    /// Every core, the widest lanes.
    pub fn all_cores() -> Self {
        Self { threads: std::thread::available_parallelism().map_or(1, |n| n.get()), lanes: 0 }
    }
}

/// A fingerprint of where a run ended: FNV-1a over its cell's number, end time and end state,
/// bit by bit. A map's digest is the wrapping sum over its cells (in any order), so two maps
/// with the same digest ran the same trajectories to the same bits, wherever they ran.
fn end_digest(cell: usize, sim: &dyn Simulation) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let words = std::iter::once(cell as u64)
        .chain(std::iter::once(sim.t().to_bits()))
        .chain(sim.state().into_iter().map(f64::to_bits));
    for word in words {
        for byte in word.to_le_bytes() {
            h ^= u64::from(byte);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    h
}

/// Where a run is as good as recovered before its horizon, so it may stop there.
///
/// For the continuous LQR loop `A_cl = A - B K` with slowest pole `-s`, the Lyapunov function
/// `V(x) = δx' P δx` (`δx = x - x_eq`) of the shifted equation `(A_cl + a I)' P + P (A_cl + a
/// I) = -I`, `a = SHIFT s`, falls at least as fast as `e^(-2 a t)` along the linear loop. Two
/// ellipsoids `V <= c`:
/// - the *valid* one, where the nonlinear loop behaves as the linear one: within
///   [`VALID_REACH`] of the equilibrium in every state, the input within half of what the
///   saturation leaves it; checked, from points on its surface along every axis and pair of axes,
///   by a short run of the nonlinear loop that must lower `V` at the rate [`SettleZone::rate`]
///   (`RATE_MARGIN * 2 a`), else shrunk (up to eight times, by four in `c`);
/// - the *tolerance* one, within `TOLERANCE_MARGIN` of each tolerance.
///
/// A run at time `t` with `V <= c_valid` stays in the valid ellipsoid, so at the horizon `T` its
/// `V` is at most `V(t) e^(-rate (T - t))`; where that is inside the tolerance ellipsoid, the run
/// is recovered at the horizon, and it may stop at `t`.
///
/// The sampled loop (period `h`, zero-order hold) is the same at its sample instants, where
/// the state says all of its future: `δx[k+1] = M δx[k]`, `M = A_d - B_d K`, whose slowest
/// eigenvalue `|z| = e^(-s h)` gives `s`; `P` solves the shifted Stein equation `F' P F - P =
/// -I`, `F = M / e^(-a h)`, so `V` falls by at least `e^(-2 a h)` a sample. Between samples a
/// state may get farther from the equilibrium than `V` at the last sample says, by at most
/// [`SettleZone::spread`] (a factor on `V`); the last sample before the horizon is at most `h`
/// before it. With a delay of `d` samples the loop's state at a sample
/// instant is more than the plant's: `ξ = (δx, δu_0, .., δu_(d-1))` with the inputs on their
/// way ([`Simulation::loop_state`]), `M` the shift register of [`delayed_loop`], and the same
/// equations in `ξ` (the valid ellipsoid keeps those inputs within the saturation's room too).
/// Only where nothing else carries the loop's state: every state measured exactly, no
/// observer, at most [`MAX_LOOP_STATES`] states in `ξ`, and the zone is asked at sample
/// instants.
///
/// Only for an LQR loop on the plant's own parameters with no disturbance or kicks (the loop
/// whose linear model it is), in the public states.
#[derive(Clone, Debug, PartialEq)]
pub struct SettleZone {
    /// The equilibrium of the loop's state ([`Simulation::loop_state`]): the plant's public
    /// states, then the inputs on their way (`u_eq` each).
    x_eq: Vec<f64>,
    /// How many of those are the plant's public states.
    states: usize,
    /// Per public state, whether it is an angle on a circle: its `δx` is taken the short way
    /// round ([`wrap_angle`]), so that a body swung round a whole turn is as near as before.
    angle: Vec<bool>,
    /// Row-major `n x n`.
    p: Vec<Vec<f64>>,
    valid: f64,
    /// `c` of the tolerance ellipsoid (infinite where no state has a tolerance).
    tolerance: f64,
    rate: f64,
    horizon: f64,
    /// The sampled loop's rate [Hz]; `None` for the continuous loop.
    sample_rate: Option<f64>,
    /// The sample period [s] (0 for the continuous loop).
    period: f64,
    /// How much farther, as a factor on `V`, a state with a tolerance may get from the
    /// equilibrium within a period than at its sample instant, on the linear loop (1 for the
    /// continuous loop; see [`spread_over_period`]).
    spread: f64,
}

/// The Lyapunov function's shift, as a share of the slowest pole's decay rate `s`: `a = SHIFT s`.
const SHIFT: f64 = 0.95;
/// The share of the linear loop's rate `2 a` that `V` must keep on the nonlinear loop.
const RATE_MARGIN: f64 = 0.95;
/// The tolerance ellipsoid lies within this share of each tolerance.
const TOLERANCE_MARGIN: f64 = 0.5;
/// The most states (the plant's and the inputs on their way) a sampled loop with a delay may
/// have for a zone: its Stein equation is solved in Kronecker form, `size² x size²`.
const MAX_LOOP_STATES: usize = 16;
/// The sampled loop's growth of `V` between samples is taken at this many points of a period.
const SPREAD_POINTS: usize = 16;

/// How far from the equilibrium the valid ellipsoid of a [`SettleZone`] reaches in any state (in
/// its unit): where the nonlinear terms are a small part of the motion.
pub const VALID_REACH: f64 = 0.5;

impl SettleZone {
    /// The zone for `setup`'s loop, tolerance `tol` and horizon [s], where it has one (see the
    /// type).
    pub fn new(setup: &Setup, tol: &Tolerance, horizon: f64) -> Option<Self> {
        let control = &setup.control;
        let sampling = &control.sampling;
        if control.mode != ControlMode::Lqr
            || sampling.design_params.is_some()
            || control.disturbance.is_some()
            || !control.kicks.is_empty()
        {
            return None;
        }
        // A sampled loop whose state at a sample instant is the plant's and the inputs on
        // their way: every state measured exactly, no observer (its estimate would be state
        // too).
        let exact = sampling.observer == ObserverKind::None
            && sampling.measure.iter().all(|m| *m)
            && sampling.noise.iter().all(|v| *v == 0.0)
            && sampling.counts.iter().all(|c| *c == 0);
        let sample_rate = match sampling.sample_rate {
            None if !sampling.is_sampled() => None,
            Some(rate) if exact => Some(rate),
            _ => return None,
        };
        let (lin, design) = setup.lqr().ok()?;
        if lin.coordinates != setup.spec().states {
            return None;
        }
        let n = lin.a.nrows();
        let inputs = lin.b.ncols();
        let delay = if sample_rate.is_some() { sampling.delay as usize } else { 0 };
        // The loop's state: the plant's, then the inputs on their way.
        let size = n + delay * inputs;
        if size > MAX_LOOP_STATES {
            return None;
        }
        let eye = DMatrix::identity(size, size);
        let (k, p, shift, period) = match sample_rate {
            None => {
                let slowest = design.closed_loop.iter().map(|l| -l.re).fold(f64::INFINITY, f64::min);
                if !(slowest.is_finite() && slowest > 0.0) {
                    return None;
                }
                let shift = SHIFT * slowest;
                let a_cl = &lin.a - &lin.b * &design.k + &eye * shift;
                (design.k, lyapunov(&a_cl, &eye)?, shift, 0.0)
            }
            Some(rate) => {
                // The gain the sampled loop runs (continuous or discrete design).
                let (k, _) = setup.loop_gain().ok()?;
                let period = 1.0 / rate;
                let (ad, bd) = zoh(&lin.a, &lin.b, period);
                let m = delayed_loop(&ad, &bd, &k, delay);
                let largest = eigenvalues(&m)?.iter().map(|z| libm::hypot(z.re, z.im)).fold(0.0, f64::max);
                if !(largest > 0.0 && largest < 1.0) {
                    return None;
                }
                let shift = SHIFT * -libm::log(largest) / period;
                let f = m / libm::exp(-shift * period);
                (k, stein(&f, &eye)?, shift, period)
            }
        };
        let p_inv = p.clone().cholesky()?.inverse();
        // The largest c whose ellipsoid reaches |δx_i| <= bound_i: sqrt(c (P^-1)_ii) = bound_i.
        let within = |bound: f64, i: usize| bound * bound / p_inv[(i, i)];
        let mut valid = (0..n).map(|i| within(VALID_REACH, i)).fold(f64::INFINITY, f64::min);
        let tolerant: Vec<usize> = (0..n).filter(|&i| tol.0.get(i).copied().flatten().is_some()).collect();
        let spread = match sample_rate {
            None => 1.0,
            Some(_) => spread_over_period(&lin.a, &lin.b, &k, &p_inv, period, delay, &tolerant),
        };
        // The state's own input, `-K δx`, acts on the plant's part of it.
        let k = k.resize_horizontally(size, 0.0);
        let tolerance = (0..n)
            .filter_map(|i| tol.0.get(i).copied().flatten().map(|t| within(TOLERANCE_MARGIN * t, i)))
            .fold(f64::INFINITY, f64::min);
        // The input's excursion over the ellipsoid is sqrt(c k P^-1 k') per input: within the
        // saturation, and where that does not hold the input within its declared range (a map
        // then notes every input beyond it), within that range, so that a run stopped here
        // would not have gone beyond it later.
        let watched = inputs_may_leave_range(setup);
        if control.u_max.is_some() || watched {
            for (r, u_eq) in lin.u_eq.iter().enumerate() {
                let declared =
                    setup.spec().inputs.get(r).map_or(f64::INFINITY, |q| q.range.max.min(-q.range.min));
                let limit = match control.u_max {
                    Some(u_max) if watched => u_max.min(declared),
                    Some(u_max) => u_max,
                    None => declared,
                };
                let room = 0.5 * (limit - u_eq.abs());
                if room <= 0.0 {
                    return None;
                }
                let k = k.row(r);
                let reach = (k * &p_inv * k.transpose())[(0, 0)];
                if reach > 0.0 {
                    valid = valid.min(room * room / reach);
                }
                // Those on their way keep within the same room.
                for j in 0..delay {
                    valid = valid.min(within(room, n + j * inputs + r));
                }
            }
        }
        if !(valid.is_finite() && valid > 0.0 && horizon.is_finite()) {
            return None;
        }
        let rows = (0..size).map(|i| (0..size).map(|j| p[(i, j)]).collect()).collect();
        let mut x_eq = lin.x_eq.clone();
        let mut angle = angle_mask(setup.spec(), n);
        for _ in 0..delay {
            x_eq.extend_from_slice(&lin.u_eq);
            angle.extend(std::iter::repeat_n(false, inputs));
        }
        let mut zone = Self {
            x_eq,
            angle,
            states: n,
            p: rows,
            valid,
            tolerance,
            rate: RATE_MARGIN * 2.0 * shift,
            horizon,
            sample_rate,
            period,
            spread,
        };
        let template = setup.build().ok()?;
        for _ in 0..8 {
            if zone.holds_on(template.as_ref()) {
                return Some(zone);
            }
            zone.valid *= 0.25;
        }
        None
    }

    /// `V(x) = δx' P δx` for the loop's state `x` ([`Simulation::loop_state`]: the public state,
    /// then any inputs on their way), `δx = x - x_eq` (the angles' the short way round).
    pub fn value(&self, x: &[f64]) -> f64 {
        let delta = |i: usize| deviation(x[i] - self.x_eq[i], self.angle[i]);
        let mut v = 0.0;
        for (i, row) in self.p.iter().enumerate() {
            let mut acc = 0.0;
            for (j, pij) in row.iter().enumerate() {
                acc += pij * delta(j);
            }
            v += delta(i) * acc;
        }
        v
    }

    /// The equilibrium of the loop's state: the setpoint's public state, then `u_eq` for each
    /// input on its way.
    pub fn equilibrium(&self) -> &[f64] {
        &self.x_eq
    }

    /// `c` of the valid ellipsoid.
    pub fn valid(&self) -> f64 {
        self.valid
    }

    /// The rate [1/s] at which `V` is taken to fall inside the valid ellipsoid.
    pub fn rate(&self) -> f64 {
        self.rate
    }

    /// How much farther, as a factor on `V`, a state with a tolerance may get from the
    /// equilibrium within a sample period than at its sample instant, at least 1 (1 for the
    /// continuous loop).
    pub fn spread(&self) -> f64 {
        self.spread
    }

    /// Whether a run at loop state `x` ([`Simulation::loop_state`]) at time `t` [s] is
    /// recovered at the horizon (in a sampled loop: at a sample instant `t`, just after its
    /// sample).
    pub fn settles(&self, t: f64, x: &[f64]) -> bool {
        if x.len() != self.x_eq.len() {
            return false;
        }
        let v = self.value(x);
        // The last sample before the horizon is at most a period before it (the continuous
        // loop: period 0, spread 1, these are the plain `V(t) e^(-rate (T - t))`).
        let ahead = (self.horizon - self.period - t).max(0.0);
        v <= self.valid && v * self.spread * libm::exp(-self.rate * ahead) <= self.tolerance
    }

    /// Whether `V` falls at [`SettleZone::rate`] over a short run of the nonlinear loop from
    /// points on the valid ellipsoid's surface: along each axis and each pair of axes, both ways.
    fn holds_on(&self, template: &dyn Simulation) -> bool {
        let n = self.x_eq.len();
        let mut directions = Vec::new();
        for i in 0..n {
            for sign in [1.0, -1.0] {
                let mut d = vec![0.0; n];
                d[i] = sign;
                directions.push(d);
            }
            for j in i + 1..n {
                for (si, sj) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
                    let mut d = vec![0.0; n];
                    d[i] = si;
                    d[j] = sj;
                    directions.push(d);
                }
            }
        }
        // 50 ms, or the whole samples that last as long (the sampled loop's `V` is bounded at
        // its samples only).
        let span = match self.sample_rate {
            None => 0.05,
            Some(rate) => libm::ceil(0.05 * rate).max(1.0) / rate,
        };
        let factor = libm::exp(-self.rate * span);
        directions.iter().all(|d| {
            let unit: Vec<f64> = self.x_eq.iter().zip(d).map(|(e, di)| e + di).collect();
            let scale = libm::sqrt(self.valid / self.value(&unit));
            let x: Vec<f64> = self.x_eq.iter().zip(d).map(|(e, di)| e + scale * di).collect();
            let (plant, on_the_way) = x.split_at(self.states);
            let mut sim = template.restarted_carrying(plant, on_the_way);
            // (The state the simulation holds, after its own conversions.)
            let mut start = sim.state();
            start.extend_from_slice(on_the_way);
            let before = self.value(&start);
            sim.advance_to(span).is_ok()
                && sim.events().is_empty()
                && self.value(&sim.loop_state()) <= before * factor
        })
    }
}

/// Whether the events include a fall: such a run is `Fell` whatever follows, so it stops there.
fn fell_in(events: &[super::model::Event]) -> bool {
    events.iter().any(|e| e.kind == EventKind::Fell)
}

/// The longest the run from the equilibrium is followed to find the state the loop holds [s].
pub const HOLD_SEARCH: f64 = 300.0;

/// Where a map's runs must end: the setpoint's equilibrium `x_eq`, or the state the loop holds
/// instead. A constant disturbance pushes the loop off its equilibrium (LQR has no integral
/// action: it holds the state where its input and the force balance), and so does a gain
/// designed on other parameters than the plant's. That state is where the run from `x_eq`
/// comes to rest: it is followed a second at a time until no state with a tolerance moves by
/// a ten-thousandth of its tolerance in a second (at most [`HOLD_SEARCH`] s). The note says
/// what was measured from, where it is not simply the equilibrium: a state held elsewhere, a
/// loop that holds none (its run from the equilibrium falls or keeps moving), a disturbance
/// that varies. Sensor noise is left to its own note (a noisy loop never comes to rest).
pub fn target_state(setup: &Setup, x_eq: &[f64], tol: &Tolerance) -> (Vec<f64>, Option<String>) {
    let control = &setup.control;
    if control.mode != ControlMode::Lqr {
        return (x_eq.to_vec(), None);
    }
    let pushed = control.disturbance.as_ref().filter(|d| d.signal.is_constant() && d.signal.offset != 0.0);
    if control.disturbance.as_ref().is_some_and(|d| !d.signal.is_constant()) {
        return (
            x_eq.to_vec(),
            Some(
                "a varying disturbance keeps the loop moving: the tolerance is taken about the undisturbed \
                 equilibrium, which a run may only pass through"
                    .into(),
            ),
        );
    }
    let sampling = &control.sampling;
    let noisy = sampling.noise.iter().any(|&n| n != 0.0) || sampling.counts.iter().any(|&c| c != 0);
    if pushed.is_none() && sampling.design_params.is_none() {
        return (x_eq.to_vec(), None);
    }
    if noisy {
        // (Else the noise's own note would blame the noise for the whole shift.)
        return (
            x_eq.to_vec(),
            Some(
                "with sensor noise the loop never comes to rest, so the state it holds off the equilibrium \
                 (a constant disturbance, or a gain designed on other parameters, moves it) is not found: \
                 the tolerance is taken about the equilibrium"
                    .into(),
            ),
        );
    }
    let why =
        if pushed.is_some() { "the constant disturbance" } else { "a gain designed on other parameters" };
    let mut at_rest = setup.clone();
    at_rest.init = x_eq.iter().map(|&v| Some(v)).collect();
    at_rest.control.kicks.clear();
    let names = setup.spec().states;
    let angle = angle_mask(setup.spec(), x_eq.len());
    let none = |what: String| {
        (
            x_eq.to_vec(),
            Some(format!(
                "{why} leaves the loop no state to hold: {what}; the tolerance is taken about the equilibrium"
            )),
        )
    };
    let Ok(mut sim) = at_rest.build() else {
        return (x_eq.to_vec(), None);
    };
    let mut last = sim.state();
    for second in 1..=HOLD_SEARCH as u32 {
        if let Err(e) = sim.advance_to(f64::from(second)) {
            return none(format!("its run from the equilibrium stopped ({e})"));
        }
        if fell_in(sim.events()) {
            return none(format!(
                "its run from the equilibrium fell at {} s",
                fmt_short(sim.events()[0].t, 3)
            ));
        }
        let now = sim.state();
        let still = tol
            .0
            .iter()
            .enumerate()
            .all(|(i, t)| t.is_none_or(|t| deviation(now[i] - last[i], angle[i]).abs() <= 1e-4 * t));
        if still {
            let moved: Vec<String> = (0..now.len())
                .filter(|&i| tol.0[i].is_some_and(|t| deviation(now[i] - x_eq[i], angle[i]).abs() > 1e-3 * t))
                .map(|i| format!("{} = {} {}", names[i].name, fmt_short(now[i], 4), names[i].unit))
                .collect();
            let note = (!moved.is_empty()).then(|| {
                format!(
                    "{why} moves the state the loop holds to {}: \"recovered\" is measured from there",
                    moved.join(", ")
                )
            });
            return (now, note);
        }
        last = now;
    }
    none(format!("its run from the equilibrium still moves after {} s", fmt_short(HOLD_SEARCH, 3)))
}

/// A run's end as a map's cell: what it says about its start, whether its input went beyond
/// its range on the way (where the inputs are watched), and its digest.
fn cell_end(
    cell: usize,
    sim: &dyn Simulation,
    result: &Result<()>,
    x_eq: &[f64],
    tol: &Tolerance,
    zone: Option<&SettleZone>,
) -> CellEnd {
    let outcome = if result.is_err() || fell_in(sim.events()) || sim.is_down() {
        // (Lying on the floor from the start is down too, though it never fell.)
        Outcome::Fell
    } else if zone.is_some_and(|z| z.settles(sim.t(), &sim.loop_state())) {
        // Stopped in the settle zone: it would be inside the tolerance at the horizon.
        Outcome::Recovered
    } else {
        let end = sim.state();
        let angle = angle_mask(sim.system().spec(), end.len());
        let inside = tol
            .0
            .iter()
            .zip(end.iter().zip(x_eq))
            .zip(angle)
            .all(|((t, (v, eq)), angle)| t.is_none_or(|t| deviation(v - eq, angle).abs() <= t));
        if inside { Outcome::Recovered } else { Outcome::NotSettled }
    };
    CellEnd { cell, outcome, beyond: sim.input_beyond(), digest: end_digest(cell, sim) }
}

/// The template a map's starts run from: `setup`'s simulation, its inputs watched where they
/// may leave their ranges.
fn map_template(setup: &Setup) -> Result<Box<dyn Simulation>> {
    let mut template = setup.build()?;
    template.watch_inputs(inputs_may_leave_range(setup));
    Ok(template)
}

/// Per public state of `spec` (`n` of them), whether it is an angle on a circle.
fn angle_mask(spec: &SystemSpec, n: usize) -> Vec<bool> {
    (0..n).map(|i| spec.angles.contains(&i)).collect()
}

/// A state's difference from the equilibrium: the short way round for an angle (a body that
/// swung round a whole turn and came to rest is at the equilibrium).
fn deviation(difference: f64, angle: bool) -> f64 {
    if angle { wrap_angle(difference) } else { difference }
}

/// How much farther than at a sample instant a state with a tolerance may get from the
/// equilibrium within the period, as a factor on `V`, on the linear sampled loop: the plant
/// moves by `δx(τ) = N(τ) ξ[k]`, `N = e^(A τ) - Γ(τ) K` without delay (`ξ = δx`), `N = [e^(A τ),
/// Γ(τ), 0 ..]` with one (`δu_0`, the input on its way that is held now). Over `V(ξ) <= v` the
/// largest `δx_i(τ)²` is `v (N P^-1 N')_ii`, against `v (P^-1)_ii` at the sample: the factor is
/// the largest ratio of the two over the states with a tolerance (`tolerant`) and
/// [`SPREAD_POINTS`] times `τ` of the period, with 2 % for the times between, at least 1. Then
/// `v spread <= c_tol` keeps every such state within its tolerance ellipsoid's reach all period.
fn spread_over_period(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    k: &DMatrix<f64>,
    p_inv: &DMatrix<f64>,
    period: f64,
    delay: usize,
    tolerant: &[usize],
) -> f64 {
    let (n, m) = (a.nrows(), b.ncols());
    let mut spread: f64 = 1.0;
    for j in 1..=SPREAD_POINTS {
        let tau = period * j as f64 / SPREAD_POINTS as f64;
        let (phi, gamma) = zoh(a, b, tau);
        let motion = if delay == 0 {
            phi - gamma * k
        } else {
            let mut motion = DMatrix::zeros(n, p_inv.nrows());
            motion.view_mut((0, 0), (n, n)).copy_from(&phi);
            motion.view_mut((0, n), (n, m)).copy_from(&gamma);
            motion
        };
        let reach = &motion * p_inv * motion.transpose();
        for &i in tolerant {
            spread = spread.max(1.02 * reach[(i, i)] / p_inv[(i, i)]);
        }
    }
    spread
}

/// Runs every start for the horizon and classifies it, on the engine's threads and lanes, with
/// whether its input went beyond its range and the digest of its end (see [`end_digest`],
/// numbered by its place in `starts`; `template`'s inputs watched as [`map_template`] does). A run that
/// fell is stopped there (it is `Fell` whatever follows).
/// With a settle zone, a run that enters it stops there (recovered).
pub fn classify(
    template: &dyn Simulation,
    starts: &[Vec<f64>],
    horizon: f64,
    x_eq: &[f64],
    tol: &Tolerance,
    zone: Option<&SettleZone>,
    engine: Engine,
) -> Vec<CellEnd> {
    let counter = std::sync::atomic::AtomicUsize::new(0);
    let threads = engine.threads.clamp(1, 64).min(starts.len().max(1));
    let parts: Vec<Vec<CellEnd>> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..threads)
            .map(|_| {
                scope.spawn(|| {
                    let mut found = Vec::new();
                    let mut next = || {
                        let i = counter.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        starts.get(i).map(|x| (i, x.clone()))
                    };
                    let mut done = |i: usize, sim: &dyn Simulation, result: Result<()>| {
                        found.push(cell_end(i, sim, &result, x_eq, tol, zone));
                    };
                    let settles = |t: f64, x: &[f64]| zone.is_some_and(|z| z.settles(t, x));
                    let settled: Option<&Settled<'_>> = zone.map(|_| &settles as _);
                    template.run_batch(horizon, engine.lanes, &mut next, &fell_in, settled, &mut done);
                    found
                })
            })
            .collect();
        workers.into_iter().map(|w| w.join().unwrap_or_default()).collect()
    });
    let mut out: Vec<CellEnd> = (0..starts.len())
        .map(|cell| CellEnd { cell, outcome: Outcome::default(), beyond: false, digest: 0 })
        .collect();
    for end in parts.into_iter().flatten() {
        out[end.cell] = end;
    }
    out
}

/// The most fixed steps a map may take in all (its starts times the steps to the horizon):
/// about two minutes on two cores, and more than the largest map at the default step.
pub const MAX_MAP_STEPS: f64 = 2e10;

/// Checks a map's description against the setup: known states, distinct axes, sizes, a
/// positive horizon and tolerances.
pub fn check(setup: &Setup, spec: &RoaSpec) -> Result<()> {
    let names = setup.spec().states;
    for (flag, axis) in [("--x", &spec.x), ("--y", &spec.y)] {
        let name = names.get(axis.state).map_or("?", |q| q.name);
        if !(1..=1000).contains(&axis.n) {
            return Err(Error::Unsupported(format!(
                "{flag} {name}: N must be from 1 to 1000, got {}",
                axis.n
            )));
        }
        if !(axis.min.is_finite() && axis.max.is_finite() && axis.min <= axis.max) {
            return Err(Error::Unsupported(format!("{flag} {name}: needs finite MIN <= MAX")));
        }
        // (The spacing is `(MAX - MIN) / (N - 1)`: its difference must be a number too.)
        if !(axis.max - axis.min).is_finite() {
            return Err(Error::Unsupported(format!(
                "{flag} {name}: MAX - MIN = {} - ({}) is beyond what a number holds",
                fmt_num(axis.max),
                fmt_num(axis.min)
            )));
        }
        if axis.n > 1 && axis.min == axis.max {
            return Err(Error::Unsupported(format!(
                "{flag} {name}: {} points need MIN < MAX, got {}:{} (one value is a line scan: N = 1)",
                axis.n,
                fmt_num(axis.min),
                fmt_num(axis.max)
            )));
        }
        if axis.n == 1 && axis.min != axis.max {
            return Err(Error::Unsupported(format!(
                "{flag} {name}: one point needs MIN = MAX (a line scan at that value), got {}:{}",
                fmt_num(axis.min),
                fmt_num(axis.max)
            )));
        }
    }
    if spec.x.n * spec.y.n > MAX_STARTS {
        return Err(Error::Unsupported(format!(
            "a map of {} x {} starts is more than {MAX_STARTS}; use fewer points (and --refine for the boundary)",
            spec.x.n, spec.y.n
        )));
    }
    // (Even where one is a single value: it would overwrite the other's in every start.)
    if spec.x.state == spec.y.state {
        let name = names.get(spec.x.state).map_or("?", |q| q.name);
        return Err(Error::Unsupported(format!(
            "--x and --y both name {name}: pick two different states (a single --y value gives a line scan)"
        )));
    }
    if !(spec.horizon.is_finite() && spec.horizon > 0.0 && spec.horizon <= 1e4) {
        return Err(Error::Unsupported(format!("--horizon must be in (0, 1e4] s, got {}", spec.horizon)));
    }
    let integrator = setup.integrator;
    if integrator.method == Method::Rk4 && spec.horizon < integrator.dt {
        return Err(Error::Unsupported(format!(
            "--horizon {} s is shorter than one step (--dt {} s): no run would move",
            fmt_num(spec.horizon),
            fmt_num(integrator.dt)
        )));
    }
    if integrator.method == Method::Rk4 {
        let steps = libm::ceil(spec.horizon / integrator.dt) * (spec.x.n * spec.y.n) as f64;
        if steps > MAX_MAP_STEPS {
            return Err(Error::Unsupported(format!(
                "{} starts for --horizon {} s at --dt {} s are {} RK4 steps; at most {} in all \
                 (fewer starts, a shorter horizon or a longer step)",
                spec.x.n * spec.y.n,
                fmt_num(spec.horizon),
                fmt_num(integrator.dt),
                fmt_num(steps),
                fmt_num(MAX_MAP_STEPS)
            )));
        }
    }
    if let Some(t) = spec.tol.0.iter().flatten().find(|t| !(t.is_finite() && **t > 0.0)) {
        return Err(Error::Unsupported(format!("--tol must be a finite number > 0, got {}", fmt_num(*t))));
    }
    Ok(())
}

/// Checks that the model allows a run from every start of the map (`base`: the other states,
/// public order): a start outside a state's range, or the robot's body inside the floor, is no
/// question to put to a simulation (it would answer about a state that cannot be).
pub fn check_starts(setup: &Setup, spec: &RoaSpec, base: &[f64]) -> Result<()> {
    let names = setup.spec().states;
    let mut x = base.to_vec();
    for &b in &spec.y.values() {
        for &a in &spec.x.values() {
            x[spec.x.state] = a;
            x[spec.y.state] = b;
            if let Err(e) = setup.check_start(&x) {
                return Err(Error::Unsupported(format!(
                    "the map's start {} = {}, {} = {} is not one the model allows: {e}",
                    names[spec.x.state].name,
                    fmt_num(a),
                    names[spec.y.state].name,
                    fmt_num(b)
                )));
            }
        }
    }
    Ok(())
}

/// Computes the map with `engine`; with `refine`, each boundary point is bisected along its
/// grid line to within `1e-6` in the coordinate.
pub fn roa_map(setup: &Setup, spec: &RoaSpec, refine: bool, engine: Engine) -> Result<RoaMap> {
    check(setup, spec)?;
    let template = map_template(setup)?;
    let (x_eq, target_note) = target_state(setup, &setup.linearize()?.x_eq, &spec.tol);
    let x0 = template.state();
    check_starts(setup, spec, &x0)?;
    let (xs, ys) = (spec.x.values(), spec.y.values());
    let start = |a: f64, b: f64| {
        let mut x = x0.clone();
        x[spec.x.state] = a;
        x[spec.y.state] = b;
        x
    };
    let starts: Vec<Vec<f64>> =
        ys.iter().flat_map(|&b| xs.iter().map(move |&a| (a, b))).map(|(a, b)| start(a, b)).collect();
    let zone = SettleZone::new(setup, &spec.tol, spec.horizon);
    let flat = classify(template.as_ref(), &starts, spec.horizon, &x_eq, &spec.tol, zone.as_ref(), engine);
    let digest = flat.iter().fold(0u64, |sum, end| sum.wrapping_add(end.digest));
    let outcome: Vec<Vec<Outcome>> =
        flat.chunks(xs.len()).map(|row| row.iter().map(|end| end.outcome).collect()).collect();
    let beyond: Vec<Vec<bool>> =
        flat.chunks(xs.len()).map(|row| row.iter().map(|end| end.beyond).collect()).collect();
    let boundary = boundary(&outcome, &xs, &ys);
    let boundary = if refine {
        bisect(&boundary, |points| {
            let starts: Vec<Vec<f64>> = points.iter().map(|p| start(p.0, p.1)).collect();
            classify(template.as_ref(), &starts, spec.horizon, &x_eq, &spec.tol, zone.as_ref(), engine)
                .into_iter()
                .map(|end| end.outcome == Outcome::Recovered)
                .collect()
        })
    } else {
        boundary.iter().map(|(a, b)| midpoint(a, b)).collect()
    };
    Ok(RoaMap { x: xs, y: ys, outcome, beyond, boundary, digest, target: x_eq, target_note })
}

/// Neighbours on a grid line that differ in whether they recovered.
fn boundary(outcome: &[Vec<Outcome>], xs: &[f64], ys: &[f64]) -> Vec<(BoundaryPoint, BoundaryPoint)> {
    let mut pairs = Vec::new();
    let recovered = |i: usize, j: usize| outcome[j][i] == Outcome::Recovered;
    for (j, &y) in ys.iter().enumerate() {
        for i in 1..xs.len() {
            if recovered(i - 1, j) != recovered(i, j) {
                let p = |i: usize| BoundaryPoint { x: xs[i], y, along_x: true };
                pairs.push((p(i - 1), p(i)));
            }
        }
    }
    for (i, &x) in xs.iter().enumerate() {
        for j in 1..ys.len() {
            if recovered(i, j - 1) != recovered(i, j) {
                let p = |j: usize| BoundaryPoint { x, y: ys[j], along_x: false };
                pairs.push((p(j - 1), p(j)));
            }
        }
    }
    pairs
}

fn coordinate(p: &BoundaryPoint) -> f64 {
    if p.along_x { p.x } else { p.y }
}

fn with_coordinate(p: &BoundaryPoint, v: f64) -> BoundaryPoint {
    if p.along_x { BoundaryPoint { x: v, ..*p } } else { BoundaryPoint { y: v, ..*p } }
}

fn midpoint(a: &BoundaryPoint, b: &BoundaryPoint) -> BoundaryPoint {
    with_coordinate(a, 0.5 * (coordinate(a) + coordinate(b)))
}

/// Bisects every pair to `1e-6` in its coordinate, all pairs' midpoints in one batch per round
/// (`recovered` classifies a list of starts `(x, y)`).
fn bisect(
    pairs: &[(BoundaryPoint, BoundaryPoint)],
    recovered: impl Fn(&[(f64, f64)]) -> Vec<bool>,
) -> Vec<BoundaryPoint> {
    let ends: Vec<(f64, f64)> = pairs.iter().map(|(a, _)| (a.x, a.y)).collect();
    let lo_ok = recovered(&ends);
    let mut brackets: Vec<(f64, f64)> = pairs.iter().map(|(a, b)| (coordinate(a), coordinate(b))).collect();
    loop {
        let open: Vec<usize> =
            (0..pairs.len()).filter(|&k| (brackets[k].1 - brackets[k].0).abs() > 1e-6).collect();
        if open.is_empty() {
            break;
        }
        let mids: Vec<(f64, f64)> = open
            .iter()
            .map(|&k| {
                let mid = with_coordinate(&pairs[k].0, 0.5 * (brackets[k].0 + brackets[k].1));
                (mid.x, mid.y)
            })
            .collect();
        for (&k, ok) in open.iter().zip(recovered(&mids)) {
            let mid = 0.5 * (brackets[k].0 + brackets[k].1);
            if ok == lo_ok[k] { brackets[k].0 = mid } else { brackets[k].1 = mid }
        }
    }
    pairs.iter().zip(&brackets).map(|((a, _), (lo, hi))| with_coordinate(a, 0.5 * (lo + hi))).collect()
}

impl Default for BoundaryPoint {
    fn default() -> Self {
        Self { x: f64::NAN, y: f64::NAN, along_x: true }
    }
}

/// A map computed a slice at a time, for a front end that must keep drawing frames: the cells
/// in coarse-to-fine order (every 8th cell of every 8th row first, then every 4th, 2nd and the
/// rest), so that an early picture already covers the whole map. Meanwhile
/// [`RoaProgress::shown`] gives each cell the outcome of its nearest computed coarser cell.
#[derive(Clone, Debug)]
pub struct RoaProgress {
    template: Box<dyn Simulation>,
    /// The setpoint's equilibrium (public order).
    x_eq: Vec<f64>,
    /// Where the runs must end ([`target_state`]), and what that is.
    target: Vec<f64>,
    target_note: Option<String>,
    /// The setup, for the settle zone.
    setup: Setup,
    /// The settle zone, built where cells first run here: a map whose cells all run elsewhere
    /// (the page's web workers) never needs its probe runs.
    zone: std::sync::OnceLock<Option<SettleZone>>,
    base: Vec<f64>,
    spec: RoaSpec,
    xs: Vec<f64>,
    ys: Vec<f64>,
    /// `cells[j * nx + i]`: the start `(xs[i], ys[j])`, once run.
    cells: Vec<Option<Outcome>>,
    /// `beyond[j * nx + i]`: its input went beyond its range ([`CellEnd::beyond`]).
    beyond: Vec<bool>,
    order: Vec<usize>,
    next: usize,
    /// The sum of the end digests of the cells run so far.
    digest: u64,
}

/// The coarsest stride of [`RoaProgress`]'s passes.
const COARSEST: usize = 8;

impl RoaProgress {
    /// A map of `spec`'s axes, the other states at `base` (public order).
    pub fn new(setup: &Setup, spec: RoaSpec, base: Vec<f64>) -> Result<Self> {
        check(setup, &spec)?;
        check_starts(setup, &spec, &base)?;
        let template = map_template(setup)?;
        let x_eq = setup.linearize()?.x_eq;
        let (target, target_note) = target_state(setup, &x_eq, &spec.tol);
        let (xs, ys) = (spec.x.values(), spec.y.values());
        let (nx, ny) = (xs.len(), ys.len());
        let mut order = Vec::with_capacity(nx * ny);
        let mut stride = COARSEST;
        let mut taken = vec![false; nx * ny];
        while stride >= 1 {
            for j in (0..ny).step_by(stride) {
                for i in (0..nx).step_by(stride) {
                    let cell = j * nx + i;
                    if !taken[cell] {
                        taken[cell] = true;
                        order.push(cell);
                    }
                }
            }
            stride /= 2;
        }
        Ok(Self {
            template,
            x_eq,
            target,
            target_note,
            setup: setup.clone(),
            zone: std::sync::OnceLock::new(),
            base,
            spec,
            xs,
            ys,
            cells: vec![None; nx * ny],
            beyond: vec![false; nx * ny],
            order,
            next: 0,
            digest: 0,
        })
    }

    pub fn spec(&self) -> &RoaSpec {
        &self.spec
    }

    /// The settle zone the cells run with (built on first use).
    fn zone(&self) -> Option<&SettleZone> {
        self.zone.get_or_init(|| SettleZone::new(&self.setup, &self.spec.tol, self.spec.horizon)).as_ref()
    }

    pub fn xs(&self) -> &[f64] {
        &self.xs
    }

    pub fn ys(&self) -> &[f64] {
        &self.ys
    }

    /// The setpoint's equilibrium (public order), about which the axes are laid out.
    pub fn equilibrium(&self) -> &[f64] {
        &self.x_eq
    }

    /// The state the runs must end near (public order): see [`target_state`].
    pub fn target(&self) -> &[f64] {
        &self.target
    }

    /// What [`RoaProgress::target`] is, where it is not simply the setpoint's equilibrium.
    pub fn target_note(&self) -> Option<&str> {
        self.target_note.as_deref()
    }

    /// The start of cell `(i, j)` (public order).
    pub fn start(&self, i: usize, j: usize) -> Vec<f64> {
        let mut x = self.base.clone();
        x[self.spec.x.state] = self.xs[i];
        x[self.spec.y.state] = self.ys[j];
        x
    }

    /// Cells run so far, of all.
    pub fn progress(&self) -> (usize, usize) {
        (self.cells.iter().filter(|c| c.is_some()).count(), self.order.len())
    }

    pub fn done(&self) -> bool {
        self.next >= self.order.len() && self.cells.iter().all(Option::is_some)
    }

    /// Whether the coarsest pass is complete (the whole map has a first picture).
    pub fn coarse_done(&self) -> bool {
        let nx = self.xs.len();
        (0..self.ys.len())
            .step_by(COARSEST)
            .all(|j| (0..nx).step_by(COARSEST).all(|i| self.cells[j * nx + i].is_some()))
    }

    /// Runs further cells, `lanes` side by side (0: the widest), while `more()` says so (asked
    /// before each new start; runs under way finish). Returns how many cells were run.
    pub fn advance(&mut self, lanes: usize, more: &mut dyn FnMut() -> bool) -> usize {
        let mut results = Vec::new();
        // Built before the borrows below (which take `next` mutably).
        self.zone();
        {
            let (order, next) = (&self.order, &mut self.next);
            let (base, spec, xs, ys) = (&self.base, &self.spec, &self.xs, &self.ys);
            let nx = xs.len();
            let mut take = || {
                let &cell = order.get(*next)?;
                if !more() {
                    return None;
                }
                *next += 1;
                let mut x = base.clone();
                x[spec.x.state] = xs[cell % nx];
                x[spec.y.state] = ys[cell / nx];
                Some((cell, x))
            };
            let zone = self.zone.get().and_then(Option::as_ref);
            let (x_eq, tol) = (&self.target, &self.spec.tol);
            let mut done = |cell: usize, sim: &dyn Simulation, result: Result<()>| {
                results.push(cell_end(cell, sim, &result, x_eq, tol, zone));
            };
            let settles = |t: f64, x: &[f64]| zone.is_some_and(|z| z.settles(t, x));
            let settled: Option<&Settled<'_>> = zone.map(|_| &settles as _);
            self.template.run_batch(self.spec.horizon, lanes, &mut take, &fell_in, settled, &mut done);
        }
        for end in &results {
            self.cells[end.cell] = Some(end.outcome);
            self.beyond[end.cell] = end.beyond;
            self.digest = self.digest.wrapping_add(end.digest);
        }
        results.len()
    }

    /// The next `n` cells in coarse-to-fine order, taken: [`RoaProgress::run_cells`] runs them
    /// (here or elsewhere) and [`RoaProgress::ingest`] takes their outcomes back.
    pub fn take_cells(&mut self, n: usize) -> Vec<usize> {
        let end = (self.next + n).min(self.order.len());
        let cells = self.order[self.next.min(end)..end].to_vec();
        self.next = end;
        cells
    }

    /// Runs `cells`, `lanes` side by side (0: the widest): how each one ended. Cells out of
    /// range are skipped.
    pub fn run_cells(&self, cells: &[usize], lanes: usize) -> Vec<CellEnd> {
        let nx = self.xs.len();
        let total = self.cells.len();
        let mut queue = cells.iter().copied().filter(|&c| c < total);
        let mut take = || {
            let cell = queue.next()?;
            let mut x = self.base.clone();
            x[self.spec.x.state] = self.xs[cell % nx];
            x[self.spec.y.state] = self.ys[cell / nx];
            Some((cell, x))
        };
        let (x_eq, tol, zone) = (&self.target, &self.spec.tol, self.zone());
        let mut results = Vec::new();
        let mut done = |cell: usize, sim: &dyn Simulation, result: Result<()>| {
            results.push(cell_end(cell, sim, &result, x_eq, tol, zone));
        };
        let settles = |t: f64, x: &[f64]| zone.is_some_and(|z| z.settles(t, x));
        let settled: Option<&Settled<'_>> = zone.map(|_| &settles as _);
        self.template.run_batch(self.spec.horizon, lanes, &mut take, &fell_in, settled, &mut done);
        results
    }

    /// Takes the outcomes of cells run elsewhere (see [`RoaProgress::take_cells`]); cells out of
    /// range or already known are ignored.
    pub fn ingest(&mut self, results: &[CellEnd]) {
        for end in results {
            if let Some(slot) = self.cells.get_mut(end.cell)
                && slot.is_none()
            {
                *slot = Some(end.outcome);
                self.beyond[end.cell] = end.beyond;
                self.digest = self.digest.wrapping_add(end.digest);
            }
        }
    }

    /// The cells run so far whose input went beyond its range, in words ([`beyond_text`]).
    pub fn beyond_text(&self) -> Option<String> {
        let run = self.cells.iter().zip(&self.beyond).filter_map(|(c, b)| c.map(|o| (o, *b)));
        beyond_text(&self.setup, run)
    }

    /// Whether cell `(i, j)` was run and its input went beyond its range.
    pub fn beyond(&self, i: usize, j: usize) -> bool {
        self.beyond.get(j * self.xs.len() + i).copied().unwrap_or(false)
    }

    /// The outcome of cell `(i, j)` if it was run, else that of its nearest run coarser cell
    /// (`exact` false), else `None`.
    pub fn shown(&self, i: usize, j: usize) -> Option<(Outcome, bool)> {
        let nx = self.xs.len();
        if let Some(o) = self.cells[j * nx + i] {
            return Some((o, true));
        }
        let mut stride = 2;
        while stride <= COARSEST {
            let (ci, cj) = (i / stride * stride, j / stride * stride);
            if let Some(o) = self.cells[cj * nx + ci] {
                return Some((o, false));
            }
            stride *= 2;
        }
        None
    }

    /// The finished map (with the boundary on the grid, unrefined); `None` until done.
    pub fn map(&self) -> Option<RoaMap> {
        if !self.done() {
            return None;
        }
        let outcome: Vec<Vec<Outcome>> = self
            .cells
            .chunks(self.xs.len())
            .map(|row| row.iter().map(|o| o.unwrap_or_default()).collect())
            .collect();
        let beyond = self.beyond.chunks(self.xs.len()).map(<[bool]>::to_vec).collect();
        let boundary = boundary(&outcome, &self.xs, &self.ys).iter().map(|(a, b)| midpoint(a, b)).collect();
        Some(RoaMap {
            x: self.xs.clone(),
            y: self.ys.clone(),
            outcome,
            beyond,
            boundary,
            digest: self.digest,
            target: self.target.clone(),
            target_note: self.target_note.clone(),
        })
    }
}
