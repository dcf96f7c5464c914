//! The four systems (one file each, see `docs/physics.md`) and their registry: [`SystemKind`]
//! names them, [`with_model!`] runs generic code with the model type of a kind, and [`Kind`]
//! ties each model type back to its kind.

/// Runs `$body` with `$S` the model type and `$N`, `$M` its sizes for the system `$kind`.
macro_rules! with_model {
    ($kind:expr, |$S:ident, $N:ident, $M:ident| $body:expr) => {{
        use $crate::dynamics::systems::SystemKind as K;
        // One arm per system: its model type, state count and input count.
        macro_rules! arm {
            ($model:ident, $n:literal, $m:literal) => {{
                type $S = $crate::dynamics::systems::$model;
                #[allow(non_upper_case_globals, unused)]
                const $N: usize = $n;
                #[allow(non_upper_case_globals, unused)]
                const $M: usize = $m;
                $body
            }};
        }
        match $kind {
            K::Pulleys => arm!(Pulleys, 6, 1),
            K::Pendulum => arm!(Pendulum, 6, 0),
            K::Drone => arm!(Drone, 5, 1),
            K::Robot => arm!(Robot, 4, 1),
        }
    }};
}
pub(crate) use with_model;

pub mod drone;
pub mod pendulum;
pub mod pulleys;
pub mod robot;

pub use drone::Drone;
pub use pendulum::Pendulum;
pub use pulleys::Pulleys;
pub use robot::Robot;

use super::error::{Error, Result};
use super::model::Model as _;
use super::spec::SystemSpec;

/// The four systems.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum SystemKind {
    #[default]
    Pulleys,
    Pendulum,
    Drone,
    Robot,
}

impl SystemKind {
    pub const ALL: [Self; 4] = [Self::Pulleys, Self::Pendulum, Self::Drone, Self::Robot];

    pub fn spec(self) -> &'static SystemSpec {
        match self {
            Self::Pulleys => &pulleys::SPEC,
            Self::Pendulum => &pendulum::SPEC,
            Self::Drone => &drone::SPEC,
            Self::Robot => &robot::SPEC,
        }
    }

    pub fn name(self) -> &'static str {
        self.spec().name
    }

    /// The position of this kind in [`SystemKind::ALL`] (the app keeps one session each).
    pub fn index(self) -> usize {
        self as usize
    }

    pub fn from_name(name: &str) -> Result<Self> {
        Self::ALL.into_iter().find(|k| k.name() == name).ok_or_else(|| Error::UnknownSystem {
            name: name.to_string(),
            allowed: Self::ALL.iter().map(|k| k.name()).collect(),
        })
    }

    /// The default initial state for parameters `params` (public order).
    pub fn default_state(self, params: &[f64]) -> Vec<f64> {
        with_model!(self, |S, _N, _M| S::from_params(params).default_state())
    }

    /// The values state `state` can take with parameters `params`, where they differ from its
    /// declared range.
    pub fn state_limits(self, params: &[f64], state: usize) -> Option<(f64, f64)> {
        with_model!(self, |S, _N, _M| S::from_params(params).state_limits(state))
    }

    /// The default input for parameters `params`.
    pub fn default_input(self, params: &[f64]) -> Vec<f64> {
        with_model!(self, |S, _N, _M| S::from_params(params).default_input().to_vec())
    }

    /// The coordinates a force from outside can act on (a disturbance, a push).
    pub fn forced(self) -> &'static [crate::dynamics::model::Forced] {
        with_model!(self, |S, _N, _M| <S as crate::dynamics::model::Model<_N, _M>>::FORCED)
    }

    /// The forced coordinate called `name`, or an error listing them.
    pub fn forced_coordinate(self, name: &str) -> crate::dynamics::error::Result<usize> {
        let forced = self.forced();
        forced.iter().position(|f| f.name == name.trim()).ok_or_else(|| {
            crate::dynamics::error::Error::Unsupported(format!(
                "no force from outside can act on '{}' of '{}': it takes one on {}",
                name.trim(),
                self.name(),
                forced.iter().map(|f| f.name).collect::<Vec<_>>().join(", ")
            ))
        })
    }
}

/// Ties a model type to its [`SystemKind`].
pub trait Kind {
    const KIND: SystemKind;
}

impl Kind for Pulleys {
    const KIND: SystemKind = SystemKind::Pulleys;
}
impl Kind for Pendulum {
    const KIND: SystemKind = SystemKind::Pendulum;
}
impl Kind for Drone {
    const KIND: SystemKind = SystemKind::Drone;
}
impl Kind for Robot {
    const KIND: SystemKind = SystemKind::Robot;
}
