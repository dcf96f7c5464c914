//! An orbit camera: yaw and pitch about a target, at a distance, perspective projection.
//! World frame: z up (gravity along -z), right-handed.

use glam::{Mat4, Vec3};

/// Where the camera looks from. Plain data, so scenario files can store it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrbitCamera {
    /// Angle about the vertical axis [rad], 0 looks along +y.
    pub yaw: f32,
    /// Elevation above the horizontal [rad], clamped to ±1.5.
    pub pitch: f32,
    /// Distance from the target [m].
    pub distance: f32,
    /// The point looked at [m].
    pub target: Vec3,
    /// Vertical field of view [rad] (default 0.8).
    pub fov_y: f32,
}

impl Default for OrbitCamera {
    fn default() -> Self {
        Self { yaw: 0.5, pitch: 0.35, distance: 3.0, target: Vec3::ZERO, fov_y: 0.8 }
    }
}

impl OrbitCamera {
    pub const MIN_DISTANCE: f32 = 0.05;
    pub const MAX_DISTANCE: f32 = 500.0;
    pub const MAX_PITCH: f32 = 1.5;

    /// The eye position [m].
    pub fn eye(&self) -> Vec3 {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        self.target + self.distance * Vec3::new(-sy * cp, -cy * cp, sp)
    }

    pub fn view_from_world(&self) -> Mat4 {
        glam::camera::rh::view::look_at_mat4(self.eye(), self.target, Vec3::Z)
    }

    /// Clip space from world for a viewport aspect ratio (width / height).
    pub fn clip_from_world(&self, aspect: f32) -> Mat4 {
        let near = (self.distance * 0.01).max(0.005);
        let far = self.distance * 50.0 + 50.0;
        // wgpu's clip space: z in [0, 1], y up (the DirectX convention).
        glam::camera::rh::proj::directx::perspective(self.fov_y, aspect.max(1e-3), near, far)
            * self.view_from_world()
    }

    /// Turns the camera by a mouse drag (radians).
    pub fn orbit(&mut self, d_yaw: f32, d_pitch: f32) {
        self.yaw += d_yaw;
        self.pitch = (self.pitch + d_pitch).clamp(-Self::MAX_PITCH, Self::MAX_PITCH);
    }

    /// Zooms by a factor (< 1 moves closer).
    pub fn zoom(&mut self, factor: f32) {
        self.distance = (self.distance * factor).clamp(Self::MIN_DISTANCE, Self::MAX_DISTANCE);
    }

    /// Whether every value is finite and in range.
    pub fn is_valid(&self) -> bool {
        self.yaw.is_finite()
            && self.pitch.is_finite()
            && self.pitch.abs() <= Self::MAX_PITCH
            && (Self::MIN_DISTANCE..=Self::MAX_DISTANCE).contains(&self.distance)
            && self.target.is_finite()
            && self.fov_y > 0.05
            && self.fov_y < 3.0
    }
}
