//! `hess identify`: replay estimators on a recorded cell log (see [`crate::identify`]).

use std::path::PathBuf;

use clap::{Args as ClapArgs, ValueEnum};

use crate::estimation::Method;
use crate::identify::log::{self, CurrentSign};
use crate::identify::{Job, identify, ocv_fit, switching};
use crate::runner::config::{PAPER_PRESET, RunConfig};
use crate::tune::{Recording, Target};

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum TunedOn {
    /// `[estimator]` as configured.
    None,
    /// Each estimator's section tuned on MPC− recordings.
    Baseline,
    /// Each estimator's section tuned on SIC recordings.
    Sic,
}

#[derive(ClapArgs, Debug)]
pub struct Args {
    /// The log: a cycler CSV (`time_s`, `current_a` with discharge positive, `voltage_v`;
    /// optional truth `r_s_ohm`, `r_t_ohm`, `tau_s`, `q_ah`, `soc`) or an arm's `samples.csv`.
    pub log: PathBuf,
    /// Estimators to run (sequential, multi-scale, joint).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "sequential,multi-scale,joint"
    )]
    pub estimator: Vec<String>,
    /// Configuration whose `[estimator]` (and tuned sections) to use (default: the paper preset).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Which tuning to use.
    #[arg(long, value_enum, default_value = "none")]
    pub tuned_on: TunedOn,
    /// An OCV table (`soc,ocv_v`, SoC as a fraction) instead of `[estimator.model.ocv]`.
    #[arg(long)]
    pub ocv_table: Option<PathBuf>,
    /// The file's current is positive when charging (it is negated on reading).
    #[arg(long)]
    pub charge_positive: bool,
    /// Skip the check that the voltage falls when the current rises.
    #[arg(long)]
    pub no_sign_check: bool,
    /// Durations of the sequential estimator's steps 1 and 2 (s), also the scoring windows
    /// (default: the configuration's, resolved against its cycle).
    #[arg(long, value_delimiter = ',', num_args = 2)]
    pub steps: Option<Vec<f64>>,
    /// Sensor noise σ of the log's voltage (V), if not the configuration's.
    #[arg(long)]
    pub v_noise_std: Option<f64>,
    #[arg(long, default_value = "out/identify")]
    pub out: PathBuf,
}

pub fn run(args: &Args) -> Result<(), String> {
    let cfg = match &args.config {
        Some(p) => RunConfig::from_file(p)?,
        None => RunConfig::from_toml("presets/paper.toml (built in)", PAPER_PRESET)?,
    };
    let methods = args
        .estimator
        .iter()
        .map(|k| {
            Method::from_key(k).ok_or_else(|| {
                format!("--estimator `{k}`: known are sequential, multi-scale, joint")
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let ocv = match &args.ocv_table {
        Some(p) => {
            let f = ocv_fit::read(p)?;
            (format!("table {} (K0..K4 fitted)", p.display()), Some(f))
        }
        None => ("[estimator.model.ocv]".to_string(), None),
    };
    let mut jobs = Vec::new();
    for method in methods {
        let (section, mut config) = match args.tuned_on {
            TunedOn::None => ("estimator".to_string(), cfg.estimator.clone()),
            TunedOn::Baseline | TunedOn::Sic => {
                let recording = match args.tuned_on {
                    TunedOn::Baseline => Recording::Baseline,
                    _ => Recording::Sic,
                };
                let section = Target { method, recording }.section();
                let c = cfg.tuned_estimator(&section)?.ok_or_else(|| {
                    format!(
                        "--tuned-on: the configuration has no [{section}] (write it with `hess tune`)"
                    )
                })?;
                (section, c)
            }
        };
        if let Some(f) = &ocv.1 {
            config.model.ocv = f.model;
        }
        if let Some(sigma) = args.v_noise_std {
            config.model.v_noise_std_v = sigma;
        }
        config
            .validate()
            .map_err(|e| format!("[{section}] with the options given: {e}"))?;
        jobs.push(Job {
            method,
            config,
            section,
        });
    }
    let steps = match args.steps.as_deref() {
        Some([a, b]) if *a > 0.0 && *b > 0.0 => Some((*a, *b)),
        Some(s) => return Err(format!("--steps {s:?}: two durations > 0 s")),
        None => None,
    };
    let cycle_s = cfg.demand()?.cycle_duration();
    let sw = switching(steps, &cfg.estimator, cycle_s);
    let sign = if args.charge_positive {
        CurrentSign::ChargePositive
    } else {
        CurrentSign::DischargePositive
    };
    let log = log::read(&args.log, sign, sw, !args.no_sign_check)?;
    let s = identify(&log, &args.log, &jobs, ocv, sign, &args.out)?;
    println!(
        "hess identify: {} ({}, {} samples), current {}",
        s.log, s.layout, s.samples, s.current_sign
    );
    for e in &s.estimators {
        println!(
            "{:<12} R_s {:.2} mΩ, R_t {:.2} mΩ, τ {:.2} s, Q {:.3} Ah, SoC {:.2} %{}",
            e.estimator,
            1e3 * e.r_s_ohm,
            1e3 * e.r_t_ohm,
            e.tau_s,
            e.q_ah,
            100.0 * e.soc,
            match &e.errors {
                Some(x) => format!(
                    "  (vs truth: R_s RMS {:.2} mΩ, R_t RMS {:.3} mΩ, τ RMS {:.3} s, SoC RMS {:.3} %)",
                    x.rs_rms_mohm, x.rt_rms_mohm, x.tau_rms_s, x.soc_rms_percent
                ),
                None => String::new(),
            }
        );
        for f in &e.trust {
            println!("  FLAG {}: {}", f.estimate, f.why);
        }
    }
    println!(
        "wrote {}/estimates.csv, summary.json, estimates.png",
        args.out.display()
    );
    Ok(())
}
