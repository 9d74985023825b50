//! `fmi2Status` as a Rust enum.

use std::fmt;

use fmi2_sys::*;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Status {
    Ok,
    Warning,
    Discard,
    Error,
    Fatal,
    Pending,
}

impl Status {
    /// `None` for a value outside the standard's enum (a broken FMU).
    // The bindgen constant names are the header's, not Rust style.
    #[allow(non_upper_case_globals)]
    pub fn from_raw(raw: fmi2Status) -> Option<Self> {
        Some(match raw {
            fmi2Status_fmi2OK => Self::Ok,
            fmi2Status_fmi2Warning => Self::Warning,
            fmi2Status_fmi2Discard => Self::Discard,
            fmi2Status_fmi2Error => Self::Error,
            fmi2Status_fmi2Fatal => Self::Fatal,
            fmi2Status_fmi2Pending => Self::Pending,
            _ => return None,
        })
    }

    pub fn as_str(self) -> &'static str {
        match self {
            Self::Ok => "fmi2OK",
            Self::Warning => "fmi2Warning",
            Self::Discard => "fmi2Discard",
            Self::Error => "fmi2Error",
            Self::Fatal => "fmi2Fatal",
            Self::Pending => "fmi2Pending",
        }
    }
}

impl fmt::Display for Status {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// `fmi2StatusKind` for `fmi2Get*Status`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StatusKind {
    DoStepStatus,
    PendingStatus,
    LastSuccessfulTime,
    Terminated,
}

impl StatusKind {
    pub(crate) fn raw(self) -> fmi2StatusKind {
        match self {
            Self::DoStepStatus => fmi2StatusKind_fmi2DoStepStatus,
            Self::PendingStatus => fmi2StatusKind_fmi2PendingStatus,
            Self::LastSuccessfulTime => fmi2StatusKind_fmi2LastSuccessfulTime,
            Self::Terminated => fmi2StatusKind_fmi2Terminated,
        }
    }
}
