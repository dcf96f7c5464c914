//! Region-of-attraction maps: from which starts does the configured controller bring the system
//! back to the setpoint's equilibrium? A grid over two state coordinates (the others at the
//! setup's initial state), each start run for a horizon and classified; the boundary between
//! recovered and not located along each grid line, optionally refined by bisection.
//!
//! This is the scalar path, one trajectory at a time, on every core.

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

/// Runs one start and classifies it.
fn classify(template: &dyn Simulation, x: &[f64], horizon: f64, x_eq: &[f64], tol: &Tolerance) -> Outcome {
    let mut sim = template.restarted_at(x);
    if sim.advance_to(horizon).is_err() || sim.events().iter().any(|e| e.kind == EventKind::Fell) {
        return Outcome::Fell;
    }
    let end = sim.state();
    let inside =
        tol.0.iter().zip(end.iter().zip(x_eq)).all(|(t, (v, eq))| t.is_none_or(|t| (v - eq).abs() <= t));
    if inside { Outcome::Recovered } else { Outcome::NotSettled }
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

/// Computes the map on `threads` threads; with `refine`, each boundary point is bisected along
/// its grid line to within `1e-6` in the coordinate.
pub fn roa_map(setup: &Setup, spec: &RoaSpec, refine: bool, threads: usize) -> Result<RoaMap> {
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
    let cells: Vec<(usize, usize)> = (0..ys.len()).flat_map(|j| (0..xs.len()).map(move |i| (i, j))).collect();
    let run = |&(i, j): &(usize, usize)| {
        classify(template.as_ref(), &start(xs[i], ys[j]), spec.horizon, &x_eq, &spec.tol)
    };
    let flat = parallel_map(&cells, threads, run);
    let outcome: Vec<Vec<Outcome>> = flat.chunks(xs.len()).map(<[Outcome]>::to_vec).collect();

    // Neighbours on a grid line that differ in whether they recovered.
    let mut pairs: Vec<(BoundaryPoint, BoundaryPoint)> = Vec::new();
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
    let locate = |(a, b): &(BoundaryPoint, BoundaryPoint)| -> BoundaryPoint {
        let coordinate = |p: &BoundaryPoint| if p.along_x { p.x } else { p.y };
        let (mut lo, mut hi) = (coordinate(a), coordinate(b));
        if refine {
            let ok = |v: f64| {
                let (px, py) = if a.along_x { (v, a.y) } else { (a.x, v) };
                classify(template.as_ref(), &start(px, py), spec.horizon, &x_eq, &spec.tol)
                    == Outcome::Recovered
            };
            let lo_ok = ok(lo);
            while (hi - lo).abs() > 1e-6 {
                let mid = 0.5 * (lo + hi);
                if ok(mid) == lo_ok { lo = mid } else { hi = mid }
            }
        }
        let v = 0.5 * (lo + hi);
        if a.along_x { BoundaryPoint { x: v, ..*a } } else { BoundaryPoint { y: v, ..*a } }
    };
    let boundary = parallel_map(&pairs, threads, locate);
    Ok(RoaMap { x: xs, y: ys, outcome, boundary })
}

/// `f` over `items` on up to `threads` scoped threads, in order.
fn parallel_map<T: Sync, R: Send + Clone + Default>(
    items: &[T],
    threads: usize,
    f: impl Fn(&T) -> R + Sync,
) -> Vec<R> {
    let mut out = vec![R::default(); items.len()];
    if items.is_empty() {
        return out;
    }
    let chunk = items.len().div_ceil(threads.clamp(1, 64));
    std::thread::scope(|scope| {
        for (slots, part) in out.chunks_mut(chunk).zip(items.chunks(chunk)) {
            let f = &f;
            scope.spawn(move || {
                for (slot, item) in slots.iter_mut().zip(part) {
                    *slot = f(item);
                }
            });
        }
    });
    out
}

impl Default for BoundaryPoint {
    fn default() -> Self {
        Self { x: f64::NAN, y: f64::NAN, along_x: true }
    }
}
