//! The contract every system implements: a pure derivative function over a fixed-size state,
//! the hybrid parts (modes, guards, switches), and the analysis hooks in public coordinates.

use nalgebra::DMatrix;
use serde::Serialize;

use super::error::Result;
use super::quantity::Quantity;
use super::spec::{Parameters, SystemSpec};

/// What happened at a mode switch.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum EventKind {
    /// The rotor stopped and Coulomb friction holds it.
    Stick,
    /// The rotor broke free of Coulomb friction.
    Breakaway,
    /// A body left the ground.
    Liftoff,
    /// A body landed (plastic: its velocity is zeroed).
    Touchdown,
    /// The robot's body hit the floor.
    Fell,
}

impl EventKind {
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Stick => "stick",
            Self::Breakaway => "breakaway",
            Self::Liftoff => "liftoff",
            Self::Touchdown => "touchdown",
            Self::Fell => "fell",
        }
    }
}

/// One located mode switch.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Event {
    /// Time of the switch [s], located to within 1e-9 s.
    pub t: f64,
    pub kind: EventKind,
    /// Which body or part: `rotor`, `platform`, `load`, `body`.
    pub detail: &'static str,
    /// Change of the energy ([`Model::energy`]) at the switch [J]: negative at a plastic impact,
    /// 0 where the energy is continuous.
    pub energy_change: f64,
}

impl Event {
    /// An event with no energy change (the simulation fills in the change at impacts).
    pub fn new(t: f64, kind: EventKind, detail: &'static str) -> Self {
        Self { t, kind, detail, energy_change: 0.0 }
    }
}

/// A coordinate an external generalized force can act on (a disturbance, a push).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Forced {
    /// The coordinate, as the rest of the project names it (`theta2`; the pendulum's bob `x`).
    pub name: &'static str,
    /// The force's unit: `N` on a length, `N m` on an angle.
    pub unit: &'static str,
    /// What the force is, in words.
    pub description: &'static str,
    /// The integrated value that is the coordinate's rate (the force's power is force times it).
    pub rate: usize,
}

/// Most forced coordinates a system has.
pub const MAX_FORCED: usize = 3;

/// External generalized forces, one per forced coordinate ([`Model::FORCED`]) [N or N m];
/// none by default.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct External {
    pub forces: [f64; MAX_FORCED],
}

impl External {
    /// No force (a model's field starts so).
    pub fn none<T>(_model: &T) -> Self {
        Self::default()
    }

    /// `force` on forced coordinate `coordinate` alone.
    pub fn on(coordinate: usize, force: f64) -> Self {
        let mut forces = [0.0; MAX_FORCED];
        if let Some(f) = forces.get_mut(coordinate) {
            *f = force;
        }
        Self { forces }
    }

    /// The sum of two sets of forces.
    pub fn plus(self, other: Self) -> Self {
        Self { forces: std::array::from_fn(|i| self.forces[i] + other.forces[i]) }
    }
}

/// A linearization in the coordinates a model chooses for it: `(coordinates, x_eq, A, B)`.
/// Usually the public states; where those are singular at the equilibrium (the pendulum's
/// `theta, phi` at the bottom), coordinates that are regular there.
pub type LinearModel = (&'static [Quantity], Vec<f64>, DMatrix<f64>, DMatrix<f64>);

/// A system: data (its parameters) plus a pure derivative function.
///
/// `N` is the size of the integrated state and `M` the number of inputs. The integrated state is
/// the public state for every system but the pendulum, which integrates the bob's Cartesian
/// position and velocity to stay regular at the pole and reports `theta, phi` from them.
///
/// The parameters come from [`Parameters`] (the struct that [`declare_system!`] writes).
///
/// [`declare_system!`]: super::spec::declare_system
pub trait Model<const N: usize, const M: usize>:
    Parameters + Clone + std::fmt::Debug + Send + Sync + 'static
{
    /// The discrete part of a hybrid state (contacts, stuck rotor). `()` for smooth systems.
    type Mode: Copy + PartialEq + std::fmt::Debug + Send + Sync;
    /// Reporting memory carried along the trajectory (the pendulum's unwrapped `phi`).
    type Aux: Copy + Default + std::fmt::Debug + Send + Sync;

    /// The declaration: names, units, defaults, ranges.
    const SPEC: &'static SystemSpec;
    /// Whether the system has modes and guards; smooth systems skip event detection.
    const HYBRID: bool;
    /// Whether this is a linearization of a system rather than the system itself.
    const LINEARIZED: bool = false;
    /// Whether [`Model::project`] does anything (the batched path skips it otherwise).
    const PROJECTS: bool = false;
    /// The coordinates an external force can act on (disturbances, pushes); none by default.
    const FORCED: &'static [Forced] = &[];

    /// The model with an external force acting (every equation, guard and mode decision
    /// includes it). The default ignores it: for a model without [`Model::FORCED`] coordinates.
    fn with_external(&self, _external: External) -> Self {
        self.clone()
    }
    /// The external force's power [W]: the force times its coordinate's rate.
    fn external_power(&self, y: &[f64; N], external: External) -> f64 {
        Self::FORCED.iter().zip(external.forces).map(|(f, force)| force * y[f.rate]).sum()
    }

    /// Integrated state from public state (`SPEC.states` order).
    fn to_internal(&self, x: &[f64]) -> [f64; N];
    /// Public state from integrated state.
    fn to_public(&self, y: &[f64; N], aux: &Self::Aux, x: &mut [f64]);
    /// Reporting memory for a trajectory that starts at public state `x`.
    fn initial_aux(&self, _x: &[f64]) -> Self::Aux {
        Self::Aux::default()
    }
    /// Updates the reporting memory after each accepted step.
    fn update_aux(&self, _y: &[f64; N], _aux: &mut Self::Aux) {}

    /// The hybrid mode in words, as the UI shows it (`"rotor stuck, load on the ground"`);
    /// empty for smooth systems.
    fn describe_mode(&self, _mode: Self::Mode) -> String {
        String::new()
    }
    /// Whether the mode is a fallen one (the robot lying on the floor): a map counts a run that
    /// ends there as fallen, also one that started there.
    fn is_down(&self, _mode: Self::Mode) -> bool {
        false
    }
    /// The mode consistent with a state and input, with the state made consistent with it:
    /// where a body rests on a contact, the velocity the contact forbids is removed (by the
    /// system's impact law), and a body found inside a contact is put onto it. `previous` is
    /// the mode before an edit of the parameters (a robot lying on the floor stays on it when
    /// the floor angle moves). Used at the start and after every edit.
    fn settle(&self, _previous: Option<Self::Mode>, y: &mut [f64; N], u: &[f64; M]) -> Self::Mode {
        self.mode_at(y, u)
    }
    /// Whether a state after a step lies inside the model's domain (no body below the ground).
    /// Checked after every step: keep it cheap; [`Model::domain_violation`] says why not.
    fn in_domain(&self, _mode: Self::Mode, _y: &[f64; N]) -> bool {
        true
    }
    /// What the model computes at this state but the physics it stands for would not do (a
    /// rope that would go slack, a string that would have to push), in a sentence each. The
    /// run goes on (the model is what it is); the app says what it means.
    fn caveats(&self, _y: &[f64; N]) -> Vec<String> {
        Vec::new()
    }
    /// Why a state lies outside the model's domain, if it does.
    fn domain_violation(&self, _mode: Self::Mode, _y: &[f64; N]) -> Option<String> {
        None
    }
    /// The mode consistent with a state and input.
    fn mode_at(&self, y: &[f64; N], u: &[f64; M]) -> Self::Mode;
    /// Time derivative of the integrated state in a mode.
    fn rhs(&self, mode: Self::Mode, y: &[f64; N], u: &[f64; M]) -> [f64; N];
    /// The smallest of the mode's guard functions: non-negative while the mode holds, negative
    /// once it must switch.
    fn guard(&self, _mode: Self::Mode, _y: &[f64; N], _u: &[f64; M]) -> f64 {
        f64::INFINITY
    }
    /// Whether [`Model::guard`] reads the input in this mode (if not, the step skips evaluating
    /// the controller at its end point just for the guard).
    fn guard_reads_input(&self, _mode: Self::Mode) -> bool {
        true
    }
    /// Called at a located guard crossing: fixes up the state (zeroes a landing velocity, say),
    /// records what happened and returns the new mode.
    fn switch(
        &self,
        mode: Self::Mode,
        _t: f64,
        _y: &mut [f64; N],
        _u: &[f64; M],
        _events: &mut Vec<Event>,
    ) -> Self::Mode {
        mode
    }
    /// The state whose sine and cosine the equations take in `mode` (the robot's tilt), where
    /// there is one: then RK4's stages share them. The first stage takes [`trig::sincos`] of
    /// the step's angle, and the others turn it by their small increment of the angle
    /// ([`trig::rotate`], 21 operations) instead of a whole `sin`/`cos` of their own (38). The
    /// scalar step and the lanes do the same, so they keep the same bits.
    ///
    /// [`trig::sincos`]: super::trig::sincos
    /// [`trig::rotate`]: super::trig::rotate
    fn trig_state(&self, _mode: Self::Mode) -> Option<usize> {
        None
    }
    /// [`Model::rhs`] with `(sin, cos)` of the [`Model::trig_state`] given: the same bits as
    /// `rhs` where they are [`super::trig::sincos`]'s.
    #[inline(always)]
    fn rhs_at(&self, mode: Self::Mode, y: &[f64; N], u: &[f64; M], _sin_cos: (f64, f64)) -> [f64; N] {
        self.rhs(mode, y, u)
    }
    /// [`Model::rhs_at`] on `L` lanes (see [`Model::rhs_lanes`]).
    #[inline(always)]
    fn rhs_at_lanes<const L: usize>(
        &self,
        mode: Self::Mode,
        y: &[[f64; L]; N],
        u: &[[f64; L]; M],
        _sin: &[f64; L],
        _cos: &[f64; L],
    ) -> [[f64; L]; N] {
        self.rhs_lanes(mode, y, u)
    }
    /// [`Model::rhs`] on `L` lanes at once, all in `mode` (structure of arrays: `y[i][lane]`),
    /// with exactly the arithmetic of `rhs` in each lane (the batched path relies on the same
    /// bits). The default goes lane by lane; a system whose step is hot in maps writes it so
    /// that the compiler can run the lanes side by side.
    #[inline(always)]
    fn rhs_lanes<const L: usize>(
        &self,
        mode: Self::Mode,
        y: &[[f64; L]; N],
        u: &[[f64; L]; M],
    ) -> [[f64; L]; N] {
        lane_by_lane(self, mode, y, u)
    }
    /// [`Model::input_power`] on `L` lanes (see [`Model::rhs_lanes`]).
    #[inline(always)]
    fn input_power_lanes<const L: usize>(&self, y: &[[f64; L]; N], u: &[[f64; L]; M]) -> [f64; L] {
        std::array::from_fn(|lane| self.input_power(&lane_of(y, lane), &lane_of(u, lane)))
    }
    /// [`Model::guard`] on `L` lanes, all in `mode` (see [`Model::rhs_lanes`]).
    #[inline(always)]
    fn guard_lanes<const L: usize>(
        &self,
        mode: Self::Mode,
        y: &[[f64; L]; N],
        u: &[[f64; L]; M],
    ) -> [f64; L] {
        std::array::from_fn(|lane| self.guard(mode, &lane_of(y, lane), &lane_of(u, lane)))
    }
    /// [`Model::in_domain`] on `L` lanes, all in `mode` (see [`Model::rhs_lanes`]).
    #[inline(always)]
    fn in_domain_lanes<const L: usize>(&self, mode: Self::Mode, y: &[[f64; L]; N]) -> [bool; L] {
        std::array::from_fn(|lane| self.in_domain(mode, &lane_of(y, lane)))
    }
    /// Returns a state to its constraint manifold after a step (the pendulum's sphere).
    fn project(&self, _y: &mut [f64; N]) {}

    /// Mechanical energy [J]: kinetic plus potential, `T + V`.
    fn energy(&self, y: &[f64; N]) -> f64;
    /// The power the inputs put into the mechanics [W]: the generalized force times the rate
    /// of its coordinate (`tau theta2_dot` on the pulleys). Its integral is the inputs' work
    /// `W_in`, so that `T + V - W_in` is constant where nothing dissipates. 0 where the input
    /// is not a mechanical force (the drone's voltage).
    fn input_power(&self, _y: &[f64; N], _u: &[f64; M]) -> f64 {
        0.0
    }
    /// Whether `T + V - W_in` is conserved with these parameters (nothing dissipates).
    fn conserves_energy(&self) -> bool;
    /// A second conserved quantity, where the system has one (`p_phi` for the pendulum).
    fn momentum(&self, _y: &[f64; N]) -> Option<(&'static str, &'static str, f64)> {
        None
    }

    /// The documented default initial state (public order) for these parameters.
    fn default_state(&self) -> Vec<f64>;
    /// The default input for these parameters.
    fn default_input(&self) -> [f64; M];
    /// The values public state `state` can take with these parameters, where they differ from
    /// its declared range (the robot's tilt reaches only the floor).
    fn state_limits(&self, _state: usize) -> Option<(f64, f64)> {
        None
    }
    /// Rejects public states that no motion can reach, with the reason.
    fn check_state(&self, _x: &[f64]) -> Result<(), String> {
        Ok(())
    }
    /// The integrated states whose error from `y_ref` a feedback law takes the short way round
    /// ([`Feedback::wrap`], bit `j` for state `j`): angles on a circle that can get farther than
    /// `pi` from it with these parameters. None by default (a linear model's states are not on
    /// a circle).
    ///
    /// [`Feedback::wrap`]: super::control::Feedback::wrap
    fn wrapped_errors(&self, _y_ref: &[f64; N]) -> u32 {
        0
    }

    /// The equations of `docs/physics.md` in public coordinates, smooth mode (no contact, rotor
    /// turning forward). Used for linearization checks and to test the integrated form.
    fn public_rhs(&self, x: &[f64], u: &[f64]) -> Vec<f64>;
    /// Analytic Jacobians `(df/dx, df/du)` of [`Model::public_rhs`].
    fn jacobians(&self, x: &[f64], u: &[f64]) -> (DMatrix<f64>, DMatrix<f64>);
    /// The equilibrium picked by setpoint values (`SPEC.setpoints` order): `(x_eq, u_eq)`.
    fn equilibrium(&self, setpoint: &[f64]) -> Result<(Vec<f64>, Vec<f64>)>;
    /// The linearization about the equilibrium `(x_eq, u_eq)` (public coordinates), in
    /// coordinates regular there: by default the public states and [`Model::jacobians`].
    fn linearize_at(&self, x_eq: &[f64], u_eq: &[f64]) -> LinearModel {
        let (a, b) = self.jacobians(x_eq, u_eq);
        (Self::SPEC.states, x_eq.to_vec(), a, b)
    }
    /// Where each coordinate of a linearization from [`Model::linearize_at`] sits in the
    /// integrated state, so that the linear model can be stepped in it (the linear ghost);
    /// `None` where it cannot. Default: the integrated state is the public one.
    fn linear_slots(&self, coordinates: &[Quantity]) -> Option<Vec<usize>> {
        (coordinates.len() == N).then(|| (0..N).collect())
    }
    /// The integrated state of the linear model at public state `x`, where the values it does
    /// not move ([`Model::linear_slots`]) stay at the equilibrium's `y_eq`: a state that
    /// [`Model::to_public`] reads back as `x`, or why the linear model has none. `None`: the
    /// integrated state is the public one (or its moved values are read back as they are set),
    /// and [`Model::to_internal`] is it.
    fn linear_to_internal(
        &self,
        _x: &[f64],
        _y_eq: &[f64; N],
    ) -> Option<std::result::Result<[f64; N], String>> {
        None
    }
}

/// Lane `lane`'s values of structure-of-arrays values `v[i][lane]`.
#[inline(always)]
pub fn lane_of<const N: usize, const L: usize>(v: &[[f64; L]; N], lane: usize) -> [f64; N] {
    std::array::from_fn(|i| v[i][lane])
}

/// [`Model::rhs`] lane by lane, into lanes (the default [`Model::rhs_lanes`]).
#[inline(always)]
pub fn lane_by_lane<S: Model<N, M>, const N: usize, const M: usize, const L: usize>(
    model: &S,
    mode: S::Mode,
    y: &[[f64; L]; N],
    u: &[[f64; L]; M],
) -> [[f64; L]; N] {
    let mut out = [[0.0; L]; N];
    for lane in 0..L {
        let d = model.rhs(mode, &lane_of(y, lane), &lane_of(u, lane));
        for (row, value) in out.iter_mut().zip(d) {
            row[lane] = value;
        }
    }
    out
}
