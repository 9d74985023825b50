//! `hess tune`: tune an estimator's knobs on tuning runs (another cycle, other seeds) by the one
//! procedure of [`crate::tune`], and write the result as a configuration section.

use std::path::PathBuf;

use clap::{Args as ClapArgs, ValueEnum};

use crate::estimation::{Method, Switching, Trace};
use crate::runner::config::{PAPER_PRESET, RunConfig};
use crate::tune::{Recording, Target, record, to_toml, tune};

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum Which {
    /// The multi-scale EKF (on `baseline` by default: writes `[baseline_tuned]`).
    MultiScale,
    /// The sequential estimator (on `sic` by default: writes `[sequential_tuned]`).
    Sequential,
    /// The joint EKF (on both recordings by default).
    Joint,
    /// The multi-scale EKF and the sequential estimator on their own recordings (the closed-loop
    /// arms' sections).
    Both,
    /// Every estimator on every recording: the six tunings of the identification study.
    All,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum WhichRecording {
    /// Arm `baseline` (MPC−).
    Baseline,
    /// Arm `sic` (the injected current).
    Sic,
    /// Both.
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
    /// Whose recording to tune on (default: the estimator's own arm; both for the joint EKF).
    #[arg(long, value_enum)]
    pub recording: Option<WhichRecording>,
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
    cfg.tuned.clear();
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
    let targets = targets(args.estimator, args.recording);
    let mut text = String::new();
    // Each recording once, whichever estimators are tuned on it.
    let mut recorded: Vec<(Recording, Vec<Trace>)> = Vec::new();
    for target in targets {
        if !recorded.iter().any(|(r, _)| *r == target.recording) {
            let mut traces = Vec::new();
            for c in &runs {
                eprintln!(
                    "tune: recording arm `{}` on `{}` ({} cycles), seeds {:?}",
                    target.arm(),
                    c.scenario.cycle,
                    c.scenario.cycles,
                    args.seeds
                );
                traces.extend(record(c, target.recording, &args.seeds)?);
            }
            recorded.push((target.recording, traces));
        }
        let traces = &recorded
            .iter()
            .find(|(r, _)| *r == target.recording)
            .expect("recorded above")
            .1;
        let t = tune(target, &cfg.estimator, traces, args.budget);
        println!(
            "{target}: objective {:.2} % -> {:.2} % in {} evaluations",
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

/// The (estimator, recording) pairs asked for.
fn targets(which: Which, recording: Option<WhichRecording>) -> Vec<Target> {
    let methods: &[Method] = match which {
        Which::MultiScale => &[Method::MultiScale],
        Which::Sequential => &[Method::Sequential],
        Which::Joint => &[Method::Joint],
        Which::Both => return vec![Target::MULTI_SCALE, Target::SEQUENTIAL],
        Which::All => &Method::ALL,
    };
    let own = |m: Method| match m {
        Method::MultiScale => vec![Recording::Baseline],
        Method::Sequential => vec![Recording::Sic],
        Method::Joint => Recording::ALL.to_vec(),
    };
    let mut out = Vec::new();
    for &method in methods {
        let recordings = match (recording, which) {
            (Some(WhichRecording::Baseline), _) => vec![Recording::Baseline],
            (Some(WhichRecording::Sic), _) => vec![Recording::Sic],
            (Some(WhichRecording::Both), _) | (None, Which::All) => Recording::ALL.to_vec(),
            (None, _) => own(method),
        };
        out.extend(
            recordings
                .into_iter()
                .map(|recording| Target { method, recording }),
        );
    }
    out
}
