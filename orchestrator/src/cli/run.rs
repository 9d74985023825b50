//! `hess run --config FILE` and `hess reproduce`: run the experiment's arms over the plant FMU,
//! write the time series, the summary, the figures and the report, and print a one-screen summary.

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Args as ClapArgs;

use crate::report::reproduce::{Summary, write_report};
use crate::report::stats::pm;
use crate::report::{drift, seeds};
use crate::runner::config::{PAPER_PRESET, RunConfig};
use crate::runner::experiment::{Timing, arm_specs, run_arms_timed, write_arm};
use crate::runner::plant::effective_parameters;
use crate::runner::preflight;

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
    /// Run even when the pre-flight check finds that a storage would leave the FMU's range (the
    /// arm then stops where the FMU refuses the step).
    #[arg(long)]
    pub no_preflight: bool,
    /// Timing convention: `loop` (the command decided at t_k applies from t_k) or `fmu` (the
    /// controller FMU's: one-sample delay; agrees sample for sample with HessSystem.ssp). The
    /// `mpc-minus-0.2s` arm runs as MPC- with its own T_s and lambda1 under both.
    #[arg(long, value_enum, default_value = "loop")]
    pub timing: Timing,
    /// Also rerun the arms that identify the cell over this many noise seeds (from
    /// `plant.seed` on) and report each number as mean ± 95 % interval; 1: no rerun.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u16).range(1..))]
    pub seeds: u16,
    /// Also run the drift study (`hess drift` at its default rates, over the `--seeds`) and add
    /// its section to the report and `drift` to `summary.json`.
    #[arg(long)]
    pub drift: bool,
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
    /// Run even when the pre-flight check refuses the configuration.
    #[arg(long)]
    pub no_preflight: bool,
    /// Noise seeds of the identification comparison over seeds (1: none).
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u16).range(1..))]
    pub seeds: u16,
    /// Also run the drift study (`hess drift` at its default rates, over the `--seeds`) and add
    /// its section to the report and `drift` to `summary.json` (about 11 s more on 2 cores).
    #[arg(long)]
    pub drift: bool,
}

pub fn run(args: &RunArgs) -> Result<(), String> {
    let mut cfg = RunConfig::from_file(&args.config)?;
    if let Some(fmu) = &args.fmu {
        cfg.plant.fmu = fmu.clone();
    }
    if args.print_config {
        list_fmu_parameters(&mut cfg)?;
        print!("{}", cfg.to_toml_with_notes()?);
        return Ok(());
    }
    experiment(
        cfg,
        &args.out,
        Options {
            quiet: args.quiet,
            preflight: !args.no_preflight,
            timing: args.timing,
            seeds: args.seeds,
            drift: args.drift,
        },
    )
    .map(|_| ())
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
    let opts = Options {
        quiet: args.quiet,
        preflight: !args.no_preflight,
        timing: Timing::Loop,
        seeds: args.seeds,
        drift: args.drift,
    };
    experiment(cfg, &args.out, opts).map(|_| ())
}

/// Make `plant.parameters` list every Real parameter as the FMU will run with it: the file's
/// values and, for the others, the FMU's start values (so the printed and the written
/// configuration show what ran). Without the FMU only the file's values can be shown; a note
/// says so.
fn list_fmu_parameters(cfg: &mut RunConfig) -> Result<(), String> {
    let fmu = cfg.plant.fmu.clone();
    if !fmu.is_file() {
        cfg.notes.push(format!(
            "plant.parameters: only the file's values; the FMU {} is not there to read its start values from",
            fmu.display()
        ));
        return Ok(());
    }
    let all = effective_parameters(&fmu, &cfg.plant.parameters)?;
    if all.len() > cfg.plant.parameters.len() {
        cfg.notes.push(format!(
            "plant.parameters: {} set by the configuration, the other {} are the start values of {}",
            cfg.plant.parameters.len(),
            all.len() - cfg.plant.parameters.len(),
            fmu.display()
        ));
    }
    cfg.plant.parameters = all;
    Ok(())
}

/// How [`experiment`] runs.
#[derive(Debug, Clone, Copy)]
pub struct Options {
    /// No progress bars, no warnings on stderr.
    pub quiet: bool,
    /// Refuse, before any arm runs, a configuration the pre-flight check rejects.
    pub preflight: bool,
    /// Timing convention of the loop (the controller FMU's, or the in-process loop's).
    pub timing: Timing,
    /// Noise seeds of the identification comparison over seeds (1: none).
    pub seeds: u16,
    /// Run the drift study too.
    pub drift: bool,
}

/// Run, write everything, print the summary. An arm that failed mid-run still has its partial
/// results written; the error is returned after everything is on disk.
pub fn experiment(cfg: RunConfig, out: &Path, opts: Options) -> Result<Summary, String> {
    let timing = opts.timing;
    if !cfg.plant.fmu.is_file() {
        return Err(format!(
            "plant FMU {} not found: build it with `cargo xtask package-fmu` (or pass --fmu)",
            cfg.plant.fmu.display()
        ));
    }
    let mut cfg = cfg;
    list_fmu_parameters(&mut cfg)?;
    let (demand, specs) = arm_specs(&cfg)?;
    let check = preflight::for_experiment(&cfg, &demand, &specs)?;
    if !opts.quiet {
        for w in &check.warnings {
            eprintln!("warning: pre-flight check: {w}");
        }
    }
    if let (true, Some(refusal)) = (opts.preflight, &check.refusal) {
        return Err(refusal.clone());
    }
    let quiet = opts.quiet;
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let config_path = out.join("config.toml");
    std::fs::write(&config_path, cfg.to_toml_with_notes()?)
        .map_err(|e| format!("{}: {e}", config_path.display()))?;
    let started = Instant::now();
    let results = run_arms_timed(&specs, quiet, timing);
    for (spec, r) in specs.iter().zip(&results) {
        write_arm(out, spec, r)?;
    }
    let across_seeds = match opts.seeds {
        1 => None,
        n => {
            if !quiet {
                eprintln!("identification over {n} seeds (the identifying arms, rerun) …");
            }
            Some(seeds::study(&cfg, &seeds::seeds_from(&cfg, n.into()))?)
        }
    };
    let summary = write_report(out, &cfg, &demand, &specs, &results, &check, across_seeds)?;
    let drift_study = match opts.drift {
        false => None,
        true => {
            if !quiet {
                eprintln!("drift study ({} seeds) …", opts.seeds);
            }
            let seeds = seeds::seeds_from(&cfg, opts.seeds.into());
            let st = drift::study(&cfg, &drift::DEFAULT_RATES, &seeds)?;
            drift::append_to_report(out, &st)?;
            Some(st)
        }
    };
    print_summary(&summary, started.elapsed().as_secs_f64(), out);
    if let Some(st) = &drift_study {
        drift::print_sic(st);
    }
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
            "{:<16} {:>10.1} {:>10.1} {:>10.1} {:>10.3} {:>12}{}",
            a.name,
            a.energy.internal_kj,
            a.energy.loss_kj,
            a.energy.unmet_kj,
            a.energy.soc_sc_end,
            a.solver
                .median_solve_us
                .map_or("-".into(), |x| format!("{x:.0}")),
            a.error
                .as_ref()
                .map(|e| format!("  ERROR: {e}"))
                .unwrap_or_default()
        );
    }
    let f = |d: usize| move |x: f64| format!("{x:.d$}");
    let signed = |d: usize| move |x: f64| format!("{x:+.d$} %");
    println!(
        "energy increase vs MPC−: MPC+ 0.5 Hz {}, MPC+ 0.05 Hz {} (paper +0.41 %, +0.37 %)",
        s.show(
            "energy_increase_0p5hz_percent",
            s.energy_increase_0p5hz_percent,
            signed(2)
        ),
        s.show(
            "energy_increase_0p05hz_percent",
            s.energy_increase_0p05hz_percent,
            signed(2)
        ),
    );
    println!(
        "extra losses from the injection alone (same T_s and λ1, % of energy): 0.5 Hz {}, 0.05 Hz {}",
        s.show(
            "injection_cost_0p5hz_percent",
            s.injection_cost_0p5hz_percent,
            signed(3)
        ),
        s.show(
            "injection_cost_0p05hz_percent",
            s.injection_cost_0p05hz_percent,
            signed(3)
        ),
    );
    println!(
        "R_s RMS error (mΩ): SIC {}, baseline {} (paper 6.58 at I_ex = 1 A vs 12.5)",
        s.show("sic.rs_rms_mohm", s.sic.rs_rms_mohm, f(2)),
        s.show("baseline.rs_rms_mohm", s.baseline.rs_rms_mohm, f(2)),
    );
    println!(
        "R_t (mΩ) / τ (s) RMS error: SIC {} / {}, baseline {} / {}",
        s.show("sic.rt_rms_mohm", s.sic.rt_rms_mohm, f(2)),
        s.show("sic.tau_rms_s", s.sic.tau_rms_s, f(2)),
        s.show("baseline.rt_rms_mohm", s.baseline.rt_rms_mohm, f(2)),
        s.show("baseline.tau_rms_s", s.baseline.tau_rms_s, f(2)),
    );
    let pct = |x: f64| format!("{:.2} %", 100.0 * x.abs());
    println!(
        "SoC error (final): SIC {}, baseline {} (paper < 0.5 % vs 0.9 %)",
        s.show("sic.soc_final_error", s.sic.soc_final_error, pct),
        s.show("baseline.soc_final_error", s.baseline.soc_final_error, pct),
    );
    if let Some(t) = &s.baseline_tuned {
        println!(
            "baseline as tuned (`hess tune`): R_s RMS {} mΩ, R_t / τ RMS {} mΩ / {} s, SoC final {}",
            s.show("baseline_tuned.rs_rms_mohm", t.rs_rms_mohm, f(2)),
            s.show("baseline_tuned.rt_rms_mohm", t.rt_rms_mohm, f(2)),
            s.show("baseline_tuned.tau_rms_s", t.tau_rms_s, f(2)),
            s.show("baseline_tuned.soc_final_error", t.soc_final_error, pct),
        );
    }
    println!(
        "injected line in i_b (A): {} at 0.5 Hz, {} at 0.05 Hz",
        s.show(
            "injected_amplitude_0p5hz_a",
            s.injected_amplitude_0p5hz_a,
            f(2)
        ),
        s.show(
            "injected_amplitude_0p05hz_a",
            s.injected_amplitude_0p05hz_a,
            f(2)
        ),
    );
    if let Some(st) = &s.across_seeds {
        let b = st.arm("baseline-tuned").or(st.arm("baseline"));
        if let (Some(sic), Some(b)) = (st.arm("sic"), b) {
            println!(
                "over {} seeds, SIC vs {}: R_s RMS {} vs {} mΩ, SoC RMS {} vs {} %",
                st.seeds.len(),
                b.name,
                pm(&sic.rs_rms_mohm, 2),
                pm(&b.rs_rms_mohm, 2),
                pm(&sic.soc_rms_percent, 2),
                pm(&b.soc_rms_percent, 2),
            );
        }
    }
    if let Some(b) = s.study.as_ref().and_then(|st| st.best_mpc_minus.as_ref()) {
        println!(
            "identification study: the strongest MPC− estimator is the {} ({}); SIC reduces the R_s RMS \
             error by {} % against it (report: \"What the injection buys, and what the estimator buys\")",
            b.estimator,
            if b.tuned { "tuned" } else { "as described" },
            pm(&b.rs_rms_reduction_percent, 1)
        );
    }
    print_trust(s);
    println!("report: {}", out.join("report.md").display());
}

/// The consistency monitor's verdict on each arm's estimates, and what re-identifying cost.
fn print_trust(s: &Summary) {
    println!("trust of the estimates (consistency monitor, `[estimator.monitor]`):");
    for a in &s.arms {
        let Some(t) = &a.trust else { continue };
        println!("  {:<16} {}", a.name, t.describe());
        for r in &a.reidentifications {
            println!(
                "  {:<16}   re-identified: alarm at {:.0} s, {}, extra losses {}",
                "",
                r.alarm_s,
                r.step3_again_s
                    .map_or("not back in step 3 by the end".into(), |t| format!(
                        "back in step 3 after {:.0} s",
                        t - r.alarm_s
                    )),
                r.extra_loss_kj
                    .map_or("n/a (no baseline arm)".into(), |e| format!("{e:+.1} kJ")),
            );
        }
    }
}
