//! A recorded trajectory as a table, the one format both the CLI (`simulate --format csv|json`)
//! and the app's "Export" write: a column per quantity with its unit, a row per sample, and the
//! events. Numbers are written in Rust's shortest round-trip form, so reading them back gives
//! the same `f64`s.

use std::fmt::Write as _;

use super::model::Event;
use super::spec::SystemSpec;

/// One column: a name as the rest of the project spells it, and its SI unit (`""` for none).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Column {
    pub name: &'static str,
    pub unit: &'static str,
    /// `""` for the quantity itself, `"_measured"` for what the controller's sensor read,
    /// `"_estimate"` for the observer's estimate of it.
    pub suffix: &'static str,
}

impl Column {
    const fn new(name: &'static str, unit: &'static str) -> Self {
        Self { name, unit, suffix: "" }
    }

    /// The name with its suffix: `theta2`, `theta2_measured`.
    pub fn full_name(&self) -> String {
        format!("{}{}", self.name, self.suffix)
    }

    /// `"theta1 [rad]"`, or the bare name where there is no unit.
    pub fn header(&self) -> String {
        if self.unit.is_empty() { self.full_name() } else { format!("{} [{}]", self.full_name(), self.unit) }
    }
}

/// What a sampled loop adds to a sample: the controller's measurement and the observer's
/// estimate (public states; NaN where not measured).
#[derive(Clone, Copy, Debug, Default)]
pub struct Sensed<'a> {
    pub measurement: Option<&'a [f64]>,
    pub estimate: Option<&'a [f64]>,
}

/// The energy columns: mechanical energy and the inputs' work since the start.
pub const ENERGY_COLUMNS: [Column; 2] = [Column::new("T+V", "J"), Column::new("W_in", "J")];

/// Samples of one run: time, the public state, the inputs and (optionally) the energy.
#[derive(Clone, Debug)]
pub struct Table {
    pub system: &'static str,
    pub columns: Vec<Column>,
    pub rows: Vec<Vec<f64>>,
    /// Mode switches, in time order; the CSV puts each in the row of the first sample at or
    /// after it.
    pub events: Vec<Event>,
    /// The measured states with columns after the others (see [`Table::with_sensing`]).
    measured: Vec<usize>,
    /// Whether the estimate's columns follow.
    estimate: bool,
}

impl Table {
    /// An empty table with the columns `t`, the states, the inputs and, with `energy`, the
    /// [`ENERGY_COLUMNS`].
    pub fn new(spec: &SystemSpec, energy: bool) -> Self {
        let mut columns = vec![Column::new("t", "s")];
        columns.extend(spec.states.iter().chain(spec.inputs).map(|q| Column::new(q.name, q.unit)));
        if energy {
            columns.extend(ENERGY_COLUMNS);
        }
        Self {
            system: spec.name,
            columns,
            rows: Vec::new(),
            events: Vec::new(),
            measured: Vec::new(),
            estimate: false,
        }
    }

    /// Adds a `NAME_measured` column per measured state and, with `estimate`, a
    /// `NAME_estimate` column per state, after the others (for a sampled loop).
    pub fn with_sensing(mut self, spec: &SystemSpec, measured: &[usize], estimate: bool) -> Self {
        for &i in measured {
            let q = &spec.states[i];
            self.columns.push(Column { name: q.name, unit: q.unit, suffix: "_measured" });
        }
        if estimate {
            self.columns.extend(spec.states.iter().map(|q| Column {
                name: q.name,
                unit: q.unit,
                suffix: "_estimate",
            }));
        }
        self.measured = measured.to_vec();
        self.estimate = estimate;
        self
    }

    /// Whether the table has the energy columns.
    pub fn has_energy(&self) -> bool {
        self.columns.iter().any(|c| c.name == ENERGY_COLUMNS[0].name)
    }

    /// Adds a sample: `t`, the state and the inputs, and `energy` (`[T + V, W_in]`) where the
    /// table has those columns (ignored otherwise).
    pub fn push(&mut self, t: f64, x: &[f64], u: &[f64], energy: [f64; 2]) {
        self.push_sensed(t, x, u, energy, Sensed::default());
    }

    /// [`Table::push`] with what the sampled loop sensed, where the table has those columns
    /// (NaN where a sample lacks them).
    pub fn push_sensed(&mut self, t: f64, x: &[f64], u: &[f64], energy: [f64; 2], sensed: Sensed<'_>) {
        let mut row = Vec::with_capacity(self.columns.len());
        row.push(t);
        row.extend_from_slice(x);
        row.extend_from_slice(u);
        if self.has_energy() {
            row.extend(energy);
        }
        for &i in &self.measured {
            row.push(sensed.measurement.and_then(|m| m.get(i).copied()).unwrap_or(f64::NAN));
        }
        if self.estimate {
            for i in 0..x.len() {
                row.push(sensed.estimate.and_then(|e| e.get(i).copied()).unwrap_or(f64::NAN));
            }
        }
        debug_assert_eq!(row.len(), self.columns.len(), "a row of {} for {:?}", row.len(), self.columns);
        self.rows.push(row);
    }

    /// CSV: a header of `name [unit]`, then one line per sample; the last column, `events`,
    /// names the events since the previous sample (`fell body`, several joined by `; `).
    pub fn to_csv(&self) -> String {
        let mut out = String::new();
        let headers: Vec<String> = self.columns.iter().map(Column::header).collect();
        let _ = writeln!(out, "{},events", headers.join(","));
        let mut next_event = 0;
        for row in &self.rows {
            let t = row.first().copied().unwrap_or(f64::NAN);
            let mut line = row.iter().map(f64::to_string).collect::<Vec<_>>().join(",");
            let mut names = Vec::new();
            while let Some(e) = self.events.get(next_event).filter(|e| e.t <= t) {
                names.push(format!("{} {}", e.kind.as_str(), e.detail));
                next_event += 1;
            }
            let _ = write!(line, ",{}", names.join("; "));
            let _ = writeln!(out, "{line}");
        }
        out
    }

    /// JSON: `{"system", "columns": [{"name", "unit"}], "rows": [[...]], "events": [...]}`.
    pub fn to_json(&self) -> serde_json::Value {
        let columns: Vec<serde_json::Value> = self
            .columns
            .iter()
            .map(|c| serde_json::json!({ "name": c.full_name(), "unit": c.unit }))
            .collect();
        let events: Vec<serde_json::Value> = self
            .events
            .iter()
            .map(|e| {
                serde_json::json!({
                    "t": e.t, "kind": e.kind.as_str(), "detail": e.detail, "energy_change": e.energy_change,
                })
            })
            .collect();
        serde_json::json!({ "system": self.system, "columns": columns, "rows": self.rows, "events": events })
    }
}
