//! The controller as a real one runs: at sample instants only, seeing a measurement with
//! noise and quantization (or an observer's estimate built from it), its output held between
//! samples (zero-order hold) and applied a whole number of samples late.
//!
//! [`Digital`] is the discrete part of the loop. The simulation stops its integration at each
//! sample time `k / rate` (k from 0, computed from the integer so it does not drift), calls
//! [`Digital::sample`] with the plant's true state, and holds what it returns until the next
//! one. Everything here is plain arithmetic, `libm` and the core's own `sin`/`cos`, with a
//! seeded generator of our own: a seeded run is the same bits natively and in wasm.

use std::collections::VecDeque;

use super::control::Controller;
use super::noise::Rng;
use super::trig::turned_near;

/// Without a sample rate, the sensor (and the observer) still sample: at this rate [Hz].
pub const SENSOR_RATE: f64 = 1000.0;

/// How one measured state is read: noise, then quantization.
#[derive(Clone, Debug, PartialEq)]
pub struct Channel {
    /// Public state index.
    pub state: usize,
    /// Standard deviation of the Gaussian noise, in the state's unit (0 for none).
    pub noise: f64,
    /// Quantization step in the state's unit (0 for none): `2 pi / counts` for an encoder.
    pub quantum: f64,
}

/// A steady-state Kalman filter on the linear model about `x_eq` (input `u_eq`), in the
/// public states, as it runs between the sensor's samples.
#[derive(Clone, Debug, PartialEq)]
pub struct Observer {
    pub x_eq: Vec<f64>,
    pub u_eq: Vec<f64>,
    pub form: FilterForm,
    /// The estimate it starts from (public states).
    pub start: Vec<f64>,
    /// The public states on a circle ([`SystemSpec::angles`](super::spec::SystemSpec::angles)).
    pub angles: &'static [usize],
}

impl Observer {
    /// The copy of the equilibrium the filter's linear model is taken about: `x_eq` moved by
    /// whole turns in the angles, to within `pi` of the estimate. The linear model is the same
    /// about every copy, and an estimate a turn away (the robot swung round) is near one.
    fn equilibrium_near(&self, estimate: &[f64]) -> Vec<f64> {
        let mut eq = self.x_eq.clone();
        for &i in self.angles {
            eq[i] = turned_near(eq[i], estimate[i]);
        }
        eq
    }

    /// A measurement `y` of public state `state` as the filter compares it with its estimate
    /// `near`: an angle on the copy of the circle nearest the estimate (a filter started at the
    /// equilibrium, a turn away from a body that starts swung round, sees the small difference).
    fn reading(&self, state: usize, y: f64, near: f64) -> f64 {
        if self.angles.contains(&state) { turned_near(y, near) } else { y }
    }
}

/// How the filter updates its estimate at a sample. Matrices are row-major; the columns of
/// `l` and `gy` are in the order of the measured channels.
#[derive(Clone, Debug, PartialEq)]
pub enum FilterForm {
    /// The discrete filter: predict over the period that ended with the input that was applied,
    /// `x_pred = x_eq + Ad (x_hat - x_eq) + Bd (u - u_eq)`, then correct with the new
    /// measurement, `x_hat = x_pred + L (y - C x_pred)`.
    Discrete { ad: Vec<Vec<f64>>, bd: Vec<Vec<f64>>, l: Vec<Vec<f64>> },
    /// The continuous filter `x_hat' = A (x_hat - x_eq) + B (u - u_eq) + L (y - C x_hat)` run
    /// exactly over the period that ended, with the input and the measurement held since the
    /// last sample: `e = F e + Gu (u - u_eq) + Gy (y - C x_eq)` for `e = x_hat - x_eq`, where
    /// `F = e^((A - L C) T)` and `[Gu Gy]` the zero-order hold of `[B L]` through it. The new
    /// measurement enters from the next period on (a continuous filter has no jump).
    Continuous { f: Vec<Vec<f64>>, gu: Vec<Vec<f64>>, gy: Vec<Vec<f64>> },
}

/// The discrete part of a sampled loop (see the module's documentation).
#[derive(Clone, Debug, PartialEq)]
pub struct Digital<const N: usize, const M: usize> {
    /// Samples per second [Hz]; sample `k` is taken at `k / rate`, computed from the integer.
    rate: f64,
    /// The next sample's number; it is taken at `next * period`.
    next: u64,
    /// The law evaluated at each sample (saturation included).
    law: Controller<N, M>,
    delay: usize,
    /// Inputs computed and not yet applied, oldest first.
    pending: VecDeque<[f64; M]>,
    /// What is applied before the first computed input arrives (the law at rest).
    rest: [f64; M],
    /// The input applied now.
    applied: [f64; M],
    channels: Vec<Channel>,
    seed: u64,
    rng: Rng,
    observer: Option<Observer>,
    /// The estimate (public states), when an observer runs.
    estimate: Vec<f64>,
    /// The last measurement (public states, NaN where not measured).
    measurement: Vec<f64>,
}

impl<const N: usize, const M: usize> Digital<N, M> {
    /// A loop that samples `rate` times a second [Hz] over `n` public states.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        rate: f64,
        delay: usize,
        law: Controller<N, M>,
        rest: [f64; M],
        channels: Vec<Channel>,
        seed: u64,
        observer: Option<Observer>,
        n: usize,
    ) -> Self {
        let estimate = observer.as_ref().map(|o| o.start.clone()).unwrap_or_default();
        Self {
            rate,
            next: 0,
            law,
            delay,
            pending: VecDeque::new(),
            rest,
            applied: rest,
            channels,
            seed,
            rng: Rng::new(seed),
            observer,
            estimate,
            measurement: vec![f64::NAN; n],
        }
    }

    /// The same loop from its start (sample 0, the seed's first number, the observer's
    /// starting estimate).
    pub fn fresh(&self) -> Self {
        let mut d = self.clone();
        d.next = 0;
        d.pending.clear();
        d.applied = d.rest;
        d.rng = Rng::new(d.seed);
        d.estimate = d.observer.as_ref().map(|o| o.start.clone()).unwrap_or_default();
        d.measurement.fill(f64::NAN);
        d
    }

    /// Takes over what a running loop has (its noise generator, estimate, delayed inputs and
    /// applied input), after an edit, so the run carries on rather than starting over. The
    /// next sample is the first of the new period at or after `t` [s].
    pub fn carry_on_from(&mut self, old: &Self, t: f64) {
        if old.seed == self.seed {
            self.rng = old.rng.clone();
        }
        if self.observer.is_some() && old.estimate.len() == self.measurement.len() {
            self.estimate = old.estimate.clone();
        }
        self.pending = old.pending.clone();
        while self.pending.len() > self.delay {
            self.pending.pop_front();
        }
        self.applied = old.applied;
        self.measurement = old.measurement.clone();
        if old.rate == self.rate {
            self.next = old.next;
        } else {
            self.start_at(t);
        }
    }

    /// Moves the next sample to the first of the period's grid at or after `t` [s] (a loop
    /// switched on, or a run moved, mid-way).
    pub fn start_at(&mut self, t: f64) {
        self.next = libm::ceil(t * self.rate - 1e-9).max(0.0) as u64;
    }

    /// The law evaluated at each sample.
    pub fn law(&self) -> &Controller<N, M> {
        &self.law
    }

    /// Samples per second [Hz].
    pub fn rate(&self) -> f64 {
        self.rate
    }

    /// How many samples were taken since the start (the next one's number).
    pub fn samples_taken(&self) -> u64 {
        self.next
    }

    /// When the next sample is taken [s].
    pub fn next_time(&self) -> f64 {
        self.next as f64 / self.rate
    }

    /// The input applied now.
    pub fn applied(&self) -> [f64; M] {
        self.applied
    }

    /// The inputs on their way, flat (`delay · M` values, input by input): the one held now,
    /// then those the next `delay - 1` samples apply, oldest first. What the loop's future
    /// depends on besides the plant's state (just after a sample without noise or observer;
    /// that sample's own input follows from the state). Before the first inputs arrive the
    /// queue holds the law at rest.
    pub fn on_the_way_into(&self, out: &mut Vec<f64>) {
        if self.delay == 0 {
            return;
        }
        out.extend_from_slice(&self.applied);
        let queued = self.pending.len().saturating_sub(1);
        for _ in queued..self.delay - 1 {
            out.extend_from_slice(&self.rest);
        }
        for u in self.pending.iter().take(queued) {
            out.extend_from_slice(u);
        }
    }

    /// Puts `inputs` on their way (as [`Digital::on_the_way_into`] gives them, `delay · M`
    /// values) in a loop that has not sampled yet: its first sample applies the first of them,
    /// and after it [`Digital::on_the_way_into`] gives `inputs` back.
    pub fn preload(&mut self, inputs: &[f64]) {
        self.pending =
            inputs.chunks_exact(M).take(self.delay).map(|c| std::array::from_fn(|i| c[i])).collect();
    }

    /// The observer's estimate (public states), if one runs.
    pub fn estimate(&self) -> Option<&[f64]> {
        self.observer.as_ref().map(|_| self.estimate.as_slice())
    }

    /// The last measurement (public states, NaN where not measured).
    pub fn measurement(&self) -> &[f64] {
        &self.measurement
    }

    /// Takes the sample due now: reads the true public state `x` through the sensor, updates
    /// the observer, evaluates the law on what the controller knows (`to_internal` turns a
    /// public state into the law's integrated one) and returns the input to hold from now.
    pub fn sample(&mut self, t: f64, x: &[f64], to_internal: impl Fn(&[f64]) -> [f64; N]) -> [f64; M] {
        // A continuous filter integrates the period that ended with what it saw during it: the
        // measurement before this sample's.
        if let Some(observer @ Observer { u_eq, form: FilterForm::Continuous { f, gu, gy }, .. }) =
            &self.observer
            && self.next > 0
        {
            let x_eq = &observer.equilibrium_near(&self.estimate);
            let e: Vec<f64> = self.estimate.iter().zip(x_eq).map(|(x, q)| x - q).collect();
            // A channel not read yet (a loop switched on mid-run) adds nothing.
            let seen: Vec<f64> = self
                .channels
                .iter()
                .map(|ch| match self.measurement[ch.state] {
                    y if y.is_nan() => self.estimate[ch.state] - x_eq[ch.state],
                    y => observer.reading(ch.state, y, self.estimate[ch.state]) - x_eq[ch.state],
                })
                .collect();
            for (i, xi) in self.estimate.iter_mut().enumerate() {
                let mut d = x_eq[i];
                for (j, ej) in e.iter().enumerate() {
                    d += f[i][j] * ej;
                }
                for k in 0..M {
                    d += gu[i][k] * (self.applied[k] - u_eq[k]);
                }
                for (c, y) in seen.iter().enumerate() {
                    d += gy[i][c] * y;
                }
                *xi = d;
            }
        }
        for ch in &self.channels {
            let mut v = x[ch.state];
            if ch.noise > 0.0 {
                v += ch.noise * self.rng.gaussian();
            }
            if ch.quantum > 0.0 {
                v = libm::round(v / ch.quantum) * ch.quantum;
            }
            self.measurement[ch.state] = v;
        }
        let known: Vec<f64> = match &self.observer {
            Some(observer @ Observer { u_eq, form: FilterForm::Discrete { ad, bd, l }, .. }) => {
                let n = observer.x_eq.len();
                if self.next > 0 {
                    let x_eq = observer.equilibrium_near(&self.estimate);
                    // Predict over the period that just ended, with the input that was applied.
                    let dx: Vec<f64> = (0..n).map(|j| self.estimate[j] - x_eq[j]).collect();
                    let mut pred = x_eq.clone();
                    for (i, p) in pred.iter_mut().enumerate() {
                        for (j, d) in dx.iter().enumerate() {
                            *p += ad[i][j] * d;
                        }
                        for k in 0..M {
                            *p += bd[i][k] * (self.applied[k] - u_eq[k]);
                        }
                    }
                    self.estimate = pred;
                }
                let innovation: Vec<f64> = self
                    .channels
                    .iter()
                    .map(|ch| {
                        let near = self.estimate[ch.state];
                        observer.reading(ch.state, self.measurement[ch.state], near) - near
                    })
                    .collect();
                for (x, row) in self.estimate.iter_mut().zip(l) {
                    for (gain, e) in row.iter().zip(&innovation) {
                        *x += gain * e;
                    }
                }
                self.estimate.clone()
            }
            Some(Observer { form: FilterForm::Continuous { .. }, .. }) => self.estimate.clone(),
            None => {
                let mut known = x.to_vec();
                for ch in &self.channels {
                    known[ch.state] = self.measurement[ch.state];
                }
                known
            }
        };
        let u = self.law.eval(t, &to_internal(&known));
        self.pending.push_back(u);
        self.applied = if self.pending.len() > self.delay {
            self.pending.pop_front().unwrap_or(self.rest)
        } else {
            self.rest
        };
        self.next += 1;
        self.applied
    }
}
