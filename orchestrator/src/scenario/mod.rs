//! Scenarios: a bus speed trace turned into the HESS power demand by a longitudinal vehicle model,
//! or a measured power log used as the demand directly.

pub mod cycle;
pub mod vehicle;

pub use cycle::{CycleError, DriveCycle, PowerLog};
pub use vehicle::{DemandProfile, Vehicle};
