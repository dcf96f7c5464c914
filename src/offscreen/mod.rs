//! Offscreen rendering for docs: the app's renderer (and, with `--ui`, the app's egui panels)
//! into a texture, read back as RGBA. Works on a real GPU and on Mesa's software Vulkan
//! (lavapipe) or GL (llvmpipe).

#[cfg(not(target_arch = "wasm32"))]
pub mod cli;
#[cfg(not(target_arch = "wasm32"))]
mod gpu;

#[cfg(not(target_arch = "wasm32"))]
pub use gpu::{Frame, Gpu, Offscreen, app_for};
