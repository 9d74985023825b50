//! Run a shard of the grid on a rayon pool of the requested size. Each run opens its own FMU
//! instance and shares nothing with the others, and the rows are collected in grid order
//! (rayon's indexed collect), never in completion order: the result does not depend on the
//! thread count or on scheduling.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;

use crate::runner::{ControllerPlan, run_arm};
use crate::scenario::DemandProfile;

use super::config::SweepConfig;
use super::grid::{Grid, GridRun, Shard, arm_spec};
use super::row::RunRow;

pub struct ExecOptions {
    /// Worker threads; `None`: one per core.
    pub threads: Option<usize>,
    pub shard: Shard,
    pub quiet: bool,
}

pub fn run_shard(
    cfg: &SweepConfig,
    demand: &DemandProfile,
    grid: &Grid,
    opts: &ExecOptions,
) -> Result<Vec<RunRow>, String> {
    let mine: Vec<&GridRun> = grid
        .runs
        .iter()
        .filter(|r| opts.shard.contains(r.index))
        .collect();
    let specs: Vec<_> = mine
        .iter()
        .map(|r| arm_spec(cfg, demand, grid, r))
        .collect();
    // Progress in controller samples, not simulated seconds: an MPC+ second (T_s = 0.2 s) costs
    // five MPC− seconds, and the ETA should know.
    let sample_time = |s: &crate::runner::ArmSpec| match &s.controllers {
        ControllerPlan::Fixed(p) => p.ts,
        ControllerPlan::BySequentialStep(p) => p[0].ts,
    };
    let total: u64 = specs
        .iter()
        .map(|s| (s.duration_s / sample_time(s)).ceil() as u64)
        .sum();
    let bar = ProgressBar::new(total);
    if opts.quiet {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    bar.set_style(
        ProgressStyle::with_template(
            "sweep [{bar:40}] {percent:>3}% {msg}  elapsed {elapsed_precise}  eta {eta_precise}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    let done = std::sync::atomic::AtomicUsize::new(0);
    let n_runs = specs.len();
    bar.set_message(format!("0/{n_runs} runs"));
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = opts.threads {
        builder = builder.num_threads(n);
    }
    let pool = builder
        .build()
        .map_err(|e| format!("cannot start the thread pool: {e}"))?;
    let rows: Vec<RunRow> = pool.install(|| {
        mine.par_iter()
            .zip(specs.par_iter())
            .map(|(run, spec)| {
                let ts = sample_time(spec);
                let mut reported = 0u64;
                let result = run_arm(spec, |t| {
                    let now = (t / ts).round() as u64;
                    bar.inc(now.saturating_sub(reported));
                    reported = reported.max(now);
                });
                let k = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                bar.set_message(format!("{k}/{n_runs} runs"));
                let sigma = run.noise_level * cfg.nominal_noise_std_v;
                RunRow::new(run, sigma, &spec.estimator_config, &result)
            })
            .collect()
    });
    bar.finish();
    Ok(rows)
}
