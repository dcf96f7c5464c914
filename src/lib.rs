//! lagrange-lab: four classic Lagrangian-mechanics systems, one dynamics core, an interactive
//! wgpu + egui visualizer, and offscreen rendering for docs.
//!
//! `dynamics` is pure physics and control; `render` is wgpu and knows only shapes; `scene` maps
//! systems to shapes; `ui` and `app` are the egui front end; `offscreen` renders to files.

pub mod app;
#[cfg(not(target_arch = "wasm32"))]
pub mod cli;
pub mod dynamics;
pub mod offscreen;
pub mod platform;
pub mod render;
pub mod scenario;
pub mod scene;
pub mod ui;
#[cfg(target_arch = "wasm32")]
pub mod web;
