//! Offscreen rendering for docs: the app's renderer into a texture, read back to PNG / GIF.

#[cfg(not(target_arch = "wasm32"))]
pub mod cli;
