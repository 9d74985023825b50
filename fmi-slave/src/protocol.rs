//! Co-Simulation states and statuses, and which calls each state allows (FMI 2.0.4 section
//! 4.2.4; FMI 3.0's Co-Simulation without Event Mode has the same states, its Step Mode being
//! `StepComplete` here).

/// Result of an FMI call, mirroring `fmi2Status`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    Ok,
    Discard,
    Error,
    /// Only the C ABI returns it: after a panic was caught, the instance is unusable.
    Fatal,
}

/// States of the Co-Simulation state machine (FMI 2.0's names; FMI 3.0's Step Mode is
/// `StepComplete`, and a discarded step leaves it `StepFailed`).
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

/// The standard an instance was made by (`fmi2Instantiate` or `fmi3InstantiateCoSimulation`):
/// both share the state machine above, and log lines name the functions of the instance's own.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Standard {
    Fmi2,
    Fmi3,
}

/// A call that a message refers to by name ("set it before fmi2ExitInitializationMode").
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Call {
    ExitInitializationMode,
    DoStep,
    SetReal,
    SetInteger,
}

impl Call {
    pub fn name(self, standard: Standard) -> &'static str {
        use Call::*;
        match (standard, self) {
            (Standard::Fmi2, ExitInitializationMode) => "fmi2ExitInitializationMode",
            (Standard::Fmi2, DoStep) => "fmi2DoStep",
            (Standard::Fmi2, SetReal) => "fmi2SetReal",
            (Standard::Fmi2, SetInteger) => "fmi2SetInteger",
            (Standard::Fmi3, ExitInitializationMode) => "fmi3ExitInitializationMode",
            (Standard::Fmi3, DoStep) => "fmi3DoStep",
            (Standard::Fmi3, SetReal) => "fmi3SetFloat64",
            (Standard::Fmi3, SetInteger) => "fmi3SetInt32",
        }
    }
}
