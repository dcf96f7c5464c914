//! The central 3D view: the paint callback, orbit and zoom, labels, and "Save PNG".

use egui::{Sense, Ui};

use crate::app::LagrangeApp;
use crate::render::callback::SceneCallback;

pub fn view_ui(app: &mut LagrangeApp, ui: &mut Ui) {
    let (rect, response) = ui.allocate_exact_size(ui.available_size(), Sense::click_and_drag());
    app.view_rect = Some(rect);
    if std::mem::take(&mut app.shot_wanted) {
        app.shot_rect = Some(rect);
    }
    super::widgets::track(ui, "3D view", &response);
    let has_renderer = app.has_renderer;
    let session = app.session_mut();
    if response.dragged() {
        let d = response.drag_delta();
        session.camera.orbit(-d.x * 0.008, d.y * 0.008);
    }
    if response.hovered() {
        let (scroll, zoom) = ui.input(|i| (i.smooth_scroll_delta.y, i.zoom_delta()));
        if scroll != 0.0 {
            session.camera.zoom((-scroll * 0.002).exp());
        }
        if zoom != 1.0 {
            session.camera.zoom(1.0 / zoom);
        }
    }
    let x = session.sim.state();
    let u = session.sim.input();
    let setup = &session.setup;
    let scene =
        crate::scene::build_with(setup.system, &setup.params, &x, &u, &mut session.visuals, session.camera);
    let ppp = ui.ctx().pixels_per_point();
    let size_px =
        [((rect.width() * ppp).round() as u32).max(1), ((rect.height() * ppp).round() as u32).max(1)];
    let clip_from_world = scene.camera.clip_from_world(rect.width() / rect.height().max(1.0));

    if has_renderer {
        ui.painter().add(egui_wgpu::Callback::new_paint_callback(rect, SceneCallback { scene, size_px }));
    } else {
        ui.painter().rect_filled(rect, 0.0, egui::Color32::from_gray(160));
    }
    // Text labels (distance marks) drawn by egui at their projected positions.
    let view = crate::scene::View {
        system: setup.system,
        params: &setup.params,
        state: &x,
        input: &u,
        trail: &[],
        propeller_angle: 0.0,
    };
    for (world, text) in crate::scene::labels(&view) {
        let clip = clip_from_world * world.extend(1.0);
        if clip.w <= 0.0 {
            continue;
        }
        let ndc = clip.truncate() / clip.w;
        if ndc.x.abs() > 1.0 || ndc.y.abs() > 1.0 {
            continue;
        }
        let pos = egui::pos2(
            rect.left() + (ndc.x + 1.0) * 0.5 * rect.width(),
            rect.top() + (1.0 - ndc.y) * 0.5 * rect.height(),
        );
        ui.painter().text(
            pos,
            egui::Align2::CENTER_TOP,
            text,
            egui::FontId::proportional(12.0),
            egui::Color32::from_gray(30),
        );
    }
    // Over the view, not in a panel: a message must not move the layout (nor get into the PNG).
    if app.shot_rect.is_none()
        && let Some(text) = app.notice.clone()
    {
        egui::Area::new(egui::Id::unique("lagrange-lab notice"))
            .fixed_pos(rect.left_top() + egui::vec2(8.0, 8.0))
            .order(egui::Order::Foreground)
            .show(ui.ctx(), |ui| {
                egui::Frame::popup(ui.style()).show(ui, |ui| {
                    ui.horizontal(|ui| {
                        ui.label(egui::RichText::new(text).italics());
                        if super::widgets::button(ui, "Dismiss").clicked() {
                            app.notice = None;
                        }
                    });
                });
            });
    }
    deliver_png(app, ui.ctx());
}

/// Asks egui for a screenshot of this frame; [`deliver_png`] crops it to the view's rect in this
/// frame once it arrives.
pub fn request_png(app: &mut LagrangeApp, ctx: &egui::Context) {
    app.shot_wanted = true;
    let slot = app.pending_shot.clone();
    let repaint = ctx.clone();
    ctx.send_viewport_cmd(egui::ViewportCommand::Screenshot(egui::ScreenshotCallback::new(move |image| {
        if let Ok(mut s) = slot.lock() {
            *s = Some(image);
        }
        repaint.request_repaint();
    })));
}

fn deliver_png(app: &mut LagrangeApp, ctx: &egui::Context) {
    let image = app.pending_shot.lock().ok().and_then(|mut s| s.take());
    let Some(image) = image else { return };
    let Some(rect) = app.shot_rect.take() else { return };
    let ppp = ctx.pixels_per_point();
    let region = image.region(&rect, Some(ppp));
    let name = format!("lagrange-lab-{}-t{:.2}.png", app.session().setup.spec().name, app.session().sim.t());
    app.notice = Some(match crate::platform::save_png(&name, &region) {
        Ok(where_) => format!("saved {where_}"),
        Err(e) => format!("PNG not saved: {e}"),
    });
}
