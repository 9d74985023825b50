//! The sweep configuration (`hess sweep --config FILE`), as TOML: a base experiment (a path or an
//! inline `[run]` table, else the built-in paper preset), the grid (`i_ex_a`, `noise_levels`,
//! `seeds`) and the run length. Unknown keys are refused with their name, every value is checked
//! with a message naming the field.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::estimation::EstimatorConfig;
use crate::runner::config::{PAPER_PRESET, RunConfig};

/// FMU parameter of the cell-voltage sensor noise (V).
pub const PLANT_NOISE_PARAMETER: &str = "v_cell_noise_std";
/// The plant's default sensor noise when neither the plant nor the estimator sets one (V).
const DEFAULT_NOISE_STD_V: f64 = 0.001;

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    /// Base experiment file (TOML of `hess run`), relative to the working directory, like
    /// `plant.fmu`.
    #[serde(default)]
    pub base: Option<PathBuf>,
    /// The base experiment inline (instead of `base`).
    #[serde(default)]
    pub run: Option<toml::Table>,
    /// Injection amplitudes of the MPC+ runs (A, pack current), strictly increasing, each ≥ 0.
    pub i_ex_a: Vec<f64>,
    /// Sensor-noise levels as fractions of the nominal noise.
    #[serde(default = "default_noise_levels")]
    pub noise_levels: Vec<f64>,
    /// A number of seeds (1..=N) or a list of seeds.
    #[serde(default = "default_seeds")]
    pub seeds: Seeds,
    /// Length of every run (s); default one drive cycle of the base scenario.
    #[serde(default)]
    pub duration_s: Option<f64>,
    /// Run the MPC− baseline point (multi-scale EKF) for each (noise level, seed).
    #[serde(default = "yes")]
    pub baseline: bool,
    /// Feed `R̂_s` back to MPC+. Off by default: the controller then plans with the nominal
    /// `R_s`, so the energy differences along the curve come from the injection alone, not from
    /// how good the estimate fed back happened to be.
    #[serde(default)]
    pub feed_back_r_s: bool,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(
    untagged,
    expecting = "a number of seeds (integer) or a list of integer seeds"
)]
pub enum Seeds {
    Count(i64),
    List(Vec<i64>),
}

fn default_noise_levels() -> Vec<f64> {
    vec![1.0]
}
fn default_seeds() -> Seeds {
    Seeds::Count(1)
}
fn yes() -> bool {
    true
}

/// A checked sweep: the resolved base experiment and the grid axes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepConfig {
    pub base: RunConfig,
    pub i_ex_a: Vec<f64>,
    pub noise_levels: Vec<f64>,
    pub seeds: Vec<i32>,
    /// `None`: one drive cycle (resolved when the grid is built, from the cycle file).
    pub duration_s: Option<f64>,
    pub baseline: bool,
    pub feed_back_r_s: bool,
    /// Nominal sensor noise (V), the 100 % level, for plant and estimator alike.
    pub nominal_noise_std_v: f64,
    /// The estimators of the two kinds of run, resolved from the base: the SIC arm's sequential
    /// estimator (`[sequential_tuned]` over `[estimator]`) for MPC+, the tuned baseline's
    /// (`[baseline_tuned]`, else `[estimator]`) for the MPC− point, so that the curve compares
    /// what the experiment compares.
    pub sic_estimator: EstimatorConfig,
    pub baseline_estimator: EstimatorConfig,
}

impl SweepConfig {
    pub fn from_file(path: &Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("cannot read sweep config {}: {e}", path.display()))?;
        Self::from_toml(&path.display().to_string(), &text)
    }

    /// Parse TOML text (`source` names the file in errors) and check every value.
    pub fn from_toml(source: &str, text: &str) -> Result<Self, String> {
        let file: SweepFile = toml::from_str(text).map_err(|e| format!("{source}: {e}"))?;
        file.resolve().map_err(|e| format!("{source}: {e}"))
    }
}

impl SweepFile {
    fn resolve(self) -> Result<SweepConfig, String> {
        let base = match (&self.base, self.run) {
            (Some(_), Some(_)) => {
                return Err("give either `base` (a file) or `[run]` (inline), not both".into());
            }
            (Some(path), None) => RunConfig::from_file(path).map_err(|e| format!("base: {e}"))?,
            (None, Some(table)) => {
                let text = toml::to_string(&table).map_err(|e| format!("run: {e}"))?;
                RunConfig::from_toml("[run]", &text)?
            }
            (None, None) => RunConfig::from_toml("presets/paper.toml (built in)", PAPER_PRESET)?,
        };
        check_i_ex(&self.i_ex_a, &base)?;
        check_noise_levels(&self.noise_levels)?;
        let seeds = resolve_seeds(&self.seeds)?;
        if let Some(d) = self.duration_s
            && !(d.is_finite() && d > 0.0 && d <= 1e6)
        {
            return Err(format!(
                "duration_s = {d}: must be finite and in (0, 1e6] s"
            ));
        }
        let nominal_noise_std_v = nominal_noise(&base)?;
        let sic_estimator = base.sic_estimator()?;
        let baseline_estimator = base
            .baseline_tuned_estimator()?
            .unwrap_or_else(|| base.estimator.clone());
        Ok(SweepConfig {
            sic_estimator,
            baseline_estimator,
            base,
            i_ex_a: self.i_ex_a,
            noise_levels: self.noise_levels,
            seeds,
            duration_s: self.duration_s,
            baseline: self.baseline,
            feed_back_r_s: self.feed_back_r_s,
            nominal_noise_std_v,
        })
    }
}

fn check_i_ex(i_ex_a: &[f64], base: &RunConfig) -> Result<(), String> {
    if i_ex_a.is_empty() || i_ex_a.len() > 1000 {
        return Err(format!(
            "i_ex_a has {} values: give 1 to 1000 amplitudes",
            i_ex_a.len()
        ));
    }
    let plus = &base.controller.mpc_plus_0p5hz;
    for (k, &i) in i_ex_a.iter().enumerate() {
        if !(i.is_finite() && i >= 0.0) {
            return Err(format!("i_ex_a[{k}] = {i}: must be finite and >= 0 A"));
        }
        if k > 0 && i <= i_ex_a[k - 1] {
            return Err(format!(
                "i_ex_a[{k}] = {i}: amplitudes must be strictly increasing (previous {})",
                i_ex_a[k - 1]
            ));
        }
        plus.clone()
            .with_fixed_injection(i)
            .validate()
            .map_err(|e| format!("i_ex_a[{k}] = {i}: {e}"))?;
    }
    Ok(())
}

fn check_noise_levels(levels: &[f64]) -> Result<(), String> {
    if levels.is_empty() || levels.len() > 100 {
        return Err(format!(
            "noise_levels has {} values: give 1 to 100 levels",
            levels.len()
        ));
    }
    for (k, &l) in levels.iter().enumerate() {
        if !(l.is_finite() && l > 0.0 && l <= 100.0) {
            return Err(format!(
                "noise_levels[{k}] = {l}: must be a fraction of the nominal noise in (0, 100]"
            ));
        }
        if levels[..k].contains(&l) {
            return Err(format!("noise_levels[{k}] = {l}: listed twice"));
        }
    }
    Ok(())
}

fn resolve_seeds(seeds: &Seeds) -> Result<Vec<i32>, String> {
    let list: Vec<i64> = match seeds {
        Seeds::Count(n) if (1..=100_000).contains(n) => (1..=*n).collect(),
        Seeds::Count(n) => return Err(format!("seeds = {n}: a count must be in 1..=100000")),
        Seeds::List(v) if v.is_empty() => return Err("seeds = []: give at least one seed".into()),
        Seeds::List(v) => v.clone(),
    };
    let mut out = Vec::with_capacity(list.len());
    for (k, &s) in list.iter().enumerate() {
        let s32 = i32::try_from(s).map_err(|_| format!("seeds[{k}] = {s}: must fit in i32"))?;
        if out.contains(&s32) {
            return Err(format!("seeds[{k}] = {s}: listed twice"));
        }
        out.push(s32);
    }
    Ok(out)
}

/// The 100 % noise level: the plant's `v_cell_noise_std` and the estimator's `v_noise_std_v`
/// must agree (the filters are tuned to the sensor), so a base that sets them differently is
/// refused rather than silently picking one.
fn nominal_noise(base: &RunConfig) -> Result<f64, String> {
    let estimator = base.estimator.model.v_noise_std_v;
    let plant = base.plant.parameters.get(PLANT_NOISE_PARAMETER).copied();
    let nominal = plant.unwrap_or(DEFAULT_NOISE_STD_V);
    if (nominal - estimator).abs() > 1e-12 * nominal.abs().max(1.0) {
        return Err(format!(
            "base: plant.parameters.{PLANT_NOISE_PARAMETER} = {nominal} and \
             estimator.model.v_noise_std_v = {estimator} differ: the sweep scales both, keep them equal"
        ));
    }
    if !(nominal.is_finite() && nominal > 0.0) {
        return Err(format!(
            "base: plant.parameters.{PLANT_NOISE_PARAMETER} = {nominal}: must be > 0 to scale it"
        ));
    }
    Ok(nominal)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<SweepConfig, String> {
        SweepConfig::from_toml("s.toml", text)
    }

    #[test]
    fn a_minimal_file_uses_the_paper_preset() {
        let c = parse("i_ex_a = [1.0, 2.0]\nseeds = 3\n").unwrap();
        assert_eq!(c.base.name, "paper");
        assert_eq!(c.seeds, vec![1, 2, 3]);
        assert_eq!(c.noise_levels, vec![1.0]);
        assert_eq!(c.nominal_noise_std_v, 0.001);
        let c = parse("i_ex_a = [1.0]\nseeds = [7, 3]\n").unwrap();
        assert_eq!(c.seeds, vec![7, 3]);
    }

    #[test]
    fn bad_values_name_their_field() {
        for (text, field) in [
            ("i_ex_a = []", "i_ex_a"),
            ("i_ex_a = [2.0, 1.0]", "i_ex_a[1]"),
            ("i_ex_a = [-1.0]", "i_ex_a[0]"),
            ("i_ex_a = [500.0]", "i_ex_a[0]"),
            ("i_ex_a = [1.0]\nnoise_levels = [0.0]", "noise_levels[0]"),
            (
                "i_ex_a = [1.0]\nnoise_levels = [1.0, 1.0]",
                "noise_levels[1]",
            ),
            ("i_ex_a = [1.0]\nseeds = 0", "seeds"),
            ("i_ex_a = [1.0]\nseeds = [1, 1]", "seeds[1]"),
            ("i_ex_a = [1.0]\nseeds = [4294967296]", "seeds[0]"),
            ("i_ex_a = [1.0]\nseeds = \"x\"", "seeds"),
            ("i_ex_a = [1.0]\nduration_s = -3.0", "duration_s"),
            ("i_ex_a = [1.0]\ni_ex = 3", "i_ex"),
            ("i_ex_a = [1.0]\nbase = \"/nonexistent.toml\"", "base"),
            (
                "i_ex_a = [1.0]\nbase = \"x.toml\"\n[run]\nname = \"y\"",
                "not both",
            ),
            (
                "i_ex_a = [1.0]\n[run.scenario]\ncycles = 0",
                "scenario.cycles",
            ),
            (
                "i_ex_a = [1.0]\n[run.plant.parameters]\nv_cell_noise_std = 0.002",
                "v_cell_noise_std",
            ),
        ] {
            let e = parse(text).unwrap_err();
            assert!(e.contains(field), "{text:?}: {e}");
            assert!(e.contains("s.toml") || e.contains("[run]"), "{e}");
        }
    }
}
