//! Load on the ground, spring-damper link, platform with motor and propeller, thrust arrow.

use glam::{Quat, Vec3};

use super::common::{ACCENT, DARK, STEEL, View, floor, heat};
use crate::dynamics::systems::Drone;
use crate::dynamics::systems::drone::state::{OMEGA, X_M, X_P};
use crate::render::Scene;

/// Drawn load thickness [m]; the link starts on its top face.
const LOAD_THICKNESS: f32 = 0.025;

pub fn build(view: &View<'_>, scene: &mut Scene) {
    let p = view.params;
    let Drone { kt, m, big_m, k, l, g, .. } = Drone::from_params(p);
    let x = view.state;
    let (omega, x_p, x_m) = (x[OMEGA], x[X_P] as f32, x[X_M] as f32);
    scene.ground = Some(floor([0.0, 0.0], 1.5, 0.05, 10.0));

    let load_top = Vec3::new(0.0, 0.0, x_m + LOAD_THICKNESS);
    scene.cuboid(
        Vec3::new(0.0, 0.0, x_m + LOAD_THICKNESS / 2.0),
        Vec3::new(0.16, 0.16, LOAD_THICKNESS),
        Quat::IDENTITY,
        [0.35, 0.36, 0.4, 1.0],
    );
    // The model is vertical and one-dimensional: the platform resting at the load's height sits
    // on the load, so it is drawn a load's thickness up.
    let platform_bottom = Vec3::new(0.0, 0.0, x_p + LOAD_THICKNESS);
    // Link: spring in the middle (coloured by its force relative to the load's weight), damper
    // beside it.
    let stretch = f64::from(x_p - x_m) - l;
    let tension = k * stretch / (big_m * g);
    if platform_bottom.z > load_top.z {
        scene.spring(load_top, platform_bottom, 0.018, 8, 0.0025, heat(tension as f32 + 1.0));
    } else {
        scene.rod(load_top, platform_bottom, 0.003, heat(tension as f32 + 1.0));
    }
    let side = Vec3::new(0.05, 0.0, 0.0);
    let mid = 0.5 * (load_top.z + platform_bottom.z);
    scene.rod(load_top + side, Vec3::new(side.x, 0.0, mid.max(load_top.z)), 0.008, DARK);
    scene.rod(
        Vec3::new(side.x, 0.0, (mid - 0.01).min(platform_bottom.z)),
        platform_bottom + side,
        0.004,
        STEEL,
    );

    // Platform, motor, propeller.
    let plate = Vec3::new(0.14, 0.09, 0.008);
    scene.cuboid(
        platform_bottom + Vec3::new(0.0, 0.0, plate.z / 2.0),
        plate,
        Quat::IDENTITY,
        [0.85, 0.85, 0.88, 1.0],
    );
    let motor_base = platform_bottom + Vec3::new(0.0, 0.0, plate.z);
    scene.rod(motor_base, motor_base + Vec3::new(0.0, 0.0, 0.035), 0.015, [0.15, 0.15, 0.18, 1.0]);
    let hub = motor_base + Vec3::new(0.0, 0.0, 0.045);
    scene.rod(hub - Vec3::Z * 0.01, hub, 0.004, STEEL);
    let spin = Quat::from_rotation_z(view.propeller_angle);
    for i in 0..2 {
        let blade =
            spin * Quat::from_rotation_z(i as f32 * std::f32::consts::PI) * Quat::from_rotation_x(0.25);
        scene.cuboid(hub + blade * Vec3::new(0.055, 0.0, 0.0), Vec3::new(0.11, 0.018, 0.003), blade, ACCENT);
    }
    let blur = ((omega.abs() / 800.0) as f32).clamp(0.0, 1.0);
    if blur > 0.05 {
        scene.disc(hub, Vec3::Z, 0.115, 0.002, [0.9, 0.5, 0.2, 0.35 * blur]);
    }
    // Thrust arrow: 0.15 m is the weight of the whole drone.
    let thrust = kt * omega * omega.abs();
    let scale = (thrust / ((m + big_m) * g)) as f32 * 0.15;
    if scale.abs() > 0.003 {
        scene.arrow(hub + Vec3::Z * 0.01, hub + Vec3::Z * (0.01 + scale), 0.004, [0.1, 0.6, 0.2, 1.0]);
    }
}

/// Height marks beside the drone, every 0.1 m (every metre when it is high up): the only
/// reference for its altitude once the ground is out of view.
pub fn labels(view: &View<'_>) -> Vec<(Vec3, String)> {
    let (x_p, x_m) = (view.state[X_P], view.state[X_M]);
    let step = if x_p > 5.0 { 1.0 } else { 0.1 };
    let (lo, hi) = ((x_m - 0.3).max(0.0), x_p + 0.4);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last)
        .take(40)
        .map(|k| {
            let h = k as f64 * step;
            (Vec3::new(-0.2, 0.0, h as f32), format!("{} m", crate::dynamics::format::fmt_short(h, 3)))
        })
        .collect()
}

/// The point the camera keeps in view: between the load and the platform.
pub fn subject(state: &[f64]) -> Vec3 {
    Vec3::new(0.0, 0.0, (state[X_M] + 0.5 * (state[X_P] - state[X_M])) as f32 + 0.05)
}

/// The middle of the drawn load and of the drawn platform [m].
pub fn bodies(state: &[f64]) -> (Vec3, Vec3) {
    let (x_p, x_m) = (state[X_P] as f32, state[X_M] as f32);
    (Vec3::new(0.0, 0.0, x_m + LOAD_THICKNESS / 2.0), Vec3::new(0.0, 0.0, x_p + LOAD_THICKNESS + 0.004))
}
