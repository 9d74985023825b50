//! The numbers of an experiment, computed from its arms: energies and solver statistics per arm,
//! the energy comparisons, the identification errors over the SIC sequence's step windows, the
//! injected lines, and the pre-flight bound beside the charge drawn. A number without data is
//! `None` (JSON `null`) with its reason in [`Summary::reasons`].

use std::collections::BTreeMap;

use serde::Serialize;

use crate::runner::config::RunConfig;
use crate::runner::preflight::Preflight;
use crate::runner::{ArmResult, ArmSpec, Sample};

use super::metrics::{self, EnergySummary, SolverSummary, Window};

#[derive(Debug, Clone, Serialize)]
pub struct ArmSummary {
    pub name: String,
    pub duration_s: f64,
    pub wall_time_s: f64,
    pub error: Option<String>,
    pub energy: EnergySummary,
    pub solver: SolverSummary,
    /// The consistency monitor's record of the arm's estimates (`null` without an estimator):
    /// every episode, from when, which estimates, why ([`crate::estimation::monitor`]).
    pub trust: Option<crate::estimation::Trust>,
    /// The SIC supervisor's re-identifications, each with what it cost.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub reidentifications: Vec<metrics::ReidentificationCost>,
}

/// Identification errors of one arm; `None` (JSON `null`) where the arm has no data, with the
/// reason in [`Summary::reasons`] under `"<arm>.<field>"`.
#[derive(Debug, Clone, Serialize)]
pub struct Identification {
    /// Windows: step 1 (R_s), step 2 (R_t, τ), step 3 (SoC, Q), from the steps the SIC sequence
    /// went through; the baseline is scored over the same windows.
    pub window_rs: Option<Window>,
    pub window_rc: Option<Window>,
    pub window_soc: Option<Window>,
    pub rs_rms_mohm: Option<f64>,
    /// Over the second half of the R_s window (after the convergence from the initial guess).
    pub rs_rms_second_half_mohm: Option<f64>,
    pub rs_final_error_mohm: Option<f64>,
    pub rt_rms_mohm: Option<f64>,
    pub rt_final_error_mohm: Option<f64>,
    /// Final R_t and τ errors relative to the truth (%): the end of step 2 for the SIC arm.
    pub rt_final_error_percent: Option<f64>,
    pub tau_final_error_percent: Option<f64>,
    pub tau_rms_s: Option<f64>,
    pub tau_final_error_s: Option<f64>,
    pub soc_rms: Option<f64>,
    pub soc_final_error: Option<f64>,
    pub q_final_error_ah: Option<f64>,
    pub voltage_error_rms_mv: Option<f64>,
    /// Convergence (s from the window's start until within ±5 % of the truth for good,
    /// [`metrics::convergence_time`]): the same definition for every arm.
    pub rs_convergence_s: Option<f64>,
    pub rt_convergence_s: Option<f64>,
    pub tau_convergence_s: Option<f64>,
    pub q_convergence_s: Option<f64>,
}

#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub config_name: String,
    pub arms: Vec<ArmSummary>,
    pub energy_increase_0p5hz_percent: Option<f64>,
    pub energy_increase_0p05hz_percent: Option<f64>,
    /// What the injection alone costs, on equal delivered energy: the extra losses of MPC+ over
    /// MPC− with the same T_s and λ1, in % of that MPC−'s internal energy. (Internal energy
    /// alone would mislead: the injection takes battery headroom at the peaks, so MPC+ delivers
    /// a little less and draws a little less.)
    pub injection_cost_0p5hz_percent: Option<f64>,
    pub injection_cost_0p05hz_percent: Option<f64>,
    pub sic: Identification,
    /// The baseline as described (reads `[estimator]`, like the SIC arm).
    pub baseline: Identification,
    /// The baseline as tuned by `hess tune` (`[baseline_tuned]`), when the configuration has it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub baseline_tuned: Option<Identification>,
    pub step_times: Option<crate::estimation::sequencer::StepTimes>,
    /// The SIC sequence switched on convergence (arm `sic-convergence`), scored over its own
    /// step windows, when the experiment has that arm.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sic_convergence: Option<Identification>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sic_convergence_step_times: Option<crate::estimation::sequencer::StepTimes>,
    /// The identifying arms rerun over several noise seeds (`--seeds`), when asked for.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub across_seeds: Option<super::seeds::SeedStudy>,
    /// Every estimator on every recording (`identification_study`, `information_bound`,
    /// `identification_headline`): over the seeds of `across_seeds`, else over this run's.
    #[serde(flatten)]
    pub study: Option<super::identification::IdentificationStudy>,
    /// Amplitude of the battery current at the injection frequencies in the SIC run's step
    /// windows (A), of the same in a reference arm without injection over the same window
    /// (`mpc-minus-0.2s` for 0.5 Hz, `baseline` for 0.05 Hz), the line the injection adds
    /// (modulus of the difference of complex amplitudes), and the mean commanded `I_ex`.
    pub injected_amplitude_0p5hz_a: Option<f64>,
    pub injected_amplitude_0p05hz_a: Option<f64>,
    pub reference_amplitude_0p5hz_a: Option<f64>,
    pub reference_amplitude_0p05hz_a: Option<f64>,
    pub line_added_0p5hz_a: Option<f64>,
    pub line_added_0p05hz_a: Option<f64>,
    pub mean_i_ex_0p5hz_a: Option<f64>,
    pub mean_i_ex_0p05hz_a: Option<f64>,
    /// Why a value above is `null`, by its path (`"sic.rt_rms_mohm"`).
    pub reasons: BTreeMap<String, String>,
    /// The pre-flight check's bound and what the longest arms drew.
    pub preflight: PreflightVsRun,
}

/// The charge the pre-flight check said the run needs, beside what the `sic` and `baseline`
/// arms drew (pack: `q_b_pack (SoC_b,start − min SoC_b) / η_pack`; the cell the same with its
/// own values).
#[derive(Debug, Clone, Serialize)]
pub struct PreflightVsRun {
    pub check: Preflight,
    pub drawn: Vec<Drawn>,
}

#[derive(Debug, Clone, Serialize)]
pub struct Drawn {
    pub arm: String,
    pub pack_ah: f64,
    pub cell_ah: f64,
    pub soc_cell_min: f64,
}

fn drawn(arm: &str, r: &ArmResult, check: &Preflight) -> Drawn {
    let end = &r.final_measurement;
    let states = r.samples.iter().map(|s| (s.soc_b, s.soc_cell));
    let (soc_b_min, soc_cell_min) = if r.samples.is_empty() {
        (check.pack.soc_start, check.cell.soc_start)
    } else {
        states
            .chain([(end.soc_b, end.soc_cell)])
            .fold((f64::INFINITY, f64::INFINITY), |(b, c), (x, y)| {
                (b.min(x), c.min(y))
            })
    };
    Drawn {
        arm: arm.into(),
        pack_ah: check.pack.capacity_ah * (check.pack.soc_start - soc_b_min) / check.pack.eta,
        cell_ah: check.cell.capacity_ah * (check.cell.soc_start - soc_cell_min) / check.cell.eta,
        soc_cell_min,
    }
}

pub(super) fn arm<'a>(
    specs: &'a [ArmSpec],
    results: &'a [ArmResult],
    name: &str,
) -> (&'a ArmSpec, &'a ArmResult) {
    let k = specs
        .iter()
        .position(|s| s.name == name)
        .expect("arm present");
    (&specs[k], &results[k])
}

/// End of the simulated time of an arm (s).
fn end_time(r: &ArmResult) -> f64 {
    r.samples.last().map_or(0.0, |s| s.t + s.h)
}

/// "arm `sic` stopped at t = 2533 s: the cell's SoC would leave (0, 1)", if it stopped early.
pub fn stop_note(r: &ArmResult) -> Option<String> {
    let e = r.error.as_ref()?;
    let why = if e.contains("soc_cell") && e.contains("outside (0, 1)") {
        "the cell's SoC would leave (0, 1)".to_string()
    } else if e.contains("soc_b") && e.contains("outside (0, 1)") {
        "the pack's SoC would leave (0, 1)".to_string()
    } else {
        e.clone()
    };
    Some(format!(
        "arm `{}` stopped at t = {:.0} s: {why}",
        r.spec_name,
        end_time(r)
    ))
}

/// Values that may be missing, each with the reason kept under its path.
struct Scores<'a> {
    reasons: &'a mut BTreeMap<String, String>,
}

impl Scores<'_> {
    /// `value` if finite; else `None`, the reason noted under `key`.
    fn keep(&mut self, key: &str, value: f64, why: impl FnOnce() -> String) -> Option<f64> {
        if value.is_finite() {
            return Some(value);
        }
        self.reasons.insert(key.into(), why());
        None
    }

    /// `f` of an arm's samples over `window` (`Err`: why the window does not exist).
    fn over(
        &mut self,
        key: &str,
        r: &ArmResult,
        window: &Result<Window, String>,
        f: impl Fn(&[Sample], Window) -> f64,
    ) -> Option<f64> {
        match window {
            Err(why) => self.keep(key, f64::NAN, || why.clone()),
            Ok(w) => self.keep(key, f(&r.samples, *w), || match stop_note(r) {
                Some(note) if end_time(r) <= w.from_s + 1e-9 => format!("not reached ({note})"),
                _ => format!("no estimate over [{:.0}, {:.0}) s", w.from_s, w.to_s),
            }),
        }
    }
}

/// The windows of the three steps from the steps the SIC arm went through; a step it never
/// reached has none, with the reason.
fn step_windows(sic: &ArmResult) -> [Result<Window, String>; 3] {
    let end = end_time(sic);
    let times = sic.step_times.unwrap_or_default();
    let starts = [
        Some(0.0).filter(|_| end > 0.0),
        times.step2_start,
        times.step3_start,
    ];
    let why = |step: usize| match stop_note(sic) {
        Some(note) => format!("not reached ({note})"),
        None if end == 0.0 => "not reached (arm `sic` did not run)".to_string(),
        None => format!(
            "not reached (the SIC sequence ended at t = {end:.0} s, before step {step}; more \
             `scenario.cycles` or shorter steps reach it)"
        ),
    };
    std::array::from_fn(|k| match starts[k] {
        Some(from_s) => Ok(Window {
            from_s,
            to_s: starts.get(k + 1).copied().flatten().unwrap_or(end),
        }),
        None => Err(why(k + 1)),
    })
}

fn identification(
    name: &str,
    r: &ArmResult,
    windows: &[Result<Window, String>; 3],
    scores: &mut Scores,
) -> Identification {
    let rs = |s: &Sample| (s.r_s_hat, s.r_s_cell);
    let rt = |s: &Sample| (s.r_t_hat, s.r_t_cell);
    let tau = |s: &Sample| (s.tau_hat, s.tau_cell);
    let soc = |s: &Sample| (s.soc_hat, s.soc_cell);
    let q = |s: &Sample| (s.q_hat_ah, s.q_cell_ah);
    let [w_rs, w_rc, w_soc] = windows;
    let second_half = w_rs.clone().map(|w| Window {
        from_s: 0.5 * (w.from_s + w.to_s),
        to_s: w.to_s,
    });
    // Not converged is a result, not missing data: say so.
    let mut converged = |field: &str, w: &Result<Window, String>, f: fn(&Sample) -> (f64, f64)| {
        let key = format!("{name}.{field}");
        match w {
            Ok(w) if r.samples.iter().any(|s| w.contains(s.t)) => {
                scores.keep(&key, metrics::convergence_time(&r.samples, *w, f), || {
                    format!(
                        "not converged (outside ±{:.0} % of the truth at the end of [{:.0}, {:.0}) s)",
                        100.0 * metrics::CONVERGENCE_BAND,
                        w.from_s,
                        w.to_s
                    )
                })
            }
            _ => scores.over(&key, r, w, |_, _| f64::NAN),
        }
    };
    let rs_convergence_s = converged("rs_convergence_s", w_rs, rs);
    let rt_convergence_s = converged("rt_convergence_s", w_rc, rt);
    let tau_convergence_s = converged("tau_convergence_s", w_rc, tau);
    let q_convergence_s = converged("q_convergence_s", w_soc, q);
    let mut m = |field: &str, w: &Result<Window, String>, f: &dyn Fn(&[Sample], Window) -> f64| {
        scores.over(&format!("{name}.{field}"), r, w, f)
    };
    let rms = |scale: f64, f: fn(&Sample) -> (f64, f64)| {
        move |s: &[Sample], w: Window| scale * metrics::rms_error(s, w, f)
    };
    let fin = |scale: f64, f: fn(&Sample) -> (f64, f64)| {
        move |s: &[Sample], w: Window| scale * metrics::final_error(s, w, f)
    };
    let rel = |f: fn(&Sample) -> (f64, f64)| {
        move |s: &[Sample], w: Window| 100.0 * metrics::final_relative_error(s, w, f)
    };
    Identification {
        window_rs: w_rs.clone().ok(),
        window_rc: w_rc.clone().ok(),
        window_soc: w_soc.clone().ok(),
        rs_rms_mohm: m("rs_rms_mohm", w_rs, &rms(1e3, rs)),
        rs_rms_second_half_mohm: m("rs_rms_second_half_mohm", &second_half, &rms(1e3, rs)),
        rs_final_error_mohm: m("rs_final_error_mohm", w_rs, &fin(1e3, rs)),
        rt_rms_mohm: m("rt_rms_mohm", w_rc, &rms(1e3, rt)),
        rt_final_error_mohm: m("rt_final_error_mohm", w_rc, &fin(1e3, rt)),
        rt_final_error_percent: m("rt_final_error_percent", w_rc, &rel(rt)),
        tau_rms_s: m("tau_rms_s", w_rc, &rms(1.0, tau)),
        tau_final_error_percent: m("tau_final_error_percent", w_rc, &rel(tau)),
        tau_final_error_s: m("tau_final_error_s", w_rc, &fin(1.0, tau)),
        soc_rms: m("soc_rms", w_soc, &rms(1.0, soc)),
        soc_final_error: m("soc_final_error", w_soc, &fin(1.0, soc)),
        q_final_error_ah: m("q_final_error_ah", w_soc, &fin(1.0, q)),
        voltage_error_rms_mv: m(
            "voltage_error_rms_mv",
            w_soc,
            &rms(1e3, |s| (s.voltage_error_v, 0.0)),
        ),
        rs_convergence_s,
        rt_convergence_s,
        tau_convergence_s,
        q_convergence_s,
    }
}

/// The arms that identify the cell, in report order.
pub const IDENTIFYING_ARMS: [&str; 4] = ["sic", "sic-convergence", "baseline", "baseline-tuned"];

/// The identification of each identifying arm present in `specs`, scored as in [`summarize`]:
/// over the `sic` arm's step windows, `sic-convergence` over its own. Needs the `sic` arm.
pub(super) fn identifications(
    specs: &[ArmSpec],
    results: &[ArmResult],
) -> Vec<(String, Identification)> {
    let mut reasons = BTreeMap::new();
    let mut scores = Scores {
        reasons: &mut reasons,
    };
    let sic_windows = step_windows(arm(specs, results, "sic").1);
    IDENTIFYING_ARMS
        .iter()
        .filter_map(|&name| {
            let k = specs.iter().position(|s| s.name == name)?;
            let r = &results[k];
            let windows = match name {
                "sic-convergence" => step_windows(r),
                _ => sic_windows.clone(),
            };
            Some((
                name.to_string(),
                identification(name, r, &windows, &mut scores),
            ))
        })
        .collect()
}

/// The arm a re-identification's energy is measured against: the MPC− baseline, which runs the
/// same demand without injection.
fn reference_arm<'a>(specs: &[ArmSpec], results: &'a [ArmResult]) -> Option<&'a ArmResult> {
    let k = specs.iter().position(|s| s.name == "baseline")?;
    Some(&results[k])
}

/// Below this internal energy (kJ) of the reference arm, a percentage against it is not defined.
const MIN_REFERENCE_ENERGY_KJ: f64 = 1e-3;

pub fn summarize(
    cfg: &RunConfig,
    specs: &[ArmSpec],
    results: &[ArmResult],
    check: &Preflight,
) -> Summary {
    let arms: Vec<ArmSummary> = specs
        .iter()
        .zip(results)
        .map(|(s, r)| ArmSummary {
            name: s.name.clone(),
            duration_s: end_time(r),
            wall_time_s: r.wall_time_s,
            error: r.error.clone(),
            energy: metrics::energy(r),
            solver: metrics::solver(r),
            trust: r.trust.clone(),
            reidentifications: metrics::reidentification_costs(r, reference_arm(specs, results)),
        })
        .collect();
    let mut reasons = BTreeMap::new();
    let mut scores = Scores {
        reasons: &mut reasons,
    };
    let (_, sic) = arm(specs, results, "sic");
    let (_, baseline) = arm(specs, results, "baseline");
    let (_, ref_0p5) = arm(specs, results, "mpc-minus-0.2s");
    // Energy comparisons need every arm of the pair over its whole cycle.
    let whole = |name: &str| {
        let r = arm(specs, results, name).1;
        match stop_note(r) {
            Some(note) => Err(format!(
                "not reached ({note}): the energies compare whole cycles"
            )),
            None => Ok(metrics::energy(r)),
        }
    };
    let mut ratio =
        |key: &str, a: &str, b: &str, f: &dyn Fn(&EnergySummary, &EnergySummary) -> f64| match (
            whole(a),
            whole(b),
        ) {
            // A percentage of (next to) nothing is noise, not a result.
            (Ok(_), Ok(y)) if y.internal_kj.abs() < MIN_REFERENCE_ENERGY_KJ => {
                scores.keep(key, f64::NAN, || {
                    format!(
                        "not defined: `{b}` used {:.1e} kJ (the demand is about zero)",
                        y.internal_kj
                    )
                })
            }
            (Ok(x), Ok(y)) => scores.keep(key, f(&x, &y), || "not defined".into()),
            (Err(why), _) | (_, Err(why)) => scores.keep(key, f64::NAN, || why),
        };
    let increase =
        |x: &EnergySummary, y: &EnergySummary| 100.0 * (x.internal_kj / y.internal_kj - 1.0);
    let cost =
        |x: &EnergySummary, y: &EnergySummary| 100.0 * (x.loss_kj - y.loss_kj) / y.internal_kj;
    let energy_increase_0p5hz_percent = ratio(
        "energy_increase_0p5hz_percent",
        "mpc-plus-0.5hz",
        "mpc-minus",
        &increase,
    );
    let energy_increase_0p05hz_percent = ratio(
        "energy_increase_0p05hz_percent",
        "mpc-plus-0.05hz",
        "mpc-minus",
        &increase,
    );
    let injection_cost_0p5hz_percent = ratio(
        "injection_cost_0p5hz_percent",
        "mpc-plus-0.5hz",
        "mpc-minus-0.2s",
        &cost,
    );
    let injection_cost_0p05hz_percent = ratio(
        "injection_cost_0p05hz_percent",
        "mpc-plus-0.05hz",
        "mpc-minus",
        &cost,
    );
    let windows = step_windows(sic);
    let [w_rs, w_rc, _] = &windows;
    let mut line =
        |key: &str,
         r: &ArmResult,
         w: &Result<Window, String>,
         f: &dyn Fn(&[Sample], Window) -> f64| { scores.over(key, r, w, f) };
    let amplitude =
        |f_hz: f64| move |s: &[Sample], w: Window| metrics::injected_amplitude(s, w, f_hz);
    let added = |reference: &ArmResult, f_hz: f64| {
        let reference = reference.samples.clone();
        move |s: &[Sample], w: Window| metrics::line_added(s, &reference, w, f_hz)
    };
    let mean_i_ex = |s: &[Sample], w: Window| metrics::mean_i_ex(s, w);
    let injected_amplitude_0p5hz_a = line("injected_amplitude_0p5hz_a", sic, w_rs, &amplitude(0.5));
    let injected_amplitude_0p05hz_a =
        line("injected_amplitude_0p05hz_a", sic, w_rc, &amplitude(0.05));
    let reference_amplitude_0p5hz_a = line(
        "reference_amplitude_0p5hz_a",
        ref_0p5,
        w_rs,
        &amplitude(0.5),
    );
    let reference_amplitude_0p05hz_a = line(
        "reference_amplitude_0p05hz_a",
        baseline,
        w_rc,
        &amplitude(0.05),
    );
    let line_added_0p5hz_a = line("line_added_0p5hz_a", sic, w_rs, &added(ref_0p5, 0.5));
    let line_added_0p05hz_a = line("line_added_0p05hz_a", sic, w_rc, &added(baseline, 0.05));
    let mean_i_ex_0p5hz_a = line("mean_i_ex_0p5hz_a", sic, w_rs, &mean_i_ex);
    let mean_i_ex_0p05hz_a = line("mean_i_ex_0p05hz_a", sic, w_rc, &mean_i_ex);
    let sic_id = identification("sic", sic, &windows, &mut scores);
    let baseline_id = identification("baseline", baseline, &windows, &mut scores);
    let find = |name: &str| {
        specs
            .iter()
            .position(|s| s.name == name)
            .map(|k| &results[k])
    };
    let baseline_tuned_id =
        find("baseline-tuned").map(|r| identification("baseline_tuned", r, &windows, &mut scores));
    let sic_convergence = find("sic-convergence");
    let sic_convergence_id = sic_convergence
        .map(|r| identification("sic_convergence", r, &step_windows(r), &mut scores));
    for (k, w) in ["window_rs", "window_rc", "window_soc"]
        .iter()
        .zip(&windows)
    {
        if let Err(why) = w {
            for arm in ["sic", "baseline"] {
                scores.reasons.insert(format!("{arm}.{k}"), why.clone());
            }
        }
    }
    Summary {
        config_name: cfg.name.clone(),
        energy_increase_0p5hz_percent,
        energy_increase_0p05hz_percent,
        injection_cost_0p5hz_percent,
        injection_cost_0p05hz_percent,
        sic: sic_id,
        baseline: baseline_id,
        baseline_tuned: baseline_tuned_id,
        step_times: sic.step_times,
        sic_convergence: sic_convergence_id,
        sic_convergence_step_times: sic_convergence.and_then(|r| r.step_times),
        across_seeds: None,
        study: None,
        injected_amplitude_0p5hz_a,
        injected_amplitude_0p05hz_a,
        reference_amplitude_0p5hz_a,
        reference_amplitude_0p05hz_a,
        line_added_0p5hz_a,
        line_added_0p05hz_a,
        mean_i_ex_0p5hz_a,
        mean_i_ex_0p05hz_a,
        reasons,
        preflight: PreflightVsRun {
            check: check.clone(),
            drawn: vec![drawn("sic", sic, check), drawn("baseline", baseline, check)],
        },
        arms,
    }
}

impl Summary {
    /// `v` formatted by `f`, or the reason it is missing (kept under `key`).
    pub fn show(&self, key: &str, v: Option<f64>, f: impl Fn(f64) -> String) -> String {
        match v {
            Some(x) => f(x),
            None => self
                .reasons
                .get(key)
                .cloned()
                .unwrap_or_else(|| "not available".into()),
        }
    }
}
