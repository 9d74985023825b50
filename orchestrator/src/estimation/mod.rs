//! Battery state and parameter estimation: high-pass filters, the sequential EKFs, the multi-scale
//! EKF, the joint EKF, and the information bound they are measured against.
//!
//! Everything here works on the monitored cell (paper Table II): current `i_cell` in A (positive
//! discharges), terminal voltage `v_cell` in V, absolute time `t` in s. The estimators carry their
//! own model of the cell (first-order ECM, paper eq. 2–4, and the OCV curve of [`ocv`]); they never
//! look at the plant.
//!
//! | module | what it is |
//! |---|---|
//! | [`highpass`] | first-order Butterworth high-pass, bilinear with pre-warping, steady-state start |
//! | [`kf_rs`] | step 1: Kalman filter on `R_s` from `v_f = −R_s i_f` |
//! | [`ekf_rc`] | step 2: EKF on `[v_C, R_t, τ]` (plus an optional OCV-drift gain) on filtered signals |
//! | [`dual_ekf`] | step 3: dual EKF, states `[SoC, v_C]`, parameter `1/Q`, unfiltered |
//! | [`multiscale`] | baseline: multi-scale EKF, `[SoC, v_C]` fast, `[R_s, R_t, τ, 1/Q]` slow |
//! | [`joint_ekf`] | baseline: one EKF over `[SoC, v_C, R_s, R_t, τ, 1/Q]` (the textbook joint filter) |
//! | [`fisher`] | the information bound (Cramér–Rao) of the parameters from a recorded current |
//! | [`cell_model`] | the discrete cell model the joint EKF and the information bound share |
//! | [`sequencer`] | runs steps 1 → 2 → 3, switching on convergence or after set durations; re-identifies when the monitor fires |
//! | [`monitor`] | consistency (windowed NIS against χ²) and plausibility of any estimator's estimates: the trust flags |
//! | [`config`] | tuning (serde), shared by both arms of a comparison |
//! | [`replay`] | any estimator ([`Method`]) on any recording ([`Trace`]), scored over the step windows |
//!
//! The closed loop calls [`Estimator::update`] at each controller sample and reads
//! [`Estimator::estimates`] whenever it likes.

pub mod cell_model;
pub mod config;
pub mod dual_ekf;
pub mod ekf_rc;
pub mod fisher;
pub mod gate;
pub mod highpass;
pub mod joint_ekf;
pub mod kf_rs;
mod linalg;
pub mod monitor;
pub mod multiscale;
pub mod ocv;
pub mod replay;
pub mod sequencer;

pub use config::{
    ConvergenceTest, DriftConfig, EstimatorConfig, GatingConfig, InitialGuess, JointConfig,
    MultiScaleConfig, ParameterBounds, SequencerConfig, Step1Config, Step2Config, Step3Config,
    Switching,
};
pub use dual_ekf::DualEkf;
pub use ekf_rc::RcEkf;
pub use highpass::HighPass;
pub use joint_ekf::JointEkf;
pub use kf_rs::RsKf;
pub use monitor::{Monitor, MonitorConfig, Trust};
pub use multiscale::MultiScaleEkf;
pub use ocv::OcvModel;
pub use replay::{Method, Trace, TraceSample, replay};
pub use sequencer::SequentialEstimator;

use serde::Serialize;

/// One sample of the monitored cell, as the closed loop sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    /// Absolute time (s); must increase from one update to the next.
    pub t: f64,
    /// Cell current (A, positive discharges), held over the step that starts at `t`.
    pub i_cell: f64,
    /// Measured (noisy) cell terminal voltage at `t` with `i_cell` applied (V).
    pub v_cell: f64,
}

impl Measurement {
    /// Rejects a non-finite field, naming it.
    pub fn validate(&self) -> Result<(), EstimationError> {
        for (field, value) in [
            ("t", self.t),
            ("i_cell", self.i_cell),
            ("v_cell", self.v_cell),
        ] {
            if !value.is_finite() {
                return Err(EstimationError::NonFinite { field, value });
            }
        }
        Ok(())
    }
}

/// Which filter is producing the estimates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EstimatorStep {
    /// Sequential step 1: `R_s` from 0.1 Hz high-passed signals (0.5 Hz injection wanted).
    Step1Resistance,
    /// Sequential step 2: `R_t, τ` from 0.008 Hz high-passed signals (0.05 Hz injection wanted).
    Step2RcPair,
    /// Sequential step 3: SoC and capacity from the unfiltered signals (no injection needed).
    Step3SocCapacity,
    /// The multi-scale EKF baseline (everything at once).
    MultiScale,
    /// The joint EKF (everything at once, one filter).
    Joint,
}

/// The estimates at one instant, in the paper's terms. Variances are those of the filter that owns
/// the estimate; an estimate no filter has touched yet keeps its initial guess and initial variance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct Estimates {
    /// Time of the last accepted measurement (s); NaN (serialised as null) before the first.
    pub t: f64,
    /// Filter in charge.
    pub step: EstimatorStep,
    /// Ohmic resistance `R̂_s` (Ω).
    pub r_s_hat: f64,
    /// RC-pair resistance `R̂_t` (Ω).
    pub r_t_hat: f64,
    /// RC-pair time constant `τ̂` (s).
    pub tau_hat: f64,
    /// State of charge `ẑ` (fraction, 0..1).
    pub soc_hat: f64,
    /// Capacity `Q̂ = 1 / (1/Q)^` (Ah).
    pub q_hat_ah: f64,
    /// RC-pair voltage `v̂_C` (V), physical (unfiltered); the initial guess until step 3.
    pub v_c_hat: f64,
    /// Variance of `R̂_s` (Ω²).
    pub var_r_s: f64,
    /// Variance of `R̂_t` (Ω²).
    pub var_r_t: f64,
    /// Variance of `τ̂` (s²).
    pub var_tau: f64,
    /// Variance of `ẑ`.
    pub var_soc: f64,
    /// Variance of `Q̂` (Ah²), from that of `1/Q` to first order: `var(1/Q) Q̂⁴`.
    pub var_q_ah: f64,
    /// Variance of `v̂_C` (V²).
    pub var_v_c: f64,
    /// Innovation of the last update, measured minus predicted voltage (V). In steps 1 and 2 it
    /// is in the high-passed domain (filtered voltage); in step 3 and the multi-scale EKF it is
    /// the terminal-voltage prediction error (the paper's Fig. 11).
    pub voltage_error_v: f64,
    /// The filter's predicted variance of [`Self::voltage_error_v`] (V²): `H P⁻ Hᵀ + R`, the
    /// parameters' uncertainty included. NaN (null) where there is none yet. The consistency
    /// monitor ([`monitor`]) tests the errors against it; 0 or NaN: no prediction yet.
    pub voltage_error_var_v2: f64,
    /// Whether the parameter update was allowed at the last sample (excitation gate open).
    pub excited: bool,
}

/// Why an update was refused. The estimator's state is unchanged when it is.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EstimationError {
    #[error("measurement field `{field}` = {value} is not finite")]
    NonFinite { field: &'static str, value: f64 },
    #[error("measurement time {t} s does not come after the previous one ({t_prev} s)")]
    TimeNotIncreasing { t: f64, t_prev: f64 },
    #[error(
        "sample time {dt} s is too long for a high-pass cut-off of {cutoff_hz} Hz (needs dt < 1/(2 f_c))"
    )]
    SampleTimeTooLong { dt: f64, cutoff_hz: f64 },
    #[error("configuration `{name}` = {value} is invalid: must be {rule}")]
    Config {
        name: &'static str,
        value: f64,
        rule: &'static str,
    },
    #[error("numerical failure in {filter}: {what}")]
    Numerical {
        filter: &'static str,
        what: &'static str,
    },
}

/// A battery estimator driven sample by sample.
pub trait Estimator {
    /// Take one measurement. On error nothing changes.
    fn update(&mut self, m: &Measurement) -> Result<(), EstimationError>;
    /// The estimates after the last accepted measurement.
    fn estimates(&self) -> Estimates;
    /// The consistency monitor found the estimates inconsistent at `t` (the SIC supervisor
    /// re-identifies; the others only carry the flag).
    fn on_alarm(&mut self, _t: f64) {}
}

/// Time step since the previous accepted sample, after validating `m`. `None` for the first sample.
pub(crate) fn checked_dt(
    m: &Measurement,
    t_prev: Option<f64>,
) -> Result<Option<f64>, EstimationError> {
    m.validate()?;
    match t_prev {
        None => Ok(None),
        Some(t_prev) if m.t > t_prev => Ok(Some(m.t - t_prev)),
        Some(t_prev) => Err(EstimationError::TimeNotIncreasing { t: m.t, t_prev }),
    }
}
