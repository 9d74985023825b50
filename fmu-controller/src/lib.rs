//! The HESS controller as an FMI 2.0 Co-Simulation FMU (`HessController.fmu`): the SIC
//! supervisor, MPC+ / MPC−, the sequential estimator (or the multi-scale EKF baseline) and the
//! power-tracking layer of the orchestrator (`orchestrator::runner::digital`), behind the C ABI.
//!
//! - the algorithm lives in the orchestrator library, free of FFI;
//! - [`fmi`]: the protocol (state machine, logging, value references, FMU state), free of
//!   algorithm.

pub mod fmi;
