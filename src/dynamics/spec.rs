//! Declarations: what a system has (states, inputs, parameters, setpoints), with names, units,
//! defaults and valid ranges, and the checks of values against them. CLI flags, JSON keys,
//! scenario keys, UI sliders and error messages are all built from these lists; nothing
//! downstream spells a name out again.

use super::error::{Error, Result};
pub use super::format::{fmt_num, fmt_short};
pub use super::quantity::{Quantity, QuantityKind, Range};

/// The declaration of one system.
#[derive(Debug)]
pub struct SystemSpec {
    /// Public name: `pulleys`, `pendulum`, `drone`, `robot`.
    pub name: &'static str,
    /// One line.
    pub description: &'static str,
    /// State variables, in state order. `default` is the documented default initial state for
    /// the default parameters (some depend on the parameters, see `Model::default_state`).
    pub states: &'static [Quantity],
    /// Inputs, in input order; `range` is what `--input` and the sliders accept.
    pub inputs: &'static [Quantity],
    /// Physical parameters, in the order the model reads them.
    pub parameters: &'static [Quantity],
    /// Free coordinates that pick one equilibrium of a family (pulleys `x`, drone `x_m`,
    /// robot `theta1`).
    pub setpoints: &'static [Quantity],
    /// Default fixed step of RK4 [s].
    pub default_dt: f64,
    /// Default LQR weights, in state and input order.
    pub default_q: &'static [f64],
    pub default_r: &'static [f64],
    /// Public states on a circle: the equations take them only through `sin` and `cos`, so
    /// `x` and `x + 2 pi` are the same configuration (the robot's tilt, the pendulum's
    /// azimuth). A distance from an equilibrium in them is measured the short way round
    /// ([`wrap_angle`](super::trig::wrap_angle)): by a map's tolerance and its settle zone.
    pub angles: &'static [usize],
}

impl SystemSpec {
    pub fn list(&self, kind: QuantityKind) -> &'static [Quantity] {
        match kind {
            QuantityKind::State => self.states,
            QuantityKind::Input => self.inputs,
            QuantityKind::Parameter => self.parameters,
            QuantityKind::Setpoint => self.setpoints,
        }
    }

    pub fn index(&self, kind: QuantityKind, name: &str) -> Option<usize> {
        self.list(kind).iter().position(|q| q.name == name)
    }

    pub fn names(&self, kind: QuantityKind) -> Vec<&'static str> {
        self.list(kind).iter().map(|q| q.name).collect()
    }

    pub fn default_params(&self) -> Vec<f64> {
        self.parameters.iter().map(|q| q.default).collect()
    }
}

/// Checks one value against its declaration.
pub fn check_value(
    spec: &'static SystemSpec,
    kind: QuantityKind,
    q: &'static Quantity,
    value: f64,
) -> Result<()> {
    if value.is_finite() && q.range.contains(value) {
        Ok(())
    } else {
        Err(Error::OutOfRange { kind, system: spec.name, quantity: q, value })
    }
}

/// Checks every value of a list against its declaration.
pub fn check_values(spec: &'static SystemSpec, kind: QuantityKind, values: &[f64]) -> Result<()> {
    spec.list(kind).iter().zip(values).try_for_each(|(q, &v)| check_value(spec, kind, q, v))
}

/// Finds a declared name, or explains which names exist.
pub fn lookup(spec: &'static SystemSpec, kind: QuantityKind, name: &str) -> Result<usize> {
    spec.index(kind, name).ok_or_else(|| Error::UnknownName {
        kind,
        system: spec.name,
        name: name.to_string(),
        allowed: spec.names(kind),
    })
}

/// Checks the LQR weights: one per state and input, finite, `Q >= 0`, `R > 0`.
pub fn check_weights(spec: &'static SystemSpec, q: &[f64], r: &[f64]) -> Result<()> {
    let names = |kind| spec.names(kind).join(", ");
    if spec.inputs.is_empty() {
        return Err(Error::Unsupported(format!(
            "'{}' has no inputs, so there is no controller to design: it runs open loop only",
            spec.name
        )));
    }
    for (matrix, kind, weights) in [("Q", QuantityKind::State, q), ("R", QuantityKind::Input, r)] {
        let declared = spec.list(kind);
        if weights.len() != declared.len() {
            return Err(Error::Weights(format!(
                "{matrix} needs {} weight{} for '{}' (one per {}: {}), got {}",
                declared.len(),
                if declared.len() == 1 { "" } else { "s" },
                spec.name,
                kind.noun(),
                names(kind),
                weights.len()
            )));
        }
    }
    let check =
        |matrix: &str, noun: &str, bound: &str, ok: fn(f64) -> bool, weights: &[f64], names: &[Quantity]| {
            match weights.iter().zip(names).find(|(w, _)| !(w.is_finite() && ok(**w))) {
                Some((w, q)) => Err(Error::Weights(format!(
                    "{matrix} weight of {noun} '{}' must be a finite number {bound}, got {}",
                    q.name,
                    fmt_num(*w)
                ))),
                None => Ok(()),
            }
        };
    check("Q", "state", ">= 0", |w| w >= 0.0, q, spec.states)?;
    check("R", "input", "> 0", |w| w > 0.0, r, spec.inputs)
}

/// A system's parameters as a struct with named fields, built from and read back to the values
/// in declaration order. [`declare_system!`] implements it; generic code (the registry, the
/// simulation) goes through it, and concrete code reads the named fields.
pub trait Parameters: Sized {
    /// From one value per declared parameter, in declaration order (validated by the caller);
    /// a missing value takes its default.
    fn from_params(values: &[f64]) -> Self;
    /// The values in declaration order.
    fn params(&self) -> Vec<f64>;
}

/// Declares one system, once: its `SPEC` (names, units, defaults, ranges, descriptions), the
/// model struct with one named `f64` field per parameter (plus `Default`, `from_params` and
/// `params`), and named indices of the public states (`state::THETA2`) and inputs
/// (`input::TAU`), so that nothing downstream reads a state by a literal number.
///
/// ```ignore
/// declare_system! {
///     /// Parameters of the robot (SI units).
///     pub struct Robot { derived: Derived = Derived::of }
///     "robot": "a two-wheeled self-balancing robot";
///     states {
///         THETA1 "theta1": "rad" = 0.0, Range::any(), "wheel angle";
///     }
///     inputs { TAU "tau": "N m" = 0.0, Range::closed(-50.0, 50.0), "motor torque"; }
///     parameters {
///         m1 "m1": "kg" = 2.0, Range::positive(100.0), "wheel mass";
///     }
///     setpoints [ Quantity::new("theta1", "rad", 0.0, Range::any(), "wheel angle to hold") ]
///     default_dt: 1e-3, default_q: &[1.0], default_r: &[1.0], angles: &[],
/// }
/// ```
///
/// A field after the struct name (`derived: Derived = Derived::of`) is computed from the
/// parameters by the given function whenever the struct is built.
macro_rules! declare_system {
    (
        $(#[$meta:meta])*
        pub struct $model:ident { $( $extra:ident : $extra_ty:ty = $extra_init:path ),* $(,)? }
        $name:literal: $description:literal;
        states {
            $( $sconst:ident $sname:literal : $sunit:literal = $sdefault:expr, $srange:expr, $sdesc:literal; )*
        }
        inputs {
            $( $iconst:ident $iname:literal : $iunit:literal = $idefault:expr, $irange:expr, $idesc:literal; )*
        }
        parameters {
            $( $field:ident $pname:literal : $punit:literal = $pdefault:literal, $prange:expr, $pdesc:literal; )*
        }
        setpoints [ $( $setpoint:expr ),* $(,)? ]
        default_dt: $dt:expr, default_q: $q:expr, default_r: $r:expr, angles: $angles:expr $(,)?
    ) => {
        $(#[$meta])*
        #[derive(Clone, Debug, PartialEq)]
        pub struct $model {
            $(
                #[doc = concat!($pdesc, " [", $punit, "] (default ", stringify!($pdefault), ").")]
                pub $field: f64,
            )*
            $( $extra: $extra_ty, )*
        }

        impl $model {
            /// The parameter declarations, in order.
            pub const PARAMETERS: &'static [$crate::dynamics::spec::Quantity] = &[
                $( $crate::dynamics::spec::Quantity::new($pname, $punit, $pdefault, $prange, $pdesc), )*
            ];

            /// From one value per parameter in declaration order (validated by the caller); a
            /// missing value takes its default.
            #[allow(unused_assignments, unused_mut)]
            pub fn from_params(values: &[f64]) -> Self {
                let mut values = values.iter().copied();
                let mut model = Self {
                    $( $field: values.next().unwrap_or($pdefault), )*
                    $( $extra: Default::default(), )*
                };
                $( model.$extra = $extra_init(&model); )*
                model
            }

            /// The values in declaration order.
            pub fn params(&self) -> Vec<f64> {
                vec![$( self.$field ),*]
            }
        }

        impl Default for $model {
            fn default() -> Self {
                Self::from_params(&[])
            }
        }

        impl $crate::dynamics::spec::Parameters for $model {
            fn from_params(values: &[f64]) -> Self {
                $model::from_params(values)
            }

            fn params(&self) -> Vec<f64> {
                $model::params(self)
            }
        }

        /// The declaration.
        pub static SPEC: $crate::dynamics::spec::SystemSpec = $crate::dynamics::spec::SystemSpec {
            name: $name,
            description: $description,
            states: &[
                $( $crate::dynamics::spec::Quantity::new($sname, $sunit, $sdefault, $srange, $sdesc), )*
            ],
            inputs: &[
                $( $crate::dynamics::spec::Quantity::new($iname, $iunit, $idefault, $irange, $idesc), )*
            ],
            parameters: $model::PARAMETERS,
            setpoints: &[ $( $setpoint ),* ],
            default_dt: $dt,
            default_q: $q,
            default_r: $r,
            angles: $angles,
        };

        /// Indices of the public states, in state order.
        pub mod state {
            #[allow(non_camel_case_types, clippy::upper_case_acronyms, dead_code)]
            enum Index { $( $sconst ),* }
            $(
                #[doc = concat!("`", $sname, "` [", $sunit, "]: ", $sdesc, ".")]
                pub const $sconst: usize = Index::$sconst as usize;
            )*
        }

        /// Indices of the inputs, in input order.
        pub mod input {
            #[allow(non_camel_case_types, clippy::upper_case_acronyms, dead_code)]
            enum Index { $( $iconst ),* }
            $(
                #[doc = concat!("`", $iname, "` [", $iunit, "]: ", $idesc, ".")]
                pub const $iconst: usize = Index::$iconst as usize;
            )*
        }
    };
}
pub(crate) use declare_system;
