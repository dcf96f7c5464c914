//! Parameter and initial-state sweeps: many independent simulations of one setup, split over
//! threads. Used for basin-of-attraction maps (which starts does a controller catch?).

use super::error::Result;
use super::model::EventKind;
use super::setup::Setup;
use super::sim::Simulation;

/// What became of one start.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Outcome {
    /// Final public state values of the two swept coordinates.
    pub final_a: f64,
    pub final_b: f64,
    /// Largest absolute excursion of coordinate `a` along the way.
    pub max_abs_a: f64,
    /// Whether a `fell` event happened.
    pub fell: bool,
    /// Whether the run diverged (stopped early).
    pub diverged: bool,
}

/// A grid over two state coordinates (by index), each `n` values from `lo` to `hi`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grid {
    pub a: usize,
    pub a_range: (f64, f64),
    pub b: usize,
    pub b_range: (f64, f64),
    pub n: usize,
}

impl Grid {
    /// Value of the coordinate at grid index `i` of `n` over `range`.
    pub fn value(range: (f64, f64), i: usize, n: usize) -> f64 {
        if n <= 1 { range.0 } else { range.0 + (range.1 - range.0) * i as f64 / (n - 1) as f64 }
    }
}

/// Runs `setup` from every grid start for `t_end` seconds, on `threads` threads. Row-major
/// result: index `i_b * n + i_a`.
pub fn sweep(setup: &Setup, grid: Grid, t_end: f64, threads: usize) -> Result<Vec<Outcome>> {
    // Build once to validate and design the controller; each start clones this.
    let template = setup.build()?;
    let x0 = template.state();
    let n = grid.n;
    let mut out =
        vec![Outcome { final_a: 0.0, final_b: 0.0, max_abs_a: 0.0, fell: false, diverged: false }; n * n];
    let threads = threads.clamp(1, 64);
    let chunk = (n * n).div_ceil(threads);
    std::thread::scope(|scope| {
        for (c, slots) in out.chunks_mut(chunk).enumerate() {
            let template = &template;
            let x0 = &x0;
            scope.spawn(move || {
                for (k, slot) in slots.iter_mut().enumerate() {
                    let index = c * chunk + k;
                    let (i_a, i_b) = (index % n, index / n);
                    let mut x = x0.clone();
                    x[grid.a] = Grid::value(grid.a_range, i_a, n);
                    x[grid.b] = Grid::value(grid.b_range, i_b, n);
                    *slot = run_one(template.as_ref(), &x, grid, t_end);
                }
            });
        }
    });
    Ok(out)
}

fn run_one(template: &dyn Simulation, x: &[f64], grid: Grid, t_end: f64) -> Outcome {
    let mut sim = template.restarted_at(x);
    let mut max_abs_a: f64 = 0.0;
    let mut diverged = false;
    // Check the excursion ten times a second; the state in between is not needed.
    let checks = (t_end * 10.0).ceil().max(1.0) as usize;
    for k in 1..=checks {
        if sim.advance_to(t_end * k as f64 / checks as f64).is_err() {
            diverged = true;
            break;
        }
        max_abs_a = max_abs_a.max(sim.state()[grid.a].abs());
    }
    let x = sim.state();
    Outcome {
        final_a: x[grid.a],
        final_b: x[grid.b],
        max_abs_a,
        fell: sim.events().iter().any(|e| e.kind == EventKind::Fell),
        diverged,
    }
}
