//! lagrange-lab: four classic Lagrangian-mechanics systems, one dynamics core, an interactive
//! wgpu + egui visualizer, and offscreen rendering for docs.
//!
//! From the bottom up (each imports only from those before it; `docs/ARCHITECTURE.md` draws
//! it): `dynamics` is pure physics and control; `render` is wgpu and knows only shapes; `scene`
//! maps systems to shapes; `scenario` reads and writes setups; `lab` is the app's state, changed
//! only by actions; `platform` is what differs between the page and the window; `offscreen`
//! renders to memory; `ui` draws the lab with egui; `cli` and `web` (and `main.rs`) are the
//! front ends.
//!
//! Without the `app` feature only `dynamics`, `scenario` (with `render`'s camera, which a
//! scenario carries) and `map_job` are built: the module the page's map workers load.

#[cfg(all(feature = "app", not(target_arch = "wasm32")))]
pub mod cli;
pub mod dynamics;
#[cfg(feature = "app")]
pub mod lab;
pub mod map_job;
#[cfg(feature = "app")]
pub mod offscreen;
#[cfg(feature = "app")]
pub mod platform;
pub mod render;
pub mod scenario;
#[cfg(feature = "app")]
pub mod scene;
#[cfg(feature = "app")]
pub mod ui;
#[cfg(all(feature = "app", target_arch = "wasm32"))]
pub mod web;
