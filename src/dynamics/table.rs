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
}

impl Column {
    /// `"theta1 [rad]"`, or the bare name where there is no unit.
    pub fn header(&self) -> String {
        if self.unit.is_empty() { self.name.to_string() } else { format!("{} [{}]", self.name, self.unit) }
    }
}

/// The energy columns: mechanical energy and the inputs' work since the start.
pub const ENERGY_COLUMNS: [Column; 2] =
    [Column { name: "T+V", unit: "J" }, Column { name: "W_in", unit: "J" }];

/// Samples of one run: time, the public state, the inputs and (optionally) the energy.
#[derive(Clone, Debug)]
pub struct Table {
    pub system: &'static str,
    pub columns: Vec<Column>,
    pub rows: Vec<Vec<f64>>,
    /// Mode switches, in time order; the CSV puts each in the row of the first sample at or
    /// after it.
    pub events: Vec<Event>,
}

impl Table {
    /// An empty table with the columns `t`, the states, the inputs and, with `energy`, the
    /// [`ENERGY_COLUMNS`].
    pub fn new(spec: &SystemSpec, energy: bool) -> Self {
        let mut columns = vec![Column { name: "t", unit: "s" }];
        columns.extend(spec.states.iter().chain(spec.inputs).map(|q| Column { name: q.name, unit: q.unit }));
        if energy {
            columns.extend(ENERGY_COLUMNS);
        }
        Self { system: spec.name, columns, rows: Vec::new(), events: Vec::new() }
    }

    /// Whether the table has the energy columns.
    pub fn has_energy(&self) -> bool {
        self.columns.ends_with(&ENERGY_COLUMNS)
    }

    /// Adds a sample: `t`, the state and the inputs, and `energy` (`[T + V, W_in]`) where the
    /// table has those columns (ignored otherwise).
    pub fn push(&mut self, t: f64, x: &[f64], u: &[f64], energy: [f64; 2]) {
        let mut row = Vec::with_capacity(self.columns.len());
        row.push(t);
        row.extend_from_slice(x);
        row.extend_from_slice(u);
        if self.has_energy() {
            row.extend(energy);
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
        let columns: Vec<serde_json::Value> =
            self.columns.iter().map(|c| serde_json::json!({ "name": c.name, "unit": c.unit })).collect();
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
