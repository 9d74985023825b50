//! `hess simulate`: fmpy's Co-Simulation loop (`fmpy.simulation.simulateCS`, FMI 2.0 and FMI 3.0
//! branches, fmpy 0.3.32) re-implemented step for step, so both produce the same table:
//!
//! 1. times: start/stop from the options, else `DefaultExperiment`, else 0 and start + 1;
//!    output interval from the option, else `CoSimulation.fixedInternalStepSize` (FMI 3.0) or
//!    `DefaultExperiment.stepSize`, doubled while it gives more than 1000 steps, else fmpy's
//!    `auto_interval(stop - start)`;
//! 2. FMI 2.0: `fmi2SetupExperiment(tolerance from DefaultExperiment, start, stop)`; start
//!    values that are settable in *Instantiated*; `fmi2EnterInitializationMode`. FMI 3.0: the
//!    start values settable in *Instantiated*, then `fmi3EnterInitializationMode(tolerance,
//!    start, stop)`. Both: the remaining start values settable in *Initialization*; inputs at
//!    t0 (no jump rule); `ExitInitializationMode`; start values that could not be set are an
//!    error;
//! 3. record at t0; then per step: next point `t0 + (k+1)·h` (multiplied, not accumulated),
//!    pulled in to an input event before it or to the stop time (if the FMU can handle a
//!    variable step size); inputs at the *current* time with the jump rule; `DoStep`; record
//!    at the new time (FMI 3.0: then stop if the FMU asked to terminate); k advances when the
//!    regular point was reached;
//! 4. `Terminate`.
//!
//! Recorded columns are grouped by C type as fmpy's `Recorder` does (FMI 3.0: Float64, Int32,
//! Int64 with Enumeration, Boolean); arrays of one element are written as fmpy writes arrays
//! (`'{:.16g}'`).
//!
//! Deviations (documented, never silent): an Error/Fatal stops the run with the status and
//! time but returns the samples recorded so far (fmpy raises and loses them); a Discard
//! without the FMU asking to terminate stops the run too (fmpy 2.0 would retry the same step,
//! fmpy 3.0 raises); a Discard with it records the last successful time and ends the run in
//! both versions (fmpy 3.0 raises there too). Types fmpy records but this importer does not read (Float32, Int8, …)
//! are refused with an error naming the variable.

use std::fmt::Write as _;
use std::io::Write;
use std::path::Path;

use thiserror::Error;

use super::csv_format::{push_g16, push_python_float, python_bool, quoted};
use super::fmu::{Fmu, FmuError};
use super::input::{InputSchedule, InputTable, isclose};
use super::instance::{Instance, InstanceError, Value};
use super::model_description::{
    Causality, FmiVersion, Initial, ModelDescription, ScalarVariable, Storage, Variability,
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
        "the simulation stopped at t = {time}: DoStep returned Discard and the FMU did not ask to terminate"
    )]
    Discarded { time: f64 },
    #[error("cannot write {path}: {message}")]
    Write { path: String, message: String },
    #[error(
        "variable \"{name}\" is {value_type}, which this importer does not read or write (FMI 3.0: Float64, Int32, Int64, Boolean, String, Enumeration)"
    )]
    UnsupportedType { name: String, value_type: String },
    #[error(
        "the simulation stopped at t = {time}: fmi3DoStep returned early, which the importer does not allow (earlyReturnAllowed = false)"
    )]
    EarlyReturn { time: f64 },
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
    // fmpy prefers the FMU's fixed internal step (FMI 3.0 only) to the default experiment's.
    let default_step = model
        .co_simulation
        .fixed_internal_step_size
        .or(default.step_size);
    let output_interval = match options.output_interval {
        Some(h) => h,
        None => match default_step {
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

/// One recorded variable.
#[derive(Debug, Clone, PartialEq)]
pub struct Column {
    pub name: String,
    pub value_reference: u32,
    /// An FMI 3.0 array (of one element): fmpy writes it as `'{:.16g}'`, not `str()`.
    pub array: bool,
}

/// Recorded columns grouped by type as fmpy's `Recorder` does: Real/Float64, then
/// Integer/Int32 (with FMI 2.0 Enumeration), then Int64 (with FMI 3.0 Enumeration), then
/// Boolean, each in model order; String variables are not recorded.
#[derive(Debug, Clone, Default)]
pub struct Columns {
    pub real: Vec<Column>,
    pub integer: Vec<Column>,
    pub int64: Vec<Column>,
    pub boolean: Vec<Column>,
}

impl Columns {
    pub fn new(model: &ModelDescription, names: &[String]) -> Result<Self, SimulateError> {
        let mut columns = Self::default();
        for v in &model.variables {
            if v.name == "time" || !names.contains(&v.name) {
                continue;
            }
            let column = Column {
                name: v.name.clone(),
                value_reference: v.value_reference,
                array: !v.dimensions.is_empty(),
            };
            match model.storage(v) {
                Storage::Float64 => columns.real.push(column),
                Storage::Int32 => columns.integer.push(column),
                Storage::Int64 => columns.int64.push(column),
                Storage::Boolean => columns.boolean.push(column),
                Storage::String => {}
                Storage::Unsupported => return Err(unsupported(v)),
            }
        }
        Ok(columns)
    }

    fn all(&self) -> impl Iterator<Item = &Column> {
        self.real
            .iter()
            .chain(&self.integer)
            .chain(&self.int64)
            .chain(&self.boolean)
    }

    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.all().map(|c| c.name.as_str())
    }
}

fn unsupported(v: &ScalarVariable) -> SimulateError {
    SimulateError::UnsupportedType {
        name: v.name.clone(),
        value_type: v.value_type.to_string(),
    }
}

/// One recorded row.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    pub time: f64,
    pub real: Vec<f64>,
    pub integer: Vec<i32>,
    pub int64: Vec<i64>,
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
        let c = &self.columns;
        let mut line = String::new();
        for s in &self.samples {
            line.clear();
            push_python_float(&mut line, s.time);
            for (&x, column) in s.real.iter().zip(&c.real) {
                line.push(',');
                if column.array {
                    push_g16(&mut line, x);
                } else {
                    push_python_float(&mut line, x);
                }
            }
            // `'{:.16g}'` of an integer is its decimal text, as `str()`.
            for &x in &s.integer {
                let _ = write!(line, ",{x}");
            }
            for &x in &s.int64 {
                let _ = write!(line, ",{x}");
            }
            for (&x, column) in s.boolean.iter().zip(&c.boolean) {
                line.push(',');
                // `'{:.16g}'` of a NumPy bool is 1 or 0.
                line.push_str(match (column.array, x) {
                    (true, true) => "1",
                    (true, false) => "0",
                    (false, x) => python_bool(x),
                });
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

/// Convert `text` as fmpy does (`float()`, `int()`, "true"/"false", `str()`); an array (of
/// one element) takes a whitespace-separated list with exactly that many items.
fn parse_start_value(
    model: &ModelDescription,
    v: &ScalarVariable,
    text: &str,
) -> Result<Value, SimulateError> {
    let error = |message: String| SimulateError::StartValue {
        name: v.name.clone(),
        message,
    };
    let storage = model.storage(v);
    let text = if v.dimensions.is_empty() || storage == Storage::String {
        text
    } else {
        let items: Vec<&str> = text.split_whitespace().collect();
        if items.len() != 1 {
            return Err(error(format!(
                "The start value for variable \"{}\" must have 1 elements but has {}.",
                v.name,
                items.len()
            )));
        }
        items[0]
    };
    Ok(match storage {
        Storage::Float64 => Value::Real(
            text.trim()
                .parse()
                .map_err(|_| error(format!("\"{text}\" is not a number")))?,
        ),
        Storage::Int32 => Value::Integer(
            text.trim()
                .parse()
                .map_err(|_| error(format!("\"{text}\" is not a 32-bit integer")))?,
        ),
        Storage::Int64 => Value::Int64(
            text.trim()
                .parse()
                .map_err(|_| error(format!("\"{text}\" is not a 64-bit integer")))?,
        ),
        Storage::Boolean => match text.to_lowercase().as_str() {
            "true" => Value::Boolean(true),
            "false" => Value::Boolean(false),
            _ => {
                return Err(error(format!(
                    "The start value \"{text}\" could not be converted to Boolean"
                )));
            }
        },
        Storage::String => Value::String(text.to_owned()),
        Storage::Unsupported => return Err(unsupported(v)),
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
        let value = parse_start_value(model, v, &text)?;
        instance.set_value(&v.name, &value)?;
    }
    Ok(())
}

/// Reads the recorded columns into rows, with buffers reused across samples.
struct Recorder {
    columns: Columns,
    real_vrs: Vec<u32>,
    integer_vrs: Vec<u32>,
    int64_vrs: Vec<u32>,
    boolean_vrs: Vec<u32>,
    samples: Vec<Sample>,
}

impl Recorder {
    fn new(columns: Columns) -> Self {
        let vrs = |list: &[Column]| list.iter().map(|c| c.value_reference).collect();
        Self {
            real_vrs: vrs(&columns.real),
            integer_vrs: vrs(&columns.integer),
            int64_vrs: vrs(&columns.int64),
            boolean_vrs: vrs(&columns.boolean),
            columns,
            samples: Vec::new(),
        }
    }

    fn sample(&mut self, instance: &mut Instance, time: f64) -> Result<(), InstanceError> {
        let mut s = Sample {
            time,
            real: vec![0.0; self.real_vrs.len()],
            integer: vec![0; self.integer_vrs.len()],
            int64: vec![0; self.int64_vrs.len()],
            boolean: vec![false; self.boolean_vrs.len()],
        };
        if !s.real.is_empty() {
            instance.get_real(&self.real_vrs, &mut s.real)?;
        }
        if !s.integer.is_empty() {
            instance.get_integer(&self.integer_vrs, &mut s.integer)?;
        }
        if !s.int64.is_empty() {
            instance.get_int64(&self.int64_vrs, &mut s.int64)?;
        }
        if !s.boolean.is_empty() {
            instance.get_boolean(&self.boolean_vrs, &mut s.boolean)?;
        }
        self.samples.push(s);
        Ok(())
    }
}

/// What one communication step ended with.
enum StepEnd {
    /// Go on from this time.
    Continue(f64),
    /// Stop: the FMU asked to terminate (FMI 3.0, after recording), or a Discard ended the
    /// run after recording the last successful time (FMI 2.0).
    Terminated,
    Failed(SimulateError),
}

/// FMI 2.0: `fmi2DoStep`; an fmi2Discard with `fmi2Terminated` records the last successful
/// time and stops, as fmpy does.
fn step_fmi2(
    instance: &mut Instance,
    recorder: &mut Recorder,
    time: f64,
    next_point: f64,
) -> StepEnd {
    match instance.do_step(time, next_point - time) {
        Ok(Status::Discard) => {
            let terminated = instance
                .get_boolean_status(StatusKind::Terminated)
                .unwrap_or(false);
            if !terminated {
                return StepEnd::Failed(SimulateError::Discarded { time });
            }
            if let Ok(last) = instance.get_real_status(StatusKind::LastSuccessfulTime)
                && let Err(source) = recorder.sample(instance, last)
            {
                return StepEnd::Failed(SimulateError::Step { time: last, source });
            }
            StepEnd::Terminated
        }
        Ok(_) => StepEnd::Continue(next_point),
        Err(source) => StepEnd::Failed(SimulateError::Step { time, source }),
    }
}

/// FMI 3.0: `fmi3DoStep` (no event mode, early return not allowed, as fmpy's defaults). A
/// Discard with `terminateSimulation` records the last successful time and stops, as for
/// FMI 2.0 (fmpy 0.3.32 raises instead).
fn step_fmi3(
    instance: &mut Instance,
    recorder: &mut Recorder,
    time: f64,
    next_point: f64,
) -> (StepEnd, bool) {
    match instance.do_step_info(time, next_point - time, true) {
        Ok((Status::Discard, info)) if info.terminate_simulation => {
            let last = info.last_successful_time;
            match recorder.sample(instance, last) {
                Ok(()) => (StepEnd::Terminated, true),
                Err(source) => (
                    StepEnd::Failed(SimulateError::Step { time: last, source }),
                    true,
                ),
            }
        }
        Ok((Status::Discard, _)) => (StepEnd::Failed(SimulateError::Discarded { time }), false),
        Ok((_, info)) if info.early_return => {
            (StepEnd::Failed(SimulateError::EarlyReturn { time }), false)
        }
        // Record at the new time first, then stop if the FMU asked to terminate.
        Ok((_, info)) => (StepEnd::Continue(next_point), info.terminate_simulation),
        Err(source) => (StepEnd::Failed(SimulateError::Step { time, source }), false),
    }
}

/// Instantiate and initialise as fmpy does (module documentation, step 2).
fn initialize(
    fmu: &Fmu,
    options: &SimulationOptions,
    input: &mut Option<InputSchedule>,
    experiment: &Experiment,
) -> Result<Instance, SimulateError> {
    let model = fmu.model_description();
    let mut instance = fmu.instantiate(&model.co_simulation.model_identifier)?;
    let mut pending = options.start_values.clone();
    let time = experiment.start_time;
    // FMI 3.0 makes no call here: the setup goes with fmi3EnterInitializationMode, which
    // comes after the start values settable in Instantiated, as in fmpy.
    instance.setup_experiment(experiment.tolerance, time, Some(experiment.stop_time))?;
    apply_start_values(&mut instance, model, &mut pending, settable_in_instantiated)?;
    instance.enter_initialization_mode()?;
    apply_start_values(
        &mut instance,
        model,
        &mut pending,
        settable_in_initialization_mode,
    )?;
    if let Some(schedule) = input {
        schedule.apply(&mut instance, time, false)?;
    }
    instance.exit_initialization_mode()?;
    if !pending.is_empty() {
        let names: Vec<&str> = pending.iter().map(|(n, _)| n.as_str()).collect();
        return Err(SimulateError::StartValuesNotSet(names.join(", ")));
    }
    Ok(instance)
}

/// Simulate an opened FMU with fmpy's semantics (see the module documentation).
pub fn simulate(fmu: &Fmu, options: &SimulationOptions) -> Result<SimulationResult, SimulateError> {
    let model = fmu.model_description();
    let experiment = resolve_experiment(model, options);
    let Experiment {
        start_time,
        stop_time,
        output_interval: h,
        ..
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
    let names = options
        .output_names
        .clone()
        .unwrap_or_else(|| default_output_names(model));
    let mut recorder = Recorder::new(Columns::new(model, &names)?);

    let mut input =
        match &options.input {
            Some(table) => Some(InputSchedule::new(model, table).map_err(
                |(name, value_type)| SimulateError::UnsupportedType {
                    name,
                    value_type: value_type.to_string(),
                },
            )?),
            None => None,
        };
    if let Some(schedule) = &input {
        for name in &schedule.missing_inputs {
            tracing::warn!("missing input for variable \"{name}\"");
        }
    }
    let mut instance = initialize(fmu, options, &mut input, &experiment)?;
    let mut time = start_time;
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
        if let Some(schedule) = &mut input
            && let Err(source) = schedule.apply(&mut instance, time, true)
        {
            error = Some(SimulateError::Step { time, source });
            break;
        }
        let (end, terminate) = match model.fmi {
            FmiVersion::Fmi2 => (
                step_fmi2(&mut instance, &mut recorder, time, next_point),
                false,
            ),
            FmiVersion::Fmi3 => step_fmi3(&mut instance, &mut recorder, time, next_point),
        };
        match end {
            StepEnd::Continue(t) => time = t,
            StepEnd::Terminated => break,
            StepEnd::Failed(e) => {
                error = Some(e);
                break;
            }
        }
        if let Err(source) = recorder.sample(&mut instance, time) {
            error = Some(SimulateError::Step { time, source });
            break;
        }
        if terminate {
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
