//! The dynamics core: pure physics and control. Nothing here knows about egui, wgpu or winit
//! (a test keeps it that way), so the app, the CLI and the tests share it unchanged.

#[macro_use]
pub mod setup;
pub mod control;
pub mod error;
pub mod integrate;
pub mod linearize;
pub mod lqr;
pub mod model;
pub mod sim;
pub mod spec;
pub mod sweep;
pub mod systems;

pub use control::{Controller, Signal, Waveform};
pub use error::{Error, Result};
pub use integrate::{Integrator, Method};
pub use linearize::{Analysis, Linearization, Stability};
pub use lqr::LqrDesign;
pub use model::{Event, EventKind, Model};
pub use setup::{ControlConfig, ControlMode, Setup, SystemKind};
pub use sim::{Sim, Simulation, Stats};
pub use spec::{Quantity, QuantityKind, Range, SystemSpec};
