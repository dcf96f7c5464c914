//! The central 3D view: the paint callback, orbit and zoom, text labels, and "Save PNG".

use std::sync::{Arc, Mutex};

use egui::{Sense, Ui};

use crate::lab::{Action, Session};
use crate::render::callback::SceneCallback;

/// How near a body's handle a drag must start to hold it [points].
const GRAB_RADIUS: f32 = 28.0;

/// A screenshot requested by "Save PNG", delivered by egui a frame later.
type PendingShot = Arc<Mutex<Option<Arc<egui::ColorImage>>>>;

/// What the view keeps between frames.
#[derive(Default)]
pub struct ViewState {
    /// Where the view was last drawn [points].
    rect: Option<egui::Rect>,
    /// "Save PNG" was pressed: the next drawing records its rect for the crop.
    shot_wanted: bool,
    /// The view's rect in the frame the screenshot shows (the layout may move a frame later).
    shot_rect: Option<egui::Rect>,
    pending_shot: PendingShot,
    /// The handle a drag holds, while the pointer holds one.
    dragging: Option<&'static str>,
    /// Where each body's handle was drawn [points] (the page's test hook reports them).
    handles: Vec<(&'static str, egui::Pos2)>,
}

impl ViewState {
    pub fn rect(&self) -> Option<egui::Rect> {
        self.rect
    }

    /// Where each body's handle was drawn last frame [points].
    pub fn handles(&self) -> &[(&'static str, egui::Pos2)] {
        &self.handles
    }

    /// Whether a screenshot is on its way (notices stay out of it).
    pub fn shot_pending(&self) -> bool {
        self.shot_rect.is_some() || self.shot_wanted
    }

    /// A drag that starts on a body pulls it (a spring to the pointer); anywhere else, or with
    /// Shift, Ctrl or Alt held, or with another button, it orbits the camera.
    fn drag_or_orbit(
        &mut self,
        session: &Session,
        rect: egui::Rect,
        response: &egui::Response,
        ui: &Ui,
        actions: &mut Vec<Action>,
    ) {
        let setup = session.setup();
        let camera = session.camera();
        let clip_from_world = camera.clip_from_world(rect.width() / rect.height().max(1.0));
        let to_screen = |world: glam::Vec3| -> Option<egui::Pos2> {
            let clip = clip_from_world * world.extend(1.0);
            (clip.w > 0.0).then(|| {
                let ndc = clip.truncate() / clip.w;
                egui::pos2(
                    rect.left() + (ndc.x + 1.0) * 0.5 * rect.width(),
                    rect.top() + (1.0 - ndc.y) * 0.5 * rect.height(),
                )
            })
        };
        let handles = crate::scene::handles(setup.system, &setup.params, &session.sim().state());
        self.handles = handles.iter().filter_map(|h| to_screen(h.position).map(|p| (h.name, p))).collect();
        let modifiers = ui.input(|i| i.modifiers);
        let plain = !(modifiers.shift || modifiers.ctrl || modifiers.alt || modifiers.command);
        // Where the press began: a drag is recognised only once the pointer has moved a little.
        let pressed_at = ui.input(|i| i.pointer.press_origin()).or(response.interact_pointer_pos());
        if response.drag_started_by(egui::PointerButton::Primary)
            && plain
            && let Some(pointer) = pressed_at
        {
            self.dragging = self
                .handles
                .iter()
                .map(|(name, p)| (*name, p.distance(pointer)))
                .filter(|(_, d)| *d <= GRAB_RADIUS)
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .map(|(name, _)| name);
        }
        let Some(name) = self.dragging else {
            if response.dragged() {
                let d = response.drag_delta();
                actions.push(Action::Orbit { yaw: -d.x * 0.008, pitch: d.y * 0.008 });
            }
            return;
        };
        if response.drag_stopped() || !response.dragged() {
            self.dragging = None;
            actions.push(Action::Drag(None));
            return;
        }
        let (Some(pointer), Some(h)) =
            (response.interact_pointer_pos(), handles.iter().find(|h| h.name == name))
        else {
            return;
        };
        // The point under the pointer in the plane through the body that faces the camera.
        let inverse = clip_from_world.inverse();
        let ndc = glam::Vec2::new(
            (pointer.x - rect.left()) / rect.width() * 2.0 - 1.0,
            1.0 - (pointer.y - rect.top()) / rect.height() * 2.0,
        );
        let near = inverse.project_point3(ndc.extend(0.0));
        let far = inverse.project_point3(ndc.extend(1.0));
        let normal = (camera.target - camera.eye()).normalize_or_zero();
        let direction = far - near;
        let denominator = direction.dot(normal);
        if denominator.abs() > 1e-9 {
            let target = near + direction * ((h.position - near).dot(normal) / denominator);
            if target.is_finite() {
                actions.push(Action::Drag(Some(crate::lab::Drag { handle: name, target })));
            }
        }
    }

    /// Draws the session's scene into the available space; drags orbit, scroll and pinch zoom.
    /// `render_scale`: the fraction of the view's pixels the scene is rendered at.
    pub fn show(
        &mut self,
        session: &Session,
        has_renderer: bool,
        render_scale: f32,
        ui: &mut Ui,
        actions: &mut Vec<Action>,
    ) {
        let (rect, response) = ui.allocate_exact_size(ui.available_size(), Sense::click_and_drag());
        self.rect = Some(rect);
        if std::mem::take(&mut self.shot_wanted) {
            self.shot_rect = Some(rect);
        }
        super::widgets::track(ui, "3D view", &response);
        self.drag_or_orbit(session, rect, &response, ui, actions);
        if response.hovered() {
            let (scroll, zoom) = ui.input(|i| (i.smooth_scroll_delta.y, i.zoom_delta()));
            if scroll != 0.0 {
                actions.push(Action::Zoom((-scroll * 0.002).exp()));
            }
            if zoom != 1.0 {
                actions.push(Action::Zoom(1.0 / zoom));
            }
        }
        let mut scene = session.scene();
        let ppp = ui.ctx().pixels_per_point() * render_scale;
        let size_px =
            [((rect.width() * ppp).round() as u32).max(1), ((rect.height() * ppp).round() as u32).max(1)];
        let clip_from_world = scene.camera.clip_from_world(rect.width() / rect.height().max(1.0));
        let labels = std::mem::take(&mut scene.labels);
        let mut caveats = session.caveats();
        let setup = session.setup();
        let x = session.sim().state();
        if !session.follow()
            && let Some(subject) = crate::scene::follow_target(setup.system, &setup.params, &x)
        {
            // (In the world's frame: the scene's camera is about the scene's origin.)
            let world_clip = session.camera().clip_from_world(rect.width() / rect.height().max(1.0));
            let clip = world_clip * subject.extend(1.0);
            let inside = clip.w > 0.0 && (clip.truncate() / clip.w).truncate().abs().max_element() <= 1.0;
            if !inside {
                caveats.push("out of view: turn on \"follow the subject\" (View) or reset the view".into());
            }
        }
        if has_renderer {
            ui.painter().add(egui_wgpu::Callback::new_paint_callback(rect, SceneCallback { scene, size_px }));
        } else {
            ui.painter().rect_filled(rect, 0.0, egui::Color32::from_gray(160));
        }
        // Text labels (distance marks) drawn by egui at their projected positions.
        for (world, text) in labels {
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
        // What the model does not describe, over the view's top right (not in a panel: the
        // layout must not move, and not in a saved picture).
        if !caveats.is_empty() && !self.shot_pending() {
            egui::Area::new(egui::Id::unique("lagrange-lab caveats"))
                .pivot(egui::Align2::RIGHT_TOP)
                .fixed_pos(rect.right_top() + egui::vec2(-8.0, 8.0))
                .order(egui::Order::Foreground)
                .show(ui.ctx(), |ui| {
                    egui::Frame::popup(ui.style()).show(ui, |ui| {
                        ui.set_max_width(0.45 * rect.width());
                        for caveat in &caveats {
                            ui.colored_label(super::style::WARNING_COLOR, caveat.as_str());
                        }
                    });
                });
        }
    }

    /// Asks egui for a screenshot of the next frame; [`ViewState::take_png`] crops it to the
    /// view's rect in that frame once it arrives.
    pub fn request_png(&mut self, ctx: &egui::Context) {
        self.shot_wanted = true;
        let slot = self.pending_shot.clone();
        let repaint = ctx.clone();
        ctx.send_viewport_cmd(egui::ViewportCommand::Screenshot(egui::ScreenshotCallback::new(
            move |image| {
                if let Ok(mut s) = slot.lock() {
                    *s = Some(image);
                }
                repaint.request_repaint();
            },
        )));
    }

    /// Saves a screenshot that has arrived; returns what to tell the user.
    pub fn take_png(&mut self, session: &Session, ctx: &egui::Context) -> Option<String> {
        let image = self.pending_shot.lock().ok().and_then(|mut s| s.take())?;
        let rect = self.shot_rect.take()?;
        let region = image.region(&rect, Some(ctx.pixels_per_point()));
        let name = format!("lagrange-lab-{}-t{:.2}.png", session.setup().spec().name, session.sim().t());
        Some(match crate::platform::save_png(&name, &region) {
            Ok(where_) => format!("saved {where_}"),
            Err(e) => format!("PNG not saved: {e}"),
        })
    }
}
