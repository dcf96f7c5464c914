//! Declarations: what a system has (states, inputs, parameters, setpoints), with names, units,
//! defaults and valid ranges. CLI flags, JSON keys, scenario keys, UI sliders and error messages
//! are all built from these lists; nothing downstream spells a name out again.

use std::fmt;

use serde::Serialize;

/// A closed, open or half-open interval of allowed values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Range {
    pub min: f64,
    pub max: f64,
    pub min_inclusive: bool,
    pub max_inclusive: bool,
}

impl Range {
    /// `[min, max]`
    pub const fn closed(min: f64, max: f64) -> Self {
        Self { min, max, min_inclusive: true, max_inclusive: true }
    }

    /// `(min, max]`, the usual range of a positive physical constant.
    pub const fn positive(max: f64) -> Self {
        Self { min: 0.0, max, min_inclusive: false, max_inclusive: true }
    }

    /// Any finite number.
    pub const fn any() -> Self {
        Self::closed(-1e12, 1e12)
    }

    pub fn contains(&self, v: f64) -> bool {
        let above = if self.min_inclusive { v >= self.min } else { v > self.min };
        let below = if self.max_inclusive { v <= self.max } else { v < self.max };
        above && below
    }

    /// Clamps into the range; an open end is approached but not reached.
    pub fn clamp(&self, v: f64) -> f64 {
        let lo = if self.min_inclusive { self.min } else { next_up(self.min) };
        let hi = if self.max_inclusive { self.max } else { next_down(self.max) };
        v.clamp(lo, hi)
    }
}

fn next_up(v: f64) -> f64 {
    // The smallest step that makes an open bound strictly satisfied, scaled so it is not lost.
    if v == 0.0 { f64::MIN_POSITIVE } else { v + v.abs() * 1e-15 }
}

fn next_down(v: f64) -> f64 {
    if v == 0.0 { -f64::MIN_POSITIVE } else { v - v.abs() * 1e-15 }
}

impl fmt::Display for Range {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}{}, {}{}",
            if self.min_inclusive { '[' } else { '(' },
            fmt_num(self.min),
            fmt_num(self.max),
            if self.max_inclusive { ']' } else { ')' }
        )
    }
}

/// Formats a number the short way a person writes it: `100`, `0.5`, `2e-5`.
pub fn fmt_num(v: f64) -> String {
    if v.is_nan() {
        return "NaN".into();
    }
    if v.is_infinite() {
        return if v > 0.0 { "inf".into() } else { "-inf".into() };
    }
    let a = v.abs();
    if a != 0.0 && !(1e-3..1e6).contains(&a) { format!("{v:e}") } else { format!("{v}") }
}

/// Formats a number for display with at most `digits` significant digits (`0.4905` for
/// 0.49050000000000005); the value itself is not changed.
pub fn fmt_short(v: f64, digits: usize) -> String {
    if !v.is_finite() || v == 0.0 {
        return fmt_num(v);
    }
    let magnitude = libm::floor(libm::log10(v.abs())) as i32;
    let decimals = (digits as i32 - 1 - magnitude).max(0) as usize;
    if !(-4..6).contains(&magnitude) {
        let text = format!("{v:.*e}", digits.saturating_sub(1));
        // Trim trailing zeros of the mantissa: 2.00000e-5 -> 2e-5.
        return match text.split_once('e') {
            Some((m, e)) if m.contains('.') => {
                format!("{}e{e}", m.trim_end_matches('0').trim_end_matches('.'))
            }
            _ => text,
        };
    }
    let text = format!("{v:.decimals$}");
    if text.contains('.') { text.trim_end_matches('0').trim_end_matches('.').to_string() } else { text }
}

/// One named, unit-carrying quantity of a system: a state, an input, a parameter or a setpoint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quantity {
    /// The public name, used verbatim by the CLI, scenario files, JSON and the UI.
    pub name: &'static str,
    /// SI unit, as printed (`"kg m^2"`, `"rad/s"`, `""` for none).
    pub unit: &'static str,
    /// Default value with the default parameters.
    pub default: f64,
    /// Allowed values.
    pub range: Range,
    /// One line for tooltips and `systems --format text`.
    pub description: &'static str,
    /// Where only a few values make sense (an equilibrium branch): the values and their names.
    pub choices: &'static [(f64, &'static str)],
}

impl Quantity {
    pub const fn new(
        name: &'static str,
        unit: &'static str,
        default: f64,
        range: Range,
        description: &'static str,
    ) -> Self {
        Self { name, unit, default, range, description, choices: &[] }
    }

    /// The same quantity restricted to named values.
    pub const fn with_choices(self, choices: &'static [(f64, &'static str)]) -> Self {
        Self { choices, ..self }
    }

    /// The range with its unit, as error messages and tooltips print it: `(0, 100] kg`.
    pub fn range_text(&self) -> String {
        if self.unit.is_empty() { self.range.to_string() } else { format!("{} {}", self.range, self.unit) }
    }

    /// Whether the quantity is a positive physical constant (an open lower bound at 0), whose
    /// slider is logarithmic.
    pub fn is_positive_constant(&self) -> bool {
        self.range.min == 0.0 && !self.range.min_inclusive
    }

    /// The range a slider spans. Positive constants: three decades either side of the default,
    /// within the valid range (logarithmic). Everything else: the valid range, narrowed to ten
    /// times the default (or ±10) where it is very wide.
    pub fn slider_range(&self) -> (f64, f64) {
        let Range { min, max, .. } = self.range;
        let d = self.default.abs();
        if self.is_positive_constant() && d > 0.0 {
            (d * 1e-3, max.min(d * 1e3))
        } else {
            let span = if d > 0.0 { 10.0 * d } else { 10.0 };
            (self.range.clamp(min.max(-span)), self.range.clamp(max.min(span)))
        }
    }
}

/// The kind of a declared quantity, for messages (`parameter 'm' of 'drone' ...`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QuantityKind {
    State,
    Input,
    Parameter,
    Setpoint,
}

impl QuantityKind {
    pub fn noun(self) -> &'static str {
        match self {
            Self::State => "state",
            Self::Input => "input",
            Self::Parameter => "parameter",
            Self::Setpoint => "setpoint",
        }
    }
}

/// The declaration of one system.
#[derive(Debug)]
pub struct SystemSpec {
    /// Public name: `pulleys`, `pendulum`, `drone`, `robot`.
    pub name: &'static str,
    /// One line.
    pub description: &'static str,
    /// State variables, in state order. `default` is the documented default initial state for
    /// the default parameters (some depend on the parameters, see `Model::default_state`).
    pub states: &'static [Quantity],
    /// Inputs, in input order; `range` is what `--input` and the sliders accept.
    pub inputs: &'static [Quantity],
    /// Physical parameters, in the order the model reads them.
    pub parameters: &'static [Quantity],
    /// Free coordinates that pick one equilibrium of a family (pulleys `x`, drone `x_m`,
    /// robot `theta1`).
    pub setpoints: &'static [Quantity],
    /// Default fixed step of RK4 [s].
    pub default_dt: f64,
    /// Default LQR weights, in state and input order.
    pub default_q: &'static [f64],
    pub default_r: &'static [f64],
}

impl SystemSpec {
    pub fn list(&self, kind: QuantityKind) -> &'static [Quantity] {
        match kind {
            QuantityKind::State => self.states,
            QuantityKind::Input => self.inputs,
            QuantityKind::Parameter => self.parameters,
            QuantityKind::Setpoint => self.setpoints,
        }
    }

    pub fn index(&self, kind: QuantityKind, name: &str) -> Option<usize> {
        self.list(kind).iter().position(|q| q.name == name)
    }

    pub fn names(&self, kind: QuantityKind) -> Vec<&'static str> {
        self.list(kind).iter().map(|q| q.name).collect()
    }

    pub fn default_params(&self) -> Vec<f64> {
        self.parameters.iter().map(|q| q.default).collect()
    }
}

/// `systems --format json`: the declaration itself.
#[derive(Serialize)]
pub struct SpecJson {
    pub name: &'static str,
    pub description: &'static str,
    pub states: Vec<StateJson>,
    pub inputs: Vec<InputJson>,
    pub parameters: Vec<ParamJson>,
    pub setpoints: Vec<ParamJson>,
}

#[derive(Serialize)]
pub struct StateJson {
    pub name: &'static str,
    pub unit: &'static str,
    pub default: f64,
}

#[derive(Serialize)]
pub struct InputJson {
    pub name: &'static str,
    pub unit: &'static str,
    pub min: f64,
    pub max: f64,
}

#[derive(Serialize)]
pub struct ParamJson {
    pub name: &'static str,
    pub unit: &'static str,
    pub default: f64,
    pub min: f64,
    pub max: f64,
    pub description: &'static str,
}

impl SpecJson {
    pub fn new(spec: &SystemSpec, default_state: &[f64]) -> Self {
        let param = |q: &Quantity| ParamJson {
            name: q.name,
            unit: q.unit,
            default: q.default,
            min: q.range.min,
            max: q.range.max,
            description: q.description,
        };
        Self {
            name: spec.name,
            description: spec.description,
            states: spec
                .states
                .iter()
                .zip(default_state)
                .map(|(q, &d)| StateJson { name: q.name, unit: q.unit, default: d })
                .collect(),
            inputs: spec
                .inputs
                .iter()
                .map(|q| InputJson { name: q.name, unit: q.unit, min: q.range.min, max: q.range.max })
                .collect(),
            parameters: spec.parameters.iter().map(param).collect(),
            setpoints: spec.setpoints.iter().map(param).collect(),
        }
    }
}
