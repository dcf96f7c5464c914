//! Drawing memory carried between frames: the pendulum's trail and the propeller's drawn angle.
//! The app and offscreen recording update it the same way, so their frames match.

use std::collections::VecDeque;

use glam::Vec3;

use crate::dynamics::SystemKind;
use crate::dynamics::systems::drone::state::OMEGA;

/// Length of the pendulum trail [s of simulated time].
pub const TRAIL_SECONDS: f64 = 3.0;
/// Trail points per second of simulated time.
const TRAIL_RATE: f64 = 60.0;

#[derive(Clone, Debug, Default)]
pub struct Visuals {
    /// Recent bob positions with their times, oldest first.
    trail: VecDeque<(f64, Vec3)>,
    /// Drawn propeller angle [rad].
    pub propeller_angle: f32,
    last_t: Option<f64>,
}

impl Visuals {
    /// Forgets the past (after a reset or a jump of the state).
    pub fn clear(&mut self) {
        *self = Self::default();
    }

    /// Records the state at simulated time `t`.
    pub fn update(&mut self, system: SystemKind, params: &[f64], state: &[f64], t: f64) {
        let dt = match self.last_t {
            Some(last) if t >= last => t - last,
            _ => {
                self.trail.clear();
                0.0
            }
        };
        if system == SystemKind::Drone {
            // A real rotor (~1100 rad/s) would alias to a random angle every frame; draw it
            // turning at a readable speed that still grows with omega and shows its direction.
            let omega = state[OMEGA];
            let drawn_rate = 25.0 * (omega / 400.0).tanh();
            self.propeller_angle =
                ((f64::from(self.propeller_angle) + drawn_rate * dt) % std::f64::consts::TAU) as f32;
        }
        if system == SystemKind::Pendulum {
            let due = self.trail.back().is_none_or(|(last, _)| t - last >= 1.0 / TRAIL_RATE - 1e-9);
            if due {
                self.trail.push_back((t, super::pendulum::bob(params, state)));
            }
            while self.trail.front().is_some_and(|(t0, _)| t - t0 > TRAIL_SECONDS) {
                self.trail.pop_front();
            }
        }
        self.last_t = Some(t);
    }

    /// Trail points, oldest first, ending at `current` (the bob now).
    pub fn trail(&self, current: Vec3) -> Vec<Vec3> {
        self.trail.iter().map(|(_, p)| *p).chain(std::iter::once(current)).collect()
    }
}
