//! Two pulleys side by side, the elastic string across their tops, the rope and spring down
//! from pulley 1 to the mass. Pulley angles turn about +y (the view looks along +y).

use glam::{Quat, Vec3};

use super::common::{ACCENT, DARK, STEEL, View, floor, heat};
use crate::dynamics::systems::Pulleys;
use crate::dynamics::systems::pulleys::state::{THETA1, THETA2, X};
use crate::render::Scene;

const HUB: Vec3 = Vec3::new(0.0, 0.0, 0.75);
const SPAN: f32 = 0.45;
/// Drawn spring length at the hold [m].
const SPRING_AT_HOLD: f32 = 0.22;

pub fn build(view: &View<'_>, scene: &mut Scene) {
    let p = view.params;
    let Pulleys { m, r1, r2, k1, k2, g, .. } = Pulleys::from_params(p);
    let x = view.state;
    let (x_mass, theta1, theta2) = (x[X], x[THETA1], x[THETA2]);
    let tau = view.input.first().copied().unwrap_or(0.0);
    let weight = m * g;
    // Angles of the hold at x = 0, so the drawing is the same at any hold.
    let theta1_hold = (weight / k1) / r1;

    let (r1f, r2f) = (r1 as f32, r2 as f32);
    let c1 = HUB;
    let c2 = HUB + Vec3::new(SPAN, 0.0, r1f - r2f);
    scene.ground = Some(floor([0.2, 0.0], 3.0, 0.1, 10.0));

    // Support: a beam above, posts to the axles.
    scene.cuboid(
        HUB + Vec3::new(SPAN / 2.0, 0.08, 0.32),
        Vec3::new(SPAN + 0.35, 0.04, 0.03),
        Quat::IDENTITY,
        STEEL,
    );
    for c in [c1, c2] {
        scene.rod(c + Vec3::new(0.0, 0.08, 0.0), Vec3::new(c.x, 0.08, HUB.z + 0.32), 0.008, STEEL);
        scene.rod(c, c + Vec3::new(0.0, 0.09, 0.0), 0.006, DARK);
    }
    pulley(scene, c1, r1f, theta1 as f32, [0.75, 0.75, 0.78, 1.0]);
    pulley(scene, c2, r2f, theta2 as f32, [0.78, 0.72, 0.55, 1.0]);

    // The elastic string across the tops, coloured by its tension (m g at the hold).
    let string_tension = k2 * (r2 * theta2 - r1 * theta1);
    scene.rod(
        c1 + Vec3::new(0.0, 0.0, r1f),
        c2 + Vec3::new(0.0, 0.0, r2f),
        0.004,
        heat((string_tension / weight) as f32),
    );

    // Rope down the left of pulley 1 to the spring; its end rises by r1 theta1.
    let rope_top = c1 + Vec3::new(-r1f, 0.0, 0.0);
    let rope_end = Vec3::new(-r1f, 0.0, 0.42 + (r1 * (theta1 - theta1_hold)) as f32);
    scene.rod(rope_top, rope_end, 0.003, DARK);
    // The mass sits at its height x (top face 0.2 m above the floor at x = 0); the spring spans
    // the rest, SPRING_AT_HOLD long at the hold.
    let mass_top =
        Vec3::new(-r1f, 0.0, rope_end.z - SPRING_AT_HOLD + (x_mass - r1 * (theta1 - theta1_hold)) as f32);
    let spring_tension = k1 * (r1 * theta1 - x_mass);
    scene.spring(rope_end, mass_top, 0.025, 10, 0.003, heat((spring_tension / weight) as f32));
    let block = Vec3::new(0.12, 0.12, 0.09);
    scene.cuboid(mass_top - Vec3::new(0.0, 0.0, block.z / 2.0), block, Quat::IDENTITY, [0.2, 0.45, 0.7, 1.0]);

    // Torque on pulley 2: an arc whose length shows tau relative to the holding torque.
    let relative = (tau / (weight * r2)) as f32;
    scene.arc_arrow(
        c2 + Vec3::new(0.0, -0.02, 0.0),
        -Vec3::Y,
        r2f + 0.035,
        1.2 * relative.clamp(-3.0, 3.0),
        0.004,
        ACCENT,
    );
}

/// A disc with spokes, turned by `angle` about +y.
fn pulley(scene: &mut Scene, center: Vec3, radius: f32, angle: f32, color: [f32; 4]) {
    scene.disc(center, Vec3::Y, radius, 0.02, color);
    scene.disc(center, Vec3::Y, radius * 0.2, 0.03, DARK);
    let turn = Quat::from_rotation_y(angle);
    for i in 0..4 {
        let spoke = Quat::from_rotation_y(i as f32 * std::f32::consts::FRAC_PI_2) * turn;
        let dir = spoke * Vec3::X;
        scene.cuboid(
            center + dir * radius * 0.5 - Vec3::Y * 0.012,
            Vec3::new(radius * 0.9, 0.004, radius * 0.12),
            spoke,
            DARK,
        );
    }
}
