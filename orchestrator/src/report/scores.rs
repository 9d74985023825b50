//! Scoring an experiment's arms: finding an arm, the step windows of the SIC sequence, values
//! that may be missing (each with its reason), and the identification errors of one arm over
//! those windows. Used by the summary (one run) and the seed study (many).

use std::collections::BTreeMap;

use serde::Serialize;

use super::metrics::{self, Window};
use crate::runner::{ArmResult, ArmSpec, Sample};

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
pub(super) fn end_time(r: &ArmResult) -> f64 {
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
pub(super) struct Scores<'a> {
    pub(super) reasons: &'a mut BTreeMap<String, String>,
}

impl Scores<'_> {
    /// `value` if finite; else `None`, the reason noted under `key`.
    pub(super) fn keep(
        &mut self,
        key: &str,
        value: f64,
        why: impl FnOnce() -> String,
    ) -> Option<f64> {
        if value.is_finite() {
            return Some(value);
        }
        self.reasons.insert(key.into(), why());
        None
    }

    /// `f` of an arm's samples over `window` (`Err`: why the window does not exist).
    pub(super) fn over(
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
pub(super) fn step_windows(sic: &ArmResult) -> [Result<Window, String>; 3] {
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

pub(super) fn identification(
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
