//! Bus speed traces (`time_s,speed_mps`, uniform time step), from the built-in NREL ADVISOR
//! cycles in `data/drive-cycles/` (licence beside them) or a user's CSV file.

use std::path::Path;

/// A drive cycle: speed (m/s) sampled at `time_s[k] = time_s[0] + k·dt`.
#[derive(Debug, Clone, PartialEq)]
pub struct DriveCycle {
    pub name: String,
    pub dt: f64,
    pub speed_mps: Vec<f64>,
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

impl DriveCycle {
    /// A built-in cycle by name, or else a CSV file at that path.
    pub fn load(name_or_path: &str) -> Result<Self, CycleError> {
        if let Some((name, text)) = BUILT_IN.iter().find(|(n, _)| *n == name_or_path) {
            return Self::parse(name, text);
        }
        let path = Path::new(name_or_path);
        if !path.exists() && !name_or_path.contains(['/', '.']) {
            return Err(CycleError::UnknownBuiltIn(name_or_path.into()));
        }
        let text = std::fs::read_to_string(path).map_err(|e| CycleError::Io {
            path: name_or_path.into(),
            message: e.to_string(),
        })?;
        Self::parse(name_or_path, &text)
    }

    /// Parse `time_s,speed_mps` rows after a header line. Time must increase by one constant step
    /// (a gap or a repeated/decreasing time is an error naming the line); speeds finite and ≥ 0.
    pub fn parse(source_name: &str, text: &str) -> Result<Self, CycleError> {
        let invalid = |message: String| CycleError::Invalid {
            source_name: source_name.into(),
            message,
        };
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty());
        match lines.next() {
            Some((_, header)) if header.trim().replace(' ', "") == "time_s,speed_mps" => {}
            Some((_, header)) => {
                return Err(invalid(format!(
                    "line 1: expected the header `time_s,speed_mps`, found `{header}`"
                )));
            }
            None => return Err(invalid("empty file".into())),
        }
        let mut times = Vec::new();
        let mut speeds = Vec::new();
        for (i, line) in lines {
            let n = i + 1;
            let mut fields = line.split(',').map(str::trim);
            let (Some(t), Some(v), None) = (fields.next(), fields.next(), fields.next()) else {
                return Err(invalid(format!(
                    "line {n}: expected two fields `time_s,speed_mps`, found `{line}`"
                )));
            };
            let t: f64 = t
                .parse()
                .map_err(|_| invalid(format!("line {n}: time `{t}` is not a number")))?;
            let v: f64 = v
                .parse()
                .map_err(|_| invalid(format!("line {n}: speed `{v}` is not a number")))?;
            if !t.is_finite() || !v.is_finite() || v < 0.0 {
                return Err(invalid(format!(
                    "line {n}: time {t} and speed {v} must be finite, speed >= 0"
                )));
            }
            if let Some(&prev) = times.last() {
                if t <= prev {
                    return Err(invalid(format!(
                        "line {n}: time {t} does not increase (previous {prev})"
                    )));
                }
                if times.len() >= 2 {
                    let dt = times[1] - times[0];
                    if ((t - prev) - dt).abs() > 1e-9 * dt.max(1.0) {
                        return Err(invalid(format!(
                            "line {n}: time step {} differs from the cycle's step {dt} (a gap?)",
                            t - prev
                        )));
                    }
                }
            }
            times.push(t);
            speeds.push(v);
        }
        if times.len() < 2 {
            return Err(invalid("fewer than two samples".into()));
        }
        Ok(Self {
            name: source_name.into(),
            dt: times[1] - times[0],
            speed_mps: speeds,
        })
    }

    /// Duration of one cycle (s).
    pub fn duration(&self) -> f64 {
        self.dt * (self.speed_mps.len() - 1) as f64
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
    }

    #[test]
    fn bad_files_give_errors_naming_the_line() {
        let e = DriveCycle::parse("x", "time_s,speed_mps\n0,1\n1,2\n3,2\n").unwrap_err();
        assert!(
            e.to_string().contains("line 4") && e.to_string().contains("gap"),
            "{e}"
        );
        let e = DriveCycle::parse("x", "time_s,speed_mps\n0,1\n1,2\n1,2\n").unwrap_err();
        assert!(e.to_string().contains("does not increase"), "{e}");
        let e = DriveCycle::parse("x", "time,speed\n0,1\n").unwrap_err();
        assert!(e.to_string().contains("header"), "{e}");
        let e = DriveCycle::parse("x", "time_s,speed_mps\n0,abc\n").unwrap_err();
        assert!(e.to_string().contains("line 2"), "{e}");
        let e = DriveCycle::parse("x", "time_s,speed_mps\n0,-1\n1,1\n").unwrap_err();
        assert!(e.to_string().contains("speed"), "{e}");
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
