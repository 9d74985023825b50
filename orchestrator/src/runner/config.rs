//! The configuration of an experiment (`hess run --config FILE`), as TOML. Every section has
//! defaults; unknown keys are refused with the key's name, and every value is range-checked with
//! a message naming the field. The presets in `presets/` (`paper.toml`, `consistent-pack.toml`)
//! are complete files a user can copy and edit.

use std::collections::BTreeMap;
use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::control::{HessLimits, MpcParams};
use crate::estimation::EstimatorConfig;
use crate::scenario::Vehicle;

pub const PAPER_PRESET: &str = include_str!("../../../presets/paper.toml");
pub const CONSISTENT_PACK_PRESET: &str = include_str!("../../../presets/consistent-pack.toml");

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunConfig {
    /// Name of the experiment (used in the report).
    pub name: String,
    pub scenario: ScenarioConfig,
    pub vehicle: Vehicle,
    pub plant: PlantConfig,
    pub controller: ControllerConfig,
    pub estimator: EstimatorConfig,
    /// The baseline as tuned (`hess tune`): `[estimator]` keys that differ for the multi-scale
    /// EKF of an extra arm `baseline-tuned`, beside the `baseline` arm as described (which reads
    /// `[estimator]` like the SIC arm). Absent: no extra arm.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub baseline_tuned: Option<toml::Table>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ScenarioConfig {
    /// A built-in cycle (`manhattan`, `nybus`, `cbdbus`) or a path to a `time_s,speed_mps` CSV.
    pub cycle: String,
    /// Drive cycles of the identification runs (the SIC sequence and the baseline).
    pub cycles: usize,
    /// Stop every run after this many seconds (for short test runs); `None` runs whole cycles.
    pub max_duration_s: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlantConfig {
    /// The plant FMU (relative paths are taken from the working directory).
    pub fmu: PathBuf,
    /// Seed of the FMU's sensor noise.
    pub seed: i32,
    /// FMU parameters set before initialisation, by name (see `hess info HessPlant.fmu`).
    pub parameters: BTreeMap<String, f64>,
    /// Close the power balance at the terminals with the SC current (`runner/tracking.rs`).
    pub power_tracking: bool,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerConfig {
    /// The pack as the MPCs model it (Table I); copied into every MPC below.
    pub limits: HessLimits,
    /// `R̂_s,pack = r_s_cell_to_pack × R̂_s,cell`: the documented cell → pack scaling of the
    /// estimate fed back to MPC+ (paper preset: 64 mΩ / 100 mΩ = 0.64; a pack of n_s × n_p cells:
    /// n_s / n_p).
    pub r_s_cell_to_pack: f64,
    pub mpc_minus: MpcParams,
    pub mpc_plus_0p5hz: MpcParams,
    pub mpc_plus_0p05hz: MpcParams,
}

impl Default for RunConfig {
    fn default() -> Self {
        Self {
            name: "custom".into(),
            scenario: ScenarioConfig::default(),
            vehicle: Vehicle::default(),
            plant: PlantConfig::default(),
            controller: ControllerConfig::default(),
            estimator: EstimatorConfig::default(),
            baseline_tuned: None,
        }
    }
}

impl Default for ScenarioConfig {
    fn default() -> Self {
        Self {
            cycle: "manhattan".into(),
            cycles: 3,
            max_duration_s: None,
        }
    }
}

impl Default for PlantConfig {
    fn default() -> Self {
        Self {
            fmu: PathBuf::from("target/fmu/HessPlant.fmu"),
            seed: 1,
            parameters: BTreeMap::new(),
            power_tracking: true,
        }
    }
}

impl Default for ControllerConfig {
    fn default() -> Self {
        Self {
            limits: HessLimits::default(),
            r_s_cell_to_pack: 0.64,
            mpc_minus: MpcParams::mpc_minus(),
            mpc_plus_0p5hz: MpcParams::mpc_plus_0p5hz(),
            mpc_plus_0p05hz: MpcParams::mpc_plus_0p05hz(),
        }
    }
}

impl RunConfig {
    /// Parse TOML text (`source` names the file in errors) and check every value.
    pub fn from_toml(source: &str, text: &str) -> Result<Self, String> {
        let mut cfg: RunConfig = toml::from_str(text).map_err(|e| format!("{source}: {e}"))?;
        cfg.controller.apply_limits();
        cfg.validate().map_err(|e| format!("{source}: {e}"))?;
        Ok(cfg)
    }

    pub fn from_file(path: &std::path::Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("cannot read config {}: {e}", path.display()))?;
        Self::from_toml(&path.display().to_string(), &text)
    }

    pub fn validate(&self) -> Result<(), String> {
        if self.scenario.cycles == 0 || self.scenario.cycles > 1000 {
            return Err(format!(
                "scenario.cycles = {}: must be in 1..=1000",
                self.scenario.cycles
            ));
        }
        if let Some(d) = self.scenario.max_duration_s
            && !(d.is_finite() && d > 0.0)
        {
            return Err(format!(
                "scenario.max_duration_s = {d}: must be finite and > 0"
            ));
        }
        self.vehicle.validate()?;
        for (name, v) in &self.plant.parameters {
            if !v.is_finite() {
                return Err(format!("plant.parameters.{name} = {v}: must be finite"));
            }
        }
        let r = self.controller.r_s_cell_to_pack;
        if !(r.is_finite() && r > 0.0) {
            return Err(format!(
                "controller.r_s_cell_to_pack = {r}: must be finite and > 0"
            ));
        }
        for (name, p) in [
            ("controller.mpc_minus", &self.controller.mpc_minus),
            ("controller.mpc_plus_0p5hz", &self.controller.mpc_plus_0p5hz),
            (
                "controller.mpc_plus_0p05hz",
                &self.controller.mpc_plus_0p05hz,
            ),
        ] {
            p.validate().map_err(|e| format!("{name}: {e}"))?;
        }
        self.estimator
            .validate()
            .map_err(|e| format!("estimator: {e}"))?;
        self.baseline_tuned_estimator()?;
        Ok(())
    }

    /// The estimator configuration of the `baseline-tuned` arm: `[baseline_tuned]` over
    /// `[estimator]`, key by key (`None` without `[baseline_tuned]`).
    pub fn baseline_tuned_estimator(&self) -> Result<Option<EstimatorConfig>, String> {
        let Some(patch) = &self.baseline_tuned else {
            return Ok(None);
        };
        let mut base = toml::Table::try_from(&self.estimator).map_err(|e| e.to_string())?;
        merge(&mut base, patch);
        let cfg: EstimatorConfig = base
            .try_into()
            .map_err(|e| format!("baseline_tuned: {e}"))?;
        cfg.validate().map_err(|e| format!("baseline_tuned: {e}"))?;
        Ok(Some(cfg))
    }
}

/// `patch` over `base`, recursively for tables.
fn merge(base: &mut toml::Table, patch: &toml::Table) {
    for (k, v) in patch {
        match (base.get_mut(k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(p)) => merge(b, p),
            _ => {
                base.insert(k.clone(), v.clone());
            }
        }
    }
}

impl ControllerConfig {
    /// Every MPC models the same pack.
    fn apply_limits(&mut self) {
        for p in [
            &mut self.mpc_minus,
            &mut self.mpc_plus_0p5hz,
            &mut self.mpc_plus_0p05hz,
        ] {
            p.limits = self.limits.clone();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_parse_and_validate() {
        let paper = RunConfig::from_toml("paper.toml", PAPER_PRESET).unwrap();
        assert_eq!(paper.name, "paper");
        assert_eq!(paper.controller.mpc_plus_0p5hz.ts, 0.2);
        let consistent =
            RunConfig::from_toml("consistent-pack.toml", CONSISTENT_PACK_PRESET).unwrap();
        assert!(consistent.controller.limits.r_s != paper.controller.limits.r_s);
    }

    #[test]
    fn unknown_keys_and_bad_values_are_named() {
        let e = RunConfig::from_toml("x.toml", "[scenario]\ncycels = 3\n").unwrap_err();
        assert!(e.contains("cycels"), "{e}");
        let e = RunConfig::from_toml("x.toml", "[scenario]\ncycles = 0\n").unwrap_err();
        assert!(e.contains("scenario.cycles"), "{e}");
        let e = RunConfig::from_toml("x.toml", "[vehicle]\nmass_kg = -1.0\n").unwrap_err();
        assert!(e.contains("vehicle.mass_kg"), "{e}");
        let e =
            RunConfig::from_toml("x.toml", "[controller]\nr_s_cell_to_pack = 0.0\n").unwrap_err();
        assert!(e.contains("r_s_cell_to_pack"), "{e}");
        let e = RunConfig::from_toml("x.toml", "[controller.limits]\nc_sc = -63.0\n").unwrap_err();
        assert!(e.contains("c_sc"), "{e}");
        let e = RunConfig::from_toml("x.toml", "name = \"unterminated\n").unwrap_err();
        assert!(e.contains("x.toml"), "{e}");
    }
}
