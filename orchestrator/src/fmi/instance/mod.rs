//! A safe FMI 2.0 or FMI 3.0 Co-Simulation instance: one type for both versions, with the
//! version's C API behind the [`api::Api`] trait ([`fmi2`], [`fmi3`]).
//!
//! Every call returns `Ok(status)` for OK/Warning/Discard/Pending and `Err` naming the
//! function for Error/Fatal, with the FMU's recent warnings and errors attached. The instance
//! tracks the state machine: enough for both versions to clean up correctly on `Drop`
//! (terminate if stepping, free the FMU states it handed out, then free the instance; the log
//! sink, the callbacks and the library outlive that call), and for FMI 3.0 to refuse a call
//! the current state makes illegal (FMI 3.0 §4.1 state machine) with an error instead of
//! handing it to the FMU. FMI 2.0 calls are passed to the FMU as before (only calls after an
//! fmi2Fatal are refused).

mod api;
mod by_name;
mod fmi2;
mod fmi3;
mod state;
mod values;

use std::ffi::{CString, c_void};
use std::path::Path;
use std::sync::Arc;

use thiserror::Error;

pub use api::{ExperimentSetup, StepInfo};

use super::archive::ExtractedFmu;
use super::library::{Functions, Library};
use super::logger::{LogMessage, LogSink};
use super::model_description::{FmiVersion, ModelDescription, ValueType};
use super::status::Status;
use api::{Api, Called};

#[derive(Debug, Error)]
pub enum InstanceError {
    #[error("{function} returned {}{}", status_name(.function, *.status), log_suffix(.log))]
    Call {
        function: &'static str,
        status: Status,
        log: String,
    },
    #[error("{function} returned the invalid status code {raw}")]
    InvalidStatus { function: &'static str, raw: u32 },
    #[error(
        "{function} returned NULL for instance \"{instance}\" ({token} {guid}; a {token} that does not match the binary, a missing resource or a failed start-up){}",
        log_suffix(.log)
    )]
    InstantiateFailed {
        function: &'static str,
        token: &'static str,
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
    #[error("the instance is unusable after an earlier Fatal status")]
    AfterFatal,
    #[error("{function} does not exist in {version}; this FMU is {version}")]
    NotInVersion {
        function: &'static str,
        version: FmiVersion,
    },
    #[error("the FMU binary does not export {function}")]
    NotExported { function: &'static str },
    #[error(
        "{function} is not allowed now: the instance is {phase} (FMI 3.0 §4.1 state machine); the call was not made"
    )]
    IllegalCall {
        function: &'static str,
        phase: &'static str,
    },
}

/// `fmi2Error` / `fmi3Error` as the function's version spells it.
fn status_name(function: &str, status: Status) -> String {
    let name = status.as_str();
    if function.starts_with("fmi3") {
        name.replacen("fmi2", "fmi3", 1)
    } else {
        name.to_owned()
    }
}

fn log_suffix(log: &str) -> String {
    if log.is_empty() {
        String::new()
    } else {
        format!(" (FMU log: {log})")
    }
}

/// Lifecycle (FMI 2.0 §4.2.4, FMI 3.0 §4.1 without event mode).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    Instantiated,
    Initializing,
    Running,
    Terminated,
    /// An Error status: only getters, reset and freeing are allowed.
    Error,
    /// A Fatal status: no further calls, not even freeing the instance.
    Fatal,
}

impl Phase {
    fn as_str(self) -> &'static str {
        match self {
            Self::Instantiated => "instantiated (not yet initialising)",
            Self::Initializing => "in Initialization Mode",
            Self::Running => "in Step Mode",
            Self::Terminated => "terminated",
            Self::Error => "in the Error state (after an fmi3Error: only getters, reset, free)",
            Self::Fatal => "in the Fatal state",
        }
    }
}

/// Kinds of call, for the FMI 3.0 state check.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Op {
    Get,
    Set,
    EnterInit,
    ExitInit,
    DoStep,
    Terminate,
    Reset,
    Other,
}

/// May `op` be called in `phase` (FMI 3.0 §4.1, Co-Simulation without event mode)?
fn fmi3_allowed(phase: Phase, op: Op) -> bool {
    use Op::*;
    use Phase as P;
    match phase {
        P::Fatal => false,
        P::Error => matches!(op, Get | Reset),
        P::Instantiated => matches!(op, Set | EnterInit | Reset | Other),
        P::Initializing => matches!(op, Get | Set | ExitInit | Reset | Other),
        P::Running => matches!(op, Get | Set | DoStep | Terminate | Reset | Other),
        P::Terminated => matches!(op, Get | Reset | Other),
    }
}

/// An FMU state snapshot handed out by [`Instance::get_fmu_state`].
#[derive(Debug)]
pub struct FmuState {
    raw: *mut c_void,
}

/// A value for setting by name (e.g. `--start NAME=VALUE`).
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    Real(f64),
    Integer(i32),
    /// FMI 3.0 Int64 (and Enumeration).
    Int64(i64),
    Boolean(bool),
    String(String),
}

/// The version's C API of one live instance.
enum Backend {
    Fmi2(fmi2::Fmi2Api),
    Fmi3(fmi3::Fmi3Api),
}

pub struct Instance {
    backend: Backend,
    phase: Phase,
    live_states: Vec<*mut c_void>,
    /// FMI 3.0 takes the experiment with `fmi3EnterInitializationMode`: kept from
    /// [`Instance::setup_experiment`] until then.
    setup: ExperimentSetup,
    model: Arc<ModelDescription>,
    // Dropped after the instance is freed (in `Drop::drop`): sink and callbacks are referenced
    // by the FMU until then, the library holds the code, the folder the resources.
    sink: Box<LogSink>,
    _library: Arc<Library>,
    _fmu_files: Arc<ExtractedFmu>,
}

// SAFETY: FMI allows an instance to be used from any thread as long as calls are not
// concurrent; all mutating calls take `&mut self` and `Instance` is not `Sync`.
unsafe impl Send for Instance {}

impl std::fmt::Debug for Instance {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Instance")
            .field("name", &self.sink.instance_name())
            .field("fmi", &self.model.fmi)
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
    /// Instantiate as Co-Simulation (`fmi2Instantiate` / `fmi3InstantiateCoSimulation`; not
    /// visible, logging as given, FMI 3.0 without event mode or early return).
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
        let sink = Box::new(LogSink::new(instance_name, model.fmi));
        let name = c_string(instance_name)?;
        let guid = c_string(&model.guid)?;
        let backend = match *library.functions() {
            Functions::Fmi2(f) => {
                let resources = c_string(&file_uri(&files.resources_dir()))?;
                fmi2::instantiate(f, &sink, &name, &guid, &resources, logging_on).map(Backend::Fmi2)
            }
            Functions::Fmi3(f) => {
                // FMI 3.0 wants a native path with a trailing separator (as fmpy passes it).
                let mut path = files.resources_dir().into_os_string();
                path.push(std::path::MAIN_SEPARATOR_STR);
                let resources = c_string(&path.to_string_lossy())?;
                fmi3::instantiate(f, &sink, &name, &guid, &resources, logging_on).map(Backend::Fmi3)
            }
        };
        let Some(backend) = backend else {
            let (function, token) = match model.fmi {
                FmiVersion::Fmi2 => ("fmi2Instantiate", "GUID"),
                FmiVersion::Fmi3 => ("fmi3InstantiateCoSimulation", "instantiationToken"),
            };
            return Err(InstanceError::InstantiateFailed {
                function,
                token,
                instance: instance_name.to_owned(),
                guid: model.guid.clone(),
                log: sink.problems(),
            });
        };
        Ok(Self {
            backend,
            phase: Phase::Instantiated,
            live_states: Vec::new(),
            setup: ExperimentSetup::default(),
            model,
            sink,
            _library: library,
            _fmu_files: files,
        })
    }

    fn api(&self) -> &dyn Api {
        match &self.backend {
            Backend::Fmi2(a) => a,
            Backend::Fmi3(a) => a,
        }
    }

    pub fn fmi_version(&self) -> FmiVersion {
        self.model.fmi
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

    /// Map a raw status; Error/Fatal become `Err` naming the function (FMI 3.0 has no Pending).
    fn check(&mut self, call: Called) -> Result<Status, InstanceError> {
        let Called { function, raw } = call;
        let status = Status::from_raw(raw)
            .filter(|s| !(*s == Status::Pending && self.model.fmi == FmiVersion::Fmi3));
        let Some(status) = status else {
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

    /// Refuse a call after Fatal (both versions) or one the FMI 3.0 state machine forbids.
    fn allowed(&self, op: Op, function: &'static str) -> Result<(), InstanceError> {
        if self.phase == Phase::Fatal {
            return Err(InstanceError::AfterFatal);
        }
        if self.model.fmi == FmiVersion::Fmi3 && !fmi3_allowed(self.phase, op) {
            return Err(InstanceError::IllegalCall {
                function,
                phase: self.phase.as_str(),
            });
        }
        Ok(())
    }

    /// A call that exists in one version only (or is an optional FMI 3.0 export).
    fn available(
        &self,
        call: Option<Called>,
        function: &'static str,
    ) -> Result<Called, InstanceError> {
        call.ok_or(match self.model.fmi {
            FmiVersion::Fmi3 if function.starts_with("fmi3") => {
                InstanceError::NotExported { function }
            }
            version => InstanceError::NotInVersion { function, version },
        })
    }

    pub fn set_debug_logging(
        &mut self,
        on: bool,
        categories: &[&str],
    ) -> Result<Status, InstanceError> {
        self.allowed(Op::Other, "SetDebugLogging")?;
        let owned = categories
            .iter()
            .map(|c| c_string(c))
            .collect::<Result<Vec<_>, _>>()?;
        let call = self.api().set_debug_logging(on, &owned);
        self.check(call)
    }

    /// `fmi2SetupExperiment`; `None` leaves tolerance / stop time undefined. For FMI 3.0 the
    /// values are kept and handed to `fmi3EnterInitializationMode` (start time 0 and both
    /// undefined if this is not called).
    pub fn setup_experiment(
        &mut self,
        tolerance: Option<f64>,
        start_time: f64,
        stop_time: Option<f64>,
    ) -> Result<Status, InstanceError> {
        self.allowed(Op::Set, "SetupExperiment")?;
        if self.model.fmi == FmiVersion::Fmi3 && self.phase != Phase::Instantiated {
            return Err(InstanceError::IllegalCall {
                function: "setup_experiment (before fmi3EnterInitializationMode)",
                phase: self.phase.as_str(),
            });
        }
        self.setup = ExperimentSetup {
            tolerance,
            start_time,
            stop_time,
        };
        match self.api().setup_experiment(&self.setup) {
            Some(call) => self.check(call),
            None => Ok(Status::Ok),
        }
    }

    pub fn enter_initialization_mode(&mut self) -> Result<Status, InstanceError> {
        self.allowed(Op::EnterInit, "EnterInitializationMode")?;
        let call = self.api().enter_initialization_mode(&self.setup);
        let status = self.check(call)?;
        self.phase = Phase::Initializing;
        Ok(status)
    }

    pub fn exit_initialization_mode(&mut self) -> Result<Status, InstanceError> {
        self.allowed(Op::ExitInit, "ExitInitializationMode")?;
        let call = self.api().exit_initialization_mode();
        let status = self.check(call)?;
        self.phase = Phase::Running;
        Ok(status)
    }

    /// `DoStep` with `noSetFMUStatePriorToCurrentPoint = true` (as fmpy).
    pub fn do_step(&mut self, current_time: f64, step_size: f64) -> Result<Status, InstanceError> {
        self.do_step_with(current_time, step_size, true)
    }

    pub fn do_step_with(
        &mut self,
        current_time: f64,
        step_size: f64,
        no_set_fmu_state_prior: bool,
    ) -> Result<Status, InstanceError> {
        self.do_step_info(current_time, step_size, no_set_fmu_state_prior)
            .map(|(status, _)| status)
    }

    /// `DoStep` with what FMI 3.0 reports besides the status (FMI 2.0: all false, and
    /// `last_successful_time` the end of the step).
    pub fn do_step_info(
        &mut self,
        current_time: f64,
        step_size: f64,
        no_set_fmu_state_prior: bool,
    ) -> Result<(Status, StepInfo), InstanceError> {
        self.allowed(Op::DoStep, "DoStep")?;
        let mut info = StepInfo::default();
        let call = self
            .api()
            .do_step(current_time, step_size, no_set_fmu_state_prior, &mut info);
        Ok((self.check(call)?, info))
    }

    /// `fmi2CancelStep` (FMI 2.0 only).
    pub fn cancel_step(&mut self) -> Result<Status, InstanceError> {
        self.allowed(Op::Other, "fmi2CancelStep")?;
        let call = self.api().cancel_step();
        let call = self.available(call, "fmi2CancelStep")?;
        self.check(call)
    }

    pub fn terminate(&mut self) -> Result<Status, InstanceError> {
        self.allowed(Op::Terminate, "Terminate")?;
        let call = self.api().terminate();
        let status = self.check(call)?;
        self.phase = Phase::Terminated;
        Ok(status)
    }

    /// `Reset`: back to the state right after instantiation.
    pub fn reset(&mut self) -> Result<Status, InstanceError> {
        self.allowed(Op::Reset, "Reset")?;
        let call = self.api().reset();
        let status = self.check(call)?;
        self.phase = Phase::Instantiated;
        self.setup = ExperimentSetup::default();
        Ok(status)
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        // Each call is allowed in the current phase (FMI 2.0 §4.2.4, FMI 3.0 §4.1): terminate
        // while stepping (FMI 2.0 also from Initialization Mode), free the states, free the
        // instance. After a Fatal status nothing may be called: the instance is leaked.
        let terminate = match self.phase {
            Phase::Fatal => return,
            Phase::Running => true,
            Phase::Initializing => self.model.fmi == FmiVersion::Fmi2,
            _ => false,
        };
        let api = self.api();
        if terminate {
            let _ = api.terminate();
        }
        if self.phase != Phase::Error {
            for mut state in self.live_states.clone() {
                let _ = api.free_fmu_state(&mut state);
            }
        }
        // SAFETY: the last call on the instance; nothing uses it afterwards.
        unsafe { api.free_instance() };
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
