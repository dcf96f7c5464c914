//! Unit meshes, generated once: a box, a cylinder, a sphere and a cone.

use bytemuck::{Pod, Zeroable};
use glam::Vec3;

/// A mesh vertex: position and normal in the shape's local frame.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct Vertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
}

/// Triangle lists with 16-bit indices.
#[derive(Clone, Debug, Default)]
pub struct MeshData {
    pub vertices: Vec<Vertex>,
    pub indices: Vec<u16>,
}

impl MeshData {
    fn push(&mut self, p: Vec3, n: Vec3) -> u16 {
        self.vertices.push(Vertex { position: p.to_array(), normal: n.to_array() });
        (self.vertices.len() - 1) as u16
    }
}

const SEGMENTS: usize = 32;

/// Cube of side 1 centred at the origin.
pub fn unit_box() -> MeshData {
    let mut m = MeshData::default();
    for axis in 0..3 {
        for sign in [-1.0_f32, 1.0] {
            let n = Vec3::from_array(std::array::from_fn(|i| if i == axis { sign } else { 0.0 }));
            let u = Vec3::from_array(std::array::from_fn(|i| if i == (axis + 1) % 3 { 0.5 } else { 0.0 }));
            let v = n.cross(u);
            let c = n * 0.5;
            let base = m.vertices.len() as u16;
            for (a, b) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                m.push(c + u * a + v * b * 1.0, n);
            }
            m.indices.extend_from_slice(&[base, base + 1, base + 2, base, base + 2, base + 3]);
        }
    }
    m
}

/// Cylinder of radius 1 along +z from z = 0 to z = 1, capped.
pub fn unit_cylinder() -> MeshData {
    let mut m = MeshData::default();
    let ring = |i: usize| {
        let a = i as f32 / SEGMENTS as f32 * std::f32::consts::TAU;
        Vec3::new(a.cos(), a.sin(), 0.0)
    };
    for i in 0..SEGMENTS {
        let (p0, p1) = (ring(i), ring(i + 1));
        let a = m.push(p0, p0);
        let b = m.push(p1, p1);
        let c = m.push(p1 + Vec3::Z, p1);
        let d = m.push(p0 + Vec3::Z, p0);
        m.indices.extend_from_slice(&[a, b, c, a, c, d]);
    }
    for (z, n) in [(0.0, -Vec3::Z), (1.0, Vec3::Z)] {
        let centre = m.push(Vec3::new(0.0, 0.0, z), n);
        for i in 0..SEGMENTS {
            let a = m.push(ring(i) + Vec3::Z * z, n);
            let b = m.push(ring(i + 1) + Vec3::Z * z, n);
            if z == 0.0 {
                m.indices.extend_from_slice(&[centre, b, a]);
            } else {
                m.indices.extend_from_slice(&[centre, a, b]);
            }
        }
    }
    m
}

/// Sphere of radius 1 centred at the origin.
pub fn unit_sphere() -> MeshData {
    let mut m = MeshData::default();
    let (rings, sectors) = (16, SEGMENTS);
    for r in 0..=rings {
        let theta = r as f32 / rings as f32 * std::f32::consts::PI;
        for s in 0..=sectors {
            let phi = s as f32 / sectors as f32 * std::f32::consts::TAU;
            let p = Vec3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos());
            m.push(p, p);
        }
    }
    let stride = (sectors + 1) as u16;
    for r in 0..rings as u16 {
        for s in 0..sectors as u16 {
            let a = r * stride + s;
            let b = a + stride;
            m.indices.extend_from_slice(&[a, b, a + 1, a + 1, b, b + 1]);
        }
    }
    m
}

/// Cone with base radius 1 at z = 0 and apex at z = 1, capped.
pub fn unit_cone() -> MeshData {
    let mut m = MeshData::default();
    let slope = std::f32::consts::FRAC_1_SQRT_2;
    for i in 0..SEGMENTS {
        let a0 = i as f32 / SEGMENTS as f32 * std::f32::consts::TAU;
        let a1 = (i + 1) as f32 / SEGMENTS as f32 * std::f32::consts::TAU;
        let am = 0.5 * (a0 + a1);
        let n = |a: f32| Vec3::new(a.cos() * slope, a.sin() * slope, slope);
        let p0 = m.push(Vec3::new(a0.cos(), a0.sin(), 0.0), n(a0));
        let p1 = m.push(Vec3::new(a1.cos(), a1.sin(), 0.0), n(a1));
        let apex = m.push(Vec3::Z, n(am));
        m.indices.extend_from_slice(&[p0, p1, apex]);
        let c = m.push(Vec3::ZERO, -Vec3::Z);
        let b0 = m.push(Vec3::new(a0.cos(), a0.sin(), 0.0), -Vec3::Z);
        let b1 = m.push(Vec3::new(a1.cos(), a1.sin(), 0.0), -Vec3::Z);
        m.indices.extend_from_slice(&[c, b1, b0]);
    }
    m
}
