//! One named, unit-carrying quantity of a system (a state, an input, a parameter or a setpoint)
//! and the interval of values it allows.

use std::fmt;

use super::format::fmt_num;

/// The smallest positive constant, relative to the largest its range allows.
pub const POSITIVE_FLOOR: f64 = 1e-12;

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

    /// `[max * 1e-12, max]`, the usual range of a positive physical constant.
    ///
    /// The floor is not physics but arithmetic: twelve orders of magnitude below the largest
    /// value a constant is a numerical zero, whose squares and products underflow (a pendulum
    /// string of 1e-300 m puts its bob at 0/0), so such values are refused by name rather than
    /// turning the run into NaN.
    pub const fn positive(max: f64) -> Self {
        Self { min: max * POSITIVE_FLOOR, max, min_inclusive: true, max_inclusive: true }
    }

    /// Whether this is a [`Range::positive`] range.
    pub fn is_positive(&self) -> bool {
        self.min_inclusive && self.max_inclusive && self.min > 0.0 && self.min == self.max * POSITIVE_FLOOR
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

    /// Whether the quantity is a positive physical constant ([`Range::positive`]), whose
    /// slider is logarithmic.
    pub fn is_positive_constant(&self) -> bool {
        self.range.is_positive()
    }

    /// The range a slider spans. Positive constants: three decades either side of the default,
    /// within the valid range (logarithmic). Everything else: the valid range, narrowed to ten
    /// times the default (or ±10) where it is very wide.
    pub fn slider_range(&self) -> (f64, f64) {
        let d = self.default.abs();
        if self.is_positive_constant() && d > 0.0 {
            (d * 1e-3, self.range.max.min(d * 1e3))
        } else {
            self.level_slider_range()
        }
    }

    /// The range a linear slider of a level spans (a setpoint: a height to hover at is not a
    /// constant to scale by decades): the valid range, narrowed to ten times the default (or
    /// ±10) where it is very wide.
    pub fn level_slider_range(&self) -> (f64, f64) {
        let Range { min, max, .. } = self.range;
        let d = self.default.abs();
        let span = if d > 0.0 { 10.0 * d } else { 10.0 };
        (self.range.clamp(min.max(-span)), self.range.clamp(max.min(span)))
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
