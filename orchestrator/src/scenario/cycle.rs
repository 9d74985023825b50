//! Drive cycles and power logs from CSV.
//!
//! A **drive cycle** has a header naming its columns, in any order: `time_s`, one speed column
//! whose name gives the unit (`speed_mps`, `speed_kmh` or `speed_mph`), and optionally
//! `grade_percent` (road grade, % = 100 tan θ, used by the vehicle model). A **power log** is
//! `time_s,power_kw` (the demand itself; it skips the vehicle model). Built-in: the NREL ADVISOR
//! bus cycles in `data/drive-cycles/` (licence beside them).
//!
//! Time must increase. Irregular time steps are resampled onto a uniform grid whose step is the
//! file's shortest step: speed and grade **linearly** between the file's samples; power as a
//! **zero-order hold** (each row's power held until the next row; each grid interval gets the
//! mean of the held power over it, so the log's energy is kept exactly). A file with a uniform
//! step is used as it is.

use std::path::Path;

/// A drive cycle: speed (m/s) and grade (%) sampled at `time_s[k] = time_s[0] + k·dt`.
#[derive(Debug, Clone, PartialEq)]
pub struct DriveCycle {
    pub name: String,
    pub dt: f64,
    pub speed_mps: Vec<f64>,
    /// Road grade (%, 100 tan θ) at the same samples; zeros when the file has none.
    pub grade_percent: Vec<f64>,
}

/// A measured power demand: `p_kw[k]` held over `[k dt, (k+1) dt)`.
#[derive(Debug, Clone, PartialEq)]
pub struct PowerLog {
    pub name: String,
    pub dt: f64,
    pub p_kw: Vec<f64>,
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CycleError {
    #[error("{source_name}: {message}")]
    Invalid {
        source_name: String,
        message: String,
    },
    #[error(
        "unknown built-in cycle {0:?} (built-in: manhattan, nybus, cbdbus; or give a path to a CSV file)"
    )]
    UnknownBuiltIn(String),
    #[error("cannot read {path}: {message}")]
    Io { path: String, message: String },
}

const BUILT_IN: &[(&str, &str)] = &[
    (
        "manhattan",
        include_str!("../../../data/drive-cycles/manhattan.csv"),
    ),
    (
        "nybus",
        include_str!("../../../data/drive-cycles/nybus.csv"),
    ),
    (
        "cbdbus",
        include_str!("../../../data/drive-cycles/cbdbus.csv"),
    ),
];

/// Speed columns and their factor to m/s.
const SPEED_UNITS: [(&str, f64); 3] = [
    ("speed_mps", 1.0),
    ("speed_kmh", 1.0 / 3.6),
    ("speed_mph", 0.44704),
];

/// Refuse a resampled grid longer than this (a tiny step in a long file).
const MAX_SAMPLES: usize = 2_000_000;

/// The numeric columns of a CSV file after its header, by name.
struct Table {
    source: String,
    columns: Vec<String>,
    /// Per row: its line number and values, in header order.
    rows: Vec<(usize, Vec<f64>)>,
}

impl Table {
    fn invalid(&self, message: String) -> CycleError {
        CycleError::Invalid {
            source_name: self.source.clone(),
            message,
        }
    }

    /// Parse `text`; `known` says which header names are allowed (the error lists them).
    fn parse(source: &str, text: &str, known: &[&str]) -> Result<Self, CycleError> {
        let invalid = |message: String| CycleError::Invalid {
            source_name: source.into(),
            message,
        };
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty());
        let Some((h, header)) = lines.next() else {
            return Err(invalid("empty file".into()));
        };
        let columns: Vec<String> = header.split(',').map(|c| c.trim().to_string()).collect();
        for (k, c) in columns.iter().enumerate() {
            if !known.contains(&c.as_str()) {
                return Err(invalid(format!(
                    "line {}, column {}: unknown column `{c}` (expected `time_s` and one of {})",
                    h + 1,
                    k + 1,
                    known[1..].join(", ")
                )));
            }
            if columns[..k].contains(c) {
                return Err(invalid(format!(
                    "line {}, column {}: column `{c}` appears twice",
                    h + 1,
                    k + 1
                )));
            }
        }
        let mut rows = Vec::new();
        for (i, line) in lines {
            let n = i + 1;
            let fields: Vec<&str> = line.split(',').map(str::trim).collect();
            if fields.len() != columns.len() {
                return Err(invalid(format!(
                    "line {n}: expected {} fields `{}`, found {} in `{line}`",
                    columns.len(),
                    columns.join(","),
                    fields.len()
                )));
            }
            let mut values = Vec::with_capacity(fields.len());
            for (k, (f, c)) in fields.iter().zip(&columns).enumerate() {
                let v: f64 = f.parse().map_err(|_| {
                    invalid(format!(
                        "line {n}, column {} (`{c}`): `{f}` is not a number",
                        k + 1
                    ))
                })?;
                if !v.is_finite() {
                    return Err(invalid(format!(
                        "line {n}, column {} (`{c}`): {v} is not finite",
                        k + 1
                    )));
                }
                values.push(v);
            }
            rows.push((n, values));
        }
        if rows.len() < 2 {
            return Err(invalid("fewer than two samples".into()));
        }
        Ok(Self {
            source: source.into(),
            columns,
            rows,
        })
    }

    fn column(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == name)
    }

    /// The time column, checked to increase; and the uniform step, if the file has one.
    fn times(&self) -> Result<(Vec<f64>, Option<f64>), CycleError> {
        let k = self
            .column("time_s")
            .ok_or_else(|| self.invalid("line 1: no `time_s` column".into()))?;
        let t: Vec<f64> = self.rows.iter().map(|(_, v)| v[k]).collect();
        for (w, (n, _)) in t.windows(2).zip(&self.rows[1..]) {
            if w[1] <= w[0] {
                return Err(self.invalid(format!(
                    "line {n}, column {} (`time_s`): time {} does not increase (previous {})",
                    k + 1,
                    w[1],
                    w[0]
                )));
            }
        }
        let dt = t[1] - t[0];
        let uniform = t
            .windows(2)
            .all(|w| ((w[1] - w[0]) - dt).abs() <= 1e-9 * dt.max(1.0));
        Ok((t, uniform.then_some(dt)))
    }

    /// The grid of an irregular file: its shortest step, from its first to its last time.
    fn grid(&self, t: &[f64]) -> Result<(f64, usize), CycleError> {
        let (k, dt) = t
            .windows(2)
            .map(|w| w[1] - w[0])
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap_or((0, 1.0));
        let span = t[t.len() - 1] - t[0];
        let n = (span / dt + 1e-9).floor() as usize;
        if n > MAX_SAMPLES {
            return Err(self.invalid(format!(
                "line {}: a time step of {dt} s over {span} s would resample to {n} samples (more than {MAX_SAMPLES}); give a uniform time step",
                self.rows[k + 1].0
            )));
        }
        Ok((dt, n))
    }
}

/// `y(t_q)` linear between the samples `(t, y)`, at `t_q` increasing within `[t0, t_end]`.
fn linear(t: &[f64], y: &[f64], queries: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut j = 0;
    queries
        .map(|q| {
            while j + 2 < t.len() && t[j + 1] <= q {
                j += 1;
            }
            let f = ((q - t[j]) / (t[j + 1] - t[j])).clamp(0.0, 1.0);
            y[j] + f * (y[j + 1] - y[j])
        })
        .collect()
}

fn builtin_or_file(name_or_path: &str) -> Result<(String, String), CycleError> {
    if let Some((name, text)) = BUILT_IN.iter().find(|(n, _)| *n == name_or_path) {
        return Ok((name.to_string(), text.to_string()));
    }
    let path = Path::new(name_or_path);
    if !path.exists() && !name_or_path.contains(['/', '.']) {
        return Err(CycleError::UnknownBuiltIn(name_or_path.into()));
    }
    let text = std::fs::read_to_string(path).map_err(|e| CycleError::Io {
        path: name_or_path.into(),
        message: e.to_string(),
    })?;
    Ok((name_or_path.to_string(), text))
}

impl DriveCycle {
    /// A built-in cycle by name, or else a CSV file at that path.
    pub fn load(name_or_path: &str) -> Result<Self, CycleError> {
        let (name, text) = builtin_or_file(name_or_path)?;
        Self::parse(&name, &text)
    }

    /// Parse a speed trace (see the module's documentation for the columns and resampling).
    pub fn parse(source_name: &str, text: &str) -> Result<Self, CycleError> {
        let mut known = vec!["time_s"];
        known.extend(SPEED_UNITS.iter().map(|(c, _)| *c));
        known.push("grade_percent");
        let table = Table::parse(source_name, text, &known)?;
        let speeds: Vec<(usize, f64)> = SPEED_UNITS
            .iter()
            .filter_map(|(c, f)| table.column(c).map(|k| (k, *f)))
            .collect();
        let (k_v, to_mps) = match speeds[..] {
            [one] => one,
            [] => {
                return Err(table.invalid(
                    "line 1: no speed column (one of `speed_mps`, `speed_kmh`, `speed_mph`)".into(),
                ));
            }
            _ => {
                return Err(table.invalid(format!(
                    "line 1, column {}: a second speed column; give one of `speed_mps`, `speed_kmh`, `speed_mph`",
                    speeds[1].0 + 1
                )));
            }
        };
        let k_g = table.column("grade_percent");
        for (n, v) in &table.rows {
            if v[k_v] < 0.0 {
                return Err(table.invalid(format!(
                    "line {n}, column {} (`{}`): speed {} must be >= 0",
                    k_v + 1,
                    table.columns[k_v],
                    v[k_v]
                )));
            }
            if let Some(k) = k_g
                && v[k].abs() > 100.0
            {
                return Err(table.invalid(format!(
                    "line {n}, column {} (`grade_percent`): grade {} % is beyond ±100 %",
                    k + 1,
                    v[k]
                )));
            }
        }
        let (t, uniform) = table.times()?;
        let col =
            |k: usize, f: f64| -> Vec<f64> { table.rows.iter().map(|(_, v)| v[k] * f).collect() };
        let speed = col(k_v, to_mps);
        let grade = k_g.map_or_else(|| vec![0.0; t.len()], |k| col(k, 1.0));
        let (dt, speed_mps, grade_percent) = match uniform {
            Some(dt) => (dt, speed, grade),
            None => {
                let (dt, n) = table.grid(&t)?;
                let at = || (0..=n).map(|k| t[0] + k as f64 * dt);
                (dt, linear(&t, &speed, at()), linear(&t, &grade, at()))
            }
        };
        Ok(Self {
            name: source_name.into(),
            dt,
            speed_mps,
            grade_percent,
        })
    }

    /// Duration of one cycle (s).
    pub fn duration(&self) -> f64 {
        self.dt * (self.speed_mps.len() - 1) as f64
    }
}

impl PowerLog {
    /// A `time_s,power_kw` CSV file.
    pub fn load(path: &str) -> Result<Self, CycleError> {
        let text = std::fs::read_to_string(path).map_err(|e| CycleError::Io {
            path: path.into(),
            message: e.to_string(),
        })?;
        Self::parse(path, &text)
    }

    /// Parse a power log: row k's power is held until row k + 1; the last row ends the log.
    pub fn parse(source_name: &str, text: &str) -> Result<Self, CycleError> {
        let table = Table::parse(source_name, text, &["time_s", "power_kw"])?;
        let k_p = table.column("power_kw").ok_or_else(|| {
            table.invalid("line 1: no `power_kw` column (a power log is `time_s,power_kw`)".into())
        })?;
        let (t, uniform) = table.times()?;
        let p: Vec<f64> = table.rows.iter().map(|(_, v)| v[k_p]).collect();
        let (dt, p_kw) = match uniform {
            Some(dt) => (dt, p[..p.len() - 1].to_vec()),
            None => {
                let (dt, n) = table.grid(&t)?;
                // Mean of the held power over each grid interval [t0 + k dt, t0 + (k+1) dt).
                let mut out = Vec::with_capacity(n);
                let mut j = 0;
                for k in 0..n {
                    let (a, b) = (t[0] + k as f64 * dt, t[0] + (k + 1) as f64 * dt);
                    let mut energy = 0.0;
                    let mut from = a;
                    while from < b - 1e-12 {
                        while j + 2 < t.len() && t[j + 1] <= from {
                            j += 1;
                        }
                        let to = b.min(t[j + 1]);
                        energy += p[j] * (to - from);
                        if to <= from {
                            break;
                        }
                        from = to;
                    }
                    out.push(energy / dt);
                }
                (dt, out)
            }
        };
        Ok(Self {
            name: source_name.into(),
            dt,
            p_kw,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn built_in_cycles_load() {
        let c = DriveCycle::load("manhattan").unwrap();
        assert_eq!(c.speed_mps.len(), 1090);
        assert_eq!(c.dt, 1.0);
        assert_eq!(c.duration(), 1089.0);
        assert!(c.grade_percent.iter().all(|g| *g == 0.0));
    }

    #[test]
    fn units_columns_and_resampling() {
        let mps = DriveCycle::parse("x", "time_s,speed_mps\n0,0\n1,10\n2,5\n").unwrap();
        let kmh = DriveCycle::parse("x", "speed_kmh, time_s\n0,0\n36,1\n18,2\n").unwrap();
        for (a, b) in mps.speed_mps.iter().zip(&kmh.speed_mps) {
            assert!((a - b).abs() < 1e-12);
        }
        let mph = DriveCycle::parse("x", "time_s,speed_mph,grade_percent\n0,0,1\n1,1,2\n").unwrap();
        assert_eq!(mph.speed_mps[1], 0.44704);
        assert_eq!(mph.grade_percent, vec![1.0, 2.0]);
        // Irregular: onto the shortest step, speed linear between the samples.
        let c = DriveCycle::parse("x", "time_s,speed_mps\n0,0\n1,2\n3,6\n").unwrap();
        assert_eq!((c.dt, c.speed_mps.clone()), (1.0, vec![0.0, 2.0, 4.0, 6.0]));
        // Power: zero-order hold, the energy of each grid interval kept.
        let p = PowerLog::parse("x", "time_s,power_kw\n0,10\n2,-4\n3,7\n").unwrap();
        assert_eq!((p.dt, p.p_kw.clone()), (1.0, vec![10.0, 10.0, -4.0]));
        let p = PowerLog::parse("x", "time_s,power_kw\n0,10\n0.5,-4\n1.5,0\n").unwrap();
        assert_eq!((p.dt, p.p_kw.clone()), (0.5, vec![10.0, -4.0, -4.0]));
        let p = PowerLog::parse("x", "time_s,power_kw\n0,6\n1,2\n2,0\n").unwrap();
        assert_eq!(p.p_kw, vec![6.0, 2.0]);
    }

    #[test]
    fn bad_files_give_errors_naming_the_line_and_column() {
        let err = |text: &str| DriveCycle::parse("x", text).unwrap_err().to_string();
        for (text, needles) in [
            (
                "time_s,speed_mps\n0,1\n1,2\n1,2\n",
                &["line 4, column 1", "does not increase"][..],
            ),
            (
                "time,speed\n0,1\n",
                &["line 1, column 1", "unknown column `time`"],
            ),
            (
                "time_s,speed_mps\n0,abc\n1,1\n",
                &["line 2, column 2 (`speed_mps`)", "not a number"],
            ),
            (
                "time_s,speed_mps\n0,-1\n1,1\n",
                &["line 2, column 2", "must be >= 0"],
            ),
            (
                "time_s,speed_mps,speed_kmh\n0,1,1\n1,1,1\n",
                &["column 3", "second speed column"],
            ),
            ("time_s,grade_percent\n0,1\n1,1\n", &["no speed column"]),
            ("speed_mps\n0\n1\n", &["no `time_s` column"]),
            (
                "time_s,speed_mps,grade_percent\n0,1,120\n1,1,0\n",
                &["line 2, column 3 (`grade_percent`)"],
            ),
            (
                "time_s,speed_mps\n0,1\n1\n",
                &["line 3", "expected 2 fields"],
            ),
            (
                "time_s,speed_mps,speed_mps\n0,1,1\n1,1,1\n",
                &["column 3", "appears twice"],
            ),
            (
                "time_s,speed_mps\n0,1\n1e-7,1\n1000,1\n",
                &["line 3", "resample"],
            ),
            (
                "time_s,speed_mps\n0,inf\n1,1\n",
                &["line 2, column 2", "not finite"],
            ),
            ("time_s,speed_mps\n0,1\n", &["fewer than two samples"]),
            ("", &["empty file"]),
        ] {
            let e = err(text);
            for n in needles {
                assert!(e.contains(n), "{text:?}: {n:?} not in {e}");
            }
        }
        let e = PowerLog::parse("log.csv", "time_s,speed_mps\n0,1\n1,1\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("log.csv") && e.contains("unknown column `speed_mps`"),
            "{e}"
        );
        let e = PowerLog::parse("log.csv", "time_s,power_kw\n0,1\n1,x\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 3, column 2 (`power_kw`)"), "{e}");
        assert!(matches!(
            DriveCycle::load("nosuchcycle"),
            Err(CycleError::UnknownBuiltIn(_))
        ));
        assert!(matches!(
            DriveCycle::load("/no/such/file.csv"),
            Err(CycleError::Io { .. })
        ));
    }
}
