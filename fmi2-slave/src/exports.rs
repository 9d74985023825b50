//! The FMI 2.0 common and Co-Simulation functions, once for every model: each converts pointers
//! to Rust values, checks them, and calls the model's [`Slave`]; a panic is caught and turned
//! into `fmi2Fatal` (it must never unwind into the importer). [`export_fmi2!`](crate::export_fmi2)
//! exports them under their C names, one function each.
//!
//! Instances are tracked in a registry, so a NULL, freed or foreign component pointer is refused
//! with `fmi2Error` instead of being dereferenced (this is the one piece of global state).
#![allow(non_snake_case, clippy::missing_safety_doc)]

use std::ffi::{CString, c_char};
use std::panic::{AssertUnwindSafe, catch_unwind};

use fmi2_sys::*;

use crate::ffi::{c_str, registry, slice, slice_mut, to_c};
use crate::logger::{Category, Logger};
use crate::protocol::{GETTERS, SETTERS, STATE_FUNCTIONS, State, Status};
use crate::slave::{Protocol, Serialized, Slave};

/// Run `f` on the instance behind `c`, refusing unknown pointers and catching panics.
fn with_instance<S: Slave>(c: fmi2Component, f: impl FnOnce(&mut S) -> Status) -> fmi2Status {
    if c.is_null() || !registry().contains(&(c as usize)) {
        return fmi2Status_fmi2Error;
    }
    // SAFETY: `c` is in the registry, so it is a live `Box<S>` made by fmi2Instantiate (one
    // model per library, so one `S`).
    let instance = unsafe { &mut *(c as *mut S) };
    match catch_unwind(AssertUnwindSafe(|| f(instance))) {
        Ok(s) => to_c(s),
        Err(_) => {
            instance.set_mode(State::Fatal);
            instance.protocol().logger.log(
                Category::Fatal,
                "internal error (panic caught at the FMI boundary); the instance is unusable",
            );
            fmi2Status_fmi2Fatal
        }
    }
}

fn null_argument<S: Slave>(instance: &mut S, function: &str, name: &str) -> Status {
    instance.error(function, format!("argument {name} is NULL"))
}

// ---------------------------------------------------------------------------------------------
// Inquire version, logging, instantiation

pub fn get_types_platform<S: Slave>() -> *const c_char {
    c"default".as_ptr()
}

pub fn get_version<S: Slave>() -> *const c_char {
    c"2.0".as_ptr()
}

pub unsafe fn set_debug_logging<S: Slave>(
    c: fmi2Component,
    loggingOn: fmi2Boolean,
    nCategories: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    const F: &str = "fmi2SetDebugLogging";
    with_instance(c, |inst: &mut S| {
        if let Some(s) = inst.check_mode(F, STATE_FUNCTIONS) {
            return s;
        }
        let Some(cats) = (unsafe { slice(categories, nCategories) }) else {
            return null_argument(inst, F, "categories");
        };
        let mut names = Vec::with_capacity(cats.len());
        for &cat in cats {
            match unsafe { c_str(cat) } {
                Some(name) => names.push(name),
                None => return null_argument(inst, F, "categories[i]"),
            }
        }
        let unknown = inst
            .protocol_mut()
            .logger
            .set_debug_logging(loggingOn != 0, &names);
        if unknown.is_empty() {
            Status::Ok
        } else {
            inst.error(F, format!("unknown log categories {unknown:?}"))
        }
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
    let result = catch_unwind(|| {
        if functions.is_null() {
            return std::ptr::null_mut();
        }
        // The callbacks struct is copied: the importer need not keep it alive (FMI 2.0 §2.1.5).
        // SAFETY: non-NULL pointer to the importer's callbacks struct.
        let callbacks = unsafe { *functions };
        let name = unsafe { c_str(instanceName) };
        let logger = Logger::new(
            callbacks.logger,
            callbacks.componentEnvironment,
            CString::new(name.clone().unwrap_or_default()).unwrap_or_default(),
            loggingOn != 0,
        );
        let fail = |message: String| {
            logger.log(Category::Error, &format!("fmi2Instantiate: {message}"));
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
        let instance = Box::new(S::new(Protocol::new(logger)));
        instance.event("fmi2Instantiate");
        let ptr = Box::into_raw(instance);
        registry().insert(ptr as usize);
        ptr as fmi2Component
    });
    result.unwrap_or(std::ptr::null_mut())
}

pub unsafe fn free_instance<S: Slave>(c: fmi2Component) {
    {
        let mut instances = registry();
        if c.is_null() || !instances.remove(&(c as usize)) {
            return;
        }
        // With the last instance gone, give the table's memory back: an importer may dlclose
        // the library next, and memory held by its statics would then be lost.
        if instances.is_empty() {
            instances.shrink_to_fit();
        }
    }
    // SAFETY: it was in the registry, so it is our live Box; removing it first makes a second
    // free a no-op. FMU states are owned by the instance and dropped with it.
    let _ = catch_unwind(AssertUnwindSafe(|| {
        drop(unsafe { Box::from_raw(c as *mut S) })
    }));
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
    with_instance(c, |inst: &mut S| inst.setup_experiment(startTime))
}

pub unsafe fn enter_initialization_mode<S: Slave>(c: fmi2Component) -> fmi2Status {
    with_instance(c, |inst: &mut S| inst.enter_initialization_mode())
}

pub unsafe fn exit_initialization_mode<S: Slave>(c: fmi2Component) -> fmi2Status {
    with_instance(c, |inst: &mut S| inst.exit_initialization_mode())
}

pub unsafe fn terminate<S: Slave>(c: fmi2Component) -> fmi2Status {
    with_instance(c, |inst: &mut S| inst.terminate())
}

pub unsafe fn reset<S: Slave>(c: fmi2Component) -> fmi2Status {
    with_instance(c, |inst: &mut S| inst.reset())
}

// ---------------------------------------------------------------------------------------------
// Getting and setting variable values

pub unsafe fn get_real<S: Slave>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Real,
) -> fmi2Status {
    with_instance(c, |inst: &mut S| {
        match unsafe { (slice(vr, nvr), slice_mut(value, nvr)) } {
            (Some(vr), Some(value)) => inst.get_real(vr, value),
            _ => null_argument(inst, "fmi2GetReal", "vr or value"),
        }
    })
}

pub unsafe fn get_integer<S: Slave>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Integer,
) -> fmi2Status {
    with_instance(c, |inst: &mut S| {
        match unsafe { (slice(vr, nvr), slice_mut(value, nvr)) } {
            (Some(vr), Some(value)) => inst.get_integer(vr, value),
            _ => null_argument(inst, "fmi2GetInteger", "vr or value"),
        }
    })
}

pub unsafe fn get_boolean<S: Slave>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    with_instance(c, |inst: &mut S| {
        match unsafe { (slice(vr, nvr), slice_mut(value, nvr)) } {
            (Some(vr), Some(value)) => inst.get_boolean(vr, value),
            _ => null_argument(inst, "fmi2GetBoolean", "vr or value"),
        }
    })
}

pub unsafe fn get_string<S: Slave>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2String,
) -> fmi2Status {
    with_instance(c, |inst: &mut S| {
        match unsafe { (slice(vr, nvr), slice_mut(value, nvr)) } {
            (Some(vr), Some(_)) => inst.no_variables_of("fmi2GetString", GETTERS, vr, "String"),
            _ => null_argument(inst, "fmi2GetString", "vr or value"),
        }
    })
}

pub unsafe fn set_real<S: Slave>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Real,
) -> fmi2Status {
    with_instance(c, |inst: &mut S| {
        match unsafe { (slice(vr, nvr), slice(value, nvr)) } {
            (Some(vr), Some(value)) => inst.set_real(vr, value),
            _ => null_argument(inst, "fmi2SetReal", "vr or value"),
        }
    })
}

pub unsafe fn set_integer<S: Slave>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Integer,
) -> fmi2Status {
    with_instance(c, |inst: &mut S| {
        match unsafe { (slice(vr, nvr), slice(value, nvr)) } {
            (Some(vr), Some(value)) => inst.set_integer(vr, value),
            _ => null_argument(inst, "fmi2SetInteger", "vr or value"),
        }
    })
}

pub unsafe fn set_boolean<S: Slave>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Boolean,
) -> fmi2Status {
    with_instance(c, |inst: &mut S| {
        match unsafe { (slice(vr, nvr), slice(value, nvr)) } {
            (Some(vr), Some(value)) => inst.set_boolean(vr, value),
            _ => null_argument(inst, "fmi2SetBoolean", "vr or value"),
        }
    })
}

pub unsafe fn set_string<S: Slave>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2String,
) -> fmi2Status {
    with_instance(c, |inst: &mut S| {
        match unsafe { (slice(vr, nvr), slice(value, nvr)) } {
            (Some(vr), Some(_)) => inst.no_variables_of("fmi2SetString", SETTERS, vr, "String"),
            _ => null_argument(inst, "fmi2SetString", "vr or value"),
        }
    })
}

// ---------------------------------------------------------------------------------------------
// FMU state: get, set, free, serialize

pub unsafe fn get_fmustate<S: Slave>(c: fmi2Component, FMUstate: *mut fmi2FMUstate) -> fmi2Status {
    const F: &str = "fmi2GetFMUstate";
    with_instance(c, |inst: &mut S| {
        if let Some(s) = inst.check_mode(F, STATE_FUNCTIONS) {
            return s;
        }
        if FMUstate.is_null() {
            return null_argument(inst, F, "FMUstate");
        }
        let snapshot = inst.snapshot();
        // SAFETY: non-NULL out-pointer provided by the importer.
        let existing = unsafe { *FMUstate } as *mut S::Snapshot;
        if existing.is_null() {
            let ptr = inst.protocol_mut().states.insert(snapshot);
            unsafe { *FMUstate = ptr as fmi2FMUstate };
        } else if let Some(state) = inst.protocol_mut().states.get_mut(existing) {
            // One of ours, reused as the standard allows.
            *state = snapshot;
        } else {
            return inst.error(F, "*FMUstate is neither NULL nor a state of this instance");
        }
        Status::Ok
    })
}

pub unsafe fn set_fmustate<S: Slave>(c: fmi2Component, FMUstate: fmi2FMUstate) -> fmi2Status {
    const F: &str = "fmi2SetFMUstate";
    with_instance(c, |inst: &mut S| {
        if let Some(s) = inst.check_mode(F, STATE_FUNCTIONS) {
            return s;
        }
        let Some(snapshot) = inst
            .protocol_mut()
            .states
            .get(FMUstate as *const S::Snapshot)
            .cloned()
        else {
            return inst.error(F, "FMUstate is not a state of this instance");
        };
        match inst.restore(&snapshot) {
            Ok(()) => Status::Ok,
            Err(e) => inst.error(F, e),
        }
    })
}

pub unsafe fn free_fmustate<S: Slave>(c: fmi2Component, FMUstate: *mut fmi2FMUstate) -> fmi2Status {
    const F: &str = "fmi2FreeFMUstate";
    with_instance(c, |inst: &mut S| {
        if let Some(s) = inst.check_mode(F, STATE_FUNCTIONS) {
            return s;
        }
        if FMUstate.is_null() {
            return null_argument(inst, F, "FMUstate");
        }
        let state = unsafe { *FMUstate };
        if state.is_null() {
            return Status::Ok;
        }
        if inst
            .protocol_mut()
            .states
            .remove(state as *mut S::Snapshot)
            .is_none()
        {
            return inst.error(F, "*FMUstate is not a state of this instance");
        }
        unsafe { *FMUstate = std::ptr::null_mut() };
        Status::Ok
    })
}

pub unsafe fn serialized_fmustate_size<S: Slave>(
    c: fmi2Component,
    FMUstate: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    const F: &str = "fmi2SerializedFMUstateSize";
    with_instance(c, |inst: &mut S| {
        if let Some(s) = inst.check_mode(F, STATE_FUNCTIONS) {
            return s;
        }
        if size.is_null() {
            return null_argument(inst, F, "size");
        }
        let Some(snapshot) = inst
            .protocol_mut()
            .states
            .get(FMUstate as *const S::Snapshot)
        else {
            return inst.error(F, "FMUstate is not a state of this instance");
        };
        unsafe { *size = snapshot.encode().len() };
        Status::Ok
    })
}

pub unsafe fn serialize_fmustate<S: Slave>(
    c: fmi2Component,
    FMUstate: fmi2FMUstate,
    serializedState: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    const F: &str = "fmi2SerializeFMUstate";
    with_instance(c, |inst: &mut S| {
        if let Some(s) = inst.check_mode(F, STATE_FUNCTIONS) {
            return s;
        }
        let Some(snapshot) = inst
            .protocol_mut()
            .states
            .get(FMUstate as *const S::Snapshot)
        else {
            return inst.error(F, "FMUstate is not a state of this instance");
        };
        let bytes = snapshot.encode();
        if size < bytes.len() {
            return inst.error(
                F,
                format!(
                    "buffer of {size} bytes is too small: {} needed",
                    bytes.len()
                ),
            );
        }
        let Some(out) = (unsafe { slice_mut(serializedState as *mut u8, bytes.len()) }) else {
            return null_argument(inst, F, "serializedState");
        };
        out.copy_from_slice(&bytes);
        Status::Ok
    })
}

pub unsafe fn de_serialize_fmustate<S: Slave>(
    c: fmi2Component,
    serializedState: *const fmi2Byte,
    size: usize,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    const F: &str = "fmi2DeSerializeFMUstate";
    with_instance(c, |inst: &mut S| {
        if let Some(s) = inst.check_mode(F, STATE_FUNCTIONS) {
            return s;
        }
        if FMUstate.is_null() {
            return null_argument(inst, F, "FMUstate");
        }
        let Some(bytes) = (unsafe { slice(serializedState as *const u8, size) }) else {
            return null_argument(inst, F, "serializedState");
        };
        let snapshot = match S::Snapshot::decode(bytes) {
            Ok(snapshot) => snapshot,
            Err(e) => return inst.error(F, e),
        };
        let existing = unsafe { *FMUstate } as *mut S::Snapshot;
        if existing.is_null() {
            let ptr = inst.protocol_mut().states.insert(snapshot);
            unsafe { *FMUstate = ptr as fmi2FMUstate };
        } else if let Some(state) = inst.protocol_mut().states.get_mut(existing) {
            *state = snapshot;
        } else {
            return inst.error(F, "*FMUstate is neither NULL nor a state of this instance");
        }
        Status::Ok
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
    with_instance(c, |inst: &mut S| {
        inst.error(
            "fmi2GetDirectionalDerivative",
            "not supported (providesDirectionalDerivative=\"false\")",
        )
    })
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
    with_instance(c, |inst: &mut S| {
        inst.error(
            "fmi2SetRealInputDerivatives",
            "not supported (canInterpolateInputs=\"false\")",
        )
    })
}

pub unsafe fn get_real_output_derivatives<S: Slave>(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _nvr: usize,
    _order: *const fmi2Integer,
    _value: *mut fmi2Real,
) -> fmi2Status {
    with_instance(c, |inst: &mut S| {
        inst.error(
            "fmi2GetRealOutputDerivatives",
            "not supported (maxOutputDerivativeOrder=\"0\")",
        )
    })
}

pub unsafe fn do_step<S: Slave>(
    c: fmi2Component,
    currentCommunicationPoint: fmi2Real,
    communicationStepSize: fmi2Real,
    _noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
) -> fmi2Status {
    with_instance(c, |inst: &mut S| {
        inst.do_step(currentCommunicationPoint, communicationStepSize)
    })
}

pub unsafe fn cancel_step<S: Slave>(c: fmi2Component) -> fmi2Status {
    with_instance(c, |inst: &mut S| {
        inst.error(
            "fmi2CancelStep",
            "not supported: fmi2DoStep never returns fmi2Pending",
        )
    })
}

/// States in which the status functions may be called.
const STATUS_STATES: &[State] = &[State::StepComplete, State::StepFailed, State::Terminated];

fn status_unavailable<S: Slave>(inst: &mut S, function: &str, what: &str) -> Status {
    inst.protocol().logger.log(
        Category::Discard,
        &format!("{function}: {what} is not available (fmi2DoStep is synchronous)"),
    );
    Status::Discard
}

pub unsafe fn get_status<S: Slave>(
    c: fmi2Component,
    _s: fmi2StatusKind,
    value: *mut fmi2Status,
) -> fmi2Status {
    const F: &str = "fmi2GetStatus";
    with_instance(c, |inst: &mut S| {
        if let Some(s) = inst.check_mode(F, STATUS_STATES) {
            return s;
        }
        if value.is_null() {
            return null_argument(inst, F, "value");
        }
        status_unavailable(inst, F, "fmi2DoStepStatus")
    })
}

pub unsafe fn get_real_status<S: Slave>(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Real,
) -> fmi2Status {
    const F: &str = "fmi2GetRealStatus";
    with_instance(c, |inst: &mut S| {
        if let Some(st) = inst.check_mode(F, STATUS_STATES) {
            return st;
        }
        if value.is_null() {
            return null_argument(inst, F, "value");
        }
        if s != fmi2StatusKind_fmi2LastSuccessfulTime {
            return inst.error(
                F,
                format!("status kind {s} has no Real value (only fmi2LastSuccessfulTime)"),
            );
        }
        unsafe { *value = inst.last_successful_time() };
        Status::Ok
    })
}

pub unsafe fn get_integer_status<S: Slave>(
    c: fmi2Component,
    _s: fmi2StatusKind,
    value: *mut fmi2Integer,
) -> fmi2Status {
    const F: &str = "fmi2GetIntegerStatus";
    with_instance(c, |inst: &mut S| {
        if let Some(st) = inst.check_mode(F, STATUS_STATES) {
            return st;
        }
        if value.is_null() {
            return null_argument(inst, F, "value");
        }
        status_unavailable(inst, F, "an Integer status")
    })
}

pub unsafe fn get_boolean_status<S: Slave>(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    const F: &str = "fmi2GetBooleanStatus";
    with_instance(c, |inst: &mut S| {
        if let Some(st) = inst.check_mode(F, STATUS_STATES) {
            return st;
        }
        if value.is_null() {
            return null_argument(inst, F, "value");
        }
        if s != fmi2StatusKind_fmi2Terminated {
            return inst.error(
                F,
                format!("status kind {s} has no Boolean value (only fmi2Terminated)"),
            );
        }
        unsafe { *value = fmi2Boolean::from(inst.wants_to_terminate()) };
        Status::Ok
    })
}

pub unsafe fn get_string_status<S: Slave>(
    c: fmi2Component,
    _s: fmi2StatusKind,
    value: *mut fmi2String,
) -> fmi2Status {
    const F: &str = "fmi2GetStringStatus";
    with_instance(c, |inst: &mut S| {
        if let Some(st) = inst.check_mode(F, STATUS_STATES) {
            return st;
        }
        if value.is_null() {
            return null_argument(inst, F, "value");
        }
        status_unavailable(inst, F, "fmi2PendingStatus")
    })
}

/// The FMI 2.0 common and Co-Simulation functions of the model `$slave` (a [`Slave`]), exported
/// with the C ABI under their standard names: expand it once in the model's cdylib. Each
/// function hands its arguments to the generic one of the same name in this module; every
/// signature is checked at compile time against the header's function-pointer type.
///
/// [`Slave`]: crate::slave::Slave
#[macro_export]
macro_rules! export_fmi2 {
    ($slave:ty) => {
        #[unsafe(no_mangle)]
        pub extern "C" fn fmi2GetTypesPlatform() -> *const ::std::ffi::c_char {
            $crate::exports::get_types_platform::<$slave>()
        }
        const _: $crate::sys::fmi2GetTypesPlatformTYPE = Some(fmi2GetTypesPlatform);

        #[unsafe(no_mangle)]
        pub extern "C" fn fmi2GetVersion() -> *const ::std::ffi::c_char {
            $crate::exports::get_version::<$slave>()
        }
        const _: $crate::sys::fmi2GetVersionTYPE = Some(fmi2GetVersion);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2SetDebugLogging(
            c: $crate::sys::fmi2Component,
            loggingOn: $crate::sys::fmi2Boolean,
            nCategories: usize,
            categories: *const $crate::sys::fmi2String,
        ) -> $crate::sys::fmi2Status {
            unsafe {
                $crate::exports::set_debug_logging::<$slave>(c, loggingOn, nCategories, categories)
            }
        }
        const _: $crate::sys::fmi2SetDebugLoggingTYPE = Some(fmi2SetDebugLogging);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2Instantiate(
            instanceName: $crate::sys::fmi2String,
            fmuType: $crate::sys::fmi2Type,
            fmuGUID: $crate::sys::fmi2String,
            fmuResourceLocation: $crate::sys::fmi2String,
            functions: *const $crate::sys::fmi2CallbackFunctions,
            _visible: $crate::sys::fmi2Boolean,
            loggingOn: $crate::sys::fmi2Boolean,
        ) -> $crate::sys::fmi2Component {
            unsafe {
                $crate::exports::instantiate::<$slave>(
                    instanceName,
                    fmuType,
                    fmuGUID,
                    fmuResourceLocation,
                    functions,
                    _visible,
                    loggingOn,
                )
            }
        }
        const _: $crate::sys::fmi2InstantiateTYPE = Some(fmi2Instantiate);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2FreeInstance(c: $crate::sys::fmi2Component) {
            unsafe { $crate::exports::free_instance::<$slave>(c) }
        }
        const _: $crate::sys::fmi2FreeInstanceTYPE = Some(fmi2FreeInstance);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2SetupExperiment(
            c: $crate::sys::fmi2Component,
            _toleranceDefined: $crate::sys::fmi2Boolean,
            _tolerance: $crate::sys::fmi2Real,
            startTime: $crate::sys::fmi2Real,
            _stopTimeDefined: $crate::sys::fmi2Boolean,
            _stopTime: $crate::sys::fmi2Real,
        ) -> $crate::sys::fmi2Status {
            unsafe {
                $crate::exports::setup_experiment::<$slave>(
                    c,
                    _toleranceDefined,
                    _tolerance,
                    startTime,
                    _stopTimeDefined,
                    _stopTime,
                )
            }
        }
        const _: $crate::sys::fmi2SetupExperimentTYPE = Some(fmi2SetupExperiment);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2EnterInitializationMode(
            c: $crate::sys::fmi2Component,
        ) -> $crate::sys::fmi2Status {
            unsafe { $crate::exports::enter_initialization_mode::<$slave>(c) }
        }
        const _: $crate::sys::fmi2EnterInitializationModeTYPE = Some(fmi2EnterInitializationMode);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2ExitInitializationMode(
            c: $crate::sys::fmi2Component,
        ) -> $crate::sys::fmi2Status {
            unsafe { $crate::exports::exit_initialization_mode::<$slave>(c) }
        }
        const _: $crate::sys::fmi2ExitInitializationModeTYPE = Some(fmi2ExitInitializationMode);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2Terminate(
            c: $crate::sys::fmi2Component,
        ) -> $crate::sys::fmi2Status {
            unsafe { $crate::exports::terminate::<$slave>(c) }
        }
        const _: $crate::sys::fmi2TerminateTYPE = Some(fmi2Terminate);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2Reset(
            c: $crate::sys::fmi2Component,
        ) -> $crate::sys::fmi2Status {
            unsafe { $crate::exports::reset::<$slave>(c) }
        }
        const _: $crate::sys::fmi2ResetTYPE = Some(fmi2Reset);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2GetReal(
            c: $crate::sys::fmi2Component,
            vr: *const $crate::sys::fmi2ValueReference,
            nvr: usize,
            value: *mut $crate::sys::fmi2Real,
        ) -> $crate::sys::fmi2Status {
            unsafe { $crate::exports::get_real::<$slave>(c, vr, nvr, value) }
        }
        const _: $crate::sys::fmi2GetRealTYPE = Some(fmi2GetReal);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2GetInteger(
            c: $crate::sys::fmi2Component,
            vr: *const $crate::sys::fmi2ValueReference,
            nvr: usize,
            value: *mut $crate::sys::fmi2Integer,
        ) -> $crate::sys::fmi2Status {
            unsafe { $crate::exports::get_integer::<$slave>(c, vr, nvr, value) }
        }
        const _: $crate::sys::fmi2GetIntegerTYPE = Some(fmi2GetInteger);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2GetBoolean(
            c: $crate::sys::fmi2Component,
            vr: *const $crate::sys::fmi2ValueReference,
            nvr: usize,
            value: *mut $crate::sys::fmi2Boolean,
        ) -> $crate::sys::fmi2Status {
            unsafe { $crate::exports::get_boolean::<$slave>(c, vr, nvr, value) }
        }
        const _: $crate::sys::fmi2GetBooleanTYPE = Some(fmi2GetBoolean);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2GetString(
            c: $crate::sys::fmi2Component,
            vr: *const $crate::sys::fmi2ValueReference,
            nvr: usize,
            value: *mut $crate::sys::fmi2String,
        ) -> $crate::sys::fmi2Status {
            unsafe { $crate::exports::get_string::<$slave>(c, vr, nvr, value) }
        }
        const _: $crate::sys::fmi2GetStringTYPE = Some(fmi2GetString);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2SetReal(
            c: $crate::sys::fmi2Component,
            vr: *const $crate::sys::fmi2ValueReference,
            nvr: usize,
            value: *const $crate::sys::fmi2Real,
        ) -> $crate::sys::fmi2Status {
            unsafe { $crate::exports::set_real::<$slave>(c, vr, nvr, value) }
        }
        const _: $crate::sys::fmi2SetRealTYPE = Some(fmi2SetReal);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2SetInteger(
            c: $crate::sys::fmi2Component,
            vr: *const $crate::sys::fmi2ValueReference,
            nvr: usize,
            value: *const $crate::sys::fmi2Integer,
        ) -> $crate::sys::fmi2Status {
            unsafe { $crate::exports::set_integer::<$slave>(c, vr, nvr, value) }
        }
        const _: $crate::sys::fmi2SetIntegerTYPE = Some(fmi2SetInteger);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2SetBoolean(
            c: $crate::sys::fmi2Component,
            vr: *const $crate::sys::fmi2ValueReference,
            nvr: usize,
            value: *const $crate::sys::fmi2Boolean,
        ) -> $crate::sys::fmi2Status {
            unsafe { $crate::exports::set_boolean::<$slave>(c, vr, nvr, value) }
        }
        const _: $crate::sys::fmi2SetBooleanTYPE = Some(fmi2SetBoolean);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2SetString(
            c: $crate::sys::fmi2Component,
            vr: *const $crate::sys::fmi2ValueReference,
            nvr: usize,
            value: *const $crate::sys::fmi2String,
        ) -> $crate::sys::fmi2Status {
            unsafe { $crate::exports::set_string::<$slave>(c, vr, nvr, value) }
        }
        const _: $crate::sys::fmi2SetStringTYPE = Some(fmi2SetString);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2GetFMUstate(
            c: $crate::sys::fmi2Component,
            FMUstate: *mut $crate::sys::fmi2FMUstate,
        ) -> $crate::sys::fmi2Status {
            unsafe { $crate::exports::get_fmustate::<$slave>(c, FMUstate) }
        }
        const _: $crate::sys::fmi2GetFMUstateTYPE = Some(fmi2GetFMUstate);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2SetFMUstate(
            c: $crate::sys::fmi2Component,
            FMUstate: $crate::sys::fmi2FMUstate,
        ) -> $crate::sys::fmi2Status {
            unsafe { $crate::exports::set_fmustate::<$slave>(c, FMUstate) }
        }
        const _: $crate::sys::fmi2SetFMUstateTYPE = Some(fmi2SetFMUstate);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2FreeFMUstate(
            c: $crate::sys::fmi2Component,
            FMUstate: *mut $crate::sys::fmi2FMUstate,
        ) -> $crate::sys::fmi2Status {
            unsafe { $crate::exports::free_fmustate::<$slave>(c, FMUstate) }
        }
        const _: $crate::sys::fmi2FreeFMUstateTYPE = Some(fmi2FreeFMUstate);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
            c: $crate::sys::fmi2Component,
            FMUstate: $crate::sys::fmi2FMUstate,
            size: *mut usize,
        ) -> $crate::sys::fmi2Status {
            unsafe { $crate::exports::serialized_fmustate_size::<$slave>(c, FMUstate, size) }
        }
        const _: $crate::sys::fmi2SerializedFMUstateSizeTYPE = Some(fmi2SerializedFMUstateSize);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2SerializeFMUstate(
            c: $crate::sys::fmi2Component,
            FMUstate: $crate::sys::fmi2FMUstate,
            serializedState: *mut $crate::sys::fmi2Byte,
            size: usize,
        ) -> $crate::sys::fmi2Status {
            unsafe {
                $crate::exports::serialize_fmustate::<$slave>(c, FMUstate, serializedState, size)
            }
        }
        const _: $crate::sys::fmi2SerializeFMUstateTYPE = Some(fmi2SerializeFMUstate);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
            c: $crate::sys::fmi2Component,
            serializedState: *const $crate::sys::fmi2Byte,
            size: usize,
            FMUstate: *mut $crate::sys::fmi2FMUstate,
        ) -> $crate::sys::fmi2Status {
            unsafe {
                $crate::exports::de_serialize_fmustate::<$slave>(c, serializedState, size, FMUstate)
            }
        }
        const _: $crate::sys::fmi2DeSerializeFMUstateTYPE = Some(fmi2DeSerializeFMUstate);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
            c: $crate::sys::fmi2Component,
            _vUnknown_ref: *const $crate::sys::fmi2ValueReference,
            _nUnknown: usize,
            _vKnown_ref: *const $crate::sys::fmi2ValueReference,
            _nKnown: usize,
            _dvKnown: *const $crate::sys::fmi2Real,
            _dvUnknown: *mut $crate::sys::fmi2Real,
        ) -> $crate::sys::fmi2Status {
            unsafe {
                $crate::exports::get_directional_derivative::<$slave>(
                    c,
                    _vUnknown_ref,
                    _nUnknown,
                    _vKnown_ref,
                    _nKnown,
                    _dvKnown,
                    _dvUnknown,
                )
            }
        }
        const _: $crate::sys::fmi2GetDirectionalDerivativeTYPE = Some(fmi2GetDirectionalDerivative);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
            c: $crate::sys::fmi2Component,
            _vr: *const $crate::sys::fmi2ValueReference,
            _nvr: usize,
            _order: *const $crate::sys::fmi2Integer,
            _value: *const $crate::sys::fmi2Real,
        ) -> $crate::sys::fmi2Status {
            unsafe {
                $crate::exports::set_real_input_derivatives::<$slave>(c, _vr, _nvr, _order, _value)
            }
        }
        const _: $crate::sys::fmi2SetRealInputDerivativesTYPE = Some(fmi2SetRealInputDerivatives);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
            c: $crate::sys::fmi2Component,
            _vr: *const $crate::sys::fmi2ValueReference,
            _nvr: usize,
            _order: *const $crate::sys::fmi2Integer,
            _value: *mut $crate::sys::fmi2Real,
        ) -> $crate::sys::fmi2Status {
            unsafe {
                $crate::exports::get_real_output_derivatives::<$slave>(c, _vr, _nvr, _order, _value)
            }
        }
        const _: $crate::sys::fmi2GetRealOutputDerivativesTYPE = Some(fmi2GetRealOutputDerivatives);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2DoStep(
            c: $crate::sys::fmi2Component,
            currentCommunicationPoint: $crate::sys::fmi2Real,
            communicationStepSize: $crate::sys::fmi2Real,
            _noSetFMUStatePriorToCurrentPoint: $crate::sys::fmi2Boolean,
        ) -> $crate::sys::fmi2Status {
            unsafe {
                $crate::exports::do_step::<$slave>(
                    c,
                    currentCommunicationPoint,
                    communicationStepSize,
                    _noSetFMUStatePriorToCurrentPoint,
                )
            }
        }
        const _: $crate::sys::fmi2DoStepTYPE = Some(fmi2DoStep);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2CancelStep(
            c: $crate::sys::fmi2Component,
        ) -> $crate::sys::fmi2Status {
            unsafe { $crate::exports::cancel_step::<$slave>(c) }
        }
        const _: $crate::sys::fmi2CancelStepTYPE = Some(fmi2CancelStep);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2GetStatus(
            c: $crate::sys::fmi2Component,
            _s: $crate::sys::fmi2StatusKind,
            value: *mut $crate::sys::fmi2Status,
        ) -> $crate::sys::fmi2Status {
            unsafe { $crate::exports::get_status::<$slave>(c, _s, value) }
        }
        const _: $crate::sys::fmi2GetStatusTYPE = Some(fmi2GetStatus);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2GetRealStatus(
            c: $crate::sys::fmi2Component,
            s: $crate::sys::fmi2StatusKind,
            value: *mut $crate::sys::fmi2Real,
        ) -> $crate::sys::fmi2Status {
            unsafe { $crate::exports::get_real_status::<$slave>(c, s, value) }
        }
        const _: $crate::sys::fmi2GetRealStatusTYPE = Some(fmi2GetRealStatus);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2GetIntegerStatus(
            c: $crate::sys::fmi2Component,
            _s: $crate::sys::fmi2StatusKind,
            value: *mut $crate::sys::fmi2Integer,
        ) -> $crate::sys::fmi2Status {
            unsafe { $crate::exports::get_integer_status::<$slave>(c, _s, value) }
        }
        const _: $crate::sys::fmi2GetIntegerStatusTYPE = Some(fmi2GetIntegerStatus);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2GetBooleanStatus(
            c: $crate::sys::fmi2Component,
            s: $crate::sys::fmi2StatusKind,
            value: *mut $crate::sys::fmi2Boolean,
        ) -> $crate::sys::fmi2Status {
            unsafe { $crate::exports::get_boolean_status::<$slave>(c, s, value) }
        }
        const _: $crate::sys::fmi2GetBooleanStatusTYPE = Some(fmi2GetBooleanStatus);

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn fmi2GetStringStatus(
            c: $crate::sys::fmi2Component,
            _s: $crate::sys::fmi2StatusKind,
            value: *mut $crate::sys::fmi2String,
        ) -> $crate::sys::fmi2Status {
            unsafe { $crate::exports::get_string_status::<$slave>(c, _s, value) }
        }
        const _: $crate::sys::fmi2GetStringStatusTYPE = Some(fmi2GetStringStatus);
    };
}
