//! The identification study: what the injection buys and what the estimator buys, separated.
//!
//! Recordings {MPC− (`baseline`), SIC (`sic`)} × estimators {sequential, multi-scale EKF, joint
//! EKF} × {as described (`[estimator]`), as tuned (the study's sections, all tuned by
//! `hess tune` with one procedure, budget and tuning data)}, each estimator replayed offline on
//! each seed's recording of the cell current and noisy voltage and scored over the SIC
//! sequence's windows of that seed. Only the closed loop feeds R̂_s back into MPC+, and there it
//! is the arm's own (sequential) estimate: a replay of another estimator on the SIC recording is
//! open loop. Beside every estimator: the information bound ([`crate::estimation::fisher`]) of the
//! same recording, and each estimator's spread across seeds as a multiple of it.

use rayon::prelude::*;
use serde::Serialize;

use super::stats::MeanCi;
use crate::estimation::fisher::{self, Bound};
use crate::estimation::replay::{ReplayErrors, Span, StepWindows, errors, replay_monitored};
use crate::estimation::{EstimatorConfig, Method, Trace};
use crate::runner::config::RunConfig;
use crate::runner::{ArmResult, ArmSpec};
use crate::tune::{Recording, Target};

/// One seed's recordings and the windows they are scored over.
#[derive(Debug, Clone)]
pub struct SeedRecordings {
    pub seed: i32,
    pub windows: StepWindows,
    /// `(recording, trace)` for the arms that ran to the end.
    pub traces: Vec<(Recording, Trace)>,
}

/// The recordings of one seed's run of the arms `specs` (`None` without a `sic` arm that ran to
/// its end: the windows are its steps).
pub fn recordings_of(
    seed: i32,
    specs: &[ArmSpec],
    results: &[ArmResult],
) -> Option<SeedRecordings> {
    let find = |name: &str| {
        let k = specs.iter().position(|s| s.name == name)?;
        let r = &results[k];
        r.error.is_none().then_some((&specs[k], r))
    };
    let (_, sic) = find("sic")?;
    let times = sic.step_times?;
    let end = sic.samples.last()?.t + 1e-9;
    let start = sic.samples.first()?.t;
    let windows = StepWindows::new(start, times.step2_start?, times.step3_start?, end);
    let traces = Recording::ALL
        .into_iter()
        .filter_map(|rec| {
            let (spec, r) = find(rec.arm())?;
            let switching = spec.estimator_config.sequencer.switching;
            Some((rec, r.trace(seed, switching)))
        })
        .collect();
    Some(SeedRecordings {
        seed,
        windows,
        traces,
    })
}

/// One (recording, estimator, tuning) over the seeds.
#[derive(Debug, Clone, Serialize)]
pub struct StudyEntry {
    /// The arm whose recording was replayed.
    pub data: &'static str,
    pub estimator: &'static str,
    pub tuned: bool,
    /// The configuration section of the tuned values (`None`: `[estimator]` as described).
    pub section: Option<String>,
    pub n_seeds: usize,
    pub rs_rms_mohm: MeanCi,
    pub rs_final_error_mohm: MeanCi,
    pub rt_rms_mohm: MeanCi,
    pub rt_final_error_percent: MeanCi,
    pub tau_rms_s: MeanCi,
    pub tau_final_error_percent: MeanCi,
    pub soc_rms_percent: MeanCi,
    pub soc_final_error_percent: MeanCi,
    pub q_final_error_ah: MeanCi,
    /// Standard deviation across seeds of the final estimates (mΩ, mΩ, s, Ah, %), the same units
    /// as [`Bound`].
    pub spread: Bound,
    /// `spread / bound` per parameter (the bound from the recording's start to the end of the
    /// parameter's window): 1 is efficient.
    pub spread_over_bound: Bound,
    /// Seeds whose replay failed (`seed: error`); left out of the means.
    pub failed: Vec<String>,
    /// Seeds whose estimates the consistency monitor flagged at the end (an episode open).
    pub flagged_seeds: usize,
}

/// The bound of one recording's window (mean over the seeds).
#[derive(Debug, Clone, Serialize)]
pub struct WindowBound {
    pub data: &'static str,
    /// `step1` (R_s), `step2` (R_t, τ), `step3` (SoC, Q).
    pub window: &'static str,
    /// The window, from the first seed's recording.
    pub span: Span,
    /// From the window's samples alone, every parameter and initial state unknown.
    pub window_alone: Bound,
    /// From the recording's start to the window's end: the bound for an estimator that has seen
    /// everything up to then (what a final error is compared with).
    pub from_start: Bound,
    /// From the start, on R_s alone with the rest of the cell known (mΩ).
    pub rs_rest_known_mohm: Option<f64>,
}

#[derive(Debug, Clone, Serialize)]
pub struct IdentificationStudy {
    #[serde(rename = "identification_seeds")]
    pub seeds: Vec<i32>,
    #[serde(rename = "identification_study")]
    pub entries: Vec<StudyEntry>,
    pub information_bound: Vec<WindowBound>,
    /// Per recording: the R_s RMS error no estimator can go below, from the samples before the
    /// first cell current (where every estimate is still its initial guess).
    pub rs_rms_floor: Vec<RsFloor>,
    /// The MPC− entry with the smallest mean R_s RMS error (the strongest baseline), and the SIC
    /// arm's reduction against it, per seed.
    #[serde(rename = "identification_headline")]
    pub best_mpc_minus: Option<BestBaseline>,
}

/// The standstill at a recording's start: until the cell current first reaches the excitation
/// gate's threshold, no estimator has data on `R_s` and each keeps its initial guess.
#[derive(Debug, Clone, Serialize)]
pub struct RsFloor {
    pub data: &'static str,
    pub standstill_s: MeanCi,
    /// `RMS(R_s,0 − R_s)` over those samples, divided over the whole step-1 window (mΩ).
    pub rs_rms_floor_mohm: MeanCi,
}

#[derive(Debug, Clone, Serialize)]
pub struct BestBaseline {
    pub estimator: &'static str,
    pub tuned: bool,
    /// `100 (1 − SIC / best)` of the R_s RMS error, paired by seed (SIC: the sequential estimator
    /// as tuned on the SIC recording, i.e. the closed-loop arm's own estimates).
    pub rs_rms_reduction_percent: MeanCi,
}

impl IdentificationStudy {
    pub fn entry(&self, data: &str, estimator: Method, tuned: bool) -> Option<&StudyEntry> {
        self.entries
            .iter()
            .find(|e| e.data == data && e.estimator == estimator.key() && e.tuned == tuned)
    }
}

/// Why the study has no headline (for `summary.json`'s reasons).
pub const NO_RECORDING: &str = "not reached (no seed's `sic` arm ran to its end: the study \
replays the `sic` and `baseline` recordings over its step windows)";

/// Every (recording, estimator, tuning) the configuration has, in table order.
fn variants(cfg: &RunConfig) -> Result<Vec<(Target, Option<String>, EstimatorConfig)>, String> {
    let mut out = Vec::new();
    for target in Target::all() {
        out.push((target, None, cfg.estimator.clone()));
        let section = target.section();
        if let Some(tuned) = cfg.tuned_estimator(&section)? {
            out.push((target, Some(section), tuned));
        }
    }
    Ok(out)
}

/// Run the study on `recordings` (one per seed).
pub fn study(
    cfg: &RunConfig,
    recordings: &[SeedRecordings],
) -> Result<IdentificationStudy, String> {
    let variants = variants(cfg)?;
    let jobs: Vec<(usize, usize)> = (0..variants.len())
        .flat_map(|v| (0..recordings.len()).map(move |k| (v, k)))
        .collect();
    // Each job replays one estimator on one seed's recording: independent, any thread order.
    let results: Vec<Option<Result<ReplayErrors, String>>> = jobs
        .par_iter()
        .map(|&(v, k)| {
            let (target, _, est_cfg) = &variants[v];
            let rec = &recordings[k];
            let trace = &rec.traces.iter().find(|(r, _)| r == &target.recording)?.1;
            Some(
                replay_monitored(target.method, est_cfg, trace)
                    .map(|(est, trust)| ReplayErrors {
                        flagged_at_end: !trust.flagged_now().is_empty(),
                        ..errors(trace, &est, &rec.windows)
                    })
                    .map_err(|e| format!("seed {}: {e}", rec.seed)),
            )
        })
        .collect();
    let bounds = information_bounds(cfg, recordings);
    let entries: Vec<StudyEntry> = variants
        .iter()
        .enumerate()
        .map(|(v, (target, section, _))| {
            let per_seed: Vec<&Option<Result<ReplayErrors, String>>> = jobs
                .iter()
                .zip(&results)
                .filter(|((jv, _), _)| *jv == v)
                .map(|(_, r)| r)
                .collect();
            entry(*target, section.clone(), &per_seed, &bounds)
        })
        .collect();
    let best_mpc_minus = best_baseline(&entries, &jobs, &results, &variants);
    Ok(IdentificationStudy {
        seeds: recordings.iter().map(|r| r.seed).collect(),
        entries,
        information_bound: bounds,
        rs_rms_floor: match recordings.is_empty() {
            true => Vec::new(),
            false => Recording::ALL
                .into_iter()
                .map(|r| rs_floor(cfg, recordings, r))
                .collect(),
        },
        best_mpc_minus,
    })
}

fn entry(
    target: Target,
    section: Option<String>,
    per_seed: &[&Option<Result<ReplayErrors, String>>],
    bounds: &[WindowBound],
) -> StudyEntry {
    let ok: Vec<&ReplayErrors> = per_seed
        .iter()
        .filter_map(|r| r.as_ref().and_then(|r| r.as_ref().ok()))
        .collect();
    let failed = per_seed
        .iter()
        .filter_map(|r| r.as_ref().and_then(|r| r.as_ref().err().cloned()))
        .collect();
    let over = |f: fn(&ReplayErrors) -> f64| MeanCi::of(ok.iter().map(|e| f(e)));
    let sd = |f: fn(&ReplayErrors) -> f64, scale: f64| {
        let m = over(f);
        (m.n >= 2 && m.std.is_finite()).then_some(scale * m.std)
    };
    let spread = Bound {
        rs_mohm: sd(|e| e.rs_final_ohm, 1e3),
        rt_mohm: sd(|e| e.rt_final_ohm, 1e3),
        tau_s: sd(|e| e.tau_final_s, 1.0),
        q_ah: sd(|e| e.q_final_ah, 1.0),
        soc_end_percent: sd(|e| e.soc_final_error, 100.0),
    };
    let data = target.recording.arm();
    let bound_of = |window: &str| {
        bounds
            .iter()
            .find(|b| b.data == data && b.window == window)
            .map(|b| b.from_start)
    };
    let ratio = |s: Option<f64>, b: Option<Bound>, f: fn(&Bound) -> Option<f64>| {
        Some(s? / b.as_ref().and_then(f)?)
    };
    let (b1, b2, b3) = (bound_of("step1"), bound_of("step2"), bound_of("step3"));
    StudyEntry {
        data,
        estimator: target.method.key(),
        tuned: section.is_some(),
        section,
        n_seeds: ok.len(),
        rs_rms_mohm: over(|e| e.rs_rms_mohm),
        rs_final_error_mohm: over(|e| e.rs_final_error_mohm),
        rt_rms_mohm: over(|e| e.rt_rms_mohm),
        rt_final_error_percent: over(|e| e.rt_final_error_percent),
        tau_rms_s: over(|e| e.tau_rms_s),
        tau_final_error_percent: over(|e| e.tau_final_error_percent),
        soc_rms_percent: over(|e| e.soc_rms_percent),
        soc_final_error_percent: over(|e| e.soc_final_error_percent),
        q_final_error_ah: over(|e| e.q_final_error_ah),
        spread,
        spread_over_bound: Bound {
            rs_mohm: ratio(spread.rs_mohm, b1, |b| b.rs_mohm),
            rt_mohm: ratio(spread.rt_mohm, b2, |b| b.rt_mohm),
            tau_s: ratio(spread.tau_s, b2, |b| b.tau_s),
            q_ah: ratio(spread.q_ah, b3, |b| b.q_ah),
            soc_end_percent: ratio(spread.soc_end_percent, b3, |b| b.soc_end_percent),
        },
        failed,
        flagged_seeds: ok.iter().filter(|e| e.flagged_at_end).count(),
    }
}

fn rs_floor(cfg: &RunConfig, recordings: &[SeedRecordings], recording: Recording) -> RsFloor {
    let threshold = cfg.estimator.gating.min_current_rms_a;
    let r_s0 = cfg.estimator.initial.r_s_ohm;
    let (mut standstill, mut floor) = (Vec::new(), Vec::new());
    for rec in recordings {
        let Some((_, trace)) = rec.traces.iter().find(|(r, _)| *r == recording) else {
            continue;
        };
        let window: Vec<_> = trace
            .samples
            .iter()
            .filter(|s| rec.windows.rs.contains(s.m.t))
            .collect();
        let still = window
            .iter()
            .position(|s| s.m.i_cell.abs() >= threshold)
            .unwrap_or(window.len());
        let sum: f64 = window[..still].iter().map(|s| (r_s0 - s.r_s).powi(2)).sum();
        floor.push(1e3 * (sum / window.len().max(1) as f64).sqrt());
        standstill.push(
            window
                .get(still)
                .map_or(f64::NAN, |s| s.m.t - rec.windows.rs.from_s),
        );
    }
    RsFloor {
        data: recording.arm(),
        standstill_s: MeanCi::of(standstill),
        rs_rms_floor_mohm: MeanCi::of(floor),
    }
}

/// The bound of each recording's three windows, averaged over the seeds.
fn information_bounds(cfg: &RunConfig, recordings: &[SeedRecordings]) -> Vec<WindowBound> {
    let model = crate::estimation::cell_model::CellModel {
        ocv: cfg.estimator.model.ocv,
        eta: cfg.estimator.model.eta,
    };
    let sigma = cfg.estimator.model.v_noise_std_v;
    let held = cfg.estimator.model.current_held_before;
    let mut out = Vec::new();
    for recording in Recording::ALL {
        for window in ["step1", "step2", "step3"] {
            let span_of = |w: &StepWindows| match window {
                "step1" => w.rs,
                "step2" => w.rc,
                _ => w.soc,
            };
            let mut alone = Vec::new();
            let mut from_start = Vec::new();
            let mut rs_known = Vec::new();
            for rec in recordings {
                let Some((_, trace)) = rec.traces.iter().find(|(r, _)| *r == recording) else {
                    continue;
                };
                let span = span_of(&rec.windows);
                let start = Span {
                    from_s: f64::NEG_INFINITY,
                    to_s: span.to_s,
                };
                alone.push(fisher::information(&model, trace, span, sigma, held).bound());
                let info = fisher::information(&model, trace, start, sigma, held);
                from_start.push(info.bound());
                rs_known.extend(info.rs_alone_mohm());
            }
            let Some(first) = recordings.first() else {
                continue;
            };
            out.push(WindowBound {
                data: recording.arm(),
                window,
                span: span_of(&first.windows),
                window_alone: mean_bound(&alone),
                from_start: mean_bound(&from_start),
                rs_rest_known_mohm: (!rs_known.is_empty())
                    .then(|| rs_known.iter().sum::<f64>() / rs_known.len() as f64),
            });
        }
    }
    out
}

/// Entry by entry, the mean over the seeds where the bound exists (`None` if it exists for none).
fn mean_bound(b: &[Bound]) -> Bound {
    let mean = |f: fn(&Bound) -> Option<f64>| {
        let v: Vec<f64> = b.iter().filter_map(f).collect();
        (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
    };
    Bound {
        rs_mohm: mean(|b| b.rs_mohm),
        rt_mohm: mean(|b| b.rt_mohm),
        tau_s: mean(|b| b.tau_s),
        q_ah: mean(|b| b.q_ah),
        soc_end_percent: mean(|b| b.soc_end_percent),
    }
}

/// The strongest MPC− entry by mean R_s RMS, and the SIC arm's paired reduction against it.
fn best_baseline(
    entries: &[StudyEntry],
    jobs: &[(usize, usize)],
    results: &[Option<Result<ReplayErrors, String>>],
    variants: &[(Target, Option<String>, EstimatorConfig)],
) -> Option<BestBaseline> {
    let best = (0..entries.len())
        .filter(|&v| entries[v].data == "baseline" && entries[v].rs_rms_mohm.mean.is_finite())
        .min_by(|&a, &b| {
            entries[a]
                .rs_rms_mohm
                .mean
                .total_cmp(&entries[b].rs_rms_mohm.mean)
        })?;
    // The closed-loop SIC arm's estimator: sequential, on its recording, as the arm ran it.
    let sic = variants
        .iter()
        .rposition(|(t, _, _)| *t == Target::SEQUENTIAL)?;
    let rs = |v: usize, k: usize| {
        jobs.iter()
            .zip(results)
            .find(|((jv, jk), _)| *jv == v && *jk == k)
            .and_then(|(_, r)| r.as_ref()?.as_ref().ok())
            .map_or(f64::NAN, |e| e.rs_rms_mohm)
    };
    let seeds = jobs.iter().map(|(_, k)| *k).max().map_or(0, |k| k + 1);
    Some(BestBaseline {
        estimator: entries[best].estimator,
        tuned: entries[best].tuned,
        rs_rms_reduction_percent: MeanCi::of(
            (0..seeds).map(|k| 100.0 * (1.0 - rs(sic, k) / rs(best, k))),
        ),
    })
}
