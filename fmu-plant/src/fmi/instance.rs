//! One FMU instance: the FMI 2.0 Co-Simulation state machine around a [`Plant`], in plain Rust
//! types. The C ABI in `exports.rs` converts pointers and calls these methods; nothing here
//! touches a raw pointer except the `Drop` that frees the FMU states this instance handed out.

use crate::physics::{Plant, PlantParams};

use super::variables::{self, Access, N_INPUTS, ValueReference};
use fmi2_slave::logger::{Category, Logger};

use State::*;
pub use fmi2_slave::protocol::{GETTERS, RESET_OR_FREE, SETTERS, STATE_FUNCTIONS, State, Status};

/// Everything an FMU state (`fmi2GetFMUstate`) captures.
#[derive(Debug, Clone, PartialEq)]
pub struct Core {
    pub mode: State,
    pub plant: Plant,
    pub inputs: [f64; N_INPUTS],
    pub start_time: f64,
    pub last_successful_time: f64,
    /// Set when a step was refused by the physics: the slave asks to terminate.
    pub wants_to_terminate: bool,
}

impl Core {
    pub fn new() -> Self {
        let plant =
            Plant::new(PlantParams::default(), 0.0).expect("the default parameters are valid");
        Self {
            mode: Instantiated,
            plant,
            inputs: [0.0; N_INPUTS],
            start_time: 0.0,
            last_successful_time: 0.0,
            wants_to_terminate: false,
        }
    }
}

pub struct Instance {
    pub logger: Logger,
    pub core: Core,
    /// Addresses of the `Box<Core>` FMU states handed out and not yet freed (owned here and
    /// dropped with the instance, so nothing leaks if the importer forgets fmi2FreeFMUstate).
    pub states: std::collections::HashSet<usize>,
}

impl Drop for Instance {
    fn drop(&mut self) {
        for &ptr in &self.states {
            // SAFETY: every address in `states` is a live Box<Core> made by this instance.
            drop(unsafe { Box::from_raw(ptr as *mut Core) });
        }
    }
}

impl Instance {
    pub fn new(logger: Logger) -> Self {
        Self {
            logger,
            core: Core::new(),
            states: Default::default(),
        }
    }

    /// Fail (and enter `Error`, as an `fmi2Error` return means) with a log line.
    pub fn error(&mut self, function: &str, message: impl std::fmt::Display) -> Status {
        self.logger
            .log(Category::Error, &format!("{function}: {message}"));
        if self.core.mode != Fatal {
            self.core.mode = Error;
        }
        Status::Error
    }

    pub fn event(&self, message: impl std::fmt::Display) {
        self.logger.log(Category::Events, &message.to_string());
    }

    /// Check the call sequence; an illegal call logs and returns `Some(Error)`.
    pub fn check_mode(&mut self, function: &str, allowed: &[State]) -> Option<Status> {
        if allowed.contains(&self.core.mode) {
            None
        } else {
            let mode = self.core.mode;
            Some(self.error(function, format!("illegal call in state {mode:?}")))
        }
    }

    pub fn setup_experiment(&mut self, start_time: f64) -> Status {
        const F: &str = "fmi2SetupExperiment";
        if let Some(s) = self.check_mode(F, &[Instantiated]) {
            return s;
        }
        if !start_time.is_finite() {
            return self.error(F, format!("startTime {start_time} is not finite"));
        }
        match Plant::new(*self.core.plant.params(), start_time) {
            Ok(plant) => {
                self.core.plant = plant;
                self.core.start_time = start_time;
                self.core.last_successful_time = start_time;
                self.event(format!("{F}: startTime = {start_time}"));
                Status::Ok
            }
            Err(e) => self.error(F, e),
        }
    }

    pub fn enter_initialization_mode(&mut self) -> Status {
        if let Some(s) = self.check_mode("fmi2EnterInitializationMode", &[Instantiated]) {
            return s;
        }
        self.core.mode = InitializationMode;
        self.event("fmi2EnterInitializationMode");
        Status::Ok
    }

    pub fn exit_initialization_mode(&mut self) -> Status {
        if let Some(s) = self.check_mode("fmi2ExitInitializationMode", &[InitializationMode]) {
            return s;
        }
        self.core.mode = StepComplete;
        self.event("fmi2ExitInitializationMode");
        Status::Ok
    }

    pub fn terminate(&mut self) -> Status {
        if let Some(s) = self.check_mode("fmi2Terminate", &[StepComplete, StepFailed]) {
            return s;
        }
        self.core.mode = Terminated;
        self.event("fmi2Terminate");
        Status::Ok
    }

    pub fn reset(&mut self) -> Status {
        if let Some(s) = self.check_mode("fmi2Reset", RESET_OR_FREE) {
            return s;
        }
        self.core = Core::new();
        self.event("fmi2Reset: back to Instantiated with default parameters");
        Status::Ok
    }

    /// `fmi2SetReal`: all values are checked before any is applied, so a refused call changes
    /// nothing.
    pub fn set_real(&mut self, vrs: &[ValueReference], values: &[f64]) -> Status {
        const F: &str = "fmi2SetReal";
        if let Some(s) = self.check_mode(F, SETTERS) {
            return s;
        }
        let mut params = *self.core.plant.params();
        let mut inputs = self.core.inputs;
        let mut params_changed = false;
        for (&vr, &value) in vrs.iter().zip(values) {
            let Some(var) = variables::real(vr) else {
                return self.error(F, format!("unknown Real value reference {vr}"));
            };
            if !value.is_finite() {
                return self.error(F, format!("{} = {value} is not finite", var.name));
            }
            match var.access {
                Access::RealInput(i) => inputs[i] = value,
                Access::RealParameter { set, .. } => {
                    if let Some(refused) = self.refuse_fixed_parameter(F, var.name) {
                        return refused;
                    }
                    set(&mut params, value);
                    params_changed = true;
                }
                _ => return self.error(F, format!("{} is an output and cannot be set", var.name)),
            }
        }
        if params_changed && let Err(status) = self.apply_params(F, params) {
            return status;
        }
        self.core.inputs = inputs;
        Status::Ok
    }

    pub fn set_integer(&mut self, vrs: &[ValueReference], values: &[i32]) -> Status {
        const F: &str = "fmi2SetInteger";
        if let Some(s) = self.check_mode(F, SETTERS) {
            return s;
        }
        let mut params = *self.core.plant.params();
        for (&vr, &value) in vrs.iter().zip(values) {
            let Some(var) = variables::integer(vr) else {
                return self.error(F, format!("unknown Integer value reference {vr}"));
            };
            let Access::IntegerParameter { set, .. } = var.access else {
                unreachable!("integer() returns integer parameters")
            };
            if let Some(refused) = self.refuse_fixed_parameter(F, var.name) {
                return refused;
            }
            set(&mut params, value);
        }
        if !vrs.is_empty()
            && let Err(status) = self.apply_params(F, params)
        {
            return status;
        }
        Status::Ok
    }

    /// Parameters are `variability="fixed"`: settable only until fmi2ExitInitializationMode.
    fn refuse_fixed_parameter(&mut self, function: &str, name: &str) -> Option<Status> {
        (self.core.mode == StepComplete).then(|| {
            self.error(
                function,
                format!("{name} is a fixed parameter: set it before fmi2ExitInitializationMode"),
            )
        })
    }

    /// Rebuild the plant from new parameters (before the first step, so nothing is lost).
    fn apply_params(&mut self, function: &str, params: PlantParams) -> Result<(), Status> {
        if let Some(message) = variables::out_of_range(&params) {
            return Err(self.error(function, message));
        }
        match Plant::new(params, self.core.start_time) {
            Ok(plant) => {
                self.core.plant = plant;
                Ok(())
            }
            Err(e) => Err(self.error(function, e)),
        }
    }

    pub fn get_real(&mut self, vrs: &[ValueReference], out: &mut [f64]) -> Status {
        const F: &str = "fmi2GetReal";
        if let Some(s) = self.check_mode(F, GETTERS) {
            return s;
        }
        let [i_b, i_sc] = self.core.inputs;
        let outputs = self.core.plant.outputs(i_b, i_sc);
        for (&vr, slot) in vrs.iter().zip(out.iter_mut()) {
            let Some(var) = variables::real(vr) else {
                return self.error(F, format!("unknown Real value reference {vr}"));
            };
            *slot = match var.access {
                Access::RealInput(i) => self.core.inputs[i],
                Access::RealParameter { get, .. } => get(self.core.plant.params()),
                Access::RealOutput { get, .. } => get(&outputs),
                Access::IntegerParameter { .. } => unreachable!("real() excludes integers"),
            };
        }
        Status::Ok
    }

    pub fn get_integer(&mut self, vrs: &[ValueReference], out: &mut [i32]) -> Status {
        const F: &str = "fmi2GetInteger";
        if let Some(s) = self.check_mode(F, GETTERS) {
            return s;
        }
        for (&vr, slot) in vrs.iter().zip(out.iter_mut()) {
            match variables::integer(vr).map(|v| v.access) {
                Some(Access::IntegerParameter { get, .. }) => *slot = get(self.core.plant.params()),
                _ => return self.error(F, format!("unknown Integer value reference {vr}")),
            }
        }
        Status::Ok
    }

    /// Boolean and String variables: the plant has none, so any value reference is unknown.
    pub fn no_such_variables(
        &mut self,
        function: &str,
        allowed: &[State],
        vrs: &[ValueReference],
    ) -> Status {
        if let Some(s) = self.check_mode(function, allowed) {
            return s;
        }
        match vrs.first() {
            None => Status::Ok,
            Some(vr) => self.error(
                function,
                format!("unknown value reference {vr} (this FMU has no variables of this type)"),
            ),
        }
    }

    pub fn do_step(&mut self, current: f64, h: f64) -> Status {
        const F: &str = "fmi2DoStep";
        if let Some(s) = self.check_mode(F, &[StepComplete]) {
            return s;
        }
        if !(h.is_finite() && h > 0.0) {
            return self.error(
                F,
                format!("communicationStepSize {h} must be finite and > 0"),
            );
        }
        let t = self.core.plant.time();
        if !current.is_finite() || (current - t).abs() > 1e-9 * t.abs().max(1.0) {
            return self.error(
                F,
                format!("currentCommunicationPoint {current} does not match the FMU's time {t}"),
            );
        }
        if !(current + h).is_finite() {
            // Otherwise the clock would become inf: NaN outputs (drift uses t) and no next step.
            return self.error(
                F,
                format!(
                    "a step of {h} s from t = {current} ends beyond the largest representable time"
                ),
            );
        }
        let [i_b, i_sc] = self.core.inputs;
        match self.core.plant.step(i_b, i_sc, h) {
            Ok(()) => {
                // The importer's communication points are the clock (no accumulation here).
                self.core.plant.set_time(current + h);
                self.core.last_successful_time = current + h;
                Status::Ok
            }
            Err(e) => {
                self.core.mode = StepFailed;
                self.core.wants_to_terminate = true;
                self.logger.log(
                    Category::Discard,
                    &format!("{F}: step from t = {current} by {h} s refused: {e}"),
                );
                Status::Discard
            }
        }
    }
}
