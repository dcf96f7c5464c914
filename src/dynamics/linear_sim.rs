//! The linearized model simulated like the nonlinear one (the app's "linear ghost", the CLI's
//! `simulate --model linear`): `dy/dt = A (y - y_eq) + B (u - u_eq)` about the setpoint's
//! equilibrium, with the same controller (saturation included), the same integrator and the
//! same reporting as the nonlinear run, so that the two can be compared sample by sample.
//!
//! The linear model lives in the coordinates of the linearization, embedded in the integrated
//! state ([`Model::linear_slots`]): the public states for three systems, the bob's horizontal
//! position and velocity for the pendulum (its height stays at the bottom's). It has no
//! contacts, no stiction and no floor: that is what it leaves out.

use super::control::Kick;
use super::design::{ControlConfig, build_loop, linearize_model};
use super::error::{Error, Result};
use super::integrate::Integrator;
use super::model::{Event, External, Forced, Model};
use super::quantity::Quantity;
use super::sim::{Sim, Simulation, Stats};
use super::spec::{Parameters, QuantityKind, SystemSpec, check_values};
use super::systems::{Kind, SystemKind};

/// A model's linearization about an equilibrium, as a model of its own.
#[derive(Clone, Debug)]
pub struct Linear<S: Model<N, M>, const N: usize, const M: usize> {
    /// The model linearized (its parameters, its reporting).
    nominal: S,
    a: [[f64; N]; N],
    b: [[f64; M]; N],
    /// The equilibrium in the integrated state.
    y_eq: [f64; N],
    u_eq: [f64; M],
    /// Which integrated values the linear model moves; the others stay at `y_eq`.
    moved: [bool; N],
    /// Per forced coordinate, `dy/dt` per unit of external force at the equilibrium.
    forced: Vec<[f64; N]>,
    /// The external force acting (see [`Model::with_external`]).
    external: External,
}

impl<S: Model<N, M>, const N: usize, const M: usize> Linear<S, N, M> {
    /// The linearization of `nominal` about the equilibrium `setpoint` picks.
    pub fn new(nominal: S, setpoint: &[f64]) -> Result<Self> {
        let lin = linearize_model(&nominal, setpoint)?;
        let slots = nominal.linear_slots(lin.coordinates).ok_or_else(|| {
            Error::Unsupported(format!(
                "the linear model of '{}' at this equilibrium cannot be simulated in its state",
                S::SPEC.name
            ))
        })?;
        let y_eq = nominal.to_internal(&lin.x_eq);
        let mut a = [[0.0; N]; N];
        let mut b = [[0.0; M]; N];
        let mut moved = [false; N];
        for (i, &si) in slots.iter().enumerate() {
            moved[si] = true;
            for (j, &sj) in slots.iter().enumerate() {
                a[si][sj] = lin.a[(i, j)];
            }
            for (k, bk) in b[si].iter_mut().enumerate() {
                *bk = lin.b[(i, k)];
            }
        }
        let mut u_eq = [0.0; M];
        u_eq.copy_from_slice(&lin.u_eq);
        // The force enters the equations linearly: its column is the change it makes at the
        // equilibrium, in the values the linear model moves.
        let mode = nominal.mode_at(&y_eq, &u_eq);
        let base = nominal.rhs(mode, &y_eq, &u_eq);
        let forced = (0..S::FORCED.len())
            .map(|coordinate| {
                let pushed = nominal.with_external(External::on(coordinate, 1.0)).rhs(mode, &y_eq, &u_eq);
                std::array::from_fn(|i| if moved[i] { pushed[i] - base[i] } else { 0.0 })
            })
            .collect();
        Ok(Self { nominal, a, b, y_eq, u_eq, moved, forced, external: External::default() })
    }

    pub fn nominal(&self) -> &S {
        &self.nominal
    }
}

impl<S: Model<N, M>, const N: usize, const M: usize> Parameters for Linear<S, N, M> {
    /// The linearization about the default setpoint (a [`LinearSim`] re-linearizes about the
    /// configured one); where that has no equilibrium, `dy/dt = 0` about the default state.
    fn from_params(values: &[f64]) -> Self {
        let nominal = S::from_params(values);
        let setpoint: Vec<f64> = S::SPEC.setpoints.iter().map(|q| q.default).collect();
        Self::new(nominal.clone(), &setpoint).unwrap_or_else(|_| {
            let y_eq = nominal.to_internal(&nominal.default_state());
            Self {
                nominal,
                a: [[0.0; N]; N],
                b: [[0.0; M]; N],
                y_eq,
                u_eq: [0.0; M],
                moved: [false; N],
                forced: Vec::new(),
                external: External::default(),
            }
        })
    }

    fn params(&self) -> Vec<f64> {
        self.nominal.params()
    }
}

impl<S: Model<N, M>, const N: usize, const M: usize> Model<N, M> for Linear<S, N, M> {
    type Mode = ();
    type Aux = S::Aux;
    const SPEC: &'static SystemSpec = S::SPEC;
    const HYBRID: bool = false;
    const LINEARIZED: bool = true;
    const FORCED: &'static [Forced] = S::FORCED;

    fn with_external(&self, external: External) -> Self {
        Self { external, ..self.clone() }
    }

    /// The nominal model's map, with the values the linear model does not move at the
    /// equilibrium (the pendulum's bob height and vertical speed).
    fn to_internal(&self, x: &[f64]) -> [f64; N] {
        // (A start the linear model has no state for is refused in `LinearSim::new`.)
        if let Some(Ok(y)) = self.nominal.linear_to_internal(x, &self.y_eq) {
            return y;
        }
        let mut y = self.nominal.to_internal(x);
        for ((yi, moved), eq) in y.iter_mut().zip(self.moved).zip(self.y_eq) {
            if !moved {
                *yi = eq;
            }
        }
        y
    }

    fn to_public(&self, y: &[f64; N], aux: &Self::Aux, x: &mut [f64]) {
        self.nominal.to_public(y, aux, x);
    }

    fn initial_aux(&self, x: &[f64]) -> Self::Aux {
        self.nominal.initial_aux(x)
    }

    fn update_aux(&self, y: &[f64; N], aux: &mut Self::Aux) {
        self.nominal.update_aux(y, aux);
    }

    fn describe_mode(&self, _mode: ()) -> String {
        "linear model".into()
    }

    fn mode_at(&self, _y: &[f64; N], _u: &[f64; M]) {}

    #[inline]
    fn rhs(&self, _mode: (), y: &[f64; N], u: &[f64; M]) -> [f64; N] {
        let mut dy = [0.0; N];
        for (i, dyi) in dy.iter_mut().enumerate() {
            let mut sum = 0.0;
            for ((aij, yj), eq) in self.a[i].iter().zip(y).zip(&self.y_eq) {
                sum += aij * (yj - eq);
            }
            for ((bik, uk), eq) in self.b[i].iter().zip(u).zip(&self.u_eq) {
                sum += bik * (uk - eq);
            }
            *dyi = sum;
        }
        for (column, force) in self.forced.iter().zip(self.external.forces) {
            if force != 0.0 {
                for (dyi, c) in dy.iter_mut().zip(column) {
                    *dyi += c * force;
                }
            }
        }
        dy
    }

    /// The nominal model's energy at the linear model's state (the linear model conserves a
    /// quadratic form instead, so no drift is tracked).
    fn energy(&self, y: &[f64; N]) -> f64 {
        self.nominal.energy(y)
    }

    fn input_power(&self, y: &[f64; N], u: &[f64; M]) -> f64 {
        self.nominal.input_power(y, u)
    }

    fn conserves_energy(&self) -> bool {
        false
    }

    fn default_state(&self) -> Vec<f64> {
        self.nominal.default_state()
    }

    fn default_input(&self) -> [f64; M] {
        self.nominal.default_input()
    }

    fn check_state(&self, x: &[f64]) -> Result<(), String> {
        self.nominal.check_state(x)
    }

    /// The nominal model's equations: the linear model is defined by its matrices, not by a
    /// public form of its own.
    fn public_rhs(&self, x: &[f64], u: &[f64]) -> Vec<f64> {
        self.nominal.public_rhs(x, u)
    }

    fn jacobians(&self, x: &[f64], u: &[f64]) -> (nalgebra::DMatrix<f64>, nalgebra::DMatrix<f64>) {
        self.nominal.jacobians(x, u)
    }

    fn equilibrium(&self, setpoint: &[f64]) -> Result<(Vec<f64>, Vec<f64>)> {
        self.nominal.equilibrium(setpoint)
    }

    fn linearize_at(&self, x_eq: &[f64], u_eq: &[f64]) -> super::model::LinearModel {
        self.nominal.linearize_at(x_eq, u_eq)
    }

    fn linear_slots(&self, coordinates: &[Quantity]) -> Option<Vec<usize>> {
        self.nominal.linear_slots(coordinates)
    }
}

/// The linear model of `S` simulated beside (or instead of) `S` itself. An edit of the
/// parameters or the setpoint re-linearizes it and carries its state on.
#[derive(Clone, Debug)]
pub struct LinearSim<S: Model<N, M>, const N: usize, const M: usize> {
    sim: Sim<Linear<S, N, M>, N, M>,
}

impl<S: Model<N, M>, const N: usize, const M: usize> LinearSim<S, N, M> {
    /// Starts at public state `x` (validated by the caller) at time `t0` [s] with the
    /// controller `control` designs for the nominal model.
    pub fn new(
        nominal: S,
        x: &[f64],
        t0: f64,
        control: &ControlConfig,
        integrator: Integrator,
    ) -> Result<Self> {
        let (law, digital) = build_loop(&nominal, control)?;
        let linear = Linear::new(nominal, &control.setpoint)?;
        if let Some(Err(why)) = linear.nominal.linear_to_internal(x, &linear.y_eq) {
            return Err(Error::Unsupported(why));
        }
        let mut sim = Sim::with_loop(linear, x, law, digital, integrator);
        sim.set_disturbance(control.disturbance);
        sim.start_at(t0);
        // After the start time is set, so a kick acting then acts.
        sim.set_kicks(&control.kicks);
        Ok(Self { sim })
    }
}

impl<S, const N: usize, const M: usize> Simulation for LinearSim<S, N, M>
where
    S: Model<N, M> + Kind,
{
    fn system(&self) -> SystemKind {
        S::KIND
    }

    fn t(&self) -> f64 {
        self.sim.time()
    }

    fn state(&self) -> Vec<f64> {
        let mut x = vec![0.0; S::SPEC.states.len()];
        self.sim.public_state_into(&mut x);
        x
    }

    fn loop_state(&self) -> Vec<f64> {
        let mut x = Vec::new();
        self.sim.loop_state_into(&mut x);
        x
    }

    fn input(&self) -> Vec<f64> {
        self.sim.input_now().to_vec()
    }

    fn params(&self) -> Vec<f64> {
        self.sim.model().params()
    }

    fn energy(&self) -> f64 {
        self.sim.energy()
    }

    fn mechanical_energy(&self) -> f64 {
        self.sim.mechanical_energy()
    }

    fn input_work(&self) -> f64 {
        self.sim.input_work()
    }

    fn watch_inputs(&mut self, on: bool) {
        self.sim.watch_inputs(on)
    }

    fn input_beyond(&self) -> bool {
        self.sim.input_beyond()
    }

    fn conserves_energy(&self) -> bool {
        false
    }

    fn momentum(&self) -> Option<(&'static str, &'static str, f64)> {
        None
    }

    fn events(&self) -> &[Event] {
        self.sim.events()
    }

    fn mode_text(&self) -> String {
        "linear model".into()
    }

    fn caveats(&self) -> Vec<String> {
        Vec::new()
    }

    fn stats(&self) -> Stats {
        self.sim.stats()
    }

    fn integrator(&self) -> Integrator {
        self.sim.integrator()
    }

    fn advance_to(&mut self, t_end: f64) -> Result<()> {
        self.sim.advance_to(t_end)
    }

    fn advance_naturally(&mut self, t: f64, bound: f64) -> Result<bool> {
        self.sim.advance_naturally(t, bound)
    }

    fn step(&mut self) -> Result<()> {
        self.sim.step()
    }

    /// A new controller, and the linearization about the new setpoint's equilibrium.
    fn set_control(&mut self, control: &ControlConfig) -> Result<()> {
        let nominal = self.sim.model().nominal().clone();
        let (law, digital) = build_loop(&nominal, control)?;
        let linear = Linear::new(nominal, &control.setpoint)?;
        self.sim.set_model_keeping_internal(linear);
        self.sim.set_loop(law, digital);
        self.sim.set_disturbance(control.disturbance);
        self.sim.set_kicks(&control.kicks);
        Ok(())
    }

    fn set_params(&mut self, params: &[f64], control: &ControlConfig) -> Result<()> {
        check_values(S::SPEC, QuantityKind::Parameter, params)?;
        let nominal = S::from_params(params);
        let (law, digital) = build_loop(&nominal, control)?;
        let linear = Linear::new(nominal, &control.setpoint)?;
        self.sim.set_model_keeping_internal(linear);
        self.sim.set_loop(law, digital);
        self.sim.set_disturbance(control.disturbance);
        self.sim.set_kicks(&control.kicks);
        Ok(())
    }

    fn set_integrator(&mut self, integrator: Integrator) {
        self.sim.set_integrator(integrator);
    }

    fn set_push(&mut self, forces: Option<&[f64]>) {
        self.sim.set_push(forces);
    }

    fn set_kicks(&mut self, kicks: &[Kick]) {
        self.sim.set_kicks(kicks);
    }

    fn disturbance_now(&self) -> Option<f64> {
        self.sim.disturbance_now()
    }

    fn estimate(&self) -> Option<Vec<f64>> {
        self.sim.estimate()
    }

    fn measurement(&self) -> Option<Vec<f64>> {
        self.sim.measurement()
    }

    fn clone_box(&self) -> Box<dyn Simulation> {
        Box::new(self.clone())
    }

    fn restarted_at(&self, x: &[f64]) -> Box<dyn Simulation> {
        Box::new(Self { sim: self.sim.restarted(x) })
    }

    fn restarted_carrying(&self, x: &[f64], inputs: &[f64]) -> Box<dyn Simulation> {
        Box::new(Self { sim: self.sim.restarted_carrying(x, inputs) })
    }

    fn run_batch(
        &self,
        t_end: f64,
        width: usize,
        next: &mut dyn FnMut() -> Option<(usize, Vec<f64>)>,
        stop: &dyn Fn(&[Event]) -> bool,
        settled: Option<&crate::dynamics::sim::Settled<'_>>,
        done: &mut super::sim::RunDone<'_>,
    ) {
        // The lanes hold the inner simulation; each is reported wrapped, as `restarted_at` gives it.
        let done = &mut |index: usize, sim: &Sim<Linear<S, N, M>, N, M>, result: Result<()>| {
            done(index, &Self { sim: sim.clone() }, result)
        };

        crate::dynamics::batch::run(
            &self.sim,
            t_end,
            width,
            crate::dynamics::batch::Jobs { next, stop, settled, done },
        );
    }
}
