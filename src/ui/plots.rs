//! The bottom panel: positions, rates and inputs over a rolling window, energy and its drift,
//! the event log.

use egui::Ui;
use egui_plot::{Corner, Legend, Line, Plot, PlotPoints};

use crate::lab::Session;

/// Widest the event log column gets [points].
const LOG_WIDTH: f32 = 230.0;

fn legend() -> Legend {
    Legend::default()
        .position(Corner::LeftTop)
        .background_alpha(0.6)
        .text_style(egui::TextStyle::Small)
        .follow_insertion_order(true)
}

pub fn plots_ui(session: &Session, ui: &mut Ui) {
    let spec = session.setup().spec();
    // Exactly the panel's height: the panel sizes itself to its content, so anything less would
    // shrink it frame after frame.
    let height = ui.available_height().max(120.0);
    let spacing = ui.spacing().item_spacing.x;
    // Coordinates and their rates apart: one legend each stays small, and units are alike.
    let (rates, coordinates): (Vec<usize>, Vec<usize>) =
        (0..spec.states.len()).partition(|&i| spec.states[i].name.ends_with("_dot"));
    let plots = if spec.inputs.is_empty() { 3.0 } else { 4.0 };
    let log_width = LOG_WIDTH.min(0.2 * ui.available_width());
    let plot_width = ((ui.available_width() - log_width - (plots + 1.0) * spacing) / plots).max(80.0);
    let states_plot = |ui: &mut Ui, id: &str, indices: &[usize]| {
        Plot::new(id).legend(legend()).width(plot_width).height(height).x_axis_label("t [s]").show(
            ui,
            |plot| {
                for &i in indices {
                    let points: PlotPoints<'_> = session.history().iter().map(|s| [s.t, s.x[i]]).collect();
                    plot.line(Line::new(super::widgets::label(&spec.states[i]), points));
                }
            },
        );
    };
    ui.horizontal(|ui| {
        states_plot(ui, "coordinates", &coordinates);
        states_plot(ui, "rates", &rates);
        if !spec.inputs.is_empty() {
            Plot::new("inputs").legend(legend()).width(plot_width).height(height).x_axis_label("t [s]").show(
                ui,
                |plot| {
                    for (i, q) in spec.inputs.iter().enumerate() {
                        let points: PlotPoints<'_> =
                            session.history().iter().map(|s| [s.t, s.u[i]]).collect();
                        plot.line(Line::new(super::widgets::label(q), points));
                    }
                },
            );
        }
        Plot::new("energy")
            .legend(legend())
            .width(plot_width)
            .height(height)
            .x_axis_label("t [s]")
            // Drifts are tiny: short scientific labels instead of a row of zeros.
            .y_axis_formatter(|mark, _| crate::dynamics::spec::fmt_short(mark.value, 3))
            .show(ui, |plot| energy_plot(session, plot));
        ui.vertical(|ui| {
            ui.set_width(log_width);
            ui.strong("Events");
            egui::ScrollArea::vertical()
                .id_salt("events")
                .max_height(height - 20.0)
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
    });
}

/// The energy plot. Where the energy balance `T + V - W_in` is conserved, its drift, one line
/// per segment (an edit starts a new one; the past is never redrawn); otherwise the mechanical
/// energy and the inputs' work. Edits and impacts are marked.
fn energy_plot(session: &Session, plot: &mut egui_plot::PlotUi<'_>) {
    let history = session.history();
    let segments = || history.iter().map(|s| s.segment).collect::<std::collections::BTreeSet<_>>();
    let conserved = history.back().is_some_and(|s| s.drift.is_some());
    let drift_color = egui::Color32::from_rgb(40, 110, 200);
    let momentum_color = egui::Color32::from_rgb(200, 110, 40);
    if conserved {
        for segment in segments() {
            let points: PlotPoints<'_> = history
                .iter()
                .filter(|s| s.segment == segment)
                .filter_map(|s| Some([s.t, s.drift?]))
                .collect();
            plot.line(Line::new("drift of T + V − W_in [J]", points).color(drift_color));
        }
        if let Some((name, unit, _)) = session.sim().momentum() {
            for segment in segments() {
                let points: PlotPoints<'_> = history
                    .iter()
                    .filter(|s| s.segment == segment)
                    .filter_map(|s| Some([s.t, s.momentum_drift?]))
                    .collect();
                plot.line(Line::new(format!("drift of {name} [{unit}]"), points).color(momentum_color));
            }
        }
    } else {
        let points: PlotPoints<'_> = history.iter().map(|s| [s.t, s.mechanical]).collect();
        plot.line(Line::new("T + V [J]", points).color(drift_color));
        if history.iter().any(|s| s.work != 0.0) {
            let points: PlotPoints<'_> = history.iter().map(|s| [s.t, s.work]).collect();
            plot.line(Line::new("W_in, the inputs' work [J]", points).color(momentum_color));
        }
    }
    for mark in session.marks() {
        plot.vline(egui_plot::VLine::new(mark.text.clone(), mark.t).color(egui::Color32::from_gray(130)));
    }
}
