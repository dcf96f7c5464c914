//! The region-of-attraction map behind the phase portrait: which starts around the setpoint's
//! equilibrium the controller brings back, computed a slice per frame (coarse cells first) and
//! computed again whenever what it depends on changes (the parameters, Q, R, `u_max`, the
//! setpoint, the integrator, or the map's own settings).

use std::cell::RefCell;

use crate::dynamics::Setup;
use crate::dynamics::error::Result;
use crate::dynamics::format::fmt_short;
use crate::dynamics::roa::{Axis, RoaProgress, RoaSpec, Tolerance};
pub use crate::dynamics::roa::{MAX_CELLS, MapSettings};
pub use crate::map_job::{Batch, cells_from_words, job_text, run_job};

/// Where a map's cells can run away from the frames: the page's web workers. A batch goes out
/// with a ticket and the job it belongs to ([`job_text`]); its outcomes come back under the
/// same ticket, computed by [`run_job`] with the same code, so they are the same bits.
pub trait Remote {
    /// Sends a batch of cells of `job` under `ticket`; `false` if it cannot.
    fn send(&self, ticket: u64, job: &str, cells: &[usize]) -> bool;
    /// The batch sent under `ticket`, once it is back: each cell's outcome and end digest, or
    /// why it failed.
    fn take(&self, ticket: u64) -> Option<Batch>;
    /// Drops whatever comes back under `ticket` (the map it was for started afresh).
    fn forget(&self, ticket: u64);
    /// How many batches it works on at once (a few per worker, so none waits for the next).
    fn capacity(&self) -> usize;
}

thread_local! {
    static REMOTE: RefCell<Option<Box<dyn Remote>>> = const { RefCell::new(None) };
    static TICKETS: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
}

/// Installs where maps compute (`None`: in time slices of the frames, here).
pub fn set_remote(remote: Option<Box<dyn Remote>>) {
    REMOTE.with(|r| *r.borrow_mut() = remote);
}

/// Cells the first batch of a map for a remote worker holds (a 32 x 32 map's coarse pass);
/// each next batch holds twice as many, up to [`MAX_BATCH`]. A batch's lanes run idle once its
/// last runs are under way, so small batches cost time (a 64 x 64 map in batches of 16 took
/// 15-20 % longer than in batches of 128-512 in Node); small first ones bring the coarse pass
/// back soon.
const BATCH: usize = 16;

/// The most cells a batch holds: tens of milliseconds of a worker's time.
const MAX_BATCH: usize = 128;

/// The starts the model allows in `state` (the others aside): its range, and where the model
/// allows less for these parameters (the robot's tilt stops at the floor). A map's axis is the
/// part of `x_eq ± span` inside it (the portrait says so where that is less).
pub fn domain(setup: &Setup, state: usize) -> (f64, f64) {
    let range = setup.spec().states[state].range;
    let (mut lo, mut hi) = (range.clamp(f64::NEG_INFINITY), range.clamp(f64::INFINITY));
    if let Some((a, b)) = setup.system.state_limits(&setup.params, state) {
        (lo, hi) = (lo.max(a), hi.min(b));
    }
    (lo, hi)
}

/// With sensor noise or an encoder's steps, whether the loop started at the equilibrium itself
/// ends outside the map's tolerance in a mapped state: then "not settled" may be the noise, not
/// the controller, and the map says so (one run of the horizon, the map's own question).
pub fn noise_floor(setup: &Setup, x_eq: &[f64], s: &MapSettings) -> Option<String> {
    let sampling = &setup.control.sampling;
    if sampling.noise.iter().all(|&n| n == 0.0) && sampling.counts.iter().all(|&c| c == 0) {
        return None;
    }
    let mut at_rest = setup.clone();
    at_rest.init = x_eq.iter().map(|&v| Some(v)).collect();
    let mut sim = at_rest.build().ok()?;
    sim.advance_to(s.horizon).ok()?;
    let end = sim.state();
    let names = setup.spec().states;
    let off: Vec<String> = [(s.x, s.x_tol), (s.y, s.y_tol)]
        .into_iter()
        .filter(|&(i, tol)| {
            let d = (end[i] - x_eq[i]).abs();
            d > tol || d.is_nan()
        })
        .map(|(i, tol)| {
            let q = &names[i];
            let d = fmt_short((end[i] - x_eq[i]).abs(), 2);
            format!("{} by {d} {} (tolerance {} {})", q.name, q.unit, fmt_short(tol, 3), q.unit)
        })
        .collect();
    (!off.is_empty()).then(|| {
        format!(
            "started at the equilibrium itself, the loop ends off it in {} after {} s: the sensor noise \
             moves it by more than the tolerance, so \"not settled\" may be the noise, not the controller",
            off.join(" and "),
            fmt_short(s.horizon, 3),
        )
    })
}

/// The map of one session: its settings, what it was computed for, and the computation.
#[derive(Clone, Debug)]
pub struct Map {
    pub settings: MapSettings,
    /// The setup the map belongs to (without the initial state, which it does not depend on).
    key: Option<Setup>,
    job: Option<RoaProgress>,
    /// Why there is no map for this setup.
    pub error: Option<String>,
    /// Where the sensor noise alone keeps the loop outside the tolerance: what that means for
    /// the map (see [`noise_floor`]), asked once the map is complete (`None` until then).
    pub noise_floor: Option<String>,
    /// Whether [`noise_floor`] was asked for the current map.
    noise_asked: bool,
    /// How many times the map was started afresh (tests watch it follow an edit).
    pub generation: u32,
    /// Wall-clock time spent computing the current map so far [s] (with remote workers: since
    /// it started, until it is done).
    pub compute_s: f64,
    /// The job as a remote worker reads it.
    job_text: String,
    /// Batches out with a remote worker: their tickets.
    in_flight: Vec<u64>,
    /// Batches sent for the current map.
    sent: u32,
    /// When the current map started, for remote workers' time.
    started: Option<web_time::Instant>,
    /// Why the remote workers are not used any more (they failed): the maps compute here.
    pub remote_failed: Option<String>,
}

impl Map {
    pub fn new(settings: MapSettings) -> Self {
        Self {
            settings,
            key: None,
            job: None,
            error: None,
            noise_floor: None,
            noise_asked: false,
            generation: 0,
            compute_s: 0.0,
            job_text: String::new(),
            in_flight: Vec::new(),
            sent: 0,
            started: None,
            remote_failed: None,
        }
    }

    /// The computation, if one is under way or done.
    pub fn job(&self) -> Option<&RoaProgress> {
        self.job.as_ref()
    }

    /// Starts afresh if `setup` or the settings changed since the map was begun, then runs
    /// cells while `more()` says so.
    pub fn work(&mut self, setup: &Setup, more: &mut dyn FnMut() -> bool) {
        // Compared field by field (no copy each frame): all but the initial state. The pattern
        // names every field, so a new one cannot be forgotten here.
        let Setup { system, params, init: _, control, integrator } = setup;
        let same = self.key.as_ref().is_some_and(|k| {
            k.system == *system && k.params == *params && k.control == *control && k.integrator == *integrator
        });
        if !same {
            let mut key = setup.clone();
            key.init = vec![None; key.init.len()];
            self.restart(&key);
            self.key = Some(key);
        }
        let Some(job) = self.job.as_mut() else { return };
        if job.done() {
            // Once, when the map is complete: its run of the whole horizon (tens of milliseconds
            // for a long one in the page) would otherwise come with every restart of a drag.
            if !self.noise_asked {
                self.noise_asked = true;
                self.noise_floor = noise_floor(setup, job.equilibrium(), &self.settings);
            }
            return;
        }
        let remote = REMOTE.with(|r| {
            let r = r.borrow();
            let remote = r.as_ref().filter(|_| self.remote_failed.is_none())?;
            // What came back, then more out while there is room.
            let mut failed = None;
            self.in_flight.retain(|&ticket| match remote.take(ticket) {
                Some(Ok(results)) => {
                    job.ingest(&results);
                    false
                }
                Some(Err(e)) => {
                    failed = Some(e);
                    false
                }
                None => true,
            });
            if let Some(e) = failed {
                return Some(Err(e));
            }
            while self.in_flight.len() < remote.capacity() {
                let cells = job.take_cells((BATCH << self.sent.min(3)).min(MAX_BATCH));
                if cells.is_empty() {
                    break;
                }
                let ticket = TICKETS.with(|t| {
                    t.set(t.get() + 1);
                    t.get()
                });
                if !remote.send(ticket, &self.job_text, &cells) {
                    // Not taken: these cells run here instead.
                    let results = job.run_cells(&cells, 0);
                    job.ingest(&results);
                    break;
                }
                self.in_flight.push(ticket);
                self.sent += 1;
            }
            Some(Ok(()))
        });
        match remote {
            Some(Ok(())) => {
                if let Some(started) = self.started {
                    self.compute_s = started.elapsed().as_secs_f64();
                }
            }
            Some(Err(e)) => {
                // The map starts again here, in the frames' time slices.
                self.remote_failed = Some(format!("the map's worker failed: {e}"));
                self.key = None;
            }
            None => {
                let start = web_time::Instant::now();
                job.advance(0, more);
                self.compute_s += start.elapsed().as_secs_f64();
            }
        }
    }

    /// New settings: the map starts afresh at the next frame.
    pub fn set_settings(&mut self, settings: MapSettings) {
        self.settings = settings;
        self.key = None;
    }

    fn restart(&mut self, setup: &Setup) {
        self.generation += 1;
        self.compute_s = 0.0;
        self.job = None;
        self.error = None;
        REMOTE.with(|r| {
            if let Some(remote) = r.borrow().as_ref() {
                for &ticket in &self.in_flight {
                    remote.forget(ticket);
                }
            }
        });
        self.in_flight.clear();
        self.sent = 0;
        self.started = Some(web_time::Instant::now());
        self.noise_floor = None;
        self.noise_asked = false;
        match self.begin(setup) {
            Ok((job, text)) => {
                self.job = Some(job);
                self.job_text = text;
            }
            Err(e) => self.error = Some(e.to_string()),
        }
    }

    fn begin(&self, setup: &Setup) -> Result<(RoaProgress, String)> {
        let s = &self.settings;
        s.check(setup)?;
        let x_eq = setup.linearize()?.x_eq;
        let axis = |state: usize, span: f64| {
            let (lo, hi) = domain(setup, state);
            Axis { state, min: (x_eq[state] - span).max(lo), max: (x_eq[state] + span).min(hi), n: s.cells }
        };
        let mut tol = vec![None; x_eq.len()];
        tol[s.x] = Some(s.x_tol);
        tol[s.y] = Some(s.y_tol);
        let spec = RoaSpec {
            x: axis(s.x, s.x_span),
            y: axis(s.y, s.y_span),
            horizon: s.horizon,
            tol: Tolerance(tol),
        };
        let job = RoaProgress::new(setup, spec.clone(), x_eq.clone())?;
        // The job as text only where a remote worker will read it.
        let remote = REMOTE.with(|r| r.borrow().is_some());
        let text = if remote { job_text(setup, &spec, &x_eq) } else { String::new() };
        Ok((job, text))
    }
}
