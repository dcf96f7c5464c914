//! lagrange-lab: four classic Lagrangian-mechanics systems, one dynamics core, an interactive
//! wgpu + egui visualizer, and offscreen rendering for docs.

pub mod dynamics;
pub mod render;
pub mod scenario;

pub mod app;
#[cfg(not(target_arch = "wasm32"))]
pub mod cli;
pub mod offscreen;
