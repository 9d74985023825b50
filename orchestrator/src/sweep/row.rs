//! One row of `sweep.csv`: a run's grid point and its numbers, computed from the closed-loop
//! result with the report's metrics (energies from the FMU's meters, RMS errors over stated
//! windows). Nothing in a row depends on the machine or the thread count (no wall times).

use serde::{Deserialize, Serialize};

use crate::estimation::EstimatorConfig;
use crate::estimation::cell_model::CellModel;
use crate::estimation::fisher;
use crate::estimation::replay::Span;
use crate::report::metrics::{self, Window};
use crate::runner::{ArmResult, Sample};

use super::grid::{GridRun, RunKind};

/// Injection frequency of MPC+ 0.5 Hz (Hz): the line measured in the battery current.
const INJECTION_F_HZ: f64 = 0.5;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRow {
    pub index: usize,
    pub kind: RunKind,
    pub noise_level: f64,
    /// Sensor noise of plant and estimator (mV).
    pub noise_std_mv: f64,
    pub seed: i32,
    /// Commanded injection amplitude (A, pack); 0 for MPC−.
    pub i_ex_a: f64,
    /// Simulated length (s); shorter than the grid's if the run stopped on an error.
    pub duration_s: f64,
    /// Losses over the run (kJ, FMU meter): the cost of the injection.
    pub loss_kj: f64,
    /// Internal energy drawn from battery and SC (kJ).
    pub internal_kj: f64,
    pub delivered_kj: f64,
    pub unmet_kj: f64,
    pub soc_sc_end: f64,
    /// RMS of `R̂_s − R_s` of the monitored cell over the whole run, from the initial guess (mΩ).
    pub r_s_rms_mohm: f64,
    /// The same over the second half of the run (after the convergence) (mΩ).
    pub r_s_rms_second_half_mohm: f64,
    pub r_s_final_error_mohm: f64,
    /// R_t and τ RMS errors over the run: only where they are estimated (the multi-scale EKF;
    /// the sequential estimator never leaves step 1 here), else NaN.
    pub r_t_rms_mohm: f64,
    pub tau_rms_s: f64,
    /// The information bound on `R_s` (mΩ): the Cramér–Rao standard deviation of any unbiased
    /// estimate from the run's cell current and its σ, every cell parameter and initial state
    /// unknown (NaN where singular). The estimator's spread across seeds is compared with it.
    pub r_s_bound_mohm: f64,
    /// The same on R_s alone, the rest of the cell known (mΩ).
    pub r_s_bound_alone_mohm: f64,
    /// Amplitude of the 0.5 Hz line in the battery current (A): the injection really applied
    /// (NaN for MPC−).
    pub line_0p5hz_a: f64,
    /// MPC solves that ended in a fallback.
    pub fallbacks: usize,
    /// The error that stopped the run early, empty if none.
    pub error: String,
}

impl RunRow {
    pub fn new(
        run: &GridRun,
        noise_std_v: f64,
        estimator: &EstimatorConfig,
        r: &ArmResult,
    ) -> Self {
        let s = &r.samples;
        let end = s.last().map_or(0.0, |x| x.t + x.h);
        let whole = Window {
            from_s: 0.0,
            to_s: end,
        };
        let second_half = Window {
            from_s: 0.5 * end,
            to_s: end,
        };
        let rs = |x: &Sample| (x.r_s_hat, x.r_s_cell);
        let energy = metrics::energy(r);
        let info = information(r, noise_std_v, estimator);
        let (bound, bound_alone) = (info.bound(), info.rs_alone_mohm());
        // MPC− samples at 1 s, where 0.5 Hz is the Nyquist frequency: no line to speak of.
        let (r_t_rms_mohm, tau_rms_s, line_0p5hz_a) = match run.kind {
            RunKind::MpcMinus => (
                1e3 * metrics::rms_error(s, whole, |x| (x.r_t_hat, x.r_t_cell)),
                metrics::rms_error(s, whole, |x| (x.tau_hat, x.tau_cell)),
                f64::NAN,
            ),
            RunKind::MpcPlus => (
                f64::NAN,
                f64::NAN,
                metrics::injected_amplitude(s, whole, INJECTION_F_HZ),
            ),
        };
        RunRow {
            index: run.index,
            kind: run.kind,
            noise_level: run.noise_level,
            noise_std_mv: 1e3 * noise_std_v,
            seed: run.seed,
            i_ex_a: run.i_ex_a,
            duration_s: end,
            loss_kj: energy.loss_kj,
            internal_kj: energy.internal_kj,
            delivered_kj: energy.delivered_kj,
            unmet_kj: energy.unmet_kj,
            soc_sc_end: energy.soc_sc_end,
            r_s_rms_mohm: 1e3 * metrics::rms_error(s, whole, rs),
            r_s_rms_second_half_mohm: 1e3 * metrics::rms_error(s, second_half, rs),
            r_s_final_error_mohm: 1e3 * metrics::final_error(s, whole, rs),
            r_t_rms_mohm,
            tau_rms_s,
            r_s_bound_mohm: bound.rs_mohm.unwrap_or(f64::NAN),
            r_s_bound_alone_mohm: bound_alone.unwrap_or(f64::NAN),
            line_0p5hz_a,
            fallbacks: metrics::solver(r).fallbacks,
            error: r.error.clone().unwrap_or_default(),
        }
    }

    pub fn failed(&self) -> bool {
        !self.error.is_empty()
    }
}

/// The information of the whole run (see [`RunRow::r_s_bound_mohm`]).
fn information(r: &ArmResult, sigma: f64, estimator: &EstimatorConfig) -> fisher::Information {
    let model = CellModel {
        ocv: estimator.model.ocv,
        eta: estimator.model.eta,
    };
    let trace = r.trace(0, estimator.sequencer.switching);
    let all = Span {
        from_s: f64::NEG_INFINITY,
        to_s: f64::INFINITY,
    };
    let held = estimator.model.current_held_before;
    fisher::information(&model, &trace, all, sigma, held)
}
