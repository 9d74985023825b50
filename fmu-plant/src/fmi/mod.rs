//! The FMI 2.0 Co-Simulation layer: everything about the protocol lives here, the physics none.
//!
//! | file | what it holds |
//! |---|---|
//! | `variables.rs` | the interface table (value references, units, descriptions) and the GUID |
//! | `model_description.rs` | `modelDescription.xml`, generated from the table |
//! | `instance.rs` | the state machine and the calls, in Rust types |
//! | `exports.rs` | the `extern "C"` functions (pointer checks, panic barrier) |
//! | `logger.rs` | the importer's logger callback and the log categories |
//! | `snapshot.rs` | the serialized FMU state (versioned byte layout) |

pub mod exports;
mod instance;
mod logger;
pub mod model_description;
mod snapshot;
pub mod variables;
