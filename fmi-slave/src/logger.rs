//! Logging through the importer's callback (`fmi2CallbackLogger` or `fmi3LogMessageCallback`),
//! with the categories of `fmi2SetDebugLogging`/`fmi3SetDebugLogging`. The FMI 2.0 logger is
//! variadic in C; we always call it with the format `"%s"` and the message as the one argument,
//! so no `%` in a message is ever interpreted. The FMI 3.0 one takes the message as it is.

use std::ffi::CString;

use fmi2_sys::*;

/// Names of the log categories, in the order of [`Category`] (then `logAll`). Each FMU declares
/// them in its modelDescription with its own descriptions.
pub const CATEGORY_NAMES: [&str; 6] = [
    "logEvents",
    "logStatusWarning",
    "logStatusDiscard",
    "logStatusError",
    "logStatusFatal",
    "logAll",
];

/// Message categories (bit positions follow `LOG_CATEGORIES`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Category {
    Events = 0,
    Warning = 1,
    Discard = 2,
    Error = 3,
    Fatal = 4,
}

impl Category {
    fn name(self) -> &'static str {
        CATEGORY_NAMES[self as usize]
    }

    /// The status a message of this category is logged with; `fmi2Status` and `fmi3Status`
    /// number OK, Warning, Discard, Error and Fatal alike (0 to 4).
    fn status(self) -> fmi2Status {
        match self {
            Category::Events => fmi2Status_fmi2OK,
            Category::Warning => fmi2Status_fmi2Warning,
            Category::Discard => fmi2Status_fmi2Discard,
            Category::Error => fmi2Status_fmi2Error,
            Category::Fatal => fmi2Status_fmi2Fatal,
        }
    }
}

const ALL: u32 = (1 << 5) - 1;
/// Problems are reported even with debug logging off, so that a refused call never goes silent.
const ALWAYS: u32 = (1 << Category::Warning as u32)
    | (1 << Category::Discard as u32)
    | (1 << Category::Error as u32)
    | (1 << Category::Fatal as u32);

/// The importer's callback, by standard.
#[derive(Clone, Copy)]
pub enum Callback {
    Fmi2(fmi2CallbackLogger),
    Fmi3(fmi3_sys::fmi3LogMessageCallback),
}

pub struct Logger {
    callback: Callback,
    environment: fmi2ComponentEnvironment,
    instance_name: CString,
    enabled: u32,
}

impl Logger {
    pub fn new(
        callback: Callback,
        environment: fmi2ComponentEnvironment,
        instance_name: CString,
        logging_on: bool,
    ) -> Self {
        Self {
            callback,
            environment,
            instance_name,
            enabled: if logging_on { ALL } else { 0 },
        }
    }

    /// `fmi2SetDebugLogging`: with no categories, switch all; otherwise the named ones. Returns the
    /// unknown category names, if any.
    pub fn set_debug_logging(&mut self, on: bool, categories: &[String]) -> Vec<String> {
        let mut unknown = Vec::new();
        let mut mask = 0;
        if categories.is_empty() {
            mask = ALL;
        }
        for c in categories {
            match CATEGORY_NAMES.iter().position(|name| name == c) {
                Some(5) => mask = ALL, // logAll
                Some(i) => mask |= 1 << i,
                None => unknown.push(c.clone()),
            }
        }
        if on {
            self.enabled |= mask;
        } else {
            self.enabled &= !mask;
        }
        unknown
    }

    pub fn log(&self, category: Category, message: &str) {
        let bit = 1 << category as u32;
        if (self.enabled | ALWAYS) & bit == 0 {
            return;
        }
        let message = CString::new(message.replace('\0', " ")).unwrap_or_default();
        let category_name = CString::new(category.name()).unwrap_or_default();
        match self.callback {
            // SAFETY: the importer gave us this callback at fmi2Instantiate; all strings are
            // valid NUL-terminated C strings that outlive the call; the format consumes exactly
            // one `%s`.
            Callback::Fmi2(Some(callback)) => unsafe {
                callback(
                    self.environment,
                    self.instance_name.as_ptr(),
                    category.status(),
                    category_name.as_ptr(),
                    c"%s".as_ptr(),
                    message.as_ptr(),
                );
            },
            // SAFETY: given at fmi3InstantiateCoSimulation; the strings outlive the call.
            Callback::Fmi3(Some(callback)) => unsafe {
                callback(
                    self.environment,
                    category.status(),
                    category_name.as_ptr(),
                    message.as_ptr(),
                );
            },
            Callback::Fmi2(None) | Callback::Fmi3(None) => {}
        }
    }
}
