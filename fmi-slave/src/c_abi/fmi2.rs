//! The FMI 2.0 common and Co-Simulation functions over any [`Slave`]: each converts pointers to
//! Rust values, checks them, and calls the model (through [`shared`] where FMI 3.0 does the
//! same). [`export_fmi2!`](crate::export_fmi2) exports them under their C names.
#![allow(non_snake_case, clippy::missing_safety_doc)]

use std::ffi::{CString, c_char};
use std::panic::catch_unwind;

use fmi2_sys::*;

use super::pointers::{c_str, slice, slice_mut};
use super::shared::{self, null_argument};
use crate::logger::{Callback, Category, Logger};
use crate::protocol::{GETTERS, SETTERS, Standard, State, Status};
use crate::slave::{Protocol, Slave};

fn to_c(s: Status) -> fmi2Status {
    match s {
        Status::Ok => fmi2Status_fmi2OK,
        Status::Discard => fmi2Status_fmi2Discard,
        Status::Error => fmi2Status_fmi2Error,
        Status::Fatal => fmi2Status_fmi2Fatal,
    }
}

/// Run `f` on the instance behind `c` as the FMI 2.0 function `function`.
fn with<S: Slave>(
    c: fmi2Component,
    function: &'static str,
    f: impl FnOnce(&mut S) -> Status,
) -> fmi2Status {
    to_c(shared::with_instance(c, function, Standard::Fmi2, f))
}

fn unsupported<S: Slave>(c: fmi2Component, function: &'static str, why: &str) -> fmi2Status {
    to_c(shared::unsupported::<S>(c, function, Standard::Fmi2, why))
}

// ---------------------------------------------------------------------------------------------
// Inquire version, logging, instantiation

pub unsafe fn get_types_platform<S: Slave>() -> *const c_char {
    c"default".as_ptr()
}

pub unsafe fn get_version<S: Slave>() -> *const c_char {
    c"2.0".as_ptr()
}

pub unsafe fn set_debug_logging<S: Slave>(
    c: fmi2Component,
    loggingOn: fmi2Boolean,
    nCategories: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    with(c, "fmi2SetDebugLogging", |inst: &mut S| unsafe {
        shared::set_debug_logging(inst, loggingOn != 0, nCategories, categories)
    })
}

pub unsafe fn instantiate<S: Slave>(
    instanceName: fmi2String,
    fmuType: fmi2Type,
    fmuGUID: fmi2String,
    fmuResourceLocation: fmi2String,
    functions: *const fmi2CallbackFunctions,
    _visible: fmi2Boolean,
    loggingOn: fmi2Boolean,
) -> fmi2Component {
    const F: &str = "fmi2Instantiate";
    let result = catch_unwind(|| {
        if functions.is_null() {
            return std::ptr::null_mut();
        }
        // The callbacks struct is copied: the importer need not keep it alive (FMI 2.0 §2.1.5).
        // SAFETY: non-NULL pointer to the importer's callbacks struct.
        let callbacks = unsafe { *functions };
        let name = unsafe { c_str(instanceName) };
        let logger = Logger::new(
            Callback::Fmi2(callbacks.logger),
            callbacks.componentEnvironment,
            CString::new(name.clone().unwrap_or_default()).unwrap_or_default(),
            loggingOn != 0,
        );
        let fail = |message: String| {
            logger.log(Category::Error, &format!("{F}: {message}"));
            std::ptr::null_mut()
        };
        if name.is_none() {
            return fail("instanceName is NULL".into());
        }
        if fmuType != fmi2Type_fmi2CoSimulation {
            return fail(
                "this FMU supports Co-Simulation only (fmuType must be fmi2CoSimulation)".into(),
            );
        }
        match unsafe { c_str(fmuGUID) } {
            Some(g) if g == S::guid() => {}
            Some(g) => {
                return fail(format!("GUID {g} does not match this FMU's {}", S::guid()));
            }
            None => return fail("fmuGUID is NULL".into()),
        }
        // The resource location is accepted and unused: neither model reads resource files.
        let _ = unsafe { c_str(fmuResourceLocation) };
        shared::register::<S>(Protocol::new(Standard::Fmi2, logger), F)
    });
    result.unwrap_or(std::ptr::null_mut())
}

pub unsafe fn free_instance<S: Slave>(c: fmi2Component) {
    unsafe { shared::free_instance::<S>(c) }
}

// ---------------------------------------------------------------------------------------------
// Initialization, termination, reset

pub unsafe fn setup_experiment<S: Slave>(
    c: fmi2Component,
    _toleranceDefined: fmi2Boolean,
    _tolerance: fmi2Real,
    startTime: fmi2Real,
    _stopTimeDefined: fmi2Boolean,
    _stopTime: fmi2Real,
) -> fmi2Status {
    // Tolerance is unused (exact integration); stopTime is not enforced.
    with(c, "fmi2SetupExperiment", |inst: &mut S| {
        inst.setup_experiment(startTime)
    })
}

pub unsafe fn enter_initialization_mode<S: Slave>(c: fmi2Component) -> fmi2Status {
    with(c, "fmi2EnterInitializationMode", |inst: &mut S| {
        inst.enter_initialization_mode()
    })
}

pub unsafe fn exit_initialization_mode<S: Slave>(c: fmi2Component) -> fmi2Status {
    with(c, "fmi2ExitInitializationMode", |inst: &mut S| {
        inst.exit_initialization_mode()
    })
}

pub unsafe fn terminate<S: Slave>(c: fmi2Component) -> fmi2Status {
    with(c, "fmi2Terminate", |inst: &mut S| inst.terminate())
}

pub unsafe fn reset<S: Slave>(c: fmi2Component) -> fmi2Status {
    with(c, "fmi2Reset", |inst: &mut S| inst.reset())
}

// ---------------------------------------------------------------------------------------------
// Getting and setting variable values: one shape for every type

/// `fmi2Get<T>`: `get` on the model with the arrays as slices.
unsafe fn getter<S: Slave, T>(
    c: fmi2Component,
    function: &'static str,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut T,
    get: impl FnOnce(&mut S, &[u32], &mut [T]) -> Status,
) -> fmi2Status {
    with(c, function, |inst: &mut S| {
        match unsafe { (slice(vr, nvr), slice_mut(value, nvr)) } {
            (Some(vr), Some(value)) => get(inst, vr, value),
            _ => null_argument(inst, "vr or value"),
        }
    })
}

/// `fmi2Set<T>`: `set` on the model with the arrays as slices.
unsafe fn setter<S: Slave, T>(
    c: fmi2Component,
    function: &'static str,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const T,
    set: impl FnOnce(&mut S, &[u32], &[T]) -> Status,
) -> fmi2Status {
    with(c, function, |inst: &mut S| {
        match unsafe { (slice(vr, nvr), slice(value, nvr)) } {
            (Some(vr), Some(value)) => set(inst, vr, value),
            _ => null_argument(inst, "vr or value"),
        }
    })
}

pub unsafe fn get_real<S: Slave>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Real,
) -> fmi2Status {
    unsafe { getter(c, "fmi2GetReal", vr, nvr, value, S::get_real) }
}

pub unsafe fn get_integer<S: Slave>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Integer,
) -> fmi2Status {
    unsafe { getter(c, "fmi2GetInteger", vr, nvr, value, S::get_integer) }
}

pub unsafe fn get_boolean<S: Slave>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    unsafe { getter(c, "fmi2GetBoolean", vr, nvr, value, S::get_boolean) }
}

pub unsafe fn get_string<S: Slave>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2String,
) -> fmi2Status {
    unsafe {
        getter(c, "fmi2GetString", vr, nvr, value, |inst: &mut S, vr, _| {
            inst.no_variables_of(GETTERS, vr, "String")
        })
    }
}

pub unsafe fn set_real<S: Slave>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Real,
) -> fmi2Status {
    unsafe { setter(c, "fmi2SetReal", vr, nvr, value, S::set_real) }
}

pub unsafe fn set_integer<S: Slave>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Integer,
) -> fmi2Status {
    unsafe { setter(c, "fmi2SetInteger", vr, nvr, value, S::set_integer) }
}

pub unsafe fn set_boolean<S: Slave>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Boolean,
) -> fmi2Status {
    unsafe { setter(c, "fmi2SetBoolean", vr, nvr, value, S::set_boolean) }
}

pub unsafe fn set_string<S: Slave>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2String,
) -> fmi2Status {
    unsafe {
        setter(c, "fmi2SetString", vr, nvr, value, |inst: &mut S, vr, _| {
            inst.no_variables_of(SETTERS, vr, "String")
        })
    }
}

// ---------------------------------------------------------------------------------------------
// FMU state: get, set, free, serialize

pub unsafe fn get_fmustate<S: Slave>(c: fmi2Component, FMUstate: *mut fmi2FMUstate) -> fmi2Status {
    with(c, "fmi2GetFMUstate", |inst: &mut S| unsafe {
        shared::get_fmu_state(inst, FMUstate)
    })
}

pub unsafe fn set_fmustate<S: Slave>(c: fmi2Component, FMUstate: fmi2FMUstate) -> fmi2Status {
    with(c, "fmi2SetFMUstate", |inst: &mut S| unsafe {
        shared::set_fmu_state(inst, FMUstate)
    })
}

pub unsafe fn free_fmustate<S: Slave>(c: fmi2Component, FMUstate: *mut fmi2FMUstate) -> fmi2Status {
    with(c, "fmi2FreeFMUstate", |inst: &mut S| unsafe {
        shared::free_fmu_state(inst, FMUstate)
    })
}

pub unsafe fn serialized_fmustate_size<S: Slave>(
    c: fmi2Component,
    FMUstate: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    with(c, "fmi2SerializedFMUstateSize", |inst: &mut S| unsafe {
        shared::serialized_size(inst, FMUstate, size)
    })
}

pub unsafe fn serialize_fmustate<S: Slave>(
    c: fmi2Component,
    FMUstate: fmi2FMUstate,
    serializedState: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    with(c, "fmi2SerializeFMUstate", |inst: &mut S| unsafe {
        shared::serialize(inst, FMUstate, serializedState as *mut u8, size)
    })
}

pub unsafe fn de_serialize_fmustate<S: Slave>(
    c: fmi2Component,
    serializedState: *const fmi2Byte,
    size: usize,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    with(c, "fmi2DeSerializeFMUstate", |inst: &mut S| unsafe {
        shared::deserialize(inst, serializedState as *const u8, size, FMUstate)
    })
}

pub unsafe fn get_directional_derivative<S: Slave>(
    c: fmi2Component,
    _vUnknown_ref: *const fmi2ValueReference,
    _nUnknown: usize,
    _vKnown_ref: *const fmi2ValueReference,
    _nKnown: usize,
    _dvKnown: *const fmi2Real,
    _dvUnknown: *mut fmi2Real,
) -> fmi2Status {
    unsupported::<S>(
        c,
        "fmi2GetDirectionalDerivative",
        "providesDirectionalDerivative=\"false\"",
    )
}

// ---------------------------------------------------------------------------------------------
// Co-Simulation

pub unsafe fn set_real_input_derivatives<S: Slave>(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _nvr: usize,
    _order: *const fmi2Integer,
    _value: *const fmi2Real,
) -> fmi2Status {
    unsupported::<S>(
        c,
        "fmi2SetRealInputDerivatives",
        "canInterpolateInputs=\"false\"",
    )
}

pub unsafe fn get_real_output_derivatives<S: Slave>(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _nvr: usize,
    _order: *const fmi2Integer,
    _value: *mut fmi2Real,
) -> fmi2Status {
    unsupported::<S>(
        c,
        "fmi2GetRealOutputDerivatives",
        "maxOutputDerivativeOrder=\"0\"",
    )
}

pub unsafe fn do_step<S: Slave>(
    c: fmi2Component,
    currentCommunicationPoint: fmi2Real,
    communicationStepSize: fmi2Real,
    _noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
) -> fmi2Status {
    with(c, "fmi2DoStep", |inst: &mut S| {
        inst.do_step(currentCommunicationPoint, communicationStepSize)
    })
}

pub unsafe fn cancel_step<S: Slave>(c: fmi2Component) -> fmi2Status {
    unsupported::<S>(c, "fmi2CancelStep", "fmi2DoStep never returns fmi2Pending")
}

/// States in which the status functions may be called.
const STATUS_STATES: &[State] = &[State::StepComplete, State::StepFailed, State::Terminated];

/// A status function: `value` checked, then `read` (which may say the status is unavailable).
fn status<S: Slave, T>(
    c: fmi2Component,
    function: &'static str,
    value: *mut T,
    read: impl FnOnce(&mut S, &mut T) -> Status,
) -> fmi2Status {
    with(c, function, |inst: &mut S| {
        if let Some(st) = inst.check_mode(STATUS_STATES) {
            return st;
        }
        if value.is_null() {
            return null_argument(inst, "value");
        }
        // SAFETY: non-NULL out-pointer provided by the importer.
        read(inst, unsafe { &mut *value })
    })
}

fn unavailable<S: Slave>(inst: &mut S, what: &str) -> Status {
    inst.log(
        Category::Discard,
        format!("{what} is not available (fmi2DoStep is synchronous)"),
    );
    Status::Discard
}

pub unsafe fn get_status<S: Slave>(
    c: fmi2Component,
    _s: fmi2StatusKind,
    value: *mut fmi2Status,
) -> fmi2Status {
    status(c, "fmi2GetStatus", value, |inst: &mut S, _| {
        unavailable(inst, "fmi2DoStepStatus")
    })
}

pub unsafe fn get_real_status<S: Slave>(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Real,
) -> fmi2Status {
    status(c, "fmi2GetRealStatus", value, |inst: &mut S, value| {
        if s != fmi2StatusKind_fmi2LastSuccessfulTime {
            return inst.error(format!(
                "status kind {s} has no Real value (only fmi2LastSuccessfulTime)"
            ));
        }
        *value = inst.last_successful_time();
        Status::Ok
    })
}

pub unsafe fn get_integer_status<S: Slave>(
    c: fmi2Component,
    _s: fmi2StatusKind,
    value: *mut fmi2Integer,
) -> fmi2Status {
    status(c, "fmi2GetIntegerStatus", value, |inst: &mut S, _| {
        unavailable(inst, "an Integer status")
    })
}

pub unsafe fn get_boolean_status<S: Slave>(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    status(c, "fmi2GetBooleanStatus", value, |inst: &mut S, value| {
        if s != fmi2StatusKind_fmi2Terminated {
            return inst.error(format!(
                "status kind {s} has no Boolean value (only fmi2Terminated)"
            ));
        }
        *value = fmi2Boolean::from(inst.wants_to_terminate());
        Status::Ok
    })
}

pub unsafe fn get_string_status<S: Slave>(
    c: fmi2Component,
    _s: fmi2StatusKind,
    value: *mut fmi2String,
) -> fmi2Status {
    status(c, "fmi2GetStringStatus", value, |inst: &mut S, _| {
        unavailable(inst, "fmi2PendingStatus")
    })
}
