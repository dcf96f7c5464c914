//! The object-safe face of [`Sim`]: [`Simulation`] for every system's simulation, batched runs
//! included (kept apart from `sim.rs` because the batch engine builds on `Sim`).

use super::batch;
use super::control::Kick;
use super::design::{ControlConfig, build_loop};
use super::error::Result;
use super::integrate::Integrator;
use super::model::{Event, Model};
use super::sim::{RunDone, Sim, Simulation, Stats};
use super::spec::{QuantityKind, check_values};
use super::systems::{Kind, SystemKind};

impl<S, const N: usize, const M: usize> Simulation for Sim<S, N, M>
where
    S: Model<N, M> + Kind,
{
    fn system(&self) -> SystemKind {
        S::KIND
    }

    fn t(&self) -> f64 {
        self.time()
    }

    fn state(&self) -> Vec<f64> {
        let mut x = vec![0.0; S::SPEC.states.len()];
        self.public_state_into(&mut x);
        x
    }

    fn loop_state(&self) -> Vec<f64> {
        let mut x = Vec::new();
        self.loop_state_into(&mut x);
        x
    }

    fn input(&self) -> Vec<f64> {
        self.input_now().to_vec()
    }

    fn params(&self) -> Vec<f64> {
        self.model().params()
    }

    fn energy(&self) -> f64 {
        Sim::energy(self)
    }

    fn mechanical_energy(&self) -> f64 {
        Sim::mechanical_energy(self)
    }

    fn input_work(&self) -> f64 {
        Sim::input_work(self)
    }

    fn watch_inputs(&mut self, on: bool) {
        Sim::watch_inputs(self, on)
    }

    fn input_beyond(&self) -> bool {
        Sim::input_beyond(self)
    }

    fn conserves_energy(&self) -> bool {
        self.model().conserves_energy()
    }

    fn momentum(&self) -> Option<(&'static str, &'static str, f64)> {
        self.model().momentum(self.internal_state())
    }

    fn events(&self) -> &[Event] {
        Sim::events(self)
    }

    fn mode_text(&self) -> String {
        self.model().describe_mode(self.mode())
    }

    fn is_down(&self) -> bool {
        self.model().is_down(self.mode())
    }

    fn caveats(&self) -> Vec<String> {
        self.model().caveats(self.internal_state())
    }

    fn stats(&self) -> Stats {
        Sim::stats(self)
    }

    fn integrator(&self) -> Integrator {
        Sim::integrator(self)
    }

    fn advance_to(&mut self, t_end: f64) -> Result<()> {
        Sim::advance_to(self, t_end)
    }

    fn advance_naturally(&mut self, t: f64, bound: f64) -> Result<bool> {
        Sim::advance_naturally(self, t, bound)
    }

    fn step(&mut self) -> Result<()> {
        Sim::step(self)
    }

    fn set_control(&mut self, control: &ControlConfig) -> Result<()> {
        let (law, digital) = build_loop(self.model(), control)?;
        self.set_loop(law, digital);
        self.set_disturbance(control.disturbance);
        self.set_kicks(&control.kicks);
        Ok(())
    }

    fn set_params(&mut self, params: &[f64], control: &ControlConfig) -> Result<()> {
        check_values(S::SPEC, QuantityKind::Parameter, params)?;
        let model = S::from_params(params);
        let (law, digital) = build_loop(&model, control)?;
        self.set_model(model);
        self.set_loop(law, digital);
        self.set_disturbance(control.disturbance);
        self.set_kicks(&control.kicks);
        Ok(())
    }

    fn set_push(&mut self, forces: Option<&[f64]>) {
        Sim::set_push(self, forces);
    }

    fn set_kicks(&mut self, kicks: &[Kick]) {
        Sim::set_kicks(self, kicks);
    }

    fn disturbance_now(&self) -> Option<f64> {
        Sim::disturbance_now(self)
    }

    fn estimate(&self) -> Option<Vec<f64>> {
        Sim::estimate(self)
    }

    fn measurement(&self) -> Option<Vec<f64>> {
        Sim::measurement(self)
    }

    fn set_integrator(&mut self, integrator: Integrator) {
        Sim::set_integrator(self, integrator);
    }

    fn clone_box(&self) -> Box<dyn Simulation> {
        Box::new(self.clone())
    }

    fn restarted_at(&self, x: &[f64]) -> Box<dyn Simulation> {
        Box::new(self.restarted(x))
    }

    fn restarted_carrying(&self, x: &[f64], inputs: &[f64]) -> Box<dyn Simulation> {
        Box::new(self.restarted_carrying(x, inputs))
    }

    fn run_batch(
        &self,
        t_end: f64,
        width: usize,
        next: &mut dyn FnMut() -> Option<(usize, Vec<f64>)>,
        stop: &dyn Fn(&[Event]) -> bool,
        settled: Option<&crate::dynamics::sim::Settled<'_>>,
        done: &mut RunDone<'_>,
    ) {
        let done = &mut |index: usize, sim: &Self, result: Result<()>| done(index, sim, result);
        batch::run(self, t_end, width, batch::Jobs { next, stop, settled, done });
    }
}
