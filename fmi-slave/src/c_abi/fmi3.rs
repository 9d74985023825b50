//! The FMI 3.0 common and Co-Simulation functions over any [`Slave`] (Co-Simulation without
//! Event Mode, no clocks, no intermediate update). [`export_fmi3!`](crate::export_fmi3) exports
//! them, and every other function of `fmi3Functions.h`, under their C names.
//!
//! How FMI 3.0 maps onto the model's calls (the same ones FMI 2.0 makes):
//! - `fmi3EnterInitializationMode(…, startTime, …)` = `fmi2SetupExperiment` + `fmi2EnterInitializationMode`;
//!   after `fmi3ExitInitializationMode` the instance is in Step Mode (`StepComplete`).
//! - `Float64` ↔ `Real`, `Int32` ↔ `Integer`, `Boolean` (C `bool`) ↔ `Boolean` (`int`);
//!   an `Enumeration` (the model's [`Slave::is_enumeration`]) is read and written as `Int64`.
//! - The independent variable `time` ([`TIME_VALUE_REFERENCE`]) is the model's last
//!   communication point, read-only.
//! - Every variable is a scalar, so `nValues` must equal `nValueReferences`.
//! - Model Exchange, Scheduled Execution, Event Mode, clocks, configuration mode, derivatives:
//!   not provided (the description says so); each call is an error saying why.
#![allow(non_snake_case, clippy::missing_safety_doc)]

use std::ffi::{CString, c_char};
use std::panic::catch_unwind;

use fmi3_sys::*;

use super::pointers::{c_str, slice, slice_mut};
use super::shared::{self, null_argument};
use crate::logger::{Callback, Category, Logger};
use crate::protocol::{GETTERS, SETTERS, Standard, State, Status};
use crate::slave::{Protocol, Slave};

pub use crate::model_description::TIME_VALUE_REFERENCE;

fn to_c(s: Status) -> fmi3Status {
    match s {
        Status::Ok => fmi3Status_fmi3OK,
        Status::Discard => fmi3Status_fmi3Discard,
        Status::Error => fmi3Status_fmi3Error,
        Status::Fatal => fmi3Status_fmi3Fatal,
    }
}

fn with<S: Slave>(
    c: fmi3Instance,
    function: &'static str,
    f: impl FnOnce(&mut S) -> Status,
) -> fmi3Status {
    to_c(shared::with_instance(c, function, Standard::Fmi3, f))
}

/// Not provided by this FMU: an error that says why.
pub fn unsupported<S: Slave>(c: fmi3Instance, function: &'static str, why: &str) -> fmi3Status {
    to_c(shared::unsupported::<S>(c, function, Standard::Fmi3, why))
}

// ---------------------------------------------------------------------------------------------
// Inquire version, logging, instantiation

pub unsafe fn get_version<S: Slave>() -> *const c_char {
    c"3.0".as_ptr()
}

pub unsafe fn set_debug_logging<S: Slave>(
    c: fmi3Instance,
    loggingOn: fmi3Boolean,
    nCategories: usize,
    categories: *const fmi3String,
) -> fmi3Status {
    with(c, "fmi3SetDebugLogging", |inst: &mut S| unsafe {
        shared::set_debug_logging(inst, loggingOn, nCategories, categories)
    })
}

#[allow(clippy::too_many_arguments)]
pub unsafe fn instantiate_co_simulation<S: Slave>(
    instanceName: fmi3String,
    instantiationToken: fmi3String,
    resourcePath: fmi3String,
    _visible: fmi3Boolean,
    loggingOn: fmi3Boolean,
    eventModeUsed: fmi3Boolean,
    _earlyReturnAllowed: fmi3Boolean,
    _requiredIntermediateVariables: *const fmi3ValueReference,
    _nRequiredIntermediateVariables: usize,
    instanceEnvironment: fmi3InstanceEnvironment,
    logMessage: fmi3LogMessageCallback,
    _intermediateUpdate: fmi3IntermediateUpdateCallback,
) -> fmi3Instance {
    const F: &str = "fmi3InstantiateCoSimulation";
    let result = catch_unwind(|| {
        let name = unsafe { c_str(instanceName) };
        let logger = Logger::new(
            Callback::Fmi3(logMessage),
            instanceEnvironment,
            CString::new(name.clone().unwrap_or_default()).unwrap_or_default(),
            loggingOn,
        );
        let fail = |message: String| {
            logger.log(Category::Error, &format!("{F}: {message}"));
            std::ptr::null_mut()
        };
        if name.is_none() {
            return fail("instanceName is NULL".into());
        }
        if eventModeUsed {
            return fail("eventModeUsed must be false (hasEventMode=\"false\")".into());
        }
        match unsafe { c_str(instantiationToken) } {
            Some(t) if t == S::guid() => {}
            Some(t) => {
                return fail(format!(
                    "instantiationToken {t} does not match this FMU's {}",
                    S::guid()
                ));
            }
            None => return fail("instantiationToken is NULL".into()),
        }
        // Early return and intermediate variables are never used (the description says
        // providesIntermediateUpdate="false"); the resource path is unused: no resource files.
        let _ = unsafe { c_str(resourcePath) };
        shared::register::<S>(Protocol::new(Standard::Fmi3, logger), F)
    });
    result.unwrap_or(std::ptr::null_mut())
}

/// `fmi3InstantiateModelExchange` and `fmi3InstantiateScheduledExecution`: this FMU is for
/// Co-Simulation only; the refusal is logged through the importer's callback.
fn refuse_interface(
    function: &str,
    environment: fmi3InstanceEnvironment,
    log: fmi3LogMessageCallback,
) -> fmi3Instance {
    let logger = Logger::new(Callback::Fmi3(log), environment, CString::default(), false);
    logger.log(
        Category::Error,
        &format!("{function}: this FMU supports Co-Simulation only"),
    );
    std::ptr::null_mut()
}

pub unsafe fn instantiate_model_exchange<S: Slave>(
    _instanceName: fmi3String,
    _instantiationToken: fmi3String,
    _resourcePath: fmi3String,
    _visible: fmi3Boolean,
    _loggingOn: fmi3Boolean,
    instanceEnvironment: fmi3InstanceEnvironment,
    logMessage: fmi3LogMessageCallback,
) -> fmi3Instance {
    catch_unwind(|| {
        refuse_interface(
            "fmi3InstantiateModelExchange",
            instanceEnvironment,
            logMessage,
        )
    })
    .unwrap_or(std::ptr::null_mut())
}

#[allow(clippy::too_many_arguments)]
pub unsafe fn instantiate_scheduled_execution<S: Slave>(
    _instanceName: fmi3String,
    _instantiationToken: fmi3String,
    _resourcePath: fmi3String,
    _visible: fmi3Boolean,
    _loggingOn: fmi3Boolean,
    instanceEnvironment: fmi3InstanceEnvironment,
    logMessage: fmi3LogMessageCallback,
    _clockUpdate: fmi3ClockUpdateCallback,
    _lockPreemption: fmi3LockPreemptionCallback,
    _unlockPreemption: fmi3UnlockPreemptionCallback,
) -> fmi3Instance {
    catch_unwind(|| {
        refuse_interface(
            "fmi3InstantiateScheduledExecution",
            instanceEnvironment,
            logMessage,
        )
    })
    .unwrap_or(std::ptr::null_mut())
}

pub unsafe fn free_instance<S: Slave>(c: fmi3Instance) {
    unsafe { shared::free_instance::<S>(c) }
}

// ---------------------------------------------------------------------------------------------
// Initialization, termination, reset

pub unsafe fn enter_initialization_mode<S: Slave>(
    c: fmi3Instance,
    _toleranceDefined: fmi3Boolean,
    _tolerance: fmi3Float64,
    startTime: fmi3Float64,
    _stopTimeDefined: fmi3Boolean,
    _stopTime: fmi3Float64,
) -> fmi3Status {
    // Tolerance is unused (exact integration); stopTime is not enforced.
    with(
        c,
        "fmi3EnterInitializationMode",
        |inst: &mut S| match inst.setup_experiment(startTime) {
            Status::Ok => inst.enter_initialization_mode(),
            refused => refused,
        },
    )
}

pub unsafe fn exit_initialization_mode<S: Slave>(c: fmi3Instance) -> fmi3Status {
    with(c, "fmi3ExitInitializationMode", |inst: &mut S| {
        inst.exit_initialization_mode()
    })
}

pub unsafe fn terminate<S: Slave>(c: fmi3Instance) -> fmi3Status {
    with(c, "fmi3Terminate", |inst: &mut S| inst.terminate())
}

pub unsafe fn reset<S: Slave>(c: fmi3Instance) -> fmi3Status {
    with(c, "fmi3Reset", |inst: &mut S| inst.reset())
}

// ---------------------------------------------------------------------------------------------
// Getting and setting variable values

/// The value references and values of a getter or setter as slices (`nValues` must equal
/// `nValueReferences`: every variable is a scalar).
fn arrays<'a, S: Slave, T>(
    inst: &mut S,
    vrs: Option<&'a [u32]>,
    values: Option<T>,
    n_vr: usize,
    n_values: usize,
) -> Result<(&'a [u32], T), Status> {
    if n_values != n_vr {
        return Err(inst.error(format!(
            "nValues = {n_values} but {n_vr} value references (every variable is a scalar)"
        )));
    }
    match (vrs, values) {
        (Some(vrs), Some(values)) => Ok((vrs, values)),
        _ => Err(null_argument(inst, "valueReferences or values")),
    }
}

/// `fmi3Get<T>`: `get` on the model with the arrays as slices.
unsafe fn getter<S: Slave, T>(
    c: fmi3Instance,
    function: &'static str,
    (vr, n_vr): (*const fmi3ValueReference, usize),
    (value, n_values): (*mut T, usize),
    get: impl FnOnce(&mut S, &[u32], &mut [T]) -> Status,
) -> fmi3Status {
    with(c, function, |inst: &mut S| {
        let given = unsafe { (slice(vr, n_vr), slice_mut(value, n_values)) };
        match arrays(inst, given.0, given.1, n_vr, n_values) {
            Ok((vrs, out)) => get(inst, vrs, out),
            Err(s) => s,
        }
    })
}

/// `fmi3Set<T>`: `set` on the model with the arrays as slices.
unsafe fn setter<S: Slave, T>(
    c: fmi3Instance,
    function: &'static str,
    (vr, n_vr): (*const fmi3ValueReference, usize),
    (value, n_values): (*const T, usize),
    set: impl FnOnce(&mut S, &[u32], &[T]) -> Status,
) -> fmi3Status {
    with(c, function, |inst: &mut S| {
        let given = unsafe { (slice(vr, n_vr), slice(value, n_values)) };
        match arrays(inst, given.0, given.1, n_vr, n_values) {
            Ok((vrs, values)) => set(inst, vrs, values),
            Err(s) => s,
        }
    })
}

/// A getter of the model's `i32` values (`Integer`, `Boolean`) for a C type `T` they convert to.
fn get_converted<S: Slave, T>(
    inst: &mut S,
    vrs: &[u32],
    out: &mut [T],
    get: impl FnOnce(&mut S, &[u32], &mut [i32]) -> Status,
    convert: impl Fn(i32) -> T,
) -> Status {
    let mut model = vec![0; vrs.len()];
    let status = get(inst, vrs, &mut model);
    if status == Status::Ok {
        for (slot, m) in out.iter_mut().zip(model) {
            *slot = convert(m);
        }
    }
    status
}

/// The model's getter, with the independent variable `time` answered here.
fn get_float64_of<S: Slave>(inst: &mut S, vrs: &[u32], out: &mut [f64]) -> Status {
    if !vrs.contains(&TIME_VALUE_REFERENCE) {
        return inst.get_real(vrs, out);
    }
    for (&vr, slot) in vrs.iter().zip(out.iter_mut()) {
        let status = if vr == TIME_VALUE_REFERENCE {
            match inst.check_mode(GETTERS) {
                Some(refused) => refused,
                None => {
                    *slot = inst.last_successful_time();
                    Status::Ok
                }
            }
        } else {
            inst.get_real(&[vr], std::slice::from_mut(slot))
        };
        if status != Status::Ok {
            return status;
        }
    }
    Status::Ok
}

fn set_float64_of<S: Slave>(inst: &mut S, vrs: &[u32], values: &[f64]) -> Status {
    if vrs.contains(&TIME_VALUE_REFERENCE) {
        return inst.error("time is the independent variable and cannot be set");
    }
    inst.set_real(vrs, values)
}

/// Refuse value references of the other integer type: `Int32` variables are not
/// enumerations, and enumerations are accessed as `Int64` only.
fn integers_of<S: Slave>(inst: &mut S, vrs: &[u32], enumerations: bool) -> Option<Status> {
    let wrong = vrs
        .iter()
        .find(|&&vr| S::is_enumeration(vr) != enumerations)?;
    let message = if enumerations {
        format!("value reference {wrong} is not an Enumeration (use fmi3GetInt32/fmi3SetInt32)")
    } else {
        format!("value reference {wrong} is an Enumeration (use fmi3GetInt64/fmi3SetInt64)")
    };
    Some(inst.error(message))
}

fn get_int32_of<S: Slave>(inst: &mut S, vrs: &[u32], out: &mut [i32]) -> Status {
    integers_of(inst, vrs, false).unwrap_or_else(|| inst.get_integer(vrs, out))
}

fn get_enumeration_of<S: Slave>(inst: &mut S, vrs: &[u32], out: &mut [i64]) -> Status {
    integers_of(inst, vrs, true)
        .unwrap_or_else(|| get_converted(inst, vrs, out, S::get_integer, i64::from))
}

fn set_int32_of<S: Slave>(inst: &mut S, vrs: &[u32], values: &[i32]) -> Status {
    integers_of(inst, vrs, false).unwrap_or_else(|| inst.set_integer(vrs, values))
}

fn set_enumeration_of<S: Slave>(inst: &mut S, vrs: &[u32], values: &[i64]) -> Status {
    if let Some(refused) = integers_of(inst, vrs, true) {
        return refused;
    }
    match values
        .iter()
        .map(|&v| i32::try_from(v))
        .collect::<Result<Vec<i32>, _>>()
    {
        Ok(codes) => inst.set_integer(vrs, &codes),
        Err(_) => inst.error("a value is not an item of the enumeration"),
    }
}

pub unsafe fn get_float64<S: Slave>(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    nvr: usize,
    value: *mut fmi3Float64,
    nValues: usize,
) -> fmi3Status {
    unsafe {
        getter(
            c,
            "fmi3GetFloat64",
            (vr, nvr),
            (value, nValues),
            get_float64_of::<S>,
        )
    }
}

pub unsafe fn set_float64<S: Slave>(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    nvr: usize,
    value: *const fmi3Float64,
    nValues: usize,
) -> fmi3Status {
    unsafe {
        setter(
            c,
            "fmi3SetFloat64",
            (vr, nvr),
            (value, nValues),
            set_float64_of::<S>,
        )
    }
}

pub unsafe fn get_int32<S: Slave>(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    nvr: usize,
    value: *mut fmi3Int32,
    nValues: usize,
) -> fmi3Status {
    unsafe {
        getter(
            c,
            "fmi3GetInt32",
            (vr, nvr),
            (value, nValues),
            get_int32_of::<S>,
        )
    }
}

pub unsafe fn set_int32<S: Slave>(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    nvr: usize,
    value: *const fmi3Int32,
    nValues: usize,
) -> fmi3Status {
    unsafe {
        setter(
            c,
            "fmi3SetInt32",
            (vr, nvr),
            (value, nValues),
            set_int32_of::<S>,
        )
    }
}

pub unsafe fn get_int64<S: Slave>(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    nvr: usize,
    value: *mut fmi3Int64,
    nValues: usize,
) -> fmi3Status {
    unsafe {
        getter(
            c,
            "fmi3GetInt64",
            (vr, nvr),
            (value, nValues),
            get_enumeration_of::<S>,
        )
    }
}

pub unsafe fn set_int64<S: Slave>(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    nvr: usize,
    value: *const fmi3Int64,
    nValues: usize,
) -> fmi3Status {
    unsafe {
        setter(
            c,
            "fmi3SetInt64",
            (vr, nvr),
            (value, nValues),
            set_enumeration_of::<S>,
        )
    }
}

pub unsafe fn get_boolean<S: Slave>(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    nvr: usize,
    value: *mut fmi3Boolean,
    nValues: usize,
) -> fmi3Status {
    unsafe {
        getter(
            c,
            "fmi3GetBoolean",
            (vr, nvr),
            (value, nValues),
            |inst: &mut S, vrs, out| get_converted(inst, vrs, out, S::get_boolean, |b| b != 0),
        )
    }
}

pub unsafe fn set_boolean<S: Slave>(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    nvr: usize,
    value: *const fmi3Boolean,
    nValues: usize,
) -> fmi3Status {
    unsafe {
        setter(
            c,
            "fmi3SetBoolean",
            (vr, nvr),
            (value, nValues),
            |inst: &mut S, vrs, values| {
                let model: Vec<i32> = values.iter().map(|&b| i32::from(b)).collect();
                inst.set_boolean(vrs, &model)
            },
        )
    }
}

/// A getter or setter of a type neither model has variables of (`Float32`, the small and
/// unsigned integers, `String`, `Binary`, `Clock`): any value reference is unknown.
pub unsafe fn no_variables<S: Slave>(
    c: fmi3Instance,
    function: &'static str,
    vr: *const fmi3ValueReference,
    nvr: usize,
    getter: bool,
) -> fmi3Status {
    with(c, function, |inst: &mut S| {
        let Some(vrs) = (unsafe { slice(vr, nvr) }) else {
            return null_argument(inst, "valueReferences");
        };
        let type_name = function
            .trim_start_matches("fmi3Get")
            .trim_start_matches("fmi3Set");
        inst.no_variables_of(if getter { GETTERS } else { SETTERS }, vrs, type_name)
    })
}

// ---------------------------------------------------------------------------------------------
// FMU state

pub unsafe fn get_fmu_state<S: Slave>(c: fmi3Instance, FMUState: *mut fmi3FMUState) -> fmi3Status {
    with(c, "fmi3GetFMUState", |inst: &mut S| unsafe {
        shared::get_fmu_state(inst, FMUState)
    })
}

pub unsafe fn set_fmu_state<S: Slave>(c: fmi3Instance, FMUState: fmi3FMUState) -> fmi3Status {
    with(c, "fmi3SetFMUState", |inst: &mut S| unsafe {
        shared::set_fmu_state(inst, FMUState)
    })
}

pub unsafe fn free_fmu_state<S: Slave>(c: fmi3Instance, FMUState: *mut fmi3FMUState) -> fmi3Status {
    with(c, "fmi3FreeFMUState", |inst: &mut S| unsafe {
        shared::free_fmu_state(inst, FMUState)
    })
}

pub unsafe fn serialized_fmu_state_size<S: Slave>(
    c: fmi3Instance,
    FMUState: fmi3FMUState,
    size: *mut usize,
) -> fmi3Status {
    with(c, "fmi3SerializedFMUStateSize", |inst: &mut S| unsafe {
        shared::serialized_size(inst, FMUState, size)
    })
}

pub unsafe fn serialize_fmu_state<S: Slave>(
    c: fmi3Instance,
    FMUState: fmi3FMUState,
    serializedState: *mut fmi3Byte,
    size: usize,
) -> fmi3Status {
    with(c, "fmi3SerializeFMUState", |inst: &mut S| unsafe {
        shared::serialize(inst, FMUState, serializedState, size)
    })
}

pub unsafe fn deserialize_fmu_state<S: Slave>(
    c: fmi3Instance,
    serializedState: *const fmi3Byte,
    size: usize,
    FMUState: *mut fmi3FMUState,
) -> fmi3Status {
    with(c, "fmi3DeserializeFMUState", |inst: &mut S| unsafe {
        shared::deserialize(inst, serializedState, size, FMUState)
    })
}

// ---------------------------------------------------------------------------------------------
// Co-Simulation

#[allow(clippy::too_many_arguments)]
pub unsafe fn do_step<S: Slave>(
    c: fmi3Instance,
    currentCommunicationPoint: fmi3Float64,
    communicationStepSize: fmi3Float64,
    _noSetFMUStatePriorToCurrentPoint: fmi3Boolean,
    eventHandlingNeeded: *mut fmi3Boolean,
    terminateSimulation: *mut fmi3Boolean,
    earlyReturn: *mut fmi3Boolean,
    lastSuccessfulTime: *mut fmi3Float64,
) -> fmi3Status {
    with(c, "fmi3DoStep", |inst: &mut S| {
        let outs = [eventHandlingNeeded, terminateSimulation, earlyReturn];
        if outs.iter().any(|p| p.is_null()) || lastSuccessfulTime.is_null() {
            if let Some(s) = inst.check_mode(&[State::StepComplete]) {
                return s;
            }
            return null_argument(
                inst,
                "eventHandlingNeeded, terminateSimulation, earlyReturn or lastSuccessfulTime",
            );
        }
        let status = inst.do_step(currentCommunicationPoint, communicationStepSize);
        // SAFETY: all four are non-NULL out-pointers of the importer (checked above).
        unsafe {
            *eventHandlingNeeded = false;
            *terminateSimulation = inst.wants_to_terminate();
            *earlyReturn = false;
            *lastSuccessfulTime = inst.last_successful_time();
        }
        status
    })
}
