//! Reading a recorded cell log into a [`Trace`], with every check a user's file needs: the
//! columns (named when missing), finite numbers (row and column named), increasing time, volts
//! and amperes (not millivolts or milliamperes), and the current's sign.
//!
//! Two layouts are read: a cycler log (`time_s`, `current_a`, `voltage_v`; optional truth
//! `r_s_ohm`, `r_t_ohm`, `tau_s`, `q_ah`, `soc`) and an arm's `samples.csv` of `hess run`
//! (`t`, `i_cell`, `v_cell`, truth `r_s_cell`, `r_t_cell`, `tau_cell`, `q_cell_ah`, `soc_cell`).
//! The current is positive when it discharges the cell unless the caller says otherwise.

use std::path::Path;

use crate::estimation::{Measurement, Switching, Trace, TraceSample};

/// Which sign the file's current has.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CurrentSign {
    /// Positive discharges (the estimators' convention).
    DischargePositive,
    /// Positive charges: negated on reading.
    ChargePositive,
}

/// Column names: the cycler layout's first, then the `samples.csv` one.
const TIME: [&str; 2] = ["time_s", "t"];
const CURRENT: [&str; 2] = ["current_a", "i_cell"];
const VOLTAGE: [&str; 2] = ["voltage_v", "v_cell"];
const TRUTH: [(&str, &str); 5] = [
    ("r_s_ohm", "r_s_cell"),
    ("r_t_ohm", "r_t_cell"),
    ("tau_s", "tau_cell"),
    ("q_ah", "q_cell_ah"),
    ("soc", "soc_cell"),
];
/// Columns in other units that a user may have, and what to give instead.
const WRONG_UNITS: [(&str, &str); 6] = [
    ("current_ma", "current_a (A)"),
    ("voltage_mv", "voltage_v (V)"),
    ("time_ms", "time_s (s)"),
    ("time_h", "time_s (s)"),
    ("soc_percent", "soc (a fraction, 0..1)"),
    ("q_mah", "q_ah (Ah)"),
];

/// A single cell's terminal voltage lies well inside this (V); outside, the column is a pack's
/// or in millivolts.
const CELL_VOLTAGE_RANGE: (f64, f64) = (0.5, 10.0);
/// Larger cell currents are taken for milliamperes (A).
const MAX_CELL_CURRENT_A: f64 = 1000.0;

/// What was read, and how.
#[derive(Debug, Clone)]
pub struct Log {
    pub trace: Trace,
    /// Which truth columns the file had (`r_s`, `r_t`, `tau`, `q`, `soc`).
    pub truth: Vec<&'static str>,
    /// The layout recognised (`cycler log` or `hess samples.csv`).
    pub layout: &'static str,
}

/// Read `path` (see the module doc). `switching`: the step durations a sequential replay uses.
pub fn read(
    path: &Path,
    sign: CurrentSign,
    switching: Switching,
    check_sign: bool,
) -> Result<Log, String> {
    let at = |e: String| format!("{}: {e}", path.display());
    let (mut rdr, headers) = super::open_csv(path)?;
    let find = |names: &[&str]| {
        names
            .iter()
            .find_map(|n| headers.iter().position(|h| h == n))
    };
    for (wrong, right) in WRONG_UNITS {
        if headers.iter().any(|h| h == wrong) {
            return Err(at(format!("column `{wrong}`: give it as {right}")));
        }
    }
    let required = |names: [&str; 2]| {
        find(&names).ok_or_else(|| {
            at(format!(
                "missing column `{}` (or `{}`); the file has: {}",
                names[0],
                names[1],
                headers.join(", ")
            ))
        })
    };
    let (c_t, c_i, c_v) = (required(TIME)?, required(CURRENT)?, required(VOLTAGE)?);
    let layout = if headers[c_t] == "t" {
        "hess samples.csv"
    } else {
        "cycler log"
    };
    let c_truth: Vec<Option<usize>> = TRUTH.iter().map(|(a, b)| find(&[a, b])).collect();
    let sign = match sign {
        CurrentSign::DischargePositive => 1.0,
        CurrentSign::ChargePositive => -1.0,
    };
    let mut samples: Vec<TraceSample> = Vec::new();
    for (k, rec) in rdr.records().enumerate() {
        // Data row k + 1; line k + 2 of the file (after the header).
        let line = k + 2;
        let rec = rec.map_err(|e| at(format!("line {line}: {e}")))?;
        let num = |c: usize, required: bool| -> Result<f64, String> {
            let field = rec.get(c).unwrap_or("");
            if field.is_empty() && !required {
                return Ok(f64::NAN);
            }
            let v: f64 = field.parse().map_err(|_| {
                at(format!(
                    "line {line}, column `{}`: `{field}` is not a number",
                    headers[c]
                ))
            })?;
            if !v.is_finite() {
                return Err(at(format!(
                    "line {line}, column `{}`: {v} is not finite",
                    headers[c]
                )));
            }
            Ok(v)
        };
        let (t, i, v) = (num(c_t, true)?, num(c_i, true)?, num(c_v, true)?);
        if let Some(prev) = samples.last()
            && t <= prev.m.t
        {
            return Err(at(format!(
                "line {line}, column `{}`: time {t} s does not increase (previous {} s)",
                headers[c_t], prev.m.t
            )));
        }
        if !(CELL_VOLTAGE_RANGE.0..=CELL_VOLTAGE_RANGE.1).contains(&v) {
            return Err(at(format!(
                "line {line}, column `{}`: {v} V is not a single cell's voltage (expected {} to \
                 {} V; millivolts or a pack's voltage?)",
                headers[c_v], CELL_VOLTAGE_RANGE.0, CELL_VOLTAGE_RANGE.1
            )));
        }
        if i.abs() > MAX_CELL_CURRENT_A {
            return Err(at(format!(
                "line {line}, column `{}`: {i} A is beyond any cell's current (milliamperes?)",
                headers[c_i]
            )));
        }
        let truth = |j: usize| c_truth[j].map_or(Ok(f64::NAN), |c| num(c, false));
        samples.push(TraceSample {
            m: Measurement {
                t,
                i_cell: sign * i,
                v_cell: v,
            },
            r_s: truth(0)?,
            r_t: truth(1)?,
            tau: truth(2)?,
            q_ah: truth(3)?,
            soc: truth(4)?,
        });
    }
    if samples.len() < 2 {
        return Err(at(format!(
            "{} data rows: at least 2 are needed",
            samples.len()
        )));
    }
    if check_sign {
        check_current_sign(&samples).map_err(at)?;
    }
    Ok(Log {
        trace: Trace {
            seed: 0,
            switching,
            samples,
        },
        truth: TRUTH
            .iter()
            .zip(&c_truth)
            .filter(|(_, c)| c.is_some())
            .map(|((a, _), _)| match *a {
                "r_s_ohm" => "r_s",
                "r_t_ohm" => "r_t",
                "tau_s" => "tau",
                "q_ah" => "q",
                _ => "soc",
            })
            .collect(),
        layout,
    })
}

/// With discharge positive, a step up in current drops the voltage (`Δv ≈ −R Δi`). A voltage
/// that rises with the current means the file's current is charge-positive.
fn check_current_sign(samples: &[TraceSample]) -> Result<(), String> {
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for w in samples.windows(2) {
        let di = w[1].m.i_cell - w[0].m.i_cell;
        let dv = w[1].m.v_cell - w[0].m.v_cell;
        sxy += di * dv;
        sxx += di * di;
    }
    if sxx > 0.0 && sxy / sxx > 0.0 {
        return Err(format!(
            "the voltage rises with the current (dv/di ≈ {:+.4} Ω from sample to sample): the \
             current looks charge-positive; the estimators take discharge as positive. Pass \
             --charge-positive (or --no-sign-check if the file is right)",
            sxy / sxx
        ));
    }
    Ok(())
}
