//! The FMU loggers, forwarded to `tracing`, with the most recent messages of each instance kept
//! for error reports. FMI 2.0's logger is variadic: `logger.c` formats the message and calls
//! [`hess_fmi2_log_forward`]. FMI 3.0's `fmi3LogMessageCallback` is not, so
//! [`log_message_fmi3`] is a plain Rust `extern "C"` function.
//!
//! No global state: the FMU passes `componentEnvironment` back on every call, and the importer
//! sets it to the instance's [`LogSink`] (boxed, so its address is stable for the instance's life).

use std::collections::VecDeque;
use std::ffi::{CStr, c_char, c_void};
use std::sync::Mutex;

use fmi2_sys::{fmi2CallbackFunctions, fmi2ComponentEnvironment, fmi2Status, fmi2String};
use fmi3_sys::{fmi3InstanceEnvironment, fmi3Status, fmi3String};

use super::model_description::FmiVersion;
use super::status::Status;

/// How many messages an instance keeps (a chatty FMU must not grow memory without bound).
const KEPT_MESSAGES: usize = 200;

unsafe extern "C" {
    fn hess_fmi2_logger(
        env: fmi2ComponentEnvironment,
        instance_name: fmi2String,
        status: fmi2Status,
        category: fmi2String,
        message: fmi2String,
        ...
    );
    fn hess_fmi2_allocate_memory(nobj: usize, size: usize) -> *mut c_void;
    fn hess_fmi2_free_memory(obj: *mut c_void);
}

/// One message the FMU logged.
#[derive(Debug, Clone, PartialEq)]
pub struct LogMessage {
    pub status: Status,
    pub category: String,
    pub message: String,
}

/// Per-instance receiver of the FMU's log messages.
#[derive(Debug)]
pub struct LogSink {
    instance_name: String,
    /// Status names in reports: `fmi2Error` or `fmi3Error`.
    fmi3: bool,
    messages: Mutex<VecDeque<LogMessage>>,
}

impl LogSink {
    pub fn new(instance_name: &str, fmi: FmiVersion) -> Self {
        Self {
            instance_name: instance_name.to_owned(),
            fmi3: fmi == FmiVersion::Fmi3,
            messages: Mutex::new(VecDeque::new()),
        }
    }

    fn push(&self, message: LogMessage) {
        // A poisoned lock only means another thread panicked mid-push; the queue is still usable.
        let mut messages = self.messages.lock().unwrap_or_else(|e| e.into_inner());
        if messages.len() == KEPT_MESSAGES {
            messages.pop_front();
        }
        messages.push_back(message);
    }

    /// The kept messages, oldest first.
    pub fn instance_name(&self) -> &str {
        &self.instance_name
    }

    pub fn messages(&self) -> Vec<LogMessage> {
        let messages = self.messages.lock().unwrap_or_else(|e| e.into_inner());
        messages.iter().cloned().collect()
    }

    /// Warnings and errors logged so far, one per line, for appending to an error message.
    pub fn problems(&self) -> String {
        self.messages()
            .iter()
            .filter(|m| m.status != Status::Ok)
            .map(|m| {
                let status = m.status.as_str();
                let status = if self.fmi3 {
                    status.replacen("fmi2", "fmi3", 1)
                } else {
                    status.to_owned()
                };
                format!("[{status} {}] {}", m.category, m.message)
            })
            .collect::<Vec<_>>()
            .join("; ")
    }

    /// This sink as the instance environment FMI 3.0 hands back to [`log_message_fmi3`]. The
    /// sink must stay at this address (boxed) until after `fmi3FreeInstance`.
    pub fn environment(&self) -> *mut c_void {
        (self as *const Self).cast_mut().cast()
    }

    /// The callback struct to hand to `fmi2Instantiate`, pointing back at this sink. The sink
    /// must stay at this address (boxed) until after `fmi2FreeInstance`.
    pub fn callbacks(&self) -> fmi2CallbackFunctions {
        fmi2CallbackFunctions {
            logger: Some(hess_fmi2_logger),
            allocateMemory: Some(hess_fmi2_allocate_memory),
            freeMemory: Some(hess_fmi2_free_memory),
            stepFinished: None,
            componentEnvironment: (self as *const Self).cast_mut().cast(),
        }
    }
}

/// Text of a possibly-null C string.
unsafe fn text(s: *const c_char) -> String {
    if s.is_null() {
        String::new()
    } else {
        // SAFETY: the FMU passes NUL-terminated strings (FMI 2.0 §2.1.5); checked non-null.
        unsafe { CStr::from_ptr(s) }.to_string_lossy().into_owned()
    }
}

/// Called by `logger.c` with the formatted message. Never unwinds into C.
///
/// # Safety
/// The string arguments are null or NUL-terminated; `env` is null or points at a live
/// [`LogSink`] (the importer sets it so in the callbacks of every instance).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn hess_fmi2_log_forward(
    env: fmi2ComponentEnvironment,
    instance_name: fmi2String,
    status: fmi2Status,
    category: fmi2String,
    message: fmi2String,
) {
    let _ = std::panic::catch_unwind(|| {
        // SAFETY: pointers come from the FMU per the logger's contract; `text` checks for null.
        let (instance, category, message) =
            unsafe { (text(instance_name), text(category), text(message)) };
        // SAFETY: as this function's contract.
        unsafe { forward(env, instance, status, category, message) };
    });
}

/// The FMI 3.0 logger (`fmi3LogMessageCallback`); the instance name is the sink's. Never
/// unwinds into C.
///
/// # Safety
/// As [`hess_fmi2_log_forward`]: strings null or NUL-terminated, `env` null or a live sink.
pub unsafe extern "C" fn log_message_fmi3(
    env: fmi3InstanceEnvironment,
    status: fmi3Status,
    category: fmi3String,
    message: fmi3String,
) {
    let _ = std::panic::catch_unwind(|| {
        // SAFETY: pointers come from the FMU per the logger's contract; `text` checks for null.
        let (category, message) = unsafe { (text(category), text(message)) };
        let instance = if env.is_null() {
            String::new()
        } else {
            // SAFETY: the importer sets the environment to a LogSink that outlives the instance.
            unsafe { &*(env as *const LogSink) }
                .instance_name()
                .to_owned()
        };
        // FMI 3.0 has no Pending (5): out of range like any other bad code.
        let status = if status <= 4 { status } else { u32::MAX };
        // SAFETY: as this function's contract.
        unsafe { forward(env, instance, status, category, message) };
    });
}

/// Emit a `tracing` event and keep the message in the sink `env` points at (if not null).
///
/// # Safety
/// `env` is null or points at a live [`LogSink`].
unsafe fn forward(
    env: *mut c_void,
    instance: String,
    status: u32,
    category: String,
    message: String,
) {
    let status = Status::from_raw(status).unwrap_or(Status::Error);
    // SAFETY: the importer sets the environment to a LogSink that outlives the instance (it
    // is freed after the instance). Only `&self` methods are used.
    let sink = (!env.is_null()).then(|| unsafe { &*(env as *const LogSink) });
    let label = match sink {
        Some(sink) if sink.fmi3 => status.as_str().replacen("fmi2", "fmi3", 1),
        _ => status.as_str().to_owned(),
    };
    match status {
        Status::Ok | Status::Pending => {
            tracing::debug!(target: "fmu", instance, category, "{message}")
        }
        Status::Warning | Status::Discard => {
            tracing::warn!(target: "fmu", instance, category, status = %label, "{message}")
        }
        Status::Error | Status::Fatal => {
            tracing::error!(target: "fmu", instance, category, status = %label, "{message}")
        }
    }
    if let Some(sink) = sink {
        sink.push(LogMessage {
            status,
            category,
            message,
        });
    }
}
