//! Controllers: values that map `(t, x)` to the input, swappable while a simulation runs.

use std::f64::consts::TAU;

use super::trig::{sin, wrap_angle};

use super::error::{Error, Field, Result, spelled_enum};
use super::noise::gaussian_at;
use super::spec::SystemSpec;

spelled_enum! {
    /// The shape of an open-loop input signal.
    pub enum Waveform ("waveform") {
        /// `offset`.
        #[default]
        Constant = "constant",
        /// `offset` before `delay`, `offset + amplitude` from then on.
        Step = "step",
        /// `offset + amplitude sin(2 pi frequency t)`.
        Sine = "sine",
        /// `offset ± amplitude`, starting high, switching every half period.
        Square = "square",
        /// `offset + amplitude n_k`, `n_k` standard normal numbers from `seed`, a new one every
        /// `1 / frequency` seconds (held in between): band-limited white noise.
        Noise = "noise",
    }
}

impl Waveform {
    /// The [`Signal`] keys this waveform reads.
    pub fn keys(self) -> &'static [&'static str] {
        match self {
            Self::Constant => &["offset"],
            Self::Step => &["offset", "amplitude", "delay"],
            Self::Sine | Self::Square => &["offset", "amplitude", "frequency"],
            Self::Noise => &["offset", "amplitude", "frequency", "seed"],
        }
    }
}

/// An open-loop signal generator for one input.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Signal {
    pub waveform: Waveform,
    /// Value the signal moves about, in the input's unit (default 0).
    pub offset: f64,
    /// Height of the step, sine or square, in the input's unit (default 0).
    pub amplitude: f64,
    /// Frequency of the sine or square [Hz] (default 1).
    pub frequency: f64,
    /// Time of the step [s] (default 1).
    pub delay: f64,
    /// The noise's seed (default 1; up to 2^53 - 1).
    pub seed: u64,
}

impl Default for Signal {
    fn default() -> Self {
        Self {
            waveform: Waveform::Constant,
            offset: 0.0,
            amplitude: 0.0,
            frequency: 1.0,
            delay: 1.0,
            seed: 1,
        }
    }
}

/// The largest seed a signal or a sensor takes: `2^53 - 1`, exact in JSON, TOML and links.
pub const MAX_SEED: u64 = (1 << 53) - 1;

impl Signal {
    pub fn constant(value: f64) -> Self {
        Self { offset: value, ..Self::default() }
    }

    /// The signal's value at time `t` [s].
    #[inline]
    pub fn at(&self, t: f64) -> f64 {
        match self.waveform {
            Waveform::Constant => self.offset,
            Waveform::Step => {
                if t >= self.delay {
                    self.offset + self.amplitude
                } else {
                    self.offset
                }
            }
            Waveform::Sine => self.offset + self.amplitude * sin(TAU * self.frequency * t),
            Waveform::Square => {
                // Decided by the phase, not by the sign of a sine, so the edges fall exactly
                // on multiples of half a period.
                let half_periods = libm::floor(2.0 * self.frequency * t);
                if half_periods.rem_euclid(2.0) == 0.0 {
                    self.offset + self.amplitude
                } else {
                    self.offset - self.amplitude
                }
            }
            Waveform::Noise => {
                let k = libm::floor(self.frequency * t).max(0.0) as u64;
                self.offset + self.amplitude * gaussian_at(self.seed, k)
            }
        }
    }

    /// Whether the value never changes.
    pub fn is_constant(&self) -> bool {
        self.waveform == Waveform::Constant || self.amplitude == 0.0
    }

    /// The longest step an adaptive integrator may take without stepping over the signal's
    /// shape [s]: a sixteenth of a sine's period, a square's half period (its edges are met
    /// exactly, see [`Signal::next_edge`]); no limit where the value only jumps once or never.
    /// The error estimate cannot see an input that the state has not felt yet.
    pub fn time_scale(&self) -> f64 {
        match self.waveform {
            _ if self.is_constant() => f64::INFINITY,
            Waveform::Sine => 1.0 / (16.0 * self.frequency),
            Waveform::Square => 0.5 / self.frequency,
            Waveform::Noise => 1.0 / self.frequency,
            Waveform::Step | Waveform::Constant => f64::INFINITY,
        }
    }

    /// The first time after `t` [s] at which the value jumps: the first time at which
    /// [`Signal::at`] gives the new value (an integrator that ends its step there steps across
    /// no jump).
    pub fn next_edge(&self, t: f64) -> Option<f64> {
        if self.is_constant() {
            return None;
        }
        match self.waveform {
            Waveform::Step => (self.delay > t).then_some(self.delay),
            Waveform::Noise => {
                // A new value at every multiple of 1 / f: the same search as the square's.
                let f = self.frequency;
                let mut k = libm::floor(f * t) + 1.0;
                let mut edge = k / f;
                if edge <= t {
                    k += 1.0;
                    edge = k / f;
                }
                while libm::floor(f * edge) < k {
                    edge = f64::from_bits(edge.to_bits() + 1);
                }
                // And the other way: `f * t` can round up onto `k` just before it.
                while libm::floor(f * f64::from_bits(edge.to_bits() - 1)) >= k {
                    edge = f64::from_bits(edge.to_bits() - 1);
                }
                Some(edge)
            }
            Waveform::Square => {
                let two_f = 2.0 * self.frequency;
                let mut k = libm::floor(two_f * t) + 1.0;
                let mut edge = k / two_f;
                if edge <= t {
                    k += 1.0;
                    edge = k / two_f;
                }
                // k / 2f can round to just before the switch of `floor(2 f t)`: move it onto it.
                while libm::floor(two_f * edge) < k {
                    edge = f64::from_bits(edge.to_bits() + 1);
                }
                // And the other way: `2 f t` can round up onto `k` just before it (6 times the
                // float below 5/6 is 5).
                while libm::floor(two_f * f64::from_bits(edge.to_bits() - 1)) >= k {
                    edge = f64::from_bits(edge.to_bits() - 1);
                }
                Some(edge)
            }
            Waveform::Sine | Waveform::Constant => None,
        }
    }

    /// Checks the signal for input number `input` of `spec`: finite values of a sensible size.
    pub fn check(&self, spec: &'static SystemSpec, input: usize) -> Result<()> {
        let q = &spec.inputs[input];
        let field = |part| Field::Signal { system: spec.name, input: q.name, part };
        let bound = 10.0 * q.range.max.abs().max(q.range.min.abs());
        for (part, v) in [("offset", self.offset), ("amplitude", self.amplitude)] {
            if !v.is_finite() || v.abs() > bound {
                let allowed = format!("finite, within ten times the input range {}", q.range_text());
                return Err(Error::setting(field(part), allowed, v));
            }
        }
        self.check_timing(field)
    }

    /// The checks of the frequency, the delay and the seed, which do not depend on the unit.
    fn check_timing(&self, field: impl Fn(&'static str) -> Field) -> Result<()> {
        if !(self.frequency.is_finite() && self.frequency > 0.0 && self.frequency <= 1e4) {
            return Err(Error::setting(field("frequency"), "in (0, 10000] Hz", self.frequency));
        }
        if !self.delay.is_finite() || self.delay < 0.0 {
            return Err(Error::setting(field("delay"), "a finite number >= 0 s", self.delay));
        }
        if self.seed > MAX_SEED {
            return Err(Error::setting(
                field("seed"),
                format!("a whole number from 0 to {MAX_SEED}"),
                self.seed as f64,
            ));
        }
        Ok(())
    }
}

/// A force or torque from outside on one of a model's forced coordinates
/// ([`super::model::Model::FORCED`]), following a signal: a disturbance, separate from the
/// control input.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Disturbance {
    /// Index into the model's forced coordinates.
    pub coordinate: usize,
    /// The generalized force over time, in the coordinate's force unit (`N` or `N m`).
    pub signal: Signal,
}

/// The largest disturbance a signal may reach, in its unit.
pub const MAX_DISTURBANCE: f64 = 1e6;

impl Disturbance {
    /// Checks the signal: finite values within [`MAX_DISTURBANCE`], and its timing.
    pub fn check(&self, system: &'static str, coordinate: &'static str) -> Result<()> {
        let field = |part| Field::Disturbance { system, coordinate, part };
        for (part, v) in [("offset", self.signal.offset), ("amplitude", self.signal.amplitude)] {
            if !v.is_finite() || v.abs() > MAX_DISTURBANCE {
                return Err(Error::setting(field(part), format!("finite, within ±{MAX_DISTURBANCE:e}"), v));
            }
        }
        self.signal.check_timing(field)
    }
}

/// How long a kick's force lasts [s]: short against every system's motion.
pub const KICK_DURATION: f64 = 0.01;
/// The largest kick [N s or N m s].
pub const MAX_KICK: f64 = 1e4;
/// The latest time a kick may be given at [s].
pub const MAX_KICK_TIME: f64 = 1e5;
/// The most kicks a run keeps (each is replayed on a restart).
pub const MAX_KICKS: usize = 1000;

/// A kick: a generalized impulse on one of a model's forced coordinates at a given time, given
/// as a constant force over [`KICK_DURATION`] from then (forces of kicks that overlap add).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Kick {
    /// Index into the model's forced coordinates.
    pub coordinate: usize,
    /// The impulse [N s or N m s, the coordinate's force unit times seconds].
    pub impulse: f64,
    /// When it starts [s].
    pub at: f64,
}

impl Kick {
    /// When its force ends [s].
    pub fn end(&self) -> f64 {
        self.at + KICK_DURATION
    }

    /// Its force while it acts (the coordinate's force unit).
    pub fn force(&self) -> f64 {
        self.impulse / KICK_DURATION
    }

    /// Whether its force acts at time `t` [s]: from its start, up to but not at its end.
    pub fn acts_at(&self, t: f64) -> bool {
        self.at <= t && t < self.end()
    }

    /// Checks the impulse (finite, within [`MAX_KICK`] in `unit` s, the coordinate's force unit
    /// times seconds) and the time (in `[0, MAX_KICK_TIME]`).
    pub fn check(&self, system: &'static str, coordinate: &'static str, unit: &str) -> Result<()> {
        let field = |part| Field::Kick { system, coordinate, part };
        if !self.impulse.is_finite() || self.impulse.abs() > MAX_KICK {
            return Err(Error::setting(
                field("impulse"),
                format!("finite, within ±{MAX_KICK:e} {unit} s"),
                self.impulse,
            ));
        }
        if !(self.at.is_finite() && (0.0..=MAX_KICK_TIME).contains(&self.at)) {
            return Err(Error::setting(field("time"), format!("in [0, {MAX_KICK_TIME:e}] s"), self.at));
        }
        Ok(())
    }
}

/// `u` within `[-limit, limit]`: `f64::clamp`'s value for every `u` (NaN stays NaN, -0 stays
/// -0), written as the two selects that x86's `max`/`min` instructions are (`a > b ? a : b`
/// gives `b` when either is NaN), where `clamp` compiles to four vector instructions.
#[inline(always)]
pub fn saturate(u: f64, limit: f64) -> f64 {
    let low = -limit;
    let u = if low > u { low } else { u };
    if limit < u { limit } else { u }
}

/// Checks an input saturation `|u| <= u_max`: a finite number above zero.
pub fn check_u_max(u_max: f64) -> Result<()> {
    if u_max.is_finite() && u_max > 0.0 {
        Ok(())
    } else {
        Err(Error::setting(Field::UMax, "a finite number > 0", u_max))
    }
}

/// The linear state feedback `u = u_eq - K (x - x_ref)` of an LQR design.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Feedback<const N: usize, const M: usize> {
    /// Gain, one row per input.
    pub k: [[f64; N]; M],
    /// Reference state (an equilibrium).
    pub x_ref: [f64; N],
    /// Input at the reference.
    pub u_eq: [f64; M],
    /// The states whose error the law takes the short way round ([`wrap_angle`]), bit `j` for
    /// state `j`: angles on a circle that can get farther than `pi` from the reference (the
    /// robot's tilt where no floor stops it), as a controller reading an angle sensor does. None
    /// elsewhere (`0`): an error that cannot reach `pi` needs no wrapping, and the step stays as
    /// cheap as it was (one test of the mask).
    pub wrap: u32,
}

impl<const N: usize, const M: usize> Feedback<N, M> {
    /// `x_j - x_ref,j`, wrapped where [`Feedback::wrap`] says.
    #[inline(always)]
    fn error(&self, j: usize, x: f64) -> f64 {
        let e = x - self.x_ref[j];
        if self.wrap >> j & 1 != 0 { wrap_angle(e) } else { e }
    }

    /// `u_eq - K (x - x_ref)` with the errors [`Feedback::wrap`] names wrapped (the lanes'
    /// arithmetic, [`Controller::eval_lanes`]). Inlined natively, where a call in the step
    /// spills its registers (BENCHMARKS.md); left to the compiler in wasm, where the page's
    /// module counts its bytes.
    #[cfg_attr(not(target_arch = "wasm32"), inline(always))]
    fn eval_wrapped(&self, y: &[f64; N]) -> [f64; M] {
        let mut u = self.u_eq;
        for (ui, row) in u.iter_mut().zip(&self.k) {
            for j in 0..N {
                *ui -= row[j] * self.error(j, y[j]);
            }
        }
        u
    }
}

/// What drives the inputs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Law<const N: usize, const M: usize> {
    OpenLoop([Signal; M]),
    Feedback(Feedback<N, M>),
}

/// A control law plus optional saturation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Controller<const N: usize, const M: usize> {
    pub law: Law<N, M>,
    /// Saturation `|u_i| <= u_max` (in each input's unit); `None` for none.
    pub u_max: Option<f64>,
}

impl<const N: usize, const M: usize> Controller<N, M> {
    pub fn open_loop(signals: [Signal; M]) -> Self {
        Self { law: Law::OpenLoop(signals), u_max: None }
    }

    pub fn constant(u: [f64; M]) -> Self {
        Self::open_loop(u.map(Signal::constant))
    }

    /// The input at time `t` [s] and integrated state `y`.
    #[cfg_attr(not(target_arch = "wasm32"), inline(always))]
    #[cfg_attr(target_arch = "wasm32", inline)]
    pub fn eval(&self, t: f64, y: &[f64; N]) -> [f64; M] {
        let mut u = match &self.law {
            Law::OpenLoop(signals) => signals.map(|s| s.at(t)),
            // Its own loop, so that the plain law carries no test per term.
            Law::Feedback(fb) if fb.wrap != 0 => fb.eval_wrapped(y),
            Law::Feedback(fb) => {
                let mut u = fb.u_eq;
                for (ui, row) in u.iter_mut().zip(&fb.k) {
                    for j in 0..N {
                        *ui -= row[j] * (y[j] - fb.x_ref[j]);
                    }
                }
                u
            }
        };
        if let Some(limit) = self.u_max {
            for ui in &mut u {
                *ui = saturate(*ui, limit);
            }
        }
        u
    }

    /// The input at rest at time `t` [s]: the equilibrium's input under feedback, the signals
    /// in open loop (saturated). What a delayed loop applies before its first computed input.
    pub fn rest(&self, t: f64) -> [f64; M] {
        match &self.law {
            Law::OpenLoop(_) => self.eval(t, &[0.0; N]),
            Law::Feedback(fb) => self.eval(t, &fb.x_ref),
        }
    }

    /// [`Controller::eval`] on `L` lanes (structure of arrays: `y[i][lane]`), with the same
    /// arithmetic in each lane.
    #[inline(always)]
    pub fn eval_lanes<const L: usize>(&self, t: &[f64; L], y: &[[f64; L]; N]) -> [[f64; L]; M] {
        let mut u = [[0.0; L]; M];
        match &self.law {
            Law::OpenLoop(signals) => {
                for (ui, signal) in u.iter_mut().zip(signals) {
                    for lane in 0..L {
                        ui[lane] = signal.at(t[lane]);
                    }
                }
            }
            Law::Feedback(fb) => {
                // `y - 0.0` is `y`, bit for bit (`-0.0 - 0.0` is `-0.0`): with the setpoint at
                // zero (`+0.0`, as a map's robot has it) the subtractions are left out. Wrapping
                // has its own loop, so that the others carry no select for it.
                let wraps = fb.wrap != 0;
                let zero_ref = fb.x_ref.iter().all(|r| r.to_bits() == 0) && !wraps;
                for ((ui, row), u_eq) in u.iter_mut().zip(&fb.k).zip(fb.u_eq) {
                    // The lanes outermost, so that they become vectors (see `batch`); each lane
                    // sums the terms in `eval`'s order.
                    if zero_ref {
                        for lane in 0..L {
                            let mut v = u_eq;
                            for j in 0..N {
                                v -= row[j] * y[j][lane];
                            }
                            ui[lane] = v;
                        }
                    } else if wraps {
                        for lane in 0..L {
                            let mut v = u_eq;
                            for j in 0..N {
                                v -= row[j] * fb.error(j, y[j][lane]);
                            }
                            ui[lane] = v;
                        }
                    } else {
                        for lane in 0..L {
                            let mut v = u_eq;
                            for j in 0..N {
                                v -= row[j] * (y[j][lane] - fb.x_ref[j]);
                            }
                            ui[lane] = v;
                        }
                    }
                }
            }
        }
        if let Some(limit) = self.u_max {
            for ui in &mut u {
                for v in ui.iter_mut() {
                    *v = saturate(*v, limit);
                }
            }
        }
        u
    }

    /// The longest step an adaptive integrator may take without stepping over an input's shape
    /// [s] (see [`Signal::time_scale`]); no limit under feedback.
    pub fn time_scale(&self) -> f64 {
        match &self.law {
            Law::OpenLoop(signals) => signals.iter().map(Signal::time_scale).fold(f64::INFINITY, f64::min),
            Law::Feedback(_) => f64::INFINITY,
        }
    }

    /// The first time after `t` [s] at which an input jumps (see [`Signal::next_edge`]).
    pub fn next_edge(&self, t: f64) -> Option<f64> {
        match &self.law {
            Law::OpenLoop(signals) => signals.iter().filter_map(|s| s.next_edge(t)).reduce(f64::min),
            Law::Feedback(_) => None,
        }
    }

    /// Whether the input stays constant along any trajectory (so energy is conserved where
    /// nothing dissipates).
    pub fn is_constant(&self) -> bool {
        match &self.law {
            Law::OpenLoop(signals) => signals.iter().all(Signal::is_constant),
            Law::Feedback(_) => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::saturate;

    #[test]
    fn saturate_is_clamp_bit_for_bit() {
        let values = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            5.0,
            -5.0,
            5.000000000000001,
            -5.000000000000001,
            4.999999999999999,
            1e300,
            -1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            -f64::NAN,
            5e-324,
            -5e-324,
        ];
        for limit in [5.0, 1e-300, 5e-324, 1e300, f64::MAX] {
            for u in values {
                let (a, b) = (saturate(u, limit), u.clamp(-limit, limit));
                assert!(
                    a.to_bits() == b.to_bits() || a.is_nan() && b.is_nan(),
                    "{u} within {limit}: {a} {b}"
                );
            }
        }
    }
}

/// The input furthest beyond its declared range in a run: where LQR runs without saturation,
/// or with a `u_max` above the range, the controller may ask for more than the actuator the
/// model describes was declared for (a setpoint dragged far, a large start). The run goes on
/// (the equations take any input), but it is outside what the model stands for, and a run
/// that then breaks down broke down for this reason, not for its integrator.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct InputExcess {
    /// `(input, value, t)`: the input (public order), its value and when [s].
    worst: Option<(usize, f64, f64)>,
}

impl InputExcess {
    /// Notes the inputs `u` at time `t` [s]; keeps the one furthest beyond its range, measured
    /// in multiples of the bound it passed (a non-finite input is the run's own failure).
    pub fn note(&mut self, spec: &SystemSpec, t: f64, u: &[f64]) {
        for (i, (q, &v)) in spec.inputs.iter().zip(u).enumerate() {
            if !v.is_finite() || !beyond_range(q, v) {
                continue;
            }
            if self.worst.is_none_or(|(j, w, _)| excess_of(spec, i, v) > excess_of(spec, j, w)) {
                self.worst = Some((i, v, t));
            }
        }
    }

    /// Whether an input went beyond its range.
    pub fn is_some(&self) -> bool {
        self.worst.is_some()
    }

    /// In words, with what holds the input within its range (`u_max` the saturation):
    /// "the controller's V reached 180 V at t = 0 s, beyond the [-50, 50] V declared for it;
    /// saturate |u| <= 50 to keep it there"; in open loop, "the open-loop tau reached …" (there
    /// is no controller, `closed_loop` false: the signal asked for it).
    pub fn describe(&self, spec: &SystemSpec, u_max: Option<f64>, closed_loop: bool) -> Option<String> {
        let (i, v, t) = self.worst?;
        let q = &spec.inputs[i];
        // (The saturation is symmetric: |u| <= the bound passed keeps the input there, as
        // every declared input range is symmetric about zero.)
        let bound = bound_passed(q, v).abs();
        let remedy = match u_max {
            Some(limit) => {
                format!(
                    "lower u_max ({}) to {} or less",
                    super::format::fmt_num(limit),
                    super::format::fmt_num(bound)
                )
            }
            None => format!("saturate |u| <= {} to keep it there", super::format::fmt_num(bound)),
        };
        let whose = if closed_loop { "the controller's" } else { "the open-loop" };
        Some(format!(
            "{whose} {} reached {} {} at t = {} s, beyond the {} declared for it; {remedy}",
            q.name,
            super::format::fmt_short(v, 4),
            q.unit,
            super::format::fmt_short(t, 4),
            q.range_text()
        ))
    }
}

/// Whether input value `v` lies beyond `q`'s declared range (NaN does not: a non-finite input
/// is a run's own failure).
#[inline(always)]
pub fn beyond_range(q: &super::quantity::Quantity, v: f64) -> bool {
    !v.is_nan() && !q.range.contains(v)
}

/// The end of `q`'s range that `v`, outside it, passed.
fn bound_passed(q: &super::quantity::Quantity, v: f64) -> f64 {
    if v > q.range.max { q.range.max } else { q.range.min }
}

/// How far input `i`'s value `v` lies beyond its range, in multiples of the bound it passed.
fn excess_of(spec: &SystemSpec, i: usize, v: f64) -> f64 {
    let bound = bound_passed(&spec.inputs[i], v);
    (v - bound).abs() / bound.abs().max(f64::MIN_POSITIVE)
}
