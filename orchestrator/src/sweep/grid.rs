//! The grid of runs, in one fixed order (noise level, then seed, then the MPC− baseline and the
//! amplitudes in increasing order), so that a run's index names it everywhere: in the output
//! table, in shards and in merges. Each run becomes an [`ArmSpec`] of its own.

use serde::{Deserialize, Serialize};

use crate::estimation::config::Switching;
use crate::runner::{ArmSpec, ControllerPlan, EstimatorKind};
use crate::scenario::DemandProfile;

use super::config::{PLANT_NOISE_PARAMETER, SweepConfig};

/// What a run is: the MPC− baseline or MPC+ 0.5 Hz with a fixed amplitude.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RunKind {
    /// MPC− with the multi-scale EKF (the paper's 12.5 mΩ point).
    MpcMinus,
    /// MPC+ 0.5 Hz with `I_ex` fixed, the sequential estimator held in step 1.
    MpcPlus,
}

/// One point of the grid.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GridRun {
    pub index: usize,
    pub noise_level: f64,
    pub seed: i32,
    pub kind: RunKind,
    /// 0 for MPC− (no injection).
    pub i_ex_a: f64,
}

/// The grid and what every run shares.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Grid {
    pub runs: Vec<GridRun>,
    pub duration_s: f64,
}

/// A slice of the grid: runs with `index % count == number - 1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub number: usize,
    pub count: usize,
}

impl Shard {
    pub const WHOLE: Shard = Shard {
        number: 1,
        count: 1,
    };

    /// Parse `K/N` with `1 <= K <= N`.
    pub fn parse(text: &str) -> Result<Self, String> {
        let bad = || format!("--shard {text:?}: expected K/N with 1 <= K <= N (e.g. 2/8)");
        let (k, n) = text.split_once('/').ok_or_else(bad)?;
        let number: usize = k.trim().parse().map_err(|_| bad())?;
        let count: usize = n.trim().parse().map_err(|_| bad())?;
        if number == 0 || number > count {
            return Err(bad());
        }
        Ok(Shard { number, count })
    }

    pub fn contains(&self, index: usize) -> bool {
        index % self.count == self.number - 1
    }
}

impl Grid {
    pub fn new(cfg: &SweepConfig, one_cycle_s: f64) -> Self {
        let mut runs = Vec::new();
        for &noise_level in &cfg.noise_levels {
            for &seed in &cfg.seeds {
                let mut push = |kind, i_ex_a| {
                    runs.push(GridRun {
                        index: runs.len(),
                        noise_level,
                        seed,
                        kind,
                        i_ex_a,
                    })
                };
                if cfg.baseline {
                    push(RunKind::MpcMinus, 0.0);
                }
                for &i in &cfg.i_ex_a {
                    push(RunKind::MpcPlus, i);
                }
            }
        }
        Grid {
            runs,
            duration_s: cfg.duration_s.unwrap_or(one_cycle_s),
        }
    }
}

/// The demand over the sweep's run length (whole cycles repeated as needed) and the grid.
pub fn build(cfg: &SweepConfig) -> Result<(DemandProfile, Grid), String> {
    let one = cfg.base.demand()?;
    let grid = Grid::new(cfg, one.cycle_duration());
    let cycles = (grid.duration_s / one.cycle_duration() - 1e-9)
        .ceil()
        .max(1.0) as usize;
    Ok((DemandProfile { cycles, ..one }, grid))
}

/// The closed-loop run of one grid point.
pub fn arm_spec(cfg: &SweepConfig, demand: &DemandProfile, grid: &Grid, run: &GridRun) -> ArmSpec {
    let base = &cfg.base;
    let noise_std_v = run.noise_level * cfg.nominal_noise_std_v;
    let mut plant_start_values: Vec<(String, f64)> = base
        .plant
        .parameters
        .iter()
        .filter(|(k, _)| k.as_str() != PLANT_NOISE_PARAMETER)
        .map(|(k, v)| (k.clone(), *v))
        .collect();
    plant_start_values.push((PLANT_NOISE_PARAMETER.into(), noise_std_v));
    let mut estimator_config = match run.kind {
        RunKind::MpcMinus => cfg.baseline_estimator.clone(),
        RunKind::MpcPlus => cfg.sic_estimator.clone(),
    };
    estimator_config.model.v_noise_std_v = noise_std_v;
    // Step 1 must cover the whole run; one second past its end keeps the switch out of reach.
    let step2_s = match estimator_config.sequencer.switching {
        Switching::Durations { step2_s, .. } => step2_s,
        Switching::Cycles { step2_cycles, .. } => step2_cycles * demand.cycle_duration(),
        Switching::Convergence => grid.duration_s,
    };
    estimator_config.sequencer.switching = Switching::Durations {
        step1_s: grid.duration_s + 1.0,
        step2_s,
    };
    let c = &base.controller;
    let (name, controllers, estimator, feed_back_r_s) = match run.kind {
        RunKind::MpcMinus => (
            format!("mpc-minus noise {} seed {}", run.noise_level, run.seed),
            ControllerPlan::Fixed(Box::new(c.mpc_minus.clone())),
            EstimatorKind::MultiScale,
            false,
        ),
        RunKind::MpcPlus => (
            format!(
                "mpc-plus {} A noise {} seed {}",
                run.i_ex_a, run.noise_level, run.seed
            ),
            ControllerPlan::Fixed(Box::new(
                c.mpc_plus_0p5hz.clone().with_fixed_injection(run.i_ex_a),
            )),
            EstimatorKind::Sequential,
            cfg.feed_back_r_s,
        ),
    };
    ArmSpec {
        name,
        fmu: base.plant.fmu.clone(),
        plant_start_values,
        seed: run.seed,
        demand: demand.clone(),
        duration_s: grid.duration_s,
        controllers,
        estimator,
        estimator_config,
        feed_back_r_s,
        r_s_cell_to_pack: c.r_s_cell_to_pack,
        power_tracking: base.plant.power_tracking,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_partition_the_grid() {
        for n in 1..5 {
            let mut seen = [0; 23];
            for k in 1..=n {
                let s = Shard::parse(&format!("{k}/{n}")).unwrap();
                (0..23)
                    .filter(|&i| s.contains(i))
                    .for_each(|i| seen[i] += 1);
            }
            assert!(seen.iter().all(|&c| c == 1));
        }
        for bad in ["0/2", "3/2", "1", "a/b", "1/0", ""] {
            assert!(Shard::parse(bad).unwrap_err().contains("--shard"), "{bad}");
        }
    }

    #[test]
    fn the_grid_is_ordered_noise_seed_point() {
        let cfg = SweepConfig::from_toml(
            "s",
            "i_ex_a = [1.0, 4.0]\nseeds = 2\nnoise_levels = [0.5, 2.0]",
        )
        .unwrap();
        let g = Grid::new(&cfg, 100.0);
        assert_eq!(g.runs.len(), 2 * 2 * 3);
        assert_eq!(g.duration_s, 100.0);
        assert!(g.runs.iter().enumerate().all(|(k, r)| r.index == k));
        assert_eq!(g.runs[0].kind, RunKind::MpcMinus);
        assert_eq!((g.runs[2].i_ex_a, g.runs[2].seed), (4.0, 1));
        assert_eq!((g.runs[3].seed, g.runs[6].noise_level), (2, 2.0));
        let spec = arm_spec(
            &cfg,
            &DemandProfile {
                dt: 1.0,
                p_kw: vec![0.0; 100],
                cycles: 1,
            },
            &g,
            &g.runs[7],
        );
        let noise = spec
            .plant_start_values
            .iter()
            .find(|(k, _)| k == PLANT_NOISE_PARAMETER)
            .unwrap()
            .1;
        assert_eq!(noise, 0.002);
        assert_eq!(spec.estimator_config.model.v_noise_std_v, 0.002);
        assert_eq!(spec.estimator, EstimatorKind::Sequential);
    }
}
