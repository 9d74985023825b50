//! Aggregates over seeds per (noise level, point) and the knee of each noise level's curve.

use serde::Serialize;

use super::grid::RunKind;
use super::knee::chord_knee;
use super::partial::Merged;
use super::row::RunRow;
use crate::report::stats::MeanCi;

pub const KNEE_METHOD: &str = "both axes of the curve of seed means (energy loss, R_s RMS error) \
scaled to [0, 1]; the knee is the interior point farthest from the chord between the end points";

/// One point of a trade-off curve: the seeds' mean and 95 % interval of each number.
/// Below this relative range along the curve the bound is flat and has no knee.
pub const MIN_BOUND_RANGE: f64 = 0.05;

#[derive(Debug, Clone, Serialize)]
pub struct PointSummary {
    pub noise_level: f64,
    pub kind: RunKind,
    pub i_ex_a: f64,
    /// Runs that finished (the statistics are over these) and runs that stopped early.
    pub runs: usize,
    pub failed: usize,
    pub r_s_rms_mohm: MeanCi,
    pub r_s_rms_second_half_mohm: MeanCi,
    /// Final `R̂_s − R_s` (mΩ); its `std` across seeds is the noise-limited spread of the estimate.
    pub r_s_final_error_mohm: MeanCi,
    pub loss_kj: MeanCi,
    pub internal_kj: MeanCi,
    pub unmet_kj: MeanCi,
    pub line_0p5hz_a: MeanCi,
    pub r_t_rms_mohm: MeanCi,
    pub tau_rms_s: MeanCi,
    /// The information bound on R_s (mΩ), mean over the seeds: what the final error's spread
    /// across seeds is compared with.
    pub r_s_bound_mohm: MeanCi,
    pub r_s_bound_alone_mohm: MeanCi,
}

#[derive(Debug, Clone, Serialize)]
pub struct KneeSummary {
    pub noise_level: f64,
    /// Knee of R_s RMS error against energy loss, on the seed means.
    pub knee_i_ex_a: Option<f64>,
    /// Knee of R_s RMS error against I_ex, on the seed means (a second reading).
    pub knee_vs_i_ex_a: Option<f64>,
    /// Knee of the second half's R_s RMS error (after the convergence from the initial guess: the
    /// noise-limited error) against energy loss, on the seed means.
    pub knee_second_half_i_ex_a: Option<f64>,
    /// The knee of the information-theoretic curve: loss against the bound on R_s.
    pub knee_bound_i_ex_a: Option<f64>,
    /// Knee (against energy loss) of each seed's own curve, in seed order.
    pub knee_per_seed_i_ex_a: Vec<Option<f64>>,
    /// Share of seeds whose own knee is the knee of the means.
    pub seed_agreement: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct SweepSummary {
    pub name: String,
    pub config_hash: String,
    pub duration_s: f64,
    pub i_ex_a: Vec<f64>,
    pub noise_levels: Vec<f64>,
    pub seeds: Vec<i32>,
    pub nominal_noise_std_mv: f64,
    pub feed_back_r_s: bool,
    pub runs: usize,
    pub failed_runs: usize,
    pub points: Vec<PointSummary>,
    pub knee_method: &'static str,
    pub knees: Vec<KneeSummary>,
    /// The knee of the means is the same amplitude at every noise level.
    pub knee_stable: bool,
}

fn point(noise_level: f64, kind: RunKind, i_ex_a: f64, rows: &[&RunRow]) -> PointSummary {
    let ok: Vec<&&RunRow> = rows.iter().filter(|r| !r.failed()).collect();
    let m = |f: fn(&RunRow) -> f64| MeanCi::of(ok.iter().map(|r| f(r)));
    PointSummary {
        noise_level,
        kind,
        i_ex_a,
        runs: ok.len(),
        failed: rows.len() - ok.len(),
        r_s_rms_mohm: m(|r| r.r_s_rms_mohm),
        r_s_rms_second_half_mohm: m(|r| r.r_s_rms_second_half_mohm),
        r_s_final_error_mohm: m(|r| r.r_s_final_error_mohm),
        loss_kj: m(|r| r.loss_kj),
        internal_kj: m(|r| r.internal_kj),
        unmet_kj: m(|r| r.unmet_kj),
        line_0p5hz_a: m(|r| r.line_0p5hz_a),
        r_t_rms_mohm: m(|r| r.r_t_rms_mohm),
        tau_rms_s: m(|r| r.tau_rms_s),
        r_s_bound_mohm: m(|r| r.r_s_bound_mohm),
        r_s_bound_alone_mohm: m(|r| r.r_s_bound_alone_mohm),
    }
}

pub fn summarize(m: &Merged) -> SweepSummary {
    let plan = &m.plan;
    let rows_of = |noise: f64, kind: RunKind, i_ex: f64| -> Vec<&RunRow> {
        m.rows
            .iter()
            .filter(|r| r.noise_level == noise && r.kind == kind && r.i_ex_a == i_ex)
            .collect()
    };
    let mut points = Vec::new();
    let mut knees = Vec::new();
    for &noise in &plan.noise_levels {
        if plan.baseline {
            let rows = rows_of(noise, RunKind::MpcMinus, 0.0);
            points.push(point(noise, RunKind::MpcMinus, 0.0, &rows));
        }
        // I_ex = 0 (MPC+'s T_s and λ1 without injection) is the curve's energy reference on
        // equal terms, not a point of the trade-off: the knees are over the injected amplitudes.
        let injected: Vec<f64> = plan.i_ex_a.iter().copied().filter(|&i| i > 0.0).collect();
        if plan.i_ex_a.first() == Some(&0.0) {
            let rows = rows_of(noise, RunKind::MpcPlus, 0.0);
            points.push(point(noise, RunKind::MpcPlus, 0.0, &rows));
        }
        let curve: Vec<PointSummary> = injected
            .iter()
            .map(|&i| {
                point(
                    noise,
                    RunKind::MpcPlus,
                    i,
                    &rows_of(noise, RunKind::MpcPlus, i),
                )
            })
            .collect();
        let at = |k: Option<usize>| k.map(|k| injected[k]);
        let knee_i_ex_a = at(chord_knee(
            &curve
                .iter()
                .map(|p| (p.loss_kj.mean, p.r_s_rms_mohm.mean))
                .collect::<Vec<_>>(),
        ));
        let knee_vs_i_ex_a = at(chord_knee(
            &curve
                .iter()
                .map(|p| (p.i_ex_a, p.r_s_rms_mohm.mean))
                .collect::<Vec<_>>(),
        ));
        let knee_second_half_i_ex_a = at(chord_knee(
            &curve
                .iter()
                .map(|p| (p.loss_kj.mean, p.r_s_rms_second_half_mohm.mean))
                .collect::<Vec<_>>(),
        ));
        // A flat bound has no knee to speak of (after scaling to [0, 1] any wiggle would be one):
        // on a drive cycle the drive's own current carries nearly all the information.
        let bound: Vec<(f64, f64)> = curve
            .iter()
            .map(|p| (p.loss_kj.mean, p.r_s_bound_mohm.mean))
            .collect();
        let (lo, hi) = bound.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), p| {
            (lo.min(p.1), hi.max(p.1))
        });
        let knee_bound_i_ex_a = if hi > 0.0 && (hi - lo) / hi >= MIN_BOUND_RANGE {
            at(chord_knee(&bound))
        } else {
            None
        };
        let knee_per_seed_i_ex_a: Vec<Option<f64>> = plan
            .seeds
            .iter()
            .map(|&seed| {
                let pts: Vec<(f64, f64)> = injected
                    .iter()
                    .map(|&i| {
                        rows_of(noise, RunKind::MpcPlus, i)
                            .into_iter()
                            .find(|r| r.seed == seed && !r.failed())
                            .map_or((f64::NAN, f64::NAN), |r| (r.loss_kj, r.r_s_rms_mohm))
                    })
                    .collect();
                at(chord_knee(&pts))
            })
            .collect();
        let agree = knee_per_seed_i_ex_a
            .iter()
            .filter(|k| k.is_some() && **k == knee_i_ex_a)
            .count();
        knees.push(KneeSummary {
            noise_level: noise,
            knee_i_ex_a,
            knee_vs_i_ex_a,
            knee_second_half_i_ex_a,
            knee_bound_i_ex_a,
            seed_agreement: agree as f64 / plan.seeds.len().max(1) as f64,
            knee_per_seed_i_ex_a,
        });
        points.extend(curve);
    }
    let knee_stable = knees.first().is_some_and(|k| k.knee_i_ex_a.is_some())
        && knees.iter().all(|k| k.knee_i_ex_a == knees[0].knee_i_ex_a);
    SweepSummary {
        name: plan.name.clone(),
        config_hash: m.config_hash.clone(),
        duration_s: plan.grid.duration_s,
        i_ex_a: plan.i_ex_a.clone(),
        noise_levels: plan.noise_levels.clone(),
        seeds: plan.seeds.clone(),
        nominal_noise_std_mv: 1e3 * plan.nominal_noise_std_v,
        feed_back_r_s: plan.feed_back_r_s,
        runs: m.rows.len(),
        failed_runs: m.rows.iter().filter(|r| r.failed()).count(),
        points,
        knee_method: KNEE_METHOD,
        knees,
        knee_stable,
    }
}
