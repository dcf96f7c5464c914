//! A region-of-attraction map's job as text, and what a worker does with it: the page's map
//! hands its cells to web workers in batches ([`crate::lab::Remote`]), each worker runs them
//! with [`run_job`] (through `lagrange_lab_map_cells` in wasm) and sends back outcomes and
//! digests, the same bits as the page's own code. This module and the ones below it are all
//! the workers' module has (the library without its `app` feature).

use std::cell::RefCell;

use crate::dynamics::Setup;
use crate::dynamics::roa::{Axis, CellEnd, Outcome, RoaProgress, RoaSpec, Tolerance};

/// A batch's cells, how each ended, or why the batch failed.
pub type Batch = std::result::Result<Vec<CellEnd>, String>;

/// Four words per cell, what a worker sends back: `[cell, outcome | beyond << 8, digest low,
/// digest high]` (see [`Outcome::code`]; `beyond` is [`CellEnd::beyond`]).
pub fn cells_to_words(cells: &[CellEnd]) -> Vec<u32> {
    cells
        .iter()
        .flat_map(|end| {
            let code = end.outcome.code() | (u32::from(end.beyond) << 8);
            [end.cell as u32, code, end.digest as u32, (end.digest >> 32) as u32]
        })
        .collect()
}

/// [`cells_to_words`] read back; `None` where a word is not one it writes.
pub fn cells_from_words(words: &[u32]) -> Option<Vec<CellEnd>> {
    if !words.len().is_multiple_of(4) {
        return None;
    }
    words
        .chunks_exact(4)
        .map(|w| {
            let beyond = match w[1] >> 8 {
                0 => false,
                1 => true,
                _ => return None,
            };
            Some(CellEnd {
                cell: w[0] as usize,
                outcome: Outcome::from_code(w[1] & 0xff)?,
                beyond,
                digest: u64::from(w[2]) | (u64::from(w[3]) << 32),
            })
        })
        .collect()
}

/// A map's job as text for a remote worker: the setup (a scenario), the map's axes, horizon
/// and tolerance, and the start of the other states (public order).
pub fn job_text(setup: &Setup, spec: &RoaSpec, base: &[f64]) -> String {
    let scenario = crate::scenario::Scenario {
        setup: setup.clone(),
        camera: None,
        time: Default::default(),
        map: None,
        view: Default::default(),
    };
    let axis = |a: &Axis| serde_json::json!({ "state": a.state, "min": a.min, "max": a.max, "n": a.n });
    serde_json::json!({
        "scenario": scenario.to_toml(),
        "x": axis(&spec.x),
        "y": axis(&spec.y),
        "horizon": spec.horizon,
        "tol": spec.tol.0,
        "base": base,
    })
    .to_string()
}

thread_local! {
    /// The job a worker ran last, built once for all its batches.
    static LAST_JOB: RefCell<Option<(String, RoaProgress)>> = const { RefCell::new(None) };
}

/// Runs `cells` of the job [`job_text`] wrote (what a web worker does with a batch).
pub fn run_job(job: &str, cells: &[usize]) -> Batch {
    LAST_JOB.with(|last| {
        let mut last = last.borrow_mut();
        if last.as_ref().is_none_or(|(text, _)| text != job) {
            *last = Some((job.to_string(), read_job(job)?));
        }
        let (_, progress) = last.as_ref().ok_or("no job")?;
        Ok(progress.run_cells(cells, 0))
    })
}

fn read_job(job: &str) -> std::result::Result<RoaProgress, String> {
    let v: serde_json::Value = serde_json::from_str(job).map_err(|e| format!("map job: {e}"))?;
    let bad = || "map job: malformed".to_string();
    let scenario = crate::scenario::Scenario::from_toml(v["scenario"].as_str().ok_or_else(bad)?)
        .map_err(|e| e.to_string())?;
    let axis = |a: &serde_json::Value| -> std::result::Result<Axis, String> {
        Ok(Axis {
            state: a["state"].as_u64().ok_or_else(bad)? as usize,
            min: a["min"].as_f64().ok_or_else(bad)?,
            max: a["max"].as_f64().ok_or_else(bad)?,
            n: a["n"].as_u64().ok_or_else(bad)? as usize,
        })
    };
    let tol = v["tol"].as_array().ok_or_else(bad)?.iter().map(serde_json::Value::as_f64).collect();
    let base: Vec<f64> = v["base"]
        .as_array()
        .ok_or_else(bad)?
        .iter()
        .map(|b| b.as_f64().ok_or_else(bad))
        .collect::<Result<_, _>>()?;
    let spec = RoaSpec {
        x: axis(&v["x"])?,
        y: axis(&v["y"])?,
        horizon: v["horizon"].as_f64().ok_or_else(bad)?,
        tol: Tolerance(tol),
    };
    RoaProgress::new(&scenario.setup, spec, base).map_err(|e| e.to_string())
}

/// Runs a batch of a region-of-attraction map's cells (what `web/map-worker.js` calls): four
/// words per cell ([`cells_to_words`]).
#[cfg(target_arch = "wasm32")]
#[wasm_bindgen::prelude::wasm_bindgen]
pub fn lagrange_lab_map_cells(
    job: &str,
    cells: &[u32],
) -> std::result::Result<Vec<u32>, wasm_bindgen::JsValue> {
    let cells: Vec<usize> = cells.iter().map(|&c| c as usize).collect();
    let results = run_job(job, &cells).map_err(|e| wasm_bindgen::JsValue::from_str(&e))?;
    Ok(cells_to_words(&results))
}

/// Runs a small map of the robot's (2 x 2 cells, saturated LQR) and forgets it: a worker does it
/// once at its start, because the engine compiles a module's hot code fully only after it has
/// run a while, and a call under way keeps the code it began with (without this, the page's
/// first map ran twice as long).
#[cfg(target_arch = "wasm32")]
#[wasm_bindgen::prelude::wasm_bindgen]
pub fn lagrange_lab_warm_up() {
    let mut setup = Setup::new(crate::dynamics::SystemKind::Robot);
    setup.control.mode = crate::dynamics::ControlMode::Lqr;
    setup.control.u_max = Some(5.0);
    let axis = |state, span: f64| Axis { state, min: -span, max: span, n: 2 };
    let spec = RoaSpec {
        x: axis(1, 0.6),
        y: axis(3, 3.0),
        horizon: 10.0,
        tol: Tolerance(vec![None, Some(0.01), None, Some(0.01)]),
    };
    if let Ok(progress) = RoaProgress::new(&setup, spec, vec![0.0; 4]) {
        progress.run_cells(&[0, 1, 2, 3], 0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_go_to_words_and_back_exactly() {
        let cells: Vec<CellEnd> = [Outcome::Recovered, Outcome::Fell, Outcome::NotSettled]
            .into_iter()
            .enumerate()
            .flat_map(|(k, outcome)| {
                [false, true].map(|beyond| CellEnd {
                    cell: 4095 - k,
                    outcome,
                    beyond,
                    digest: 0xfedc_ba98_7654_3210 ^ (k as u64) << 40,
                })
            })
            .collect();
        assert_eq!(cells_from_words(&cells_to_words(&cells)), Some(cells));
        // Words it does not write are refused, not read as something else.
        assert_eq!(cells_from_words(&[0, 3, 0, 0]), None);
        assert_eq!(cells_from_words(&[0, 2 << 8, 0, 0]), None);
        assert_eq!(cells_from_words(&[0, 0, 0]), None);
    }
}
