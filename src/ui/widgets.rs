//! Sliders built from a system's declarations: label, unit, range, log scale, reset, and a
//! text box whose typed value is applied when it is committed (Enter, or the box losing focus),
//! not keystroke by keystroke, and only if the core's check accepts it; otherwise the reason is
//! shown under the slider and the last good value stays.

use egui::{Id, Key, Rect, Response, Slider, TextEdit, Ui};

use super::style::ERROR_COLOR;
use crate::dynamics::Quantity;
use crate::dynamics::error::parse_number;
use crate::dynamics::format::{fmt_num, fmt_short};

/// The label every declared slider gets: `name [unit]`. UI tests find sliders by it.
pub fn label(q: &Quantity) -> String {
    if q.unit.is_empty() { q.name.to_string() } else { format!("{} [{}]", q.name, q.unit) }
}

/// The check a typed value must pass: the core's own, so the message is the core's.
pub type Check<'a> = &'a dyn Fn(f64) -> Result<(), String>;

/// A slider for a declared quantity over `range`, with a reset button when `reset_to` is given.
/// Returns whether the value changed (by drag, a committed typed value, or reset).
pub fn quantity_slider(
    ui: &mut Ui,
    q: &Quantity,
    value: &mut f64,
    range: (f64, f64),
    logarithmic: bool,
    reset_to: Option<f64>,
    check: Check<'_>,
) -> bool {
    if !q.choices.is_empty() {
        let mut changed = false;
        ui.horizontal(|ui| {
            ui.label(label(q));
            for (v, name) in q.choices {
                if ui.radio((*value - v).abs() < 1e-9, *name).clicked() {
                    *value = *v;
                    changed = true;
                }
            }
        });
        return changed;
    }
    let hover = format!("{} — allowed {}", q.description, q.range_text());
    number_slider(ui, &label(q), value, range, logarithmic, reset_to, Some(&hover), check)
}

/// A slider for a weight, a tolerance or a step spanning decades (logarithmic).
pub fn log_slider(ui: &mut Ui, text: &str, value: &mut f64, lo: f64, hi: f64, check: Check<'_>) -> bool {
    number_slider(ui, text, value, (lo, hi), true, None, None, check)
}

/// A slider with its value box, a reset and a line for the reason a typed value was refused.
#[allow(clippy::too_many_arguments)]
pub fn number_slider(
    ui: &mut Ui,
    text: &str,
    value: &mut f64,
    range: (f64, f64),
    logarithmic: bool,
    reset_to: Option<f64>,
    hover: Option<&str>,
    check: Check<'_>,
) -> bool {
    number_slider_boxed(ui, text, value, range, logarithmic, reset_to, hover, check, VALUE_BOX)
}

/// The width of a value box [points]: six digits, a sign and an exponent.
pub const VALUE_BOX: f32 = 68.0;

/// [`number_slider`] with a value box `box_width` points wide (the top bar's speed takes a
/// short one: its values have at most four characters).
#[allow(clippy::too_many_arguments)]
pub fn number_slider_boxed(
    ui: &mut Ui,
    text: &str,
    value: &mut f64,
    range: (f64, f64),
    logarithmic: bool,
    reset_to: Option<f64>,
    hover: Option<&str>,
    check: Check<'_>,
    box_width: f32,
) -> bool {
    let id = ui.scope_id().with(("number slider", text));
    let mut changed = false;
    let in_row = ui.layout().is_horizontal();
    let row = ui.horizontal(|ui| {
        // The value box first, so the boxes of a column of sliders line up.
        changed |= typed_value_shown(ui, id, value, text, check, &|v| fmt_short(v, 6), box_width);
        // The track takes what the row leaves (the panel must not grow to fit a long label:
        // the 3D view beside it would change width).
        let spacing = ui.spacing().item_spacing.x;
        let font = egui::TextStyle::Body.resolve(ui.style());
        let label_width = ui.painter().layout_no_wrap(text.to_string(), font, egui::Color32::WHITE).size().x;
        let reset_width = if reset_to.is_some() { 56.0 + spacing } else { 0.0 };
        let track_width = ui.available_width() - label_width - reset_width - 3.0 * spacing - 4.0;
        ui.spacing_mut().slider_width = track_width.clamp(20.0, 160.0);
        // The track reaches the value even where it lies outside the usual span.
        let (lo, hi) = (range.0.min(*value), range.1.max(*value));
        let before = *value;
        let mut slider = Slider::new(value, lo..=hi).show_value(false).text(text);
        if logarithmic {
            slider = slider.logarithmic(true).smallest_positive(lo.max(f64::MIN_POSITIVE));
        }
        let mut response = ui.add(slider);
        let swiped = swipe_over(ui, &response);
        if swiped {
            *value = before;
        }
        if let Some(hover) = hover {
            response = response.on_hover_text(hover);
        }
        track(ui, text, &response);
        if response.changed() && !swiped {
            changed = true;
            set_refusal(ui, id, None);
            applied(ui);
        }
        if let Some(default) = reset_to {
            let at_default = (*value - default).abs() <= 1e-12 * default.abs().max(1e-300);
            if ui
                .add_enabled(!at_default, egui::Button::new("reset").small())
                .on_hover_text(format!("reset to {}", fmt_num(default)))
                .clicked()
            {
                *value = default;
                changed = true;
                set_refusal(ui, id, None);
                applied(ui);
            }
        }
    });
    if let Some((refusal, since)) = refusal_since(ui, id) {
        let shown_for = ui.input(|i| i.time) - since;
        if in_row && shown_for > FLOATING_SECONDS {
            // Long enough: it covered what is under it (on a phone, the bar's buttons).
        } else if in_row {
            // In a row of other widgets (the top bar's speed), the reason floats under the
            // slider, over what is below, for a few seconds: in the row it wrapped the bar onto
            // a second line.
            ui.ctx().request_repaint_after(std::time::Duration::from_secs_f64(
                (FLOATING_SECONDS - shown_for).max(0.0),
            ));
            egui::Area::new(id.with("refusal"))
                .order(egui::Order::Foreground)
                .fixed_pos(row.response.rect.left_bottom() + egui::vec2(0.0, 4.0))
                .interactable(false)
                .show(ui.ctx(), |ui| {
                    egui::Frame::popup(ui.style()).show(ui, |ui| {
                        ui.set_max_width(REFUSAL_WIDTH);
                        ui.colored_label(ERROR_COLOR, refusal);
                    });
                });
        } else {
            ui.colored_label(ERROR_COLOR, refusal);
        }
    }
    changed
}

/// How long a refusal floats under a slider in a row [s].
const FLOATING_SECONDS: f64 = 6.0;

/// Widest a refusal floating under a slider in a row gets [points].
const REFUSAL_WIDTH: f32 = 320.0;

/// How far a finger moves on a slider before its gesture counts as a drag along it or a swipe
/// across it [points].
const SWIPE_DECIDES: f32 = 6.0;

fn finger_id() -> Id {
    Id::unique("lagrange-lab press by finger")
}

/// Says whether the pointer's latest press is a finger's (the page hears it from the browser's
/// `pointerdown`, before egui does): then a press on a slider waits to see where the finger
/// goes (see [`swipe_over`]). A mouse or a pen, even on a device with a touch screen, is not
/// held back.
pub fn set_press_by_finger(ctx: &egui::Context, finger: bool) {
    ctx.data_mut(|d| d.insert_temp(finger_id(), finger));
}

/// On a touch screen, whether a gesture on this slider is a swipe to scroll the panel (mostly
/// up or down), not a drag along the track: then the slider's change is held back and the
/// panel scrolls with the finger. Until the finger has moved [`SWIPE_DECIDES`] it holds back
/// too (so a tap does not jump the value either; the value box takes typed values). What was
/// decided lasts to the frame after the finger lifts (egui's slider takes the point where it
/// lifts). A mouse is never held back. (In the page egui sees the touch only from the frame
/// after the press, which eframe runs at once: the page's word on the press decides that
/// frame.)
fn swipe_over(ui: &Ui, response: &Response) -> bool {
    let key = response.id.with("swipe");
    // `Some(None)`: a touch gesture under way, undecided; `Some(Some(across))`: decided.
    let decided: Option<Option<bool>> = ui.data(|d| d.get_temp(key));
    let finger = ui.data(|d| d.get_temp::<bool>(finger_id())).unwrap_or(false);
    let (touching, origin, now, delta) = ui
        .input(|i| (i.any_touches(), i.pointer.press_origin(), i.pointer.interact_pos(), i.pointer.delta()));
    if response.is_pointer_button_down_on() && (finger || touching || decided.is_some()) {
        let moved = origin.zip(now).map(|(a, b)| b - a).unwrap_or_default();
        let across = decided
            .flatten()
            .or_else(|| (moved.length() > SWIPE_DECIDES).then_some(moved.y.abs() > moved.x.abs()));
        ui.data_mut(|d| d.insert_temp(key, across));
        if across == Some(true) {
            ui.scroll_with_delta_animation(egui::vec2(0.0, delta.y), egui::style::ScrollAnimation::none());
        }
        return across != Some(false);
    }
    let Some(across) = decided else { return false };
    // The finger lifted: this frame still follows the gesture, the next one is free.
    ui.data_mut(|d| d.remove::<Option<bool>>(key));
    across != Some(false)
}

/// What a value box keeps while it is being edited.
#[derive(Clone, Debug, Default)]
struct Typing {
    text: String,
    /// The text when editing began: committing it unchanged changes nothing (the box shows
    /// six digits; the value may have more).
    shown: String,
}

/// How many edits the boxes and sliders have applied: a refusal is shown until the next one,
/// of any box (a refusal beside a box that an edit elsewhere has left behind reads as current).
fn edits_id() -> Id {
    Id::unique("lagrange-lab edits applied")
}

fn edits(ui: &Ui) -> u64 {
    ui.data(|d| d.get_temp::<u64>(edits_id())).unwrap_or(0)
}

/// Notes an edit applied by a box or a slider: the refusals shown so far are history.
fn applied(ui: &Ui) {
    ui.data_mut(|d| *d.get_temp_mut_or_default::<u64>(edits_id()) += 1);
}

/// A box's refusal: its text, the count of edits applied then, and when it was made [s of
/// egui's clock].
type Refusal = Option<(String, u64, f64)>;

fn refusal_since(ui: &Ui, id: Id) -> Option<(String, f64)> {
    let now = edits(ui);
    ui.data(|d| d.get_temp::<Refusal>(id.with("refusal")))
        .flatten()
        .filter(|(_, at, _)| *at == now)
        .map(|(text, _, since)| (text, since))
}

fn refusal(ui: &Ui, id: Id) -> Option<String> {
    refusal_since(ui, id).map(|(text, _)| text)
}

fn set_refusal(ui: &Ui, id: Id, refusal: Option<String>) {
    let (at, time) = (edits(ui), ui.input(|i| i.time));
    ui.data_mut(|d| d.insert_temp::<Refusal>(id.with("refusal"), refusal.map(|r| (r, at, time))));
}

/// The value box: shows the value with `show`, in a box `width` points wide; typed text is
/// applied on Enter or when focus leaves, if it parses and `check` accepts it; Escape gives up
/// the edit.
fn typed_value_shown(
    ui: &mut Ui,
    id: Id,
    value: &mut f64,
    name: &str,
    check: Check<'_>,
    show: &dyn Fn(f64) -> String,
    width: f32,
) -> bool {
    let text_id = id.with("text");
    let editing = ui.memory(|m| m.has_focus(text_id));
    let current = show(*value);
    let mut typing: Typing = ui.data(|d| d.get_temp(text_id)).unwrap_or_default();
    if !editing {
        typing = Typing { text: current.clone(), shown: current.clone() };
    }
    let response = ui
        .add(TextEdit::singleline(&mut typing.text).id(text_id).desired_width(width))
        .accessible_name(format!("{name} value"));
    track(ui, &format!("{name} value"), &response);
    let mut changed = false;
    if response.gained_focus() {
        // A new edit: the last one's refusal is history (it would stay beside the good value).
        set_refusal(ui, id, None);
    }
    if response.lost_focus() {
        let escaped = ui.input(|i| i.key_pressed(Key::Escape));
        if !escaped && typing.text.trim() != typing.shown.trim() {
            let typed = parse_number(name, &typing.text).map_err(|e| e.to_string());
            match typed.and_then(|v| check(v).map(|()| v)) {
                Ok(v) => {
                    changed = v != *value;
                    *value = v;
                    set_refusal(ui, id, None);
                    if changed {
                        applied(ui);
                    }
                }
                Err(reason) => set_refusal(ui, id, Some(format!("Not applied: {reason}"))),
            }
        }
        typing = Typing::default();
    }
    ui.data_mut(|d| d.insert_temp(text_id, typing));
    changed
}

/// A box for a number alone, without a slider (a kick's impulse), in a row: a typed value is
/// applied when committed and only if `check` accepts it; otherwise the reason shows beside the
/// box and the last good value stays. Its label for tests and screen readers is `name`.
pub fn value_box(ui: &mut Ui, name: &str, value: &mut f64, check: Check<'_>) -> bool {
    let id = Id::unique(("value box", name));
    let changed = typed_value_shown(ui, id, value, name, check, &|v| fmt_short(v, 6), 60.0);
    if let Some(refusal) = refusal(ui, id) {
        ui.colored_label(ERROR_COLOR, refusal);
    }
    changed
}

/// A box for a whole number in `[min, max]` (a delay in samples, encoder counts, a seed), in a
/// row, shown in full: as [`value_box`], a value that is not one is refused, not clamped; the
/// reason shows where the row's caller puts [`whole_box_refusal`], under the row (beside the
/// box it ran off the panel's edge, cut, and widened the panel).
pub fn whole_box<T>(ui: &mut Ui, name: &str, value: &mut T, min: T, max: T) -> bool
where
    T: Copy + Into<u64>,
    u64: TryInto<T>,
{
    let (lo, hi) = (min.into(), max.into());
    let check = |v: f64| {
        // (`hi` is at most 2^53 - 1, the seeds' bound: every whole number to it is a float.)
        if v.fract() == 0.0 && (lo as f64..=hi as f64).contains(&v) {
            Ok(())
        } else {
            Err(format!("{name} must be a whole number from {lo} to {hi}, got {}", fmt_num(v)))
        }
    };
    let id = Id::unique(("value box", name));
    let mut number = (*value).into() as f64;
    let width = if hi > 1_000_000 { 120.0 } else { 60.0 };
    let changed = typed_value_shown(ui, id, &mut number, name, &check, &|v| format!("{}", v as u64), width);
    match (number as u64).try_into() {
        Ok(v) if changed => {
            *value = v;
            true
        }
        _ => false,
    }
}

/// Why the [`whole_box`] `name` refused its last typed value, if it did: on a line of its own.
pub fn whole_box_refusal(ui: &mut Ui, name: &str) {
    if let Some(refusal) = refusal(ui, Id::unique(("value box", name))) {
        ui.colored_label(ERROR_COLOR, refusal);
    }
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

/// Below this width [points] (a phone's sheet) the panels' plots do not pan or zoom.
pub const NARROW_PANEL: f32 = 450.0;

/// The smallest of 1, 2 or 5 times a power of ten that is at least `v` (`v` finite, > 0).
fn nice_ceil(v: f64) -> f64 {
    let p = 10f64.powf(v.log10().floor());
    [1.0, 2.0, 5.0, 10.0].into_iter().map(|m| m * p).find(|&s| s >= v * (1.0 - 1e-9)).unwrap_or(10.0 * p)
}

/// The 1-2-5 step below `step` (itself one): 0.5 below 1, 2 below 5, 1 below 2.
fn nice_below(step: f64) -> f64 {
    let p = 10f64.powf(step.log10().floor());
    let mantissa = step / p;
    if mantissa > 3.0 {
        2.0 * p
    } else if mantissa > 1.5 {
        p
    } else {
        0.5 * p
    }
}

/// Grid lines along x at 1, 2 or 5 times a power of ten, the labelled ones at least 80 points
/// apart (where egui_plot draws x labels at full strength). egui_plot's own grid steps by powers
/// of ten only, and labels a step only where its labels are 60 points apart: a map of
/// ±0.6 rad across a 250-point panel got a single label, "0". Pair it with [`grid_label`].
pub fn nice_x_grid(input: egui_plot::GridInput) -> Vec<egui_plot::GridMark> {
    // `base_step_size` is the span of the plot's finest grid spacing, 8 points.
    let base = input.base_step_size.abs();
    let span = (input.bounds.1 - input.bounds.0).abs();
    if !(base.is_finite() && base > 0.0 && span.is_finite() && span / base < 1e5) {
        // Bounds egui_plot could not make sense of (a frame before it recovers): no ticks.
        return Vec::new();
    }
    // Each step a multiple of the one below (a grid of 0.5 beside one of 0.2 would put ticks
    // 0.1 apart): the labelled step is ten fine ones, the coarse one the next power of ten.
    let mut fine = nice_ceil(base);
    let mut labelled = nice_ceil(10.0 * base);
    let labels_in = |step: f64| (input.bounds.1 / step).floor() - (input.bounds.0 / step).ceil() + 1.0;
    if labels_in(labelled) < 2.0 {
        // One label on a whole axis (±1.72 rad over 250 points at steps of 2): the step below,
        // where its labels still stand more than egui_plot's 60 points apart, faded a little.
        let below = nice_below(labelled);
        if below >= 7.75 * base && labels_in(below) >= 2.0 {
            labelled = below;
            // A fine step that divides it: a tenth, a quarter or a fifth (1, 2 and 5 times
            // a power of ten).
            let mantissa = labelled / 10f64.powf(labelled.log10().floor());
            fine = labelled
                / if mantissa < 1.5 {
                    10.0
                } else if mantissa < 3.0 {
                    4.0
                } else {
                    5.0
                };
        }
    }
    let coarse = 10f64.powf(labelled.log10().floor() + 1.0);
    egui_plot::uniform_grid_spacer(move |_| [fine, labelled, coarse])(input)
}

/// A tick's label with the decimals its step needs: one for 0.5 and 0.2 as for 0.1 (egui_plot's
/// own formatter rounds the step's logarithm, and wrote 2.5 on a grid of halves as "2"), on
/// either axis.
///
/// An axis whose values need more than six characters written out is labelled with powers of
/// ten, where that is shorter, all its ticks alike ("1.5e7", "5e-4"): written out, "-10000000"
/// and "0.000001" took the plot's margin and were read by counting zeros. (Decided on the
/// axis's farthest value, so that the ticks of one axis read alike.)
pub fn grid_label(mark: egui_plot::GridMark, range: &std::ops::RangeInclusive<f64>) -> String {
    // Zero is "0" at any step (a state at rest read "0.00000" on a span of microunits).
    if mark.value == 0.0 {
        return "0".to_string();
    }
    let decimals = (-mark.step_size.abs().log10() - 1e-9).ceil();
    let fixed = |v: f64| {
        let d = decimals.clamp(0.0, 15.0) as usize;
        egui::emath::format_with_decimals_in_range(v, d..=d)
    };
    // The mantissa's decimals that the step needs, at the value's own power of ten.
    let powers = |v: f64| {
        let digits = (decimals + v.abs().log10().floor()).clamp(0.0, 15.0) as usize;
        trim_mantissa(&format!("{:.*e}", digits, v))
    };
    let reach = range.start().abs().max(range.end().abs());
    let long = reach.is_finite() && reach > 0.0 && {
        let (plain, short) = (fixed(reach).chars().count(), powers(reach).chars().count());
        plain > PLAIN_CHARS && short < plain
    };
    if long { powers(mark.value) } else { fixed(mark.value) }
}

/// The most characters a tick's value takes written out ([`grid_label`]).
const PLAIN_CHARS: usize = 6;

/// "1.50e7" as "1.5e7", "2.0e-6" as "2e-6": the mantissa without trailing zeros.
fn trim_mantissa(text: &str) -> String {
    match text.split_once('e') {
        Some((m, e)) if m.contains('.') => format!("{}e{e}", m.trim_end_matches('0').trim_end_matches('.')),
        _ => text.to_string(),
    }
}

/// A square-ish plot of the panel's width. On a phone the sheet scrolls by dragging: there a
/// drag over a plot must scroll the sheet, so the plot neither pans nor zooms, and does not even
/// sense drags (a widget that senses a drag keeps it from the sheet); clicks still reach it.
pub fn panel_plot<'a>(ui: &Ui, name: &'a str, system: &str) -> egui_plot::Plot<'a> {
    let narrow = ui.available_width() < NARROW_PANEL;
    egui_plot::Plot::new(name)
        .id(egui::Id::unique(("lagrange-lab", name, system)))
        .height(ui.available_width().clamp(160.0, 300.0))
        .x_grid_spacer(nice_x_grid)
        .x_axis_formatter(grid_label)
        .y_axis_formatter(grid_label)
        .allow_drag(!narrow)
        .allow_zoom(!narrow)
        .allow_scroll(!narrow)
        .allow_boxed_zoom(!narrow)
        .allow_axis_zoom_drag(!narrow)
        .sense(if narrow { egui::Sense::click() } else { egui::Sense::click_and_drag() })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The labelled ticks egui_plot draws for a plot `width` points wide over `bounds`: those of
    /// a step more than 60 points wide (egui_plot's threshold; the spacer aims at 80).
    fn labels(bounds: (f64, f64), width: f64) -> Vec<(f64, f64, String)> {
        let per_point = (bounds.1 - bounds.0) / width;
        let marks = nice_x_grid(egui_plot::GridInput { bounds, base_step_size: 8.0 * per_point });
        marks
            .into_iter()
            .filter(|m| m.step_size / per_point > 60.0)
            .map(|m| (m.value, m.step_size, grid_label(m, &(bounds.0..=bounds.1))))
            .collect()
    }

    #[test]
    fn a_narrow_map_gets_labels_that_read_as_their_values() {
        // The case that showed a lone "0": ±0.6 rad across 250 points.
        let shown: Vec<String> = labels((-0.6, 0.6), 250.0).into_iter().map(|l| l.2).collect();
        assert_eq!(shown, ["-0.5", "0", "0.5"]);
        for width in [160.0, 250.0, 400.0, 1000.0] {
            for (lo, hi) in [
                (-0.6, 0.6),
                (0.0, 2.5),
                (-3.2, 3.2),
                (1e-4, 7e-4),
                (-40.0, 15.0),
                (90.0, 110.0),
                (-2e6, 3e6),
                (-1.7239, 1.7239),
            ] {
                let ticks = labels((lo, hi), width);
                // Labels stand 80 to 200 points apart (a step of 1, 2 or 5 is at most 2.5 times
                // what it rounds up), so every 200 points of width has one.
                // Two labels from 250 points on (the robot's map clipped at the floor,
                // ±1.7239 rad, over 250 points read "0" alone).
                assert!(width < 250.0 || ticks.len() >= 2, "{lo}..{hi} over {width}: {ticks:?}");
                assert!(ticks.len() as f64 >= (width / 200.0).floor(), "{lo}..{hi} over {width}: {ticks:?}");
                for pair in ticks.windows(2) {
                    let apart = (pair[1].0 - pair[0].0) * width / (hi - lo);
                    assert!(
                        (62.0 - 1e-6..=200.0 + 1e-6).contains(&apart),
                        "{lo}..{hi} over {width}: {ticks:?}"
                    );
                }
                for (value, step, text) in &ticks {
                    // Each label is its tick's value to well within its step (2.5 read "2").
                    let read: f64 = text.replace('\u{2212}', "-").parse().unwrap_or(f64::NAN);
                    assert!((read - value).abs() <= 1e-6 * step, "{text} for {value} (step {step})");
                    assert!((lo..=hi).contains(value));
                }
            }
        }
    }

    /// An axis far from zero or close to it reads in powers of ten, every tick alike, short
    /// ("-10000000" and "0.000001" were written out); one in between, as before.
    #[test]
    fn far_and_tiny_axes_read_in_powers_of_ten() {
        for (lo, hi) in [(-2e7, 1e6), (0.0, 3e-6), (0.0, 3e-5), (-3e6, 3e6)] {
            for width in [160.0, 250.0, 1000.0] {
                let ticks = labels((lo, hi), width);
                assert!(!ticks.is_empty(), "{lo}..{hi}");
                for (value, _, text) in &ticks {
                    assert!(text == "0" || text.contains('e'), "{lo}..{hi}: {text} for {value}");
                    assert!(text.len() <= 9, "{lo}..{hi}: {text} for {value}");
                }
            }
        }
        let text = |value: f64, step_size: f64, range: std::ops::RangeInclusive<f64>| {
            grid_label(egui_plot::GridMark { value, step_size }, &range)
        };
        assert_eq!(text(-1e7, 5e6, -2e7..=1e6), "-1e7");
        assert_eq!(text(1.5e7, 5e5, 0.0..=2e7), "1.5e7");
        assert_eq!(text(1e-6, 1e-6, 0.0..=3e-6), "1e-6");
        assert_eq!(text(2.5e-4, 5e-5, -4e-4..=4e-4), "2.5e-4");
        // Six characters or fewer: as before; and where powers of ten would be longer.
        assert_eq!(text(-10000.0, 5000.0, -2e4..=0.0), "-10000");
        assert_eq!(text(-300000.0, 1e5, -3e5..=3e5), "-300000");
        assert_eq!(text(0.25, 0.05, -0.6..=0.6), "0.25");
        assert_eq!(text(100000.2, 0.2, 1e5..=1.00002e5), "100000.2");
    }

    #[test]
    fn a_grid_of_nonsense_bounds_is_empty() {
        let grid = |bounds, base_step_size| nice_x_grid(egui_plot::GridInput { bounds, base_step_size });
        assert!(grid((0.0, f64::INFINITY), 1.0).is_empty());
        assert!(grid((0.0, 1.0), f64::NAN).is_empty());
        assert!(grid((0.0, 1e300), 1e-300).is_empty());
    }
}
