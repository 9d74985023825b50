//! Scenarios: a bus speed trace turned into the HESS power demand by a longitudinal vehicle model.

pub mod cycle;
pub mod vehicle;

pub use cycle::{CycleError, DriveCycle};
pub use vehicle::{DemandProfile, Vehicle};
