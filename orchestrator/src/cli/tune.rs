//! `hess tune`: tune an estimator's knobs on tuning runs (another cycle, other seeds) by the one
//! procedure of [`crate::tune`], and write the result as a configuration section.

use std::path::PathBuf;

use clap::{Args as ClapArgs, ValueEnum};

use crate::estimation::Switching;
use crate::runner::config::{PAPER_PRESET, RunConfig};
use crate::tune::{Target, record, to_toml, tune};

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum Which {
    /// The baseline's multi-scale EKF: writes `[baseline_tuned]`.
    MultiScale,
    /// The SIC arm's sequential estimator: writes `[sequential_tuned]`.
    Sequential,
    /// Both, with the same budget each.
    Both,
}

#[derive(ClapArgs, Debug)]
pub struct Args {
    /// Base experiment (default: the built-in paper preset).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Plant FMU (overrides `plant.fmu`).
    #[arg(long)]
    pub fmu: Option<PathBuf>,
    #[arg(long, value_enum, default_value = "both")]
    pub estimator: Which,
    /// Tuning cycles: built-ins other than the evaluation's, or files.
    #[arg(long, value_delimiter = ',', default_value = "nybus,cbdbus")]
    pub cycles: Vec<String>,
    /// Tuning noise seeds (not the evaluation's).
    #[arg(long, value_delimiter = ',', default_value = "101,102,103")]
    pub seeds: Vec<i32>,
    /// Objective evaluations per estimator.
    #[arg(long, default_value_t = 1000)]
    pub budget: usize,
    /// Where to write the tuned section(s).
    #[arg(long, default_value = "out/tune/tuned.toml")]
    pub out: PathBuf,
}

pub fn run(args: &Args) -> Result<(), String> {
    let mut cfg = match &args.config {
        Some(p) => RunConfig::from_file(p)?,
        None => RunConfig::from_toml("presets/paper.toml (built in)", PAPER_PRESET)?,
    };
    if let Some(fmu) = &args.fmu {
        cfg.plant.fmu = fmu.clone();
    }
    // Tuning starts from `[estimator]` as configured: a tuned section already in the file is what
    // this writes anew (so the preset's sections are reproduced from the preset itself).
    cfg.baseline_tuned = None;
    cfg.sequential_tuned = None;
    if args.seeds.contains(&cfg.plant.seed) {
        return Err(format!(
            "--seeds {:?} contains the evaluation seed {} (plant.seed): tune on other seeds",
            args.seeds, cfg.plant.seed
        ));
    }
    if args.cycles.contains(&cfg.scenario.cycle) {
        return Err(format!(
            "--cycles {:?} contains the evaluation cycle {}: tune on others",
            args.cycles, cfg.scenario.cycle
        ));
    }
    // Each tuning run has as many cycles as the evaluation's (its steps follow its cycle).
    let eval_cycle_s = cfg.demand()?.cycle_duration();
    let mut runs = Vec::new();
    for name in &args.cycles {
        let mut c = cfg.clone();
        c.scenario.cycle = name.clone();
        // The SIC steps keep their length in cycles (one each in the paper preset).
        let ratio = c.demand()?.cycle_duration() / eval_cycle_s;
        if let Switching::Durations { step1_s, step2_s } = c.estimator.sequencer.switching {
            c.estimator.sequencer.switching = Switching::Durations {
                step1_s: step1_s * ratio,
                step2_s: step2_s * ratio,
            };
        }
        c.validate()?;
        runs.push(c);
    }
    let targets: &[Target] = match args.estimator {
        Which::MultiScale => &[Target::MultiScale],
        Which::Sequential => &[Target::Sequential],
        Which::Both => &[Target::MultiScale, Target::Sequential],
    };
    let mut text = String::new();
    for &target in targets {
        let mut traces = Vec::new();
        for c in &runs {
            eprintln!(
                "tune: recording arm `{}` on `{}` ({} cycles), seeds {:?}",
                target.arm(),
                c.scenario.cycle,
                c.scenario.cycles,
                args.seeds
            );
            traces.extend(record(c, target, &args.seeds)?);
        }
        let t = tune(target, &cfg.estimator, &traces, args.budget);
        println!(
            "{}: objective {:.2} % -> {:.2} % in {} evaluations",
            target.arm(),
            100.0 * t.before.total(),
            100.0 * t.after.total(),
            t.evaluations
        );
        text.push_str(&to_toml(&t, &args.cycles.join(", ")));
        text.push('\n');
    }
    if let Some(dir) = args.out.parent() {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    std::fs::write(&args.out, &text).map_err(|e| format!("{}: {e}", args.out.display()))?;
    println!("wrote {}", args.out.display());
    Ok(())
}
