//! A safe FMI 2.0 Co-Simulation instance.
//!
//! Every call returns `Ok(status)` for fmi2OK/Warning/Discard/Pending and `Err` naming the
//! function for fmi2Error/Fatal, with the FMU's recent warnings and errors attached. The
//! instance tracks the FMI state machine just enough to clean up correctly on `Drop`:
//! terminate if initialised and not yet terminated, free the FMU states it handed out, then
//! `fmi2FreeInstance`; the log sink, the callbacks and the library outlive that call.

use std::ffi::{CStr, CString, c_char};
use std::path::Path;
use std::sync::Arc;

use fmi2_sys::*;
use thiserror::Error;

use super::archive::ExtractedFmu;
use super::library::{Functions, Library};
use super::logger::{LogMessage, LogSink};
use super::model_description::{ModelDescription, ScalarVariable, ValueType};
use super::status::{Status, StatusKind};

#[derive(Debug, Error)]
pub enum InstanceError {
    #[error("{function} returned {status}{}", log_suffix(.log))]
    Call {
        function: &'static str,
        status: Status,
        log: String,
    },
    #[error("{function} returned the invalid status code {raw}")]
    InvalidStatus { function: &'static str, raw: u32 },
    #[error(
        "fmi2Instantiate returned NULL for instance \"{instance}\" (GUID {guid}; a GUID that does not match the binary, a missing resource or a failed start-up){}",
        log_suffix(.log)
    )]
    InstantiateFailed {
        instance: String,
        guid: String,
        log: String,
    },
    #[error("the FMU has no variable named \"{0}\"")]
    UnknownVariable(String),
    #[error("variable \"{name}\" is {actual}, not {expected}")]
    WrongType {
        name: String,
        actual: ValueType,
        expected: &'static str,
    },
    #[error("{function}: {values} values for {references} value references")]
    LengthMismatch {
        function: &'static str,
        references: usize,
        values: usize,
    },
    #[error("string argument contains a NUL byte: {0:?}")]
    NulInString(String),
    #[error("the FMU state was not created by this instance or was already freed")]
    ForeignState,
    #[error("the instance is unusable after an earlier fmi2Fatal")]
    AfterFatal,
}

fn log_suffix(log: &str) -> String {
    if log.is_empty() {
        String::new()
    } else {
        format!(" (FMU log: {log})")
    }
}

/// Lifecycle as far as cleanup needs it (FMI 2.0 §4.2.4 state machine).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    Instantiated,
    Initializing,
    Running,
    Terminated,
    /// An fmi2Error: only getters, reset and freeInstance are allowed.
    Error,
    /// An fmi2Fatal: no further calls, not even freeInstance.
    Fatal,
}

/// An FMU state snapshot handed out by [`Instance::get_fmu_state`].
#[derive(Debug)]
pub struct FmuState {
    raw: fmi2FMUstate,
}

/// A value for setting by name (e.g. `--start NAME=VALUE`).
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    Real(f64),
    Integer(i32),
    Boolean(bool),
    String(String),
}

pub struct Instance {
    component: fmi2Component,
    phase: Phase,
    live_states: Vec<fmi2FMUstate>,
    functions: Functions,
    model: Arc<ModelDescription>,
    // Dropped after `component` is freed (in this order): sink and callbacks are referenced by
    // the FMU until fmi2FreeInstance, the library holds the code, the folder the resources.
    sink: Box<LogSink>,
    _callbacks: Box<fmi2CallbackFunctions>,
    _library: Arc<Library>,
    _fmu_files: Arc<ExtractedFmu>,
}

// SAFETY: FMI 2.0 allows an instance to be used from any thread as long as calls are not
// concurrent; all mutating calls take `&mut self` and `Instance` is not `Sync`.
unsafe impl Send for Instance {}

impl std::fmt::Debug for Instance {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Instance")
            .field("name", &self.sink.instance_name())
            .field("phase", &self.phase)
            .finish()
    }
}

/// `file:///…` URI of a folder, percent-encoded as Python's `pathlib.Path.as_uri` does.
#[cfg(unix)]
pub fn file_uri(path: &Path) -> String {
    use std::os::unix::ffi::OsStrExt;
    let mut uri = String::from("file://");
    push_encoded(&mut uri, path.as_os_str().as_bytes());
    uri
}

/// `file:///C:/…` URI of a folder, percent-encoded as Python's `pathlib.Path.as_uri` does on
/// Windows (the drive as it is, `\` as `/`, the rest UTF-8 and percent-encoded).
#[cfg(windows)]
pub fn file_uri(path: &Path) -> String {
    let text = path.to_string_lossy().replace('\\', "/");
    // `\\?\C:\…` (a verbatim path, as canonicalize returns) is `C:/…`.
    let text = text.strip_prefix("//?/").unwrap_or(&text);
    let mut uri = String::from("file:///");
    let bytes = text.as_bytes();
    let rest = if bytes.len() >= 2 && bytes[1] == b':' {
        uri.push_str(&text[..2]);
        &bytes[2..]
    } else {
        bytes
    };
    push_encoded(&mut uri, rest);
    uri
}

fn push_encoded(uri: &mut String, bytes: &[u8]) {
    for &b in bytes {
        if b.is_ascii_alphanumeric() || b"/-._~".contains(&b) {
            uri.push(b as char);
        } else {
            uri.push_str(&format!("%{b:02X}"));
        }
    }
}

impl Instance {
    /// `fmi2Instantiate` as Co-Simulation slave (not visible, logging as given).
    ///
    /// Takes its share of the opened FMU's parts ([`super::fmu::Fmu::instantiate`]): the
    /// library holds the code and the folder the resources for as long as the instance lives.
    pub(super) fn new(
        library: Arc<Library>,
        model: Arc<ModelDescription>,
        files: Arc<ExtractedFmu>,
        instance_name: &str,
        logging_on: bool,
    ) -> Result<Self, InstanceError> {
        let functions = *library.functions();
        let sink = Box::new(LogSink::new(instance_name));
        let callbacks = Box::new(sink.callbacks());
        let name = c_string(instance_name)?;
        let guid = c_string(&model.guid)?;
        let resources = c_string(&file_uri(&files.resources_dir()))?;
        // SAFETY: all strings are NUL-terminated and live across the call; callbacks is boxed
        // and kept alive (with the sink it points to) until after fmi2FreeInstance.
        let component = unsafe {
            (functions.instantiate)(
                name.as_ptr(),
                fmi2Type_fmi2CoSimulation,
                guid.as_ptr(),
                resources.as_ptr(),
                &*callbacks,
                fmi2False as fmi2Boolean,
                fmi2Boolean::from(logging_on),
            )
        };
        if component.is_null() {
            return Err(InstanceError::InstantiateFailed {
                instance: instance_name.to_owned(),
                guid: model.guid.clone(),
                log: sink.problems(),
            });
        }
        Ok(Self {
            component,
            phase: Phase::Instantiated,
            live_states: Vec::new(),
            functions,
            model,
            sink,
            _callbacks: callbacks,
            _library: library,
            _fmu_files: files,
        })
    }

    pub fn model_description(&self) -> &ModelDescription {
        &self.model
    }

    pub fn name(&self) -> &str {
        self.sink.instance_name()
    }

    /// Messages the FMU logged (most recent ones), oldest first.
    pub fn log_messages(&self) -> Vec<LogMessage> {
        self.sink.messages()
    }

    /// Map a raw status; Error/Fatal become `Err` naming `function`.
    fn check(&mut self, function: &'static str, raw: fmi2Status) -> Result<Status, InstanceError> {
        let Some(status) = Status::from_raw(raw) else {
            self.phase = Phase::Error;
            return Err(InstanceError::InvalidStatus { function, raw });
        };
        match status {
            Status::Error | Status::Fatal => {
                self.phase = if status == Status::Fatal {
                    Phase::Fatal
                } else {
                    Phase::Error
                };
                Err(InstanceError::Call {
                    function,
                    status,
                    log: self.sink.problems(),
                })
            }
            other => Ok(other),
        }
    }

    fn usable(&self) -> Result<(), InstanceError> {
        if self.phase == Phase::Fatal {
            Err(InstanceError::AfterFatal)
        } else {
            Ok(())
        }
    }

    pub fn set_debug_logging(
        &mut self,
        on: bool,
        categories: &[&str],
    ) -> Result<Status, InstanceError> {
        self.usable()?;
        let owned = categories
            .iter()
            .map(|c| c_string(c))
            .collect::<Result<Vec<_>, _>>()?;
        let pointers: Vec<fmi2String> = owned.iter().map(|c| c.as_ptr()).collect();
        // SAFETY: `pointers` holds `len` valid C strings for the duration of the call.
        let raw = unsafe {
            (self.functions.set_debug_logging)(
                self.component,
                fmi2Boolean::from(on),
                pointers.len(),
                pointers.as_ptr(),
            )
        };
        self.check("fmi2SetDebugLogging", raw)
    }

    /// `fmi2SetupExperiment`; `None` leaves tolerance / stop time undefined.
    pub fn setup_experiment(
        &mut self,
        tolerance: Option<f64>,
        start_time: f64,
        stop_time: Option<f64>,
    ) -> Result<Status, InstanceError> {
        self.usable()?;
        // SAFETY: plain values.
        let raw = unsafe {
            (self.functions.setup_experiment)(
                self.component,
                fmi2Boolean::from(tolerance.is_some()),
                tolerance.unwrap_or(0.0),
                start_time,
                fmi2Boolean::from(stop_time.is_some()),
                stop_time.unwrap_or(0.0),
            )
        };
        self.check("fmi2SetupExperiment", raw)
    }

    pub fn enter_initialization_mode(&mut self) -> Result<Status, InstanceError> {
        self.usable()?;
        // SAFETY: valid component.
        let raw = unsafe { (self.functions.enter_initialization_mode)(self.component) };
        let status = self.check("fmi2EnterInitializationMode", raw)?;
        self.phase = Phase::Initializing;
        Ok(status)
    }

    pub fn exit_initialization_mode(&mut self) -> Result<Status, InstanceError> {
        self.usable()?;
        // SAFETY: valid component.
        let raw = unsafe { (self.functions.exit_initialization_mode)(self.component) };
        let status = self.check("fmi2ExitInitializationMode", raw)?;
        self.phase = Phase::Running;
        Ok(status)
    }

    /// `fmi2DoStep` with `noSetFMUStatePriorToCurrentPoint = true` (as fmpy).
    pub fn do_step(&mut self, current_time: f64, step_size: f64) -> Result<Status, InstanceError> {
        self.do_step_with(current_time, step_size, true)
    }

    pub fn do_step_with(
        &mut self,
        current_time: f64,
        step_size: f64,
        no_set_fmu_state_prior: bool,
    ) -> Result<Status, InstanceError> {
        self.usable()?;
        // SAFETY: plain values.
        let raw = unsafe {
            (self.functions.do_step)(
                self.component,
                current_time,
                step_size,
                fmi2Boolean::from(no_set_fmu_state_prior),
            )
        };
        self.check("fmi2DoStep", raw)
    }

    pub fn cancel_step(&mut self) -> Result<Status, InstanceError> {
        self.usable()?;
        // SAFETY: valid component.
        let raw = unsafe { (self.functions.cancel_step)(self.component) };
        self.check("fmi2CancelStep", raw)
    }

    pub fn terminate(&mut self) -> Result<Status, InstanceError> {
        self.usable()?;
        // SAFETY: valid component.
        let raw = unsafe { (self.functions.terminate)(self.component) };
        let status = self.check("fmi2Terminate", raw)?;
        self.phase = Phase::Terminated;
        Ok(status)
    }

    /// `fmi2Reset`: back to the state right after instantiation.
    pub fn reset(&mut self) -> Result<Status, InstanceError> {
        self.usable()?;
        // SAFETY: valid component.
        let raw = unsafe { (self.functions.reset)(self.component) };
        let status = self.check("fmi2Reset", raw)?;
        self.phase = Phase::Instantiated;
        Ok(status)
    }

    // ---- values by value reference -------------------------------------------------------

    pub fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> Result<Status, InstanceError> {
        same_len("fmi2GetReal", vrs.len(), out.len())?;
        self.usable()?;
        // SAFETY: both buffers hold vrs.len() elements.
        let raw = unsafe {
            (self.functions.get_real)(self.component, vrs.as_ptr(), vrs.len(), out.as_mut_ptr())
        };
        self.check("fmi2GetReal", raw)
    }

    pub fn get_integer(&mut self, vrs: &[u32], out: &mut [i32]) -> Result<Status, InstanceError> {
        same_len("fmi2GetInteger", vrs.len(), out.len())?;
        self.usable()?;
        // SAFETY: both buffers hold vrs.len() elements.
        let raw = unsafe {
            (self.functions.get_integer)(self.component, vrs.as_ptr(), vrs.len(), out.as_mut_ptr())
        };
        self.check("fmi2GetInteger", raw)
    }

    pub fn get_boolean(&mut self, vrs: &[u32], out: &mut [bool]) -> Result<Status, InstanceError> {
        same_len("fmi2GetBoolean", vrs.len(), out.len())?;
        self.usable()?;
        let mut raw_values = vec![0 as fmi2Boolean; vrs.len()];
        // SAFETY: both buffers hold vrs.len() elements.
        let raw = unsafe {
            (self.functions.get_boolean)(
                self.component,
                vrs.as_ptr(),
                vrs.len(),
                raw_values.as_mut_ptr(),
            )
        };
        let status = self.check("fmi2GetBoolean", raw)?;
        for (o, r) in out.iter_mut().zip(raw_values) {
            *o = r != 0;
        }
        Ok(status)
    }

    /// Strings are copied at once: the FMU's pointers are valid only until its next call.
    pub fn get_string(&mut self, vrs: &[u32]) -> Result<Vec<String>, InstanceError> {
        self.usable()?;
        let mut pointers: Vec<fmi2String> = vec![std::ptr::null(); vrs.len()];
        // SAFETY: both buffers hold vrs.len() elements.
        let raw = unsafe {
            (self.functions.get_string)(
                self.component,
                vrs.as_ptr(),
                vrs.len(),
                pointers.as_mut_ptr(),
            )
        };
        self.check("fmi2GetString", raw)?;
        // SAFETY: the FMU returned NUL-terminated strings (or null) valid until its next call.
        Ok(pointers.into_iter().map(|p| unsafe { text(p) }).collect())
    }

    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Result<Status, InstanceError> {
        same_len("fmi2SetReal", vrs.len(), values.len())?;
        self.usable()?;
        // SAFETY: both buffers hold vrs.len() elements.
        let raw = unsafe {
            (self.functions.set_real)(self.component, vrs.as_ptr(), vrs.len(), values.as_ptr())
        };
        self.check("fmi2SetReal", raw)
    }

    pub fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> Result<Status, InstanceError> {
        same_len("fmi2SetInteger", vrs.len(), values.len())?;
        self.usable()?;
        // SAFETY: both buffers hold vrs.len() elements.
        let raw = unsafe {
            (self.functions.set_integer)(self.component, vrs.as_ptr(), vrs.len(), values.as_ptr())
        };
        self.check("fmi2SetInteger", raw)
    }

    pub fn set_boolean(&mut self, vrs: &[u32], values: &[bool]) -> Result<Status, InstanceError> {
        same_len("fmi2SetBoolean", vrs.len(), values.len())?;
        self.usable()?;
        let raw_values: Vec<fmi2Boolean> = values.iter().map(|&b| fmi2Boolean::from(b)).collect();
        // SAFETY: both buffers hold vrs.len() elements.
        let raw = unsafe {
            (self.functions.set_boolean)(
                self.component,
                vrs.as_ptr(),
                vrs.len(),
                raw_values.as_ptr(),
            )
        };
        self.check("fmi2SetBoolean", raw)
    }

    pub fn set_string(&mut self, vrs: &[u32], values: &[&str]) -> Result<Status, InstanceError> {
        same_len("fmi2SetString", vrs.len(), values.len())?;
        self.usable()?;
        let owned = values
            .iter()
            .map(|s| c_string(s))
            .collect::<Result<Vec<_>, _>>()?;
        let pointers: Vec<fmi2String> = owned.iter().map(|c| c.as_ptr()).collect();
        // SAFETY: `pointers` holds vrs.len() valid C strings for the duration of the call.
        let raw = unsafe {
            (self.functions.set_string)(self.component, vrs.as_ptr(), vrs.len(), pointers.as_ptr())
        };
        self.check("fmi2SetString", raw)
    }

    // ---- values by name ------------------------------------------------------------------

    /// The variable called `name`.
    pub fn variable(&self, name: &str) -> Result<&ScalarVariable, InstanceError> {
        self.model
            .variable(name)
            .ok_or_else(|| InstanceError::UnknownVariable(name.to_owned()))
    }

    /// Value reference of `name`, checking its type (Enumeration counts as Integer).
    pub fn value_reference(&self, name: &str, expected: ValueType) -> Result<u32, InstanceError> {
        let v = self.variable(name)?;
        let actual = if v.value_type == ValueType::Enumeration {
            ValueType::Integer
        } else {
            v.value_type
        };
        if actual != expected {
            return Err(InstanceError::WrongType {
                name: name.to_owned(),
                actual: v.value_type,
                expected: expected.as_str(),
            });
        }
        Ok(v.value_reference)
    }

    fn references(&self, names: &[&str], t: ValueType) -> Result<Vec<u32>, InstanceError> {
        names.iter().map(|n| self.value_reference(n, t)).collect()
    }

    pub fn set_real_by_name(
        &mut self,
        names: &[&str],
        values: &[f64],
    ) -> Result<Status, InstanceError> {
        let vrs = self.references(names, ValueType::Real)?;
        self.set_real(&vrs, values)
    }

    pub fn get_real_by_name(&mut self, names: &[&str]) -> Result<Vec<f64>, InstanceError> {
        let vrs = self.references(names, ValueType::Real)?;
        let mut out = vec![0.0; vrs.len()];
        self.get_real(&vrs, &mut out)?;
        Ok(out)
    }

    pub fn set_integer_by_name(
        &mut self,
        names: &[&str],
        values: &[i32],
    ) -> Result<Status, InstanceError> {
        let vrs = self.references(names, ValueType::Integer)?;
        self.set_integer(&vrs, values)
    }

    pub fn get_integer_by_name(&mut self, names: &[&str]) -> Result<Vec<i32>, InstanceError> {
        let vrs = self.references(names, ValueType::Integer)?;
        let mut out = vec![0; vrs.len()];
        self.get_integer(&vrs, &mut out)?;
        Ok(out)
    }

    pub fn set_boolean_by_name(
        &mut self,
        names: &[&str],
        values: &[bool],
    ) -> Result<Status, InstanceError> {
        let vrs = self.references(names, ValueType::Boolean)?;
        self.set_boolean(&vrs, values)
    }

    pub fn get_boolean_by_name(&mut self, names: &[&str]) -> Result<Vec<bool>, InstanceError> {
        let vrs = self.references(names, ValueType::Boolean)?;
        let mut out = vec![false; vrs.len()];
        self.get_boolean(&vrs, &mut out)?;
        Ok(out)
    }

    pub fn set_string_by_name(
        &mut self,
        names: &[&str],
        values: &[&str],
    ) -> Result<Status, InstanceError> {
        let vrs = self.references(names, ValueType::String)?;
        self.set_string(&vrs, values)
    }

    pub fn get_string_by_name(&mut self, names: &[&str]) -> Result<Vec<String>, InstanceError> {
        let vrs = self.references(names, ValueType::String)?;
        self.get_string(&vrs)
    }

    /// Set one variable of any type by name.
    pub fn set_value(&mut self, name: &str, value: &Value) -> Result<Status, InstanceError> {
        match value {
            Value::Real(x) => self.set_real_by_name(&[name], &[*x]),
            Value::Integer(x) => self.set_integer_by_name(&[name], &[*x]),
            Value::Boolean(x) => self.set_boolean_by_name(&[name], &[*x]),
            Value::String(x) => self.set_string_by_name(&[name], &[x.as_str()]),
        }
    }

    // ---- status queries ------------------------------------------------------------------

    pub fn get_status(&mut self, kind: StatusKind) -> Result<Status, InstanceError> {
        self.usable()?;
        let mut value: fmi2Status = fmi2Status_fmi2OK;
        // SAFETY: `value` is a valid out pointer.
        let raw = unsafe { (self.functions.get_status)(self.component, kind.raw(), &mut value) };
        self.check("fmi2GetStatus", raw)?;
        Status::from_raw(value).ok_or(InstanceError::InvalidStatus {
            function: "fmi2GetStatus",
            raw: value,
        })
    }

    /// E.g. [`StatusKind::LastSuccessfulTime`] after a discarded step.
    pub fn get_real_status(&mut self, kind: StatusKind) -> Result<f64, InstanceError> {
        self.usable()?;
        let mut value = 0.0;
        // SAFETY: `value` is a valid out pointer.
        let raw =
            unsafe { (self.functions.get_real_status)(self.component, kind.raw(), &mut value) };
        self.check("fmi2GetRealStatus", raw)?;
        Ok(value)
    }

    pub fn get_integer_status(&mut self, kind: StatusKind) -> Result<i32, InstanceError> {
        self.usable()?;
        let mut value = 0;
        // SAFETY: `value` is a valid out pointer.
        let raw =
            unsafe { (self.functions.get_integer_status)(self.component, kind.raw(), &mut value) };
        self.check("fmi2GetIntegerStatus", raw)?;
        Ok(value)
    }

    pub fn get_boolean_status(&mut self, kind: StatusKind) -> Result<bool, InstanceError> {
        self.usable()?;
        let mut value: fmi2Boolean = 0;
        // SAFETY: `value` is a valid out pointer.
        let raw =
            unsafe { (self.functions.get_boolean_status)(self.component, kind.raw(), &mut value) };
        self.check("fmi2GetBooleanStatus", raw)?;
        Ok(value != 0)
    }

    pub fn get_string_status(&mut self, kind: StatusKind) -> Result<String, InstanceError> {
        self.usable()?;
        let mut value: fmi2String = std::ptr::null();
        // SAFETY: `value` is a valid out pointer; the string is copied at once.
        let raw =
            unsafe { (self.functions.get_string_status)(self.component, kind.raw(), &mut value) };
        self.check("fmi2GetStringStatus", raw)?;
        // SAFETY: NUL-terminated or null, valid until the FMU's next call.
        Ok(unsafe { text(value) })
    }

    // ---- FMU state -----------------------------------------------------------------------

    /// Snapshot the instance (`fmi2GetFMUstate` with a fresh state).
    pub fn get_fmu_state(&mut self) -> Result<FmuState, InstanceError> {
        self.usable()?;
        let mut state: fmi2FMUstate = std::ptr::null_mut();
        // SAFETY: a null state asks the FMU to allocate a new one.
        let raw = unsafe { (self.functions.get_fmu_state)(self.component, &mut state) };
        self.check("fmi2GetFMUstate", raw)?;
        self.live_states.push(state);
        Ok(FmuState { raw: state })
    }

    /// Overwrite `state` with the current instance state (reuses its memory).
    pub fn update_fmu_state(&mut self, state: &mut FmuState) -> Result<Status, InstanceError> {
        self.owned(state)?;
        let mut raw_state = state.raw;
        // SAFETY: `raw_state` was created by this instance.
        let raw = unsafe { (self.functions.get_fmu_state)(self.component, &mut raw_state) };
        let status = self.check("fmi2GetFMUstate", raw)?;
        if raw_state != state.raw {
            self.forget(state.raw);
            self.live_states.push(raw_state);
            state.raw = raw_state;
        }
        Ok(status)
    }

    pub fn set_fmu_state(&mut self, state: &FmuState) -> Result<Status, InstanceError> {
        self.owned(state)?;
        // SAFETY: the state was created by this instance and is live.
        let raw = unsafe { (self.functions.set_fmu_state)(self.component, state.raw) };
        self.check("fmi2SetFMUstate", raw)
    }

    pub fn free_fmu_state(&mut self, state: FmuState) -> Result<Status, InstanceError> {
        self.owned(&state)?;
        self.forget(state.raw);
        let mut raw_state = state.raw;
        // SAFETY: the state was created by this instance and is freed exactly once.
        let raw = unsafe { (self.functions.free_fmu_state)(self.component, &mut raw_state) };
        self.check("fmi2FreeFMUstate", raw)
    }

    /// The state as bytes (valid in another process for a standard-clean FMU).
    pub fn serialize_fmu_state(&mut self, state: &FmuState) -> Result<Vec<u8>, InstanceError> {
        self.owned(state)?;
        let mut size = 0usize;
        // SAFETY: valid state and out pointer.
        let raw = unsafe {
            (self.functions.serialized_fmu_state_size)(self.component, state.raw, &mut size)
        };
        self.check("fmi2SerializedFMUstateSize", raw)?;
        let mut bytes = vec![0u8; size];
        // SAFETY: the buffer holds `size` bytes.
        let raw = unsafe {
            (self.functions.serialize_fmu_state)(
                self.component,
                state.raw,
                bytes.as_mut_ptr().cast::<fmi2Byte>(),
                size,
            )
        };
        self.check("fmi2SerializeFMUstate", raw)?;
        Ok(bytes)
    }

    pub fn deserialize_fmu_state(&mut self, bytes: &[u8]) -> Result<FmuState, InstanceError> {
        self.usable()?;
        let mut state: fmi2FMUstate = std::ptr::null_mut();
        // SAFETY: the buffer holds bytes.len() bytes; a null state asks for a new one.
        let raw = unsafe {
            (self.functions.deserialize_fmu_state)(
                self.component,
                bytes.as_ptr().cast::<fmi2Byte>(),
                bytes.len(),
                &mut state,
            )
        };
        self.check("fmi2DeSerializeFMUstate", raw)?;
        self.live_states.push(state);
        Ok(FmuState { raw: state })
    }

    fn owned(&self, state: &FmuState) -> Result<(), InstanceError> {
        self.usable()?;
        if self.live_states.contains(&state.raw) {
            Ok(())
        } else {
            Err(InstanceError::ForeignState)
        }
    }

    fn forget(&mut self, raw: fmi2FMUstate) {
        self.live_states.retain(|&s| s != raw);
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        let f = self.functions;
        // SAFETY: the component is valid until fmi2FreeInstance below; each call is allowed in
        // the current phase (FMI 2.0 §4.2.4). After fmi2Fatal nothing may be called: leak.
        unsafe {
            match self.phase {
                Phase::Fatal => return,
                Phase::Initializing | Phase::Running => {
                    let _ = (f.terminate)(self.component);
                }
                _ => {}
            }
            if self.phase != Phase::Error {
                for mut state in std::mem::take(&mut self.live_states) {
                    let _ = (f.free_fmu_state)(self.component, &mut state);
                }
            }
            (f.free_instance)(self.component);
        }
    }
}

fn same_len(function: &'static str, references: usize, values: usize) -> Result<(), InstanceError> {
    if references == values {
        Ok(())
    } else {
        Err(InstanceError::LengthMismatch {
            function,
            references,
            values,
        })
    }
}

fn c_string(s: &str) -> Result<CString, InstanceError> {
    CString::new(s).map_err(|_| InstanceError::NulInString(s.to_owned()))
}

unsafe fn text(p: *const c_char) -> String {
    if p.is_null() {
        String::new()
    } else {
        // SAFETY: caller guarantees a NUL-terminated string.
        unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
    }
}
