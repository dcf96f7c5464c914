//! wgpu rendering. Knows shapes, materials and cameras, not systems; draws into a
//! `&wgpu::TextureView`, so the window, offscreen snapshots and tests share one path.

mod backend;
pub mod callback;
pub mod camera;
pub mod mesh;
pub mod renderer;
pub mod scene;

pub use backend::Backend;
pub use camera::OrbitCamera;
pub use renderer::Renderer;
pub use scene::{Color, Ground, Instance, Scene, Shape};
