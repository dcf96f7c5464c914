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
// Where a loop runs over the values and the lanes, the lanes are the outer loop: the inner one
// (over a state's few values) is unrolled and the lanes become vectors. The other way round,
// LLVM unrolls the lanes and vectorizes across the values with gathers and scatters, which
// cost the AVX-512 path half its time (measured: BENCHMARKS.md).
#![allow(clippy::needless_range_loop)]

use super::error::Result;
use super::integrate::{Method, Step, rk4_step};
use super::model::{Event, Model, lane_of};
use super::sim::{EVENT_TIME_TOL, FLUSH_EVERY, Rk4Plan, Settled, Sim, flush_tiny, on_grid};
use super::trig;

/// How many runs this machine steps side by side best: several vectors' worth, so that the
/// processor has independent chains to overlap (one vector is held up by the latency of each
/// stage's division), but not so many that their values no longer fit the registers: 24 with
/// AVX-512 (three vectors; a fourth spills more than it overlaps), 16 with AVX2 (four), 8
/// otherwise on x86-64 (SSE2), and 4 in wasm (two `f64x2`: the engines' code holds fewer values
/// in registers than a native compiler's). Measured on the robot in BENCHMARKS.md.
pub fn native_width() -> usize {
    #[cfg(target_arch = "x86_64")]
    {
        if avx512() {
            return 24;
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            return 16;
        }
    }
    if cfg!(target_arch = "wasm32") { WASM_WIDTH } else { 8 }
}

/// The one width the wasm build has (see [`run`]).
const WASM_WIDTH: usize = 4;

pub use super::sim::SETTLE_EVERY;

/// The lane counts [`run`] takes (besides 1, one run at a time).
pub const WIDTHS: [usize; 6] = [2, 4, 8, 16, 24, 32];

// The pass's periods as masks (see `run_lanes`).
const _: () = assert!(
    SETTLE_EVERY.is_power_of_two()
        && FLUSH_EVERY.is_power_of_two()
        && FLUSH_EVERY.is_multiple_of(SETTLE_EVERY)
);

// The batch marks lanes in the bits of a `u64`.
const _: () = assert!(WIDTHS[WIDTHS.len() - 1] <= 64);

/// Where the runs of a batch come from and go to.
pub struct Jobs<'a, S: Model<N, M>, const N: usize, const M: usize> {
    /// The next start: its number and public state; `None` when there are no more.
    pub next: &'a mut dyn FnMut() -> Option<(usize, Vec<f64>)>,
    /// Whether a run may stop here, before its end time (called after a step that recorded
    /// events, with all of them): a robot that fell is not coming back.
    pub stop: &'a dyn Fn(&[Event]) -> bool,
    /// Whether a run has settled and may stop here, before its end time (called with the
    /// public state after every [`SETTLE_EVERY`]-th accepted RK4 step, or in a sampled loop at
    /// sample instants, about as often, with the loop's state: the public state and any inputs
    /// on their way): its end is known.
    /// `None`: never (and the lanes do not stop to ask).
    pub settled: Option<&'a Settled<'a>>,
    /// Receives each run when it ends: its number, the simulation (at the end time, where it
    /// stopped early, or at its last good state) and whether it failed.
    pub done: &'a mut Done<'a, S, N, M>,
}

/// What receives a finished run (see [`Jobs::done`]).
pub type Done<'a, S, const N: usize, const M: usize> = dyn FnMut(usize, &Sim<S, N, M>, Result<()>) + 'a;

/// Runs every start from `jobs` with the model, controller and integrator of `template`, from
/// `t = 0` to `t_end` [s], `width` lanes at a time (0: [`native_width`]; one of [`WIDTHS`],
/// or 1 for one run at a time; others take 2; in wasm every width but 1 takes 4, the only one
/// the page uses: each width is a copy of the whole engine per system, 60 kB or more of the
/// page's module). Each run is the one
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
        || template.next_signal_edge().is_finite()
    {
        // The adaptive integrator's steps differ per run, a sampled loop stops at its samples,
        // a run also at its inputs' jumps, and the lanes' equations have no forces from
        // outside (nor kicks): one at a time.
        return run_scalar(template, t_end, jobs);
    }
    let width = if width == 0 { native_width() } else { width };
    // Each width on the widest vectors the CPU has (the arithmetic is the same on any).
    #[cfg(not(target_arch = "wasm32"))]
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
    #[cfg(not(target_arch = "wasm32"))]
    {
        widths!(2, 4, 8, 16, 24, 32)
    }
    #[cfg(target_arch = "wasm32")]
    {
        match width {
            1 => run_scalar(template, t_end, jobs),
            _ => run_lanes::<S, N, M, WASM_WIDTH>(template, t_end, jobs),
        }
    }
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
    // Fixed steps without samples, kicks or jumps of a signal: step by step as the lanes do,
    // asking to stop where they ask; otherwise the whole run (the adaptive steps, the samples,
    // the kicks' and the signals' edges),
    // stopped where `stop` says, or `settled` at a sample instant.
    let stepwise = template.integrator().method == Method::Rk4
        && template.digital().is_none()
        && template.kicks().is_empty()
        && template.next_signal_edge() == f64::INFINITY;
    while let Some((index, x)) = (jobs.next)() {
        let mut sim = fresh(template, &x);
        let result = if stepwise {
            run_one(&mut sim, t_end, jobs.stop, jobs.settled)
        } else {
            sim.advance_sampled_until(t_end, jobs.stop, jobs.settled).map(drop)
        };
        (jobs.done)(index, &sim, result);
    }
}

/// [`Sim::advance_to`] of a fixed-step run without samples or kicks, the same steps, asking
/// `stop` after a step with events and `settled` every [`SETTLE_EVERY`] steps.
fn run_one<S: Model<N, M>, const N: usize, const M: usize>(
    sim: &mut Sim<S, N, M>,
    t_end: f64,
    stop: &dyn Fn(&[Event]) -> bool,
    settled: Option<&Settled<'_>>,
) -> Result<()> {
    let dt = sim.integrator().dt;
    let plan = Rk4Plan::new(sim.time(), on_grid(t_end, dt), dt);
    let mut public = vec![0.0; S::SPEC.states.len()];
    for k in 1..=plan.steps {
        let target = plan.target(k);
        while target - sim.time() > EVENT_TIME_TOL {
            let events_before = sim.events().len();
            sim.rk4_step_with_events(target - sim.time())?;
            if sim.events().len() != events_before && stop(sim.events()) {
                return Ok(());
            }
            if let Some(settled) = settled
                && sim.stats().steps.is_multiple_of(SETTLE_EVERY)
            {
                sim.public_state_into(&mut public);
                if settled(sim.time(), &public) {
                    return Ok(());
                }
            }
        }
        // (As `Sim::advance_to`: on the grid point itself.)
        sim.end_at(target);
    }
    Ok(())
}

/// A lane's run. While the lane steps with the others, its time, state, work, step count and
/// place in its plan live in the batch's arrays, not in `sim`.
struct Lane<S: Model<N, M>, const N: usize, const M: usize> {
    index: usize,
    sim: Sim<S, N, M>,
}

/// The lanes' time, state, work, step count, mode and plan, side by side. The plan's numbers
/// are floats (exact: a plan has far fewer than 2^53 steps) so that the lanes' step sizes are
/// computed side by side too, with [`Rk4Plan::target`]'s arithmetic.
struct Arrays<S: Model<N, M>, const N: usize, const M: usize, const L: usize> {
    t: [f64; L],
    y: [[f64; L]; N],
    work: [f64; L],
    steps: [u64; L],
    /// Whether an input was beyond its declared range (where the runs' inputs are watched:
    /// [`Sim::watch_inputs`]).
    beyond: [bool; L],
    mode: [S::Mode; L],
    /// The mode the lanes step together in, and whether each lane is in it.
    batch_mode: S::Mode,
    same: [bool; L],
    /// Whether the lane holds a run.
    occupied: [bool; L],
    /// The plan's step under way (from 1), its number of steps, grid index before its first
    /// step, step and end [s].
    k: [f64; L],
    plan_steps: [f64; L],
    first: [f64; L],
    plan_dt: [f64; L],
    t_end: [f64; L],
}

impl<S: Model<N, M>, const N: usize, const M: usize, const L: usize> Arrays<S, N, M, L> {
    fn new(mode: S::Mode) -> Self {
        Self {
            t: [0.0; L],
            y: [[0.0; L]; N],
            work: [0.0; L],
            steps: [0; L],
            beyond: [false; L],
            mode: [mode; L],
            batch_mode: mode,
            same: [true; L],
            occupied: [false; L],
            k: [0.0; L],
            plan_steps: [0.0; L],
            first: [0.0; L],
            plan_dt: [0.0; L],
            t_end: [0.0; L],
        }
    }

    /// A fresh run into `lane`, at the start of its plan.
    fn start(&mut self, lane: usize, sim: &Sim<S, N, M>, plan: Rk4Plan) {
        self.load(lane, sim);
        self.occupied[lane] = true;
        self.k[lane] = 1.0;
        self.plan_steps[lane] = plan.steps as f64;
        self.first[lane] = plan.first;
        self.plan_dt[lane] = plan.dt;
        self.t_end[lane] = plan.t_end;
    }

    fn load(&mut self, lane: usize, sim: &Sim<S, N, M>) {
        let (t, y, work, steps, beyond) = sim.lane_state();
        self.t[lane] = t;
        for i in 0..N {
            self.y[i][lane] = y[i];
        }
        self.work[lane] = work;
        self.steps[lane] = steps;
        self.beyond[lane] = beyond;
        self.mode[lane] = sim.mode();
        self.same[lane] = self.mode[lane] == self.batch_mode;
    }

    /// Makes `mode` the one the lanes step together in.
    fn step_in(&mut self, mode: S::Mode) {
        if mode != self.batch_mode {
            self.batch_mode = mode;
            for l in 0..L {
                self.same[l] = self.mode[l] == mode;
            }
        }
    }

    fn store(&self, lane: usize, sim: &mut Sim<S, N, M>) {
        let y = lane_of(&self.y, lane);
        sim.set_lane_state((self.t[lane], y, self.work[lane], self.steps[lane], self.beyond[lane]));
    }

    /// [`Rk4Plan::target`] of the lane's plan at step `k`.
    #[inline(always)]
    fn target(&self, lane: usize, k: f64) -> f64 {
        if k == self.plan_steps[lane] {
            self.t_end[lane]
        } else {
            (self.first[lane] + k) * self.plan_dt[lane]
        }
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
    let watch = template.watches_inputs();
    let mut lanes: [Option<Lane<S, N, M>>; L] = std::array::from_fn(|_| None);
    let mut arrays = Arrays::<S, N, M, L>::new(template.mode());
    let mut public = vec![0.0; S::SPEC.states.len()];
    // A new run into a lane (or none: the lane stays empty).
    let mut take = |lane: usize, slot: &mut Option<Lane<S, N, M>>, arrays: &mut Arrays<S, N, M, L>| {
        arrays.occupied[lane] = false;
        *slot = next().map(|(index, x)| {
            let sim = fresh(template, &x);
            arrays.start(lane, &sim, Rk4Plan::new(sim.time(), on_grid(t_end, dt), dt));
            Lane { index, sim }
        });
    };
    for (lane, slot) in lanes.iter_mut().enumerate() {
        take(lane, slot, &mut arrays);
    }
    let mut h = [0.0; L];
    let mut y_new = [[0.0; L]; N];
    let mut work = [0.0; L];
    loop {
        // Each lane's next step size, side by side: to the plan's step under way, or to the next
        // one where the lane has reached it, as [`run_one`]'s loops go. The rest (a plan done,
        // or a step reached twice) lane by lane below.
        let mut ready = [false; L];
        for l in 0..L {
            let target = arrays.target(l, arrays.k[l]);
            let d = target - arrays.t[l];
            let next_k = arrays.k[l] + 1.0;
            // `!(d > tol)`, as the scalar loop's test fails (NaN included); a target reached
            // puts the lane on it, as the scalar loop does.
            let reached = d <= EVENT_TIME_TOL || d.is_nan();
            let advance = reached && arrays.k[l] < arrays.plan_steps[l];
            arrays.t[l] = if advance { target } else { arrays.t[l] };
            let d_next = arrays.target(l, next_k) - arrays.t[l];
            arrays.k[l] = if advance { next_k } else { arrays.k[l] };
            h[l] = if advance { d_next } else { d };
            ready[l] = arrays.occupied[l] && h[l] > EVENT_TIME_TOL;
        }
        let mut look = [false; L];
        for l in 0..L {
            look[l] = !ready[l] && arrays.occupied[l];
        }
        let mut look = lane_bits(&look);
        while look != 0 {
            let lane = look.trailing_zeros() as usize;
            look &= look - 1;
            let slot = &mut lanes[lane];
            while let Some(run) = slot {
                let target = arrays.target(lane, arrays.k[lane]);
                if target - arrays.t[lane] > EVENT_TIME_TOL {
                    h[lane] = target - arrays.t[lane];
                    ready[lane] = true;
                    break;
                }
                arrays.t[lane] = target;
                if arrays.k[lane] < arrays.plan_steps[lane] {
                    arrays.k[lane] += 1.0;
                    continue;
                }
                arrays.store(lane, &mut run.sim);
                run.sim.end_at(target);
                done(run.index, &run.sim, Ok(()));
                take(lane, slot, &mut arrays);
            }
        }
        let Some(first) = ready.iter().position(|&r| r) else { break };
        // The lanes in the first lane's mode step together; the others (a robot on the floor
        // while the rest balance) one by one. Idle lanes compute on what their arrays hold
        // (harmless numbers) with a step of zero.
        let mode = arrays.mode[first];
        arrays.step_in(mode);
        for l in 0..L {
            h[l] = if ready[l] { h[l] } else { 0.0 };
        }
        rk4_lanes(model, mode, &controller, &arrays.t, &arrays.y, &h, &mut y_new, &mut work);
        // Accepted as `Sim::accept` would (after `finish_step_with_events` found no guard
        // crossing): projected, checked, then taken. A lane that fails any of it steps again
        // through the scalar path, from where it was.
        let guard = if S::HYBRID {
            let mut t_next = [0.0; L];
            for l in 0..L {
                t_next[l] = arrays.t[l] + h[l];
            }
            let u_new = if model.guard_reads_input(mode) {
                controller.eval_lanes(&t_next, &y_new)
            } else {
                [[0.0; L]; M]
            };
            model.guard_lanes(mode, &y_new, &u_new)
        } else {
            [0.0; L]
        };
        if S::PROJECTS {
            for l in 0..L {
                let mut yl: [f64; N] = lane_of(&y_new, l);
                model.project(&mut yl);
                for i in 0..N {
                    y_new[i][l] = yl[i];
                }
            }
        }
        let inside = model.in_domain_lanes(mode, &y_new);
        // The input at each step's end against the declared ranges, where watched (as
        // `Sim::accept` notes it: at the projected state, before the flush).
        let mut beyond = [false; L];
        if watch {
            let mut t_next = [0.0; L];
            for l in 0..L {
                t_next[l] = arrays.t[l] + h[l];
            }
            let u = controller.eval_lanes(&t_next, &y_new);
            for (q, ui) in S::SPEC.inputs.iter().zip(&u) {
                for l in 0..L {
                    beyond[l] |= super::control::beyond_range(q, ui[l]);
                }
            }
        }
        // The checks, the new state taken by the accepted lanes, and the marks of the lanes
        // that need more than that (the reporting memory, the flush, the question whether they
        // settled, or the scalar step) for the lane-by-lane pass: one loop, so that the lanes'
        // flags stay in the vector unit's mask registers from one check to the next instead of
        // going through arrays of bytes in between (measured: BENCHMARKS.md).
        let aux = std::mem::size_of::<S::Aux>() != 0;
        // The steps where a lane stops for the pass below, as a mask of the step count's low
        // bits (both periods are powers of two, the flush's a multiple of the settle
        // question's): without a settle question the lanes stop only to flush.
        let every_mask = if settled.is_some() { SETTLE_EVERY - 1 } else { FLUSH_EVERY - 1 };
        let mut fast = [false; L];
        let mut pass = [false; L];
        for l in 0..L {
            let mut ok = ready[l] && arrays.same[l] && inside[l];
            // NaN fails both comparisons.
            ok &= guard[l] >= 0.0;
            for i in 0..N {
                ok &= y_new[i][l].abs() <= far[i];
            }
            fast[l] = ok;
            let take_new = (ok as u64).wrapping_neg();
            for i in 0..N {
                arrays.y[i][l] = pick(take_new, y_new[i][l], arrays.y[i][l]);
            }
            arrays.t[l] = pick(take_new, arrays.t[l] + h[l], arrays.t[l]);
            arrays.work[l] = pick(take_new, arrays.work[l] + work[l], arrays.work[l]);
            arrays.steps[l] += take_new & 1;
            arrays.beyond[l] |= ok & beyond[l];
            let every = arrays.steps[l] & every_mask == 0;
            pass[l] = ready[l] && (!ok || aux || every);
        }
        let mut pass = lane_bits(&pass);
        while pass != 0 {
            let lane = pass.trailing_zeros() as usize;
            pass &= pass - 1;
            let Some(run) = &mut lanes[lane] else { continue };
            if fast[lane] {
                // The rest of `Sim::accept`, in its order: the reporting memory (only where
                // there is any), then the flush every `FLUSH_EVERY` steps.
                if aux {
                    let yl = lane_of(&arrays.y, lane);
                    run.sim.update_aux_at(&yl);
                }
                if arrays.steps[lane].is_multiple_of(FLUSH_EVERY) {
                    let mut yl: [f64; N] = lane_of(&arrays.y, lane);
                    flush_tiny(&mut yl);
                    for i in 0..N {
                        arrays.y[i][lane] = yl[i];
                    }
                }
                if let Some(settled) = settled
                    && arrays.steps[lane].is_multiple_of(SETTLE_EVERY)
                {
                    arrays.store(lane, &mut run.sim);
                    run.sim.public_state_into(&mut public);
                    if settled(run.sim.time(), &public) {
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
            let result = run.sim.finish_rk4_step(h[lane], stepped);
            let go_on = result.is_ok()
                && (run.sim.events().len() == events_before || !stop(run.sim.events()))
                && !settled.is_some_and(|settled| {
                    run.sim.stats().steps.is_multiple_of(SETTLE_EVERY) && {
                        run.sim.public_state_into(&mut public);
                        settled(run.sim.time(), &public)
                    }
                });
            if go_on {
                arrays.load(lane, &run.sim);
            } else {
                done(run.index, &run.sim, result);
                take(lane, &mut lanes[lane], &mut arrays);
            }
        }
    }
}

/// Lane `l`'s flag in bit `l`: eight flags at a time, their bytes gathered into the top byte by
/// one multiplication (each byte's 1 lands on its own bit there), where a loop of shifts
/// compiles to shuffles and reductions across the vector.
#[inline(always)]
fn lane_bits<const L: usize>(flags: &[bool; L]) -> u64 {
    let mut bits = 0;
    for (c, chunk) in flags.chunks(8).enumerate() {
        let mut bytes = [0u8; 8];
        for (byte, &flag) in bytes.iter_mut().zip(chunk) {
            *byte = flag as u8;
        }
        bits |= (u64::from_le_bytes(bytes).wrapping_mul(0x0102_0408_1020_4080) >> 56) << (8 * c);
    }
    bits
}

/// `a` where `mask` is all ones, `b` where it is zero: a select the vectorizer keeps on every
/// target (wasm's included), where `if` on a `bool` from an array is not vectorized there.
#[inline(always)]
fn pick(mask: u64, a: f64, b: f64) -> f64 {
    f64::from_bits((a.to_bits() & mask) | (b.to_bits() & !mask))
}

/// One RK4 step of `L` lanes, all in `mode`, each from its own `(t, y)` with its own step `h`,
/// into `out` with the inputs' work into `work`: [`rk4_step`]'s arithmetic in every lane (the
/// same operations in the same order), so the states and the work come out bit for bit as the
/// scalar step's. The stages' weighted sum is kept as it goes (the same additions in the same
/// order as the scalar step's at its end), so that only one stage is live at a time.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn rk4_lanes<S: Model<N, M>, const N: usize, const M: usize, const L: usize>(
    model: &S,
    mode: S::Mode,
    controller: &super::control::Controller<N, M>,
    t: &[f64; L],
    y: &[[f64; L]; N],
    h: &[f64; L],
    out: &mut [[f64; L]; N],
    work: &mut [f64; L],
) {
    if let Some(angle) = model.trig_state(mode) {
        return rk4_lanes_turning(model, mode, controller, t, y, h, out, work, angle);
    }
    let (half, t_half, t_end) = stage_times(t, h);
    // `weighted(y, h / 6, [1, 2, 2, 1], k)` of the scalar step: a sum from 0 per value.
    let mut acc = [[0.0; L]; N];
    let mut stage = [[0.0; L]; N];
    // Plain functions, not closures: a closure is compiled on its own, without the vector
    // features of the caller, where it is not inlined.
    let (mut k, p1) = derivative(model, mode, controller, t, y);
    accumulate(&mut acc, 1.0, &k);
    let mut power = p1;
    // Stages 2, 3 and 4 as [`rk4_lanes_turning`] has them (`1.0 * p` is `p`, bit for bit).
    for (scale, t_stage, weight) in stages(h, &half, &t_half, &t_end) {
        add_scaled(y, scale, &k, &mut stage);
        let (k_next, p) = derivative(model, mode, controller, t_stage, &stage);
        accumulate(&mut acc, weight, &k_next);
        for l in 0..L {
            power[l] += weight * p[l];
        }
        k = k_next;
    }
    finish(y, h, &acc, &power, out, work);
}

/// RK4's stages 2, 3 and 4: their step from `y` (the half step twice, then the whole), their
/// time and their weight in the sum.
#[inline(always)]
#[allow(clippy::type_complexity)]
fn stages<'a, const L: usize>(
    h: &'a [f64; L],
    half: &'a [f64; L],
    t_half: &'a [f64; L],
    t_end: &'a [f64; L],
) -> [(&'a [f64; L], &'a [f64; L], f64); 3] {
    [(half, t_half, 2.0), (half, t_half, 2.0), (h, t_end, 1.0)]
}

/// [`rk4_lanes`] for a model whose equations take the sine and cosine of state `angle`: the
/// scalar step's `rk4_step_turning` in every lane (the stages turn the first one's `sin`/`cos`,
/// [`trig::stage_sincos_lanes`]).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn rk4_lanes_turning<S: Model<N, M>, const N: usize, const M: usize, const L: usize>(
    model: &S,
    mode: S::Mode,
    controller: &super::control::Controller<N, M>,
    t: &[f64; L],
    y: &[[f64; L]; N],
    h: &[f64; L],
    out: &mut [[f64; L]; N],
    work: &mut [f64; L],
    angle: usize,
) {
    let (half, t_half, t_end) = stage_times(t, h);
    let mut acc = [[0.0; L]; N];
    let (s, c) = trig::sincos_lanes(&y[angle]);
    let (mut k, p1) = derivative_at(model, mode, controller, t, y, &s, &c);
    accumulate(&mut acc, 1.0, &k);
    let mut power = p1;
    // Stages 2, 3 and 4: their step from `y`, time and weight. (Written out instead, the
    // stages were faster with 32 lanes and slower with 24: BENCHMARKS.md.)
    for (scale, t_stage, weight) in stages(h, &half, &t_half, &t_end) {
        let (k_next, p) = turning_stage(model, mode, controller, t_stage, y, scale, &k, &s, &c, angle);
        accumulate(&mut acc, weight, &k_next);
        for l in 0..L {
            power[l] += weight * p[l];
        }
        k = k_next;
    }
    finish(y, h, &acc, &power, out, work);
}

/// Half the steps, and the stages' times: the middle and the end of each lane's step.
#[inline(always)]
#[allow(clippy::type_complexity)]
fn stage_times<const L: usize>(t: &[f64; L], h: &[f64; L]) -> ([f64; L], [f64; L], [f64; L]) {
    let (mut half, mut t_half, mut t_end) = ([0.0; L], [0.0; L], [0.0; L]);
    for l in 0..L {
        half[l] = 0.5 * h[l];
        t_half[l] = t[l] + half[l];
        t_end[l] = t[l] + h[l];
    }
    (half, t_half, t_end)
}

/// The step's end from the stages' weighted sums: `y + h/6 acc`, and the work `h/6 power`.
#[inline(always)]
fn finish<const N: usize, const L: usize>(
    y: &[[f64; L]; N],
    h: &[f64; L],
    acc: &[[f64; L]; N],
    power: &[f64; L],
    out: &mut [[f64; L]; N],
    work: &mut [f64; L],
) {
    for l in 0..L {
        let sixth = h[l] / 6.0;
        work[l] = sixth * power[l];
        for i in 0..N {
            out[i][l] = y[i][l] + sixth * acc[i][l];
        }
    }
}

/// One of stages 2 to 4 of [`rk4_lanes_turning`], at `y + scale k` and time `t`: its
/// derivative and power.
#[inline(always)]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
fn turning_stage<S: Model<N, M>, const N: usize, const M: usize, const L: usize>(
    model: &S,
    mode: S::Mode,
    controller: &super::control::Controller<N, M>,
    t: &[f64; L],
    y: &[[f64; L]; N],
    scale: &[f64; L],
    k: &[[f64; L]; N],
    sin: &[f64; L],
    cos: &[f64; L],
    angle: usize,
) -> ([[f64; L]; N], [f64; L]) {
    // The stage's increment of the angle, as `add_scaled` computes it, then the stage.
    let mut turn = [0.0; L];
    for l in 0..L {
        turn[l] = scale[l] * k[angle][l];
    }
    let mut stage = [[0.0; L]; N];
    add_scaled(y, scale, k, &mut stage);
    let (s, c) = trig::stage_sincos_lanes(sin, cos, &turn, &stage[angle]);
    derivative_at(model, mode, controller, t, &stage, &s, &c)
}

/// `acc += weight k`, lane by lane.
#[inline(always)]
fn accumulate<const N: usize, const L: usize>(acc: &mut [[f64; L]; N], weight: f64, k: &[[f64; L]; N]) {
    for l in 0..L {
        for i in 0..N {
            acc[i][l] += weight * k[i][l];
        }
    }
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

/// [`derivative`] with `(sin, cos)` of the model's trig state given.
#[inline(always)]
#[allow(clippy::type_complexity)]
fn derivative_at<S: Model<N, M>, const N: usize, const M: usize, const L: usize>(
    model: &S,
    mode: S::Mode,
    controller: &super::control::Controller<N, M>,
    t: &[f64; L],
    y: &[[f64; L]; N],
    sin: &[f64; L],
    cos: &[f64; L],
) -> ([[f64; L]; N], [f64; L]) {
    let u = controller.eval_lanes(t, y);
    (model.rhs_at_lanes(mode, y, &u, sin, cos), model.input_power_lanes(y, &u))
}

/// `y + scale k` lane by lane into `out` (the scalar step's `add_scaled`).
#[inline(always)]
fn add_scaled<const N: usize, const L: usize>(
    y: &[[f64; L]; N],
    scale: &[f64; L],
    k: &[[f64; L]; N],
    out: &mut [[f64; L]; N],
) {
    for l in 0..L {
        for i in 0..N {
            out[i][l] = y[i][l] + scale[l] * k[i][l];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::lane_bits;

    #[test]
    fn lane_bits_puts_each_flag_on_its_bit() {
        // Every pattern of the first 12 lanes, and a walking flag through 32.
        for pattern in 0u64..1 << 12 {
            let flags: [bool; 12] = std::array::from_fn(|l| pattern >> l & 1 == 1);
            assert_eq!(lane_bits(&flags), pattern);
        }
        for l in 0..32 {
            let flags: [bool; 32] = std::array::from_fn(|k| k == l);
            assert_eq!(lane_bits(&flags), 1 << l);
        }
        assert_eq!(lane_bits(&[true; 32]), u32::MAX as u64);
        assert_eq!(lane_bits(&[true; 2]), 3);
    }
}
