//! What the renderer draws: instances of unit shapes with transforms and colours, a camera, an
//! optional ground. Builders for composite shapes (rods, springs, arrows) live here too; what a
//! system looks like is decided elsewhere (`crate::scene`).

use glam::{Mat3, Mat4, Quat, Vec3};

use super::camera::OrbitCamera;

/// The unit meshes the renderer knows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shape {
    /// Cube of side 1 centred at the origin.
    Box,
    /// Radius 1 along +z from 0 to 1.
    Cylinder,
    /// Radius 1 about the origin.
    Sphere,
    /// Base radius 1 at z = 0, apex at z = 1.
    Cone,
}

impl Shape {
    pub const ALL: [Self; 4] = [Self::Box, Self::Cylinder, Self::Sphere, Self::Cone];

    pub fn index(self) -> usize {
        self as usize
    }
}

/// Linear RGBA; alpha < 1 draws in the transparent pass.
pub type Color = [f32; 4];

/// One drawn shape.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Instance {
    pub shape: Shape,
    pub world_from_local: Mat4,
    pub color: Color,
}

/// A horizontal ground plane with a metric grid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ground {
    /// Height of the plane [m].
    pub height: f32,
    /// Minor grid spacing [m].
    pub spacing: f32,
    /// A major line every this many minor cells.
    pub major_every: f32,
    /// Centre of the drawn square [m].
    pub center: [f32; 2],
    /// Half size of the drawn square [m]; it fades out toward the edge.
    pub extent: f32,
    pub color: Color,
}

/// One frame to draw.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    pub camera: OrbitCamera,
    pub instances: Vec<Instance>,
    pub ground: Option<Ground>,
    /// Linear RGB of the background.
    pub background: [f32; 3],
    /// Direction toward the key light.
    pub light_dir: Vec3,
    /// Text at points in the world (distance marks, say). The renderer draws shapes only; a
    /// caller with a text engine (the UI) draws these over the frame.
    pub labels: Vec<(Vec3, String)>,
}

impl Default for Scene {
    fn default() -> Self {
        Self {
            camera: OrbitCamera::default(),
            instances: Vec::new(),
            ground: None,
            background: [0.62, 0.70, 0.80],
            light_dir: Vec3::new(0.4, -0.6, 0.8).normalize(),
            labels: Vec::new(),
        }
    }
}

/// Rotation that takes +z to `dir` (normalized).
fn z_to(dir: Vec3) -> Quat {
    Quat::from_rotation_arc(Vec3::Z, dir)
}

impl Scene {
    pub fn push(&mut self, shape: Shape, world_from_local: Mat4, color: Color) {
        self.instances.push(Instance { shape, world_from_local, color });
    }

    /// A box with the given centre, full size and orientation.
    pub fn cuboid(&mut self, center: Vec3, size: Vec3, rotation: Quat, color: Color) {
        self.push(Shape::Box, Mat4::from_scale_rotation_translation(size, rotation, center), color);
    }

    pub fn sphere(&mut self, center: Vec3, radius: f32, color: Color) {
        self.push(
            Shape::Sphere,
            Mat4::from_scale_rotation_translation(Vec3::splat(radius), Quat::IDENTITY, center),
            color,
        );
    }

    /// A cylinder (rod) from `a` to `b`.
    pub fn rod(&mut self, a: Vec3, b: Vec3, radius: f32, color: Color) {
        let d = b - a;
        let len = d.length();
        if len < 1e-7 || !len.is_finite() {
            return;
        }
        let m = Mat4::from_scale_rotation_translation(Vec3::new(radius, radius, len), z_to(d / len), a);
        self.push(Shape::Cylinder, m, color);
    }

    /// A flat disc (short cylinder) centred at `center` with axis `axis`.
    pub fn disc(&mut self, center: Vec3, axis: Vec3, radius: f32, thickness: f32, color: Color) {
        let axis = axis.normalize();
        self.rod(center - axis * (thickness / 2.0), center + axis * (thickness / 2.0), radius, color);
    }

    /// An arrow from `a` to `b` with a cone head.
    pub fn arrow(&mut self, a: Vec3, b: Vec3, radius: f32, color: Color) {
        let d = b - a;
        let len = d.length();
        if len < 1e-6 || !len.is_finite() {
            return;
        }
        let dir = d / len;
        let head = (radius * 5.0).min(len * 0.5);
        self.rod(a, b - dir * head, radius, color);
        let m = Mat4::from_scale_rotation_translation(
            Vec3::new(radius * 2.5, radius * 2.5, head),
            z_to(dir),
            b - dir * head,
        );
        self.push(Shape::Cone, m, color);
    }

    /// A coil spring from `a` to `b`: `turns` turns of coil radius `radius`, wire `wire`.
    pub fn spring(&mut self, a: Vec3, b: Vec3, radius: f32, turns: usize, wire: f32, color: Color) {
        let d = b - a;
        let len = d.length();
        if len < 1e-6 || !len.is_finite() {
            return;
        }
        let axis = d / len;
        let u = axis.any_orthonormal_vector();
        let v = axis.cross(u);
        let steps = turns * 12;
        let point = |i: usize| {
            let s = i as f32 / steps as f32;
            let angle = s * turns as f32 * std::f32::consts::TAU;
            a + axis * (s * len) + (u * angle.cos() + v * angle.sin()) * radius
        };
        for i in 0..steps {
            self.rod(point(i), point(i + 1), wire, color);
        }
        for i in 0..=steps {
            if i % 3 == 0 {
                self.sphere(point(i), wire, color);
            }
        }
    }

    /// A curved arrow of `angle` radians about `axis` through `center` at `radius` (positive:
    /// counter-clockwise about `axis`).
    pub fn arc_arrow(&mut self, center: Vec3, axis: Vec3, radius: f32, angle: f32, wire: f32, color: Color) {
        if angle.abs() < 1e-3 || !angle.is_finite() {
            return;
        }
        let axis = axis.normalize();
        let u = axis.any_orthonormal_vector();
        let v = axis.cross(u);
        let steps = ((angle.abs() / 0.15) as usize).max(2);
        let point = |s: f32| center + (u * s.cos() + v * s.sin()) * radius;
        for i in 0..steps {
            let s0 = angle * i as f32 / steps as f32;
            let s1 = angle * (i + 1) as f32 / steps as f32;
            self.rod(point(s0), point(s1), wire, color);
        }
        let end = point(angle);
        let tangent = (u * -angle.sin() + v * angle.cos()) * angle.signum();
        self.arrow(end - tangent * wire * 0.5, end + tangent * wire * 6.0, wire, color);
    }
}

/// The normal matrix of a transform (inverse transpose of its linear part).
pub fn normal_matrix(m: &Mat4) -> Mat3 {
    Mat3::from_mat4(*m).inverse().transpose()
}
