//! The FMI 2.0 common and Co-Simulation functions, exported with the C ABI. Each function only
//! converts pointers to Rust values, checks them, and calls [`Instance`]; a panic is caught and
//! turned into `fmi2Fatal` (it must never unwind into the importer). Every signature is checked
//! at compile time against the header's function-pointer type (`const _: fmi2DoStepTYPE = …`).
//!
//! Instances are tracked in a registry, so a NULL, freed or foreign component pointer is refused
//! with `fmi2Error` instead of being dereferenced (this is the one piece of global state).
#![allow(non_snake_case, clippy::missing_safety_doc)]

use std::ffi::{CString, c_char};
use std::panic::{AssertUnwindSafe, catch_unwind};

use fmi2_slave::ffi::{c_str, registry, slice, slice_mut, to_c};
use fmi2_slave::logger::{Category, Logger};
use fmi2_sys::*;

use super::instance::{Core, GETTERS, Instance, SETTERS, STATE_FUNCTIONS, State, Status};
use super::{snapshot, variables};

/// Run `f` on the instance behind `c`, refusing unknown pointers and catching panics.
fn with_instance(c: fmi2Component, f: impl FnOnce(&mut Instance) -> Status) -> fmi2Status {
    if c.is_null() || !registry().contains(&(c as usize)) {
        return fmi2Status_fmi2Error;
    }
    // SAFETY: `c` is in the registry, so it is a live `Box<Instance>` made by fmi2Instantiate.
    let instance = unsafe { &mut *(c as *mut Instance) };
    match catch_unwind(AssertUnwindSafe(|| f(instance))) {
        Ok(s) => to_c(s),
        Err(_) => {
            instance.core.mode = State::Fatal;
            instance.logger.log(
                Category::Fatal,
                "internal error (panic caught at the FMI boundary); the instance is unusable",
            );
            fmi2Status_fmi2Fatal
        }
    }
}

fn null_argument(instance: &mut Instance, function: &str, name: &str) -> Status {
    instance.error(function, format!("argument {name} is NULL"))
}

// ---------------------------------------------------------------------------------------------
// Inquire version, logging, instantiation

#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}
const _: fmi2GetTypesPlatformTYPE = Some(fmi2GetTypesPlatform);

#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}
const _: fmi2GetVersionTYPE = Some(fmi2GetVersion);

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: fmi2Component,
    loggingOn: fmi2Boolean,
    nCategories: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    const F: &str = "fmi2SetDebugLogging";
    with_instance(c, |inst| {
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
        let unknown = inst.logger.set_debug_logging(loggingOn != 0, &names);
        if unknown.is_empty() {
            Status::Ok
        } else {
            inst.error(F, format!("unknown log categories {unknown:?}"))
        }
    })
}
const _: fmi2SetDebugLoggingTYPE = Some(fmi2SetDebugLogging);

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Instantiate(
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
            Some(g) if g == variables::guid() => {}
            Some(g) => {
                return fail(format!(
                    "GUID {g} does not match this FMU's {}",
                    variables::guid()
                ));
            }
            None => return fail("fmuGUID is NULL".into()),
        }
        // The resource location is accepted and unused: the plant needs no resource files.
        let _ = unsafe { c_str(fmuResourceLocation) };
        let instance = Box::new(Instance::new(logger));
        instance.event("fmi2Instantiate");
        let ptr = Box::into_raw(instance);
        registry().insert(ptr as usize);
        ptr as fmi2Component
    });
    result.unwrap_or(std::ptr::null_mut())
}
const _: fmi2InstantiateTYPE = Some(fmi2Instantiate);

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2FreeInstance(c: fmi2Component) {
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
        drop(unsafe { Box::from_raw(c as *mut Instance) })
    }));
}
const _: fmi2FreeInstanceTYPE = Some(fmi2FreeInstance);

// ---------------------------------------------------------------------------------------------
// Initialization, termination, reset

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: fmi2Component,
    _toleranceDefined: fmi2Boolean,
    _tolerance: fmi2Real,
    startTime: fmi2Real,
    _stopTimeDefined: fmi2Boolean,
    _stopTime: fmi2Real,
) -> fmi2Status {
    // Tolerance is unused (exact integration); stopTime is not enforced.
    with_instance(c, |inst| inst.setup_experiment(startTime))
}
const _: fmi2SetupExperimentTYPE = Some(fmi2SetupExperiment);

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
    with_instance(c, |inst| inst.enter_initialization_mode())
}
const _: fmi2EnterInitializationModeTYPE = Some(fmi2EnterInitializationMode);

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
    with_instance(c, |inst| inst.exit_initialization_mode())
}
const _: fmi2ExitInitializationModeTYPE = Some(fmi2ExitInitializationMode);

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
    with_instance(c, |inst| inst.terminate())
}
const _: fmi2TerminateTYPE = Some(fmi2Terminate);

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
    with_instance(c, |inst| inst.reset())
}
const _: fmi2ResetTYPE = Some(fmi2Reset);

// ---------------------------------------------------------------------------------------------
// Getting and setting variable values

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Real,
) -> fmi2Status {
    with_instance(c, |inst| {
        match unsafe { (slice(vr, nvr), slice_mut(value, nvr)) } {
            (Some(vr), Some(value)) => inst.get_real(vr, value),
            _ => null_argument(inst, "fmi2GetReal", "vr or value"),
        }
    })
}
const _: fmi2GetRealTYPE = Some(fmi2GetReal);

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Integer,
) -> fmi2Status {
    with_instance(c, |inst| {
        match unsafe { (slice(vr, nvr), slice_mut(value, nvr)) } {
            (Some(vr), Some(value)) => inst.get_integer(vr, value),
            _ => null_argument(inst, "fmi2GetInteger", "vr or value"),
        }
    })
}
const _: fmi2GetIntegerTYPE = Some(fmi2GetInteger);

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetBoolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    with_instance(c, |inst| {
        match unsafe { (slice(vr, nvr), slice_mut(value, nvr)) } {
            (Some(vr), Some(_)) => inst.no_such_variables("fmi2GetBoolean", GETTERS, vr),
            _ => null_argument(inst, "fmi2GetBoolean", "vr or value"),
        }
    })
}
const _: fmi2GetBooleanTYPE = Some(fmi2GetBoolean);

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2String,
) -> fmi2Status {
    with_instance(c, |inst| {
        match unsafe { (slice(vr, nvr), slice_mut(value, nvr)) } {
            (Some(vr), Some(_)) => inst.no_such_variables("fmi2GetString", GETTERS, vr),
            _ => null_argument(inst, "fmi2GetString", "vr or value"),
        }
    })
}
const _: fmi2GetStringTYPE = Some(fmi2GetString);

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Real,
) -> fmi2Status {
    with_instance(c, |inst| {
        match unsafe { (slice(vr, nvr), slice(value, nvr)) } {
            (Some(vr), Some(value)) => inst.set_real(vr, value),
            _ => null_argument(inst, "fmi2SetReal", "vr or value"),
        }
    })
}
const _: fmi2SetRealTYPE = Some(fmi2SetReal);

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Integer,
) -> fmi2Status {
    with_instance(c, |inst| {
        match unsafe { (slice(vr, nvr), slice(value, nvr)) } {
            (Some(vr), Some(value)) => inst.set_integer(vr, value),
            _ => null_argument(inst, "fmi2SetInteger", "vr or value"),
        }
    })
}
const _: fmi2SetIntegerTYPE = Some(fmi2SetInteger);

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetBoolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Boolean,
) -> fmi2Status {
    with_instance(c, |inst| {
        match unsafe { (slice(vr, nvr), slice(value, nvr)) } {
            (Some(vr), Some(_)) => inst.no_such_variables("fmi2SetBoolean", SETTERS, vr),
            _ => null_argument(inst, "fmi2SetBoolean", "vr or value"),
        }
    })
}
const _: fmi2SetBooleanTYPE = Some(fmi2SetBoolean);

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2String,
) -> fmi2Status {
    with_instance(c, |inst| {
        match unsafe { (slice(vr, nvr), slice(value, nvr)) } {
            (Some(vr), Some(_)) => inst.no_such_variables("fmi2SetString", SETTERS, vr),
            _ => null_argument(inst, "fmi2SetString", "vr or value"),
        }
    })
}
const _: fmi2SetStringTYPE = Some(fmi2SetString);

// ---------------------------------------------------------------------------------------------
// FMU state: get, set, free, serialize

/// The FMU states an instance handed out (a state pointer is checked before use).
fn owns_state(inst: &Instance, state: fmi2FMUstate) -> bool {
    !state.is_null() && inst.states.contains(&(state as usize))
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetFMUstate(
    c: fmi2Component,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    const F: &str = "fmi2GetFMUstate";
    with_instance(c, |inst| {
        if let Some(s) = inst.check_mode(F, STATE_FUNCTIONS) {
            return s;
        }
        if FMUstate.is_null() {
            return null_argument(inst, F, "FMUstate");
        }
        let snapshot = inst.core.clone();
        // SAFETY: non-NULL out-pointer provided by the importer.
        let existing = unsafe { *FMUstate };
        if existing.is_null() {
            let ptr = Box::into_raw(Box::new(snapshot));
            inst.states.insert(ptr as usize);
            unsafe { *FMUstate = ptr as fmi2FMUstate };
        } else if owns_state(inst, existing) {
            // SAFETY: one of our live Box<Core>, reused as the standard allows.
            unsafe { *(existing as *mut Core) = snapshot };
        } else {
            return inst.error(F, "*FMUstate is neither NULL nor a state of this instance");
        }
        Status::Ok
    })
}
const _: fmi2GetFMUstateTYPE = Some(fmi2GetFMUstate);

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetFMUstate(c: fmi2Component, FMUstate: fmi2FMUstate) -> fmi2Status {
    const F: &str = "fmi2SetFMUstate";
    with_instance(c, |inst| {
        if let Some(s) = inst.check_mode(F, STATE_FUNCTIONS) {
            return s;
        }
        if !owns_state(inst, FMUstate) {
            return inst.error(F, "FMUstate is not a state of this instance");
        }
        // SAFETY: checked above to be one of our live Box<Core>.
        inst.core = unsafe { (*(FMUstate as *const Core)).clone() };
        Status::Ok
    })
}
const _: fmi2SetFMUstateTYPE = Some(fmi2SetFMUstate);

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2FreeFMUstate(
    c: fmi2Component,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    const F: &str = "fmi2FreeFMUstate";
    with_instance(c, |inst| {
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
        if !inst.states.remove(&(state as usize)) {
            return inst.error(F, "*FMUstate is not a state of this instance");
        }
        // SAFETY: it was registered as one of our Box<Core> and is now unregistered.
        drop(unsafe { Box::from_raw(state as *mut Core) });
        unsafe { *FMUstate = std::ptr::null_mut() };
        Status::Ok
    })
}
const _: fmi2FreeFMUstateTYPE = Some(fmi2FreeFMUstate);

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: fmi2Component,
    FMUstate: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    const F: &str = "fmi2SerializedFMUstateSize";
    with_instance(c, |inst| {
        if let Some(s) = inst.check_mode(F, STATE_FUNCTIONS) {
            return s;
        }
        if size.is_null() {
            return null_argument(inst, F, "size");
        }
        if !owns_state(inst, FMUstate) {
            return inst.error(F, "FMUstate is not a state of this instance");
        }
        unsafe { *size = snapshot::encoded_len() };
        Status::Ok
    })
}
const _: fmi2SerializedFMUstateSizeTYPE = Some(fmi2SerializedFMUstateSize);

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: fmi2Component,
    FMUstate: fmi2FMUstate,
    serializedState: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    const F: &str = "fmi2SerializeFMUstate";
    with_instance(c, |inst| {
        if let Some(s) = inst.check_mode(F, STATE_FUNCTIONS) {
            return s;
        }
        if !owns_state(inst, FMUstate) {
            return inst.error(F, "FMUstate is not a state of this instance");
        }
        let bytes = snapshot::encode(unsafe { &*(FMUstate as *const Core) });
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
const _: fmi2SerializeFMUstateTYPE = Some(fmi2SerializeFMUstate);

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: fmi2Component,
    serializedState: *const fmi2Byte,
    size: usize,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    const F: &str = "fmi2DeSerializeFMUstate";
    with_instance(c, |inst| {
        if let Some(s) = inst.check_mode(F, STATE_FUNCTIONS) {
            return s;
        }
        if FMUstate.is_null() {
            return null_argument(inst, F, "FMUstate");
        }
        let Some(bytes) = (unsafe { slice(serializedState as *const u8, size) }) else {
            return null_argument(inst, F, "serializedState");
        };
        let core = match snapshot::decode(bytes) {
            Ok(core) => core,
            Err(e) => return inst.error(F, e),
        };
        let existing = unsafe { *FMUstate };
        if existing.is_null() {
            let ptr = Box::into_raw(Box::new(core));
            inst.states.insert(ptr as usize);
            unsafe { *FMUstate = ptr as fmi2FMUstate };
        } else if owns_state(inst, existing) {
            unsafe { *(existing as *mut Core) = core };
        } else {
            return inst.error(F, "*FMUstate is neither NULL nor a state of this instance");
        }
        Status::Ok
    })
}
const _: fmi2DeSerializeFMUstateTYPE = Some(fmi2DeSerializeFMUstate);

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: fmi2Component,
    _vUnknown_ref: *const fmi2ValueReference,
    _nUnknown: usize,
    _vKnown_ref: *const fmi2ValueReference,
    _nKnown: usize,
    _dvKnown: *const fmi2Real,
    _dvUnknown: *mut fmi2Real,
) -> fmi2Status {
    with_instance(c, |inst| {
        inst.error(
            "fmi2GetDirectionalDerivative",
            "not supported (providesDirectionalDerivative=\"false\")",
        )
    })
}
const _: fmi2GetDirectionalDerivativeTYPE = Some(fmi2GetDirectionalDerivative);

// ---------------------------------------------------------------------------------------------
// Co-Simulation

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _nvr: usize,
    _order: *const fmi2Integer,
    _value: *const fmi2Real,
) -> fmi2Status {
    with_instance(c, |inst| {
        inst.error(
            "fmi2SetRealInputDerivatives",
            "not supported (canInterpolateInputs=\"false\")",
        )
    })
}
const _: fmi2SetRealInputDerivativesTYPE = Some(fmi2SetRealInputDerivatives);

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _nvr: usize,
    _order: *const fmi2Integer,
    _value: *mut fmi2Real,
) -> fmi2Status {
    with_instance(c, |inst| {
        inst.error(
            "fmi2GetRealOutputDerivatives",
            "not supported (maxOutputDerivativeOrder=\"0\")",
        )
    })
}
const _: fmi2GetRealOutputDerivativesTYPE = Some(fmi2GetRealOutputDerivatives);

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2DoStep(
    c: fmi2Component,
    currentCommunicationPoint: fmi2Real,
    communicationStepSize: fmi2Real,
    _noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
) -> fmi2Status {
    with_instance(c, |inst| {
        inst.do_step(currentCommunicationPoint, communicationStepSize)
    })
}
const _: fmi2DoStepTYPE = Some(fmi2DoStep);

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
    with_instance(c, |inst| {
        inst.error(
            "fmi2CancelStep",
            "not supported: fmi2DoStep never returns fmi2Pending",
        )
    })
}
const _: fmi2CancelStepTYPE = Some(fmi2CancelStep);

/// States in which the status functions may be called.
const STATUS_STATES: &[State] = &[State::StepComplete, State::StepFailed, State::Terminated];

fn status_unavailable(inst: &mut Instance, function: &str, what: &str) -> Status {
    inst.logger.log(
        Category::Discard,
        &format!("{function}: {what} is not available (fmi2DoStep is synchronous)"),
    );
    Status::Discard
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetStatus(
    c: fmi2Component,
    _s: fmi2StatusKind,
    value: *mut fmi2Status,
) -> fmi2Status {
    const F: &str = "fmi2GetStatus";
    with_instance(c, |inst| {
        if let Some(s) = inst.check_mode(F, STATUS_STATES) {
            return s;
        }
        if value.is_null() {
            return null_argument(inst, F, "value");
        }
        status_unavailable(inst, F, "fmi2DoStepStatus")
    })
}
const _: fmi2GetStatusTYPE = Some(fmi2GetStatus);

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetRealStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Real,
) -> fmi2Status {
    const F: &str = "fmi2GetRealStatus";
    with_instance(c, |inst| {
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
        unsafe { *value = inst.core.last_successful_time };
        Status::Ok
    })
}
const _: fmi2GetRealStatusTYPE = Some(fmi2GetRealStatus);

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetIntegerStatus(
    c: fmi2Component,
    _s: fmi2StatusKind,
    value: *mut fmi2Integer,
) -> fmi2Status {
    const F: &str = "fmi2GetIntegerStatus";
    with_instance(c, |inst| {
        if let Some(st) = inst.check_mode(F, STATUS_STATES) {
            return st;
        }
        if value.is_null() {
            return null_argument(inst, F, "value");
        }
        status_unavailable(inst, F, "an Integer status")
    })
}
const _: fmi2GetIntegerStatusTYPE = Some(fmi2GetIntegerStatus);

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetBooleanStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    const F: &str = "fmi2GetBooleanStatus";
    with_instance(c, |inst| {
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
        unsafe { *value = inst.core.wants_to_terminate as fmi2Boolean };
        Status::Ok
    })
}
const _: fmi2GetBooleanStatusTYPE = Some(fmi2GetBooleanStatus);

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetStringStatus(
    c: fmi2Component,
    _s: fmi2StatusKind,
    value: *mut fmi2String,
) -> fmi2Status {
    const F: &str = "fmi2GetStringStatus";
    with_instance(c, |inst| {
        if let Some(st) = inst.check_mode(F, STATUS_STATES) {
            return st;
        }
        if value.is_null() {
            return null_argument(inst, F, "value");
        }
        status_unavailable(inst, F, "fmi2PendingStatus")
    })
}
const _: fmi2GetStringStatusTYPE = Some(fmi2GetStringStatus);
