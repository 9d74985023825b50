//! The configuration of an experiment (`hess run --config FILE`), as TOML. Every section has
//! defaults; unknown keys are refused with the key's name, and every value is range-checked with
//! a message naming the field. The presets in `presets/` (`paper.toml`, `consistent-pack.toml`)
//! are complete files a user can copy and edit.

use std::collections::BTreeMap;
use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::control::{HessLimits, MpcParams};
use crate::estimation::{EstimatorConfig, Switching};
use crate::scenario::{DemandProfile, DriveCycle, PowerLog, Vehicle};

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
    /// The sequential estimator as tuned (`hess tune`, the same procedure and budget):
    /// `[estimator]` keys that differ for the SIC arms (`sic`, `sic-convergence`). The baselines
    /// keep theirs. Absent: the SIC arms read `[estimator]` as it is.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sequential_tuned: Option<toml::Table>,
    /// The rest of the identification study's tunings (`hess tune --estimator E --recording R`):
    /// `[tuned.<estimator>_on_<recording>]` (`joint_on_baseline`, `joint_on_sic`,
    /// `multiscale_on_sic`, `sequential_on_baseline`), each `[estimator]` keys over
    /// `[estimator]`. The study's other two are `[baseline_tuned]` and `[sequential_tuned]`.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub tuned: BTreeMap<String, toml::Table>,
    /// How values the file did not set were resolved (printed as comments by `--print-config`).
    #[serde(skip)]
    pub notes: Vec<String>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ScenarioConfig {
    /// A built-in cycle (`manhattan`, `nybus`, `cbdbus`) or a path to a CSV speed trace
    /// (`time_s` and `speed_mps`, `speed_kmh` or `speed_mph`, optionally `grade_percent`).
    pub cycle: String,
    /// A measured power log (`time_s,power_kw` CSV) used as the demand instead of `cycle` (no
    /// vehicle model); one log is one "cycle".
    #[serde(skip_serializing_if = "Option::is_none")]
    pub demand: Option<String>,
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
            estimator: EstimatorConfig {
                sequencer: crate::estimation::SequencerConfig {
                    switching: PAPER_SWITCHING,
                    ..Default::default()
                },
                ..Default::default()
            },
            baseline_tuned: None,
            sequential_tuned: None,
            tuned: BTreeMap::new(),
            notes: Vec::new(),
        }
    }
}

impl Default for ScenarioConfig {
    fn default() -> Self {
        Self {
            cycle: "manhattan".into(),
            demand: None,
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

/// The paper's rule: one drive cycle per timed step of the SIC sequence, whatever the cycle.
pub const PAPER_SWITCHING: Switching = Switching::Cycles {
    step1_cycles: 1.0,
    step2_cycles: 1.0,
};

/// `table` laid over the built-in preset its `base` key names (without the key), or as it is.
fn with_base(source: &str, mut table: toml::Table) -> Result<toml::Table, String> {
    let Some(base) = table.remove("base") else {
        return Ok(table);
    };
    let text = match base.as_str() {
        Some("paper") => PAPER_PRESET,
        Some("consistent-pack") => CONSISTENT_PACK_PRESET,
        _ => {
            return Err(format!(
                "{source}: base = {base}: must be a built-in preset, \"paper\" or \"consistent-pack\""
            ));
        }
    };
    let mut merged: toml::Table = text.parse().map_err(|e| format!("base preset: {e}"))?;
    merge(&mut merged, &table);
    Ok(merged)
}

impl RunConfig {
    /// Parse TOML text (`source` names the file in errors), check every value and resolve the
    /// step durations given in drive cycles (the default) to seconds of the scenario's cycle.
    ///
    /// A file may start from a built-in preset with `base = "paper"` (or `"consistent-pack"`):
    /// its tables are laid over that preset's, key by key, so it sets only what differs.
    pub fn from_toml(source: &str, text: &str) -> Result<Self, String> {
        let table: toml::Table = text.parse().map_err(|e| format!("{source}: {e}"))?;
        let table = with_base(source, table)?;
        let mut cfg: RunConfig = table
            .clone()
            .try_into()
            .map_err(|e| format!("{source}: {e}"))?;
        // A `[estimator.sequencer]` table without `switching` would otherwise get the
        // estimator's own default (seconds of the Manhattan cycle), not the paper's rule.
        let switching_set = table
            .get("estimator")
            .and_then(|e| e.get("sequencer"))
            .and_then(|s| s.get("switching"))
            .is_some();
        let scenario = table.get("scenario");
        if scenario.is_some_and(|s| s.get("cycle").is_some() && s.get("demand").is_some()) {
            return Err(format!(
                "{source}: scenario: set `cycle` (a speed trace) or `demand` (a power log), not both"
            ));
        }
        if !switching_set {
            cfg.estimator.sequencer.switching = PAPER_SWITCHING;
        }
        cfg.controller.apply_limits();
        cfg.validate().map_err(|e| format!("{source}: {e}"))?;
        cfg.resolve_step_durations()
            .map_err(|e| format!("{source}: {e}"))?;
        Ok(cfg)
    }

    /// The resolved configuration as TOML, with the notes on resolved values as leading comments.
    pub fn to_toml_with_notes(&self) -> Result<String, String> {
        let body = toml::to_string(self).map_err(|e| e.to_string())?;
        let notes: String = self.notes.iter().map(|n| format!("# {n}\n")).collect();
        Ok(format!("{notes}{body}"))
    }

    /// The power demand of the scenario, repeated over `scenario.cycles`.
    pub fn demand(&self) -> Result<DemandProfile, String> {
        let cycles = self.scenario.cycles;
        if let Some(log) = &self.scenario.demand {
            let log = PowerLog::load(log).map_err(|e| format!("scenario.demand: {e}"))?;
            return Ok(DemandProfile::from_log(&log, cycles));
        }
        let cycle =
            DriveCycle::load(&self.scenario.cycle).map_err(|e| format!("scenario.cycle: {e}"))?;
        Ok(DemandProfile::new(&self.vehicle, &cycle, cycles))
    }

    /// What the demand comes from, for reports: the cycle or the power log.
    pub fn scenario_label(&self) -> String {
        match &self.scenario.demand {
            Some(log) => format!("power log `{log}`"),
            None => format!("cycle `{}`", self.scenario.cycle),
        }
    }

    /// Turn step durations given in drive cycles into seconds of this scenario's cycle (a no-op
    /// when they are in seconds already), noting how.
    pub fn resolve_step_durations(&mut self) -> Result<(), String> {
        let switching = self.estimator.sequencer.switching;
        if let Switching::Cycles {
            step1_cycles,
            step2_cycles,
        } = switching
        {
            let cycle_s = self.demand()?.cycle_duration();
            self.estimator.sequencer.switching = switching.resolved(cycle_s);
            self.notes.push(format!(
                "estimator.sequencer.switching: step1_cycles = {step1_cycles}, step2_cycles = \
                 {step2_cycles} of the {cycle_s} s {} (the paper: one cycle per step)",
                self.scenario_label()
            ));
        }
        Ok(())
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
        self.sic_estimator()?;
        for key in self.tuned.keys() {
            if !STUDY_TUNED_KEYS.contains(&key.as_str()) {
                return Err(format!(
                    "[tuned.{key}]: unknown section (known: {})",
                    STUDY_TUNED_KEYS.join(", ")
                ));
            }
            self.tuned_estimator(&format!("tuned.{key}"))?;
        }
        Ok(())
    }

    /// The estimator configuration of a tuned section by its name (`baseline_tuned`,
    /// `sequential_tuned` or `tuned.<key>`): the section over `[estimator]`, `None` when the file
    /// has no such section.
    pub fn tuned_estimator(&self, section: &str) -> Result<Option<EstimatorConfig>, String> {
        let patch = match section {
            "baseline_tuned" => self.baseline_tuned.as_ref(),
            "sequential_tuned" => self.sequential_tuned.as_ref(),
            _ => section
                .strip_prefix("tuned.")
                .and_then(|k| self.tuned.get(k)),
        };
        patch
            .map(|p| self.patched_estimator(section, p))
            .transpose()
    }

    /// The estimator configuration of the `baseline-tuned` arm: `[baseline_tuned]` over
    /// `[estimator]`, key by key (`None` without `[baseline_tuned]`).
    pub fn baseline_tuned_estimator(&self) -> Result<Option<EstimatorConfig>, String> {
        self.baseline_tuned
            .as_ref()
            .map(|patch| self.patched_estimator("baseline_tuned", patch))
            .transpose()
    }

    /// The estimator configuration of the SIC arms: `[sequential_tuned]` over `[estimator]`, key
    /// by key, or `[estimator]` without it.
    pub fn sic_estimator(&self) -> Result<EstimatorConfig, String> {
        match &self.sequential_tuned {
            Some(patch) => self.patched_estimator("sequential_tuned", patch),
            None => Ok(self.estimator.clone()),
        }
    }

    fn patched_estimator(
        &self,
        section: &str,
        patch: &toml::Table,
    ) -> Result<EstimatorConfig, String> {
        let mut base = toml::Table::try_from(&self.estimator).map_err(|e| e.to_string())?;
        merge(&mut base, patch);
        let cfg: EstimatorConfig = base.try_into().map_err(|e| format!("{section}: {e}"))?;
        cfg.validate().map_err(|e| format!("{section}: {e}"))?;
        Ok(cfg)
    }
}

/// The sections `[tuned.<key>]` may have.
pub const STUDY_TUNED_KEYS: [&str; 4] = [
    "joint_on_baseline",
    "joint_on_sic",
    "multiscale_on_sic",
    "sequential_on_baseline",
];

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

    fn step_seconds(cfg: &RunConfig) -> (f64, f64) {
        match cfg.estimator.sequencer.switching {
            Switching::Durations { step1_s, step2_s } => (step1_s, step2_s),
            other => panic!("not resolved to seconds: {other:?}"),
        }
    }

    #[test]
    fn step_durations_follow_the_cycle() {
        let one_cycle = |name: &str| DriveCycle::load(name).unwrap().duration();
        // The presets and a file that sets nothing: one cycle of the configured cycle per step.
        let paper = RunConfig::from_toml("paper.toml", PAPER_PRESET).unwrap();
        assert_eq!(
            step_seconds(&paper),
            (one_cycle("manhattan"), one_cycle("manhattan"))
        );
        let consistent =
            RunConfig::from_toml("consistent-pack.toml", CONSISTENT_PACK_PRESET).unwrap();
        assert_eq!(step_seconds(&consistent), step_seconds(&paper));
        for text in [
            "[scenario]\ncycle = \"nybus\"\n",
            "[scenario]\ncycle = \"nybus\"\n[estimator.sequencer.step1]\nwindow_s = 40.0\nmax_rel_change = 0.01\nmax_rel_std = 0.01\n",
        ] {
            let cfg = RunConfig::from_toml("x.toml", text).unwrap();
            assert_eq!(
                step_seconds(&cfg),
                (one_cycle("nybus"), one_cycle("nybus")),
                "{text}"
            );
            assert!(
                cfg.to_toml_with_notes()
                    .unwrap()
                    .starts_with("# estimator.sequencer.switching")
            );
        }
        let cfg = RunConfig::from_toml(
            "x.toml",
            "[scenario]\ncycle = \"cbdbus\"\n[estimator.sequencer.switching]\nmode = \"cycles\"\nstep1_cycles = 2\nstep2_cycles = 0.5\n",
        )
        .unwrap();
        let c = one_cycle("cbdbus");
        assert_eq!(step_seconds(&cfg), (2.0 * c, 0.5 * c));
        // Old files in seconds keep loading, unchanged, and their output reloads to the same.
        let cfg = RunConfig::from_toml(
            "x.toml",
            "[scenario]\ncycle = \"nybus\"\n[estimator.sequencer.switching]\nmode = \"durations\"\nstep1_s = 1089.0\nstep2_s = 700\n",
        )
        .unwrap();
        assert_eq!(step_seconds(&cfg), (1089.0, 700.0));
        let again = RunConfig::from_toml("out.toml", &cfg.to_toml_with_notes().unwrap()).unwrap();
        assert_eq!(step_seconds(&again), (1089.0, 700.0));
        // Bad values name the key.
        let e = RunConfig::from_toml(
            "x.toml",
            "[estimator.sequencer.switching]\nmode = \"cycles\"\nstep1_cycles = 0\nstep2_cycles = 1\n",
        )
        .unwrap_err();
        assert!(e.contains("step1_cycles"), "{e}");
        let e = RunConfig::from_toml(
            "x.toml",
            "[estimator.sequencer.switching]\nmode = \"cycles\"\nstep1_s = 10\nstep2_cycles = 1\n",
        )
        .unwrap_err();
        assert!(e.contains("step1_s") && e.contains("x.toml"), "{e}");
    }

    #[test]
    fn baseline_tuned_patches_the_estimator_key_by_key_and_names_bad_keys() {
        let paper = RunConfig::from_toml("paper.toml", PAPER_PRESET).unwrap();
        let tuned = paper
            .baseline_tuned_estimator()
            .unwrap()
            .expect("the preset has it");
        assert_ne!(
            tuned.multiscale.max_rel_step,
            paper.estimator.multiscale.max_rel_step
        );
        // Keys it does not set come from [estimator] (the preset's sensor noise, not the default).
        assert_eq!(
            tuned.model.v_noise_std_v,
            paper.estimator.model.v_noise_std_v
        );
        let bad = format!("{PAPER_PRESET}\n[baseline_tuned.step9]\nx = 1.0\n");
        let e = RunConfig::from_toml("bad.toml", &bad).unwrap_err();
        assert!(e.contains("baseline_tuned") && e.contains("step9"), "{e}");
        // The same for the SIC arms' section, and it leaves the baselines' values alone.
        let sic = paper.sic_estimator().unwrap();
        assert_ne!(sic.step2.tau_rw_s, paper.estimator.step2.tau_rw_s);
        assert_eq!(sic.model.v_noise_std_v, paper.estimator.model.v_noise_std_v);
        let bad = PAPER_PRESET.replace("tau_rw_s = 5.613e-3", "tau_rw_s = -1.0");
        assert_ne!(
            bad, PAPER_PRESET,
            "the preset's [sequential_tuned] sets tau_rw_s"
        );
        let e = RunConfig::from_toml("bad.toml", &bad).unwrap_err();
        assert!(
            e.contains("sequential_tuned") && e.contains("tau_rw_s"),
            "{e}"
        );
        // The study's sections: each known one patches, an unknown one is named.
        for key in STUDY_TUNED_KEYS {
            let c = paper.tuned_estimator(&format!("tuned.{key}")).unwrap();
            assert!(c.is_some_and(|c| c != paper.estimator), "{key}");
        }
        let bad = format!("{PAPER_PRESET}\n[tuned.joint_on_moon.joint]\nr_scale = 1.0\n");
        let e = RunConfig::from_toml("bad.toml", &bad).unwrap_err();
        assert!(
            e.contains("[tuned.joint_on_moon]") && e.contains("joint_on_sic"),
            "{e}"
        );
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
