//! Sliders built from a system's declarations: label, unit, range, log scale, reset.

use egui::{Id, Rect, Response, Slider, Ui};

use crate::dynamics::Quantity;
use crate::dynamics::spec::{fmt_num, fmt_short};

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
                .custom_formatter(|v, _| fmt_short(v, 6))
                .text(label(q)),
        );
        let response = response.on_hover_text(format!("{} — allowed {}", q.description, q.range_text()));
        track(ui, &label(q), &response);
        changed |= response.changed();
        if let Some(default) = reset_to {
            let at_default = (*value - default).abs() <= 1e-12 * default.abs().max(1e-300);
            if ui
                .add_enabled(!at_default, egui::Button::new("reset").small())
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
    let response = ui.add(
        Slider::new(value, lo..=hi)
            .logarithmic(true)
            .smallest_positive(lo)
            .custom_formatter(|v, _| fmt_short(v, 6))
            .text(text),
    );
    track(ui, text, &response);
    response.changed()
}

/// A button whose position the test hook reports.
pub fn button(ui: &mut Ui, text: &str) -> Response {
    let response = ui.button(text);
    track(ui, text, &response);
    response
}

/// Where labelled widgets were drawn this frame, for the page's test hook (tests drive the real
/// UI with the mouse and need to know where a slider is).
#[derive(Clone, Debug, Default)]
pub struct WidgetRects(pub Vec<(String, Rect)>);

fn rects_id() -> Id {
    Id::unique("lagrange-lab widget rects")
}

/// Forgets last frame's rectangles.
pub fn clear_rects(ctx: &egui::Context) {
    ctx.data_mut(|d| d.insert_temp(rects_id(), WidgetRects::default()));
}

/// Records where the widget labelled `label` is.
pub fn track(ui: &Ui, label: &str, response: &Response) {
    let rect = response.rect;
    ui.ctx()
        .data_mut(|d| d.get_temp_mut_or_default::<WidgetRects>(rects_id()).0.push((label.to_string(), rect)));
}

/// The rectangles recorded this frame.
pub fn rects(ctx: &egui::Context) -> WidgetRects {
    ctx.data(|d| d.get_temp::<WidgetRects>(rects_id())).unwrap_or_default()
}
