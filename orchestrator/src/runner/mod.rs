//! The closed loop over the plant FMU (`closed_loop.rs`), the plant as the loop sees it
//! (`plant.rs`), and the terminal power-tracking layer (`tracking.rs`).

pub mod closed_loop;
pub mod config;
pub mod digital;
pub mod experiment;
pub mod fmu_timing;
pub mod plant;
pub mod preflight;
pub mod tracking;

pub use closed_loop::{ArmResult, ArmSpec, ControllerPlan, EstimatorKind, Sample, run_arm};
pub use config::RunConfig;
pub use plant::{AppliedInput, FmuPlant, PlantError, PlantMeasurement};
