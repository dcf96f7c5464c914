//! `pendulum`: a spherical pendulum, a bob on a taut string (docs/physics.md, section 2).
//!
//! `theta, phi` are singular at the bottom (`theta = 0`), where a planar swing passes straight
//! through. So the integrated state is the bob's Cartesian position and velocity relative to the
//! pivot (z up), constrained to the sphere `|r| = l` by the string tension, and `theta, phi` are
//! computed from it for reporting, with `phi` unwrapped along the trajectory.

use std::f64::consts::{PI, TAU};

use libm::{atan2, sqrt};
use nalgebra::DMatrix;

use crate::dynamics::error::Result;
use crate::dynamics::model::{External, Forced, LinearModel, Model};
use crate::dynamics::spec::{Quantity, Range, SystemSpec, declare_system};
use crate::dynamics::trig::{cos, sin};

declare_system! {
    /// Parameters of the spherical pendulum (SI units).
    pub struct Pendulum { external: External = External::none }
    "pendulum": "a spherical pendulum: a bob on a taut string, free to swing in 3D";
    states {
        THETA "theta": "rad" = 0.8, Range::closed(0.0, PI), "angle from the downward vertical";
        PHI "phi": "rad" = 0.0, Range::any(), "azimuth";
        THETA_DOT "theta_dot": "rad/s" = 0.0, Range::any(), "rate of theta";
        PHI_DOT "phi_dot": "rad/s" = 2.0, Range::any(), "rate of phi";
    }
    inputs {}
    parameters {
        m "m": "kg" = 1.0, Range::positive(100.0), "bob mass";
        l "l": "m" = 1.0, Range::positive(100.0), "string length";
        g "g": "m/s^2" = 9.81, Range::positive(100.0), "gravity";
    }
    setpoints []
    default_dt: 1e-3,
    default_q: &[1.0, 1.0, 1.0, 1.0],
    default_r: &[],
    angles: &[state::PHI],
}

/// The bob's horizontal position and velocity relative to the pivot: the coordinates of the
/// linearization at the bottom, where `theta, phi` are singular.
pub static BOB_COORDINATES: [Quantity; 4] = [
    Quantity::new("bob_x", "m", 0.0, Range::any(), "horizontal position of the bob along x"),
    Quantity::new("bob_y", "m", 0.0, Range::any(), "horizontal position of the bob along y"),
    Quantity::new("bob_x_dot", "m/s", 0.0, Range::any(), "horizontal velocity of the bob along x"),
    Quantity::new("bob_y_dot", "m/s", 0.0, Range::any(), "horizontal velocity of the bob along y"),
];

/// `phi` as last reported, so the next report can continue it without 2 pi jumps.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PhiTrack {
    pub phi: f64,
}

/// Squared horizontal distance from the axis below which `phi` is undefined (bob at a pole).
fn pole_radius_sq(l: f64) -> f64 {
    (1e-12 * l) * (1e-12 * l)
}

impl Pendulum {
    /// Angular momentum about the vertical axis [kg m^2/s]: `m l^2 sin^2(theta) phi_dot`.
    pub fn p_phi(&self, y: &[f64; 6]) -> f64 {
        self.m * (y[0] * y[4] - y[1] * y[3])
    }

    /// `phi` continued from `previous` (no 2 pi jumps); `previous` itself at a pole.
    fn unwrapped_phi(&self, y: &[f64; 6], previous: f64) -> f64 {
        let rho_sq = y[0] * y[0] + y[1] * y[1];
        if rho_sq <= pole_radius_sq(self.l) {
            return previous;
        }
        let raw = atan2(y[1], y[0]);
        raw + TAU * libm::round((previous - raw) / TAU)
    }
}

impl Model<6, 0> for Pendulum {
    type Mode = ();
    type Aux = PhiTrack;
    const SPEC: &'static SystemSpec = &SPEC;
    const HYBRID: bool = false;
    const PROJECTS: bool = true;
    // The bob's horizontal position (its integrated state is Cartesian): a force on `theta`
    // or `phi` would be singular at the poles.
    const FORCED: &'static [Forced] = &[
        Forced { name: "x", unit: "N", description: "horizontal force on the bob along x", rate: 3 },
        Forced { name: "y", unit: "N", description: "horizontal force on the bob along y", rate: 4 },
    ];

    fn with_external(&self, external: External) -> Self {
        Self { external, ..self.clone() }
    }

    fn to_internal(&self, x: &[f64]) -> [f64; 6] {
        let [theta, phi, theta_dot, phi_dot] = [x[0], x[1], x[2], x[3]];
        let (st, ct) = (sin(theta), cos(theta));
        let (sp, cp) = (sin(phi), cos(phi));
        let l = self.l;
        [
            l * st * cp,
            l * st * sp,
            -l * ct,
            l * (ct * cp * theta_dot - st * sp * phi_dot),
            l * (ct * sp * theta_dot + st * cp * phi_dot),
            l * st * theta_dot,
        ]
    }

    fn to_public(&self, y: &[f64; 6], aux: &PhiTrack, x: &mut [f64]) {
        let [rx, ry, rz, vx, vy, vz] = *y;
        let rho_sq = rx * rx + ry * ry;
        let rho = sqrt(rho_sq);
        let theta = atan2(rho, -rz);
        let (theta_dot, phi_dot) = if rho_sq <= pole_radius_sq(self.l) {
            // At a pole phi is undefined; theta_dot is the outgoing rate (theta grows away from
            // the bottom and shrinks away from the top), phi_dot is taken as 0.
            let v_horizontal = sqrt(vx * vx + vy * vy);
            let rate = v_horizontal / sqrt(rho_sq + rz * rz);
            (if rz > 0.0 { -rate } else { rate }, 0.0)
        } else {
            let rho_dot = (rx * vx + ry * vy) / rho;
            ((-rz * rho_dot + rho * vz) / (rho_sq + rz * rz), (rx * vy - ry * vx) / rho_sq)
        };
        x[0] = theta;
        x[1] = self.unwrapped_phi(y, aux.phi);
        x[2] = theta_dot;
        x[3] = phi_dot;
    }

    fn initial_aux(&self, x: &[f64]) -> PhiTrack {
        PhiTrack { phi: x[1] }
    }

    fn update_aux(&self, y: &[f64; 6], aux: &mut PhiTrack) {
        aux.phi = self.unwrapped_phi(y, aux.phi);
    }

    fn mode_at(&self, _y: &[f64; 6], _u: &[f64; 0]) {}

    #[inline]
    fn rhs(&self, _mode: (), y: &[f64; 6], _u: &[f64; 0]) -> [f64; 6] {
        let [rx, ry, rz, vx, vy, vz] = *y;
        // Tension per unit mass and length, from keeping d^2/dt^2 |r|^2 = 0:
        // r . a + v . v = 0 with a = g + lambda r.
        let r_sq = rx * rx + ry * ry + rz * rz;
        // A horizontal force from outside, per unit mass; the string takes its radial part.
        let (fx, fy) = (self.external.forces[0] / self.m, self.external.forces[1] / self.m);
        let lambda = -(vx * vx + vy * vy + vz * vz - self.g * rz + rx * fx + ry * fy) / r_sq;
        [vx, vy, vz, lambda * rx + fx, lambda * ry + fy, lambda * rz - self.g]
    }

    fn caveats(&self, y: &[f64; 6]) -> Vec<String> {
        let [rx, ry, rz, vx, vy, vz] = *y;
        // The string pulls the bob towards the pivot while lambda < 0; a positive lambda would
        // need a rod that pushes.
        let lambda = -(vx * vx + vy * vy + vz * vz - self.g * rz) / (rx * rx + ry * ry + rz * rz);
        if lambda > 0.0 {
            vec![
                "the string would be slack here (too slow over the top): the model keeps it taut like a rod"
                    .into(),
            ]
        } else {
            Vec::new()
        }
    }

    fn project(&self, y: &mut [f64; 6]) {
        let r = sqrt(y[0] * y[0] + y[1] * y[1] + y[2] * y[2]);
        let scale = self.l / r;
        for yi in &mut y[..3] {
            *yi *= scale;
        }
        let radial = (y[0] * y[3] + y[1] * y[4] + y[2] * y[5]) / (self.l * self.l);
        for i in 0..3 {
            y[3 + i] -= radial * y[i];
        }
    }

    fn energy(&self, y: &[f64; 6]) -> f64 {
        let v_sq = y[3] * y[3] + y[4] * y[4] + y[5] * y[5];
        0.5 * self.m * v_sq + self.m * self.g * y[2]
    }

    fn conserves_energy(&self) -> bool {
        true
    }

    fn momentum(&self, y: &[f64; 6]) -> Option<(&'static str, &'static str, f64)> {
        Some(("p_phi", "kg m^2/s", self.p_phi(y)))
    }

    fn default_state(&self) -> Vec<f64> {
        SPEC.states.iter().map(|q| q.default).collect()
    }

    fn default_input(&self) -> [f64; 0] {
        []
    }

    fn public_rhs(&self, x: &[f64], _u: &[f64]) -> Vec<f64> {
        let [theta, _phi, theta_dot, phi_dot] = [x[0], x[1], x[2], x[3]];
        let (st, ct) = (sin(theta), cos(theta));
        vec![
            theta_dot,
            phi_dot,
            st * ct * phi_dot * phi_dot - self.g / self.l * st,
            -2.0 * ct / st * theta_dot * phi_dot,
        ]
    }

    fn jacobians(&self, x: &[f64], _u: &[f64]) -> (DMatrix<f64>, DMatrix<f64>) {
        let [theta, _phi, theta_dot, phi_dot] = [x[0], x[1], x[2], x[3]];
        let (st, ct) = (sin(theta), cos(theta));
        let mut a = DMatrix::zeros(4, 4);
        a[(0, 2)] = 1.0;
        a[(1, 3)] = 1.0;
        a[(2, 0)] = (ct * ct - st * st) * phi_dot * phi_dot - self.g / self.l * ct;
        a[(2, 3)] = 2.0 * st * ct * phi_dot;
        // The phi equation carries cot(theta); at the hanging equilibrium the velocities it
        // multiplies are zero, and the limit along the equilibrium is zero.
        if st.abs() > 1e-12 {
            a[(3, 0)] = 2.0 * theta_dot * phi_dot / (st * st);
            a[(3, 2)] = -2.0 * ct / st * phi_dot;
            a[(3, 3)] = -2.0 * ct / st * theta_dot;
        }
        (a, DMatrix::zeros(4, 0))
    }

    fn equilibrium(&self, _setpoint: &[f64]) -> Result<(Vec<f64>, Vec<f64>)> {
        Ok((vec![0.0; 4], vec![]))
    }

    /// At the bottom, `theta, phi` are singular (their linearization has a defective double zero
    /// that the motion does not have): linearize the bob's horizontal motion instead, two
    /// undamped oscillators `x'' = -(g/l) x`, `y'' = -(g/l) y`.
    fn linearize_at(&self, x_eq: &[f64], u_eq: &[f64]) -> LinearModel {
        if x_eq[0].abs() > 1e-12 {
            let (a, b) = self.jacobians(x_eq, u_eq);
            return (SPEC.states, x_eq.to_vec(), a, b);
        }
        let w2 = self.g / self.l;
        let mut a = DMatrix::zeros(4, 4);
        a[(0, 2)] = 1.0;
        a[(1, 3)] = 1.0;
        a[(2, 0)] = -w2;
        a[(3, 1)] = -w2;
        (&BOB_COORDINATES, vec![0.0; 4], a, DMatrix::zeros(4, 0))
    }

    /// The bob coordinates are the integrated `rx, ry, vx, vy`.
    fn linear_slots(&self, coordinates: &[Quantity]) -> Option<Vec<usize>> {
        let bob = coordinates.iter().map(|q| q.name).eq(BOB_COORDINATES.iter().map(|q| q.name));
        bob.then(|| vec![0, 1, 3, 4])
    }

    /// The linear model moves the bob in the horizontal plane through the bottom (its height
    /// stays there), and `theta`, `phi` are read from the bob's position as for the model
    /// ([`Model::to_public`]). A start is put where the line from the pivot through the bob
    /// meets that plane, `l tan(theta)` from the axis, with the rates that read back as given,
    /// so that the linear run starts at the model's `theta, phi` and their rates (and a free
    /// swing's turning points are at the start's `theta`). A bob level with the pivot or above
    /// it meets the plane nowhere.
    fn linear_to_internal(
        &self,
        x: &[f64],
        y_eq: &[f64; 6],
    ) -> Option<std::result::Result<[f64; 6], String>> {
        // About the bottom only (the model's sole equilibrium with the bob below the pivot).
        if y_eq[2] >= 0.0 {
            return None;
        }
        let [theta, phi, theta_dot, phi_dot] = [x[0], x[1], x[2], x[3]];
        let (st, ct) = (sin(theta), cos(theta));
        if ct <= 0.0 {
            return Some(Err(format!(
                "the linear model of the pendulum moves the bob in the horizontal plane through the bottom: \
                 a start at theta = {} rad, level with the pivot or above it (theta >= pi/2), has no place there",
                crate::dynamics::format::fmt_short(theta, 4)
            )));
        }
        let (sp, cp) = (sin(phi), cos(phi));
        let l = self.l;
        let rho = l * st / ct;
        let rho_dot = l * theta_dot / (ct * ct);
        let across = rho * phi_dot;
        Some(Ok([
            rho * cp,
            rho * sp,
            y_eq[2],
            rho_dot * cp - across * sp,
            rho_dot * sp + across * cp,
            y_eq[5],
        ]))
    }
}
