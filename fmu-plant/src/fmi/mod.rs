//! The FMI 2.0 Co-Simulation layer: everything about the protocol lives here, the physics none.
//!
//! | file | what it holds |
//! |---|---|
//! | `variables.rs` | the interface table (value references, units, descriptions) and the GUID |
//! | `model_description.rs` | `modelDescription.xml`, generated from the table |
//! | `instance.rs` | the state machine and the calls, in Rust types |
//! | `exports.rs` | the `extern "C"` functions (pointer checks, panic barrier) |
//! | `snapshot.rs` | the serialized FMU state (versioned byte layout) |
//!
//! The generic parts (states and the calls each allows, the logger, the instance registry and
//! the pointer helpers) live once in the shared `fmi2-slave` crate, used by both FMUs.

pub mod exports;
mod instance;
pub mod model_description;
mod snapshot;
pub mod variables;
