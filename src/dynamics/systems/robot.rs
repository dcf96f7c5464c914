//! `robot`: a two-wheeled self-balancing robot (docs/physics.md, section 4).
//!
//! The body is a point mass at distance `L` above the axle; the axle is at height `r`. Where
//! `r < L` the body reaches the floor at `|theta2| = acos(-r / L)`: there it stops (plastic) and
//! lies on the floor until the motor torque lifts it again. That is the one hybrid part.

use std::f64::consts::PI;

use libm::acos;
use nalgebra::DMatrix;

use crate::dynamics::error::{Error, Result};
use crate::dynamics::format::{fmt_num, fmt_short};
use crate::dynamics::model::{Event, EventKind, External, Forced, Model, lane_by_lane, lane_of};
use crate::dynamics::spec::{Quantity, Range, SystemSpec, declare_system};
use crate::dynamics::trig::{sincos, sincos_lanes};

use self::state::{THETA1_DOT, THETA2, THETA2_DOT};

declare_system! {
    /// The robot: its parameters (SI units) and the constants derived from them.
    pub struct Robot { derived: Derived = Derived::of, external: External = External::none }
    "robot": "a two-wheeled self-balancing robot (wheel plus a body on a rod)";
    states {
        THETA1 "theta1": "rad" = 0.0, Range::any(), "wheel angle (travel x = r theta1)";
        THETA2 "theta2": "rad" = 0.1, Range::any(), "body angle from upright (on a circle)";
        THETA1_DOT "theta1_dot": "rad/s" = 0.0, Range::closed(-1e4, 1e4), "wheel rate";
        THETA2_DOT "theta2_dot": "rad/s" = 0.0, Range::closed(-1e4, 1e4), "body rate";
    }
    inputs {
        TAU "tau": "N m" = 0.0, Range::closed(-50.0, 50.0), "motor torque on the wheel";
    }
    parameters {
        m1 "m1": "kg" = 2.0, Range::positive(100.0), "wheel mass";
        m2 "m2": "kg" = 3.5, Range::positive(100.0), "body mass";
        i1 "I1": "kg m^2" = 0.32, Range::closed(0.0, 100.0), "wheel inertia";
        i2 "I2": "kg m^2" = 0.07, Range::closed(0.0, 100.0), "body inertia";
        l "L": "m" = 0.4, Range::positive(10.0), "axle to body mass";
        r "r": "m" = 0.061, Range::positive(10.0), "wheel radius";
        b "b": "N m s/rad" = 0.1, Range::closed(0.0, 100.0), "motor friction";
        g "g": "m/s^2" = 9.81, Range::positive(100.0), "gravity";
    }
    setpoints [
        Quantity::new("theta1", "rad", 0.0, Range::any(), "wheel angle to hold"),
        Quantity::new("theta2", "rad", 0.0, Range::closed(0.0, PI), "branch: 0 (upright) or pi (hanging)")
            .with_choices(&[(0.0, "upright"), (PI, "hanging")]),
    ]
    default_dt: 1e-3,
    default_q: &[1.0, 100.0, 1.0, 10.0],
    default_r: &[1.0],
    angles: &[THETA2],
}

/// How far past the floor angle the body may be found after a step [rad]: event location puts
/// it there to within a hair; more is an impact that was missed.
const FLOOR_TOLERANCE: f64 = 1e-6;

/// Constants of the equations of motion, derived once from the parameters (the step runs tens
/// of millions of times a second).
#[derive(Clone, Debug, Default, PartialEq)]
struct Derived {
    h1: f64,
    h2: f64,
    m2_r_l: f64,
    m2_g_l: f64,
    floor: Option<f64>,
}

impl Derived {
    fn of(p: &Robot) -> Self {
        Self {
            h1: (p.m1 + p.m2) * p.r * p.r + p.i1,
            h2: p.m2 * p.l * p.l + p.i2,
            m2_r_l: p.m2 * p.r * p.l,
            m2_g_l: p.m2 * p.g * p.l,
            floor: (p.r < p.l).then(|| acos(-p.r / p.l)),
        }
    }
}

/// Whether the body is up, or lies on the floor on one side.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Posture {
    Free,
    /// On the floor, at `theta2 = side * floor_angle` with `side` = ±1.
    Fallen {
        forward: bool,
    },
}

impl Robot {
    /// The body angle at which the body mass touches the floor [rad]; `None` when `r >= L`
    /// (the body swings under the axle without touching).
    pub fn floor_angle(&self) -> Option<f64> {
        self.derived.floor
    }

    /// Accelerations `(theta1_ddot, theta2_ddot)` of the free equations.
    #[inline]
    fn accelerations(&self, theta2: f64, theta1_dot: f64, theta2_dot: f64, tau: f64) -> (f64, f64) {
        let (s, c) = sincos(theta2);
        self.accelerations_at(s, c, theta1_dot, theta2_dot, tau)
    }

    /// [`Robot::accelerations`] with `(sin theta2, cos theta2)` given.
    #[inline(always)]
    fn accelerations_at(&self, s: f64, c: f64, theta1_dot: f64, theta2_dot: f64, tau: f64) -> (f64, f64) {
        let Derived { h1, h2, m2_r_l, m2_g_l, .. } = self.derived;
        let h3 = m2_r_l * c;
        // The motor's torque less the axle's loss: on the wheel, and back on the body.
        let drive = tau - self.b * (theta1_dot - theta2_dot);
        let mut f1 = drive + m2_r_l * s * theta2_dot * theta2_dot;
        let mut f2 = m2_g_l * s - drive;
        // Forces from outside only where there are any (without them, adding zeros would be two
        // of the step's operations per stage, in the lanes as in the scalar path).
        let (q1, q2) = self.external_torques();
        if q1 != 0.0 || q2 != 0.0 {
            f1 += q1;
            f2 += q2;
        }
        let inv_det = 1.0 / (h1 * h2 - h3 * h3);
        ((h2 * f1 - h3 * f2) * inv_det, (h1 * f2 - h3 * f1) * inv_det)
    }

    /// Wheel acceleration while the body lies on the floor (body fixed, `theta2_dot = 0`).
    fn fallen_wheel_acceleration(&self, theta1_dot: f64, tau: f64) -> f64 {
        (tau - self.b * theta1_dot + self.external_torques().0) / self.derived.h1
    }

    /// The generalized forces from outside on `theta1` and `theta2` [N m].
    #[inline(always)]
    fn external_torques(&self) -> (f64, f64) {
        (self.external.forces[0], self.external.forces[1])
    }

    /// Wheel travel [m] for a wheel angle [rad].
    pub fn travel(&self, theta1: f64) -> f64 {
        self.r * theta1
    }

    /// Wheel momentum `p1 = H1 theta1_dot + H3(theta2) theta2_dot` [kg m^2/s]: what the floor's
    /// vertical impulse leaves unchanged when the body lands.
    pub fn wheel_momentum(&self, y: &[f64; 4]) -> f64 {
        let (_, c) = sincos(y[THETA2]);
        self.derived.h1 * y[THETA1_DOT] + self.derived.m2_r_l * c * y[THETA2_DOT]
    }

    /// The plastic impact of the body on the floor at `theta2 = side * floor`: the body stops,
    /// and the wheel keeps the momentum `p1`, so `theta1_dot+ = theta1_dot- + (H3 / H1)
    /// theta2_dot-` (with `H3` where the body meets the floor, `-m2 r^2` at the floor angle).
    fn land(&self, floor: f64, y: &mut [f64; 4]) {
        let (_, c) = sincos(y[THETA2]);
        let h3 = self.derived.m2_r_l * c;
        y[THETA1_DOT] += h3 / self.derived.h1 * y[THETA2_DOT];
        y[THETA2] = floor.copysign(y[THETA2]);
        y[THETA2_DOT] = 0.0;
    }
}

impl Model<4, 1> for Robot {
    type Mode = Posture;
    type Aux = ();
    const SPEC: &'static SystemSpec = &SPEC;
    const HYBRID: bool = true;
    const FORCED: &'static [Forced] = &[
        Forced {
            name: "theta1",
            unit: "N m",
            description: "torque on the wheel from outside",
            rate: THETA1_DOT,
        },
        Forced {
            name: "theta2",
            unit: "N m",
            description: "torque on the body from outside (a push)",
            rate: THETA2_DOT,
        },
    ];

    fn with_external(&self, external: External) -> Self {
        Self { external, ..self.clone() }
    }

    fn to_internal(&self, x: &[f64]) -> [f64; 4] {
        [x[0], x[1], x[2], x[3]]
    }

    fn to_public(&self, y: &[f64; 4], _aux: &(), x: &mut [f64]) {
        x.copy_from_slice(y);
    }

    fn describe_mode(&self, mode: Posture) -> String {
        match mode {
            Posture::Free => "upright or swinging".into(),
            Posture::Fallen { forward: true } => "fallen forward: lying on the floor".into(),
            Posture::Fallen { forward: false } => "fallen backward: lying on the floor".into(),
        }
    }

    fn is_down(&self, mode: Posture) -> bool {
        matches!(mode, Posture::Fallen { .. })
    }

    fn settle(&self, previous: Option<Posture>, y: &mut [f64; 4], u: &[f64; 1]) -> Posture {
        if let Some(floor) = self.floor_angle() {
            let at_floor = y[THETA2].abs() >= floor;
            match previous {
                // Lying on the floor, it stays there when the floor angle moves (`r` or `L` edited).
                Some(Posture::Fallen { forward }) => {
                    y[THETA2] = if forward { floor } else { -floor };
                    y[THETA2_DOT] = 0.0;
                }
                // Inside the floor, or at it and moving into it: it lands.
                _ if y[THETA2].abs() > floor || at_floor && y[THETA2] * y[THETA2_DOT] > 0.0 => {
                    self.land(floor, y)
                }
                _ => {}
            }
        }
        self.mode_at(y, u)
    }

    #[inline]
    fn in_domain(&self, _mode: Posture, y: &[f64; 4]) -> bool {
        // Event location puts the body onto the floor to within a hair; more is a missed impact.
        self.derived.floor.is_none_or(|floor| y[THETA2].abs() <= floor + FLOOR_TOLERANCE)
    }

    fn domain_violation(&self, mode: Posture, y: &[f64; 4]) -> Option<String> {
        let floor = self.floor_angle()?;
        (!self.in_domain(mode, y)).then(|| {
            format!(
                "the body is past the floor (theta2 = {} rad beyond the floor angle {} rad)",
                fmt_num(y[THETA2]),
                fmt_num(floor.copysign(y[THETA2]))
            )
        })
    }

    fn mode_at(&self, y: &[f64; 4], u: &[f64; 1]) -> Posture {
        match self.floor_angle() {
            // At the floor and moving away from it (a start there, rising): free.
            Some(floor) if y[1].abs() >= floor && y[1] * y[3] < 0.0 => Posture::Free,
            Some(floor) if y[1].abs() >= floor => {
                let forward = y[1] > 0.0;
                let (_, theta2_ddot) = self.accelerations(y[1], y[2], 0.0, u[0]);
                let pressing = if forward { theta2_ddot >= 0.0 } else { theta2_ddot <= 0.0 };
                if pressing { Posture::Fallen { forward } } else { Posture::Free }
            }
            _ => Posture::Free,
        }
    }

    #[inline]
    fn rhs(&self, mode: Posture, y: &[f64; 4], u: &[f64; 1]) -> [f64; 4] {
        match mode {
            Posture::Free => {
                let (a1, a2) = self.accelerations(y[1], y[2], y[3], u[0]);
                [y[2], y[3], a1, a2]
            }
            Posture::Fallen { .. } => [y[2], 0.0, self.fallen_wheel_acceleration(y[2], u[0]), 0.0],
        }
    }

    /// The free equations on lanes side by side (the body up, in every lane that a map runs),
    /// with the branch-free `sin`/`cos`: the same bits as [`Model::rhs`] lane by lane.
    #[inline(always)]
    fn rhs_lanes<const L: usize>(
        &self,
        mode: Posture,
        y: &[[f64; L]; 4],
        u: &[[f64; L]; 1],
    ) -> [[f64; L]; 4] {
        if mode != Posture::Free {
            return lane_by_lane(self, mode, y, u);
        }
        let (s, c) = sincos_lanes(&y[THETA2]);
        self.rhs_at_lanes(mode, y, u, &s, &c)
    }

    fn trig_state(&self, mode: Posture) -> Option<usize> {
        // Lying on the floor the equations take no angle.
        (mode == Posture::Free).then_some(THETA2)
    }

    #[inline(always)]
    fn rhs_at(&self, mode: Posture, y: &[f64; 4], u: &[f64; 1], (s, c): (f64, f64)) -> [f64; 4] {
        match mode {
            Posture::Free => {
                let (a1, a2) = self.accelerations_at(s, c, y[2], y[3], u[0]);
                [y[2], y[3], a1, a2]
            }
            Posture::Fallen { .. } => self.rhs(mode, y, u),
        }
    }

    #[inline(always)]
    fn rhs_at_lanes<const L: usize>(
        &self,
        mode: Posture,
        y: &[[f64; L]; 4],
        u: &[[f64; L]; 1],
        s: &[f64; L],
        c: &[f64; L],
    ) -> [[f64; L]; 4] {
        if mode != Posture::Free {
            return lane_by_lane(self, mode, y, u);
        }
        let [_, _, w1, w2] = y;
        let (mut a1, mut a2) = ([0.0; L], [0.0; L]);
        for lane in 0..L {
            (a1[lane], a2[lane]) = self.accelerations_at(s[lane], c[lane], w1[lane], w2[lane], u[0][lane]);
        }
        [*w1, *w2, a1, a2]
    }

    #[inline(always)]
    fn input_power_lanes<const L: usize>(&self, y: &[[f64; L]; 4], u: &[[f64; L]; 1]) -> [f64; L] {
        let mut p = [0.0; L];
        for lane in 0..L {
            p[lane] = u[0][lane] * (y[THETA1_DOT][lane] - y[THETA2_DOT][lane]);
        }
        p
    }

    /// The guard of the body up (the distance to the floor) side by side; lying on the floor,
    /// lane by lane.
    #[inline(always)]
    fn guard_lanes<const L: usize>(&self, mode: Posture, y: &[[f64; L]; 4], u: &[[f64; L]; 1]) -> [f64; L] {
        match (mode, self.floor_angle()) {
            (Posture::Free, Some(floor)) => {
                let mut g = [0.0; L];
                for lane in 0..L {
                    g[lane] = floor - y[THETA2][lane].abs();
                }
                g
            }
            (Posture::Free, None) => [f64::INFINITY; L],
            _ => std::array::from_fn(|lane| self.guard(mode, &lane_of(y, lane), &lane_of(u, lane))),
        }
    }

    #[inline(always)]
    fn in_domain_lanes<const L: usize>(&self, _mode: Posture, y: &[[f64; L]; 4]) -> [bool; L] {
        let mut inside = [true; L];
        if let Some(floor) = self.derived.floor {
            for lane in 0..L {
                inside[lane] = y[THETA2][lane].abs() <= floor + FLOOR_TOLERANCE;
            }
        }
        inside
    }

    #[inline]
    fn guard(&self, mode: Posture, y: &[f64; 4], u: &[f64; 1]) -> f64 {
        match (mode, self.floor_angle()) {
            (Posture::Free, Some(floor)) => floor - y[1].abs(),
            (Posture::Free, None) => f64::INFINITY,
            (Posture::Fallen { forward }, _) => {
                // Stays down while the free equations would push the body into the floor.
                let (_, theta2_ddot) = self.accelerations(y[1], y[2], 0.0, u[0]);
                if forward { theta2_ddot } else { -theta2_ddot }
            }
        }
    }

    fn guard_reads_input(&self, mode: Posture) -> bool {
        // Only lying on the floor: the torque decides whether the body lifts.
        mode != Posture::Free
    }

    fn switch(
        &self,
        mode: Posture,
        t: f64,
        y: &mut [f64; 4],
        u: &[f64; 1],
        events: &mut Vec<Event>,
    ) -> Posture {
        match (mode, self.floor_angle()) {
            (Posture::Free, Some(floor)) => {
                // The body hits the floor: it stops there (plastic), the wheel keeps p1.
                self.land(floor, y);
                events.push(Event::new(t, EventKind::Fell, "body"));
                let next = self.mode_at(y, u);
                if next == Posture::Free {
                    // The motor's torque lifts it again at once: stopped by the floor, it
                    // leaves it (the log says both).
                    events.push(Event::new(t, EventKind::Liftoff, "body"));
                }
                next
            }
            (Posture::Fallen { .. }, _) => {
                events.push(Event::new(t, EventKind::Liftoff, "body"));
                Posture::Free
            }
            (Posture::Free, None) => mode,
        }
    }

    fn energy(&self, y: &[f64; 4]) -> f64 {
        let [_, theta2, w1, w2] = *y;
        let (_, c) = sincos(theta2);
        let Derived { h1, h2, m2_r_l, .. } = self.derived;
        let h3 = m2_r_l * c;
        0.5 * h1 * w1 * w1 + h3 * w1 * w2 + 0.5 * h2 * w2 * w2 + self.m2 * self.g * self.l * c
    }

    fn input_power(&self, y: &[f64; 4], u: &[f64; 1]) -> f64 {
        // The motor torque acts on the relative angle theta1 - theta2.
        u[0] * (y[THETA1_DOT] - y[THETA2_DOT])
    }

    fn conserves_energy(&self) -> bool {
        self.b == 0.0
    }

    fn default_state(&self) -> Vec<f64> {
        SPEC.states.iter().map(|q| q.default).collect()
    }

    fn default_input(&self) -> [f64; 1] {
        [0.0]
    }

    fn wrapped_errors(&self, _y_ref: &[f64; 4]) -> u32 {
        // With a floor the tilt stays within `acos(-r/L) < pi` of upright, the one equilibrium
        // there is; without one it swings round.
        if self.floor_angle().is_none() { 1 << THETA2 } else { 0 }
    }

    fn state_limits(&self, state: usize) -> Option<(f64, f64)> {
        let floor = self.floor_angle()?;
        (state == THETA2).then_some((-floor, floor))
    }

    fn check_state(&self, x: &[f64]) -> Result<(), String> {
        match self.floor_angle() {
            Some(floor) if x[1].abs() > floor => Err(format!(
                "theta2 = {} puts the body below the floor; with r = {} m and L = {} m, \
                 |theta2| must be <= acos(-r/L) = {:.6} rad",
                fmt_num(x[1]),
                fmt_num(self.r),
                fmt_num(self.l),
                floor
            )),
            _ => Ok(()),
        }
    }

    fn public_rhs(&self, x: &[f64], u: &[f64]) -> Vec<f64> {
        self.rhs(Posture::Free, &self.to_internal(x), &[u[0]]).to_vec()
    }

    fn jacobians(&self, x: &[f64], u: &[f64]) -> (DMatrix<f64>, DMatrix<f64>) {
        let Self { m2, r, l, b, g, .. } = *self;
        let (theta2, w1, w2, tau) = (x[1], x[2], x[3], u[0]);
        let (s, c) = sincos(theta2);
        let h1 = (self.m1 + m2) * r * r + self.i1;
        let h2 = m2 * l * l + self.i2;
        let h3 = m2 * r * l * c;
        let dh3 = -m2 * r * l * s;
        let loss = b * (w1 - w2);
        let f1 = tau - loss + m2 * r * l * s * w2 * w2;
        let f2 = -tau + loss + m2 * g * l * s;
        let det = h1 * h2 - h3 * h3;
        let ddet = -2.0 * h3 * dh3;
        let n1 = h2 * f1 - h3 * f2;
        let n2 = h1 * f2 - h3 * f1;
        let df1 = m2 * r * l * c * w2 * w2;
        let df2 = m2 * g * l * c;
        let dn1 = h2 * df1 - dh3 * f2 - h3 * df2;
        let dn2 = h1 * df2 - dh3 * f1 - h3 * df1;

        // Partials of (f1, f2) with respect to theta1_dot, theta2_dot and tau.
        let (f1_w1, f2_w1) = (-b, b);
        let (f1_w2, f2_w2) = (b + 2.0 * m2 * r * l * s * w2, -b);
        let (f1_tau, f2_tau) = (1.0, -1.0);
        let row1 = |df1: f64, df2: f64| (h2 * df1 - h3 * df2) / det;
        let row2 = |df1: f64, df2: f64| (h1 * df2 - h3 * df1) / det;

        let mut a = DMatrix::zeros(4, 4);
        a[(0, 2)] = 1.0;
        a[(1, 3)] = 1.0;
        a[(2, 1)] = (dn1 * det - n1 * ddet) / (det * det);
        a[(3, 1)] = (dn2 * det - n2 * ddet) / (det * det);
        a[(2, 2)] = row1(f1_w1, f2_w1);
        a[(3, 2)] = row2(f1_w1, f2_w1);
        a[(2, 3)] = row1(f1_w2, f2_w2);
        a[(3, 3)] = row2(f1_w2, f2_w2);
        let mut bm = DMatrix::zeros(4, 1);
        bm[(2, 0)] = row1(f1_tau, f2_tau);
        bm[(3, 0)] = row2(f1_tau, f2_tau);
        (a, bm)
    }

    fn equilibrium(&self, setpoint: &[f64]) -> Result<(Vec<f64>, Vec<f64>)> {
        let theta1 = setpoint[0];
        let branch = setpoint.get(1).copied().unwrap_or(0.0);
        let theta2 = if branch.abs() < 1e-9 {
            0.0
        } else if (branch - PI).abs() < 1e-6 {
            if let Some(floor) = self.floor_angle() {
                return Err(Error::Control(format!(
                    "the hanging equilibrium (theta2 = pi) puts the body {} m inside the floor: with \
                     r = {} m < L = {} m it rests on the floor at |theta2| = acos(-r/L) = {} rad; \
                     hanging needs r >= L",
                    fmt_short(self.l - self.r, 3),
                    fmt_num(self.r),
                    fmt_num(self.l),
                    fmt_short(floor, 4)
                )));
            }
            PI
        } else {
            return Err(Error::Control(format!(
                "setpoint 'theta2' of 'robot' picks the branch and must be 0 (upright) or pi \
                 (hanging), got {}",
                fmt_num(branch)
            )));
        };
        Ok((vec![theta1, theta2, 0.0, 0.0], vec![0.0]))
    }
}
