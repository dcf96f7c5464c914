//! `drone`: a DC motor and propeller on a platform, tied to a load by a spring-damper, vertical
//! motion only (docs/physics.md, section 3).
//!
//! Hybrid parts: the rotor sticks under Coulomb friction while `|V| <= i0 R`, and each body rests
//! on the ground (height 0) while the other forces push it down. Those are modes; their guards
//! are located inside the step by the integrator, so nothing chatters around `omega = 0` or
//! sinks into the ground.

use libm::sqrt;
use nalgebra::DMatrix;

use crate::dynamics::error::{Error, Result};
use crate::dynamics::format::{fmt_num, fmt_short};
use crate::dynamics::model::{Event, EventKind, External, Forced, Model};
use crate::dynamics::spec::{Quantity, Range, SystemSpec, declare_system};

use self::state::{OMEGA, X_M, X_M_DOT, X_P, X_P_DOT};

declare_system! {
    /// Parameters of the drone (SI units).
    pub struct Drone { external: External = External::none }
    "drone": "a DC motor and propeller on a platform, tied to a load by a spring-damper";
    states {
        OMEGA "omega": "rad/s" = 0.0, Range::closed(-1e5, 1e5), "rotor speed";
        X_P "x_p": "m" = 0.1 - 0.05 * 9.81 / 50.0, Range::closed(0.0, 1e4), "platform height";
        X_P_DOT "x_p_dot": "m/s" = 0.0, Range::closed(-1e4, 1e4), "platform velocity";
        X_M "x_m": "m" = 0.0, Range::closed(0.0, 1e4), "load height";
        X_M_DOT "x_m_dot": "m/s" = 0.0, Range::closed(-1e4, 1e4), "load velocity";
    }
    inputs {
        V "V": "V" = 0.0, Range::closed(-50.0, 50.0), "motor voltage";
    }
    parameters {
        kv "kv": "V s/rad" = 0.01, Range::positive(1.0), "back-emf and torque constant";
        r "R": "ohm" = 0.2, Range::positive(100.0), "winding resistance";
        i0 "i0": "A" = 0.5, Range::closed(0.0, 100.0), "zero-load current (Coulomb friction)";
        j "J": "kg m^2" = 2e-5, Range::positive(1.0), "rotor and propeller inertia";
        kd "kd": "N m s^2" = 1e-7, Range::closed(0.0, 1.0), "propeller drag coefficient";
        kt "kt": "N s^2" = 2e-6, Range::positive(1.0), "propeller thrust coefficient";
        m "m": "kg" = 0.05, Range::positive(100.0), "platform mass (with motor and propeller)";
        big_m "M": "kg" = 0.2, Range::positive(100.0), "load mass";
        k "k": "N/m" = 50.0, Range::positive(1e5), "link stiffness";
        c "c": "N s/m" = 0.5, Range::closed(0.0, 1e3), "link damping";
        l "l": "m" = 0.1, Range::closed(0.0, 10.0), "link rest length";
        g "g": "m/s^2" = 9.81, Range::positive(100.0), "gravity";
    }
    setpoints [Quantity::new("x_m", "m", 0.5, Range::positive(1e3), "load height to hover at")]
    default_dt: 5e-4,
    default_q: &[1e-4, 10.0, 1.0, 1000.0, 10.0],
    // R = 1 keeps the command inside the declared +-50 V from the ground start (37 V at most).
    default_r: &[1.0],
    angles: &[],
}

/// How far below the ground a body may be found after a step [m] (see `in_domain`).
const GROUND_TOLERANCE: f64 = 1e-6;

/// How the rotor moves: held by Coulomb friction, or turning one way.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rotor {
    Stuck,
    Forward,
    Backward,
}

/// The drone's discrete state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DroneMode {
    pub rotor: Rotor,
    /// The platform rests on the ground.
    pub platform_grounded: bool,
    /// The load rests on the ground.
    pub load_grounded: bool,
}

impl Drone {
    /// Hover rotor speed [rad/s]: `sqrt((m + M) g / kt)`.
    pub fn hover_omega(&self) -> f64 {
        sqrt((self.m + self.big_m) * self.g / self.kt)
    }

    /// Hover voltage [V]: `kv omega* + R i0 + R kd omega*^2 / kv`.
    pub fn hover_voltage(&self) -> f64 {
        let w = self.hover_omega();
        self.kv * w + self.r * self.i0 + self.r * self.kd * w * w / self.kv
    }

    /// The voltage below which a resting rotor stays stuck [V]: `i0 R`.
    pub fn breakaway_voltage(&self) -> f64 {
        self.i0 * self.r
    }

    /// Link tension [N] (positive pulls the platform down and the load up).
    fn link_force(&self, y: &[f64; 5]) -> f64 {
        self.k * (y[X_P] - y[X_M] - self.l) + self.c * (y[X_P_DOT] - y[X_M_DOT])
    }

    /// Net force on the platform and on the load without the ground reaction [N].
    fn free_forces(&self, y: &[f64; 5]) -> (f64, f64) {
        let w = y[OMEGA];
        let link = self.link_force(y);
        let thrust = self.kt * w * w.abs();
        let [on_platform, on_load, _] = self.external.forces;
        (-self.m * self.g - link + thrust + on_platform, -self.big_m * self.g + link + on_load)
    }

    /// Rotor acceleration [rad/s^2] with Coulomb friction of sign `direction`.
    #[inline]
    fn omega_dot(&self, w: f64, voltage: f64, direction: f64) -> f64 {
        let jr = self.j * self.r;
        self.kv / jr * voltage
            - self.kv * self.kv / jr * w
            - self.kv * self.i0 / self.j * direction
            - self.kd / self.j * w * w.abs()
    }

    fn rotor_at(&self, w: f64, voltage: f64) -> Rotor {
        if w > 0.0 {
            Rotor::Forward
        } else if w < 0.0 {
            Rotor::Backward
        } else if voltage.abs() <= self.breakaway_voltage() {
            Rotor::Stuck
        } else if voltage > 0.0 {
            Rotor::Forward
        } else {
            Rotor::Backward
        }
    }
}

impl Model<5, 1> for Drone {
    type Mode = DroneMode;
    type Aux = ();
    const SPEC: &'static SystemSpec = &SPEC;
    const HYBRID: bool = true;
    const FORCED: &'static [Forced] = &[
        Forced {
            name: "x_p",
            unit: "N",
            description: "vertical force on the platform from outside",
            rate: X_P_DOT,
        },
        Forced {
            name: "x_m",
            unit: "N",
            description: "vertical force on the load from outside",
            rate: X_M_DOT,
        },
    ];

    fn with_external(&self, external: External) -> Self {
        Self { external, ..self.clone() }
    }

    fn to_internal(&self, x: &[f64]) -> [f64; 5] {
        [x[0], x[1], x[2], x[3], x[4]]
    }

    fn to_public(&self, y: &[f64; 5], _aux: &(), x: &mut [f64]) {
        x.copy_from_slice(y);
    }

    fn describe_mode(&self, mode: DroneMode) -> String {
        let mut parts = vec![match mode.rotor {
            Rotor::Stuck => "rotor stuck",
            Rotor::Forward => "rotor turning",
            Rotor::Backward => "rotor turning backwards",
        }];
        if mode.platform_grounded {
            parts.push("platform on the ground");
        }
        if mode.load_grounded {
            parts.push("load on the ground");
        }
        parts.join(", ")
    }

    fn settle(&self, _previous: Option<DroneMode>, y: &mut [f64; 5], u: &[f64; 1]) -> DroneMode {
        let mode = self.mode_at(y, u);
        // A body resting on the ground does not move down through it.
        if mode.platform_grounded {
            y[X_P_DOT] = 0.0;
        }
        if mode.load_grounded {
            y[X_M_DOT] = 0.0;
        }
        mode
    }

    fn caveats(&self, y: &[f64; 5]) -> Vec<String> {
        if y[X_P] < y[X_M] {
            vec!["the platform is below the load: the model has no contact between the two".into()]
        } else {
            Vec::new()
        }
    }

    #[inline]
    fn in_domain(&self, _mode: DroneMode, y: &[f64; 5]) -> bool {
        // Event location puts a landing body onto the ground to within a hair; more is a
        // landing that was missed.
        y[X_P] >= -GROUND_TOLERANCE && y[X_M] >= -GROUND_TOLERANCE
    }

    fn domain_violation(&self, _mode: DroneMode, y: &[f64; 5]) -> Option<String> {
        let below = |x: f64| x < -GROUND_TOLERANCE;
        let body = if below(y[X_P]) {
            Some(("platform", y[X_P]))
        } else if below(y[X_M]) {
            Some(("load", y[X_M]))
        } else {
            None
        };
        body.map(|(name, x)| format!("the {name} is {} m below the ground", fmt_short(-x, 3)))
    }

    fn mode_at(&self, y: &[f64; 5], u: &[f64; 1]) -> DroneMode {
        let (f_p, f_m) = self.free_forces(y);
        DroneMode {
            rotor: self.rotor_at(y[OMEGA], u[0]),
            platform_grounded: y[X_P] <= 0.0 && y[X_P_DOT] <= 0.0 && f_p <= 0.0,
            load_grounded: y[X_M] <= 0.0 && y[X_M_DOT] <= 0.0 && f_m <= 0.0,
        }
    }

    #[inline]
    fn rhs(&self, mode: DroneMode, y: &[f64; 5], u: &[f64; 1]) -> [f64; 5] {
        let omega_dot = match mode.rotor {
            Rotor::Stuck => 0.0,
            Rotor::Forward => self.omega_dot(y[OMEGA], u[0], 1.0),
            Rotor::Backward => self.omega_dot(y[OMEGA], u[0], -1.0),
        };
        let (f_p, f_m) = self.free_forces(y);
        let (x_p_dot, x_p_ddot) =
            if mode.platform_grounded { (0.0, 0.0) } else { (y[X_P_DOT], f_p / self.m) };
        let (x_m_dot, x_m_ddot) =
            if mode.load_grounded { (0.0, 0.0) } else { (y[X_M_DOT], f_m / self.big_m) };
        [omega_dot, x_p_dot, x_p_ddot, x_m_dot, x_m_ddot]
    }

    fn guard(&self, mode: DroneMode, y: &[f64; 5], u: &[f64; 1]) -> f64 {
        let rotor = match mode.rotor {
            Rotor::Stuck => self.breakaway_voltage() - u[0].abs(),
            Rotor::Forward => y[OMEGA],
            Rotor::Backward => -y[OMEGA],
        };
        let (f_p, f_m) = self.free_forces(y);
        let platform = if mode.platform_grounded { -f_p } else { y[X_P] };
        let load = if mode.load_grounded { -f_m } else { y[X_M] };
        rotor.min(platform).min(load)
    }

    fn guard_reads_input(&self, mode: DroneMode) -> bool {
        // The breakaway test reads the voltage; contact forces depend on the state alone.
        mode.rotor == Rotor::Stuck
    }

    fn switch(
        &self,
        mode: DroneMode,
        t: f64,
        y: &mut [f64; 5],
        u: &[f64; 1],
        events: &mut Vec<Event>,
    ) -> DroneMode {
        let mut next = mode;
        let mut log = |kind, detail| events.push(Event::new(t, kind, detail));

        match mode.rotor {
            Rotor::Stuck if u[0].abs() > self.breakaway_voltage() => {
                next.rotor = if u[0] > 0.0 { Rotor::Forward } else { Rotor::Backward };
                log(EventKind::Breakaway, "rotor");
            }
            Rotor::Forward | Rotor::Backward if (mode.rotor == Rotor::Forward) != (y[OMEGA] > 0.0) => {
                // The rotor reached zero speed: friction holds it unless the voltage beats it,
                // in which case it turns the way the voltage drives it.
                y[OMEGA] = 0.0;
                next.rotor = self.rotor_at(0.0, u[0]);
                if next.rotor == Rotor::Stuck {
                    log(EventKind::Stick, "rotor");
                }
            }
            _ => {}
        }

        // Bodies: a landing is plastic; a grounded body leaves once the net force points up.
        let bodies =
            [(X_P, X_P_DOT, mode.platform_grounded, "platform"), (X_M, X_M_DOT, mode.load_grounded, "load")];
        for (pos, vel, grounded, name) in bodies {
            if !grounded && y[pos] < 0.0 {
                y[pos] = 0.0;
                y[vel] = 0.0;
                log(EventKind::Touchdown, name);
            }
        }
        let (f_p, f_m) = self.free_forces(y);
        for (pos, vel, grounded, force, name) in [
            (X_P, X_P_DOT, mode.platform_grounded, f_p, "platform"),
            (X_M, X_M_DOT, mode.load_grounded, f_m, "load"),
        ] {
            let now_grounded = y[pos] <= 0.0 && y[vel] <= 0.0 && force <= 0.0;
            if grounded && !now_grounded {
                log(EventKind::Liftoff, name);
            }
            if pos == X_P {
                next.platform_grounded = now_grounded;
            } else {
                next.load_grounded = now_grounded;
            }
        }
        next
    }

    fn energy(&self, y: &[f64; 5]) -> f64 {
        let stretch = y[X_P] - y[X_M] - self.l;
        0.5 * self.j * y[OMEGA] * y[OMEGA]
            + 0.5 * self.m * y[X_P_DOT] * y[X_P_DOT]
            + 0.5 * self.big_m * y[X_M_DOT] * y[X_M_DOT]
            + self.m * self.g * y[X_P]
            + self.big_m * self.g * y[X_M]
            + 0.5 * self.k * stretch * stretch
    }

    fn conserves_energy(&self) -> bool {
        // The winding resistance always dissipates, and the thrust does work.
        false
    }

    fn default_state(&self) -> Vec<f64> {
        // At rest on the ground with V = 0: the load on the ground, the platform on the link.
        let x_p = (self.l - self.m * self.g / self.k).max(0.0);
        vec![0.0, x_p, 0.0, 0.0, 0.0]
    }

    fn default_input(&self) -> [f64; 1] {
        [0.0]
    }

    fn check_state(&self, x: &[f64]) -> Result<(), String> {
        for (pos, vel, body) in [(X_P, X_P_DOT, "platform"), (X_M, X_M_DOT, "load")] {
            if x[pos] == 0.0 && x[vel] < 0.0 {
                return Err(format!(
                    "the {body} is on the ground ({} = 0) and cannot move down ({} = {})",
                    SPEC.states[pos].name,
                    SPEC.states[vel].name,
                    fmt_num(x[vel])
                ));
            }
        }
        Ok(())
    }

    fn public_rhs(&self, x: &[f64], u: &[f64]) -> Vec<f64> {
        let mode = DroneMode { rotor: Rotor::Forward, platform_grounded: false, load_grounded: false };
        self.rhs(mode, &self.to_internal(x), &[u[0]]).to_vec()
    }

    fn jacobians(&self, x: &[f64], _u: &[f64]) -> (DMatrix<f64>, DMatrix<f64>) {
        let Self { kv, r, j, kd, kt, m, big_m, k, c, .. } = *self;
        let w = x[OMEGA].abs();
        let mut a = DMatrix::zeros(5, 5);
        a[(OMEGA, OMEGA)] = -kv * kv / (j * r) - 2.0 * kd * w / j;
        a[(X_P, X_P_DOT)] = 1.0;
        a[(X_P_DOT, OMEGA)] = 2.0 * kt * w / m;
        a[(X_P_DOT, X_P)] = -k / m;
        a[(X_P_DOT, X_P_DOT)] = -c / m;
        a[(X_P_DOT, X_M)] = k / m;
        a[(X_P_DOT, X_M_DOT)] = c / m;
        a[(X_M, X_M_DOT)] = 1.0;
        a[(X_M_DOT, X_P)] = k / big_m;
        a[(X_M_DOT, X_P_DOT)] = c / big_m;
        a[(X_M_DOT, X_M)] = -k / big_m;
        a[(X_M_DOT, X_M_DOT)] = -c / big_m;
        let mut b = DMatrix::zeros(5, 1);
        b[(OMEGA, 0)] = kv / (j * r);
        (a, b)
    }

    fn equilibrium(&self, setpoint: &[f64]) -> Result<(Vec<f64>, Vec<f64>)> {
        let x_m = setpoint[0];
        let omega = self.hover_omega();
        let voltage = self.hover_voltage();
        if !(omega.is_finite() && voltage.is_finite()) {
            return Err(Error::Control("no finite hover equilibrium for these parameters".into()));
        }
        let x_p = x_m + self.l + self.big_m * self.g / self.k;
        Ok((vec![omega, x_p, 0.0, x_m, 0.0], vec![voltage]))
    }
}
