//! General FMI 2.0 and FMI 3.0 Co-Simulation importer (independent of the plant's code).
//!
//! One set of types serves both versions: the model description says its version
//! ([`ModelDescription::fmi`]), and the version-specific code lives in `fmi2`/`fmi3` modules
//! (`model_description::{fmi2,fmi3}`, [`library::fmi2`]/[`library::fmi3`],
//! `instance::{fmi2,fmi3}` behind one trait), so archive handling, rules, the instance's state
//! tracking, `hess simulate` and the closed loop are written once.
//!
//! | module | what it is |
//! |---|---|
//! | [`archive`] | unpack a `.fmu` into a private temporary folder (refusing escaping entries) |
//! | [`model_description`] | `modelDescription.xml` (FMI 2.0 or 3.0) → typed structs, checked against the standard |
//! | [`library`] | `dlopen` the binary of the version's platform folder, resolve its CS functions up front |
//! | [`instance`] | safe instance API for both versions: set/get, `do_step`, FMU state, `Drop` frees |
//! | [`logger`] | the FMU loggers forwarded to `tracing` (FMI 2.0's variadic one in C, `logger.c`) |
//! | [`input`] | input table (CSV) with fmpy's interpolation rules |
//! | [`simulate`] | `hess simulate`: fmpy's co-simulation loop, sample for sample |
//! | [`csv_format`] | result CSV in fmpy's format (Python float repr) |
//! | [`ssp`] | `hess simulate SYSTEM.ssp`: fmpy's SSP master for connected FMUs, step for step |
//!
//! Closed-loop use: [`Fmu::open`] → [`Fmu::instantiate`] → `setup_experiment` /
//! `enter_initialization_mode` / `exit_initialization_mode` → per step `set_real(&input_vrs, ..)`,
//! `do_step(t, h)`, `get_real(&output_vrs, ..)`, with value references looked up once by name
//! ([`Instance::value_reference`]). The same calls run an FMI 3.0 FMU: `set_real` is
//! `fmi3SetFloat64`, `set_integer` `fmi3SetInt32`, and the experiment of `setup_experiment` is
//! handed to `fmi3EnterInitializationMode`.
//!
//! # Untrusted FMUs: what is checked, and what cannot be
//!
//! Everything read from the file is checked before use: zip entry names (no `..`, absolute
//! paths, drive letters, backslashes or links), declared and actually inflated sizes (capped, so a
//! zip bomb is refused while extracting), the model description (parsed in time linear in its
//! size and depth, every FMI 2.0/3.0 rule the importer relies on checked, `modelIdentifier` a C
//! identifier so it cannot point outside the FMU, settable aliases refused), and every symbol of
//! the binary (resolved up front). Each refusal is an error naming the file and the rule.
//!
//! The FMU's **native code** is another matter: once its binary is loaded, it runs in this process
//! with this process's rights. A crash in it (segmentation fault, abort, stack overflow, a Rust
//! panic unwinding out of an `extern "C"` function), an endless loop, memory corruption or a call
//! to `exit` cannot be caught or recovered from in-process; it takes the importer down with it.
//! Only a separate process (one per FMU, talking over a pipe, as some importers offer) would
//! isolate it. Load only FMUs whose binaries you trust as much as any other program you run.

pub mod archive;
pub mod csv_format;
pub mod fmu;
pub mod input;
pub mod instance;
pub mod library;
pub mod logger;
pub mod model_description;
pub mod simulate;
pub mod ssp;
pub mod status;

pub use fmu::{Fmu, FmuError};
pub use instance::{FmuState, Instance, InstanceError, StepInfo, Value};
pub use model_description::{
    FmiVersion, ModelDescription, ModelDescriptionError, ScalarVariable, Storage, ValueType,
};
pub use status::{Status, StatusKind};
