//! Step 1 of the sequential algorithm: the ohmic resistance `R_s` from high-passed signals.
//!
//! With a cut-off (0.1 Hz) well below the injected 0.5 Hz, the high-passed voltage is dominated by
//! the ohmic drop: the initial OCV is constant and removed, and what is left of the SoC variation
//! and of the RC pair is small (paper eq. 6):
//!
//! `v_f,k = −R_s i_f,k + e_k`, with `R_s` a random walk (the paper's model).
//!
//! **The RC pair's bias, and the regressors that remove it.** Small is not zero: the drive cycle
//! puts more high-passed current into the cell than the injection does (1.6 A RMS against 0.57 A
//! in the paper preset), much of it at 0.02–0.1 Hz where the RC pair's in-phase response
//! `R_t / (1 + ω²τ²)` is 0.4–3 mΩ, and the filter reads it as ohmic resistance: 0.5–0.7 mΩ of
//! bias at the end of step 1, at any injection amplitude. So, with `rc_regressor` on, the RC pair
//! (whatever its τ, which step 1 does not know yet) is modelled as a combination of first-order
//! lags of fixed time constants `τ_j` (`rc_time_constants_s`, a basis spanning 5–135 s), and with
//! `ocv_drift_regressor` on the OCV's SoC drift as an integrator:
//!
//! `v_f = −R_s i_f − Σ_j c_j HP(LP_τj(i)) − g HP(∫ i dt) + e`,
//!
//! all inputs under the zero-order hold the plant applies, the lags started at rest (as the cell
//! is). The only term that follows the current instantly is `R_s i`, so `R_s` stays identifiable
//! however the basis coefficients `c_j` (Ω) share out the RC response. On recorded closed-loop data
//! of the paper preset, least squares over the second half of step 1 gives `R_s` within 0.004 mΩ
//! with the basis, 0.55 mΩ high without it. Off, the coefficients are pinned at 0 (zero variance).
//!
//! Linear in `θ = [R_s, c_1…c_4, g]`: a Kalman filter (its EKF is the same thing). The noise
//! variance is the sensor's times the high-pass white-noise gain `1/(1 + tan(π f_c T))`.

use nalgebra::{SMatrix, SVector};

use super::config::{EstimatorConfig, ParameterBounds, RC_BASIS};
use super::gate::ExcitationGate;
use super::highpass::HighPass;
use super::linalg::{covariance_ok, joseph};
use super::{EstimationError, Measurement, checked_dt};

/// `R_s`, the basis coefficients, the OCV-drift gain.
const N: usize = 2 + RC_BASIS;
type V = SVector<f64, N>;
type M = SMatrix<f64, N, N>;

const RS: usize = 0;
const G: usize = N - 1;

#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RsKf {
    hp_i: HighPass,
    hp_v: HighPass,
    /// High-passes of the lagged currents and of the charge.
    hp_lag: [HighPass; RC_BASIS],
    hp_w: HighPass,
    /// Time constants of the lags (s) and their states (A).
    tau_lag: [f64; RC_BASIS],
    lag: [f64; RC_BASIS],
    /// Charge since the start `∫ i dt` (A s) and the current applied over the last interval (A).
    w: f64,
    i_prev: f64,
    gate: ExcitationGate,
    bounds: ParameterBounds,
    /// Random-walk intensities (unit of each parameter per √s).
    rw: V,
    /// Sensor noise variance (V²).
    r_sensor: f64,
    /// `[R̂_s (Ω), c_1…c_4 (Ω), ĝ (V/(A s))]`.
    theta: V,
    p: M,
    t_prev: Option<f64>,
    /// Innovation of the last update (V, filtered domain).
    innovation: f64,
    innovation_var: f64,
    excited: bool,
}

impl RsKf {
    pub fn new(cfg: &EstimatorConfig) -> Result<Self, EstimationError> {
        cfg.validate()?;
        let s1 = &cfg.step1;
        let hp = || HighPass::new(s1.cutoff_hz);
        let (mut theta, mut std0, mut rw) = (V::zeros(), V::zeros(), V::zeros());
        (theta[RS], std0[RS], rw[RS]) = (cfg.initial.r_s_ohm, s1.r_s_std0_ohm, s1.r_s_rw_ohm);
        if s1.rc_regressor {
            for j in 1..=RC_BASIS {
                (std0[j], rw[j]) = (s1.rc_std0_ohm, s1.rc_rw_ohm);
            }
        }
        if s1.ocv_drift_regressor {
            (theta[G], std0[G], rw[G]) = (s1.g0, s1.g_std0, s1.g_rw);
        }
        Ok(Self {
            hp_i: hp()?,
            hp_v: hp()?,
            hp_lag: [hp()?; RC_BASIS],
            hp_w: hp()?,
            tau_lag: s1.rc_time_constants_s,
            lag: [0.0; RC_BASIS],
            w: 0.0,
            i_prev: 0.0,
            gate: ExcitationGate::new(cfg.gating),
            bounds: cfg.bounds,
            rw,
            r_sensor: cfg.model.v_noise_std_v.powi(2),
            theta,
            p: M::from_diagonal(&std0.component_mul(&std0)),
            t_prev: None,
            innovation: 0.0,
            innovation_var: 0.0,
            excited: false,
        })
    }

    /// A step-1 KF that starts from `r_s` (Ω) with the configured uncertainty: re-identification.
    pub fn starting_at(cfg: &EstimatorConfig, r_s: f64) -> Result<Self, EstimationError> {
        let mut kf = Self::new(cfg)?;
        kf.theta[RS] = r_s.clamp(cfg.bounds.r_min_ohm, cfg.bounds.r_max_ohm);
        Ok(kf)
    }

    /// Widen `R_s`'s random walk to at least `rw` (Ω/√s): tracking a drifting cell.
    pub fn widen_r_s_random_walk(&mut self, rw: f64) {
        self.rw[RS] = self.rw[RS].max(rw);
    }

    /// `R̂_s` (Ω).
    pub fn r_s(&self) -> f64 {
        self.theta[RS]
    }

    /// Variance of `R̂_s` (Ω²).
    pub fn var_r_s(&self) -> f64 {
        self.p[(RS, RS)]
    }

    /// The RC pair's resistance as the basis sees it, `Σ c_j` (Ω): its DC gain.
    pub fn r_rc(&self) -> f64 {
        self.theta.rows(1, RC_BASIS).sum()
    }

    /// `ĝ` (V/(A s)): the OCV drift per charge (0 with the regressor off).
    pub fn g(&self) -> f64 {
        self.theta[G]
    }

    pub fn innovation(&self) -> f64 {
        self.innovation
    }

    /// Predicted variance of [`Self::innovation`] (V²); 0 before the second sample.
    pub fn innovation_var(&self) -> f64 {
        self.innovation_var
    }

    pub fn excited(&self) -> bool {
        self.excited
    }

    /// Take one measurement; on error nothing changes.
    pub fn update(&mut self, m: &Measurement) -> Result<(), EstimationError> {
        let Some(dt) = checked_dt(m, self.t_prev)? else {
            self.hp_i.prime(m.i_cell);
            self.hp_v.prime(m.v_cell);
            self.hp_lag.iter_mut().for_each(|f| f.prime(0.0));
            self.hp_w.prime(0.0);
            self.i_prev = m.i_cell;
            self.t_prev = Some(m.t);
            return Ok(());
        };
        let mut next = *self;
        // The voltage at t_k has seen the currents applied before t_k (zero-order hold).
        let mut h = V::zeros();
        for j in 0..RC_BASIS {
            let e = (-dt / self.tau_lag[j]).exp();
            next.lag[j] = e * self.lag[j] + (1.0 - e) * self.i_prev;
            h[1 + j] = -next.hp_lag[j].filter(next.lag[j], dt)?;
        }
        next.w = self.w + self.i_prev * dt;
        h[G] = -next.hp_w.filter(next.w, dt)?;
        let i_f = next.hp_i.filter(m.i_cell, dt)?;
        h[RS] = -i_f;
        let v_f = next.hp_v.filter(m.v_cell, dt)?;
        let r = self.r_sensor * HighPass::white_noise_gain(self.hp_v.cutoff_hz(), dt)?;
        next.excited = next.gate.push(i_f, dt);
        next.innovation = v_f - h.dot(&self.theta);
        // Random walk, then the measurement update in Joseph form.
        let p = self.p + M::from_diagonal(&self.rw.component_mul(&self.rw)) * dt;
        let s = (h.transpose() * p * h)[(0, 0)] + r;
        next.innovation_var = s;
        if next.excited {
            let gain = p * h / s;
            next.theta = self.theta + gain * next.innovation;
            next.theta[RS] = next.theta[RS].clamp(self.bounds.r_min_ohm, self.bounds.r_max_ohm);
            next.p = joseph(&p, &h, &gain, r);
            if !(next.theta.iter().all(|x| x.is_finite())
                && covariance_ok(&next.p)
                && next.p[(RS, RS)] > 0.0)
            {
                return Err(EstimationError::Numerical {
                    filter: "step-1 KF",
                    what: "non-finite or non-positive R_s variance",
                });
            }
        }
        next.i_prev = m.i_cell;
        next.t_prev = Some(m.t);
        *self = next;
        Ok(())
    }
}
