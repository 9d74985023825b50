//! The calls an [`super::Instance`] makes, as one trait over the two C APIs: [`super::fmi2`]
//! and [`super::fmi3`] implement it with their function tables, so the safe instance code
//! (state tracking, error mapping, lookups by name) is written once.
//!
//! Every method returns the C function's name and raw status ([`Called`]); `None` means the
//! FMU's FMI version has no such function (FMI 3.0 has no `fmi2GetStatus`, FMI 2.0 no Int64),
//! or, for optional FMI 3.0 functions, that the binary does not export it. Slices hold exactly
//! as many values as value references (the caller checks), one value per reference.

use std::ffi::{CString, c_void};

/// Name and raw status of one C call.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Called {
    pub function: &'static str,
    pub raw: u32,
}

/// What `fmi3DoStep` reports besides its status (FMI 2.0 reports none of it).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepInfo {
    pub event_handling_needed: bool,
    pub terminate_simulation: bool,
    pub early_return: bool,
    pub last_successful_time: f64,
}

/// The experiment handed to FMI 2.0's `fmi2SetupExperiment` or FMI 3.0's
/// `fmi3EnterInitializationMode`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ExperimentSetup {
    pub tolerance: Option<f64>,
    pub start_time: f64,
    pub stop_time: Option<f64>,
}

/// The instance-level C API of one FMI version. Implementations own the instance pointer and
/// keep it valid until [`Api::free_instance`].
pub(crate) trait Api {
    fn set_debug_logging(&self, on: bool, categories: &[CString]) -> Called;
    /// FMI 2.0 `fmi2SetupExperiment`; `None` in FMI 3.0 (the setup goes with
    /// [`Api::enter_initialization_mode`]).
    fn setup_experiment(&self, setup: &ExperimentSetup) -> Option<Called>;
    fn enter_initialization_mode(&self, setup: &ExperimentSetup) -> Called;
    fn exit_initialization_mode(&self) -> Called;
    fn do_step(&self, t: f64, h: f64, no_set_prior: bool, info: &mut StepInfo) -> Called;
    fn cancel_step(&self) -> Option<Called>;
    fn terminate(&self) -> Called;
    fn reset(&self) -> Called;
    /// # Safety
    /// Last call on the instance: its pointer is invalid afterwards.
    unsafe fn free_instance(&self);

    fn get_float64(&self, vrs: &[u32], out: &mut [f64]) -> Called;
    fn get_int32(&self, vrs: &[u32], out: &mut [i32]) -> Called;
    fn get_int64(&self, vrs: &[u32], out: &mut [i64]) -> Option<Called>;
    fn get_boolean(&self, vrs: &[u32], out: &mut [bool]) -> Called;
    /// Copies the strings at once (the FMU's pointers are valid only until its next call).
    fn get_string(&self, vrs: &[u32], out: &mut Vec<String>) -> Called;
    fn set_float64(&self, vrs: &[u32], values: &[f64]) -> Called;
    fn set_int32(&self, vrs: &[u32], values: &[i32]) -> Called;
    fn set_int64(&self, vrs: &[u32], values: &[i64]) -> Option<Called>;
    fn set_boolean(&self, vrs: &[u32], values: &[bool]) -> Called;
    fn set_string(&self, vrs: &[u32], values: &[CString]) -> Called;

    /// `fmi*GetStatus`-style queries of FMI 2.0 (`kind` is `fmi2StatusKind`).
    fn get_status(&self, kind: u32, out: &mut u32) -> Option<Called>;
    fn get_real_status(&self, kind: u32, out: &mut f64) -> Option<Called>;
    fn get_integer_status(&self, kind: u32, out: &mut i32) -> Option<Called>;
    fn get_boolean_status(&self, kind: u32, out: &mut bool) -> Option<Called>;
    fn get_string_status(&self, kind: u32, out: &mut String) -> Option<Called>;

    /// `state` null asks for a new snapshot; otherwise it is overwritten (and may move).
    fn get_fmu_state(&self, state: &mut *mut c_void) -> Option<Called>;
    fn set_fmu_state(&self, state: *mut c_void) -> Option<Called>;
    fn free_fmu_state(&self, state: &mut *mut c_void) -> Option<Called>;
    fn serialized_fmu_state_size(&self, state: *mut c_void, size: &mut usize) -> Option<Called>;
    fn serialize_fmu_state(&self, state: *mut c_void, bytes: &mut [u8]) -> Option<Called>;
    fn deserialize_fmu_state(&self, bytes: &[u8], state: &mut *mut c_void) -> Option<Called>;
}

/// Text of a possibly-null C string.
///
/// # Safety
/// `p` is null or NUL-terminated.
pub(crate) unsafe fn text(p: *const std::ffi::c_char) -> String {
    if p.is_null() {
        String::new()
    } else {
        // SAFETY: caller guarantees a NUL-terminated string.
        unsafe { std::ffi::CStr::from_ptr(p) }
            .to_string_lossy()
            .into_owned()
    }
}
