//! General FMI 2.0 Co-Simulation importer (independent of the plant's code).
//!
//! | module | what it is |
//! |---|---|
//! | [`archive`] | unpack a `.fmu` into a private temporary folder (refusing escaping entries) |
//! | [`model_description`] | `modelDescription.xml` → typed structs, checked against the standard |
//! | [`library`] | `dlopen` the binary, resolve every FMI 2.0 CS function up front |
//! | [`instance`] | safe instance API: set/get, `do_step`, FMU state, `Drop` frees |
//! | [`logger`] | the variadic FMI logger (C, `logger.c`) forwarded to `tracing` |
//! | [`input`] | input table (CSV) with fmpy's interpolation rules |
//! | [`simulate`] | `hess simulate`: fmpy's co-simulation loop, sample for sample |
//! | [`csv_format`] | result CSV in fmpy's format (Python float repr) |
//!
//! Closed-loop use: [`Fmu::open`] → [`Fmu::instantiate`] → `setup_experiment` /
//! `enter_initialization_mode` / `exit_initialization_mode` → per step `set_real(&input_vrs, ..)`,
//! `do_step(t, h)`, `get_real(&output_vrs, ..)`, with value references looked up once by name
//! ([`Instance::value_reference`]).

pub mod archive;
pub mod csv_format;
pub mod fmu;
pub mod input;
pub mod instance;
pub mod library;
pub mod logger;
pub mod model_description;
pub mod simulate;
pub mod status;

pub use fmu::{Fmu, FmuError};
pub use instance::{FmuState, Instance, InstanceError, Value};
pub use model_description::{ModelDescription, ModelDescriptionError, ScalarVariable, ValueType};
pub use status::{Status, StatusKind};
