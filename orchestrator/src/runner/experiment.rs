//! An experiment: the arms of the paper's comparison, built from a [`RunConfig`], run in
//! parallel (each arm owns its FMU instance, so results do not depend on the thread count), and
//! their time series written as CSV.
//!
//! | arm | controller | estimator | length |
//! |---|---|---|---|
//! | `mpc-minus` | MPC− | none (nominal R_s) | 1 cycle |
//! | `mpc-plus-0.5hz` | MPC+ 0.5 Hz | none (nominal R_s) | 1 cycle |
//! | `mpc-plus-0.05hz` | MPC+ 0.05 Hz | none (nominal R_s) | 1 cycle |
//! | `mpc-minus-0.2s` | MPC− with the T_s and λ1 of MPC+ 0.5 Hz | none | 1 cycle |
//! | `sic` | MPC+ 0.5 Hz → MPC+ 0.05 Hz → MPC−, following the estimator | sequential (`[sequential_tuned]` over `[estimator]`), R̂_s fed back | `cycles` |
//! | `sic-convergence` | as `sic`, each step switched when its convergence test passes | sequential | `cycles` |
//! | `baseline` | MPC− | multi-scale EKF as described (`[estimator]`) | `cycles` |
//! | `baseline-tuned` | MPC− | multi-scale EKF as tuned (`[baseline_tuned]`, if set) | `cycles` |
//!
//! The one-cycle arms compare energy from the same initial state (the paper's Figs. 4–6). The
//! paper's MPC+ 0.5 Hz differs from its MPC− in three ways at once (injection, T_s = 0.2 s,
//! λ1 = 20); `mpc-minus-0.2s` differs from it only by the injection, so the pair isolates what
//! the injection costs (for 0.05 Hz, MPC− already has the same T_s and λ1).

use std::io::Write;
use std::path::Path;

use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use rayon::prelude::*;

use crate::estimation::Switching;
use crate::scenario::DemandProfile;

use super::closed_loop::{ArmResult, ArmSpec, ControllerPlan, EstimatorKind, run_arm};
use super::config::RunConfig;

pub const ENERGY_ARMS: [&str; 4] = [
    "mpc-minus",
    "mpc-plus-0.5hz",
    "mpc-plus-0.05hz",
    "mpc-minus-0.2s",
];

/// Index of the `sic` arm in [`arm_specs`].
const SIC_ARM: usize = 4;

pub fn arm_specs(cfg: &RunConfig) -> Result<(DemandProfile, Vec<ArmSpec>), String> {
    let demand = cfg.demand()?;
    let mut resolved;
    let cfg = if matches!(cfg.estimator.sequencer.switching, Switching::Cycles { .. }) {
        resolved = cfg.clone();
        resolved.resolve_step_durations()?;
        &resolved
    } else {
        cfg
    };
    let limit = |d: f64| cfg.scenario.max_duration_s.map_or(d, |m| m.min(d));
    let one_cycle = limit(demand.cycle_duration());
    let all_cycles = limit(demand.duration());
    let c = &cfg.controller;
    let base = |name: &str,
                duration_s: f64,
                controllers: ControllerPlan,
                estimator: EstimatorKind| ArmSpec {
        name: name.into(),
        fmu: cfg.plant.fmu.clone(),
        plant_start_values: cfg
            .plant
            .parameters
            .iter()
            .map(|(k, v)| (k.clone(), *v))
            .collect(),
        seed: cfg.plant.seed,
        demand: demand.clone(),
        duration_s,
        controllers,
        estimator,
        estimator_config: cfg.estimator.clone(),
        feed_back_r_s: estimator == EstimatorKind::Sequential,
        r_s_cell_to_pack: c.r_s_cell_to_pack,
        power_tracking: cfg.plant.power_tracking,
    };
    let specs = vec![
        base(
            ENERGY_ARMS[0],
            one_cycle,
            ControllerPlan::Fixed(Box::new(c.mpc_minus.clone())),
            EstimatorKind::None,
        ),
        base(
            ENERGY_ARMS[1],
            one_cycle,
            ControllerPlan::Fixed(Box::new(c.mpc_plus_0p5hz.clone())),
            EstimatorKind::None,
        ),
        base(
            ENERGY_ARMS[2],
            one_cycle,
            ControllerPlan::Fixed(Box::new(c.mpc_plus_0p05hz.clone())),
            EstimatorKind::None,
        ),
        base(
            ENERGY_ARMS[3],
            one_cycle,
            ControllerPlan::Fixed(Box::new(minus_like(&c.mpc_minus, &c.mpc_plus_0p5hz))),
            EstimatorKind::None,
        ),
        base(
            "sic",
            all_cycles,
            ControllerPlan::BySequentialStep(Box::new([
                c.mpc_plus_0p5hz.clone(),
                c.mpc_plus_0p05hz.clone(),
                c.mpc_minus.clone(),
            ])),
            EstimatorKind::Sequential,
        ),
        base(
            "baseline",
            all_cycles,
            ControllerPlan::Fixed(Box::new(c.mpc_minus.clone())),
            EstimatorKind::MultiScale,
        ),
    ];
    let mut specs = specs;
    specs[SIC_ARM].estimator_config = cfg.sic_estimator()?;
    // The paper suggests switching to MPC− once steps 1–2 have converged, to save energy (its
    // Sec. IV-C): this arm measures what that saves and costs in accuracy (unless the
    // configuration already switches on convergence).
    if !matches!(cfg.estimator.sequencer.switching, Switching::Convergence) {
        let mut arm = specs[SIC_ARM].clone();
        arm.name = "sic-convergence".into();
        arm.estimator_config.sequencer.switching = Switching::Convergence;
        specs.push(arm);
    }
    if let Some(tuned) = cfg.baseline_tuned_estimator()? {
        let mut arm = base(
            "baseline-tuned",
            all_cycles,
            ControllerPlan::Fixed(Box::new(c.mpc_minus.clone())),
            EstimatorKind::MultiScale,
        );
        arm.estimator_config = tuned;
        specs.push(arm);
    }
    Ok((demand, specs))
}

/// MPC− with the sample time and λ1 of `plus` (the control arm of the injection's energy cost).
fn minus_like(
    minus: &crate::control::MpcParams,
    plus: &crate::control::MpcParams,
) -> crate::control::MpcParams {
    crate::control::MpcParams {
        ts: plus.ts,
        lambda1: plus.lambda1,
        ..minus.clone()
    }
}

/// Which timing convention the arms run with (`hess run --timing`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Timing {
    /// The closed loop of `closed_loop.rs`: the command decided at t_k is applied from t_k.
    #[default]
    Loop,
    /// The controller FMU's convention (`fmu_timing.rs`): one-sample delay, measurements before
    /// the switch; agrees sample for sample with `HessSystem.ssp`.
    Fmu,
}

/// Run every arm (in parallel, with progress bars unless `quiet`).
pub fn run_arms(specs: &[ArmSpec], quiet: bool) -> Vec<ArmResult> {
    run_arms_timed(specs, quiet, Timing::Loop)
}

/// [`run_arms`] with a choice of timing convention.
pub fn run_arms_timed(specs: &[ArmSpec], quiet: bool, timing: Timing) -> Vec<ArmResult> {
    let multi = MultiProgress::new();
    if quiet {
        multi.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let style = ProgressStyle::with_template(
        "{prefix:>16} [{bar:40}] {pos:>6}/{len} s simulated  eta {eta}",
    )
    .unwrap_or_else(|_| ProgressStyle::default_bar())
    .progress_chars("=> ");
    let bars: Vec<ProgressBar> = specs
        .iter()
        .map(|s| {
            let bar = multi.add(ProgressBar::new(s.duration_s.ceil() as u64));
            bar.set_style(style.clone());
            bar.set_prefix(s.name.clone());
            bar
        })
        .collect();
    let results: Vec<ArmResult> = specs
        .par_iter()
        .zip(bars.par_iter())
        .map(|(spec, bar)| {
            let r = match timing {
                Timing::Loop => run_arm(spec, |t| bar.set_position(t as u64)),
                Timing::Fmu => super::fmu_timing::run_arm(spec, |t| bar.set_position(t as u64)),
            };
            bar.finish();
            r
        })
        .collect();
    results
}

/// Write an arm's samples, its applied input table and the plant set-up needed to replay it.
pub fn write_arm(dir: &Path, spec: &ArmSpec, r: &ArmResult) -> Result<(), String> {
    let dir = dir.join(&spec.name);
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let path = dir.join("samples.csv");
    let mut w = csv::Writer::from_path(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    for s in &r.samples {
        w.serialize(s)
            .map_err(|e| format!("{}: {e}", path.display()))?;
    }
    w.flush().map_err(|e| format!("{}: {e}", path.display()))?;
    // Inputs in fmpy's input-table form: a step change is two rows at the same time (a jump),
    // so the table held over each step is exact under linear interpolation.
    let path = dir.join("applied_inputs.csv");
    let mut f = std::io::BufWriter::new(
        std::fs::File::create(&path).map_err(|e| format!("{}: {e}", path.display()))?,
    );
    let io = |e: std::io::Error| format!("{}: {e}", path.display());
    writeln!(f, "time,i_b,i_sc").map_err(io)?;
    for (k, a) in r.applied.iter().enumerate() {
        writeln!(f, "{:?},{:?},{:?}", a.t, a.i_b, a.i_sc).map_err(io)?;
        let end = r
            .applied
            .get(k + 1)
            .map_or(a.t + r.samples.get(k).map_or(0.0, |s| s.h), |n| n.t);
        writeln!(f, "{:?},{:?},{:?}", end, a.i_b, a.i_sc).map_err(io)?;
    }
    f.flush().map_err(io)?;
    let plant = serde_json::json!({
        "fmu": spec.fmu,
        "seed": spec.seed,
        "start_values": spec.plant_start_values.iter().cloned().collect::<std::collections::BTreeMap<_, _>>(),
        "step_times": r.applied.iter().map(|a| a.t).collect::<Vec<_>>(),
        "stop_time": r.applied.last().map(|a| a.t).unwrap_or(0.0) + r.samples.last().map_or(0.0, |s| s.h),
    });
    let path = dir.join("plant.json");
    std::fs::write(
        &path,
        serde_json::to_string_pretty(&plant).unwrap_or_default(),
    )
    .map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(())
}
