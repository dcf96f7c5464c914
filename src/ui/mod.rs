//! The egui front end: [`UiState`] draws the lab every frame (system tabs and run controls on
//! top, parameters and control on the left, plots and the event log at the bottom, the 3D view
//! in the middle). Panels read the lab and return [`crate::lab::Action`]s; the shell applies
//! them. What only the UI needs (the view's rect, a pending screenshot, the scenario editor,
//! notices) lives in [`UiState`].

mod analysis;
mod app;
mod controls;
mod equations;
mod plots;
pub mod portrait;
mod sampling;
mod shell;
mod style;
mod view;
pub mod widgets;

pub use app::App;
pub use plots::{PLOTS, plot_id};
pub use shell::{UiState, register_renderer};
pub use style::{ERROR_COLOR, install_fonts};
