//! Sliders built from a system's declarations: label, unit, range, log scale, reset.

use egui::{Response, Slider, Ui};

use crate::dynamics::Quantity;
use crate::dynamics::spec::fmt_num;

/// The label every declared slider gets: `name [unit]`. UI tests find sliders by it.
pub fn label(q: &Quantity) -> String {
    if q.unit.is_empty() { q.name.to_string() } else { format!("{} [{}]", q.name, q.unit) }
}

/// A slider for a declared quantity over `range`, with a reset button when `reset_to` is given.
/// Returns whether the value changed (by drag, typing or reset).
pub fn quantity_slider(
    ui: &mut Ui,
    q: &Quantity,
    value: &mut f64,
    range: (f64, f64),
    logarithmic: bool,
    reset_to: Option<f64>,
) -> bool {
    let mut changed = false;
    ui.horizontal(|ui| {
        if !q.choices.is_empty() {
            ui.label(label(q));
            for (v, name) in q.choices {
                if ui.radio((*value - v).abs() < 1e-9, *name).clicked() {
                    *value = *v;
                    changed = true;
                }
            }
            return;
        }
        let (lo, hi) = (range.0.min(*value), range.1.max(*value));
        let response: Response = ui.add(
            Slider::new(value, lo..=hi)
                .logarithmic(logarithmic)
                .smallest_positive(lo.max(f64::MIN_POSITIVE))
                .max_decimals(6)
                .custom_formatter(|v, _| fmt_num(v))
                .text(label(q)),
        );
        let response = response.on_hover_text(format!("{} — allowed {}", q.description, q.range_text()));
        changed |= response.changed();
        if let Some(default) = reset_to {
            let at_default = (*value - default).abs() <= 1e-12 * default.abs().max(1e-300);
            if ui
                .add_enabled(!at_default, egui::Button::new("↺").small())
                .on_hover_text(format!("reset to {}", fmt_num(default)))
                .clicked()
            {
                *value = default;
                changed = true;
            }
        }
    });
    changed
}

/// A slider for a weight or tolerance spanning decades.
pub fn log_slider(ui: &mut Ui, text: &str, value: &mut f64, lo: f64, hi: f64) -> bool {
    ui.add(
        Slider::new(value, lo..=hi)
            .logarithmic(true)
            .smallest_positive(lo)
            .custom_formatter(|v, _| fmt_num(v))
            .text(text),
    )
    .changed()
}
