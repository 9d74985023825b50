//! The drift study (`hess drift`): the identifying arms at several drift rates of the cell (the
//! plant's `resistance_growth_per_hour` / `capacity_fade_per_hour`), with the estimators told of
//! the rate (`[estimator.drift]`) or not, over noise seeds; and the joint EKF replayed on each
//! recording. Per (rate, told, estimator): the tracking errors at the end and over the last
//! cycle, what the consistency monitor said (flagged at the end, any episode — a false alarm
//! without drift —, the first flag, estimates outside [0.5, 2] × truth without a flag after their
//! filter settled), and the re-identifications and their extra losses.

use std::fmt::Write as _;

use serde::Serialize;

use super::metrics::reidentification_costs;
use super::stats::{MeanCi, pm};
use crate::estimation::monitor::Quantity;
use crate::estimation::replay::{Trace, replay_monitored};
use crate::estimation::{Estimates, EstimatorStep, Method, Trust};
use crate::runner::config::RunConfig;
use crate::runner::experiment::{arm_specs, run_arms};
use crate::runner::{ArmResult, ArmSpec};

/// The arms of a drift run.
const ARMS: [&str; 3] = ["sic", "baseline", "baseline-tuned"];

/// One drift rate: relative growth of the resistances and fade of the capacity, per hour.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Rate {
    pub r_growth_per_hour: f64,
    pub q_fade_per_hour: f64,
}

impl Rate {
    /// "0.05/0.01" (growth/fade).
    pub fn parse(s: &str) -> Result<Self, String> {
        let (g, f) = s
            .split_once('/')
            .ok_or_else(|| format!("drift rate {s:?}: write growth/fade, e.g. 0.05/0.01"))?;
        let num = |x: &str| {
            x.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite() && (0.0..1.0).contains(v))
                .ok_or_else(|| format!("drift rate {s:?}: {x:?} is not a fraction in [0, 1)"))
        };
        Ok(Self {
            r_growth_per_hour: num(g)?,
            q_fade_per_hour: num(f)?,
        })
    }

    fn is_zero(&self) -> bool {
        self.r_growth_per_hour == 0.0 && self.q_fade_per_hour == 0.0
    }

    fn label(&self) -> String {
        format!(
            "{:.0} % / {:.0} %",
            100.0 * self.r_growth_per_hour,
            100.0 * self.q_fade_per_hour
        )
    }
}

/// One (rate, told, estimator) over the seeds.
#[derive(Debug, Clone, Serialize)]
pub struct DriftEntry {
    pub rate: Rate,
    /// Whether the estimators were told the rate (`[estimator.drift]`).
    pub told: bool,
    /// The arm (closed loop) or `joint on <arm>` (replayed, open loop).
    pub estimator: String,
    pub n_seeds: usize,
    pub soc_final_error_percent: MeanCi,
    pub q_final_error_percent: MeanCi,
    pub rs_last_cycle_rms_mohm: MeanCi,
    pub rt_last_cycle_rms_mohm: MeanCi,
    /// Seeds whose estimates are flagged at the end (an episode still open).
    pub flagged_at_end: usize,
    /// Seeds with any episode (without drift: false alarms).
    pub any_episode: usize,
    /// The first flag (s), over the seeds that raised one.
    pub first_flag_s: MeanCi,
    /// The first time (s) an estimate its filter owns left ±10 % of the truth after the filter
    /// settled, over the seeds where one did: the flag's delay is `first_flag_s` minus this.
    pub first_off_by_10_percent_s: MeanCi,
    /// Samples with an estimate outside [0.5, 2] × truth and no open episode naming it, after
    /// its filter settled, summed over the seeds.
    pub unflagged_far_off_samples: usize,
    pub reidentifications: MeanCi,
    /// Extra losses of each re-identification over the MPC− baseline arm's (kJ), over all.
    pub reidentification_extra_loss_kj: MeanCi,
}

#[derive(Debug, Clone, Serialize)]
pub struct DriftStudy {
    pub seeds: Vec<i32>,
    pub cycle_s: f64,
    pub entries: Vec<DriftEntry>,
    /// Runs that stopped early (`rate told seed arm: error`), left out of the means.
    pub stopped_early: Vec<String>,
}

/// What a run or replay gave for one seed: estimates against truth over time, and the trust.
struct Series {
    /// `(t, filter, estimates [r_s, r_t, tau, soc, q], truth [same])`.
    rows: Vec<(f64, EstimatorStep, [f64; 5], [f64; 5])>,
    trust: Trust,
    reidentifications: usize,
    reid_extra_loss_kj: Vec<f64>,
}

fn of_arm(r: &ArmResult, reference: Option<&ArmResult>) -> Option<Series> {
    let rows = r
        .samples
        .iter()
        .filter_map(|s| {
            let step = s.estimator_step?;
            Some((
                s.t,
                step,
                [s.r_s_hat, s.r_t_hat, s.tau_hat, s.soc_hat, s.q_hat_ah],
                [s.r_s_cell, s.r_t_cell, s.tau_cell, s.soc_cell, s.q_cell_ah],
            ))
        })
        .collect();
    Some(Series {
        rows,
        trust: r.trust.clone()?,
        reidentifications: r.reidentifications.len(),
        reid_extra_loss_kj: reidentification_costs(r, reference)
            .iter()
            .filter_map(|c| c.extra_loss_kj)
            .collect(),
    })
}

fn of_replay(trace: &Trace, est: &[Estimates], trust: Trust) -> Series {
    let rows = trace
        .samples
        .iter()
        .zip(est)
        .map(|(s, e)| {
            (
                s.m.t,
                e.step,
                [e.r_s_hat, e.r_t_hat, e.tau_hat, e.soc_hat, e.q_hat_ah],
                [s.r_s, s.r_t, s.tau, s.soc, s.q_ah],
            )
        })
        .collect();
    Series {
        rows,
        trust,
        reidentifications: 0,
        reid_extra_loss_kj: Vec::new(),
    }
}

/// The quantities a filter's estimates are results of (see `monitor::Quantity`).
fn owned(step: EstimatorStep) -> &'static [usize] {
    match step {
        EstimatorStep::Step1Resistance => &[0],
        EstimatorStep::Step2RcPair => &[0, 1, 2],
        _ => &[0, 1, 2, 3, 4],
    }
}

const QUANTITIES: [Quantity; 5] = [
    Quantity::RS,
    Quantity::RT,
    Quantity::Tau,
    Quantity::Soc,
    Quantity::Q,
];

/// The scores of one seed's series.
struct SeedScore {
    soc_final_percent: f64,
    q_final_percent: f64,
    rs_last_cycle_mohm: f64,
    rt_last_cycle_mohm: f64,
    /// First departure of an owned estimate beyond ±10 % after its filter settled (s).
    first_off_s: Option<f64>,
    unflagged_far_off: usize,
}

fn score(s: &Series, cycle_s: f64, settle_s: f64) -> SeedScore {
    let Some(&(t_end, _, e, x)) = s.rows.last() else {
        return SeedScore {
            soc_final_percent: f64::NAN,
            q_final_percent: f64::NAN,
            rs_last_cycle_mohm: f64::NAN,
            rt_last_cycle_mohm: f64::NAN,
            first_off_s: None,
            unflagged_far_off: 0,
        };
    };
    let last: Vec<_> = s.rows.iter().filter(|r| r.0 >= t_end - cycle_s).collect();
    let rms = |k: usize| {
        let sum: f64 = last.iter().map(|r| (r.2[k] - r.3[k]).powi(2)).sum();
        1e3 * (sum / last.len() as f64).sqrt()
    };
    let (mut filter, mut start) = (None, f64::NAN);
    let (mut first_off, mut unflagged) = (None, 0);
    for &(t, step, est, truth) in &s.rows {
        if filter != Some(step) {
            (filter, start) = (Some(step), t);
        }
        if t - start < settle_s {
            continue;
        }
        for &k in owned(step) {
            let ratio = est[k] / truth[k];
            if first_off.is_none() && k != 3 && (ratio - 1.0).abs() > 0.1 {
                first_off = Some(t);
            }
            let flagged = s.trust.episodes.iter().any(|ep| {
                ep.estimates.contains(&QUANTITIES[k])
                    && ep.from_s <= t
                    && ep.until_s.is_none_or(|u| u > t)
            });
            if k != 3 && !(0.5..=2.0).contains(&ratio) && !flagged {
                unflagged += 1;
            }
        }
    }
    SeedScore {
        soc_final_percent: 100.0 * (e[3] - x[3]),
        q_final_percent: 100.0 * (e[4] / x[4] - 1.0),
        rs_last_cycle_mohm: rms(0),
        rt_last_cycle_mohm: rms(1),
        first_off_s: first_off,
        unflagged_far_off: unflagged,
    }
}

fn entry(
    rate: Rate,
    told: bool,
    estimator: String,
    series: &[Series],
    cycle_s: f64,
    settle_s: f64,
) -> DriftEntry {
    let scores: Vec<_> = series.iter().map(|s| score(s, cycle_s, settle_s)).collect();
    let col = |f: &dyn Fn(&SeedScore) -> f64| MeanCi::of(scores.iter().map(f));
    DriftEntry {
        rate,
        told,
        estimator,
        n_seeds: series.len(),
        soc_final_error_percent: col(&|s| s.soc_final_percent),
        q_final_error_percent: col(&|s| s.q_final_percent),
        rs_last_cycle_rms_mohm: col(&|s| s.rs_last_cycle_mohm),
        rt_last_cycle_rms_mohm: col(&|s| s.rt_last_cycle_mohm),
        flagged_at_end: series
            .iter()
            .filter(|s| !s.trust.flagged_now().is_empty())
            .count(),
        any_episode: series
            .iter()
            .filter(|s| !s.trust.episodes.is_empty())
            .count(),
        first_flag_s: MeanCi::of(series.iter().filter_map(|s| s.trust.first_flag_s())),
        first_off_by_10_percent_s: MeanCi::of(scores.iter().filter_map(|s| s.first_off_s)),
        unflagged_far_off_samples: scores.iter().map(|s| s.unflagged_far_off).sum(),
        reidentifications: MeanCi::of(series.iter().map(|s| s.reidentifications as f64)),
        reidentification_extra_loss_kj: MeanCi::of(
            series
                .iter()
                .flat_map(|s| s.reid_extra_loss_kj.iter().copied()),
        ),
    }
}

/// `cfg` with the plant drifting at `rate` and the estimators told or not.
fn drifting(cfg: &RunConfig, rate: Rate, told: bool, seed: i32) -> Result<RunConfig, String> {
    let mut c = cfg.clone();
    c.plant.seed = seed;
    for (k, v) in [
        ("resistance_growth_per_hour", rate.r_growth_per_hour),
        ("capacity_fade_per_hour", rate.q_fade_per_hour),
    ] {
        c.plant.parameters.insert(k.into(), v);
    }
    let d = &mut c.estimator.drift;
    (d.r_growth_per_hour, d.q_fade_per_hour) = if told {
        (rate.r_growth_per_hour, rate.q_fade_per_hour)
    } else {
        (0.0, 0.0)
    };
    c.validate()?;
    Ok(c)
}

/// The joint EKF replayed (monitored, as tuned for that recording) on `arm`'s recording.
fn joint_replay(
    cfg: &RunConfig,
    spec: &ArmSpec,
    r: &ArmResult,
    seed: i32,
    told: bool,
) -> Result<Series, String> {
    let section = match spec.name.as_str() {
        "sic" => "joint_on_sic",
        _ => "joint_on_baseline",
    };
    let mut est_cfg = cfg
        .tuned_estimator(section)?
        .unwrap_or(cfg.estimator.clone());
    if !told {
        est_cfg.drift = Default::default();
    } else {
        est_cfg.drift = cfg.estimator.drift;
    }
    let trace = r.trace(seed, spec.estimator_config.sequencer.switching);
    let (estimates, trust) = replay_monitored(Method::Joint, &est_cfg, &trace)
        .map_err(|e| format!("joint EKF on {}: {e}", spec.name))?;
    Ok(of_replay(&trace, &estimates, trust))
}

/// Run the study: every rate, told and not (once for a zero rate), every seed.
pub fn study(cfg: &RunConfig, rates: &[Rate], seeds: &[i32]) -> Result<DriftStudy, String> {
    let cycle_s = cfg.demand()?.cycle_duration();
    let settle_s = cfg.estimator.monitor.settle_s;
    let mut cases = Vec::new();
    for &rate in rates {
        for told in [false, true] {
            if rate.is_zero() && told {
                continue;
            }
            cases.push((rate, told));
        }
    }
    // Every run of every case at once (each on its own FMU instance).
    let mut specs = Vec::new();
    let mut configs = Vec::new();
    for &(rate, told) in &cases {
        for &seed in seeds {
            let c = drifting(cfg, rate, told, seed)?;
            let (_, all) = arm_specs(&c)?;
            specs.push(
                all.into_iter()
                    .filter(|s| ARMS.contains(&s.name.as_str()))
                    .collect::<Vec<_>>(),
            );
            configs.push(c);
        }
    }
    let flat: Vec<_> = specs.iter().flatten().cloned().collect();
    let mut results = run_arms(&flat, true).into_iter();
    let mut stopped_early = Vec::new();
    let mut entries = Vec::new();
    let mut run = 0;
    for &(rate, told) in &cases {
        let mut by_estimator: Vec<(String, Vec<Series>)> = Vec::new();
        let mut push = |name: String, s: Series| match by_estimator.iter_mut().find(|e| e.0 == name)
        {
            Some(e) => e.1.push(s),
            None => by_estimator.push((name, vec![s])),
        };
        for &seed in seeds {
            let (s, c) = (&specs[run], &configs[run]);
            run += 1;
            let r: Vec<ArmResult> = results.by_ref().take(s.len()).collect();
            let reference = s.iter().position(|x| x.name == "baseline").map(|k| &r[k]);
            for (spec, res) in s.iter().zip(&r) {
                if let Some(e) = &res.error {
                    stopped_early.push(format!(
                        "{} told={told} seed {seed} {}: {e}",
                        rate.label(),
                        spec.name
                    ));
                    continue;
                }
                if let Some(series) = of_arm(res, reference) {
                    push(spec.name.clone(), series);
                }
                if spec.name != "baseline-tuned" {
                    let joint = joint_replay(c, spec, res, seed, told)?;
                    push(format!("joint on {}", spec.name), joint);
                }
            }
        }
        for (name, series) in by_estimator {
            entries.push(entry(rate, told, name, &series, cycle_s, settle_s));
        }
    }
    Ok(DriftStudy {
        seeds: seeds.to_vec(),
        cycle_s,
        entries,
        stopped_early,
    })
}

/// The rates `hess drift` and `--drift` run by default: none, the 5 %/h + 1 %/h, and
/// 30 %/h + 5 %/h.
pub const DEFAULT_RATES: [Rate; 3] = [
    Rate {
        r_growth_per_hour: 0.0,
        q_fade_per_hour: 0.0,
    },
    Rate {
        r_growth_per_hour: 0.05,
        q_fade_per_hour: 0.01,
    },
    Rate {
        r_growth_per_hour: 0.3,
        q_fade_per_hour: 0.05,
    },
];

/// Add the study to a written report: its section at the end of `report.md`, `drift` in
/// `summary.json`.
pub fn append_to_report(out: &std::path::Path, st: &DriftStudy) -> Result<(), String> {
    let io = |p: &std::path::Path, e: std::io::Error| format!("{}: {e}", p.display());
    let report = out.join("report.md");
    let mut md = std::fs::read_to_string(&report).map_err(|e| io(&report, e))?;
    section(&mut md, st);
    std::fs::write(&report, md).map_err(|e| io(&report, e))?;
    let summary = out.join("summary.json");
    let text = std::fs::read_to_string(&summary).map_err(|e| io(&summary, e))?;
    // Spliced in before the closing brace, so that the other keys keep their order.
    let body = text
        .trim_end()
        .strip_suffix('}')
        .ok_or_else(|| format!("{}: not a JSON object", summary.display()))?;
    let value = serde_json::to_string_pretty(st).map_err(|e| e.to_string())?;
    let text = format!(
        "{},\n  \"drift\": {}\n}}",
        body.trim_end(),
        value.replace('\n', "\n  ")
    );
    std::fs::write(&summary, text).map_err(|e| io(&summary, e))
}

/// The SIC arm's rows on screen.
pub fn print_sic(st: &DriftStudy) {
    println!(
        "identification under drift (SIC arm, {} seeds; report section):",
        st.seeds.len()
    );
    for e in st.entries.iter().filter(|e| e.estimator == "sic") {
        println!(
            "  {:<12} told {:<3}: SoC final {} %, Q final {} %, R_s RMS last cycle {} mΩ, flagged {}/{}, re-identifications {}",
            e.rate.label(),
            if e.told { "yes" } else { "no" },
            pm(&e.soc_final_error_percent, 2),
            pm(&e.q_final_error_percent, 1),
            pm(&e.rs_last_cycle_rms_mohm, 3),
            e.flagged_at_end,
            e.n_seeds,
            pm(&e.reidentifications, 1),
        );
    }
}

/// The study as a report section.
pub fn section(m: &mut String, st: &DriftStudy) {
    let _ = writeln!(m, "\n## Identification under drift\n");
    let _ = writeln!(
        m,
        "The identifying arms with the cell drifting (`resistance_growth_per_hour` on R_s and R_t, \
         `capacity_fade_per_hour` on Q), the estimators told of the rate (`[estimator.drift]`) or \
         not, over seeds {:?}; `joint on <arm>` is the joint EKF (as tuned for that recording) \
         replayed open loop on the arm's recording. Mean ± 95 % over the seeds, at the run's end; \
         RMS over the last cycle ({:.0} s). \"flagged\": seeds whose estimates carry an open \
         episode at the end; \"any\": seeds with any episode (without drift: false alarms); \
         \"unflagged far off\": samples with an estimate outside [0.5, 2] × truth and no flag, \
         after its filter settled (all seeds). Re-identification losses: over the MPC− baseline \
         arm's on the same span.\n",
        st.seeds, st.cycle_s
    );
    let _ = writeln!(
        m,
        "| R growth / Q fade per h | told | estimator | SoC final (%) | Q final (%) | R_s RMS last cycle (mΩ) | R_t RMS last cycle (mΩ) | flagged | any | first flag (s) | first off by 10 % (s) | unflagged far off | re-identifications | their extra losses (kJ) |"
    );
    let _ = writeln!(
        m,
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for e in &st.entries {
        let n = e.n_seeds;
        let opt = |c: &MeanCi, d: usize| {
            if c.n == 0 {
                "–".to_string()
            } else {
                pm(c, d)
            }
        };
        let _ = writeln!(
            m,
            "| {} | {} | `{}` | {} | {} | {} | {} | {}/{n} | {}/{n} | {} | {} | {} | {} | {} |",
            e.rate.label(),
            if e.told { "yes" } else { "no" },
            e.estimator,
            pm(&e.soc_final_error_percent, 2),
            pm(&e.q_final_error_percent, 1),
            pm(&e.rs_last_cycle_rms_mohm, 3),
            pm(&e.rt_last_cycle_rms_mohm, 3),
            e.flagged_at_end,
            e.any_episode,
            opt(&e.first_flag_s, 0),
            opt(&e.first_off_by_10_percent_s, 0),
            e.unflagged_far_off_samples,
            pm(&e.reidentifications, 1),
            opt(&e.reidentification_extra_loss_kj, 1),
        );
    }
    if !st.stopped_early.is_empty() {
        let _ = writeln!(
            m,
            "\nStopped early (left out): {}",
            st.stopped_early.join("; ")
        );
    }
}
