//! Step-response metrics of one output: rise time, overshoot, settling time, peak input.
//!
//! The definitions are python-control's `step_info` (and MATLAB's `stepinfo`), for a step from
//! `initial` to `target` (their `yfinal`), with the threshold crossings interpolated linearly
//! between samples rather than taken at the next sample:
//! - rise time: from the first time the output has covered 10 % of the step to the first time
//!   it has covered 90 %;
//! - overshoot: how far the output went past the target, in percent of the step (0 if never);
//! - settling time: the time after which the output stays within 2 % of the step around the
//!   target, measured from the step's start;
//! - peak input: the largest `|u|` of any input.
//!
//! A metric the response has not reached by its last sample (it has not risen, or it is still
//! outside the band) is `None`. [`StepTracker`] takes samples one at a time, so the app feeds
//! it every frame and the CLI every sample, with the same arithmetic.

/// Fraction of the step that starts the rise time.
pub const RISE_LOW: f64 = 0.1;
/// Fraction of the step that ends the rise time.
pub const RISE_HIGH: f64 = 0.9;
/// Half-width of the settling band, as a fraction of the step.
pub const SETTLING_BAND: f64 = 0.02;

/// The metrics of a step response (times in s from the step's start, overshoot in percent).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepMetrics {
    pub rise_time: Option<f64>,
    pub overshoot: Option<f64>,
    pub settling_time: Option<f64>,
    /// Largest `|u|` of any input (in its unit); `None` without inputs or samples.
    pub peak_input: Option<f64>,
}

/// Step metrics computed as samples arrive.
#[derive(Clone, Debug, PartialEq)]
pub struct StepTracker {
    /// Time of the step [s].
    pub t0: f64,
    pub initial: f64,
    pub target: f64,
    /// The last sample `(t, fraction of the step covered)`.
    last: Option<(f64, f64)>,
    rise_low: Option<f64>,
    rise_high: Option<f64>,
    /// Largest fraction of the step covered.
    peak: f64,
    /// When the output last entered the settling band (`None` while outside).
    entered_band: Option<f64>,
    peak_input: Option<f64>,
}

/// The smallest step measured, relative to the larger of its ends and of the output's SI
/// unit: a run that settled leaves the output a few 1e-17 off its target, and a "step" of that
/// size measured round-off (a rise time of the noise).
pub const MIN_STEP: f64 = 1e-9;

/// Whether `initial` to `target` is a step to measure: finite, and larger than [`MIN_STEP`]
/// times the larger of 1 and its ends' magnitudes.
pub fn is_step(initial: f64, target: f64) -> bool {
    let step = target - initial;
    step.is_finite() && step.abs() > MIN_STEP * initial.abs().max(target.abs()).max(1.0)
}

impl StepTracker {
    /// A step from `initial` to `target` at time `t0` [s]. `None` for a step too small to
    /// measure ([`is_step`]), where none of the metrics means anything.
    pub fn new(t0: f64, initial: f64, target: f64) -> Option<Self> {
        is_step(initial, target).then_some(Self {
            t0,
            initial,
            target,
            last: None,
            rise_low: None,
            rise_high: None,
            peak: f64::NEG_INFINITY,
            entered_band: None,
            peak_input: None,
        })
    }

    /// Adds the sample at time `t` [s] (after the previous one): output `y`, inputs `u`.
    pub fn push(&mut self, t: f64, y: f64, u: &[f64]) {
        let f = (y - self.initial) / (self.target - self.initial);
        let inside = |f: f64| (f - 1.0).abs() <= SETTLING_BAND;
        // Where the straight line from the previous sample reaches `level`, if it does here.
        let crossing = |last: Option<(f64, f64)>, level: f64, up: bool| -> Option<f64> {
            let reached = |v: f64| if up { v >= level } else { v <= level };
            match last {
                None => reached(f).then_some(t),
                Some((t_prev, f_prev)) if !reached(f_prev) && reached(f) => {
                    Some(t_prev + (t - t_prev) * (level - f_prev) / (f - f_prev))
                }
                Some(_) => None,
            }
        };
        if self.rise_low.is_none() {
            self.rise_low = crossing(self.last, RISE_LOW, true);
        }
        if self.rise_high.is_none() {
            self.rise_high = crossing(self.last, RISE_HIGH, true);
        }
        if f.is_finite() {
            self.peak = self.peak.max(f);
        }
        match (inside(f), self.last) {
            (false, _) => self.entered_band = None,
            (true, None) => self.entered_band = Some(t),
            (true, Some((t_prev, f_prev))) if !inside(f_prev) => {
                // Into the band through its near edge (from below) or its far edge (from above).
                let edge = if f_prev < f { 1.0 - SETTLING_BAND } else { 1.0 + SETTLING_BAND };
                self.entered_band = Some(t_prev + (t - t_prev) * (edge - f_prev) / (f - f_prev));
            }
            (true, Some(_)) => {}
        }
        for ui in u {
            let a = ui.abs();
            self.peak_input = Some(self.peak_input.map_or(a, |p| p.max(a)));
        }
        self.last = Some((t, f));
    }

    /// The metrics of the samples so far.
    pub fn metrics(&self) -> StepMetrics {
        let rise_time = match (self.rise_low, self.rise_high) {
            (Some(low), Some(high)) => Some(high - low),
            _ => None,
        };
        StepMetrics {
            rise_time,
            overshoot: self.last.map(|_| 100.0 * (self.peak - 1.0).max(0.0)),
            settling_time: self.entered_band.map(|t| t - self.t0),
            peak_input: self.peak_input,
        }
    }
}

/// The metrics of a sampled response `(t, y, u)` to a step from `initial` to `target` at the
/// first sample's time; `None` for a step too small to measure ([`is_step`]).
pub fn step_metrics<'a>(
    samples: impl IntoIterator<Item = (f64, f64, &'a [f64])>,
    initial: f64,
    target: f64,
) -> Option<StepMetrics> {
    let mut samples = samples.into_iter().peekable();
    let t0 = samples.peek().map_or(0.0, |s| s.0);
    let mut tracker = StepTracker::new(t0, initial, target)?;
    for (t, y, u) in samples {
        tracker.push(t, y, u);
    }
    Some(tracker.metrics())
}
