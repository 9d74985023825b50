//! One FMU instance: the FMI 2.0 Co-Simulation state machine around a [`DigitalController`], in
//! plain Rust types, as a [`Slave`]: the C ABI of `fmi-slave` converts pointers and calls
//! these methods.
//!
//! **Timing** (the controller's, not the master's): samples at `t_0 + n T_s` (`T_s` = 0.2 s for
//! MPC+ 0.5 Hz, 1 s otherwise; the grid restarts where `T_s` changes). A `fmi2DoStep` that starts
//! at a sample instant takes the inputs (the measurements of that instant) and decides a command;
//! the step that ends at the next sample instant publishes it. So the measurements of sample k
//! decide the command output over `[t_{k+1}, t_{k+2})`: a one-sample delay, the same for every
//! communication step that divides the sample times. A step that would cross a sample instant
//! is refused with `fmi2Error`.

use orchestrator::runner::digital::{
    Arm, DemandSource, DigitalConfig, DigitalController, DigitalInputs, DigitalState,
};

use super::variables::{self, Access, BoolParameter, EnumParameter, N_INPUTS, ValueReference};
use fmi_slave::logger::Category;
use fmi_slave::protocol::Call;
use fmi_slave::slave::{Protocol, Slave};

use State::*;
pub use fmi_slave::protocol::{GETTERS, SETTERS, State, Status};

/// Everything an FMU state (`fmi2GetFMUstate`) captures.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Core {
    pub mode: State,
    pub config: DigitalConfig,
    pub inputs: [f64; N_INPUTS],
    pub start_time: f64,
    pub time: f64,
    pub last_successful_time: f64,
    /// The controller's sample-to-sample state; `None` before fmi2ExitInitializationMode.
    pub unit: Option<DigitalState>,
}

impl Core {
    pub fn new() -> Self {
        Self {
            mode: Instantiated,
            config: DigitalConfig::default(),
            inputs: [0.0; N_INPUTS],
            start_time: 0.0,
            time: 0.0,
            last_successful_time: 0.0,
            unit: None,
        }
    }
}

pub struct Instance {
    pub protocol: Protocol<Core>,
    pub core: Core,
    /// The controller built from `core.config` (MPC solvers are not part of `Core`: they are
    /// rebuilt from the configuration, and their memory lives in `core.unit`).
    pub unit: Option<DigitalController>,
    /// Whether the "inputs not valid" message was logged since the inputs were last valid.
    warned_invalid: bool,
}

/// Tolerance on sample instants (s): a master that accumulates `t += h` drifts from the grid by
/// rounding (about 1e-12 s after 10^4 steps); sample times are at least 1 ms.
const TOLERANCE: f64 = 1e-7;

impl Slave for Instance {
    type Snapshot = Core;

    fn guid() -> &'static str {
        variables::guid()
    }
    /// The choices (`arm`, `demand_source`): FMI 3.0 Enumerations.
    fn is_enumeration(vr: ValueReference) -> bool {
        variables::by_vr(vr).is_some_and(|v| matches!(v.access, Access::EnumParameter(_)))
    }
    fn new(protocol: Protocol<Core>) -> Self {
        Self {
            protocol,
            core: Core::new(),
            unit: None,
            warned_invalid: false,
        }
    }
    fmi_slave::slave_accessors!(Core);
    /// The controller never asks to terminate (it commands zero current instead).
    fn wants_to_terminate(&self) -> bool {
        false
    }
    fn start_at(&mut self, start_time: f64) -> Result<(), String> {
        self.core.start_time = start_time;
        self.core.time = start_time;
        self.core.last_successful_time = start_time;
        Ok(())
    }

    /// Build the controller from the parameters (every key checked, the message names it).
    fn initialize(&mut self) -> Result<String, String> {
        let unit = DigitalController::new(self.core.config.clone(), self.core.start_time)?;
        self.core.unit = Some(unit.state());
        self.unit = Some(unit);
        let c = &self.core.config;
        Ok(format!(
            "arm {}, demand from {}, power tracking {}",
            c.arm.name(),
            c.demand_source.name(),
            if c.power_tracking { "on" } else { "off" }
        ))
    }

    fn reset_to_defaults(&mut self) {
        self.core = Core::new();
        self.unit = None;
        self.warned_invalid = false;
    }

    fn set_real(&mut self, vrs: &[ValueReference], values: &[f64]) -> Status {
        if let Some(s) = self.check_mode(SETTERS) {
            return s;
        }
        let mut inputs = self.core.inputs;
        let mut config = self.core.config.clone();
        for (&vr, &value) in vrs.iter().zip(values) {
            let Some(var) = variables::by_vr(vr) else {
                return self.error(format!("unknown value reference {vr}"));
            };
            match &var.access {
                Access::RealInput(i) => {
                    // Inputs may be anything: a non-finite one makes the next sample command
                    // zero with a warning (a master may feed garbage before it has data).
                    inputs[*i] = value;
                }
                Access::RealParameter { path, min, max } => {
                    if let Some(refused) = self.refuse_fixed_parameter(&var.name) {
                        return refused;
                    }
                    if !(value.is_finite() && *min <= value && value <= *max) {
                        return self.error(format!(
                            "{} = {value} is outside its range [{min}, {max}]",
                            var.name
                        ));
                    }
                    match Self::edit_config(&config, path, serde_json::json!(value)) {
                        Ok(c) => config = c,
                        Err(e) => return self.error(format!("{}: {e}", var.name)),
                    }
                }
                _ => {
                    return self.error(format!("{} is not a Real input or parameter", var.name));
                }
            }
        }
        self.core.inputs = inputs;
        self.core.config = config;
        Status::Ok
    }

    fn set_integer(&mut self, vrs: &[ValueReference], values: &[i32]) -> Status {
        if let Some(s) = self.check_mode(SETTERS) {
            return s;
        }
        let mut config = self.core.config.clone();
        for (&vr, &value) in vrs.iter().zip(values) {
            let Some(var) = variables::by_vr(vr) else {
                return self.error(format!("unknown value reference {vr}"));
            };
            match &var.access {
                Access::IntegerParameter { path, min, max } => {
                    if let Some(refused) = self.refuse_fixed_parameter(&var.name) {
                        return refused;
                    }
                    if !(*min <= value as i64 && value as i64 <= *max) {
                        return self.error(format!(
                            "{} = {value} is outside its range [{min}, {max}]",
                            var.name
                        ));
                    }
                    match Self::edit_config(&config, path, serde_json::json!(value)) {
                        Ok(c) => config = c,
                        Err(e) => return self.error(format!("{}: {e}", var.name)),
                    }
                }
                Access::EnumParameter(e) => {
                    if let Some(refused) = self.refuse_fixed_parameter(&var.name) {
                        return refused;
                    }
                    let ok = match e {
                        EnumParameter::Arm => Arm::from_code(value).map(|a| config.arm = a),
                        EnumParameter::DemandSource => {
                            DemandSource::from_code(value).map(|d| config.demand_source = d)
                        }
                    };
                    if ok.is_none() {
                        let n = e.items().len();
                        return self.error(format!(
                            "{} = {value} is not an item of {} (1..={n})",
                            var.name,
                            e.type_name()
                        ));
                    }
                }
                _ => {
                    return self.error(format!(
                        "{} is not an Integer or Enumeration parameter",
                        var.name
                    ));
                }
            }
        }
        self.core.config = config;
        Status::Ok
    }

    fn set_boolean(&mut self, vrs: &[ValueReference], values: &[i32]) -> Status {
        if let Some(s) = self.check_mode(SETTERS) {
            return s;
        }
        let mut config = self.core.config.clone();
        for (&vr, &value) in vrs.iter().zip(values) {
            let Some(var) = variables::by_vr(vr) else {
                return self.error(format!("unknown value reference {vr}"));
            };
            let Access::BooleanParameter(b) = &var.access else {
                return self.error(format!("{} is not a Boolean parameter", var.name));
            };
            if let Some(refused) = self.refuse_fixed_parameter(&var.name) {
                return refused;
            }
            match b {
                BoolParameter::PowerTracking => config.power_tracking = value != 0,
                BoolParameter::Key(path) => {
                    match Self::edit_config(&config, path, serde_json::json!(value != 0)) {
                        Ok(c) => config = c,
                        Err(e) => return self.error(format!("{}: {e}", var.name)),
                    }
                }
            }
        }
        self.core.config = config;
        Status::Ok
    }

    fn get_real(&mut self, vrs: &[ValueReference], out: &mut [f64]) -> Status {
        if let Some(s) = self.check_mode(GETTERS) {
            return s;
        }
        let published = self.unit.as_ref().map(|u| *u.output()).unwrap_or_default();
        let mut json = None;
        for (&vr, slot) in vrs.iter().zip(out.iter_mut()) {
            let Some(var) = variables::by_vr(vr) else {
                return self.error(format!("unknown value reference {vr}"));
            };
            *slot = match &var.access {
                Access::RealInput(i) => self.core.inputs[*i],
                Access::RealOutput(get) => get(&published),
                Access::RealParameter { path, .. } => {
                    let json =
                        json.get_or_insert_with(|| variables::config_json(&self.core.config));
                    variables::lookup(json, path).as_f64().unwrap_or(f64::NAN)
                }
                _ => return self.error(format!("{} is not a Real variable", var.name)),
            };
        }
        Status::Ok
    }

    fn get_integer(&mut self, vrs: &[ValueReference], out: &mut [i32]) -> Status {
        if let Some(s) = self.check_mode(GETTERS) {
            return s;
        }
        let published = self.unit.as_ref().map(|u| *u.output()).unwrap_or_default();
        let mut json = None;
        for (&vr, slot) in vrs.iter().zip(out.iter_mut()) {
            let Some(var) = variables::by_vr(vr) else {
                return self.error(format!("unknown value reference {vr}"));
            };
            *slot = match &var.access {
                Access::IntegerOutput(get) => get(&published),
                Access::EnumParameter(EnumParameter::Arm) => self.core.config.arm as i32,
                Access::EnumParameter(EnumParameter::DemandSource) => {
                    self.core.config.demand_source as i32
                }
                Access::IntegerParameter { path, .. } => {
                    let json =
                        json.get_or_insert_with(|| variables::config_json(&self.core.config));
                    variables::lookup(json, path).as_i64().unwrap_or(0) as i32
                }
                _ => return self.error(format!("{} is not an Integer variable", var.name)),
            };
        }
        Status::Ok
    }

    fn get_boolean(&mut self, vrs: &[ValueReference], out: &mut [i32]) -> Status {
        if let Some(s) = self.check_mode(GETTERS) {
            return s;
        }
        let json = variables::config_json(&self.core.config);
        for (&vr, slot) in vrs.iter().zip(out.iter_mut()) {
            let Some(var) = variables::by_vr(vr) else {
                return self.error(format!("unknown value reference {vr}"));
            };
            *slot = match &var.access {
                Access::BooleanParameter(BoolParameter::PowerTracking) => {
                    self.core.config.power_tracking as i32
                }
                Access::BooleanParameter(BoolParameter::Key(path)) => {
                    variables::lookup(&json, path).as_bool().unwrap_or(false) as i32
                }
                _ => return self.error(format!("{} is not a Boolean variable", var.name)),
            };
        }
        Status::Ok
    }

    fn time(&self) -> f64 {
        self.core.time
    }

    fn step(&mut self, current: f64, h: f64) -> Status {
        let inputs = self.measurements();
        let Some(unit) = self.unit.as_mut() else {
            return self.error("no controller (internal state lost)");
        };
        let mut next = unit.next_sample();
        if current > next + TOLERANCE {
            return self.error(format!("t = {current} is past the controller's sample instant {next}, which no step reached"),
            );
        }
        let mut message = None;
        if current >= next - TOLERANCE {
            // A sample instant: the inputs now are the measurements of this sample.
            message = unit.decide(&inputs);
            next = unit.next_sample();
        }
        let ts = unit.pending().sample_time;
        let end = current + h;
        if end > next + TOLERANCE {
            let (t_sample, ts) = (next, ts);
            return self.error(format!(
                    "the step [{current}, {end}] crosses the controller's sample instant {t_sample} (T_s = {ts} s): \
                     the communication step must divide the sample times (0.2 s and 1 s for the paper preset)"
                ),
            );
        }
        if end >= next - TOLERANCE {
            unit.publish();
        }
        match message {
            Some(m) => {
                if !self.warned_invalid {
                    self.log(Category::Warning, m);
                    self.warned_invalid = true;
                } else {
                    self.event(m);
                }
            }
            None => {
                if self.warned_invalid && self.unit.as_ref().is_some_and(|u| u.pending().valid) {
                    self.event(format!("inputs valid from t = {current} s"));
                    self.warned_invalid = false;
                }
            }
        }
        self.core.time = end;
        self.core.last_successful_time = end;
        Status::Ok
    }

    /// A copy of everything for `fmi2GetFMUstate`.
    fn snapshot(&self) -> Core {
        let mut core = self.core.clone();
        core.unit = self.unit.as_ref().map(|u| u.state());
        core
    }

    /// `fmi2SetFMUstate` / deserialization: rebuild the controller if the configuration differs,
    /// then restore its state. Refused (nothing changes) when the state does not fit.
    fn restore(&mut self, core: &Core) -> Result<(), String> {
        let unit = match &core.unit {
            None => None,
            Some(state) => {
                let reuse = self
                    .unit
                    .as_ref()
                    .is_some_and(|u| u.config() == &core.config);
                let mut unit = if reuse {
                    self.unit.take().expect("checked above")
                } else {
                    DigitalController::new(core.config.clone(), core.start_time)?
                };
                if let Err(e) = unit.restore(state) {
                    if reuse {
                        self.unit = Some(unit);
                    }
                    return Err(e);
                }
                Some(unit)
            }
        };
        self.unit = unit;
        self.core = core.clone();
        Ok(())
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

    /// Apply `edit` to the JSON form of the configuration and read it back; a value the
    /// configuration refuses leaves everything unchanged.
    fn edit_config(
        config: &DigitalConfig,
        path: &[String],
        value: serde_json::Value,
    ) -> Result<DigitalConfig, String> {
        let mut json = variables::config_json(config);
        let mut slot = &mut json;
        for k in path {
            slot = &mut slot[k.as_str()];
        }
        *slot = value;
        serde_json::from_value(json).map_err(|e| e.to_string())
    }

    fn measurements(&self) -> DigitalInputs {
        let u = &self.core.inputs;
        DigitalInputs {
            p_demand_kw: u[variables::P_DEMAND],
            soc_b: u[variables::SOC_B],
            v_sc: u[variables::V_SC],
            i_cell: u[variables::I_CELL],
            v_cell: u[variables::V_CELL],
            v_b: u[variables::V_B],
        }
    }
}
