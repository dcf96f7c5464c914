//! The lab and the UI that draws it, together: what the native window, the page, offscreen
//! pictures of the app and the UI tests run, each frame.

use super::shell::UiState;
use crate::lab::Lab;

pub struct App {
    pub lab: Lab,
    pub ui: UiState,
}

impl App {
    pub fn new(lab: Lab, ui: UiState) -> Self {
        Self { lab, ui }
    }

    /// One frame: steps the lab by the frame's time, draws it, applies what the user did.
    pub fn show(&mut self, egui_ui: &mut egui::Ui) {
        self.ui.show(&mut self.lab, egui_ui);
    }

    /// The page's test hook (`window.lagrangeLab.state()`).
    pub fn state_json(&self, ctx: &egui::Context) -> String {
        self.ui.state_json(&self.lab, ctx)
    }
}
