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
        SystemKind::Robot => {
            let scale = robot_scale(params);
            // From the side, but turned and from higher up where the wheels would hide the body
            // (it then shows between them).
            let (yaw, pitch) = if robot::hidden_from_the_side(&Robot::from_params(params)) {
                (1.1, 0.3)
            } else {
                (0.0, 0.18)
            };
            (yaw, pitch, 1.6 * scale, Vec3::new(0.0, 0.0, 0.25 * scale))
        }
    };
    OrbitCamera { yaw, pitch, distance, target, ..OrbitCamera::default() }
}

/// The robot's size `r + L` against the default one's (1 for the defaults): its view grows with
/// it, so that a wheel of half a metre (`r >= L`, the body hanging inside it) does not fill the
/// view.
fn robot_scale(params: &[f64]) -> f32 {
    let size = |p: &[f64]| {
        let robot = Robot::from_params(p);
        robot.r + robot.l
    };
    let scale = size(params) / size(&SystemKind::Robot.spec().default_params());
    if scale.is_finite() && scale > 0.0 { scale as f32 } else { 1.0 }
}

/// Distance between two of the points [`render_origin`] takes [m]: a whole number of the floor
/// grid's major cells (1 m), so that the grid drawn about one lies where it lies about zero.
const ORIGIN_STEP: f64 = 10.0;

/// The world point to draw at the renderer's origin [m] ([`View::origin`]): for the robot, its
/// travel to the nearest ten metres; zero for the rest, which stay within a few kilometres.
/// The renderer works in f32, whose steps are 1.5 cm at 183 km: the floor's grid of 10 cm fell
/// apart there, and the wheel's spokes jumped.
pub fn render_origin(system: SystemKind, params: &[f64], state: &[f64]) -> [f64; 3] {
    match system {
        SystemKind::Robot => {
            let travel = Robot::from_params(params).travel(state[THETA1]);
            let x = (travel / ORIGIN_STEP).round() * ORIGIN_STEP;
            [if x.is_finite() { x } else { 0.0 }, 0.0, 0.0]
        }
        _ => [0.0; 3],
    }
}

/// Where the camera target should be for a moving subject (the robot travels, the drone
/// climbs, the pulleys' mass can fly off); `None` when the subject stays put.
pub fn follow_target(system: SystemKind, params: &[f64], state: &[f64]) -> Option<Vec3> {
    match system {
        SystemKind::Robot => {
            let height = 0.25 * robot_scale(params);
            Some(Vec3::new(Robot::from_params(params).travel(state[THETA1]) as f32, 0.0, height))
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

/// A point of a body that a drag with the pointer pulls on.
#[derive(Clone, Debug, PartialEq)]
pub struct Handle {
    /// `body`, `bob`, `load`, `platform`, `mass`.
    pub name: &'static str,
    /// Where it is drawn [m].
    pub position: Vec3,
    /// How it moves per unit of each forced coordinate ([`SystemKind::forced`]): a force `F`
    /// on it is the generalized force `J_i . F` on coordinate `i`.
    pub jacobian: Vec<Vec3>,
    /// Its velocity [m/s].
    pub velocity: Vec3,
    /// The mass that moves with it [kg] (what a drag spring is tuned to).
    pub mass: f64,
}

/// The points of a system's bodies that a drag pulls on, in the drawing's world frame.
pub fn handles(system: SystemKind, params: &[f64], state: &[f64]) -> Vec<Handle> {
    let up = Vec3::Z;
    match system {
        SystemKind::Robot => {
            let robot = Robot::from_params(params);
            let (l, r) = (robot.l, robot.r);
            let (theta1, theta2, w1, w2) = (state[0], state[1], state[2], state[3]);
            let (s, c) = theta2.sin_cos();
            let position = Vec3::new((r * theta1 + l * s) as f32, 0.0, (r + l * c) as f32);
            let jacobian =
                vec![Vec3::new(r as f32, 0.0, 0.0), Vec3::new((l * c) as f32, 0.0, (-l * s) as f32)];
            let velocity = Vec3::new((r * w1 + l * c * w2) as f32, 0.0, (-l * s * w2) as f32);
            vec![Handle { name: "body", position, jacobian, velocity, mass: robot.m2 }]
        }
        SystemKind::Drone => {
            let d = crate::dynamics::systems::Drone::from_params(params);
            let (load, platform) = drone::bodies(state);
            let zero = Vec3::ZERO;
            vec![
                Handle {
                    name: "load",
                    position: load,
                    jacobian: vec![zero, up],
                    velocity: up * state[4] as f32,
                    mass: d.big_m,
                },
                Handle {
                    name: "platform",
                    position: platform,
                    jacobian: vec![up, zero],
                    velocity: up * state[2] as f32,
                    mass: d.m,
                },
            ]
        }
        SystemKind::Pulleys => {
            let p = crate::dynamics::systems::Pulleys::from_params(params);
            let position = pulleys::mass_centre(params, state);
            let jacobian = vec![up, Vec3::ZERO, Vec3::ZERO];
            vec![Handle { name: "mass", position, jacobian, velocity: up * state[3] as f32, mass: p.m }]
        }
        SystemKind::Pendulum => {
            let p = Pendulum::from_params(params);
            let (theta, phi, wt, wp) = (state[0], state[1], state[2], state[3]);
            let (st, ct) = theta.sin_cos();
            let (sp, cp) = phi.sin_cos();
            let velocity = Vec3::new(
                (p.l * (ct * cp * wt - st * sp * wp)) as f32,
                (p.l * (ct * sp * wt + st * cp * wp)) as f32,
                (p.l * st * wt) as f32,
            );
            // Its forced coordinates are the bob's horizontal position itself.
            let jacobian = vec![Vec3::X, Vec3::Y];
            vec![Handle { name: "bob", position: bob_position(params, state), jacobian, velocity, mass: p.m }]
        }
    }
}

/// The generalized forces (one per forced coordinate) of a spring-damper that pulls `handle`
/// towards `target` [m]: stiff enough to move the body within about a tenth of a second, damped
/// near critically, and at most three times the body's weight. Returns the forces and the
/// Cartesian force [N].
pub fn drag_forces(handle: &Handle, target: Vec3, g: f64) -> (Vec<f64>, Vec3) {
    // 1.5 Hz, damping ratio 0.7.
    let omega = std::f64::consts::TAU * 1.5;
    let (k, c) = (handle.mass * omega * omega, 2.0 * 0.7 * handle.mass * omega);
    let stretch = (target - handle.position).as_dvec3();
    let mut force = stretch * k - handle.velocity.as_dvec3() * c;
    let limit = 3.0 * handle.mass * g;
    if force.length() > limit {
        force *= limit / force.length();
    }
    let generalized = handle.jacobian.iter().map(|j| j.as_dvec3().dot(force)).collect();
    (generalized, force.as_vec3())
}

/// The pendulum bob's position in the world [m].
pub fn bob_position(params: &[f64], state: &[f64]) -> Vec3 {
    pendulum::bob(params, state)
}
