//! The generic parts of an FMI Co-Simulation slave, once, for both FMUs of the project
//! (`fmu-plant`, `fmu-controller`) and both standards (FMI 2.0 and FMI 3.0): each FMU keeps its
//! variable table, its snapshot's bytes and its instance (the model's side of each call, as a
//! [`slave::Slave`]); the state machine, the two C ABIs, the two model descriptions and the GUID
//! are written here once.
//!
//! | module | what it holds |
//! |---|---|
//! | [`protocol`] | `Status`, the states of the CS state machine, which calls each state allows, the standards |
//! | [`logger`] | the importer's logger callback (either standard), the log categories |
//! | [`slave`] | what a model implements to be a slave ([`slave::Slave`]), its FMU states |
//! | [`c_abi`] | the C functions over any [`slave::Slave`]: `fmi2`, `fmi3`, what they share; [`export_fmi2!`], [`export_fmi3!`] |
//! | [`model_description`] | `modelDescription.xml` of either standard from what an FMU declares |
//! | [`guid`] | the GUID (FMI 3.0: instantiation token) derived from an FMU's interface |

pub mod c_abi;
pub mod guid;
pub mod logger;
pub mod model_description;
pub mod protocol;
pub mod slave;

/// The FMI header bindings, for the exported signatures.
pub use fmi2_sys;
pub use fmi3_sys;
