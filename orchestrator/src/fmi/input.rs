//! Input tables for `hess simulate --input CSV`, applied with exactly fmpy's rules
//! (`fmpy.simulation.Input`, fmpy 0.3.x):
//!
//! - first column is time (whatever its name), one column per variable, names matched exactly;
//! - a variable is driven if it is an input or `tunable` and has a column;
//! - a continuous Real is linearly interpolated at the communication point and held over the
//!   step; when the point coincides with a repeated timestamp (a jump), the *last* row of the
//!   group is used in steps (`after_event`) and the *first* in initialisation;
//! - discrete variables (Integer, Boolean, Enumeration, or Real `discrete`/`tunable`) take the
//!   last row at or before the point (converted by truncation, as NumPy's `astype` does);
//! - before the first row the first values hold, after the last row the last values hold;
//! - input "events" (repeated timestamps, changes of discrete columns) become extra
//!   communication points when the FMU can handle a variable step size.

use std::path::Path;

use thiserror::Error;

use super::instance::{Instance, InstanceError};
use super::model_description::{
    Causality, FmiVersion, ModelDescription, Storage, ValueType, Variability, storage_of,
};

#[derive(Debug, Error)]
pub enum InputError {
    #[error("cannot read input file {path}: {message}")]
    Read { path: String, message: String },
    #[error("input file {path} has no data rows")]
    Empty { path: String },
    #[error("input file {path} line {line}: {message}")]
    Line {
        path: String,
        line: usize,
        message: String,
    },
    #[error(
        "input file {path} line {line}: time {time} is before the previous row's {previous}; the time column must be non-decreasing"
    )]
    TimeNotSorted {
        path: String,
        line: usize,
        time: f64,
        previous: f64,
    },
}

/// A table read from CSV: a time column and named value columns.
#[derive(Debug, Clone, PartialEq)]
pub struct InputTable {
    pub time: Vec<f64>,
    pub columns: Vec<(String, Vec<f64>)>,
}

/// Python's `float()` of a CSV cell (surrounding whitespace allowed; `inf`, `nan` accepted).
fn python_float(text: &str) -> Option<f64> {
    text.trim().parse().ok()
}

impl InputTable {
    pub fn read_csv(path: &Path) -> Result<Self, InputError> {
        let shown = path.display().to_string();
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(true)
            .trim(csv::Trim::None)
            .from_path(path)
            .map_err(|e| InputError::Read {
                path: shown.clone(),
                message: e.to_string(),
            })?;
        let headers = reader.headers().map_err(|e| InputError::Read {
            path: shown.clone(),
            message: e.to_string(),
        })?;
        let names: Vec<String> = headers.iter().map(|h| h.trim().to_owned()).collect();
        if names.is_empty() {
            return Err(InputError::Empty { path: shown });
        }
        let mut time = Vec::new();
        let mut columns: Vec<(String, Vec<f64>)> =
            names[1..].iter().map(|n| (n.clone(), Vec::new())).collect();
        for (row_index, record) in reader.records().enumerate() {
            let line = row_index + 2;
            let record = record.map_err(|e| InputError::Line {
                path: shown.clone(),
                line,
                message: e.to_string(),
            })?;
            if record.len() != names.len() {
                return Err(InputError::Line {
                    path: shown.clone(),
                    line,
                    message: format!("{} cells, but the header has {}", record.len(), names.len()),
                });
            }
            let mut values = record.iter().enumerate().map(|(i, cell)| {
                python_float(cell).ok_or_else(|| InputError::Line {
                    path: shown.clone(),
                    line,
                    message: format!("cell {:?} of column \"{}\" is not a number", cell, names[i]),
                })
            });
            let t = values.next().expect("at least one column")?;
            if let Some(&previous) = time.last()
                && t < previous
            {
                return Err(InputError::TimeNotSorted {
                    path: shown.clone(),
                    line,
                    time: t,
                    previous,
                });
            }
            time.push(t);
            for (column, value) in columns.iter_mut().zip(values) {
                column.1.push(value?);
            }
        }
        if time.is_empty() {
            return Err(InputError::Empty { path: shown });
        }
        Ok(Self { time, columns })
    }

    fn column(&self, name: &str) -> Option<&[f64]> {
        self.columns
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_slice())
    }
}

/// Python's `math.isclose(a, b)` with its defaults (rel_tol=1e-9, abs_tol=0).
pub fn isclose(a: f64, b: f64) -> bool {
    if a == b {
        return true;
    }
    if a.is_infinite() || b.is_infinite() {
        return false;
    }
    let diff = (a - b).abs();
    diff <= 1e-9 * b.abs() || diff <= 1e-9 * a.abs()
}

/// `numpy.searchsorted(t, x)` (side "left"): first index with `t[i] >= x`.
fn search_sorted(t: &[f64], x: f64) -> usize {
    t.partition_point(|&ti| ti < x)
}

/// A Real column at `time` (fmpy `Input.interpolate`, `discrete=False`).
pub fn interpolate_continuous(t: &[f64], v: &[f64], time: f64, after_event: bool) -> f64 {
    let n = t.len();
    if n < 2 {
        return v[0];
    }
    let mut i0 = search_sorted(t, time);
    if i0 == 0 {
        return v[0];
    }
    if i0 == n {
        return v[n - 1];
    }
    if isclose(time, t[i0]) && i0 < n - 1 && isclose(t[i0], t[i0 + 1]) {
        if after_event {
            while i0 < n - 1 && isclose(t[i0], t[i0 + 1]) {
                i0 += 1;
            }
        }
        return v[i0];
    }
    let (t0, t1) = (t[i0 - 1], t[i0]);
    let w0 = (t1 - time) / (t1 - t0);
    let w1 = 1.0 - w0;
    w0 * v[i0 - 1] + w1 * v[i0]
}

/// A discrete column at `time` (fmpy `Input.interpolate`, `discrete=True`).
pub fn interpolate_discrete(t: &[f64], v: &[f64], time: f64, after_event: bool) -> f64 {
    let n = t.len();
    if n < 2 {
        return v[0];
    }
    let i0 = search_sorted(t, time);
    if i0 == 0 {
        return v[0];
    }
    if i0 == n {
        return v[n - 1];
    }
    let mut i = i0 - 1;
    if after_event {
        while i + 1 < n && (t[i + 1] < time || isclose(time, t[i + 1])) {
            i += 1;
        }
    }
    v[i]
}

/// One driven variable: its value reference and column.
#[derive(Debug, Clone)]
struct Driven {
    value_reference: u32,
    values: Vec<f64>,
}

/// An input table bound to a model: which columns drive which value references.
#[derive(Debug, Clone)]
pub struct InputSchedule {
    time: Vec<f64>,
    continuous: Vec<Driven>,
    /// Per type, in order of first appearance (fmpy sets each type with one call).
    discrete: Vec<(ValueType, Vec<Driven>)>,
    fmi: FmiVersion,
    /// Sorted event times, ending with +inf.
    events: Vec<f64>,
    /// Inputs of the model that have no column (fmpy prints a warning for each).
    pub missing_inputs: Vec<String>,
    /// Reused buffers: no allocation per step.
    real_buffer: Vec<f64>,
    vr_buffer: Vec<u32>,
}

impl InputSchedule {
    /// The schedule of `table`'s columns; `Err` with the name and type of the first driven
    /// variable whose type the importer does not write (FMI 3.0 Float32, Int8, …).
    pub fn new(model: &ModelDescription, table: &InputTable) -> Result<Self, (String, ValueType)> {
        let mut continuous = Vec::new();
        let mut discrete: Vec<(ValueType, Vec<Driven>)> = Vec::new();
        let mut missing_inputs = Vec::new();
        for v in &model.variables {
            if v.causality != Causality::Input && v.variability != Variability::Tunable {
                continue;
            }
            let Some(values) = table.column(&v.name) else {
                if v.causality == Causality::Input {
                    missing_inputs.push(v.name.clone());
                }
                continue;
            };
            let driven = Driven {
                value_reference: v.value_reference,
                values: values.to_vec(),
            };
            let is_discrete = matches!(v.variability, Variability::Discrete | Variability::Tunable);
            let storage = model.storage(v);
            if storage == Storage::Unsupported {
                return Err((v.name.clone(), v.value_type));
            }
            if storage == Storage::Float64 && !is_discrete {
                continuous.push(driven);
            } else {
                // fmpy sets Enumeration with fmi2SetInteger (fmi3SetInt64) but as its own group.
                match discrete.iter_mut().find(|(t, _)| *t == v.value_type) {
                    Some((_, list)) => list.push(driven),
                    None => discrete.push((v.value_type, vec![driven])),
                }
            }
        }
        let events = find_events(model, table);
        Ok(Self {
            time: table.time.clone(),
            continuous,
            discrete,
            fmi: model.fmi,
            events,
            missing_inputs,
            real_buffer: Vec::new(),
            vr_buffer: Vec::new(),
        })
    }

    /// First input event strictly after `time` (not within `isclose`), or +inf.
    pub fn next_event(&self, time: f64) -> f64 {
        self.events
            .iter()
            .copied()
            .find(|&t| t > time && !isclose(t, time))
            .unwrap_or(f64::INFINITY)
    }

    /// Set all driven variables to their table values at `time` (fmpy `Input.apply`).
    pub fn apply(
        &mut self,
        instance: &mut Instance,
        time: f64,
        after_event: bool,
    ) -> Result<(), InstanceError> {
        if !self.continuous.is_empty() {
            self.vr_buffer.clear();
            self.real_buffer.clear();
            for d in &self.continuous {
                self.vr_buffer.push(d.value_reference);
                self.real_buffer.push(interpolate_continuous(
                    &self.time,
                    &d.values,
                    time,
                    after_event,
                ));
            }
            instance.set_real(&self.vr_buffer, &self.real_buffer)?;
        }
        for (value_type, list) in &self.discrete {
            let vrs: Vec<u32> = list.iter().map(|d| d.value_reference).collect();
            let values: Vec<f64> = list
                .iter()
                .map(|d| interpolate_discrete(&self.time, &d.values, time, after_event))
                .collect();
            match storage_of(*value_type, self.fmi) {
                Storage::Float64 => instance.set_real(&vrs, &values)?,
                Storage::Int32 => {
                    let ints: Vec<i32> = values.iter().map(|&x| x as i32).collect();
                    instance.set_integer(&vrs, &ints)?
                }
                Storage::Int64 => {
                    let ints: Vec<i64> = values.iter().map(|&x| x as i64).collect();
                    instance.set_int64(&vrs, &ints)?
                }
                Storage::Boolean => {
                    let bools: Vec<bool> = match self.fmi {
                        // NumPy casts the float column to C int (truncation), then nonzero.
                        FmiVersion::Fmi2 => values.iter().map(|&x| x as i32 != 0).collect(),
                        // fmi3Boolean is C bool: NumPy's float-to-bool is `x != 0` (NaN too).
                        FmiVersion::Fmi3 => values.iter().map(|&x| x != 0.0).collect(),
                    };
                    instance.set_boolean(&vrs, &bools)?
                }
                // fmpy has no String setter for inputs (a table of floats cannot hold text);
                // unsupported types were refused by `new`.
                Storage::String | Storage::Unsupported => continue,
            };
        }
        Ok(())
    }
}

/// fmpy `Input.findEvents`: repeated timestamps, and rows where a discrete/tunable column
/// changes (compared as read, before any integer conversion).
fn find_events(model: &ModelDescription, table: &InputTable) -> Vec<f64> {
    let t = &table.time;
    let mut events = vec![f64::INFINITY];
    if t.len() >= 2 {
        for i in 0..t.len() - 1 {
            if t[i + 1] - t[i] == 0.0 {
                events.push(t[i]);
            }
        }
        for v in &model.variables {
            if !matches!(v.variability, Variability::Discrete | Variability::Tunable) {
                continue;
            }
            if let Some(y) = table.column(&v.name) {
                for i in 0..y.len() - 1 {
                    let change = y[i + 1] - y[i];
                    if change != 0.0 || change.is_nan() {
                        events.push(t[i + 1]);
                    }
                }
            }
        }
    }
    events.sort_by(f64::total_cmp);
    events.dedup();
    events
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_interpolation_and_holding_ends() {
        let t = [0.0, 1.0, 2.0];
        let v = [0.0, 10.0, 30.0];
        assert_eq!(interpolate_continuous(&t, &v, -1.0, true), 0.0);
        assert_eq!(interpolate_continuous(&t, &v, 0.5, true), 5.0);
        assert_eq!(interpolate_continuous(&t, &v, 1.5, true), 20.0);
        assert_eq!(interpolate_continuous(&t, &v, 3.0, true), 30.0);
    }

    #[test]
    fn repeated_timestamp_is_a_jump_later_value_wins_in_steps() {
        let t = [0.0, 1.0, 1.0, 2.0];
        let v = [0.0, 0.0, 5.0, 5.0];
        assert_eq!(interpolate_continuous(&t, &v, 1.0, true), 5.0);
        assert_eq!(interpolate_continuous(&t, &v, 1.0, false), 0.0);
        assert_eq!(interpolate_continuous(&t, &v, 0.5, true), 0.0);
        assert_eq!(interpolate_continuous(&t, &v, 1.5, true), 5.0);
    }

    #[test]
    fn isclose_matches_python() {
        assert!(isclose(1.0, 1.0 + 1e-10));
        assert!(!isclose(1.0, 1.0 + 1e-8));
        assert!(!isclose(0.0, 1e-300));
        assert!(!isclose(f64::INFINITY, 1e300));
        assert!(isclose(f64::INFINITY, f64::INFINITY));
    }
}
