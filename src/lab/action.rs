//! What the front ends ask the lab to do. Panels, buttons and keyboard shortcuts all produce
//! these (egui's demo app calls them commands), and [`crate::lab::Lab::apply`] carries them out:
//! nothing else changes the lab's state.

use super::map::MapSettings;
use crate::dynamics::design::Weight;
use crate::dynamics::{ControlConfig, Integrator, SystemKind};
use crate::scenario::Scenario;

#[derive(Clone, Debug, PartialEq)]
pub enum Action {
    /// Switch to a system (its session keeps its state).
    Select(SystemKind),
    /// Play when paused, pause when playing.
    TogglePlay,
    /// Pause and take one integrator step.
    Step,
    /// Restart the current system from its initial state.
    Reset,
    /// Simulated seconds per wall-clock second, in [`crate::lab::SPEED_RANGE`].
    SetSpeed(f64),
    /// New parameter values (declaration order).
    SetParams(Vec<f64>),
    /// New initial-state overrides (`None`: the default); restarts from them.
    SetInit(Vec<Option<f64>>),
    /// A new control configuration, applied while the simulation runs.
    SetControl(Box<ControlConfig>),
    /// New integrator settings.
    SetIntegrator(Integrator),
    /// Run RK4 beyond its stability for the setup after all (it waits otherwise).
    RunBeyondLimit,
    /// Whether the camera follows the moving subject.
    SetFollow(bool),
    /// Back to the system's default view.
    ResetCamera,
    /// Turn the camera by a drag [rad].
    Orbit { yaw: f32, pitch: f32 },
    /// Zoom by a factor (below 1 moves closer).
    Zoom(f32),
    /// Run the linear model beside the nonlinear one (from where the run is) or stop it.
    SetGhost(bool),
    /// Which LQR weight the pole map's root locus sweeps (`None`: no locus).
    SetLocus(Option<Weight>),
    /// The phase portrait's axes and the region-of-attraction map's extent, cells, horizon
    /// and tolerance.
    SetMapSettings(MapSettings),
    /// Compute and draw the region-of-attraction map behind the phase portrait, or not.
    SetMapOn(bool),
    /// Pull a body's handle ([`crate::scene::handles`]) towards a point with a spring while the
    /// pointer holds it, or let go (`None`).
    Drag(Option<crate::lab::session::Drag>),
    /// Give a forced coordinate ([`crate::dynamics::SystemKind::forced`]) a kick: a generalized
    /// impulse [N s or N m s] over a few milliseconds.
    Kick { coordinate: usize, impulse: f64 },
    /// Forget the run's kicks (a restart no longer replays them).
    ClearKicks,
    /// Load a scenario into its system's session and switch to it.
    LoadScenario(Box<Scenario>),
}
