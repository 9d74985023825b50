//! FMI 2.0 Co-Simulation states and statuses, and which calls each state allows (FMI 2.0.4,
//! section 4.2.4).

/// Result of an FMI call, mirroring `fmi2Status`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    Ok,
    Discard,
    Error,
}

/// States of the FMI 2.0 Co-Simulation state machine.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum State {
    Instantiated,
    InitializationMode,
    StepComplete,
    StepFailed,
    Terminated,
    Error,
    Fatal,
}

use State::*;

/// States in which the FMU-state functions are allowed.
pub const STATE_FUNCTIONS: &[State] = &[
    Instantiated,
    InitializationMode,
    StepComplete,
    StepFailed,
    Terminated,
    Error,
];
/// States in which the getters are allowed (not `Instantiated`).
pub const GETTERS: &[State] = &[
    InitializationMode,
    StepComplete,
    StepFailed,
    Terminated,
    Error,
];
pub const SETTERS: &[State] = &[Instantiated, InitializationMode, StepComplete];
pub const RESET_OR_FREE: &[State] = STATE_FUNCTIONS;
