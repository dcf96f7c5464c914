//! A complete, validated description of a run (system, parameters, initial state, controller,
//! integrator) and how it becomes a [`Simulation`]. The CLI, scenario files and the app all go
//! through here, so a value is checked once, in one place, with one kind of message. The top of
//! the core: it imports from the layers below and nothing imports it but the region-of-attraction maps (`roa`).

use super::control::{InputExcess, Kick, MAX_KICKS, Signal};
use super::design::ControlMode;
use super::design::{
    ControlConfig, GainDesign, LoopConfig, ObserverKind, build_loop, check_kick, design_dlqr, design_kalman,
    design_lqr, dlqr_source, linearize_model, lqr_source,
};
use nalgebra::{Complex, DMatrix};

use super::discrete::{DlqrDesign, KalmanDesign, dlqr, zoh};
use super::error::{Error, MAX_STEPS_PER_SECOND, Result, spelled_enum};
use super::integrate::{Integrator, Method, rk4_step_limit};
use super::linear_sim::LinearSim;
use super::linearize::{Linearization, MatrixFormat};
use super::lqr::LqrDesign;
use super::lqr::lqr;
use super::model::Model as _;
use super::response::{StepMetrics, StepTracker};
use super::sim::{Sim, Simulation};
use super::spec::{QuantityKind, SystemSpec, check_value, check_values, check_weights, lookup};
use super::spectrum::eigenvalues;
use super::systems::{SystemKind, with_model};

spelled_enum! {
    /// Which model a run integrates.
    pub enum ModelKind ("model") {
        /// The equations of motion as they are.
        #[default]
        Nonlinear = "nonlinear",
        /// Their linearization about the setpoint's equilibrium.
        Linear = "linear",
    }
}

/// A step response of the setpoint's state ([`Setup::step_response`]).
#[derive(Debug)]
pub struct StepResponse {
    /// The state's index (public order).
    pub output: usize,
    pub initial: f64,
    pub target: f64,
    pub nonlinear: RunResponse,
    pub linear: RunResponse,
}

/// One model's part of a [`StepResponse`].
#[derive(Debug)]
pub struct RunResponse {
    pub metrics: StepMetrics,
    /// How far the run got [s].
    pub t_end: f64,
    /// Why it stopped early (the robot fell, or the run left the model's domain): the metrics
    /// are those up to there.
    pub error: Option<String>,
    /// The input furthest beyond its declared range at the samples, where the controller
    /// asked for more (no saturation, or a `u_max` above the range).
    pub input_excess: InputExcess,
}

/// A full run description, every value validated where it is set.
#[derive(Clone, Debug, PartialEq)]
pub struct Setup {
    pub system: SystemKind,
    /// Parameter values in declaration order.
    pub params: Vec<f64>,
    /// Initial state overrides (public order); `None` takes the documented default.
    pub init: Vec<Option<f64>>,
    pub control: ControlConfig,
    pub integrator: Integrator,
}

impl Setup {
    pub fn new(system: SystemKind) -> Self {
        let spec = system.spec();
        Self {
            system,
            params: spec.default_params(),
            init: vec![None; spec.states.len()],
            control: ControlConfig::new(spec),
            integrator: Integrator::rk4(spec.default_dt),
        }
    }

    pub fn spec(&self) -> &'static SystemSpec {
        self.system.spec()
    }

    /// Finds `name` among the declared quantities of `kind` and checks `value` against its range;
    /// returns its index.
    fn checked(&self, kind: QuantityKind, name: &str, value: f64) -> Result<usize> {
        let spec = self.spec();
        let i = lookup(spec, kind, name)?;
        check_value(spec, kind, &spec.list(kind)[i], value)?;
        Ok(i)
    }

    /// Sets one parameter by name, checked against its range.
    pub fn set_param(&mut self, name: &str, value: f64) -> Result<()> {
        let i = self.checked(QuantityKind::Parameter, name, value)?;
        self.params[i] = value;
        Ok(())
    }

    /// Sets one initial state value by name, checked against its range.
    pub fn set_init(&mut self, name: &str, value: f64) -> Result<()> {
        let i = self.checked(QuantityKind::State, name, value)?;
        self.init[i] = Some(value);
        Ok(())
    }

    /// Sets a constant open-loop input by name.
    pub fn set_input(&mut self, name: &str, value: f64) -> Result<()> {
        let i = self.checked(QuantityKind::Input, name, value)?;
        self.control.signals[i] = Some(Signal::constant(value));
        Ok(())
    }

    /// Sets one setpoint value by name.
    pub fn set_setpoint(&mut self, name: &str, value: f64) -> Result<()> {
        let i = self.checked(QuantityKind::Setpoint, name, value)?;
        self.control.setpoint[i] = value;
        Ok(())
    }

    /// Sets the integrator, checked.
    pub fn set_integrator(&mut self, integrator: Integrator) -> Result<()> {
        integrator.check()?;
        self.integrator = integrator;
        Ok(())
    }

    /// The initial state: defaults for these parameters, with the overrides applied.
    pub fn initial_state(&self) -> Vec<f64> {
        let mut x = self.system.default_state(&self.params);
        for (xi, o) in x.iter_mut().zip(&self.init) {
            if let Some(v) = o {
                *xi = *v;
            }
        }
        x
    }

    /// Whether a run may start at public state `x` under these parameters: each value in its
    /// state's range, and the model's own conditions (the robot's body above the floor).
    pub fn check_start(&self, x: &[f64]) -> Result<()> {
        check_values(self.spec(), QuantityKind::State, x)?;
        with_model!(self.system, |S, _N, _M| {
            S::from_params(&self.params)
                .check_state(x)
                .map_err(|reason| Error::ImpossibleState { system: self.spec().name, reason })
        })
    }

    /// Validates everything together and starts the simulation at `t = 0`.
    pub fn build(&self) -> Result<Box<dyn Simulation>> {
        check_values(self.spec(), QuantityKind::Parameter, &self.params)?;
        let x = self.initial_state();
        check_values(self.spec(), QuantityKind::State, &x)?;
        with_model!(self.system, |S, N, M| {
            let model = S::from_params(&self.params);
            model
                .check_state(&x)
                .map_err(|reason| Error::ImpossibleState { system: self.spec().name, reason })?;
            let (law, digital) = build_loop(&model, &self.control)?;
            let mut sim = Sim::<S, N, M>::with_loop(model, &x, law, digital, self.integrator);
            sim.set_disturbance(self.control.disturbance);
            sim.set_kicks(&self.control.kicks);
            Ok(Box::new(sim) as Box<dyn Simulation>)
        })
    }

    /// The linear model about the setpoint's equilibrium, started from the same initial state
    /// with the same controller and integrator (the app's linear ghost; `simulate --model
    /// linear`).
    pub fn build_linear(&self) -> Result<Box<dyn Simulation>> {
        self.build_linear_from(0.0, &self.initial_state())
    }

    /// The linear model started at public state `x` at time `t0` [s] (the ghost switched on
    /// while a run goes).
    pub fn build_linear_from(&self, t0: f64, x: &[f64]) -> Result<Box<dyn Simulation>> {
        check_values(self.spec(), QuantityKind::Parameter, &self.params)?;
        check_values(self.spec(), QuantityKind::State, x)?;
        with_model!(self.system, |S, N, M| {
            let model = S::from_params(&self.params);
            model
                .check_state(x)
                .map_err(|reason| Error::ImpossibleState { system: self.spec().name, reason })?;
            let sim = LinearSim::<S, N, M>::new(model, x, t0, &self.control, self.integrator)?;
            Ok(Box::new(sim) as Box<dyn Simulation>)
        })
    }

    /// The nonlinear model ([`Setup::build`]) or its linearization ([`Setup::build_linear`]).
    pub fn build_model(&self, model: ModelKind) -> Result<Box<dyn Simulation>> {
        match model {
            ModelKind::Nonlinear => self.build(),
            ModelKind::Linear => self.build_linear(),
        }
    }

    /// The state the setpoint holds (its first setpoint: pulleys `x`, drone `x_m`, robot
    /// `theta1`), whose step response the metrics describe; `None` for the pendulum.
    pub fn setpoint_output(&self) -> Option<usize> {
        let spec = self.spec();
        let name = spec.setpoints.first()?.name;
        spec.states.iter().position(|q| q.name == name)
    }

    /// The step response of the setpoint's state from the initial state to the equilibrium
    /// the setpoint picks, for the nonlinear model and for its linearization, over `t_end`
    /// seconds sampled every `every` seconds.
    pub fn step_response(&self, t_end: f64, every: f64) -> Result<StepResponse> {
        let output = self.setpoint_output().ok_or_else(|| {
            Error::Unsupported(format!("'{}' has no setpoint, so no step response", self.spec().name))
        })?;
        let lin = self.linearize()?;
        let initial = self.initial_state()[output];
        let target = lin.x_eq[output];
        let zero_step = || {
            Error::Unsupported(format!(
                "the step of '{}' is zero: it starts at its target {} (within 1e-9 of it, relative, or of \
                 its unit); give another --init or --setpoint",
                self.spec().states[output].name,
                crate::dynamics::format::fmt_num(target)
            ))
        };
        StepTracker::new(0.0, initial, target).ok_or_else(zero_step)?;
        let run = |mut sim: Box<dyn Simulation>| -> RunResponse {
            let mut tracker = StepTracker::new(0.0, initial, target);
            let mut error = None;
            let mut input_excess = InputExcess::default();
            let spec = self.spec();
            input_excess.note(spec, sim.t(), &sim.input());
            let fell = |sim: &dyn Simulation| {
                sim.events().iter().find(|e| e.kind == super::model::EventKind::Fell).map(|e| e.t)
            };
            if sim.is_down() {
                error = Some("the robot lies on the floor from the start: no step to measure".to_string());
            }
            for t in sample_times(t_end, every).into_iter().take_while(|_| error.is_none()) {
                if let Err(e) = sim.advance_to(t) {
                    error = Some(e.to_string());
                    break;
                }
                if let Some(at) = fell(sim.as_ref()) {
                    // Lying on the floor is not a response of the loop: the metrics stop here.
                    error = Some(format!(
                        "the robot fell at t = {} s (its body hit the floor): the metrics are those up to there",
                        crate::dynamics::format::fmt_short(at, 4)
                    ));
                    break;
                }
                let u = sim.input();
                input_excess.note(spec, sim.t(), &u);
                if let Some(tr) = tracker.as_mut() {
                    tr.push(sim.t(), sim.state()[output], &u);
                }
            }
            RunResponse {
                metrics: tracker.map(|t| t.metrics()).unwrap_or_default(),
                t_end: sim.t(),
                error,
                input_excess,
            }
        };
        Ok(StepResponse {
            output,
            initial,
            target,
            nonlinear: run(self.build()?),
            linear: run(self.build_linear()?),
        })
    }

    /// Whether the configured integrator can carry the fastest pole of the linearization at
    /// the setpoint's equilibrium (closed loop under LQR): RK4 at its fixed step must be inside
    /// its stability region (else `Err(Error::Stiff)`, with the largest stable step), and no
    /// integrator may need more than [`MAX_STEPS_PER_SECOND`] steps a simulated second for
    /// stability alone (else `Err(Error::TooStiff)`). A setup whose linearization or design
    /// fails passes (that error is reported where it happens).
    pub fn check_step(&self) -> Result<()> {
        let (poles, closed_loop) = match self.control.mode {
            ControlMode::Lqr if !self.spec().inputs.is_empty() => match self.lqr() {
                Ok((_, design)) => (design.closed_loop, true),
                Err(_) => return Ok(()),
            },
            _ => match self.linearize().ok().and_then(|lin| eigenvalues(&lin.a)) {
                Some(poles) => (poles, false),
                None => return Ok(()),
            },
        };
        let limiting =
            poles.iter().map(|l| (l, rk4_step_limit(l.re, l.im))).min_by(|a, b| a.1.total_cmp(&b.1));
        let Some((pole, dt_max)) = limiting else { return Ok(()) };
        let system = self.spec().name;
        let pole = (pole.re, pole.im);
        // Explicit methods' stability regions reach about 3 |lambda| dt (RK4 2.8, Dormand–Prince
        // 3.3): the step count follows from RK4's.
        let steps_per_second = 1.0 / dt_max;
        if steps_per_second > MAX_STEPS_PER_SECOND {
            return Err(Error::TooStiff { system, closed_loop, pole, steps_per_second });
        }
        let dt = self.integrator.dt;
        if self.integrator.method == Method::Rk4 && dt > dt_max {
            return Err(Error::Stiff { system, closed_loop, pole, dt, dt_max });
        }
        Ok(())
    }

    /// Linearization at the setpoint's equilibrium.
    pub fn linearize(&self) -> Result<Linearization> {
        check_values(self.spec(), QuantityKind::Parameter, &self.params)?;
        with_model!(self.system, |S, N, M| linearize_model::<S, N, M>(
            &S::from_params(&self.params),
            &self.control.setpoint
        ))
    }

    /// The discrete LQR at `rate` [Hz] for the zero-order-hold model at the setpoint's
    /// equilibrium, with the configured weights.
    pub fn dlqr(&self, rate: f64) -> Result<(Linearization, DlqrDesign)> {
        check_values(self.spec(), QuantityKind::Parameter, &self.params)?;
        with_model!(self.system, |S, N, M| design_dlqr::<S, N, M>(
            &S::from_params(&self.params),
            &self.control,
            rate
        ))
    }

    /// The steady-state Kalman filter for the configured measurement and noise weights
    /// (`control.sampling`): discrete at its sample rate, continuous without one.
    pub fn lqe(&self) -> Result<(Linearization, KalmanDesign)> {
        check_values(self.spec(), QuantityKind::Parameter, &self.params)?;
        // What is designed here is the observer, whether or not a run would use it.
        let sampling = LoopConfig { observer: ObserverKind::Kalman, ..self.control.sampling.clone() };
        sampling.check(self.spec())?;
        let period = sampling.sample_rate.map(|r| 1.0 / r);
        with_model!(self.system, |S, N, M| design_kalman::<S, N, M>(
            &S::from_params(&self.params),
            &sampling,
            &self.control.setpoint,
            period
        ))
    }

    /// Checks kicks for this system: forced coordinates of it, sound impulses and times.
    pub fn check_kicks(&self, kicks: &[Kick]) -> Result<()> {
        if kicks.len() > MAX_KICKS {
            return Err(Error::Unsupported(format!(
                "a run keeps at most {MAX_KICKS} kicks, got {}",
                kicks.len()
            )));
        }
        with_model!(self.system, |S, N, M| kicks.iter().try_for_each(check_kick::<S, N, M>))
    }

    /// The Kalman filter the run's observer uses: discrete at the loop's rate (the sensor's
    /// where the controller is continuous) for [`ObserverKind::Kalman`], continuous for
    /// [`ObserverKind::KalmanContinuous`]; with the period it was designed for (`None`:
    /// continuous, its eigenvalues in the s-plane). Designed on the design parameters where
    /// the loop has them. `Err` without an observer.
    pub fn loop_observer(&self) -> Result<(Linearization, KalmanDesign, Option<f64>)> {
        let sampling = &self.control.sampling;
        let period = match sampling.observer {
            ObserverKind::None => return Err(Error::Control("the loop has no observer".into())),
            ObserverKind::Kalman => Some(1.0 / sampling.rate()),
            ObserverKind::KalmanContinuous => None,
        };
        sampling.check(self.spec())?;
        let params = sampling.design_params.as_ref().unwrap_or(&self.params);
        check_values(self.spec(), QuantityKind::Parameter, params)?;
        let (lin, kalman) = with_model!(self.system, |S, N, M| design_kalman::<S, N, M>(
            &S::from_params(params),
            sampling,
            &self.control.setpoint,
            period
        ))?;
        Ok((lin, kalman, period))
    }

    /// The LQR gain the loop uses and the closed loop's poles with it, on this plant: designed
    /// on the design parameters where the loop has them (model mismatch), discrete where the
    /// loop asks for it; where the loop is sampled, the poles are those of the sampled closed
    /// loop with its delay line ([`delayed_loop`]; the delay's own poles at `z = 0` left out),
    /// given as the s-plane poles `ln(z) / T` so they sit on the same map as continuous ones.
    pub fn loop_gain(&self) -> Result<(DMatrix<f64>, Vec<Complex<f64>>)> {
        let (plant, _, gain) = self.loop_design()?;
        let k = gain.k().clone();
        let rate = self.control.sampling.sample_rate;
        let sampling = &self.control.sampling;
        let poles = match rate {
            Some(rate) => {
                let (ad, bd) = zoh(&plant.a, &plant.b, 1.0 / rate);
                let z = eigenvalues(&delayed_loop(&ad, &bd, &k, sampling.delay as usize)).unwrap_or_default();
                // A pure delay's poles sit at z = 0 (no continuous equivalent): left out.
                z.iter()
                    .filter(|z| libm::hypot(z.re, z.im) > 1e-12)
                    .map(|z| {
                        Complex::new(
                            libm::log(libm::hypot(z.re, z.im)) * rate,
                            libm::atan2(z.im, z.re) * rate,
                        )
                    })
                    .collect()
            }
            None => eigenvalues(&(&plant.a - &plant.b * &k)).unwrap_or_default(),
        };
        Ok((k, poles))
    }

    /// The design behind [`Setup::loop_gain`]: the plant's linearization, the one the gain was
    /// designed on (the design parameters' where the loop has them), and the design.
    fn loop_design(&self) -> Result<(Linearization, Linearization, LoopGain)> {
        let sampling = &self.control.sampling;
        sampling.check(self.spec())?;
        check_weights(self.spec(), &self.control.q, &self.control.r)?;
        let plant = self.linearize()?;
        let designed = match &sampling.design_params {
            Some(p) => Setup { params: p.clone(), ..self.clone() }.linearize()?,
            None => plant.clone(),
        };
        let (q, r, names) = (&self.control.q, &self.control.r, designed.coordinates);
        let gain = match (sampling.gain_design, sampling.sample_rate) {
            (GainDesign::Discrete, Some(rate)) => {
                LoopGain::Discrete(1.0 / rate, dlqr(&designed.a, &designed.b, q, r, 1.0 / rate, names)?)
            }
            _ => LoopGain::Continuous(lqr(&designed.a, &designed.b, q, r, names)?),
        };
        Ok((plant, designed, gain))
    }

    /// The gain the loop uses, with what it was designed from, as MATLAB, NumPy or LaTeX source
    /// ([`lqr_source`], [`dlqr_source`]): what the app's "copy as" buttons under the gain copy.
    pub fn loop_gain_source(&self, format: MatrixFormat) -> Result<String> {
        let (_, designed, gain) = self.loop_design()?;
        let (inputs, q, r) = (self.spec().inputs, &self.control.q, &self.control.r);
        Ok(match &gain {
            LoopGain::Continuous(design) => lqr_source(&designed, inputs, q, r, design, format),
            LoopGain::Discrete(period, design) => {
                dlqr_source(&designed, inputs, q, r, *period, design, format)
            }
        })
    }

    /// The LQR loop's verdict where it does not grow (the other case is
    /// [`Setup::unstable_loop`]), from the same poles `(re, im)` [1/s]: asymptotically stable
    /// with its slowest pole and time constant, or marginally stable where a pole lies on the
    /// axis (to rounding). Beside the open-loop verdict, so that under LQR the status says what
    /// the loop does, not only what the plant alone would. `None` where a pole grows, where there
    /// are none, or not under LQR.
    pub fn stable_loop(&self, poles: &[(f64, f64)]) -> Option<String> {
        if self.control.mode != ControlMode::Lqr || self.unstable_loop(poles).is_some() {
            return None;
        }
        let &(re, im) = poles.iter().max_by(|a, b| a.0.total_cmp(&b.0))?;
        if re.is_nan() {
            return None;
        }
        let sampling = &self.control.sampling;
        let which = match (sampling.sample_rate, sampling.delay) {
            (Some(rate), 0) => format!("closed loop sampled at {} Hz", super::format::fmt_short(rate, 4)),
            (Some(rate), d) => format!(
                "closed loop sampled at {} Hz, {d} sample{} late",
                super::format::fmt_short(rate, 4),
                if d == 1 { "" } else { "s" }
            ),
            (None, _) => "closed loop".to_owned(),
        };
        let pole = super::format::fmt_complex(re, im, 3);
        // The same threshold as `unstable_loop`'s: below it the pole is on the axis.
        if re.abs() <= 1e-9 * libm::hypot(re, im).max(1.0) {
            return Some(format!(
                "{which}: marginally stable (a pole at {pole} /s neither grows nor decays)"
            ));
        }
        Some(format!(
            "{which}: asymptotically stable (slowest pole {pole} /s, time constant {})",
            super::format::fmt_duration(-1.0 / re)
        ))
    }

    /// Where the LQR loop as it runs is unstable, says so and why, from its poles (those of
    /// [`Setup::loop_gain`], `(re, im)` [1/s]): a sampled loop too slow for its gain, or a gain
    /// designed on other parameters than the plant's. (The continuous design on the plant's own
    /// parameters is always stable.) `None` where no pole grows, or not under LQR.
    pub fn unstable_loop(&self, poles: &[(f64, f64)]) -> Option<String> {
        if self.control.mode != ControlMode::Lqr {
            return None;
        }
        let &(re, im) = poles.iter().max_by(|a, b| a.0.total_cmp(&b.0))?;
        // (A pole on the axis, to rounding, is not growth.)
        if re.is_nan() || re <= 1e-9 * libm::hypot(re, im).max(1.0) {
            return None;
        }
        let pole = format!(
            "its pole at {} /s grows like exp({} t)",
            super::format::fmt_complex(re, im, 3),
            super::format::fmt_short(re, 4)
        );
        let sampling = &self.control.sampling;
        Some(match sampling.sample_rate {
            Some(rate) => {
                let late = match sampling.delay {
                    0 => String::new(),
                    d => format!(", {d} samples late,"),
                };
                let remedy = match sampling.gain_design {
                    GainDesign::Continuous => "raise the sample rate, or design the gain for it (discrete)",
                    GainDesign::Discrete if sampling.delay > 0 => {
                        "raise the sample rate, or shorten the delay"
                    }
                    GainDesign::Discrete => "raise the sample rate",
                };
                format!(
                    "the closed loop sampled at {} Hz{late} is unstable: {pole}; {remedy}",
                    super::format::fmt_short(rate, 4)
                )
            }
            None if sampling.design_params.is_some() => format!(
                "the gain designed on the nominal parameters does not hold this plant: the closed loop is \
                 unstable, {pole}"
            ),
            None => format!("the closed loop is unstable: {pole}"),
        })
    }

    /// LQR design at the setpoint's equilibrium with the configured weights.
    pub fn lqr(&self) -> Result<(Linearization, LqrDesign)> {
        check_values(self.spec(), QuantityKind::Parameter, &self.params)?;
        with_model!(self.system, |S, N, M| design_lqr::<S, N, M>(
            &S::from_params(&self.params),
            &self.control
        ))
    }
}

/// The sampled closed loop with the input applied `delay` samples late: the state `x` and the
/// inputs on their way, oldest first, `[x; w_1 .. w_d]` with `x' = A_d x + B_d w_1`,
/// `w_i' = w_(i+1)`, `w_d' = -K x` (`A_d - B_d K` without delay). Beyond 50 samples of delay
/// the matrix would be too large to take apart on every edit: the delay is left out then.
pub fn delayed_loop(ad: &DMatrix<f64>, bd: &DMatrix<f64>, k: &DMatrix<f64>, delay: usize) -> DMatrix<f64> {
    let (n, m) = (ad.nrows(), bd.ncols());
    if delay == 0 || delay > 50 {
        return ad - bd * k;
    }
    let size = n + delay * m;
    let mut z = DMatrix::zeros(size, size);
    z.view_mut((0, 0), (n, n)).copy_from(ad);
    z.view_mut((0, n), (n, m)).copy_from(bd);
    for i in 0..delay - 1 {
        let row = n + i * m;
        z.view_mut((row, row + m), (m, m)).fill_with_identity();
    }
    z.view_mut((n + (delay - 1) * m, 0), (m, n)).copy_from(&(-k));
    z
}

/// Sample times `0, every, 2 every, ...` up to and including `t_end`, computed from integers so
/// they do not drift.
pub fn sample_times(t_end: f64, every: f64) -> Vec<f64> {
    let n = (t_end / every * (1.0 + 1e-12)).floor() as u64;
    let mut times: Vec<f64> = (0..=n).map(|k| k as f64 * every).collect();
    if let Some(&last) = times.last()
        && t_end - last > 1e-9 * every
    {
        times.push(t_end);
    }
    times
}

/// A loop's LQR gain: continuous, or discrete at a sample time [s].
enum LoopGain {
    Continuous(LqrDesign),
    Discrete(f64, DlqrDesign),
}

impl LoopGain {
    fn k(&self) -> &DMatrix<f64> {
        match self {
            Self::Continuous(design) => &design.k,
            Self::Discrete(_, design) => &design.k,
        }
    }
}
