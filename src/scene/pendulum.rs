//! Pivot, string, bob and a fading trail over a floor grid.

use glam::{Quat, Vec3};

use super::common::{BLUE, DARK, STEEL, View, floor};
use crate::dynamics::systems::Pendulum;
use crate::dynamics::systems::pendulum::state::{PHI, THETA};
use crate::render::Scene;

fn pivot(l: f32) -> Vec3 {
    Vec3::new(0.0, 0.0, 1.25 * l)
}

pub fn bob(params: &[f64], state: &[f64]) -> Vec3 {
    let l = Pendulum::from_params(params).l;
    let (theta, phi) = (state[THETA], state[PHI]);
    let r =
        Vec3::new((theta.sin() * phi.cos()) as f32, (theta.sin() * phi.sin()) as f32, -(theta.cos() as f32))
            * l as f32;
    pivot(l as f32) + r
}

pub fn build(view: &View<'_>, scene: &mut Scene) {
    let l = Pendulum::from_params(view.params).l as f32;
    let top = pivot(l);
    let b = bob(view.params, view.state);
    scene.ground = Some(floor([0.0, 0.0], 3.0 * l, 0.1 * l, 5.0));
    scene.cuboid(
        top + Vec3::new(0.0, 0.0, 0.03 * l),
        Vec3::new(0.25 * l, 0.25 * l, 0.02 * l),
        Quat::IDENTITY,
        STEEL,
    );
    scene.sphere(top, 0.015 * l, DARK);
    scene.rod(top, b, 0.004 * l, DARK);
    scene.sphere(b, 0.05 * l, BLUE);
    // Shadow-like marker straight below the bob, so depth reads at a glance.
    scene.disc(Vec3::new(b.x, b.y, 0.001), Vec3::Z, 0.04 * l, 0.001, [0.1, 0.1, 0.1, 0.35]);
    let n = view.trail.len();
    for (i, w) in view.trail.windows(2).enumerate() {
        let age = 1.0 - i as f32 / n.max(1) as f32;
        let alpha = (1.0 - age).powf(1.5) * 0.9;
        if alpha > 0.02 {
            scene.rod(w[0], w[1], 0.006 * l, [0.95, 0.45, 0.1, alpha]);
        }
    }
}
