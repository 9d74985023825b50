//! `hess sweep --config FILE` (the trade-off study, or one shard of it) and
//! `hess sweep merge PARTIAL... --out DIR`.

use std::path::PathBuf;
use std::time::Instant;

use clap::{Args as ClapArgs, Subcommand};

use crate::sweep::{self, ExecOptions, Outcome, Shard, SweepConfig, SweepSummary};

#[derive(ClapArgs, Debug)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct Args {
    #[command(subcommand)]
    pub action: Option<Action>,
    /// Sweep configuration (TOML; see `presets/sweep-paper.toml`).
    #[arg(long, required = true)]
    pub config: Option<PathBuf>,
    /// Output folder.
    #[arg(long, default_value = "out/sweep")]
    pub out: PathBuf,
    /// Worker threads (default: one per core).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Run only the K-th of N slices of the grid (runs with index % N == K − 1) and write a
    /// partial result file for `hess sweep merge`.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
    /// Plant FMU (overrides `plant.fmu` of the base configuration).
    #[arg(long)]
    pub fmu: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Run even when the pre-flight check finds that a storage would leave the FMU's range.
    #[arg(long)]
    pub no_preflight: bool,
}

#[derive(Subcommand, Debug)]
pub enum Action {
    /// Combine the partial result files of every shard into the table a single run gives
    Merge(MergeArgs),
}

#[derive(ClapArgs, Debug)]
pub struct MergeArgs {
    /// Partial result files (`sweep.part-K-of-N.json`).
    #[arg(required = true)]
    pub partials: Vec<PathBuf>,
    /// Output folder.
    #[arg(long, default_value = "out/sweep")]
    pub out: PathBuf,
}

pub fn run(args: &Args) -> Result<(), String> {
    if let Some(Action::Merge(m)) = &args.action {
        let s = sweep::merge_files(&m.partials, &m.out)?;
        print_summary(&s, None, &m.out);
        return Ok(());
    }
    let config = args.config.as_ref().ok_or("--config FILE is required")?;
    let mut cfg = SweepConfig::from_file(config)?;
    if let Some(fmu) = &args.fmu {
        cfg.base.plant.fmu = fmu.clone();
    }
    if args.threads == Some(0) {
        return Err("--threads 0: give at least one thread".into());
    }
    let shard = args
        .shard
        .as_deref()
        .map_or(Ok(Shard::WHOLE), Shard::parse)?;
    let opts = ExecOptions {
        threads: args.threads,
        shard,
        quiet: args.quiet,
    };
    if !args.no_preflight {
        preflight(&cfg)?;
    }
    let started = Instant::now();
    let outcome = sweep::run(&cfg, &opts, &args.out)?;
    let wall = started.elapsed().as_secs_f64();
    let threads = args.threads.unwrap_or_else(rayon::current_num_threads);
    match outcome {
        Outcome::Complete(s) => print_summary(&s, Some((wall, threads)), &args.out),
        Outcome::Partial(path) => println!(
            "shard {}/{}: {} ({wall:.1} s wall, {threads} threads)",
            shard.number,
            shard.count,
            path.display()
        ),
    }
    Ok(())
}

/// The pre-flight check of the base experiment over the sweep's run length (the noise levels
/// and injection amplitudes do not change the charge the run needs).
fn preflight(cfg: &SweepConfig) -> Result<(), String> {
    let plant = &cfg.base.plant;
    if !plant.fmu.is_file() {
        return Ok(()); // the run reports the missing FMU
    }
    let (demand, grid) = sweep::grid::build(cfg)?;
    let params = crate::runner::plant::effective_parameters(&plant.fmu, &plant.parameters)?;
    let check = crate::runner::preflight::check(
        &demand,
        grid.duration_s,
        &params,
        &cfg.base.controller.limits,
    )?;
    for w in &check.warnings {
        eprintln!("warning: pre-flight check: {w}");
    }
    check.refusal.map_or(Ok(()), Err)
}

fn print_summary(s: &SweepSummary, wall: Option<(f64, usize)>, out: &std::path::Path) {
    println!(
        "\nhess sweep: {} runs of {} s{}{}",
        s.runs,
        s.duration_s,
        wall.map_or(String::new(), |(w, n)| format!(
            ", {w:.1} s wall on {n} threads"
        )),
        if s.failed_runs > 0 {
            format!(", {} stopped early", s.failed_runs)
        } else {
            String::new()
        }
    );
    println!(
        "{:>7} {:>12} {:>20} {:>20}",
        "noise", "point", "R_s RMS mΩ (±95 %)", "loss kJ (±95 %)"
    );
    for p in &s.points {
        let point = match p.kind {
            sweep::grid::RunKind::MpcMinus => "MPC−".to_string(),
            sweep::grid::RunKind::MpcPlus => format!("{} A", p.i_ex_a),
        };
        println!(
            "{:>6.0}% {:>12} {:>20} {:>20}",
            100.0 * p.noise_level,
            point,
            crate::report::stats::pm(&p.r_s_rms_mohm, 2),
            crate::report::stats::pm(&p.loss_kj, 2),
        );
    }
    for k in &s.knees {
        println!(
            "knee at {:.0} % noise: {}",
            100.0 * k.noise_level,
            k.knee_i_ex_a.map_or("none".into(), |v| format!("{v} A"))
        );
    }
    println!(
        "knee {} across noise levels (paper: 6 A at every level)",
        if s.knee_stable {
            "stable"
        } else {
            "not stable"
        }
    );
    println!("report: {}", out.join("sweep.md").display());
}
