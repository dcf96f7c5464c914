//! Offscreen rendering: the renderer (and any egui drawing, such as the app's panels) into a
//! texture, read back as RGBA. Works on a real GPU and on Mesa's software Vulkan (lavapipe) or
//! GL (llvmpipe). It knows the renderer, not the app: callers hand it a scene or a closure.

#[cfg(not(target_arch = "wasm32"))]
mod gpu;

#[cfg(not(target_arch = "wasm32"))]
pub use gpu::{Frame, Gpu, Offscreen};
