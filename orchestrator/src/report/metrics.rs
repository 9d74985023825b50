//! Numbers of a run, computed from its samples: energies, solver statistics, identification
//! errors over stated windows, and the injected line in the battery current.

use serde::Serialize;

use crate::runner::{ArmResult, Sample};

use super::spectrum::complex_amplitude_at_times;

/// A time window `[from, to)` (s): the estimators' own (`replay::Span`), one type for both.
pub use crate::estimation::replay::Span as Window;

#[derive(Debug, Clone, Serialize)]
pub struct EnergySummary {
    /// Internal energy drawn from both storages, `∫ v_OC i_b + v_SC i_SC dt` (kJ): the paper's
    /// "energy consumption of the HESS".
    pub internal_kj: f64,
    pub battery_internal_kj: f64,
    pub sc_internal_kj: f64,
    pub delivered_kj: f64,
    pub loss_kj: f64,
    /// Demand energy the HESS did not follow (kJ, traction short and regeneration not absorbed).
    pub unmet_kj: f64,
    /// Net demand energy over the run (kJ).
    pub demand_kj: f64,
    pub soc_sc_start: f64,
    pub soc_sc_end: f64,
    pub soc_b_start: f64,
    pub soc_b_end: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct SolverSummary {
    pub solves: usize,
    /// `None` when the arm made no solve.
    pub median_solve_us: Option<f64>,
    pub p99_solve_us: Option<f64>,
    pub mean_iterations: f64,
    pub not_solved: usize,
    pub fallbacks: usize,
    /// Steps answered by the active-set path, warm or cold (Clarabel not run).
    pub active_set_steps: usize,
    /// Steps answered by our interior point + polish (Clarabel not run).
    pub interior_point_steps: usize,
    /// Steps on which Clarabel ran.
    pub clarabel_steps: usize,
    /// Steps whose Clarabel solution the polish could not certify (used unpolished).
    pub polish_rejected: usize,
}

pub fn energy(r: &ArmResult) -> EnergySummary {
    let (a, b) = (&r.initial_measurement, &r.final_measurement);
    EnergySummary {
        internal_kj: (b.e_b_internal - a.e_b_internal) + (b.e_sc_internal - a.e_sc_internal),
        battery_internal_kj: b.e_b_internal - a.e_b_internal,
        sc_internal_kj: b.e_sc_internal - a.e_sc_internal,
        delivered_kj: b.e_delivered - a.e_delivered,
        loss_kj: b.e_loss - a.e_loss,
        unmet_kj: r.samples.iter().map(|s| s.unmet_kw * s.h).sum(),
        demand_kj: r.samples.iter().map(|s| s.p_demand_kw * s.h).sum(),
        soc_sc_start: a.soc_sc,
        soc_sc_end: b.soc_sc,
        soc_b_start: a.soc_b,
        soc_b_end: b.soc_b,
    }
}

/// What one re-identification of the SIC supervisor cost: the HESS's losses over its span (alarm
/// to the return to step 3, or the run's end) above those of the reference arm (MPC−, the same
/// demand without injection) over the same span.
#[derive(Debug, Clone, Serialize)]
pub struct ReidentificationCost {
    pub alarm_s: f64,
    /// Back in step 3 at (`None`: not before the run ended).
    pub step3_again_s: Option<f64>,
    pub duration_s: f64,
    /// `None` without a reference arm.
    pub extra_loss_kj: Option<f64>,
}

/// The HESS's losses (kJ) between `t0` and `t1` of a run, from its samples' cumulative meter.
fn losses_between(samples: &[Sample], t0: f64, t1: f64) -> Option<f64> {
    let at = |t: f64| {
        let k = samples.partition_point(|s| s.t < t - 1e-9);
        samples.get(k).map(|s| s.e_loss_kj)
    };
    let end = match at(t1) {
        Some(v) => v,
        None => samples.last()?.e_loss_kj,
    };
    Some(end - at(t0)?)
}

/// The cost of each of `r`'s re-identifications against `reference` over the same spans.
pub fn reidentification_costs(
    r: &ArmResult,
    reference: Option<&ArmResult>,
) -> Vec<ReidentificationCost> {
    let t_end = r.samples.last().map_or(0.0, |s| s.t + s.h);
    r.reidentifications
        .iter()
        .map(|re| {
            let t1 = re.step3_start_s.unwrap_or(t_end);
            let own = losses_between(&r.samples, re.alarm_s, t1);
            let other = reference.and_then(|x| losses_between(&x.samples, re.alarm_s, t1));
            ReidentificationCost {
                alarm_s: re.alarm_s,
                step3_again_s: re.step3_start_s,
                duration_s: t1 - re.alarm_s,
                extra_loss_kj: own.zip(other).map(|(a, b)| a - b),
            }
        })
        .collect()
}

fn percentile(sorted: &[f64], q: f64) -> Option<f64> {
    let k = (sorted.len().checked_sub(1)? as f64 * q).round() as usize;
    Some(sorted[k])
}

pub fn solver(r: &ArmResult) -> SolverSummary {
    let mut times: Vec<f64> = r.samples.iter().map(|s| s.solve_time_us).collect();
    times.sort_by(f64::total_cmp);
    let n = r.samples.len().max(1) as f64;
    let count_path = |p: &str| r.samples.iter().filter(|s| s.solve_path == p).count();
    SolverSummary {
        solves: r.samples.len(),
        median_solve_us: percentile(&times, 0.5),
        p99_solve_us: percentile(&times, 0.99),
        mean_iterations: r.samples.iter().map(|s| s.iterations as f64).sum::<f64>() / n,
        not_solved: r
            .samples
            .iter()
            .filter(|s| s.solver_status != "Solved" && s.solver_status != "AlmostSolved")
            .count(),
        fallbacks: r.samples.iter().filter(|s| !s.fallback.is_empty()).count(),
        active_set_steps: r
            .samples
            .iter()
            .filter(|s| s.solve_path.ends_with("_active_set"))
            .count(),
        interior_point_steps: count_path("interior_point"),
        clarabel_steps: count_path("clarabel"),
        polish_rejected: r
            .samples
            .iter()
            .filter(|s| s.polish.starts_with("rejected"))
            .count(),
    }
}

/// RMS of `estimate − truth` over the samples in `w` (NaN estimates skipped; NaN if none).
pub fn rms_error(samples: &[Sample], w: Window, f: impl Fn(&Sample) -> (f64, f64)) -> f64 {
    let errs: Vec<f64> = samples
        .iter()
        .filter(|s| w.contains(s.t))
        .map(&f)
        .filter(|(e, _)| e.is_finite())
        .map(|(e, t)| e - t)
        .collect();
    if errs.is_empty() {
        return f64::NAN;
    }
    (errs.iter().map(|e| e * e).sum::<f64>() / errs.len() as f64).sqrt()
}

/// The band of [`convergence_time`]: within ±5 % of the truth.
pub const CONVERGENCE_BAND: f64 = 0.05;

/// Convergence, one definition for every arm: the time from the start of `w` until the estimate
/// is within ±[`CONVERGENCE_BAND`] of the truth (relative) for the rest of `w`. NaN if it is
/// outside the band at the end of `w` (it has not converged) or `w` holds no estimate.
pub fn convergence_time(samples: &[Sample], w: Window, f: impl Fn(&Sample) -> (f64, f64)) -> f64 {
    let inside: Vec<&Sample> = samples.iter().filter(|s| w.contains(s.t)).collect();
    let outside = |s: &&Sample| {
        let (e, t) = f(s);
        !(e.is_finite() && ((e - t) / t).abs() <= CONVERGENCE_BAND)
    };
    match inside.iter().rposition(outside) {
        None if inside.is_empty() => f64::NAN,
        None => 0.0,
        Some(k) if k + 1 == inside.len() => f64::NAN,
        Some(k) => inside[k + 1].t - w.from_s,
    }
}

/// Error of the last estimate in `w`.
pub fn final_error(samples: &[Sample], w: Window, f: impl Fn(&Sample) -> (f64, f64)) -> f64 {
    samples
        .iter()
        .rev()
        .find(|s| w.contains(s.t))
        .map(f)
        .map(|(e, t)| e - t)
        .unwrap_or(f64::NAN)
}

/// Error of the last estimate in `w` relative to its truth, `(estimate − truth) / truth`.
pub fn final_relative_error(
    samples: &[Sample],
    w: Window,
    f: impl Fn(&Sample) -> (f64, f64),
) -> f64 {
    let (e, t) = samples
        .iter()
        .rev()
        .find(|s| w.contains(s.t))
        .map(f)
        .unwrap_or((f64::NAN, f64::NAN));
    (e - t) / t
}

/// Complex amplitude `(2/N) Σ i_b(t_k) e^{−iωt_k}` of the applied battery current at `f_hz` over
/// `w`, on the samples at their own (absolute) times and over the largest whole number of
/// periods in the window. Its modulus is the line's amplitude (A); absolute time makes the phase
/// comparable between arms, as the injected cosine uses absolute time too.
pub fn line(samples: &[Sample], w: Window, f_hz: f64) -> (f64, f64) {
    let inside: Vec<&Sample> = samples.iter().filter(|s| w.contains(s.t)).collect();
    let (Some(first), Some(last)) = (inside.first(), inside.last()) else {
        return (f64::NAN, f64::NAN);
    };
    let periods = ((last.t + last.h - first.t) * f_hz).floor();
    let end = if periods >= 1.0 {
        first.t + periods / f_hz
    } else {
        f64::INFINITY
    };
    let (t, x): (Vec<f64>, Vec<f64>) = inside
        .iter()
        .filter(|s| s.t < end - 1e-9)
        .map(|s| (s.t, s.i_b))
        .unzip();
    complex_amplitude_at_times(&t, &x, f_hz)
}

/// Amplitude (A) of the line at `f_hz` in the battery current over `w`.
pub fn injected_amplitude(samples: &[Sample], w: Window, f_hz: f64) -> f64 {
    let (re, im) = line(samples, w, f_hz);
    re.hypot(im)
}

/// Amplitude (A) of what an arm adds at `f_hz` over a reference arm that follows the same demand
/// without injection: the bus cycle itself has content near 0.05 Hz, so the line's height alone
/// does not show the injection; the difference of the complex amplitudes does.
pub fn line_added(samples: &[Sample], reference: &[Sample], w: Window, f_hz: f64) -> f64 {
    let (a, b) = (line(samples, w, f_hz), line(reference, w, f_hz));
    (a.0 - b.0).hypot(a.1 - b.1)
}

/// Mean injection amplitude `I_ex` commanded over `w` (A).
pub fn mean_i_ex(samples: &[Sample], w: Window) -> f64 {
    let v: Vec<f64> = samples
        .iter()
        .filter(|s| w.contains(s.t))
        .map(|s| s.i_ex)
        .collect();
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_of_a_sorted_list() {
        let v: Vec<f64> = (1..=100).map(|k| k as f64).collect();
        assert_eq!(percentile(&v, 0.5), Some(51.0));
        assert_eq!(percentile(&v, 0.99), Some(99.0));
        assert_eq!(percentile(&[], 0.5), None);
    }
}
