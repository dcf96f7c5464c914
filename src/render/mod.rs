//! wgpu rendering. Knows shapes, materials and cameras, not systems; draws into a
//! `&wgpu::TextureView`, so the window, offscreen snapshots and tests share one path.

pub mod camera;
