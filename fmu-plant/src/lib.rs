//! The HESS plant (battery pack ECM, monitored 18650 cell, supercapacitor).
//!
//! - [`physics`]: the equations, free of FFI.
//! - [`fmi`]: the FMI 2.0 Co-Simulation C ABI around them (protocol, state machine, logging,
//!   value references), and the variable table from which `modelDescription.xml` is generated.

pub mod fmi;
pub mod physics;
