//! One FMU instance: the FMI 2.0 Co-Simulation state machine around a [`Plant`], in plain Rust
//! types, as a [`Slave`]: the C ABI of `fmi-slave` converts pointers and calls these methods;
//! nothing here touches a raw pointer.

use crate::physics::{Plant, PlantParams};

use super::variables::{self, Access, N_INPUTS, ValueReference};
use fmi_slave::logger::Category;
use fmi_slave::protocol::Call;
use fmi_slave::slave::{Protocol, Slave};

use State::*;
pub use fmi_slave::protocol::{GETTERS, SETTERS, State, Status};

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
    pub protocol: Protocol<Core>,
    pub core: Core,
}

impl Slave for Instance {
    type Snapshot = Core;

    fn guid() -> &'static str {
        variables::guid()
    }
    fn new(protocol: Protocol<Core>) -> Self {
        Self {
            protocol,
            core: Core::new(),
        }
    }
    fmi_slave::slave_accessors!(Core);
    fn wants_to_terminate(&self) -> bool {
        self.core.wants_to_terminate
    }
    fn snapshot(&self) -> Core {
        self.core.clone()
    }
    fn restore(&mut self, snapshot: &Core) -> Result<(), String> {
        self.core = snapshot.clone();
        Ok(())
    }
    fn start_at(&mut self, start_time: f64) -> Result<(), String> {
        self.core.plant =
            Plant::new(*self.core.plant.params(), start_time).map_err(|e| e.to_string())?;
        self.core.start_time = start_time;
        self.core.last_successful_time = start_time;
        Ok(())
    }

    fn reset_to_defaults(&mut self) {
        self.core = Core::new();
    }

    /// `fmi2SetReal`: all values are checked before any is applied, so a refused call changes
    /// nothing.
    fn set_real(&mut self, vrs: &[ValueReference], values: &[f64]) -> Status {
        if let Some(s) = self.check_mode(SETTERS) {
            return s;
        }
        let mut params = *self.core.plant.params();
        let mut inputs = self.core.inputs;
        let mut params_changed = false;
        for (&vr, &value) in vrs.iter().zip(values) {
            let Some(var) = variables::real(vr) else {
                return self.error(format!("unknown Real value reference {vr}"));
            };
            if !value.is_finite() {
                return self.error(format!("{} = {value} is not finite", var.name));
            }
            match var.access {
                Access::RealInput(i) => inputs[i] = value,
                Access::RealParameter { set, .. } => {
                    if let Some(refused) = self.refuse_fixed_parameter(var.name) {
                        return refused;
                    }
                    set(&mut params, value);
                    params_changed = true;
                }
                _ => return self.error(format!("{} is an output and cannot be set", var.name)),
            }
        }
        if params_changed && let Err(status) = self.apply_params(params) {
            return status;
        }
        self.core.inputs = inputs;
        Status::Ok
    }

    fn set_integer(&mut self, vrs: &[ValueReference], values: &[i32]) -> Status {
        if let Some(s) = self.check_mode(SETTERS) {
            return s;
        }
        let mut params = *self.core.plant.params();
        for (&vr, &value) in vrs.iter().zip(values) {
            let Some(var) = variables::integer(vr) else {
                return self.error(format!("unknown Integer value reference {vr}"));
            };
            let Access::IntegerParameter { set, .. } = var.access else {
                unreachable!("integer() returns integer parameters")
            };
            if let Some(refused) = self.refuse_fixed_parameter(var.name) {
                return refused;
            }
            set(&mut params, value);
        }
        if !vrs.is_empty()
            && let Err(status) = self.apply_params(params)
        {
            return status;
        }
        Status::Ok
    }

    fn get_real(&mut self, vrs: &[ValueReference], out: &mut [f64]) -> Status {
        if let Some(s) = self.check_mode(GETTERS) {
            return s;
        }
        let [i_b, i_sc] = self.core.inputs;
        let outputs = self.core.plant.outputs(i_b, i_sc);
        for (&vr, slot) in vrs.iter().zip(out.iter_mut()) {
            let Some(var) = variables::real(vr) else {
                return self.error(format!("unknown Real value reference {vr}"));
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

    fn get_integer(&mut self, vrs: &[ValueReference], out: &mut [i32]) -> Status {
        if let Some(s) = self.check_mode(GETTERS) {
            return s;
        }
        for (&vr, slot) in vrs.iter().zip(out.iter_mut()) {
            match variables::integer(vr).map(|v| v.access) {
                Some(Access::IntegerParameter { get, .. }) => *slot = get(self.core.plant.params()),
                _ => return self.error(format!("unknown Integer value reference {vr}")),
            }
        }
        Status::Ok
    }

    fn time(&self) -> f64 {
        self.core.plant.time()
    }

    fn step(&mut self, current: f64, h: f64) -> Status {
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
                self.log(
                    Category::Discard,
                    format!("step from t = {current} by {h} s refused: {e}"),
                );
                Status::Discard
            }
        }
    }
}

impl Instance {
    /// Parameters are `variability="fixed"`: settable only until initialization mode is left.
    fn refuse_fixed_parameter(&mut self, name: &str) -> Option<Status> {
        (self.core.mode == StepComplete).then(|| {
            let exit = self.call_name(Call::ExitInitializationMode);
            self.error(format!("{name} is a fixed parameter: set it before {exit}"))
        })
    }

    /// Rebuild the plant from new parameters (before the first step, so nothing is lost).
    fn apply_params(&mut self, params: PlantParams) -> Result<(), Status> {
        if let Some(message) = variables::out_of_range(&params) {
            return Err(self.error(message));
        }
        match Plant::new(params, self.core.start_time) {
            Ok(plant) => {
                self.core.plant = plant;
                Ok(())
            }
            Err(e) => Err(self.error(e)),
        }
    }
}
