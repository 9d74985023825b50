//! Estimator configuration (serde, unknown fields refused, every field defaulted).
//!
//! Both arms of a comparison read the same configuration: the multi-scale EKF takes its initial
//! uncertainties and random-walk intensities from the step configurations (`R_s` from step 1,
//! `R_t, τ` from step 2, `SoC, v_C, 1/Q` from step 3), so its tuning is the sequential one by
//! construction. Standard deviations are given rather than variances; random walks are given as
//! an intensity `σ_w` (unit per √s): the variance grows by `σ_w² Δt` per step.

use serde::{Deserialize, Serialize};

use super::EstimationError;
use super::monitor::MonitorConfig;
use super::ocv::OcvModel;

/// Everything the estimators need.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct EstimatorConfig {
    /// The estimator's model of the cell.
    pub model: ModelConfig,
    /// The paper's initial guesses (both arms).
    pub initial: InitialGuess,
    /// Physical ranges the parameter estimates are kept in.
    pub bounds: ParameterBounds,
    /// Excitation gate of the parameter updates.
    pub gating: GatingConfig,
    pub step1: Step1Config,
    pub step2: Step2Config,
    pub step3: Step3Config,
    pub multiscale: MultiScaleConfig,
    pub joint: JointConfig,
    pub sequencer: SequencerConfig,
    /// Consistency monitoring and plausibility bounds of the estimates (any estimator).
    pub monitor: MonitorConfig,
    /// The drift the estimator expects of the cell (none by default: the paper's assumption).
    pub drift: DriftConfig,
}

/// Expected drift of the cell (`[estimator.drift]`). With a rate above zero, the sequential
/// estimator keeps the filters of its finished steps running in step 3 (their random walks sized
/// from the rate: over `memory_s` the walk spreads as far as the drift moves), instead of freezing
/// their estimates; the joint EKF widens its parameters' random walks the same way (at their
/// current estimates). The multi-scale EKF does not read it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DriftConfig {
    /// Relative growth of `R_s` and `R_t` per hour.
    pub r_growth_per_hour: f64,
    /// Relative fade of the capacity per hour.
    pub q_fade_per_hour: f64,
    /// The time over which a random walk's spread equals the drift's travel (s).
    pub memory_s: f64,
}

impl Default for DriftConfig {
    fn default() -> Self {
        Self {
            r_growth_per_hour: 0.0,
            q_fade_per_hour: 0.0,
            memory_s: 600.0,
        }
    }
}

impl DriftConfig {
    /// Whether any drift is expected.
    pub fn expected(&self) -> bool {
        self.r_growth_per_hour > 0.0 || self.q_fade_per_hour > 0.0
    }

    /// Random-walk intensity (unit/√s) that follows a parameter of value `value` drifting at
    /// `rate_per_hour` (relative): `σ_w √T = a T` with `a = rate · value / 3600` and `T` the memory.
    pub fn random_walk(&self, value: f64, rate_per_hour: f64) -> f64 {
        rate_per_hour * value.abs() / 3600.0 * self.memory_s.sqrt()
    }
}

/// The cell model the estimators carry (not the plant's).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ModelConfig {
    pub ocv: OcvModel,
    /// Coulombic efficiency `η` (Table II: 0.98), assumed known.
    pub eta: f64,
    /// Standard deviation of the cell-voltage sensor noise (V). Default 1 mV, the plant's default
    /// sensor. The measurement-noise variance of every filter is derived from it (times the white-
    /// noise gain of the high-pass for the filtered voltage).
    pub v_noise_std_v: f64,
    /// Which interval a measurement's current was held over. `false` (the closed loop's
    /// convention): the one that starts at the measurement, so the filters propagate over
    /// `[t_{k-1}, t_k)` with the previous measurement's current. `true` (the controller FMU's:
    /// a master exchanges values after its steps, so the voltage at `t_k` is the one produced by
    /// the current of the interval just ended): the one that ends at it, so they propagate with
    /// this measurement's current.
    pub current_held_before: bool,
}

impl Default for ModelConfig {
    fn default() -> Self {
        Self {
            ocv: OcvModel::default(),
            eta: 0.98,
            v_noise_std_v: 0.001,
            current_held_before: false,
        }
    }
}

/// Initial guesses, paper Sec. IV-B: `[0.02 Ω, 0.01 Ω, 10 s, 1/2 Ah⁻¹, 50 %]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InitialGuess {
    /// `R_s(0)` (Ω).
    pub r_s_ohm: f64,
    /// `R_t(0)` (Ω).
    pub r_t_ohm: f64,
    /// `τ(0)` (s).
    pub tau_s: f64,
    /// `1/Q_b(0)` (Ah⁻¹).
    pub inv_q_per_ah: f64,
    /// `SoC(0)` (fraction).
    pub soc: f64,
    /// `v_C(0)` (V).
    pub v_c_v: f64,
}

impl Default for InitialGuess {
    fn default() -> Self {
        Self {
            r_s_ohm: 0.02,
            r_t_ohm: 0.01,
            tau_s: 10.0,
            inv_q_per_ah: 0.5,
            soc: 0.5,
            v_c_v: 0.0,
        }
    }
}

/// Physical ranges: after every update the parameter estimates are clamped into them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ParameterBounds {
    /// Lower bound of `R_s` and `R_t` (Ω, > 0).
    pub r_min_ohm: f64,
    /// Upper bound of `R_s` and `R_t` (Ω).
    pub r_max_ohm: f64,
    /// Lower bound of `τ` (s, > 0).
    pub tau_min_s: f64,
    /// Upper bound of `τ` (s).
    pub tau_max_s: f64,
    /// Lower bound of `1/Q` (Ah⁻¹): 0.05 ↔ 20 Ah.
    pub inv_q_min_per_ah: f64,
    /// Upper bound of `1/Q` (Ah⁻¹): 5 ↔ 0.2 Ah.
    pub inv_q_max_per_ah: f64,
}

impl Default for ParameterBounds {
    fn default() -> Self {
        Self {
            r_min_ohm: 1e-4,
            r_max_ohm: 1.0,
            tau_min_s: 0.5,
            tau_max_s: 1000.0,
            inv_q_min_per_ah: 0.05,
            inv_q_max_per_ah: 5.0,
        }
    }
}

/// Excitation gate (see [`super::gate`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GatingConfig {
    /// Window (time constant of the exponential mean) of the current's mean square (s).
    pub window_s: f64,
    /// Parameter updates need a windowed RMS current of at least this (A, cell level).
    pub min_current_rms_a: f64,
}

impl Default for GatingConfig {
    fn default() -> Self {
        Self {
            window_s: 5.0,
            min_current_rms_a: 0.05,
        }
    }
}

/// Step 1: Kalman filter on `R_s`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Step1Config {
    /// High-pass cut-off (Hz). Paper: 0.1 Hz (0.5 Hz injection).
    pub cutoff_hz: f64,
    /// Initial standard deviation of `R_s` (Ω).
    pub r_s_std0_ohm: f64,
    /// Random-walk intensity of `R_s` (Ω/√s).
    pub r_s_rw_ohm: f64,
    /// Model the RC pair as a combination of first-order lags of the time constants
    /// `rc_time_constants_s` with estimated coefficients (Ω). Not in the paper; off, the filter is
    /// the paper's `R_s` KF, biased by the RC pair's in-phase response (see [`super::kf_rs`]).
    pub rc_regressor: bool,
    /// Time constants of the lag basis (s), spanning the RC pairs a cell may have.
    pub rc_time_constants_s: [f64; RC_BASIS],
    /// Initial standard deviation of each basis coefficient (Ω); their initial value is 0.
    pub rc_std0_ohm: f64,
    /// Random-walk intensity of each basis coefficient (Ω/√s).
    pub rc_rw_ohm: f64,
    /// Model the high-passed OCV drift `−g · HP(∫ i dt)` with an estimated gain
    /// `g = (dv_OC/dz) η / (3600 Q)` (V/(A s)), as step 2 does. Not in the paper.
    pub ocv_drift_regressor: bool,
    /// Initial value of `g` (V/(A s)): `dv_OC/dz` at 50 % SoC, Q = 2 Ah (the initial guesses).
    pub g0: f64,
    /// Initial standard deviation of `g` (V/(A s)).
    pub g_std0: f64,
    /// Random-walk intensity of `g` (V/(A s)/√s).
    pub g_rw: f64,
}

/// Size of step 1's lag basis.
pub const RC_BASIS: usize = 4;

impl Default for Step1Config {
    fn default() -> Self {
        Self {
            cutoff_hz: 0.1,
            r_s_std0_ohm: 0.1,
            r_s_rw_ohm: 3e-6,
            rc_regressor: true,
            rc_time_constants_s: [5.0, 15.0, 45.0, 135.0],
            rc_std0_ohm: 0.05,
            rc_rw_ohm: 1e-6,
            ocv_drift_regressor: true,
            g0: 8.0e-5,
            g_std0: 2.0e-4,
            g_rw: 1e-7,
        }
    }
}

/// Step 2: EKF on `[v_C, R_t, τ]` (+ the OCV-drift gain `g`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Step2Config {
    /// High-pass cut-off (Hz). Paper: 0.008 Hz (0.05 Hz injection).
    pub cutoff_hz: f64,
    /// Model the high-passed OCV drift `−g · HP(∫ i dt)` with an estimated gain
    /// `g = (dv_OC/dz) η / (3600 Q)` (V/(A s)). Not in the paper; off, the filter is the paper's
    /// `[v_C, R_t, τ]` EKF. See [`super::ekf_rc`] for why it is on by default.
    pub ocv_drift_regressor: bool,
    /// Initial standard deviation of the (physical) `v_C` at the start of the step (V).
    pub v_c_std0_v: f64,
    /// Initial standard deviation of `R_t` (Ω).
    pub r_t_std0_ohm: f64,
    /// Initial standard deviation of `τ` (s).
    pub tau_std0_s: f64,
    /// Initial value of `g` (V/(A s)): the paper's initial guesses, `dv_OC/dz` at 50 % SoC, Q = 2 Ah.
    pub g0: f64,
    /// Initial standard deviation of `g` (V/(A s)).
    pub g_std0: f64,
    /// Random-walk intensity of `v_C` (V/√s): model error of the RC voltage.
    pub v_c_rw_v: f64,
    /// Random-walk intensity of `R_t` (Ω/√s).
    pub r_t_rw_ohm: f64,
    /// Random-walk intensity of `τ` (s/√s).
    pub tau_rw_s: f64,
    /// Random-walk intensity of `g` (V/(A s)/√s): `dv_OC/dz` moves with the SoC.
    pub g_rw: f64,
}

impl Default for Step2Config {
    fn default() -> Self {
        Self {
            cutoff_hz: 0.008,
            ocv_drift_regressor: true,
            v_c_std0_v: 0.05,
            r_t_std0_ohm: 0.03,
            tau_std0_s: 10.0,
            g0: 8.0e-5,
            g_std0: 2.0e-4,
            v_c_rw_v: 1e-5,
            r_t_rw_ohm: 1e-6,
            tau_rw_s: 1e-3,
            g_rw: 1e-7,
        }
    }
}

/// Step 3: dual EKF, states `[SoC, v_C]`, parameter `1/Q`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Step3Config {
    /// Initial standard deviation of the SoC.
    pub soc_std0: f64,
    /// Initial standard deviation of `v_C` (V).
    pub v_c_std0_v: f64,
    /// Initial standard deviation of `1/Q` (Ah⁻¹).
    pub inv_q_std0_per_ah: f64,
    /// Random-walk intensity of the SoC (1/√s): current-sensor and model error.
    pub soc_rw: f64,
    /// Random-walk intensity of `v_C` (V/√s).
    pub v_c_rw_v: f64,
    /// Random-walk intensity of `1/Q` (Ah⁻¹/√s).
    pub inv_q_rw_per_ah: f64,
    /// `1/Q` (and in the multi-scale EKF every parameter) is updated only once the SoC standard
    /// deviation is below this.
    pub inv_q_max_soc_std: f64,
    /// Iterations of the (iterated) EKF measurement update of `[SoC, v_C]`; 1 = plain EKF.
    pub iterations: usize,
}

impl Default for Step3Config {
    fn default() -> Self {
        Self {
            soc_std0: 0.3,
            v_c_std0_v: 0.02,
            inv_q_std0_per_ah: 0.3,
            soc_rw: 1e-5,
            v_c_rw_v: 1e-4,
            inv_q_rw_per_ah: 1e-6,
            inv_q_max_soc_std: 0.02,
            iterations: 5,
        }
    }
}

/// Multi-scale EKF: only its own time scale; every uncertainty comes from the step configs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MultiScaleConfig {
    /// Macro time scale `L`: the parameters are updated once every `L` samples.
    pub macro_samples: usize,
    /// Largest relative change of any parameter in one macro update (trust region).
    pub max_rel_step: f64,
}

impl Default for MultiScaleConfig {
    fn default() -> Self {
        Self {
            macro_samples: 10,
            max_rel_step: 0.05,
        }
    }
}

/// Joint EKF (see [`super::joint_ekf`]): its own covariances, set once by hand for the paper's
/// cell (`hess tune --estimator joint` tunes them). Standard deviations and random-walk
/// intensities of `[SoC, v_C, R_s, R_t, τ, 1/Q]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct JointConfig {
    /// Measurement-noise variance as a multiple of `model.v_noise_std_v²`: the sensor's noise
    /// widened to cover the model error (the OCV curve, one RC pair).
    pub r_scale: f64,
    pub soc_std0: f64,
    pub v_c_std0_v: f64,
    pub r_s_std0_ohm: f64,
    pub r_t_std0_ohm: f64,
    pub tau_std0_s: f64,
    pub inv_q_std0_per_ah: f64,
    /// Random walks (unit per √s).
    pub soc_rw: f64,
    pub v_c_rw_v: f64,
    pub r_s_rw_ohm: f64,
    pub r_t_rw_ohm: f64,
    pub tau_rw_s: f64,
    pub inv_q_rw_per_ah: f64,
    /// Iterations of the (iterated) measurement update; 1 = plain EKF.
    pub iterations: usize,
}

impl Default for JointConfig {
    fn default() -> Self {
        Self {
            r_scale: 100.0,
            soc_std0: 0.3,
            v_c_std0_v: 0.02,
            r_s_std0_ohm: 0.05,
            r_t_std0_ohm: 0.03,
            tau_std0_s: 10.0,
            inv_q_std0_per_ah: 0.3,
            soc_rw: 1e-5,
            v_c_rw_v: 1e-4,
            r_s_rw_ohm: 1e-6,
            r_t_rw_ohm: 1e-6,
            tau_rw_s: 1e-3,
            inv_q_rw_per_ah: 1e-6,
            iterations: 5,
        }
    }
}

/// Convergence test of one step: relative standard deviation below `max_rel_std` and relative
/// change over the last `window_s` seconds below `max_rel_change`, for every parameter of the step
/// (`R_s`; `R_t` and `τ`; `1/Q`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConvergenceTest {
    /// Window of the change test (s); the step must have run at least this long.
    pub window_s: f64,
    /// Largest `max |θ(t') − θ(t)| / |θ(t)|` over `t' ∈ [t − window, t]`.
    pub max_rel_change: f64,
    /// Largest `σ_θ / |θ|`.
    pub max_rel_std: f64,
}

/// How the sequencer moves from step to step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, tag = "mode", rename_all = "snake_case")]
pub enum Switching {
    /// Switch as soon as the step's convergence test passes.
    Convergence,
    /// Switch after fixed durations (s); convergence is still tested and reported.
    Durations { step1_s: f64, step2_s: f64 },
    /// Switch after a number of drive cycles each (the paper: one). The estimator knows no drive
    /// cycle: the run configuration resolves this to `Durations` against its scenario before any
    /// run, and an estimator given it unresolved refuses it.
    Cycles {
        step1_cycles: f64,
        step2_cycles: f64,
    },
}

impl Switching {
    /// `Cycles` turned into `Durations` for a drive cycle of `cycle_s` seconds; the other modes
    /// unchanged.
    pub fn resolved(self, cycle_s: f64) -> Self {
        match self {
            Switching::Cycles {
                step1_cycles,
                step2_cycles,
            } => Switching::Durations {
                step1_s: step1_cycles * cycle_s,
                step2_s: step2_cycles * cycle_s,
            },
            other => other,
        }
    }
}

/// Sequencer: switching mode and the convergence test of each step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SequencerConfig {
    pub switching: Switching,
    /// Re-identify when the consistency monitor finds step 3's model inconsistent: back to step 1
    /// (MPC+ 0.5 Hz), then step 2 (0.05 Hz), each until its convergence test passes or its
    /// configured duration ends, then step 3 again (its SoC and capacity filter running
    /// throughout).
    pub reidentify: bool,
    /// Also re-identify every this many seconds of step 3 (0: only on an alarm).
    pub reidentify_period_s: f64,
    pub step1: ConvergenceTest,
    pub step2: ConvergenceTest,
    pub step3: ConvergenceTest,
}

impl Default for SequencerConfig {
    /// Durations of one Manhattan bus cycle (1090 s) each, as in the paper.
    fn default() -> Self {
        Self {
            switching: Switching::Durations {
                step1_s: 1090.0,
                step2_s: 1090.0,
            },
            reidentify: true,
            reidentify_period_s: 0.0,
            step1: ConvergenceTest {
                window_s: 50.0,
                max_rel_change: 0.01,
                max_rel_std: 0.01,
            },
            step2: ConvergenceTest {
                window_s: 200.0,
                max_rel_change: 0.03,
                max_rel_std: 0.05,
            },
            step3: ConvergenceTest {
                window_s: 200.0,
                max_rel_change: 0.01,
                max_rel_std: 0.02,
            },
        }
    }
}

/// `Err` naming the first `(name, value)` of `values` that breaks `rule`.
fn check_all(
    values: &[(&'static str, f64)],
    rule: &'static str,
    ok: impl Fn(f64) -> bool,
) -> Result<(), EstimationError> {
    match values.iter().find(|(_, v)| !ok(*v)) {
        Some(&(name, value)) => Err(EstimationError::Config { name, value, rule }),
        None => Ok(()),
    }
}

impl EstimatorConfig {
    /// Check every value; the error names the field.
    pub fn validate(&self) -> Result<(), EstimationError> {
        check_all(&self.unbounded_values(), "finite", f64::is_finite)?;
        check_all(&self.positive_values(), "finite and > 0", |v| {
            v.is_finite() && v > 0.0
        })?;
        check_all(&self.nonnegative_values(), "finite and >= 0", |v| {
            v.is_finite() && v >= 0.0
        })?;
        self.validate_ranges()?;
        for (name, n) in [
            ("multiscale.macro_samples", self.multiscale.macro_samples),
            ("joint.iterations", self.joint.iterations),
        ] {
            if n == 0 {
                return Err(EstimationError::Config {
                    name,
                    value: 0.0,
                    rule: ">= 1",
                });
            }
        }
        self.monitor.validate()?;
        self.sequencer.validate()
    }

    /// Values of any sign (the OCV coefficients, the initial gains and RC voltage).
    fn unbounded_values(&self) -> Vec<(&'static str, f64)> {
        let o = &self.model.ocv;
        vec![
            ("model.ocv.k0", o.k0),
            ("model.ocv.k1", o.k1),
            ("model.ocv.k2", o.k2),
            ("model.ocv.k3", o.k3),
            ("model.ocv.k4", o.k4),
            ("step1.g0", self.step1.g0),
            ("step2.g0", self.step2.g0),
            ("initial.v_c_v", self.initial.v_c_v),
        ]
    }

    /// Scales, initial uncertainties and guesses that must be positive.
    fn positive_values(&self) -> Vec<(&'static str, f64)> {
        let (i, b, s1, s2, s3, j) = (
            &self.initial,
            &self.bounds,
            &self.step1,
            &self.step2,
            &self.step3,
            &self.joint,
        );
        let tc = &s1.rc_time_constants_s;
        vec![
            ("model.eta", self.model.eta),
            ("model.v_noise_std_v", self.model.v_noise_std_v),
            ("initial.r_s_ohm", i.r_s_ohm),
            ("initial.r_t_ohm", i.r_t_ohm),
            ("initial.tau_s", i.tau_s),
            ("initial.inv_q_per_ah", i.inv_q_per_ah),
            ("bounds.r_min_ohm", b.r_min_ohm),
            ("bounds.tau_min_s", b.tau_min_s),
            ("bounds.inv_q_min_per_ah", b.inv_q_min_per_ah),
            ("gating.window_s", self.gating.window_s),
            ("step1.cutoff_hz", s1.cutoff_hz),
            ("step1.rc_time_constants_s[0]", tc[0]),
            ("step1.rc_time_constants_s[1]", tc[1]),
            ("step1.rc_time_constants_s[2]", tc[2]),
            ("step1.rc_time_constants_s[3]", tc[3]),
            ("step1.r_s_std0_ohm", s1.r_s_std0_ohm),
            ("step2.cutoff_hz", s2.cutoff_hz),
            ("step2.v_c_std0_v", s2.v_c_std0_v),
            ("step2.r_t_std0_ohm", s2.r_t_std0_ohm),
            ("step2.tau_std0_s", s2.tau_std0_s),
            ("step3.soc_std0", s3.soc_std0),
            ("step3.v_c_std0_v", s3.v_c_std0_v),
            ("step3.inv_q_std0_per_ah", s3.inv_q_std0_per_ah),
            ("step3.inv_q_max_soc_std", s3.inv_q_max_soc_std),
            ("multiscale.max_rel_step", self.multiscale.max_rel_step),
            ("joint.r_scale", j.r_scale),
            ("joint.soc_std0", j.soc_std0),
            ("joint.v_c_std0_v", j.v_c_std0_v),
            ("joint.r_s_std0_ohm", j.r_s_std0_ohm),
            ("joint.r_t_std0_ohm", j.r_t_std0_ohm),
            ("joint.tau_std0_s", j.tau_std0_s),
            ("joint.inv_q_std0_per_ah", j.inv_q_std0_per_ah),
            ("drift.memory_s", self.drift.memory_s),
        ]
        .into_iter()
        .chain(self.monitor.positive_values())
        .collect()
    }

    /// Random walks and other values that may be zero.
    fn nonnegative_values(&self) -> Vec<(&'static str, f64)> {
        let (s1, s2, s3, j) = (&self.step1, &self.step2, &self.step3, &self.joint);
        vec![
            ("gating.min_current_rms_a", self.gating.min_current_rms_a),
            ("step1.r_s_rw_ohm", s1.r_s_rw_ohm),
            ("step1.rc_std0_ohm", s1.rc_std0_ohm),
            ("step1.rc_rw_ohm", s1.rc_rw_ohm),
            ("step1.g_std0", s1.g_std0),
            ("step1.g_rw", s1.g_rw),
            ("step2.g_std0", s2.g_std0),
            ("step2.v_c_rw_v", s2.v_c_rw_v),
            ("step2.r_t_rw_ohm", s2.r_t_rw_ohm),
            ("step2.tau_rw_s", s2.tau_rw_s),
            ("step2.g_rw", s2.g_rw),
            ("step3.soc_rw", s3.soc_rw),
            ("step3.v_c_rw_v", s3.v_c_rw_v),
            ("step3.inv_q_rw_per_ah", s3.inv_q_rw_per_ah),
            ("joint.soc_rw", j.soc_rw),
            ("joint.v_c_rw_v", j.v_c_rw_v),
            ("joint.r_s_rw_ohm", j.r_s_rw_ohm),
            ("joint.r_t_rw_ohm", j.r_t_rw_ohm),
            ("joint.tau_rw_s", j.tau_rw_s),
            ("joint.inv_q_rw_per_ah", j.inv_q_rw_per_ah),
            ("drift.r_growth_per_hour", self.drift.r_growth_per_hour),
            ("drift.q_fade_per_hour", self.drift.q_fade_per_hour),
            (
                "sequencer.reidentify_period_s",
                self.sequencer.reidentify_period_s,
            ),
        ]
    }

    /// Upper bounds above lower bounds; the initial SoC inside `(0, 1)`.
    fn validate_ranges(&self) -> Result<(), EstimationError> {
        let b = &self.bounds;
        for (name, lo, hi) in [
            ("bounds.r_max_ohm", b.r_min_ohm, b.r_max_ohm),
            ("bounds.tau_max_s", b.tau_min_s, b.tau_max_s),
            (
                "bounds.inv_q_max_per_ah",
                b.inv_q_min_per_ah,
                b.inv_q_max_per_ah,
            ),
        ] {
            if !(hi.is_finite() && hi > lo) {
                return Err(EstimationError::Config {
                    name,
                    value: hi,
                    rule: "finite and above the lower bound",
                });
            }
        }
        let soc = self.initial.soc;
        if !(soc > 0.0 && soc < 1.0) {
            return Err(EstimationError::Config {
                name: "initial.soc",
                value: soc,
                rule: "strictly between 0 and 1",
            });
        }
        Ok(())
    }
}

impl SequencerConfig {
    fn validate(&self) -> Result<(), EstimationError> {
        for (name, c) in [
            ("sequencer.step1", self.step1),
            ("sequencer.step2", self.step2),
            ("sequencer.step3", self.step3),
        ] {
            let values = [
                (name, c.window_s),
                (name, c.max_rel_change),
                (name, c.max_rel_std),
            ];
            check_all(&values, "finite and > 0", |v| v.is_finite() && v > 0.0)?;
        }
        let durations = match self.switching {
            Switching::Durations { step1_s, step2_s } => vec![
                ("sequencer.switching.step1_s", step1_s),
                ("sequencer.switching.step2_s", step2_s),
            ],
            Switching::Cycles {
                step1_cycles,
                step2_cycles,
            } => vec![
                ("sequencer.switching.step1_cycles", step1_cycles),
                ("sequencer.switching.step2_cycles", step2_cycles),
            ],
            Switching::Convergence => vec![],
        };
        check_all(&durations, "finite and > 0", |v| v.is_finite() && v > 0.0)
    }
}
