//! What each system looks like: maps a system's parameters and state to shapes for the
//! renderer. The renderer itself knows nothing of systems; this is the only place that knows
//! both.

mod common;
mod drone;
mod pendulum;
mod pulleys;
mod robot;
mod visuals;

pub use common::View;
pub use visuals::Visuals;

use glam::Vec3;

use crate::dynamics::SystemKind;
use crate::dynamics::systems::robot::state::THETA1;
use crate::dynamics::systems::{Pendulum, Robot};
use crate::render::{OrbitCamera, Scene};

/// Builds the scene of one frame seen from `camera`, with its text labels.
pub fn build(view: &View<'_>, camera: OrbitCamera) -> Scene {
    let mut scene = Scene { camera, ..Scene::default() };
    match view.system {
        SystemKind::Pulleys => pulleys::build(view, &mut scene),
        SystemKind::Pendulum => pendulum::build(view, &mut scene),
        SystemKind::Drone => {
            drone::build(view, &mut scene);
            scene.labels = drone::labels(view);
        }
        SystemKind::Robot => {
            robot::build(view, &mut scene);
            scene.labels = robot::labels(view);
        }
    }
    scene
}

/// The view a system opens with.
pub fn default_camera(system: SystemKind, params: &[f64]) -> OrbitCamera {
    let (yaw, pitch, distance, target) = match system {
        SystemKind::Pulleys => {
            // As tall as the hold makes it (a soft spring hangs the mass far down).
            let subject = pulleys::subject(params, &SystemKind::Pulleys.default_state(params));
            (0.0, 0.12, 1.7 * (subject.z / 0.44).max(1.0), subject)
        }
        SystemKind::Pendulum => {
            let l = Pendulum::from_params(params).l as f32;
            (0.6, 0.3, 3.2 * l, Vec3::new(0.0, 0.0, 0.6 * l))
        }
        SystemKind::Drone => (0.35, 0.2, 0.9, Vec3::new(0.0, 0.0, 0.12)),
        SystemKind::Robot => (0.0, 0.18, 1.6, Vec3::new(0.0, 0.0, 0.25)),
    };
    OrbitCamera { yaw, pitch, distance, target, ..OrbitCamera::default() }
}

/// Where the camera target should be for a moving subject (the robot travels, the drone
/// climbs, the pulleys' mass can fly off); `None` when the subject stays put.
pub fn follow_target(system: SystemKind, params: &[f64], state: &[f64]) -> Option<Vec3> {
    match system {
        SystemKind::Robot => {
            Some(Vec3::new(Robot::from_params(params).travel(state[THETA1]) as f32, 0.0, 0.25))
        }
        SystemKind::Drone => Some(drone::subject(state)),
        SystemKind::Pulleys => Some(pulleys::subject(params, state)),
        SystemKind::Pendulum => None,
    }
}

/// What the drawing shows that the model does not stop (the pulleys' mass through its pulley),
/// in a sentence each.
pub fn caveats(view: &View<'_>) -> Vec<String> {
    match view.system {
        SystemKind::Pulleys => pulleys::caveats(view),
        _ => Vec::new(),
    }
}

/// The pendulum bob's position in the world [m].
pub fn bob_position(params: &[f64], state: &[f64]) -> Vec3 {
    pendulum::bob(params, state)
}
