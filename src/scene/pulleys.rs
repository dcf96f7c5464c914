//! Two pulleys side by side, the elastic string across their tops, the rope and spring down
//! from pulley 1 to the mass. Pulley angles turn about +y (the view looks along +y).

use glam::{Quat, Vec3};

use super::common::{ACCENT, DARK, STEEL, View, floor, heat};
use crate::dynamics::systems::Pulleys;
use crate::dynamics::systems::pulleys::state::{THETA1, THETA2, X};
use crate::render::Scene;

const SPAN: f32 = 0.45;
/// Drawn natural length of the spring [m]; at the hold it is longer by its stretch `m g / k1`.
const SPRING_REST: f32 = 0.1;
/// Height of the mass's top face at `x = 0` [m].
const MASS_AT_ZERO: f32 = 0.2;
/// The mass's block [m].
const BLOCK: Vec3 = Vec3::new(0.12, 0.12, 0.09);

/// Where the drawing puts things [m]. The mass is drawn at its height (`MASS_AT_ZERO + x`) and
/// the spring at its length (`SPRING_REST` plus its stretch), so pulley 1 sits as high above the
/// floor as the hold needs: a soft spring hangs the mass far below it.
struct Geometry {
    /// Centres of pulleys 1 and 2.
    c1: Vec3,
    c2: Vec3,
    /// Where the rope leaves pulley 1, and its end at the spring.
    rope_top: Vec3,
    rope_end: Vec3,
    /// The middle of the mass's top face.
    mass_top: Vec3,
}

impl Geometry {
    fn new(p: &Pulleys, state: &[f64]) -> Self {
        let (r1, r2) = (p.r1 as f32, p.r2 as f32);
        let stretch_at_hold = (p.m * p.g / p.k1) as f32;
        let c1 = Vec3::new(0.0, 0.0, MASS_AT_ZERO + SPRING_REST + stretch_at_hold + 0.33);
        let c2 = c1 + Vec3::new(SPAN, 0.0, r1 - r2);
        // The rope end rises by r1 theta1 (theta1's zero is where the spring has its natural
        // length with the mass at x = 0).
        let rope_end = Vec3::new(-r1, 0.0, MASS_AT_ZERO + SPRING_REST + (p.r1 * state[THETA1]) as f32);
        let mass_top = Vec3::new(-r1, 0.0, MASS_AT_ZERO + state[X] as f32);
        Self { c1, c2, rope_top: c1 + Vec3::new(-r1, 0.0, 0.0), rope_end, mass_top }
    }
}

pub fn build(view: &View<'_>, scene: &mut Scene) {
    let p = Pulleys::from_params(view.params);
    let Pulleys { m, r1, r2, k1, k2, g, .. } = p;
    let x = view.state;
    let (x_mass, theta1, theta2) = (x[X], x[THETA1], x[THETA2]);
    let tau = view.input.first().copied().unwrap_or(0.0);
    let weight = m * g;
    let Geometry { c1, c2, rope_top, rope_end, mass_top } = Geometry::new(&p, x);
    let (r1f, r2f) = (r1 as f32, r2 as f32);
    scene.ground = Some(floor([0.2, 0.0], 3.0_f32.max(c1.z * 2.0), 0.1, 10.0));

    // Support: a beam above, posts to the axles.
    scene.cuboid(
        c1 + Vec3::new(SPAN / 2.0, 0.08, 0.32),
        Vec3::new(SPAN + 0.35, 0.04, 0.03),
        Quat::IDENTITY,
        STEEL,
    );
    for c in [c1, c2] {
        scene.rod(c + Vec3::new(0.0, 0.08, 0.0), Vec3::new(c.x, 0.08, c1.z + 0.32), 0.008, STEEL);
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

    // Rope down the left of pulley 1 to the spring, the spring to the mass.
    scene.rod(rope_top, rope_end, 0.003, DARK);
    let spring_tension = k1 * (r1 * theta1 - x_mass);
    scene.spring(rope_end, mass_top, 0.025, 10, 0.003, heat((spring_tension / weight) as f32));
    scene.cuboid(mass_top - Vec3::new(0.0, 0.0, BLOCK.z / 2.0), BLOCK, Quat::IDENTITY, [0.2, 0.45, 0.7, 1.0]);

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

/// What the drawing shows that the model does not stop: the mass through pulley 1, or below
/// the floor (the model has neither).
pub fn caveats(view: &View<'_>) -> Vec<String> {
    let p = Pulleys::from_params(view.params);
    let g = Geometry::new(&p, view.state);
    let mut out = Vec::new();
    if g.mass_top.z > g.c1.z - p.r1 as f32 {
        out.push("the mass has risen to pulley 1: the model has no pulley to stop it".to_string());
    }
    if g.mass_top.z - BLOCK.z < 0.0 {
        out.push("the mass is below the floor: the model has no floor".to_string());
    }
    out
}

/// The point the camera keeps in view: between pulley 1 and the mass.
pub fn subject(params: &[f64], state: &[f64]) -> Vec3 {
    let g = Geometry::new(&Pulleys::from_params(params), state);
    Vec3::new(0.15, 0.0, 0.5 * (g.c1.z + g.mass_top.z))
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

/// The middle of the drawn mass [m].
pub fn mass_centre(params: &[f64], state: &[f64]) -> Vec3 {
    Geometry::new(&Pulleys::from_params(params), state).mass_top - Vec3::new(0.0, 0.0, BLOCK.z / 2.0)
}
