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
        let conserved = session.sim().conserves_energy();
        let (title, offset) = if conserved {
            ("E − E(0) [J]", session.energy_reference())
        } else {
            ("E [J], not conserved", 0.0)
        };
        Plot::new("energy")
            .legend(legend())
            .width(plot_width)
            .height(height)
            .x_axis_label("t [s]")
            // Drifts are tiny: short scientific labels instead of a row of zeros.
            .y_axis_formatter(|mark, _| crate::dynamics::spec::fmt_short(mark.value, 3))
            .show(ui, |plot| {
                let points: PlotPoints<'_> =
                    session.history().iter().map(|s| [s.t, s.energy - offset]).collect();
                plot.line(Line::new(title, points));
                if let (Some((name, unit, _)), Some(reference)) =
                    (session.sim().momentum(), session.momentum_reference())
                {
                    let points: PlotPoints<'_> = session
                        .history()
                        .iter()
                        .filter_map(|s| Some([s.t, s.momentum? - reference]))
                        .collect();
                    plot.line(Line::new(format!("{name} − {name}(0) [{unit}]"), points));
                }
            });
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
