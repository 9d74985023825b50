//! `hess identify`: any estimator on any recorded cell log — an arm's `samples.csv` or a user's
//! cycler log — with the estimates, a summary with trust flags, and a plot.
//!
//! | module | what it is |
//! |---|---|
//! | [`log`] | reading and checking the log (columns, numbers, time, units, current sign) |
//! | [`ocv_fit`] | a `soc,ocv_v` table as the estimators' OCV curve (K0..K4 by least squares) |
//!
//! Open loop by nature: the currents are the log's, whatever the estimator would have asked for.

pub mod log;
pub mod ocv_fit;

use std::fmt::Write as _;
use std::path::Path;

use serde::Serialize;

use crate::estimation::monitor::Reason;
use crate::estimation::replay::{ReplayErrors, StepWindows, errors};
use crate::estimation::{Estimates, EstimatorConfig, Method, Monitor, Switching, Trace, Trust};
use crate::report::plot::{Panel, Series, figure};

/// A CSV file opened with its header (cells trimmed); errors name the file.
fn open_csv(path: &Path) -> Result<(csv::Reader<std::fs::File>, Vec<String>), String> {
    let at = |e: csv::Error| format!("{}: {e}", path.display());
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_path(path)
        .map_err(at)?;
    let headers = rdr
        .headers()
        .map_err(at)?
        .iter()
        .map(str::to_string)
        .collect();
    Ok((rdr, headers))
}

/// One estimator to run, on its configuration.
pub struct Job {
    pub method: Method,
    pub config: EstimatorConfig,
    /// Which configuration section it reads (`[estimator]` or a tuned one).
    pub section: String,
}

/// Why an estimate should not be taken at face value.
#[derive(Debug, Clone, Serialize)]
pub struct Flag {
    /// `r_s`, `r_t`, `tau`, `q`, `soc` or `all`.
    pub estimate: &'static str,
    pub why: String,
}

#[derive(Debug, Clone, Serialize)]
pub struct EstimatorResult {
    pub estimator: &'static str,
    pub section: String,
    /// The estimates after the last sample it took.
    pub r_s_ohm: f64,
    pub r_t_ohm: f64,
    pub tau_s: f64,
    pub q_ah: f64,
    pub soc: f64,
    /// Against the log's truth columns over the step windows (`None` without truth).
    pub errors: Option<ReplayErrors>,
    /// Empty when nothing says the estimates are doubtful.
    pub trust: Vec<Flag>,
    /// Set when the estimator refused a sample; the estimates are those before it.
    pub stopped: Option<String>,
}

#[derive(Debug, Clone, Serialize)]
pub struct IdentifySummary {
    pub log: String,
    pub layout: &'static str,
    pub samples: usize,
    pub current_sign: &'static str,
    /// `[estimator.model.ocv]` or the fitted table.
    pub ocv_source: String,
    pub ocv_fit: Option<ocv_fit::OcvFit>,
    pub truth_columns: Vec<&'static str>,
    pub windows: Option<StepWindows>,
    pub estimators: Vec<EstimatorResult>,
}

/// The longest sample interval each estimator can take (its high-pass filters need
/// `dt < 1/(2 f_c)`): checked before any replay, naming the key that fixes it.
pub fn check_sample_times(trace: &Trace, jobs: &[Job]) -> Result<(), String> {
    let (dt_max, at) = trace
        .samples
        .windows(2)
        .map(|w| (w[1].m.t - w[0].m.t, w[1].m.t))
        .fold((0.0, 0.0), |a, b| if b.0 > a.0 { b } else { a });
    for job in jobs.iter().filter(|j| j.method == Method::Sequential) {
        for (key, f_c) in [
            ("estimator.step1.cutoff_hz", job.config.step1.cutoff_hz),
            ("estimator.step2.cutoff_hz", job.config.step2.cutoff_hz),
        ] {
            if dt_max >= 0.5 / f_c {
                return Err(format!(
                    "the log has a {dt_max} s gap (before t = {at} s): the sequential estimator's \
                     high-pass at {key} = {f_c} Hz needs steps below {} s; lower {key} or \
                     resample the log",
                    0.5 / f_c
                ));
            }
        }
    }
    Ok(())
}

/// One job's replay under the consistency monitor (never re-identifying: a log has no injection
/// to offer), up to the first sample it refuses.
fn run_one(job: &Job, trace: &Trace) -> Run {
    let mut cfg = job.config.clone();
    cfg.sequencer.switching = trace.switching;
    cfg.sequencer.reidentify = false;
    cfg.sequencer.reidentify_period_s = 0.0;
    let mut monitor = Monitor::new(cfg.monitor);
    let mut est = match job.method.build(&cfg) {
        Ok(e) => e,
        Err(e) => {
            return (
                Vec::new(),
                Some(format!("configuration: {e}")),
                Trust::default(),
            );
        }
    };
    let mut out = Vec::with_capacity(trace.samples.len());
    for s in &trace.samples {
        match monitor.update(est.as_mut(), &s.m) {
            Ok(e) => out.push(e),
            Err(e) => {
                let why = format!("at t = {} s: {e}", s.m.t);
                return (out, Some(why), monitor.trust().clone());
            }
        }
    }
    (out, None, monitor.trust().clone())
}

/// A job's estimates after each sample, why it stopped early, what the monitor saw.
type Run = (Vec<Estimates>, Option<String>, Trust);

/// The monitor's open episodes as flags, one per estimate named.
fn monitor_flags(trust: &Trust) -> Vec<Flag> {
    trust
        .episodes
        .iter()
        .filter(|e| e.until_s.is_none())
        .flat_map(|e| {
            let why = match e.reason {
                Reason::Inconsistent => format!(
                    "inconsistent with the voltage since {:.0} s (window mean NIS {:.2} > {:.2}; \
                     `[estimator.monitor]`)",
                    e.from_s, e.value, e.limit
                ),
                Reason::Implausible => format!(
                    "outside its plausible range since {:.0} s ({:.4} beyond {:.4}; \
                     `[estimator.monitor.plausible]`)",
                    e.from_s, e.value, e.limit
                ),
            };
            e.estimates.iter().map(move |q| Flag {
                estimate: q.name(),
                why: why.clone(),
            })
        })
        .collect()
}

/// The flags of one estimator's run.
fn trust(job: &Job, est: &[Estimates], stopped: &Option<String>) -> Vec<Flag> {
    let mut flags = Vec::new();
    if let Some(why) = stopped {
        flags.push(Flag {
            estimate: "all",
            why: format!("stopped {why}: the estimates are those before"),
        });
    }
    if !est.iter().any(|e| e.excited) {
        flags.push(Flag {
            estimate: "all",
            why: "the excitation gate never opened: the parameters are the initial guesses".into(),
        });
    }
    let Some(last) = est.last() else {
        return flags;
    };
    let b = &job.config.bounds;
    let at_bound = |v: f64, lo: f64, hi: f64| v <= lo * (1.0 + 1e-9) || v >= hi * (1.0 - 1e-9);
    for (name, v, lo, hi) in [
        ("r_s", last.r_s_hat, b.r_min_ohm, b.r_max_ohm),
        ("r_t", last.r_t_hat, b.r_min_ohm, b.r_max_ohm),
        ("tau", last.tau_hat, b.tau_min_s, b.tau_max_s),
        (
            "q",
            1.0 / last.q_hat_ah,
            b.inv_q_min_per_ah,
            b.inv_q_max_per_ah,
        ),
    ] {
        if at_bound(v, lo, hi) {
            flags.push(Flag {
                estimate: name,
                why: format!("at its bound ({lo}..{hi} in [estimator.bounds])"),
            });
        }
    }
    // The voltage prediction error of the unfiltered filters, over the second half.
    let half = &est[est.len() / 2..];
    let rms = (half.iter().map(|e| e.voltage_error_v.powi(2)).sum::<f64>()
        / half.len().max(1) as f64)
        .sqrt();
    let sigma = job.config.model.v_noise_std_v;
    if rms > 10.0 * sigma {
        flags.push(Flag {
            estimate: "all",
            why: format!(
                "voltage prediction error RMS {:.2} mV over the second half is above 10 × the \
                 sensor's σ ({:.2} mV): the model does not follow this cell",
                1e3 * rms,
                1e3 * sigma
            ),
        });
    }
    flags
}

/// Run every job on `trace` and write `estimates.csv`, `summary.json` and `estimates.png` into
/// `out`.
pub fn identify(
    log: &log::Log,
    source: &Path,
    jobs: &[Job],
    ocv: (String, Option<ocv_fit::OcvFit>),
    sign: log::CurrentSign,
    out: &Path,
) -> Result<IdentifySummary, String> {
    let trace = &log.trace;
    check_sample_times(trace, jobs)?;
    let windows = StepWindows::of_trace(trace);
    let runs: Vec<Run> = jobs.iter().map(|j| run_one(j, trace)).collect();
    let has_truth = !log.truth.is_empty();
    let estimators = jobs
        .iter()
        .zip(&runs)
        .map(|(job, (est, stopped, monitor))| {
            let last = est.last();
            let pick = |f: fn(&Estimates) -> f64| last.map_or(f64::NAN, f);
            EstimatorResult {
                estimator: job.method.key(),
                section: job.section.clone(),
                r_s_ohm: pick(|e| e.r_s_hat),
                r_t_ohm: pick(|e| e.r_t_hat),
                tau_s: pick(|e| e.tau_hat),
                q_ah: pick(|e| e.q_hat_ah),
                soc: pick(|e| e.soc_hat),
                errors: match (has_truth, &windows, stopped) {
                    (true, Some(w), None) => Some(errors(trace, est, w)),
                    _ => None,
                },
                trust: [trust(job, est, stopped), monitor_flags(monitor)].concat(),
                stopped: stopped.clone(),
            }
        })
        .collect();
    let summary = IdentifySummary {
        log: source.display().to_string(),
        layout: log.layout,
        samples: trace.samples.len(),
        current_sign: match sign {
            log::CurrentSign::DischargePositive => "discharge positive (as read)",
            log::CurrentSign::ChargePositive => "charge positive in the file (negated on reading)",
        },
        ocv_source: ocv.0,
        ocv_fit: ocv.1,
        truth_columns: log.truth.clone(),
        windows,
        estimators,
    };
    let io = |p: &Path, e: std::io::Error| format!("{}: {e}", p.display());
    std::fs::create_dir_all(out).map_err(|e| io(out, e))?;
    let csv_path = out.join("estimates.csv");
    std::fs::write(&csv_path, estimates_csv(trace, jobs, &runs)).map_err(|e| io(&csv_path, e))?;
    let json_path = out.join("summary.json");
    let json = serde_json::to_string_pretty(&summary).map_err(|e| e.to_string())?;
    std::fs::write(&json_path, json).map_err(|e| io(&json_path, e))?;
    plot(&out.join("estimates.png"), trace, jobs, &runs, has_truth)?;
    Ok(summary)
}

fn estimates_csv(trace: &Trace, jobs: &[Job], runs: &[Run]) -> String {
    const FIELDS: [&str; 6] = [
        "r_s_hat",
        "r_t_hat",
        "tau_hat",
        "soc_hat",
        "q_hat_ah",
        "voltage_error_v",
    ];
    let mut s = String::from("t,i_cell,v_cell");
    for j in jobs {
        for f in FIELDS {
            let _ = write!(s, ",{}.{f}", j.method.key());
        }
    }
    s.push('\n');
    for (k, sample) in trace.samples.iter().enumerate() {
        let _ = write!(s, "{},{},{}", sample.m.t, sample.m.i_cell, sample.m.v_cell);
        for (est, _, _) in runs {
            match est.get(k) {
                Some(e) => {
                    for v in [
                        e.r_s_hat,
                        e.r_t_hat,
                        e.tau_hat,
                        e.soc_hat,
                        e.q_hat_ah,
                        e.voltage_error_v,
                    ] {
                        let _ = write!(s, ",{v}");
                    }
                }
                None => s.push_str(&",".repeat(FIELDS.len())),
            }
        }
        s.push('\n');
    }
    s
}

fn plot(
    path: &Path,
    trace: &Trace,
    jobs: &[Job],
    runs: &[Run],
    has_truth: bool,
) -> Result<(), String> {
    type Field = fn(&Estimates) -> f64;
    type Truth = fn(&crate::estimation::TraceSample) -> f64;
    let panels: [(&str, &str, Field, Truth); 4] = [
        ("R_s", "mΩ", |e| 1e3 * e.r_s_hat, |s| 1e3 * s.r_s),
        ("R_t", "mΩ", |e| 1e3 * e.r_t_hat, |s| 1e3 * s.r_t),
        ("τ", "s", |e| e.tau_hat, |s| s.tau),
        ("SoC", "%", |e| 100.0 * e.soc_hat, |s| 100.0 * s.soc),
    ];
    let panels: Vec<Panel> = panels
        .iter()
        .map(|(name, unit, f, truth)| {
            let mut series: Vec<Series> = jobs
                .iter()
                .zip(runs)
                .map(|(j, (est, _, _))| {
                    let pts = trace.samples.iter().zip(est).map(|(s, e)| (s.m.t, f(e)));
                    Series::line(j.method.key(), pts.collect())
                })
                .collect();
            if has_truth {
                let pts: Vec<(f64, f64)> = trace
                    .samples
                    .iter()
                    .map(|s| (s.m.t, truth(s)))
                    .filter(|p| p.1.is_finite())
                    .collect();
                if !pts.is_empty() {
                    series.push(Series::reference("truth", pts));
                }
            }
            Panel::new(*name, *unit, series)
        })
        .collect();
    figure(path, "hess identify: estimates", "time (s)", &panels)
}

/// The step durations of a replay: `steps` if given, else the configuration's switching resolved
/// against its cycle (`cycle_s`).
pub fn switching(steps: Option<(f64, f64)>, cfg: &EstimatorConfig, cycle_s: f64) -> Switching {
    match steps {
        Some((step1_s, step2_s)) => Switching::Durations { step1_s, step2_s },
        None => cfg.sequencer.switching.resolved(cycle_s),
    }
}
