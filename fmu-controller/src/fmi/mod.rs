//! The FMI 2.0 Co-Simulation layer of the controller.
//!
//! | file | what it holds |
//! |---|---|
//! | `variables.rs` | the interface table (value references, types, ranges, descriptions) and the GUID |
//! | `model_description.rs` | `modelDescription.xml`, generated from the table |
//! | `documentation.rs` | `documentation/index.html`, generated from the table |
//! | `protocol.rs` | FMI states and statuses, which calls each state allows |
//! | `instance.rs` | the state machine, the calls and the sample timing, in Rust types |
//! | `exports.rs` | the `extern "C"` functions (pointer checks, registry, panic barrier) |
//! | `logger.rs` | the importer's logger callback and the log categories |
//! | `snapshot.rs` | the serialized FMU state (versioned bytes) |

pub mod documentation;
pub mod exports;
mod instance;
mod logger;
pub mod model_description;
mod protocol;
pub mod snapshot;
pub mod variables;
