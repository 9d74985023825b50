//! `hess simulate`: fmpy's Co-Simulation loop (`fmpy.simulation.simulateCS`, FMI 2.0 branch,
//! fmpy 0.3.x) re-implemented step for step, so both produce the same table:
//!
//! 1. times: start/stop from the options, else `DefaultExperiment`, else 0 and start + 1;
//!    output interval from the option, else `DefaultExperiment.stepSize` doubled while it gives
//!    more than 1000 steps, else fmpy's `auto_interval(stop - start)`;
//! 2. `fmi2SetupExperiment(tolerance from DefaultExperiment, start, stop)`; start values that
//!    are settable in *Instantiated*; `fmi2EnterInitializationMode`; the remaining start values
//!    settable in *Initialization*; inputs at t0 (no jump rule); `fmi2ExitInitializationMode`;
//!    start values that could not be set are an error;
//! 3. record at t0; then per step: next point `t0 + (k+1)·h` (multiplied, not accumulated),
//!    pulled in to an input event before it or to the stop time (if the FMU can handle a
//!    variable step size); inputs at the *current* time with the jump rule; `fmi2DoStep`;
//!    record at the new time; k advances when the regular point was reached;
//! 4. `fmi2Terminate`.
//!
//! Deviations (documented, never silent): an fmi2Error/Fatal stops the run with the status and
//! time but returns the samples recorded so far (fmpy raises and loses them); an fmi2Discard
//! without the FMU asking to terminate stops the run too (fmpy would retry the same step).

use std::fmt::Write as _;
use std::io::Write;
use std::path::Path;

use thiserror::Error;

use super::csv_format::{push_python_float, python_bool, quoted};
use super::fmu::{Fmu, FmuError};
use super::input::{InputSchedule, InputTable, isclose};
use super::instance::{Instance, InstanceError, Value};
use super::model_description::{
    Causality, Initial, ModelDescription, ScalarVariable, ValueType, Variability,
};
use super::status::{Status, StatusKind};

#[derive(Debug, Error)]
pub enum SimulateError {
    #[error(transparent)]
    Fmu(#[from] FmuError),
    #[error(transparent)]
    Instance(#[from] InstanceError),
    #[error("start value for \"{name}\": {message}")]
    StartValue { name: String, message: String },
    #[error("The start values for the following variables could not be set: {0}")]
    StartValuesNotSet(String),
    #[error(
        "invalid experiment: start time {start}, stop time {stop}, output interval {interval} (need a positive interval)"
    )]
    Experiment {
        start: f64,
        stop: f64,
        interval: f64,
    },
    #[error("the simulation stopped at t = {time}: {source}")]
    Step {
        time: f64,
        #[source]
        source: InstanceError,
    },
    #[error(
        "the simulation stopped at t = {time}: fmi2DoStep returned fmi2Discard and the FMU did not ask to terminate"
    )]
    Discarded { time: f64 },
    #[error("cannot write {path}: {message}")]
    Write { path: String, message: String },
}

/// What the user asked for; `None` means "as fmpy decides".
#[derive(Debug, Clone, Default)]
pub struct SimulationOptions {
    pub start_time: Option<f64>,
    pub stop_time: Option<f64>,
    pub output_interval: Option<f64>,
    /// `NAME=VALUE` pairs, converted with the variable's type (as fmpy's `--start-values`).
    pub start_values: Vec<(String, String)>,
    pub input: Option<InputTable>,
    /// Variables to record; `None`: fmpy's default (all outputs, …).
    pub output_names: Option<Vec<String>>,
}

/// The experiment after applying fmpy's defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Experiment {
    pub start_time: f64,
    pub stop_time: f64,
    pub output_interval: f64,
    pub tolerance: Option<f64>,
}

/// fmpy `util.auto_interval`: a round interval giving 500–1000 (roughly) steps.
pub fn auto_interval(span: f64) -> f64 {
    let mut h = 10f64.powf(span.log10().round_ties_even() - 3.0);
    let n_samples = span / h;
    if n_samples >= 2500.0 {
        h *= 5.0;
    } else if n_samples >= 2000.0 {
        h *= 4.0;
    } else if n_samples >= 1000.0 {
        h *= 2.0;
    } else if n_samples <= 200.0 {
        h /= 5.0;
    } else if n_samples <= 250.0 {
        h /= 4.0;
    } else if n_samples <= 500.0 {
        h /= 2.0;
    }
    h
}

/// fmpy `simulate_fmu`'s choice of start, stop, interval and tolerance.
pub fn resolve_experiment(model: &ModelDescription, options: &SimulationOptions) -> Experiment {
    let default = model.default_experiment.clone().unwrap_or_default();
    let start_time = options.start_time.or(default.start_time).unwrap_or(0.0);
    let stop_time = options
        .stop_time
        .or(default.stop_time)
        .unwrap_or(start_time + 1.0);
    let output_interval = match options.output_interval {
        Some(h) => h,
        None => match default.step_size {
            Some(mut h) => {
                while (stop_time - start_time) / h > 1000.0 {
                    h *= 2.0;
                }
                h
            }
            None => auto_interval(stop_time - start_time),
        },
    };
    Experiment {
        start_time,
        stop_time,
        output_interval,
        tolerance: default.tolerance,
    }
}

/// fmpy `_get_output_variables`: the outputs; else up to 5 continuous states; else the first
/// 5 variables (fmpy's "local variables" branch never matches: it tests variability).
pub fn default_output_names(model: &ModelDescription) -> Vec<String> {
    let outputs: Vec<String> = model.outputs().map(|v| v.name.clone()).collect();
    if !outputs.is_empty() {
        return outputs;
    }
    let states: Vec<String> = model
        .model_structure
        .derivatives
        .iter()
        .filter_map(|u| model.variables[u.index - 1].derivative)
        .map(|state| model.variables[state - 1].name.clone())
        .take(5)
        .collect();
    if !states.is_empty() {
        return states;
    }
    model
        .variables
        .iter()
        .take(5)
        .map(|v| v.name.clone())
        .collect()
}

/// Recorded columns grouped by type as fmpy's `Recorder` does: Real, then Integer (with
/// Enumeration), then Boolean, each in model order; String variables are not recorded.
#[derive(Debug, Clone, Default)]
pub struct Columns {
    pub real: Vec<(String, u32)>,
    pub integer: Vec<(String, u32)>,
    pub boolean: Vec<(String, u32)>,
}

impl Columns {
    pub fn new(model: &ModelDescription, names: &[String]) -> Self {
        let mut columns = Self::default();
        for v in &model.variables {
            if v.name == "time" || !names.contains(&v.name) {
                continue;
            }
            let entry = (v.name.clone(), v.value_reference);
            match v.value_type {
                ValueType::Real => columns.real.push(entry),
                ValueType::Integer | ValueType::Enumeration => columns.integer.push(entry),
                ValueType::Boolean => columns.boolean.push(entry),
                ValueType::String => {}
            }
        }
        columns
    }

    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.real
            .iter()
            .chain(&self.integer)
            .chain(&self.boolean)
            .map(|(n, _)| n.as_str())
    }
}

/// One recorded row.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    pub time: f64,
    pub real: Vec<f64>,
    pub integer: Vec<i32>,
    pub boolean: Vec<bool>,
}

/// The table of a run, plus the error that ended it early, if any.
#[derive(Debug)]
pub struct SimulationResult {
    pub experiment: Experiment,
    pub columns: Columns,
    pub samples: Vec<Sample>,
    pub error: Option<SimulateError>,
}

impl SimulationResult {
    /// Write the table in fmpy's CSV format (`fmpy.util.write_csv`).
    pub fn write_csv(&self, out: &mut impl Write) -> std::io::Result<()> {
        let header: Vec<String> = std::iter::once("time")
            .chain(self.columns.names())
            .map(quoted)
            .collect();
        writeln!(out, "{}", header.join(","))?;
        let mut line = String::new();
        for s in &self.samples {
            line.clear();
            push_python_float(&mut line, s.time);
            for &x in &s.real {
                line.push(',');
                push_python_float(&mut line, x);
            }
            for &x in &s.integer {
                let _ = write!(line, ",{x}");
            }
            for &x in &s.boolean {
                line.push(',');
                line.push_str(python_bool(x));
            }
            line.push('\n');
            out.write_all(line.as_bytes())?;
        }
        Ok(())
    }

    pub fn write_csv_file(&self, path: &Path) -> Result<(), SimulateError> {
        let write_error = |e: std::io::Error| SimulateError::Write {
            path: path.display().to_string(),
            message: e.to_string(),
        };
        let file = std::fs::File::create(path).map_err(write_error)?;
        let mut out = std::io::BufWriter::new(file);
        self.write_csv(&mut out).map_err(write_error)?;
        out.flush().map_err(write_error)
    }
}

/// Open the FMU at `path` and simulate it.
pub fn simulate_file(
    path: &Path,
    options: &SimulationOptions,
) -> Result<SimulationResult, SimulateError> {
    let fmu = Fmu::open(path)?;
    simulate(&fmu, options)
}

/// fmpy `settable_in_instantiated`.
fn settable_in_instantiated(v: &ScalarVariable) -> bool {
    v.causality == Causality::Input
        || (v.variability != Variability::Constant
            && matches!(v.initial, Some(Initial::Approx | Initial::Exact)))
}

/// fmpy `settable_in_initialization_mode`.
fn settable_in_initialization_mode(v: &ScalarVariable) -> bool {
    v.causality == Causality::Input
        || (v.causality != Causality::Parameter && v.variability == Variability::Tunable)
        || (v.variability != Variability::Constant && v.initial == Some(Initial::Exact))
}

/// Convert `text` as fmpy does (`float()`, `int()`, "true"/"false", `str()`).
fn parse_start_value(v: &ScalarVariable, text: &str) -> Result<Value, SimulateError> {
    let error = |message: String| SimulateError::StartValue {
        name: v.name.clone(),
        message,
    };
    Ok(match v.value_type {
        ValueType::Real => Value::Real(
            text.trim()
                .parse()
                .map_err(|_| error(format!("\"{text}\" is not a number")))?,
        ),
        ValueType::Integer | ValueType::Enumeration => Value::Integer(
            text.trim()
                .parse()
                .map_err(|_| error(format!("\"{text}\" is not a 32-bit integer")))?,
        ),
        ValueType::Boolean => match text.to_lowercase().as_str() {
            "true" => Value::Boolean(true),
            "false" => Value::Boolean(false),
            _ => {
                return Err(error(format!(
                    "The start value \"{text}\" could not be converted to Boolean"
                )));
            }
        },
        ValueType::String => Value::String(text.to_owned()),
    })
}

/// fmpy `apply_start_values`: set (and remove from `pending`) those `settable` in model order.
fn apply_start_values(
    instance: &mut Instance,
    model: &ModelDescription,
    pending: &mut Vec<(String, String)>,
    settable: fn(&ScalarVariable) -> bool,
) -> Result<(), SimulateError> {
    for v in &model.variables {
        let Some(position) = pending.iter().position(|(name, _)| *name == v.name) else {
            continue;
        };
        if !settable(v) {
            continue;
        }
        let (_, text) = pending.remove(position);
        let value = parse_start_value(v, &text)?;
        instance.set_value(&v.name, &value)?;
    }
    Ok(())
}

/// Reads the recorded columns into rows, with buffers reused across samples.
struct Recorder {
    columns: Columns,
    real_vrs: Vec<u32>,
    integer_vrs: Vec<u32>,
    boolean_vrs: Vec<u32>,
    samples: Vec<Sample>,
}

impl Recorder {
    fn new(columns: Columns) -> Self {
        Self {
            real_vrs: columns.real.iter().map(|c| c.1).collect(),
            integer_vrs: columns.integer.iter().map(|c| c.1).collect(),
            boolean_vrs: columns.boolean.iter().map(|c| c.1).collect(),
            columns,
            samples: Vec::new(),
        }
    }

    fn sample(&mut self, instance: &mut Instance, time: f64) -> Result<(), InstanceError> {
        let mut s = Sample {
            time,
            real: vec![0.0; self.real_vrs.len()],
            integer: vec![0; self.integer_vrs.len()],
            boolean: vec![false; self.boolean_vrs.len()],
        };
        if !s.real.is_empty() {
            instance.get_real(&self.real_vrs, &mut s.real)?;
        }
        if !s.integer.is_empty() {
            instance.get_integer(&self.integer_vrs, &mut s.integer)?;
        }
        if !s.boolean.is_empty() {
            instance.get_boolean(&self.boolean_vrs, &mut s.boolean)?;
        }
        self.samples.push(s);
        Ok(())
    }
}

/// Simulate an opened FMU with fmpy's semantics (see the module documentation).
pub fn simulate(fmu: &Fmu, options: &SimulationOptions) -> Result<SimulationResult, SimulateError> {
    let model = fmu.model_description();
    let experiment = resolve_experiment(model, options);
    let Experiment {
        start_time,
        stop_time,
        output_interval: h,
        tolerance,
    } = experiment;
    if !(h > 0.0 && h.is_finite() && start_time.is_finite() && stop_time.is_finite()) {
        return Err(SimulateError::Experiment {
            start: start_time,
            stop: stop_time,
            interval: h,
        });
    }
    let can_vary_step = model
        .co_simulation
        .can_handle_variable_communication_step_size;

    let mut instance = fmu.instantiate(&model.co_simulation.model_identifier)?;
    let mut input = options
        .input
        .as_ref()
        .map(|table| InputSchedule::new(model, table));
    if let Some(schedule) = &input {
        for name in &schedule.missing_inputs {
            tracing::warn!("missing input for variable \"{name}\"");
        }
    }

    let mut time = start_time;
    let mut pending = options.start_values.clone();
    instance.setup_experiment(tolerance, time, Some(stop_time))?;
    apply_start_values(&mut instance, model, &mut pending, settable_in_instantiated)?;
    instance.enter_initialization_mode()?;
    apply_start_values(
        &mut instance,
        model,
        &mut pending,
        settable_in_initialization_mode,
    )?;
    if let Some(schedule) = &mut input {
        schedule.apply(&mut instance, time, false)?;
    }
    instance.exit_initialization_mode()?;
    if !pending.is_empty() {
        let names: Vec<&str> = pending.iter().map(|(n, _)| n.as_str()).collect();
        return Err(SimulateError::StartValuesNotSet(names.join(", ")));
    }

    let names = options
        .output_names
        .clone()
        .unwrap_or_else(|| default_output_names(model));
    let mut recorder = Recorder::new(Columns::new(model, &names));
    recorder.sample(&mut instance, time)?;

    let mut n_steps: u64 = 0;
    let mut error = None;
    loop {
        if time > stop_time || isclose(time, stop_time) {
            break;
        }
        let next_regular_point = start_time + (n_steps + 1) as f64 * h;
        let mut next_point = next_regular_point;
        let next_event = input.as_ref().map_or(f64::INFINITY, |s| s.next_event(time));
        if can_vary_step && next_point > next_event && !isclose(next_point, next_event) {
            next_point = next_event;
        }
        if next_point > stop_time && !isclose(next_point, stop_time) {
            if can_vary_step {
                next_point = stop_time;
            } else {
                break;
            }
        }
        let step_size = next_point - time;
        if let Some(schedule) = &mut input
            && let Err(source) = schedule.apply(&mut instance, time, true)
        {
            error = Some(SimulateError::Step { time, source });
            break;
        }
        match instance.do_step(time, step_size) {
            Ok(Status::Discard) => {
                let terminated = instance
                    .get_boolean_status(StatusKind::Terminated)
                    .unwrap_or(false);
                if terminated {
                    if let Ok(last) = instance.get_real_status(StatusKind::LastSuccessfulTime) {
                        time = last;
                        if let Err(source) = recorder.sample(&mut instance, time) {
                            error = Some(SimulateError::Step { time, source });
                        }
                    }
                } else {
                    error = Some(SimulateError::Discarded { time });
                }
                break;
            }
            Ok(_) => time = next_point,
            Err(source) => {
                error = Some(SimulateError::Step { time, source });
                break;
            }
        }
        if let Err(source) = recorder.sample(&mut instance, time) {
            error = Some(SimulateError::Step { time, source });
            break;
        }
        if isclose(time, next_regular_point) {
            n_steps += 1;
        }
    }
    if error.is_none() {
        instance.terminate()?;
    }
    Ok(SimulationResult {
        experiment,
        columns: recorder.columns,
        samples: recorder.samples,
        error,
    })
}

#[cfg(test)]
mod tests {
    use super::auto_interval;

    #[test]
    fn auto_interval_matches_fmpy() {
        // Values printed by fmpy.util.auto_interval.
        assert_eq!(auto_interval(1.0), 0.002);
        assert_eq!(auto_interval(10.0), 0.02);
        assert_eq!(auto_interval(3.0), 0.005);
    }
}
