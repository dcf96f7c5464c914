//! `pulleys`: a mass on a spring below pulley 1, an elastic string from pulley 1 to pulley 2,
//! a torque on pulley 2 (docs/physics.md, section 1).

use nalgebra::DMatrix;

use crate::dynamics::error::{Error, Result};
use crate::dynamics::model::{External, Forced, Model};
use crate::dynamics::spec::{Quantity, Range, SystemSpec, declare_system};

const G: f64 = 9.81;

declare_system! {
    /// Parameters of the pulley system (SI units).
    pub struct Pulleys { external: External = External::none }
    "pulleys": "a mass on a spring below pulley 1, tied by an elastic string to a driven pulley 2";
    states {
        X "x": "m" = 0.0, Range::any(), "mass height (up positive)";
        THETA1 "theta1": "rad" = 0.0, Range::any(), "angle of pulley 1";
        THETA2 "theta2": "rad" = 0.0, Range::any(), "angle of pulley 2";
        X_DOT "x_dot": "m/s" = 0.0, Range::any(), "mass velocity";
        THETA1_DOT "theta1_dot": "rad/s" = 0.0, Range::any(), "rate of pulley 1";
        THETA2_DOT "theta2_dot": "rad/s" = 0.0, Range::any(), "rate of pulley 2";
    }
    inputs {
        TAU "tau": "N m" = G * 0.05, Range::closed(-20.0, 20.0), "torque on pulley 2";
    }
    parameters {
        m "m": "kg" = 1.0, Range::positive(100.0), "mass";
        j1 "J1": "kg m^2" = 0.01, Range::positive(10.0), "inertia of pulley 1";
        j2 "J2": "kg m^2" = 0.02, Range::positive(10.0), "inertia of pulley 2";
        r1 "r1": "m" = 0.1, Range::positive(1.0), "radius of pulley 1";
        r2 "r2": "m" = 0.05, Range::positive(1.0), "radius of pulley 2";
        k1 "k1": "N/m" = 200.0, Range::positive(1e5), "stiffness of the spring below pulley 1";
        k2 "k2": "N/m" = 500.0, Range::positive(1e5), "stiffness of the string between the pulleys";
        g "g": "m/s^2" = 9.81, Range::positive(100.0), "gravity";
    }
    setpoints [Quantity::new("x", "m", 0.0, Range::closed(-100.0, 100.0), "mass height to hold")]
    default_dt: 1e-3,
    default_q: &[100.0, 1.0, 1.0, 1.0, 0.1, 0.1],
    default_r: &[1.0],
    angles: &[],
}

impl Pulleys {
    /// Torque that holds the mass at rest [N m]: `m g r2`.
    pub fn holding_torque(&self) -> f64 {
        self.m * self.g * self.r2
    }

    /// The pulley angles that hold the mass at rest at height `x`.
    pub fn holding_angles(&self, x: f64) -> (f64, f64) {
        let theta1 = (x + self.m * self.g / self.k1) / self.r1;
        let theta2 = (self.r1 * theta1 + self.m * self.g / self.k2) / self.r2;
        (theta1, theta2)
    }
}

impl Model<6, 1> for Pulleys {
    type Mode = ();
    type Aux = ();
    const SPEC: &'static SystemSpec = &SPEC;
    const HYBRID: bool = false;
    const FORCED: &'static [Forced] = &[
        Forced { name: "x", unit: "N", description: "vertical force on the mass from outside", rate: 3 },
        Forced { name: "theta1", unit: "N m", description: "torque on pulley 1 from outside", rate: 4 },
        Forced { name: "theta2", unit: "N m", description: "torque on pulley 2 from outside", rate: 5 },
    ];

    fn with_external(&self, external: External) -> Self {
        Self { external, ..self.clone() }
    }

    fn to_internal(&self, x: &[f64]) -> [f64; 6] {
        [x[0], x[1], x[2], x[3], x[4], x[5]]
    }

    fn to_public(&self, y: &[f64; 6], _aux: &(), x: &mut [f64]) {
        x.copy_from_slice(y);
    }

    fn mode_at(&self, _y: &[f64; 6], _u: &[f64; 1]) {}

    #[inline]
    fn rhs(&self, _mode: (), y: &[f64; 6], u: &[f64; 1]) -> [f64; 6] {
        let [x, theta1, theta2, x_dot, theta1_dot, theta2_dot] = *y;
        let spring = x - self.r1 * theta1;
        let string = self.r1 * theta1 - self.r2 * theta2;
        let q = self.external.forces;
        [
            x_dot,
            theta1_dot,
            theta2_dot,
            (-self.m * self.g - self.k1 * spring + q[0]) / self.m,
            (self.k1 * self.r1 * spring - self.k2 * self.r1 * string + q[1]) / self.j1,
            (self.k2 * self.r2 * string + u[0] + q[2]) / self.j2,
        ]
    }

    fn energy(&self, y: &[f64; 6]) -> f64 {
        let [x, theta1, theta2, x_dot, theta1_dot, theta2_dot] = *y;
        let spring = x - self.r1 * theta1;
        let string = self.r1 * theta1 - self.r2 * theta2;
        0.5 * (self.m * x_dot * x_dot + self.j1 * theta1_dot * theta1_dot + self.j2 * theta2_dot * theta2_dot)
            + self.m * self.g * x
            + 0.5 * self.k1 * spring * spring
            + 0.5 * self.k2 * string * string
    }

    fn caveats(&self, y: &[f64; 6]) -> Vec<String> {
        let [x, theta1, theta2, ..] = *y;
        let mut out = Vec::new();
        // Tensions: the rope to the spring carries k1 (r1 theta1 - x), the string between the
        // pulleys k2 (r2 theta2 - r1 theta1); m g each at the hold.
        if self.k1 * (self.r1 * theta1 - x) < 0.0 {
            out.push(
                "the rope to the spring would be slack: the spring pushes it up, which a rope cannot carry"
                    .into(),
            );
        }
        if self.k2 * (self.r2 * theta2 - self.r1 * theta1) < 0.0 {
            out.push(
                "the string between the pulleys would be slack: the model lets it push, a string cannot"
                    .into(),
            );
        }
        out
    }

    fn input_power(&self, y: &[f64; 6], u: &[f64; 1]) -> f64 {
        // The torque turns pulley 2.
        u[0] * y[5]
    }

    fn conserves_energy(&self) -> bool {
        true
    }

    fn default_state(&self) -> Vec<f64> {
        // At the hold for x = 0, with the mass lifted 2 cm: it oscillates about the hold.
        let (theta1, theta2) = self.holding_angles(0.0);
        vec![0.02, theta1, theta2, 0.0, 0.0, 0.0]
    }

    fn default_input(&self) -> [f64; 1] {
        [self.holding_torque()]
    }

    fn public_rhs(&self, x: &[f64], u: &[f64]) -> Vec<f64> {
        self.rhs((), &self.to_internal(x), &[u[0]]).to_vec()
    }

    fn jacobians(&self, _x: &[f64], _u: &[f64]) -> (DMatrix<f64>, DMatrix<f64>) {
        let Self { m, j1, j2, r1, r2, k1, k2, .. } = *self;
        let mut a = DMatrix::zeros(6, 6);
        for i in 0..3 {
            a[(i, i + 3)] = 1.0;
        }
        a[(3, 0)] = -k1 / m;
        a[(3, 1)] = k1 * r1 / m;
        a[(4, 0)] = k1 * r1 / j1;
        a[(4, 1)] = -(k1 + k2) * r1 * r1 / j1;
        a[(4, 2)] = k2 * r1 * r2 / j1;
        a[(5, 1)] = k2 * r1 * r2 / j2;
        a[(5, 2)] = -k2 * r2 * r2 / j2;
        let mut b = DMatrix::zeros(6, 1);
        b[(5, 0)] = 1.0 / j2;
        (a, b)
    }

    fn equilibrium(&self, setpoint: &[f64]) -> Result<(Vec<f64>, Vec<f64>)> {
        let x = setpoint[0];
        let (theta1, theta2) = self.holding_angles(x);
        if !(theta1.is_finite() && theta2.is_finite()) {
            return Err(Error::Control(format!("no finite holding equilibrium for x = {x}")));
        }
        Ok((vec![x, theta1, theta2, 0.0, 0.0, 0.0], vec![self.holding_torque()]))
    }
}
