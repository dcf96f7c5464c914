//! Two wheels on an axle, the body rod and mass, the floor with distance marks, the motor
//! torque as an arc about the axle.

use glam::{Quat, Vec3};

use super::common::{ACCENT, BLUE, DARK, STEEL, View, floor};
use crate::dynamics::systems::Robot;
use crate::dynamics::systems::robot::state::{THETA1, THETA2};
use crate::render::Scene;

/// Half the distance between the wheels [m], at the least: a wheel larger than that spreads
/// them to `TRACK_PER_RADIUS r`, so that a body inside the wheels' circle (`r >= L`) shows
/// between them.
const TRACK: f32 = 0.12;
const TRACK_PER_RADIUS: f32 = 0.6;

/// Half the distance between the wheels [m] for wheel radius `r` [m].
fn track(r: f32) -> f32 {
    TRACK.max(TRACK_PER_RADIUS * r)
}

/// Whether the wheels hide the body from the side (the body's mass inside their circle).
pub fn hidden_from_the_side(robot: &Robot) -> bool {
    robot.l < robot.r + 0.045
}

pub fn build(view: &View<'_>, scene: &mut Scene) {
    let p = view.params;
    let robot = Robot::from_params(p);
    let (l, r) = (robot.l as f32, robot.r as f32);
    let x = view.state;
    // The wheel's turn within a turn, and its travel from the view's origin, in f64 first: as
    // f32, 183 km out, the spokes' angle stepped by a quarter radian and the wheel by 1.5 cm.
    let theta1 = libm::remainder(x[THETA1], std::f64::consts::TAU) as f32;
    let theta2 = x[THETA2] as f32;
    let tau = view.input.first().copied().unwrap_or(0.0) as f32;
    let travel = (robot.travel(x[THETA1]) - view.origin[0]) as f32;
    let axle = Vec3::new(travel, 0.0, r);
    let track = track(r);
    scene.ground = Some(floor([travel, 0.0], 4.0, 0.1, 10.0));

    // Wheels turn about +y: theta1 > 0 rolls toward +x.
    for side in [-1.0_f32, 1.0] {
        let c = axle + Vec3::Y * side * track;
        scene.disc(c, Vec3::Y, r, 0.025, [0.12, 0.12, 0.13, 1.0]);
        scene.disc(c, Vec3::Y, r * 0.75, 0.028, STEEL);
        let turn = Quat::from_rotation_y(theta1);
        for i in 0..3 {
            let spoke = turn * Quat::from_rotation_y(i as f32 * std::f32::consts::TAU / 3.0);
            let dir = spoke * Vec3::X;
            scene.cuboid(
                c + dir * r * 0.4 + Vec3::Y * side * 0.016,
                Vec3::new(r * 0.75, 0.004, r * 0.14),
                spoke,
                DARK,
            );
        }
    }
    scene.rod(axle - Vec3::Y * track, axle + Vec3::Y * track, 0.008, DARK);

    // Body: rod from the axle to the point mass, theta2 from upright toward +x.
    let tip = axle + Vec3::new(theta2.sin(), 0.0, theta2.cos()) * l;
    scene.rod(axle, tip, 0.012, STEEL);
    let chassis = Quat::from_rotation_y(theta2);
    scene.cuboid(axle + (tip - axle) * 0.35, Vec3::new(0.05, 0.16, 0.14), chassis, [0.25, 0.5, 0.3, 1.0]);
    scene.sphere(tip, 0.045, BLUE);

    // Motor torque on the wheel: an arc about the axle, 1 N m ~ 1 rad.
    scene.arc_arrow(
        axle + Vec3::Y * (track + 0.04),
        -Vec3::Y,
        r + 0.03,
        (tau * 1.0).clamp(-5.0, 5.0),
        0.004,
        ACCENT,
    );
    // Travel marker: a tick on the floor under the axle.
    scene.cuboid(Vec3::new(travel, -0.25, 0.001), Vec3::new(0.004, 0.06, 0.002), Quat::IDENTITY, ACCENT);
}

/// Metre marks along the floor near the robot.
pub fn labels(view: &View<'_>) -> Vec<(Vec3, String)> {
    let travel = Robot::from_params(view.params).travel(view.state[THETA1]);
    let first = (travel - 3.0).ceil();
    // Each mark where it is relative to the view's origin, its text the distance from zero.
    (0..7)
        .map(|k| first + f64::from(k))
        .map(|at| (Vec3::new((at - view.origin[0]) as f32, -0.25, 0.0), format!("{at} m")))
        .collect()
}
