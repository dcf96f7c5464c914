//! The dynamics core: pure physics and control. Nothing here knows about egui, wgpu or winit
//! (a test keeps it that way), so the app, the CLI and the tests share it unchanged.
//!
//! Layers, each importing only from those above it in this list: `format`, `trig` (`sin` and
//! `cos` of our own, the same bits on one value and on lanes), `noise` (seeded normal numbers), `quantity`,
//! `error`, `spec` (declarations and their checks), `model` (the trait systems implement),
//! `control`, `digital` (the sampled loop's discrete part: sensor, observer, hold, delay), `integrate`, `spectrum`, `lqr`, `discrete` (sampled design: ZOH, DARE, Kalman), `linearize`, `systems` (the four systems and their registry),
//! `design` (controllers from configurations), `sim` (stepping with events), `batch` (many runs side by side), `simulation` (`Simulation` for `Sim`), `linear_sim`
//! (the linearization stepped like the model), `setup` (a whole
//! validated run), `roa` (region-of-attraction maps), `table` (a recorded run as CSV or
//! JSON), `response` (step metrics).

pub mod batch;
pub mod control;
pub mod design;
pub mod digital;
pub mod discrete;
pub mod error;
pub mod format;
pub mod integrate;
pub mod linear_sim;
pub mod linearize;
pub mod lqr;
pub mod model;
pub mod noise;
pub mod quantity;
pub mod response;
pub mod roa;
pub mod setup;
pub mod sim;
mod simulation;
pub mod spec;
pub mod spectrum;
pub mod systems;
pub mod table;
pub mod trig;

pub use control::{Controller, Signal, Waveform};
pub use design::{
    ControlConfig, ControlMode, GainDesign, LoopConfig, LoopSetting, ObserverKind, dlqr_source, lqe_source,
    lqr_source,
};
pub use error::{Error, Field, Result};
pub use integrate::{Integrator, Method};
pub use linearize::{Analysis, LinearModel, Linearization, MatrixFormat, Mode, Stability};
pub use lqr::LqrDesign;
pub use model::{Event, EventKind, Model};
pub use quantity::{Quantity, QuantityKind, Range};
pub use response::{StepMetrics, StepTracker};
pub use setup::{ModelKind, RunResponse, Setup, StepResponse};
pub use sim::{Sim, Simulation, Stats};
pub use spec::{Parameters, SystemSpec};
pub use systems::SystemKind;
pub use table::{Column, Table};
