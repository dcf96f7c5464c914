//! The bottom panel: states and inputs over a rolling window, energy and its drift, the event
//! log.

use egui::Ui;
use egui_plot::{Legend, Line, Plot, PlotPoints};

use crate::app::Session;

pub fn plots_ui(session: &Session, ui: &mut Ui) {
    let spec = session.setup.spec();
    let width = ui.available_width();
    let height = ui.available_height().max(120.0);
    ui.horizontal(|ui| {
        let plot_width = (width - 260.0).max(200.0) / 3.0;
        ui.vertical(|ui| {
            ui.set_width(plot_width);
            Plot::new("states").legend(Legend::default()).height(height - 10.0).x_axis_label("t [s]").show(
                ui,
                |plot| {
                    for (i, q) in spec.states.iter().enumerate() {
                        let points: PlotPoints<'_> = session.history.iter().map(|s| [s.t, s.x[i]]).collect();
                        plot.line(Line::new(super::widgets::label(q), points));
                    }
                },
            );
        });
        ui.vertical(|ui| {
            ui.set_width(plot_width);
            Plot::new("inputs").legend(Legend::default()).height(height - 10.0).x_axis_label("t [s]").show(
                ui,
                |plot| {
                    for (i, q) in spec.inputs.iter().enumerate() {
                        let points: PlotPoints<'_> = session.history.iter().map(|s| [s.t, s.u[i]]).collect();
                        plot.line(Line::new(super::widgets::label(q), points));
                    }
                },
            );
        });
        ui.vertical(|ui| {
            ui.set_width(plot_width);
            let conserved = session.sim.conserves_energy();
            let (title, offset) = if conserved {
                ("energy drift E − E₀ [J]", session.energy_reference)
            } else {
                ("energy E [J] (input and losses change it)", 0.0)
            };
            Plot::new("energy").legend(Legend::default()).height(height - 10.0).x_axis_label("t [s]").show(
                ui,
                |plot| {
                    let points: PlotPoints<'_> =
                        session.history.iter().map(|s| [s.t, s.energy - offset]).collect();
                    plot.line(Line::new(title, points));
                },
            );
        });
        ui.vertical(|ui| {
            ui.strong("Events");
            egui::ScrollArea::vertical()
                .id_salt("events")
                .max_height(height - 30.0)
                .stick_to_bottom(true)
                .show(ui, |ui| {
                    if session.log.is_empty() {
                        ui.weak("none yet");
                    }
                    for line in &session.log {
                        ui.label(line);
                    }
                });
        });
    });
}
