//! The four systems of SYSTEMS.md, one file each.

pub mod drone;
pub mod pendulum;
pub mod pulleys;
pub mod robot;

pub use drone::Drone;
pub use pendulum::Pendulum;
pub use pulleys::Pulleys;
pub use robot::Robot;
