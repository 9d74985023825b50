//! The FMI 2.0 Co-Simulation layer of the controller.
//!
//! | file | what it holds |
//! |---|---|
//! | `variables.rs` | the interface table (value references, types, ranges, descriptions) and the GUID |
//! | `model_description.rs` | `modelDescription.xml`, generated from the table |
//! | `documentation.rs` | `documentation/index.html`, generated from the table |
//! | `instance.rs` | the state machine, the calls and the sample timing, in Rust types |
//! | `exports.rs` | the `extern "C"` functions (pointer checks, registry, panic barrier) |
//! | `snapshot.rs` | the serialized FMU state (versioned bytes) |
//!
//! The generic parts (states and the calls each allows, the logger, the instance registry and
//! the pointer helpers) live once in the shared `fmi2-slave` crate, used by both FMUs.

pub mod documentation;
pub mod exports;
mod instance;
pub mod model_description;
pub mod snapshot;
pub mod variables;
