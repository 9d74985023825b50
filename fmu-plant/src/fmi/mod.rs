//! The FMI 2.0 and FMI 3.0 Co-Simulation layer: everything about the protocol lives here, the
//! physics none.
//!
//! | file | what it holds |
//! |---|---|
//! | `variables.rs` | the interface table (value references, units, descriptions) and the GUID |
//! | `model_description.rs` | the model description (FMI 2.0 and FMI 3.0 XML), generated from the table |
//! | `instance.rs` | the plant's side of each call (a `fmi_slave::slave::Slave`), in Rust types |
//! | `exports.rs` | the `extern "C"` functions: `fmi_slave::export_fmi2!` and `export_fmi3!` over the instance |
//! | `snapshot.rs` | the serialized FMU state (versioned byte layout) |
//!
//! The protocol (the state machine, both C ABIs with their pointer checks and panic barrier, the
//! model descriptions' XML, the GUID, the logger) lives once in the shared `fmi-slave` crate,
//! used by both FMUs.

pub mod exports;
mod instance;
pub mod model_description;
mod snapshot;
pub mod variables;
