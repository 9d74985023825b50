//! [`Api`] over the FMI 3.0 function table (`fmi3-sys`): `fmi3Boolean` is C's `bool`, every
//! getter and setter takes `nValues` (equal to the number of value references: the importer
//! accepts arrays of one element only), `fmi3DoStep` reports event, termination and early
//! return, and the setup of the experiment goes with `fmi3EnterInitializationMode`.

use std::ffi::{CStr, CString, c_void};

use fmi3_sys::*;

use super::api::{Api, Called, ExperimentSetup, StepInfo, text};
use crate::fmi::library::fmi3::Functions;
use crate::fmi::logger::{LogSink, log_message_fmi3};

/// An FMI 3.0 Co-Simulation instance and its functions.
pub(crate) struct Fmi3Api {
    pub instance: fmi3Instance,
    pub f: Functions,
}

/// `fmi3InstantiateCoSimulation` without event mode, early return or intermediate updates;
/// `None` if the FMU returned NULL.
pub(crate) fn instantiate(
    f: Functions,
    sink: &LogSink,
    name: &CStr,
    token: &CStr,
    resource_path: &CStr,
    logging_on: bool,
) -> Option<Fmi3Api> {
    // SAFETY: all strings are NUL-terminated and live across the call; the instance
    // environment is the caller's boxed sink, which outlives the instance (freed after
    // fmi3FreeInstance); the logger is a plain `extern "C"` function.
    let instance = unsafe {
        (f.instantiate_co_simulation)(
            name.as_ptr(),
            token.as_ptr(),
            resource_path.as_ptr(),
            false,
            logging_on,
            false,
            false,
            std::ptr::null(),
            0,
            sink.environment(),
            Some(log_message_fmi3),
            None,
        )
    };
    (!instance.is_null()).then_some(Fmi3Api { instance, f })
}

fn called(function: &'static str, raw: fmi3Status) -> Called {
    Called { function, raw }
}

/// Call an optional FMU-state function, `None` when the binary does not export it.
macro_rules! optional {
    ($self:ident, $field:ident, $name:literal, |$f:ident| $call:expr) => {
        $self.f.$field.map(|$f| called($name, unsafe { $call }))
    };
}

// SAFETY (all methods): `instance` is valid until `free_instance`; every buffer holds
// `vrs.len()` elements (the caller checks lengths before calling), which is also `nValues`.
impl Api for Fmi3Api {
    fn set_debug_logging(&self, on: bool, categories: &[CString]) -> Called {
        let pointers: Vec<fmi3String> = categories.iter().map(|c| c.as_ptr()).collect();
        let raw = unsafe {
            (self.f.set_debug_logging)(self.instance, on, pointers.len(), pointers.as_ptr())
        };
        called("fmi3SetDebugLogging", raw)
    }

    fn setup_experiment(&self, _: &ExperimentSetup) -> Option<Called> {
        None
    }

    fn enter_initialization_mode(&self, s: &ExperimentSetup) -> Called {
        let raw = unsafe {
            (self.f.enter_initialization_mode)(
                self.instance,
                s.tolerance.is_some(),
                s.tolerance.unwrap_or(0.0),
                s.start_time,
                s.stop_time.is_some(),
                s.stop_time.unwrap_or(0.0),
            )
        };
        called("fmi3EnterInitializationMode", raw)
    }

    fn exit_initialization_mode(&self) -> Called {
        let raw = unsafe { (self.f.exit_initialization_mode)(self.instance) };
        called("fmi3ExitInitializationMode", raw)
    }

    fn do_step(&self, t: f64, h: f64, no_set_prior: bool, info: &mut StepInfo) -> Called {
        let raw = unsafe {
            (self.f.do_step)(
                self.instance,
                t,
                h,
                no_set_prior,
                &mut info.event_handling_needed,
                &mut info.terminate_simulation,
                &mut info.early_return,
                &mut info.last_successful_time,
            )
        };
        called("fmi3DoStep", raw)
    }

    fn cancel_step(&self) -> Option<Called> {
        None
    }

    fn terminate(&self) -> Called {
        called("fmi3Terminate", unsafe {
            (self.f.terminate)(self.instance)
        })
    }

    fn reset(&self) -> Called {
        called("fmi3Reset", unsafe { (self.f.reset)(self.instance) })
    }

    unsafe fn free_instance(&self) {
        unsafe { (self.f.free_instance)(self.instance) }
    }

    fn get_float64(&self, vrs: &[u32], out: &mut [f64]) -> Called {
        let n = vrs.len();
        let raw =
            unsafe { (self.f.get_float64)(self.instance, vrs.as_ptr(), n, out.as_mut_ptr(), n) };
        called("fmi3GetFloat64", raw)
    }

    fn get_int32(&self, vrs: &[u32], out: &mut [i32]) -> Called {
        let n = vrs.len();
        let raw =
            unsafe { (self.f.get_int32)(self.instance, vrs.as_ptr(), n, out.as_mut_ptr(), n) };
        called("fmi3GetInt32", raw)
    }

    fn get_int64(&self, vrs: &[u32], out: &mut [i64]) -> Option<Called> {
        let n = vrs.len();
        let raw =
            unsafe { (self.f.get_int64)(self.instance, vrs.as_ptr(), n, out.as_mut_ptr(), n) };
        Some(called("fmi3GetInt64", raw))
    }

    fn get_boolean(&self, vrs: &[u32], out: &mut [bool]) -> Called {
        let n = vrs.len();
        // Read into zeroed bytes, not straight into `out`: a byte other than 0 or 1 from the
        // FMU would be an invalid Rust bool.
        let mut bytes = vec![0u8; n];
        let raw = unsafe {
            (self.f.get_boolean)(
                self.instance,
                vrs.as_ptr(),
                n,
                bytes.as_mut_ptr().cast::<fmi3Boolean>(),
                n,
            )
        };
        for (o, b) in out.iter_mut().zip(bytes) {
            *o = b != 0;
        }
        called("fmi3GetBoolean", raw)
    }

    fn get_string(&self, vrs: &[u32], out: &mut Vec<String>) -> Called {
        let n = vrs.len();
        let mut pointers: Vec<fmi3String> = vec![std::ptr::null(); n];
        let raw = unsafe {
            (self.f.get_string)(self.instance, vrs.as_ptr(), n, pointers.as_mut_ptr(), n)
        };
        // SAFETY: NUL-terminated strings (or null) valid until the FMU's next call.
        *out = pointers.into_iter().map(|p| unsafe { text(p) }).collect();
        called("fmi3GetString", raw)
    }

    fn set_float64(&self, vrs: &[u32], values: &[f64]) -> Called {
        let n = vrs.len();
        let raw =
            unsafe { (self.f.set_float64)(self.instance, vrs.as_ptr(), n, values.as_ptr(), n) };
        called("fmi3SetFloat64", raw)
    }

    fn set_int32(&self, vrs: &[u32], values: &[i32]) -> Called {
        let n = vrs.len();
        let raw = unsafe { (self.f.set_int32)(self.instance, vrs.as_ptr(), n, values.as_ptr(), n) };
        called("fmi3SetInt32", raw)
    }

    fn set_int64(&self, vrs: &[u32], values: &[i64]) -> Option<Called> {
        let n = vrs.len();
        let raw = unsafe { (self.f.set_int64)(self.instance, vrs.as_ptr(), n, values.as_ptr(), n) };
        Some(called("fmi3SetInt64", raw))
    }

    fn set_boolean(&self, vrs: &[u32], values: &[bool]) -> Called {
        let n = vrs.len();
        let raw =
            unsafe { (self.f.set_boolean)(self.instance, vrs.as_ptr(), n, values.as_ptr(), n) };
        called("fmi3SetBoolean", raw)
    }

    fn set_string(&self, vrs: &[u32], values: &[CString]) -> Called {
        let n = vrs.len();
        let pointers: Vec<fmi3String> = values.iter().map(|c| c.as_ptr()).collect();
        let raw =
            unsafe { (self.f.set_string)(self.instance, vrs.as_ptr(), n, pointers.as_ptr(), n) };
        called("fmi3SetString", raw)
    }

    fn get_status(&self, _: u32, _: &mut u32) -> Option<Called> {
        None
    }

    fn get_real_status(&self, _: u32, _: &mut f64) -> Option<Called> {
        None
    }

    fn get_integer_status(&self, _: u32, _: &mut i32) -> Option<Called> {
        None
    }

    fn get_boolean_status(&self, _: u32, _: &mut bool) -> Option<Called> {
        None
    }

    fn get_string_status(&self, _: u32, _: &mut String) -> Option<Called> {
        None
    }

    fn get_fmu_state(&self, state: &mut *mut c_void) -> Option<Called> {
        optional!(self, get_fmu_state, "fmi3GetFMUState", |f| f(
            self.instance,
            state
        ))
    }

    fn set_fmu_state(&self, state: *mut c_void) -> Option<Called> {
        optional!(self, set_fmu_state, "fmi3SetFMUState", |f| f(
            self.instance,
            state
        ))
    }

    fn free_fmu_state(&self, state: &mut *mut c_void) -> Option<Called> {
        optional!(self, free_fmu_state, "fmi3FreeFMUState", |f| f(
            self.instance,
            state
        ))
    }

    fn serialized_fmu_state_size(&self, state: *mut c_void, size: &mut usize) -> Option<Called> {
        optional!(
            self,
            serialized_fmu_state_size,
            "fmi3SerializedFMUStateSize",
            |f| f(self.instance, state, size)
        )
    }

    fn serialize_fmu_state(&self, state: *mut c_void, bytes: &mut [u8]) -> Option<Called> {
        let len = bytes.len();
        optional!(self, serialize_fmu_state, "fmi3SerializeFMUState", |f| f(
            self.instance,
            state,
            bytes.as_mut_ptr(),
            len
        ))
    }

    fn deserialize_fmu_state(&self, bytes: &[u8], state: &mut *mut c_void) -> Option<Called> {
        optional!(
            self,
            deserialize_fmu_state,
            "fmi3DeserializeFMUState",
            |f| f(self.instance, bytes.as_ptr(), bytes.len(), state)
        )
    }
}
