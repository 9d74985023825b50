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
use super::scores::{
    Identification, Scores, arm, end_time, identification, step_windows, stop_note,
};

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
    let [
        energy_increase_0p5hz_percent,
        energy_increase_0p05hz_percent,
        injection_cost_0p5hz_percent,
        injection_cost_0p05hz_percent,
    ] = energy_comparisons(specs, results, &mut scores);
    let windows = step_windows(sic);
    let [
        injected_amplitude_0p5hz_a,
        injected_amplitude_0p05hz_a,
        reference_amplitude_0p5hz_a,
        reference_amplitude_0p05hz_a,
        line_added_0p5hz_a,
        line_added_0p05hz_a,
        mean_i_ex_0p5hz_a,
        mean_i_ex_0p05hz_a,
    ] = injected_lines(specs, results, &windows, &mut scores);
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

/// MPC+ against MPC− (paper Table III): the internal-energy increase and the injection's cost
/// at 0.5 Hz and 0.05 Hz, in %.
fn energy_comparisons(
    specs: &[ArmSpec],
    results: &[ArmResult],
    scores: &mut Scores,
) -> [Option<f64>; 4] {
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
    [
        energy_increase_0p5hz_percent,
        energy_increase_0p05hz_percent,
        injection_cost_0p5hz_percent,
        injection_cost_0p05hz_percent,
    ]
}

/// The injected lines in the SIC arm's step windows against the reference arms (A), in the
/// order of [`Summary`]'s fields.
fn injected_lines(
    specs: &[ArmSpec],
    results: &[ArmResult],
    windows: &[Result<Window, String>; 3],
    scores: &mut Scores,
) -> [Option<f64>; 8] {
    let (_, sic) = arm(specs, results, "sic");
    let (_, baseline) = arm(specs, results, "baseline");
    let (_, ref_0p5) = arm(specs, results, "mpc-minus-0.2s");
    let [w_rs, w_rc, _] = windows;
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
    [
        injected_amplitude_0p5hz_a,
        injected_amplitude_0p05hz_a,
        reference_amplitude_0p5hz_a,
        reference_amplitude_0p05hz_a,
        line_added_0p5hz_a,
        line_added_0p05hz_a,
        mean_i_ex_0p5hz_a,
        mean_i_ex_0p05hz_a,
    ]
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
