//! The generic parts of an FMI 2.0 Co-Simulation slave, once, for both FMUs of the project
//! (`fmu-plant`, `fmu-controller`): each FMU keeps its variable table, its instance (the calls in
//! Rust types) and its `extern "C"` glue; what every slave needs the same way lives here.
//!
//! | module | what it holds |
//! |---|---|
//! | [`protocol`] | `Status`, the states of the CS state machine, which calls each state allows |
//! | [`logger`] | the importer's logger callback, the log categories of `fmi2SetDebugLogging` |
//! | [`ffi`] | the registry of live instances, array/string arguments, `fmi2Status` |
//! | [`model_description`] | `modelDescription.xml` written from what an FMU declares |

pub mod ffi;
pub mod logger;
pub mod model_description;
pub mod protocol;
