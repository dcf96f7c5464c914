//! What each system looks like: maps a system's parameters and state to shapes for the
//! renderer. The renderer itself knows nothing of systems; this is the only place that knows
//! both.

mod drone;
mod pendulum;
mod pulleys;
mod robot;
mod visuals;

pub use visuals::Visuals;

use glam::Vec3;

use crate::dynamics::Model as _;
use crate::dynamics::SystemKind;
use crate::dynamics::systems::{Pendulum, Robot};
use crate::render::{Color, OrbitCamera, Scene};

/// Everything a frame of a system needs beyond the renderer's own state.
#[derive(Clone, Copy, Debug)]
pub struct View<'a> {
    pub system: SystemKind,
    /// Parameter values in declaration order.
    pub params: &'a [f64],
    /// Public state.
    pub state: &'a [f64],
    /// Inputs now.
    pub input: &'a [f64],
    /// Recent bob positions, oldest first (pendulum trail) [m, world frame].
    pub trail: &'a [Vec3],
    /// Drawn propeller angle [rad] (integrated from omega at a viewable rate by the caller).
    pub propeller_angle: f32,
}

/// Builds the scene of one frame seen from `camera`, with drawing memory from `visuals`.
pub fn build_with(
    system: SystemKind,
    params: &[f64],
    state: &[f64],
    input: &[f64],
    visuals: &mut Visuals,
    camera: OrbitCamera,
) -> Scene {
    let bob = if system == SystemKind::Pendulum { bob_position(params, state) } else { Vec3::ZERO };
    let propeller_angle = visuals.propeller_angle;
    let trail = visuals.trail(bob);
    build(&View { system, params, state, input, trail, propeller_angle }, camera)
}

/// Builds the scene of one frame seen from `camera`.
pub fn build(view: &View<'_>, camera: OrbitCamera) -> Scene {
    let mut scene = Scene { camera, ..Scene::default() };
    match view.system {
        SystemKind::Pulleys => pulleys::build(view, &mut scene),
        SystemKind::Pendulum => pendulum::build(view, &mut scene),
        SystemKind::Drone => drone::build(view, &mut scene),
        SystemKind::Robot => robot::build(view, &mut scene),
    }
    scene
}

/// The view a system opens with.
pub fn default_camera(system: SystemKind, params: &[f64]) -> OrbitCamera {
    match system {
        SystemKind::Pulleys => OrbitCamera {
            yaw: 0.0,
            pitch: 0.12,
            distance: 1.7,
            target: Vec3::new(0.15, 0.0, 0.4),
            ..OrbitCamera::default()
        },
        SystemKind::Pendulum => {
            let l = Pendulum::from_params(params).l as f32;
            OrbitCamera {
                yaw: 0.6,
                pitch: 0.3,
                distance: 3.2 * l,
                target: Vec3::new(0.0, 0.0, 0.6 * l),
                ..OrbitCamera::default()
            }
        }
        SystemKind::Drone => OrbitCamera {
            yaw: 0.35,
            pitch: 0.2,
            distance: 0.9,
            target: Vec3::new(0.0, 0.0, 0.12),
            ..OrbitCamera::default()
        },
        SystemKind::Robot => OrbitCamera {
            yaw: 0.0,
            pitch: 0.18,
            distance: 1.6,
            target: Vec3::new(0.0, 0.0, 0.25),
            ..OrbitCamera::default()
        },
    }
}

/// Where the camera target should be for a moving subject (the robot travels, the drone
/// climbs); `None` when the subject stays put.
pub fn follow_target(system: SystemKind, params: &[f64], state: &[f64]) -> Option<Vec3> {
    match system {
        SystemKind::Robot => Some(Vec3::new(Robot::from_params(params).travel(state[0]) as f32, 0.0, 0.25)),
        SystemKind::Drone => {
            Some(Vec3::new(0.0, 0.0, (state[3] + 0.5 * (state[1] - state[3])) as f32 + 0.05))
        }
        _ => None,
    }
}

/// The pendulum bob's position in the world [m].
pub fn bob_position(params: &[f64], state: &[f64]) -> Vec3 {
    pendulum::bob(params, state)
}

/// Points in the world worth a text label, with their labels (distance marks on the robot's
/// floor).
pub fn labels(view: &View<'_>) -> Vec<(Vec3, String)> {
    match view.system {
        SystemKind::Robot => robot::labels(view),
        _ => Vec::new(),
    }
}

pub(crate) const STEEL: Color = [0.55, 0.57, 0.6, 1.0];
pub(crate) const DARK: Color = [0.08, 0.08, 0.09, 1.0];
pub(crate) const ACCENT: Color = [0.9, 0.35, 0.08, 1.0];
pub(crate) const BLUE: Color = [0.1, 0.3, 0.8, 1.0];
pub(crate) const GROUND: Color = [0.78, 0.78, 0.74, 1.0];

/// Blue at 0, green at 1, red at 2 and above: for tension relative to its value at rest.
pub(crate) fn heat(t: f32) -> Color {
    let t = t.clamp(0.0, 2.0);
    if t < 1.0 {
        [0.05, 0.2 + 0.6 * t, 0.9 - 0.8 * t, 1.0]
    } else {
        [0.9 * (t - 1.0) + 0.05, 0.8 - 0.7 * (t - 1.0), 0.1, 1.0]
    }
}
