//! The generic parts of an FMI 2.0 Co-Simulation slave, once, for both FMUs of the project
//! (`fmu-plant`, `fmu-controller`): each FMU keeps its variable table, its snapshot's bytes and its
//! instance (the model's side of each call, as a [`slave::Slave`]); the state machine, the C ABI,
//! the model description's XML and the GUID are written here once.
//!
//! | module | what it holds |
//! |---|---|
//! | [`protocol`] | `Status`, the states of the CS state machine, which calls each state allows |
//! | [`logger`] | the importer's logger callback, the log categories of `fmi2SetDebugLogging` |
//! | [`ffi`] | the registry of live instances, array/string arguments, `fmi2Status` |
//! | [`model_description`] | `modelDescription.xml` written from what an FMU declares |
//! | [`guid`] | the GUID derived from an FMU's interface |
//! | [`slave`] | what a model implements to be a slave ([`slave::Slave`]), its FMU states |
//! | [`exports`] | the C ABI over any [`slave::Slave`], exported by [`export_fmi2!`] |

pub mod exports;
pub mod ffi;
pub mod guid;
pub mod logger;
pub mod model_description;
pub mod protocol;
pub mod slave;

/// The FMI 2.0 header bindings, for the exported signatures.
pub use fmi2_sys as sys;
