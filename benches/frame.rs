//! CPU cost of one app frame without the GPU: stepping the simulation, laying out the egui
//! panels and plots, and tessellating them (what the browser pays per frame besides drawing).

// Benchmarks unwrap freely: a failure is the report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use criterion::{Criterion, criterion_group, criterion_main};
use lagrange_lab::dynamics::{ControlMode, SystemKind};
use lagrange_lab::lab::{Lab, StartOptions};
use lagrange_lab::render::Backend;
use lagrange_lab::ui::{App, UiState};

fn frame(c: &mut Criterion) {
    let mut group = c.benchmark_group("app_frame");
    for (system, control) in [
        (SystemKind::Pulleys, ControlMode::OpenLoop),
        (SystemKind::Pendulum, ControlMode::OpenLoop),
        (SystemKind::Drone, ControlMode::Lqr),
        (SystemKind::Robot, ControlMode::Lqr),
    ] {
        let ctx = egui::Context::default();
        lagrange_lab::ui::install_fonts(&ctx);
        let (lab, _) = Lab::new(StartOptions { system, control, ..StartOptions::default() });
        let mut app = App::new(lab, UiState::new(Backend::None, false));
        let screen = egui::Rect::from_min_size(egui::Pos2::ZERO, egui::vec2(1280.0, 800.0));
        let input =
            || egui::RawInput { screen_rect: Some(screen), predicted_dt: 1.0 / 60.0, ..Default::default() };
        // Fill the plots' 10 s window first, as a user sees it after a while.
        for _ in 0..600 {
            let out = ctx.run_ui(input(), |ui| app.show(ui));
            let _ = ctx.tessellate(out.shapes, out.pixels_per_point);
        }
        group.bench_function(system.name(), |b| {
            b.iter(|| {
                let out = ctx.run_ui(input(), |ui| app.show(ui));
                ctx.tessellate(out.shapes, out.pixels_per_point)
            })
        });
    }
    group.finish();
}

criterion_group!(benches, frame);
criterion_main!(benches);
