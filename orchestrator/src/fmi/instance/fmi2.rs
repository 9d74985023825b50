//! [`Api`] over the FMI 2.0 function table (`fmi2-sys`): `fmi2Boolean` is a C int, strings
//! are `fmi2String`, there is no Int64 and no FMI 3.0 step information.

use std::ffi::{CStr, CString, c_void};

use fmi2_sys::*;

use super::api::{Api, Called, ExperimentSetup, StepInfo, text};
use crate::fmi::library::fmi2::Functions;
use crate::fmi::logger::LogSink;

/// An FMI 2.0 component and its functions; `_callbacks` is referenced by the FMU until
/// `fmi2FreeInstance` and so lives as long as this struct.
pub(crate) struct Fmi2Api {
    pub component: fmi2Component,
    pub f: Functions,
    pub _callbacks: Box<fmi2CallbackFunctions>,
}

/// `fmi2Instantiate` as Co-Simulation slave; `None` if the FMU returned NULL.
pub(crate) fn instantiate(
    f: Functions,
    sink: &LogSink,
    name: &CStr,
    guid: &CStr,
    resources_uri: &CStr,
    logging_on: bool,
) -> Option<Fmi2Api> {
    let callbacks = Box::new(sink.callbacks());
    // SAFETY: all strings are NUL-terminated and live across the call; `callbacks` is boxed and
    // kept in the returned struct (the sink it points to is boxed by the caller and outlives
    // the instance) until after fmi2FreeInstance.
    let component = unsafe {
        (f.instantiate)(
            name.as_ptr(),
            fmi2Type_fmi2CoSimulation,
            guid.as_ptr(),
            resources_uri.as_ptr(),
            &*callbacks,
            fmi2False as fmi2Boolean,
            fmi2Boolean::from(logging_on),
        )
    };
    (!component.is_null()).then_some(Fmi2Api {
        component,
        f,
        _callbacks: callbacks,
    })
}

fn called(function: &'static str, raw: fmi2Status) -> Called {
    Called { function, raw }
}

// SAFETY (all methods): `component` is valid until `free_instance`; every buffer holds
// `vrs.len()` elements (the caller checks lengths before calling).
impl Api for Fmi2Api {
    fn set_debug_logging(&self, on: bool, categories: &[CString]) -> Called {
        let pointers: Vec<fmi2String> = categories.iter().map(|c| c.as_ptr()).collect();
        let raw = unsafe {
            (self.f.set_debug_logging)(
                self.component,
                fmi2Boolean::from(on),
                pointers.len(),
                pointers.as_ptr(),
            )
        };
        called("fmi2SetDebugLogging", raw)
    }

    fn setup_experiment(&self, s: &ExperimentSetup) -> Option<Called> {
        let raw = unsafe {
            (self.f.setup_experiment)(
                self.component,
                fmi2Boolean::from(s.tolerance.is_some()),
                s.tolerance.unwrap_or(0.0),
                s.start_time,
                fmi2Boolean::from(s.stop_time.is_some()),
                s.stop_time.unwrap_or(0.0),
            )
        };
        Some(called("fmi2SetupExperiment", raw))
    }

    fn enter_initialization_mode(&self, _: &ExperimentSetup) -> Called {
        let raw = unsafe { (self.f.enter_initialization_mode)(self.component) };
        called("fmi2EnterInitializationMode", raw)
    }

    fn exit_initialization_mode(&self) -> Called {
        let raw = unsafe { (self.f.exit_initialization_mode)(self.component) };
        called("fmi2ExitInitializationMode", raw)
    }

    fn do_step(&self, t: f64, h: f64, no_set_prior: bool, info: &mut StepInfo) -> Called {
        let raw =
            unsafe { (self.f.do_step)(self.component, t, h, fmi2Boolean::from(no_set_prior)) };
        info.last_successful_time = t + h;
        called("fmi2DoStep", raw)
    }

    fn cancel_step(&self) -> Option<Called> {
        let raw = unsafe { (self.f.cancel_step)(self.component) };
        Some(called("fmi2CancelStep", raw))
    }

    fn terminate(&self) -> Called {
        called("fmi2Terminate", unsafe {
            (self.f.terminate)(self.component)
        })
    }

    fn reset(&self) -> Called {
        called("fmi2Reset", unsafe { (self.f.reset)(self.component) })
    }

    unsafe fn free_instance(&self) {
        unsafe { (self.f.free_instance)(self.component) }
    }

    fn get_float64(&self, vrs: &[u32], out: &mut [f64]) -> Called {
        let raw =
            unsafe { (self.f.get_real)(self.component, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) };
        called("fmi2GetReal", raw)
    }

    fn get_int32(&self, vrs: &[u32], out: &mut [i32]) -> Called {
        let raw = unsafe {
            (self.f.get_integer)(self.component, vrs.as_ptr(), vrs.len(), out.as_mut_ptr())
        };
        called("fmi2GetInteger", raw)
    }

    fn get_int64(&self, _: &[u32], _: &mut [i64]) -> Option<Called> {
        None
    }

    fn get_boolean(&self, vrs: &[u32], out: &mut [bool]) -> Called {
        let mut values = vec![0 as fmi2Boolean; vrs.len()];
        let raw = unsafe {
            (self.f.get_boolean)(self.component, vrs.as_ptr(), vrs.len(), values.as_mut_ptr())
        };
        for (o, v) in out.iter_mut().zip(values) {
            *o = v != 0;
        }
        called("fmi2GetBoolean", raw)
    }

    fn get_string(&self, vrs: &[u32], out: &mut Vec<String>) -> Called {
        let mut pointers: Vec<fmi2String> = vec![std::ptr::null(); vrs.len()];
        let raw = unsafe {
            (self.f.get_string)(
                self.component,
                vrs.as_ptr(),
                vrs.len(),
                pointers.as_mut_ptr(),
            )
        };
        // SAFETY: NUL-terminated strings (or null) valid until the FMU's next call.
        *out = pointers.into_iter().map(|p| unsafe { text(p) }).collect();
        called("fmi2GetString", raw)
    }

    fn set_float64(&self, vrs: &[u32], values: &[f64]) -> Called {
        let raw =
            unsafe { (self.f.set_real)(self.component, vrs.as_ptr(), vrs.len(), values.as_ptr()) };
        called("fmi2SetReal", raw)
    }

    fn set_int32(&self, vrs: &[u32], values: &[i32]) -> Called {
        let raw = unsafe {
            (self.f.set_integer)(self.component, vrs.as_ptr(), vrs.len(), values.as_ptr())
        };
        called("fmi2SetInteger", raw)
    }

    fn set_int64(&self, _: &[u32], _: &[i64]) -> Option<Called> {
        None
    }

    fn set_boolean(&self, vrs: &[u32], values: &[bool]) -> Called {
        let values: Vec<fmi2Boolean> = values.iter().map(|&b| fmi2Boolean::from(b)).collect();
        let raw = unsafe {
            (self.f.set_boolean)(self.component, vrs.as_ptr(), vrs.len(), values.as_ptr())
        };
        called("fmi2SetBoolean", raw)
    }

    fn set_string(&self, vrs: &[u32], values: &[CString]) -> Called {
        let pointers: Vec<fmi2String> = values.iter().map(|c| c.as_ptr()).collect();
        let raw = unsafe {
            (self.f.set_string)(self.component, vrs.as_ptr(), vrs.len(), pointers.as_ptr())
        };
        called("fmi2SetString", raw)
    }

    fn get_status(&self, kind: u32, out: &mut u32) -> Option<Called> {
        let raw = unsafe { (self.f.get_status)(self.component, kind, out) };
        Some(called("fmi2GetStatus", raw))
    }

    fn get_real_status(&self, kind: u32, out: &mut f64) -> Option<Called> {
        let raw = unsafe { (self.f.get_real_status)(self.component, kind, out) };
        Some(called("fmi2GetRealStatus", raw))
    }

    fn get_integer_status(&self, kind: u32, out: &mut i32) -> Option<Called> {
        let raw = unsafe { (self.f.get_integer_status)(self.component, kind, out) };
        Some(called("fmi2GetIntegerStatus", raw))
    }

    fn get_boolean_status(&self, kind: u32, out: &mut bool) -> Option<Called> {
        let mut value: fmi2Boolean = 0;
        let raw = unsafe { (self.f.get_boolean_status)(self.component, kind, &mut value) };
        *out = value != 0;
        Some(called("fmi2GetBooleanStatus", raw))
    }

    fn get_string_status(&self, kind: u32, out: &mut String) -> Option<Called> {
        let mut value: fmi2String = std::ptr::null();
        let raw = unsafe { (self.f.get_string_status)(self.component, kind, &mut value) };
        // SAFETY: NUL-terminated or null, valid until the FMU's next call; copied at once.
        *out = unsafe { text(value) };
        Some(called("fmi2GetStringStatus", raw))
    }

    fn get_fmu_state(&self, state: &mut *mut c_void) -> Option<Called> {
        let raw = unsafe { (self.f.get_fmu_state)(self.component, state) };
        Some(called("fmi2GetFMUstate", raw))
    }

    fn set_fmu_state(&self, state: *mut c_void) -> Option<Called> {
        let raw = unsafe { (self.f.set_fmu_state)(self.component, state) };
        Some(called("fmi2SetFMUstate", raw))
    }

    fn free_fmu_state(&self, state: &mut *mut c_void) -> Option<Called> {
        let raw = unsafe { (self.f.free_fmu_state)(self.component, state) };
        Some(called("fmi2FreeFMUstate", raw))
    }

    fn serialized_fmu_state_size(&self, state: *mut c_void, size: &mut usize) -> Option<Called> {
        let raw = unsafe { (self.f.serialized_fmu_state_size)(self.component, state, size) };
        Some(called("fmi2SerializedFMUstateSize", raw))
    }

    fn serialize_fmu_state(&self, state: *mut c_void, bytes: &mut [u8]) -> Option<Called> {
        let raw = unsafe {
            (self.f.serialize_fmu_state)(
                self.component,
                state,
                bytes.as_mut_ptr().cast::<fmi2Byte>(),
                bytes.len(),
            )
        };
        Some(called("fmi2SerializeFMUstate", raw))
    }

    fn deserialize_fmu_state(&self, bytes: &[u8], state: &mut *mut c_void) -> Option<Called> {
        let raw = unsafe {
            (self.f.deserialize_fmu_state)(
                self.component,
                bytes.as_ptr().cast::<fmi2Byte>(),
                bytes.len(),
                state,
            )
        };
        Some(called("fmi2DeSerializeFMUstate", raw))
    }
}
