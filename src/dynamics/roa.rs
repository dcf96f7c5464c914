//! Region-of-attraction maps: from which starts does the configured controller bring the system
//! back to the setpoint's equilibrium? A grid over two state coordinates (the others at the
//! setup's initial state), each start run for a horizon and classified; the boundary between
//! recovered and not located along each grid line, optionally refined by bisection.
//!
//! The runs go through [`Simulation::run_batch`]: lanes side by side on every core.

use super::error::{Error, Result};
use super::model::EventKind;
use super::quantity::QuantityKind;
use super::setup::Setup;
use super::sim::Simulation;
use super::spec::lookup;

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
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Recovered => "recovered",
            Self::Fell => "fell",
            Self::NotSettled => "not_settled",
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
    pub boundary: Vec<BoundaryPoint>,
    /// The sum of the cells' end digests (see [`end_digest`]; cell `j * nx + i`).
    pub digest: u64,
}

impl RoaMap {
    /// The share of starts that recovered.
    pub fn recovered_fraction(&self) -> f64 {
        let all = self.outcome.iter().map(Vec::len).sum::<usize>().max(1);
        let recovered = self.outcome.iter().flatten().filter(|o| **o == Outcome::Recovered).count();
        recovered as f64 / all as f64
    }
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

/// Whether the events include a fall: such a run is `Fell` whatever follows, so it stops there.
fn fell_in(events: &[super::model::Event]) -> bool {
    events.iter().any(|e| e.kind == EventKind::Fell)
}

/// What a run that ended says about its start.
fn outcome_of(sim: &dyn Simulation, result: &Result<()>, x_eq: &[f64], tol: &Tolerance) -> Outcome {
    if result.is_err() || fell_in(sim.events()) {
        return Outcome::Fell;
    }
    let end = sim.state();
    let inside =
        tol.0.iter().zip(end.iter().zip(x_eq)).all(|(t, (v, eq))| t.is_none_or(|t| (v - eq).abs() <= t));
    if inside { Outcome::Recovered } else { Outcome::NotSettled }
}

/// Runs every start for the horizon and classifies it, on the engine's threads and lanes, with
/// the digest of its end (see [`end_digest`], numbered by its place in `starts`). A run that
/// fell is stopped there (it is `Fell` whatever follows).
pub fn classify(
    template: &dyn Simulation,
    starts: &[Vec<f64>],
    horizon: f64,
    x_eq: &[f64],
    tol: &Tolerance,
    engine: Engine,
) -> Vec<(Outcome, u64)> {
    let counter = std::sync::atomic::AtomicUsize::new(0);
    let threads = engine.threads.clamp(1, 64).min(starts.len().max(1));
    let parts: Vec<Vec<(usize, (Outcome, u64))>> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..threads)
            .map(|_| {
                scope.spawn(|| {
                    let mut found = Vec::new();
                    let mut next = || {
                        let i = counter.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        starts.get(i).map(|x| (i, x.clone()))
                    };
                    let mut done = |i: usize, sim: &dyn Simulation, result: Result<()>| {
                        found.push((i, (outcome_of(sim, &result, x_eq, tol), end_digest(i, sim))));
                    };
                    template.run_batch(horizon, engine.lanes, &mut next, &fell_in, &mut done);
                    found
                })
            })
            .collect();
        workers.into_iter().map(|w| w.join().unwrap_or_default()).collect()
    });
    let mut out = vec![(Outcome::default(), 0); starts.len()];
    for (i, end) in parts.into_iter().flatten() {
        out[i] = end;
    }
    out
}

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
    }
    if spec.x.n * spec.y.n > MAX_STARTS {
        return Err(Error::Unsupported(format!(
            "a map of {} x {} starts is more than {MAX_STARTS}; use fewer points (and --refine for the boundary)",
            spec.x.n, spec.y.n
        )));
    }
    if spec.x.state == spec.y.state && spec.y.n > 1 && spec.x.n > 1 {
        return Err(Error::Unsupported("--x and --y name the same state".into()));
    }
    if !(spec.horizon.is_finite() && spec.horizon > 0.0 && spec.horizon <= 1e4) {
        return Err(Error::Unsupported(format!("--horizon must be in (0, 1e4] s, got {}", spec.horizon)));
    }
    if spec.tol.0.iter().flatten().any(|t| !(t.is_finite() && *t > 0.0)) {
        return Err(Error::Unsupported("--tol must be a finite number > 0".into()));
    }
    Ok(())
}

/// Computes the map with `engine`; with `refine`, each boundary point is bisected along its
/// grid line to within `1e-6` in the coordinate.
pub fn roa_map(setup: &Setup, spec: &RoaSpec, refine: bool, engine: Engine) -> Result<RoaMap> {
    check(setup, spec)?;
    let template = setup.build()?;
    let x_eq = setup.linearize()?.x_eq;
    let x0 = template.state();
    let (xs, ys) = (spec.x.values(), spec.y.values());
    let start = |a: f64, b: f64| {
        let mut x = x0.clone();
        x[spec.x.state] = a;
        x[spec.y.state] = b;
        x
    };
    let starts: Vec<Vec<f64>> =
        ys.iter().flat_map(|&b| xs.iter().map(move |&a| (a, b))).map(|(a, b)| start(a, b)).collect();
    let flat = classify(template.as_ref(), &starts, spec.horizon, &x_eq, &spec.tol, engine);
    let digest = flat.iter().fold(0u64, |sum, (_, d)| sum.wrapping_add(*d));
    let outcome: Vec<Vec<Outcome>> =
        flat.chunks(xs.len()).map(|row| row.iter().map(|(o, _)| *o).collect()).collect();
    let boundary = boundary(&outcome, &xs, &ys);
    let boundary = if refine {
        bisect(&boundary, |points| {
            let starts: Vec<Vec<f64>> = points.iter().map(|p| start(p.0, p.1)).collect();
            classify(template.as_ref(), &starts, spec.horizon, &x_eq, &spec.tol, engine)
                .into_iter()
                .map(|(o, _)| o == Outcome::Recovered)
                .collect()
        })
    } else {
        boundary.iter().map(|(a, b)| midpoint(a, b)).collect()
    };
    Ok(RoaMap { x: xs, y: ys, outcome, boundary, digest })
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
    x_eq: Vec<f64>,
    base: Vec<f64>,
    spec: RoaSpec,
    xs: Vec<f64>,
    ys: Vec<f64>,
    /// `cells[j * nx + i]`: the start `(xs[i], ys[j])`, once run.
    cells: Vec<Option<Outcome>>,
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
        let template = setup.build()?;
        let x_eq = setup.linearize()?.x_eq;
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
        Ok(Self { template, x_eq, base, spec, xs, ys, cells: vec![None; nx * ny], order, next: 0, digest: 0 })
    }

    pub fn spec(&self) -> &RoaSpec {
        &self.spec
    }

    pub fn xs(&self) -> &[f64] {
        &self.xs
    }

    pub fn ys(&self) -> &[f64] {
        &self.ys
    }

    /// The equilibrium the runs must reach (public order).
    pub fn equilibrium(&self) -> &[f64] {
        &self.x_eq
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
        (self.next.min(self.order.len()), self.order.len())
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
            let (x_eq, tol) = (&self.x_eq, &self.spec.tol);
            let mut done = |cell: usize, sim: &dyn Simulation, result: Result<()>| {
                results.push((cell, outcome_of(sim, &result, x_eq, tol), end_digest(cell, sim)));
            };
            self.template.run_batch(self.spec.horizon, lanes, &mut take, &fell_in, &mut done);
        }
        for &(cell, outcome, digest) in &results {
            self.cells[cell] = Some(outcome);
            self.digest = self.digest.wrapping_add(digest);
        }
        results.len()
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
        let boundary = boundary(&outcome, &self.xs, &self.ys).iter().map(|(a, b)| midpoint(a, b)).collect();
        Some(RoaMap { x: self.xs.clone(), y: self.ys.clone(), outcome, boundary, digest: self.digest })
    }
}
