//! wgpu rendering. Knows shapes, materials and cameras, not systems; draws into a
//! `&wgpu::TextureView`, so the window, offscreen snapshots and tests share one path.

//!
//! Without the `app` feature only the camera (a scenario carries one).

#[cfg(feature = "app")]
mod backend;
#[cfg(feature = "app")]
pub mod callback;
pub mod camera;
#[cfg(feature = "app")]
pub mod mesh;
#[cfg(feature = "app")]
pub mod renderer;
#[cfg(feature = "app")]
pub mod scene;

#[cfg(feature = "app")]
pub use backend::Backend;
pub use camera::OrbitCamera;
#[cfg(feature = "app")]
pub use renderer::Renderer;
#[cfg(feature = "app")]
pub use scene::{Color, Ground, Instance, Scene, Shape};
