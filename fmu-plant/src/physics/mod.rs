//! Plant physics (paper eqs. 1–4), free of FFI: the FMI layer in `crate::fmi` wraps it.
//!
//! Sign convention: positive current discharges. Every step is integrated exactly under a
//! zero-order hold of the currents, so one step of length `h` equals `n` steps of `h / n`.

mod ecm;
mod noise;
mod ocv;
mod plant;
mod sc;

#[cfg(test)]
mod tests;

pub use ecm::{EcmEnergy, EcmParams, EcmState};
pub use noise::NoiseRng;
pub use ocv::OcvCurve;
pub use plant::{EnergyMeters, Plant, PlantOutputs, PlantParams};
pub use sc::{ScEnergy, ScParams};

/// Why the physics refused a parameter, an input or a step. Nothing changes when it does.
#[derive(Debug, Clone, PartialEq)]
pub enum PhysicsError {
    Parameter {
        name: &'static str,
        value: f64,
        rule: &'static str,
    },
    Input {
        name: &'static str,
        value: f64,
    },
    StepSize {
        h: f64,
    },
    /// The step would take a battery SoC (`which`: `soc_b` or `soc_cell`) out of (0, 1).
    SocOutOfRange {
        which: &'static str,
        soc: f64,
    },
    /// The step would take the SC SoC out of [0, 1].
    ScSocOutOfRange {
        soc: f64,
    },
}

impl PhysicsError {
    pub(crate) fn named(self, which: &'static str) -> Self {
        match self {
            PhysicsError::SocOutOfRange { soc, .. } => PhysicsError::SocOutOfRange { which, soc },
            other => other,
        }
    }
}

impl std::fmt::Display for PhysicsError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PhysicsError::Parameter { name, value, rule } => {
                write!(f, "parameter {name} = {value} is invalid: must be {rule}")
            }
            PhysicsError::Input { name, value } => {
                write!(f, "input {name} = {value} is not finite")
            }
            PhysicsError::StepSize { h } => {
                write!(f, "communication step size {h} must be finite and > 0")
            }
            PhysicsError::SocOutOfRange { which, soc } => {
                write!(f, "the step would take {which} to {soc}, outside (0, 1)")
            }
            PhysicsError::ScSocOutOfRange { soc } => {
                write!(f, "the step would take soc_sc to {soc}, outside [0, 1]")
            }
        }
    }
}

impl std::error::Error for PhysicsError {}
