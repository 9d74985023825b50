//! `hess run --config FILE` and `hess reproduce`: run the experiment's arms over the plant FMU,
//! write the time series, the summary, the figures and the report, and print a one-screen summary.

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Args as ClapArgs;

use crate::report::reproduce::{Summary, write_report};
use crate::runner::config::{PAPER_PRESET, RunConfig};
use crate::runner::experiment::{Timing, arm_specs, run_arms_timed, write_arm};

#[derive(ClapArgs, Debug)]
pub struct RunArgs {
    /// Experiment configuration (TOML; see `presets/`).
    #[arg(long)]
    pub config: PathBuf,
    /// Output folder.
    #[arg(long, default_value = "out/run")]
    pub out: PathBuf,
    /// Plant FMU (overrides `plant.fmu` of the configuration).
    #[arg(long)]
    pub fmu: Option<PathBuf>,
    /// Print the complete resolved configuration as TOML and exit.
    #[arg(long)]
    pub print_config: bool,
    /// No progress bars.
    #[arg(long)]
    pub quiet: bool,
    /// Timing convention: `loop` (the command decided at t_k applies from t_k) or `fmu` (the
    /// controller FMU's: one-sample delay; agrees sample for sample with HessSystem.ssp). The
    /// `mpc-minus-0.2s` arm runs as MPC- with its own T_s and lambda1 under both.
    #[arg(long, value_enum, default_value = "loop")]
    pub timing: Timing,
}

#[derive(ClapArgs, Debug)]
pub struct ReproduceArgs {
    /// Output folder.
    #[arg(long, default_value = "out/reproduce")]
    pub out: PathBuf,
    /// Plant FMU (default: `target/fmu/HessPlant.fmu`).
    #[arg(long)]
    pub fmu: Option<PathBuf>,
    /// Stop every run after this many seconds (a quick look; the paper's figures need whole cycles).
    #[arg(long)]
    pub max_duration: Option<f64>,
    /// No progress bars.
    #[arg(long)]
    pub quiet: bool,
}

pub fn run(args: &RunArgs) -> Result<(), String> {
    let mut cfg = RunConfig::from_file(&args.config)?;
    if let Some(fmu) = &args.fmu {
        cfg.plant.fmu = fmu.clone();
    }
    if args.print_config {
        print!("{}", toml::to_string(&cfg).map_err(|e| e.to_string())?);
        return Ok(());
    }
    experiment_timed(cfg, &args.out, args.quiet, args.timing).map(|_| ())
}

pub fn reproduce(args: &ReproduceArgs) -> Result<(), String> {
    let mut cfg = RunConfig::from_toml("presets/paper.toml (built in)", PAPER_PRESET)?;
    if let Some(fmu) = &args.fmu {
        cfg.plant.fmu = fmu.clone();
    }
    if let Some(d) = args.max_duration {
        cfg.scenario.max_duration_s = Some(d);
        cfg.validate()?;
    }
    experiment(cfg, &args.out, args.quiet).map(|_| ())
}

/// Run, write everything, print the summary. An arm that failed mid-run still has its partial
/// results written; the error is returned after everything is on disk.
pub fn experiment(cfg: RunConfig, out: &Path, quiet: bool) -> Result<Summary, String> {
    experiment_timed(cfg, out, quiet, Timing::Loop)
}

/// [`experiment`] with a choice of timing convention.
pub fn experiment_timed(
    cfg: RunConfig,
    out: &Path,
    quiet: bool,
    timing: Timing,
) -> Result<Summary, String> {
    if !cfg.plant.fmu.is_file() {
        return Err(format!(
            "plant FMU {} not found: build it with `cargo xtask package-fmu` (or pass --fmu)",
            cfg.plant.fmu.display()
        ));
    }
    let (demand, specs) = arm_specs(&cfg)?;
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let config_path = out.join("config.toml");
    std::fs::write(
        &config_path,
        toml::to_string(&cfg).map_err(|e| e.to_string())?,
    )
    .map_err(|e| format!("{}: {e}", config_path.display()))?;
    let started = Instant::now();
    let results = run_arms_timed(&specs, quiet, timing);
    for (spec, r) in specs.iter().zip(&results) {
        write_arm(out, spec, r)?;
    }
    let summary = write_report(out, &cfg, &demand, &specs, &results)?;
    print_summary(&summary, started.elapsed().as_secs_f64(), out);
    let failures: Vec<String> = summary
        .arms
        .iter()
        .filter_map(|a| a.error.as_ref().map(|e| format!("{}: {e}", a.name)))
        .collect();
    if failures.is_empty() {
        Ok(summary)
    } else {
        Err(format!(
            "{} arm(s) stopped early (partial results written to {}):\n  {}",
            failures.len(),
            out.display(),
            failures.join("\n  ")
        ))
    }
}

fn print_summary(s: &Summary, wall: f64, out: &Path) {
    println!("\nhess-sic: {} ({:.1} s wall)", s.config_name, wall);
    println!(
        "{:<16} {:>10} {:>10} {:>10} {:>10} {:>12}",
        "arm", "energy kJ", "losses kJ", "unmet kJ", "SoC_SC end", "solve µs med"
    );
    for a in &s.arms {
        println!(
            "{:<16} {:>10.1} {:>10.1} {:>10.1} {:>10.3} {:>12.0}{}",
            a.name,
            a.energy.internal_kj,
            a.energy.loss_kj,
            a.energy.unmet_kj,
            a.energy.soc_sc_end,
            a.solver.median_solve_us,
            a.error
                .as_ref()
                .map(|e| format!("  ERROR: {e}"))
                .unwrap_or_default()
        );
    }
    println!(
        "energy increase vs MPC−: MPC+ 0.5 Hz {:+.2} %, MPC+ 0.05 Hz {:+.2} % (paper +0.41 %, +0.37 %)",
        s.energy_increase_0p5hz_percent, s.energy_increase_0p05hz_percent
    );
    println!(
        "extra losses from the injection alone (same T_s and λ1, % of energy): 0.5 Hz {:+.3} %, 0.05 Hz {:+.3} %",
        s.injection_cost_0p5hz_percent, s.injection_cost_0p05hz_percent
    );
    println!(
        "R_s RMS error: SIC {:.2} mΩ, baseline {:.2} mΩ (paper 6.58 at I_ex = 1 A vs 12.5)",
        s.sic.rs_rms_mohm, s.baseline.rs_rms_mohm
    );
    println!(
        "R_t / τ RMS error: SIC {:.2} mΩ / {:.2} s, baseline {:.2} mΩ / {:.2} s",
        s.sic.rt_rms_mohm, s.sic.tau_rms_s, s.baseline.rt_rms_mohm, s.baseline.tau_rms_s
    );
    println!(
        "SoC error (final): SIC {:.2} %, baseline {:.2} % (paper < 0.5 % vs 0.9 %)",
        100.0 * s.sic.soc_final_error.abs(),
        100.0 * s.baseline.soc_final_error.abs()
    );
    println!(
        "injected line in i_b: {:.2} A at 0.5 Hz, {:.2} A at 0.05 Hz",
        s.injected_amplitude_0p5hz_a, s.injected_amplitude_0p05hz_a
    );
    println!("report: {}", out.join("report.md").display());
}
