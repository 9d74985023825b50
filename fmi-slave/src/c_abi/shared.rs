//! What the two standards' C functions have in common, written once: finding the instance
//! behind a pointer (and catching a panic), making and freeing instances, debug logging, and the
//! FMU-state functions. In both headers an instance and an FMU state are `void *` and strings
//! are `const char *`, so these take the raw pointers and each standard only converts the status.
#![allow(non_snake_case, clippy::missing_safety_doc)]

use std::ffi::{c_char, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};

use super::pointers::{c_str, registry, slice, slice_mut};
use crate::logger::Category;
use crate::protocol::{STATE_FUNCTIONS, Standard, State, Status};
use crate::slave::{Protocol, Serialized, Slave};

/// Run `f` on the instance behind `c` as the C function `function` of `standard`: unknown
/// pointers are refused, the function's name is what the instance's log lines say, a panic is
/// caught and makes the instance `Fatal`.
pub fn with_instance<S: Slave>(
    c: *mut c_void,
    function: &'static str,
    standard: Standard,
    f: impl FnOnce(&mut S) -> Status,
) -> Status {
    if c.is_null() || !registry().contains(&(c as usize)) {
        return Status::Error;
    }
    // SAFETY: `c` is in the registry, so it is a live `Box<S>` made by `register` (one model
    // per library, so one `S`).
    let instance = unsafe { &mut *(c as *mut S) };
    instance.protocol_mut().function = function;
    if instance.protocol().standard != standard {
        let made_by = match instance.protocol().standard {
            Standard::Fmi2 => "fmi2Instantiate",
            Standard::Fmi3 => "fmi3InstantiateCoSimulation",
        };
        return instance.error(format!("this instance was made by {made_by}"));
    }
    match catch_unwind(AssertUnwindSafe(|| f(instance))) {
        Ok(s) => s,
        Err(_) => {
            instance.set_mode(State::Fatal);
            instance.log(
                Category::Fatal,
                "internal error (panic caught at the FMI boundary); the instance is unusable",
            );
            Status::Fatal
        }
    }
}

pub fn null_argument<S: Slave>(instance: &mut S, name: &str) -> Status {
    instance.error(format!("argument {name} is NULL"))
}

/// A function the FMU declares it does not provide: an error that says why.
pub fn unsupported<S: Slave>(
    c: *mut c_void,
    function: &'static str,
    standard: Standard,
    why: &str,
) -> Status {
    with_instance(c, function, standard, |inst: &mut S| {
        inst.error(format!("not supported ({why})"))
    })
}

/// A new instance, registered; its address is the component handed to the importer.
pub fn register<S: Slave>(protocol: Protocol<S::Snapshot>, function: &'static str) -> *mut c_void {
    let mut instance = Box::new(S::new(protocol));
    instance.protocol_mut().function = function;
    instance.event("");
    let ptr = Box::into_raw(instance);
    registry().insert(ptr as usize);
    ptr as *mut c_void
}

pub unsafe fn free_instance<S: Slave>(c: *mut c_void) {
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

pub unsafe fn set_debug_logging<S: Slave>(
    inst: &mut S,
    logging_on: bool,
    n_categories: usize,
    categories: *const *const c_char,
) -> Status {
    if let Some(s) = inst.check_mode(STATE_FUNCTIONS) {
        return s;
    }
    let Some(cats) = (unsafe { slice(categories, n_categories) }) else {
        return null_argument(inst, "categories");
    };
    let mut names = Vec::with_capacity(cats.len());
    for &cat in cats {
        match unsafe { c_str(cat) } {
            Some(name) => names.push(name),
            None => return null_argument(inst, "categories[i]"),
        }
    }
    let unknown = inst
        .protocol_mut()
        .logger
        .set_debug_logging(logging_on, &names);
    if unknown.is_empty() {
        Status::Ok
    } else {
        inst.error(format!("unknown log categories {unknown:?}"))
    }
}

// ---------------------------------------------------------------------------------------------
// FMU state: get, set, free, serialize (`fmi2FMUstate` and `fmi3FMUState` are both `void *`)

/// Keep `snapshot` in `*out`: a new state if `*out` is NULL, else the one of ours it names.
fn store<S: Slave>(inst: &mut S, snapshot: S::Snapshot, out: *mut *mut c_void) -> Status {
    // SAFETY: the callers checked `out` is not NULL; it is the importer's out-pointer.
    let existing = unsafe { *out } as *mut S::Snapshot;
    if existing.is_null() {
        let ptr = inst.protocol_mut().states.insert(snapshot);
        unsafe { *out = ptr as *mut c_void };
    } else if let Some(state) = inst.protocol_mut().states.get_mut(existing) {
        // One of ours, reused as the standard allows.
        *state = snapshot;
    } else {
        return inst.error("*FMUstate is neither NULL nor a state of this instance");
    }
    Status::Ok
}

pub unsafe fn get_fmu_state<S: Slave>(inst: &mut S, out: *mut *mut c_void) -> Status {
    if let Some(s) = inst.check_mode(STATE_FUNCTIONS) {
        return s;
    }
    if out.is_null() {
        return null_argument(inst, "FMUstate");
    }
    let snapshot = inst.snapshot();
    store(inst, snapshot, out)
}

pub unsafe fn set_fmu_state<S: Slave>(inst: &mut S, state: *mut c_void) -> Status {
    if let Some(s) = inst.check_mode(STATE_FUNCTIONS) {
        return s;
    }
    let Some(snapshot) = inst
        .protocol_mut()
        .states
        .get(state as *const S::Snapshot)
        .cloned()
    else {
        return inst.error("FMUstate is not a state of this instance");
    };
    match inst.restore(&snapshot) {
        Ok(()) => Status::Ok,
        Err(e) => inst.error(e),
    }
}

pub unsafe fn free_fmu_state<S: Slave>(inst: &mut S, state: *mut *mut c_void) -> Status {
    if let Some(s) = inst.check_mode(STATE_FUNCTIONS) {
        return s;
    }
    if state.is_null() {
        return null_argument(inst, "FMUstate");
    }
    let ptr = unsafe { *state };
    if ptr.is_null() {
        return Status::Ok;
    }
    if inst
        .protocol_mut()
        .states
        .remove(ptr as *mut S::Snapshot)
        .is_none()
    {
        return inst.error("*FMUstate is not a state of this instance");
    }
    unsafe { *state = std::ptr::null_mut() };
    Status::Ok
}

/// The bytes of one of our states, or the error that it is not one.
fn encoded<S: Slave>(inst: &mut S, state: *mut c_void) -> Result<Vec<u8>, Status> {
    if let Some(s) = inst.check_mode(STATE_FUNCTIONS) {
        return Err(s);
    }
    match inst.protocol().states.get(state as *const S::Snapshot) {
        Some(snapshot) => Ok(snapshot.encode()),
        None => Err(inst.error("FMUstate is not a state of this instance")),
    }
}

pub unsafe fn serialized_size<S: Slave>(
    inst: &mut S,
    state: *mut c_void,
    size: *mut usize,
) -> Status {
    if size.is_null() {
        if let Some(s) = inst.check_mode(STATE_FUNCTIONS) {
            return s;
        }
        return null_argument(inst, "size");
    }
    match encoded(inst, state) {
        Ok(bytes) => {
            unsafe { *size = bytes.len() };
            Status::Ok
        }
        Err(s) => s,
    }
}

pub unsafe fn serialize<S: Slave>(
    inst: &mut S,
    state: *mut c_void,
    buffer: *mut u8,
    size: usize,
) -> Status {
    let bytes = match encoded(inst, state) {
        Ok(bytes) => bytes,
        Err(s) => return s,
    };
    if size < bytes.len() {
        let needed = bytes.len();
        return inst.error(format!(
            "buffer of {size} bytes is too small: {needed} needed"
        ));
    }
    let Some(out) = (unsafe { slice_mut(buffer, bytes.len()) }) else {
        return null_argument(inst, "serializedState");
    };
    out.copy_from_slice(&bytes);
    Status::Ok
}

pub unsafe fn deserialize<S: Slave>(
    inst: &mut S,
    buffer: *const u8,
    size: usize,
    out: *mut *mut c_void,
) -> Status {
    if let Some(s) = inst.check_mode(STATE_FUNCTIONS) {
        return s;
    }
    if out.is_null() {
        return null_argument(inst, "FMUstate");
    }
    let Some(bytes) = (unsafe { slice(buffer, size) }) else {
        return null_argument(inst, "serializedState");
    };
    match S::Snapshot::decode(bytes) {
        Ok(snapshot) => store(inst, snapshot, out),
        Err(e) => inst.error(e),
    }
}
