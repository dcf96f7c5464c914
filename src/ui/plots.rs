//! The bottom panel: positions, rates and inputs over a rolling window, energy and its drift,
//! the event log.
//!
//! The plots always recover: only finite samples of a sane size reach them, each session's reset gets plots of
//! its own (egui_plot remembers bounds per plot), and a flat line never autoscales onto its
//! rounding noise (each plot spans at least a thousandth of its values' size).

use egui::{Color32, Id, Ui};
use egui_plot::{Corner, Legend, Line, LineStyle, Plot, PlotPoints, PlotUi, VLine};

use crate::dynamics::format::fmt_short;
use crate::dynamics::trig::wrap_angle;
use crate::lab::{Sample, Session};

/// Widest the event log column gets [points].
const LOG_WIDTH: f32 = 230.0;

fn legend() -> Legend {
    Legend::default()
        .position(Corner::LeftTop)
        .background_alpha(0.6)
        .text_style(egui::TextStyle::Small)
        .follow_insertion_order(true)
}

/// The names of the plots a session may show (those it has: its state groups, its inputs, the
/// energy).
pub const PLOTS: [&str; 5] = ["coordinates", "rates", "other states", "inputs", "energy"];

/// The id of a plot: per system and per reset, so that bounds remembered from a run (even a
/// wild one) never outlive it.
pub fn plot_id(session: &Session, name: &str) -> Id {
    Id::unique(("lagrange-lab plot", name, session.system().name(), session.generation()))
}

/// The states in three groups: coordinates that have a rate among the states (`x` with
/// `x_dot`), those rates, and the rest.
fn state_groups(session: &Session) -> [Vec<usize>; 3] {
    let states = session.setup().spec().states;
    let has = |name: &str| states.iter().any(|q| q.name == name);
    let mut groups = [Vec::new(), Vec::new(), Vec::new()];
    for (i, q) in states.iter().enumerate() {
        let group = match q.name.strip_suffix("_dot") {
            Some(base) if has(base) => 1,
            _ if has(&format!("{}_dot", q.name)) => 0,
            _ => 2,
        };
        groups[group].push(i);
    }
    groups
}

/// Height of each plot where they stand one above the other [points].
const STACKED_HEIGHT: f32 = 170.0;

/// The plots side by side, as tall as the panel (the desktop's bottom panel); where the panel
/// is narrower than [`super::widgets::NARROW_PANEL`] (a phone's sheet), one above the other,
/// each as wide as the sheet, in a scroll area that a swipe scrolls (the plots then take taps
/// only, not drags).
pub fn plots_ui(session: &Session, ui: &mut Ui) {
    if ui.available_width() < super::widgets::NARROW_PANEL {
        egui::ScrollArea::vertical().id_salt("plots scroll").show(ui, |ui| plots_in(session, ui, true));
    } else {
        plots_in(session, ui, false);
    }
}

fn plots_in(session: &Session, ui: &mut Ui, stacked: bool) {
    let spec = session.setup().spec();
    // Side by side, exactly the panel's height: the panel sizes itself to its content, so
    // anything less would shrink it frame after frame.
    let height = if stacked { STACKED_HEIGHT } else { ui.available_height().max(120.0) };
    let spacing = ui.spacing().item_spacing.x;
    let groups = state_groups(session);
    let mut charts: Vec<(&str, Vec<usize>)> = Vec::new();
    for (name, group) in ["coordinates", "rates", "other states"].into_iter().zip(groups) {
        if !group.is_empty() {
            charts.push((name, group));
        }
    }
    let count = charts.len() + usize::from(!spec.inputs.is_empty()) + 1;
    let (log_width, plot_width) = if stacked {
        (ui.available_width(), ui.available_width())
    } else {
        let log_width = LOG_WIDTH.min(0.2 * ui.available_width());
        let width = (ui.available_width() - log_width - (count as f32 + 1.0) * spacing) / count as f32;
        (log_width, width.max(80.0))
    };
    // At least a second of time on the axis: at the start of a run its few samples span
    // microseconds, and the ticks would read 0.00000.
    let t0 = session.history().front().map_or(0.0, |s| s.t);
    let plot = |name: &str| {
        Plot::new(name)
            .id(plot_id(session, name))
            .legend(legend())
            .include_x(t0)
            .include_x(t0 + 1.0)
            .width(plot_width)
            .height(height)
            .x_axis_label("t [s]")
            // (Ticks from the plot's width: at least two labelled on a narrow plot early in a
            // run, where steps of seconds left only "0".)
            .x_grid_spacer(super::widgets::nice_x_grid)
            .x_axis_formatter(super::widgets::grid_label)
            .y_axis_formatter(super::widgets::grid_label)
            .allow_drag(!stacked)
            .allow_zoom(!stacked)
            // The wheel pans a plot off the run it follows, mostly by accident (a scroll of
            // the panel above that carries on): zoom with Ctrl and the wheel, pan by dragging.
            .allow_scroll(false)
            .allow_boxed_zoom(!stacked)
            .allow_axis_zoom_drag(!stacked)
            .sense(if stacked { egui::Sense::click() } else { egui::Sense::click_and_drag() })
    };
    let show = |ui: &mut Ui, p: Plot<'_>, name: &str, body: &mut dyn FnMut(&mut PlotUi<'_>)| {
        let response = p.show(ui, |plot| body(plot));
        follow_button(ui, plot_id(session, name), response.response.rect);
    };
    // An angle on a circle (the pendulum's azimuth, the robot's tilt) is drawn within ±pi: a
    // spinning pendulum's azimuth, 150 rad after a minute, flattened the polar angle beside it
    // on the shared axis. Its legend says so; the history keeps the unwrapped values.
    let shown = |i: usize, v: f64| if spec.angles.contains(&i) { wrap_angle(v) } else { v };
    let charts_ui = |ui: &mut Ui| {
        for (name, indices) in &charts {
            let mut p = plot(name);
            let values =
                || session.history().iter().flat_map(|s| indices.iter().map(move |&i| shown(i, s.x[i])));
            // One legend row per line name: the states, the ghost, the measurement, the estimate.
            let history = session.history();
            let measured = history.iter().any(|s| {
                s.measured
                    .as_ref()
                    .is_some_and(|m| indices.iter().any(|&i| m.get(i).is_some_and(|v| v.is_finite())))
            });
            let estimated = history.iter().any(|s| s.estimate.is_some());
            let rows = indices.len()
                + usize::from(session.ghost_on())
                + usize::from(measured)
                + usize::from(estimated);
            for y in y_bounds(values(), 1e-6, rows, height) {
                p = p.include_y(y);
            }
            show(ui, p, name, &mut |plot| {
                for &i in indices {
                    let q = &spec.states[i];
                    // An angle that jumps by about pi between samples (the pendulum's azimuth at
                    // the bottom of a planar swing) is drawn with a gap, not a wall.
                    let jump = if q.unit == "rad" { 3.0 } else { f64::INFINITY };
                    let name = if spec.angles.contains(&i) {
                        format!("{} mod 2π", super::widgets::label(q))
                    } else {
                        super::widgets::label(q)
                    };
                    for points in pieces(session.history(), |s| shown(i, s.x[i]), jump) {
                        plot.line(Line::new(name.clone(), points).color(color(i)));
                    }
                    ghost_lines(plot, session, |g| shown(i, g.0[i]), jump, color(i));
                    sensed_lines(plot, session, i, &|v| shown(i, v), jump, color(i));
                }
            });
        }
        let pushed = session.history().iter().any(|s| s.disturbance.is_some());
        let dragged = session.history().iter().any(|s| s.drag.is_some());
        if !spec.inputs.is_empty() || pushed || dragged {
            let mut p = plot("inputs");
            let values = || {
                session.history().iter().flat_map(|s| {
                    s.u.iter().copied().chain(s.disturbance.filter(|v| v.is_finite())).chain(s.drag)
                })
            };
            let rows = spec.inputs.len()
                + usize::from(session.ghost_on())
                + usize::from(dragged)
                + usize::from(pushed);
            for y in y_bounds(values(), 1e-6, rows, height) {
                p = p.include_y(y);
            }
            show(ui, p, "inputs", &mut |plot| {
                for (i, q) in spec.inputs.iter().enumerate() {
                    for points in pieces(session.history(), |s| s.u[i], f64::INFINITY) {
                        plot.line(Line::new(super::widgets::label(q), points).color(color(i)));
                    }
                    ghost_lines(plot, session, |g| g.1[i], f64::INFINITY, color(i));
                }
                if dragged {
                    let series = |s: &Sample| s.drag.unwrap_or(f64::NAN);
                    for points in pieces(session.history(), series, f64::INFINITY) {
                        plot.line(
                            Line::new("drag force |F| [N]", points)
                                .color(Color32::from_rgb(200, 20, 20))
                                .width(2.0),
                        );
                    }
                }
                if pushed {
                    let forced =
                        session.setup().control.disturbance.map(|d| session.system().forced()[d.coordinate]);
                    let name = forced.map_or("disturbance".to_string(), |f| {
                        format!("disturbance on {} [{}]", f.name, f.unit)
                    });
                    let series = |s: &Sample| s.disturbance.unwrap_or(f64::NAN);
                    for points in pieces(session.history(), series, f64::INFINITY) {
                        plot.line(
                            Line::new(name.clone(), points).color(color(5)).style(LineStyle::dashed_loose()),
                        );
                    }
                }
            });
        }
        let mut p = plot("energy")
            // Drifts are tiny: short scientific labels instead of a row of zeros.
            .y_axis_formatter(|mark, _| fmt_short(mark.value, 3));
        let conserved = session.history().back().is_some_and(|s| s.drift.is_some());
        let values: Vec<f64> = if conserved {
            session.history().iter().flat_map(|s| [s.drift, s.momentum_drift]).flatten().collect()
        } else {
            session.history().iter().flat_map(|s| [s.mechanical, s.work]).collect()
        };
        for y in y_bounds(values.into_iter(), if conserved { 1e-12 } else { 1e-6 }, 2, height) {
            p = p.include_y(y);
        }
        show(ui, p, "energy", &mut |plot| energy_plot(session, conserved, plot));
        ui.vertical(|ui| {
            ui.set_width(log_width);
            ui.strong("Events");
            egui::ScrollArea::vertical()
                .id_salt("events")
                .max_height(if stacked { 160.0 } else { height - 20.0 })
                .stick_to_bottom(true)
                .show(ui, |ui| {
                    if session.log().is_empty() {
                        ui.weak("none yet");
                    }
                    for line in session.log() {
                        ui.label(line);
                    }
                });
        });
    };
    if stacked {
        ui.vertical(charts_ui);
    } else {
        ui.horizontal(charts_ui);
    }
}

/// Where a plot's view was moved off the run (dragged or zoomed), a button in its corner puts
/// it back to following the run (as a double-click on it does, which is not to be guessed).
fn follow_button(ui: &mut Ui, id: Id, rect: egui::Rect) {
    let Some(mut memory) = egui_plot::PlotMemory::load(ui.ctx(), id) else { return };
    if memory.auto_bounds.all() {
        return;
    }
    let size = egui::vec2(52.0, 18.0);
    // Bottom right: the legend holds the top left, and on a narrow plot its width.
    let at = egui::Rect::from_min_size(rect.right_bottom() - size - egui::vec2(4.0, 4.0), size);
    let button = egui::Button::new(egui::RichText::new("follow").small());
    if ui.place(at, button).on_hover_text("follow the run again (or double-click the plot)").clicked() {
        memory.auto_bounds = egui::Vec2b::TRUE;
        memory.store(ui.ctx(), id);
    }
}

/// The linear ghost's series, dashed in the colour of the state it shadows (one legend entry
/// for all of them).
fn ghost_lines(
    plot: &mut PlotUi<'_>,
    session: &Session,
    value: impl Fn(&(Vec<f64>, Vec<f64>)) -> f64,
    jump: f64,
    color: Color32,
) {
    if session.ghost().is_none() {
        return;
    }
    let series = |s: &Sample| s.ghost.as_ref().map_or(f64::NAN, &value);
    for points in pieces(session.history(), series, jump) {
        plot.line(Line::new("linear model (dashed)", points).color(color).style(LineStyle::dashed_dense()));
    }
}

/// What a sampled loop's controller had of state `i`: the measurement as dots, the observer's
/// estimate dotted, in the colour of the state (one legend entry each).
fn sensed_lines(
    plot: &mut PlotUi<'_>,
    session: &Session,
    i: usize,
    shown: &dyn Fn(f64) -> f64,
    jump: f64,
    color: Color32,
) {
    let history = session.history();
    let measured: Vec<[f64; 2]> = history
        .iter()
        .filter_map(|s| {
            let v = s.measured.as_ref().and_then(|m| m.get(i).copied()).filter(|v| plottable(*v))?;
            Some([s.t, shown(v)])
        })
        .collect();
    if !measured.is_empty() {
        let faded = color.gamma_multiply(0.6);
        plot.points(egui_plot::Points::new("measured (dots)", measured).color(faded).radius(1.5));
    }
    if history.iter().any(|s| s.estimate.is_some()) {
        let series = |s: &Sample| s.estimate.as_ref().map_or(f64::NAN, |e| shown(e[i]));
        for points in pieces(history, series, jump) {
            plot.line(Line::new("estimate (dotted)", points).color(color).style(LineStyle::dotted_dense()));
        }
    }
}

/// A line's colour by its place in its plot (egui_plot's own choice would change with the
/// number of pieces a line is drawn in).
fn color(i: usize) -> Color32 {
    const COLORS: [Color32; 6] = [
        Color32::from_rgb(200, 60, 50),
        Color32::from_rgb(40, 110, 200),
        Color32::from_rgb(60, 150, 60),
        Color32::from_rgb(200, 130, 20),
        Color32::from_rgb(140, 70, 180),
        Color32::from_rgb(30, 150, 160),
    ];
    COLORS[i % COLORS.len()]
}

/// The heights to include so that the plot spans at least a thousandth of its values' size
/// (and at least `floor`): a value that is constant to rounding does not fill the plot with its
/// noise. None where the data span enough already.
/// The y values a plot includes besides its data: a span of at least `floor` (and a
/// thousandth of the values' size: a constant series still gets an axis), and room above the
/// data for the legend's `rows` in its top corner, in a plot `height` points high, so that
/// the legend does not hide the top of a line (the robot's `T + V`, flat at the top of its
/// plot). Nothing where there is nothing to plot.
fn y_bounds(values: impl Iterator<Item = f64>, floor: f64, rows: usize, height: f32) -> Vec<f64> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| plottable(*v)) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo > hi {
        return Vec::new();
    }
    let least = (1e-3 * lo.abs().max(hi.abs())).max(floor);
    if hi - lo < least {
        let middle = 0.5 * (lo + hi);
        (lo, hi) = (middle - 0.5 * least, middle + 0.5 * least);
    }
    // The legend's rows of small text and its frame, against what the data has of the plot's
    // height (less the axis labels).
    let legend = 8.0 + 14.0 * rows as f32;
    let data = (height - 34.0 - legend).max(40.0);
    vec![lo, hi + (hi - lo) * f64::from(legend / data)]
}

/// The largest magnitude a plot shows: beyond it the plot's own arithmetic (spans, ticks)
/// overflows. A run's values there are blow-ups that the run stops on anyway.
const PLOTTABLE: f64 = 1e100;

fn plottable(v: f64) -> bool {
    v.abs() <= PLOTTABLE
}

/// The plottable samples of one series, cut into pieces where it jumps by more than `jump`
/// between neighbours (or where a sample cannot be shown).
fn pieces<'a>(
    history: &std::collections::VecDeque<Sample>,
    value: impl Fn(&Sample) -> f64,
    jump: f64,
) -> Vec<PlotPoints<'a>> {
    let mut out = Vec::new();
    let mut current: Vec<[f64; 2]> = Vec::new();
    for s in history {
        let v = value(s);
        let breaks = !plottable(v) || current.last().is_some_and(|last| (v - last[1]).abs() > jump);
        if breaks && !current.is_empty() {
            out.push(PlotPoints::from(std::mem::take(&mut current)));
        }
        if plottable(v) {
            current.push([s.t, v]);
        }
    }
    if !current.is_empty() {
        out.push(PlotPoints::from(current));
    }
    out
}

/// The energy plot. Where the energy balance `T + V - W_in` is conserved, its drift, one line
/// per segment (an edit starts a new one; the past is never redrawn); otherwise the mechanical
/// energy and the inputs' work. Edits and impacts are marked.
fn energy_plot(session: &Session, conserved: bool, plot: &mut PlotUi<'_>) {
    let history = session.history();
    let segments = || history.iter().map(|s| s.segment).collect::<std::collections::BTreeSet<_>>();
    let (first, second) = (color(1), color(3));
    if conserved {
        for segment in segments() {
            let points: PlotPoints<'_> = history
                .iter()
                .filter(|s| s.segment == segment)
                .filter_map(|s| Some([s.t, s.drift?]).filter(|p| plottable(p[1])))
                .collect();
            plot.line(Line::new("drift of T + V − W_in [J]", points).color(first));
        }
        if let Some((name, unit, _)) = session.sim().momentum() {
            for segment in segments() {
                let points: PlotPoints<'_> = history
                    .iter()
                    .filter(|s| s.segment == segment)
                    .filter_map(|s| Some([s.t, s.momentum_drift?]).filter(|p| plottable(p[1])))
                    .collect();
                plot.line(Line::new(format!("drift of {name} [{unit}]"), points).color(second));
            }
        }
    } else {
        for points in pieces(history, |s| s.mechanical, f64::INFINITY) {
            plot.line(Line::new("T + V [J]", points).color(first));
        }
        if history.iter().any(|s| s.work != 0.0) {
            for points in pieces(history, |s| s.work, f64::INFINITY) {
                plot.line(Line::new("W_in, the inputs' work [J]", points).color(second));
            }
        }
    }
    for mark in session.marks() {
        plot.vline(VLine::new(mark.text.clone(), mark.t).color(Color32::from_gray(130)));
    }
}
