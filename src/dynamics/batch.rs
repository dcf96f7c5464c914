//! Many trajectories of one system, stepped side by side: the engine of region-of-attraction
//! maps.
//!
//! A batch keeps `L` lanes, each a whole [`Sim`] run from its own start, with the lanes' time,
//! state, work and step count side by side in arrays. Every step, the lanes that share a mode
//! take their RK4 step together, in structure-of-arrays form ([`Model::rhs_lanes`],
//! [`Controller::eval_lanes`]) that the compiler turns into vector code, and are accepted there
//! as [`Sim`] accepts a step: guard, projection, domain check, the flush of tiny values. A lane
//! whose step meets anything else (a guard crossing, a state outside the domain, another mode)
//! steps again through the scalar code ([`Sim::finish_rk4_step`]) from where it was: event
//! location, the switch, the error. So a lane is the scalar run, bit for bit
//! (the arithmetic per lane is the same sequence of IEEE operations, with no fused
//! multiply-add on any target, and `sin`/`cos` are [`super::trig`]'s), whatever the lane width.
//! A lane that finishes, fails or is stopped early takes the next start at once.
//!
//! The vector instructions are picked at run time (AVX-512, AVX2, or SSE2 on any x86-64; in
//! wasm `simd128`, which the web build enables), and the number of lanes with them
//! ([`native_width`]).

// The lane loops index several arrays in step (`y[i][lane]`, `h[lane]`, ...): index loops are
// what the vectorizer sees best, and what keeps each lane's operations in the scalar order.
#![allow(clippy::needless_range_loop)]

use super::error::Result;
use super::integrate::{Method, Step, rk4_step};
use super::model::{Event, Model};
use super::sim::{EVENT_TIME_TOL, FLUSH_EVERY, Rk4Plan, Sim, flush_tiny};

/// How many runs this machine steps side by side best: four vectors' worth, so that the
/// processor has independent chains to overlap (one vector is held up by the latency of each
/// stage's division and `sin`/`cos`): 32 with AVX-512, 16 with AVX2, 8 otherwise (SSE2 on any
/// x86-64, wasm's `simd128`). Measured on the robot in BENCHMARKS.md.
pub fn native_width() -> usize {
    #[cfg(target_arch = "x86_64")]
    {
        if avx512() {
            return 32;
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            return 16;
        }
    }
    8
}

/// How often [`Jobs::settled`] is asked, in accepted steps (by the run's step count, so a lane
/// and the scalar path ask at the same steps).
pub const SETTLE_EVERY: u64 = 32;

/// The lane counts [`run`] takes (besides 1, one run at a time).
pub const WIDTHS: [usize; 5] = [2, 4, 8, 16, 32];

/// Where the runs of a batch come from and go to.
pub struct Jobs<'a, S: Model<N, M>, const N: usize, const M: usize> {
    /// The next start: its number and public state; `None` when there are no more.
    pub next: &'a mut dyn FnMut() -> Option<(usize, Vec<f64>)>,
    /// Whether a run may stop here, before its end time (called after a step that recorded
    /// events, with all of them): a robot that fell is not coming back.
    pub stop: &'a dyn Fn(&[Event]) -> bool,
    /// Whether a run has settled and may stop here, before its end time (called with the
    /// public state after every [`SETTLE_EVERY`]-th accepted RK4 step): its end is known.
    pub settled: &'a dyn Fn(f64, &[f64]) -> bool,
    /// Receives each run when it ends: its number, the simulation (at the end time, where it
    /// stopped early, or at its last good state) and whether it failed.
    pub done: &'a mut Done<'a, S, N, M>,
}

/// What receives a finished run (see [`Jobs::done`]).
pub type Done<'a, S, const N: usize, const M: usize> = dyn FnMut(usize, &Sim<S, N, M>, Result<()>) + 'a;

/// Runs every start from `jobs` with the model, controller and integrator of `template`, from
/// `t = 0` to `t_end` [s], `width` lanes at a time (0: [`native_width`]; one of [`WIDTHS`],
/// or 1 for one run at a time; others take 2). Each run is the one
/// [`Sim::advance_to`] would give, bit for bit.
pub fn run<S: Model<N, M>, const N: usize, const M: usize>(
    template: &Sim<S, N, M>,
    t_end: f64,
    width: usize,
    jobs: Jobs<'_, S, N, M>,
) {
    if template.integrator().method != Method::Rk4
        || template.digital().is_some()
        || template.disturbance().is_some()
        || !template.kicks().is_empty()
    {
        // The adaptive integrator's steps differ per run, a sampled loop stops at its samples,
        // and the lanes' equations have no forces from outside (nor kicks): one at a time.
        return run_scalar(template, t_end, jobs);
    }
    let width = if width == 0 { native_width() } else { width };
    // Each width on the widest vectors the CPU has (the arithmetic is the same on any).
    macro_rules! widths {
        ($($l:literal),*) => {
            match width {
                1 => run_scalar(template, t_end, jobs),
                $(
                    #[cfg(target_arch = "x86_64")]
                    $l if avx512() => {
                        // SAFETY: the CPU has the features the function is compiled for.
                        unsafe { run_avx512::<S, N, M, $l>(template, t_end, jobs) }
                    }
                    #[cfg(target_arch = "x86_64")]
                    $l if std::arch::is_x86_feature_detected!("avx2") => {
                        // SAFETY: as above.
                        unsafe { run_avx2::<S, N, M, $l>(template, t_end, jobs) }
                    }
                    $l => run_lanes::<S, N, M, $l>(template, t_end, jobs),
                )*
                _ => run_lanes::<S, N, M, 2>(template, t_end, jobs),
            }
        };
    }
    widths!(2, 4, 8, 16, 32)
}

/// Whether the CPU has the AVX-512 parts the widest path is compiled for.
#[cfg(target_arch = "x86_64")]
fn avx512() -> bool {
    std::arch::is_x86_feature_detected!("avx512f")
        && std::arch::is_x86_feature_detected!("avx512dq")
        && std::arch::is_x86_feature_detected!("avx512vl")
        && std::arch::is_x86_feature_detected!("avx2")
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq,avx512vl,avx2")]
fn run_avx512<S: Model<N, M>, const N: usize, const M: usize, const L: usize>(
    template: &Sim<S, N, M>,
    t_end: f64,
    jobs: Jobs<'_, S, N, M>,
) {
    run_lanes::<S, N, M, L>(template, t_end, jobs)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn run_avx2<S: Model<N, M>, const N: usize, const M: usize, const L: usize>(
    template: &Sim<S, N, M>,
    t_end: f64,
    jobs: Jobs<'_, S, N, M>,
) {
    run_lanes::<S, N, M, L>(template, t_end, jobs)
}

/// A fresh run of `template`'s model, controller and integrator from public state `x`.
fn fresh<S: Model<N, M>, const N: usize, const M: usize>(template: &Sim<S, N, M>, x: &[f64]) -> Sim<S, N, M> {
    template.restarted(x)
}

/// One run at a time (the reference the lanes are tested against, and the adaptive path).
fn run_scalar<S: Model<N, M>, const N: usize, const M: usize>(
    template: &Sim<S, N, M>,
    t_end: f64,
    jobs: Jobs<'_, S, N, M>,
) {
    // Fixed steps without samples or kicks: step by step as the lanes do, asking to stop where
    // they ask; otherwise the whole run (the adaptive steps, the samples, the kicks' edges).
    let stepwise = template.integrator().method == Method::Rk4
        && template.digital().is_none()
        && template.kicks().is_empty();
    while let Some((index, x)) = (jobs.next)() {
        let mut sim = fresh(template, &x);
        let result =
            if stepwise { run_one(&mut sim, t_end, jobs.stop, jobs.settled) } else { sim.advance_to(t_end) };
        (jobs.done)(index, &sim, result);
    }
}

/// [`Sim::advance_to`] of a fixed-step run without samples or kicks, the same steps, asking
/// `stop` after a step with events and `settled` every [`SETTLE_EVERY`] steps.
fn run_one<S: Model<N, M>, const N: usize, const M: usize>(
    sim: &mut Sim<S, N, M>,
    t_end: f64,
    stop: &dyn Fn(&[Event]) -> bool,
    settled: &dyn Fn(f64, &[f64]) -> bool,
) -> Result<()> {
    let plan = Rk4Plan::new(sim.time(), t_end, sim.integrator().dt);
    for k in 1..=plan.steps {
        let target = plan.target(k);
        while target - sim.time() > EVENT_TIME_TOL {
            let events_before = sim.events().len();
            sim.rk4_step_with_events(target - sim.time())?;
            if sim.events().len() != events_before && stop(sim.events()) {
                return Ok(());
            }
            if sim.stats().steps.is_multiple_of(SETTLE_EVERY) && settled(sim.time(), &public_state(sim)) {
                return Ok(());
            }
        }
    }
    sim.end_at(t_end);
    Ok(())
}

/// A run's public state (what [`Jobs::settled`] is asked about).
fn public_state<S: Model<N, M>, const N: usize, const M: usize>(sim: &Sim<S, N, M>) -> Vec<f64> {
    let mut x = vec![0.0; S::SPEC.states.len()];
    sim.public_state_into(&mut x);
    x
}

/// A lane: a run and how far along its plan it is. While the lane steps with the others, its
/// time, state, work and step count live in the batch's arrays, not in `sim`.
struct Lane<S: Model<N, M>, const N: usize, const M: usize> {
    index: usize,
    sim: Sim<S, N, M>,
    plan: Rk4Plan,
    /// The plan's step under way (from 1).
    k: u64,
}

/// The lanes' time, state, work and step counts, side by side.
struct Arrays<const N: usize, const L: usize> {
    t: [f64; L],
    y: [[f64; L]; N],
    work: [f64; L],
    steps: [u64; L],
}

impl<const N: usize, const L: usize> Arrays<N, L> {
    fn load<S: Model<N, M>, const M: usize>(&mut self, lane: usize, sim: &Sim<S, N, M>) {
        let (t, y, work, steps) = sim.lane_state();
        self.t[lane] = t;
        for i in 0..N {
            self.y[i][lane] = y[i];
        }
        self.work[lane] = work;
        self.steps[lane] = steps;
    }

    fn store<S: Model<N, M>, const M: usize>(&self, lane: usize, sim: &mut Sim<S, N, M>) {
        let y = std::array::from_fn(|i| self.y[i][lane]);
        sim.set_lane_state((self.t[lane], y, self.work[lane], self.steps[lane]));
    }
}

#[inline(always)]
fn run_lanes<S: Model<N, M>, const N: usize, const M: usize, const L: usize>(
    template: &Sim<S, N, M>,
    t_end: f64,
    jobs: Jobs<'_, S, N, M>,
) {
    let Jobs { next, stop, settled, done } = jobs;
    let dt = template.integrator().dt;
    let controller = *template.controller();
    let model = template.model();
    let far = *template.far();
    let mut lanes: [Option<Lane<S, N, M>>; L] = std::array::from_fn(|_| None);
    let mut arrays = Arrays { t: [0.0; L], y: [[0.0; L]; N], work: [0.0; L], steps: [0; L] };
    // A new run into a lane: its state into the arrays.
    let mut take = |lane: usize, slot: &mut Option<Lane<S, N, M>>, arrays: &mut Arrays<N, L>| {
        *slot = next().map(|(index, x)| {
            let sim = fresh(template, &x);
            arrays.load(lane, &sim);
            Lane { index, plan: Rk4Plan::new(sim.time(), t_end, dt), sim, k: 1 }
        });
    };
    for (lane, slot) in lanes.iter_mut().enumerate() {
        take(lane, slot, &mut arrays);
    }
    let mut h = [0.0; L];
    loop {
        // Each lane's next step size, finishing the lanes whose plans are done.
        let mut active = [false; L];
        for (lane, slot) in lanes.iter_mut().enumerate() {
            while let Some(run) = slot {
                let target = run.plan.target(run.k);
                if target - arrays.t[lane] > EVENT_TIME_TOL {
                    h[lane] = target - arrays.t[lane];
                    active[lane] = true;
                    break;
                }
                if run.k < run.plan.steps {
                    run.k += 1;
                    continue;
                }
                arrays.store(lane, &mut run.sim);
                run.sim.end_at(t_end);
                done(run.index, &run.sim, Ok(()));
                take(lane, slot, &mut arrays);
            }
        }
        let Some(first) = lanes.iter().flatten().next() else { break };
        // The lanes in the first lane's mode step together; the others (a robot on the floor
        // while the rest balance) one by one. Idle lanes compute on what their arrays hold
        // (harmless numbers) with a step of zero.
        let mode = first.sim.mode();
        let together: [bool; L] =
            std::array::from_fn(|l| active[l] && lanes[l].as_ref().is_some_and(|r| r.sim.mode() == mode));
        for lane in 0..L {
            if !active[lane] {
                h[lane] = 0.0;
            }
        }
        let (mut y_new, work) = rk4_lanes(model, mode, &controller, &arrays.t, &arrays.y, &h);
        // Accepted as `Sim::accept` would (after `finish_step_with_events` found no guard
        // crossing): projected, checked, then taken. A lane that fails any of it steps again
        // through the scalar path, from where it was.
        let mut fast = together;
        if S::HYBRID {
            let mut t_next = [0.0; L];
            for l in 0..L {
                t_next[l] = arrays.t[l] + h[l];
            }
            let u_new = if model.guard_reads_input(mode) {
                controller.eval_lanes(&t_next, &y_new)
            } else {
                [[0.0; L]; M]
            };
            for l in 0..L {
                let yl = std::array::from_fn(|i| y_new[i][l]);
                let ul = std::array::from_fn(|i| u_new[i][l]);
                fast[l] &= model.guard(mode, &yl, &ul) >= 0.0;
            }
        }
        if S::PROJECTS {
            for l in 0..L {
                let mut yl: [f64; N] = std::array::from_fn(|i| y_new[i][l]);
                model.project(&mut yl);
                for i in 0..N {
                    y_new[i][l] = yl[i];
                }
            }
        }
        for i in 0..N {
            for l in 0..L {
                // NaN fails this comparison too.
                fast[l] &= y_new[i][l].abs() <= far[i];
            }
        }
        for l in 0..L {
            let yl = std::array::from_fn(|i| y_new[i][l]);
            fast[l] &= model.in_domain(mode, &yl);
        }
        // The accepted lanes take their new state together.
        for i in 0..N {
            for l in 0..L {
                if fast[l] {
                    arrays.y[i][l] = y_new[i][l];
                }
            }
        }
        for l in 0..L {
            if fast[l] {
                arrays.t[l] += h[l];
                arrays.work[l] += work[l];
                arrays.steps[l] += 1;
            }
        }
        for lane in 0..L {
            if !active[lane] {
                continue;
            }
            let Some(run) = &mut lanes[lane] else { continue };
            if fast[lane] {
                // The rest of `Sim::accept`, in its order: the reporting memory (only where
                // there is any), then the flush every `FLUSH_EVERY` steps.
                if std::mem::size_of::<S::Aux>() != 0 {
                    let yl = std::array::from_fn(|i| arrays.y[i][lane]);
                    run.sim.update_aux_at(&yl);
                }
                if arrays.steps[lane].is_multiple_of(FLUSH_EVERY) {
                    let mut yl: [f64; N] = std::array::from_fn(|i| arrays.y[i][lane]);
                    flush_tiny(&mut yl);
                    for i in 0..N {
                        arrays.y[i][lane] = yl[i];
                    }
                }
                if arrays.steps[lane].is_multiple_of(SETTLE_EVERY) {
                    arrays.store(lane, &mut run.sim);
                    if settled(run.sim.time(), &public_state(&run.sim)) {
                        done(run.index, &run.sim, Ok(()));
                        take(lane, &mut lanes[lane], &mut arrays);
                    }
                }
                continue;
            }
            // The scalar path: the lane's state back into its simulation, the step, and out.
            arrays.store(lane, &mut run.sim);
            let stepped: Step<N> =
                rk4_step(&run.sim.closed_loop(), run.sim.time(), run.sim.internal_state(), h[lane]);
            let events_before = run.sim.events().len();
            match run.sim.finish_rk4_step(h[lane], stepped) {
                Ok(())
                    if (run.sim.events().len() == events_before || !stop(run.sim.events()))
                        && !(run.sim.stats().steps.is_multiple_of(SETTLE_EVERY)
                            && settled(run.sim.time(), &public_state(&run.sim))) =>
                {
                    arrays.load(lane, &run.sim);
                }
                result => {
                    done(run.index, &run.sim, result);
                    take(lane, &mut lanes[lane], &mut arrays);
                }
            }
        }
    }
}

/// One RK4 step of `L` lanes, all in `mode`, each from its own `(t, y)` with its own step `h`:
/// [`rk4_step`]'s arithmetic in every lane (the same operations in the same order), so the
/// states and the inputs' work come out bit for bit as the scalar step's.
#[inline(always)]
fn rk4_lanes<S: Model<N, M>, const N: usize, const M: usize, const L: usize>(
    model: &S,
    mode: S::Mode,
    controller: &super::control::Controller<N, M>,
    t: &[f64; L],
    y: &[[f64; L]; N],
    h: &[f64; L],
) -> ([[f64; L]; N], [f64; L]) {
    let (mut half, mut t_half, mut t_end) = ([0.0; L], [0.0; L], [0.0; L]);
    for l in 0..L {
        half[l] = 0.5 * h[l];
        t_half[l] = t[l] + half[l];
        t_end[l] = t[l] + h[l];
    }
    // Plain functions, not closures: a closure is compiled on its own, without the vector
    // features of the caller, where it is not inlined.
    let (k1, p1) = derivative(model, mode, controller, t, y);
    let (k2, p2) = derivative(model, mode, controller, &t_half, &add_scaled(y, &half, &k1));
    let (k3, p3) = derivative(model, mode, controller, &t_half, &add_scaled(y, &half, &k2));
    let (k4, p4) = derivative(model, mode, controller, &t_end, &add_scaled(y, h, &k3));
    let mut out = *y;
    let mut work = [0.0; L];
    for l in 0..L {
        let sixth = h[l] / 6.0;
        work[l] = sixth * (p1[l] + 2.0 * p2[l] + 2.0 * p3[l] + p4[l]);
        for i in 0..N {
            // `weighted(y, h / 6, [1, 2, 2, 1], k)` of the scalar step, term by term.
            let mut acc = 0.0;
            acc += 1.0 * k1[i][l];
            acc += 2.0 * k2[i][l];
            acc += 2.0 * k3[i][l];
            acc += 1.0 * k4[i][l];
            out[i][l] += sixth * acc;
        }
    }
    (out, work)
}

/// The derivative and the inputs' power on `L` lanes.
#[inline(always)]
#[allow(clippy::type_complexity)]
fn derivative<S: Model<N, M>, const N: usize, const M: usize, const L: usize>(
    model: &S,
    mode: S::Mode,
    controller: &super::control::Controller<N, M>,
    t: &[f64; L],
    y: &[[f64; L]; N],
) -> ([[f64; L]; N], [f64; L]) {
    let u = controller.eval_lanes(t, y);
    (model.rhs_lanes(mode, y, &u), model.input_power_lanes(y, &u))
}

/// `y + scale k` lane by lane (the scalar step's `add_scaled`).
#[inline(always)]
fn add_scaled<const N: usize, const L: usize>(
    y: &[[f64; L]; N],
    scale: &[f64; L],
    k: &[[f64; L]; N],
) -> [[f64; L]; N] {
    let mut out = *y;
    for i in 0..N {
        for l in 0..L {
            out[i][l] += scale[l] * k[i][l];
        }
    }
    out
}
