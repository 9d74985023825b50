//! Step 1 of the sequential algorithm: the ohmic resistance `R_s` from high-passed signals.
//!
//! With a cut-off (0.1 Hz) well below the injected 0.5 Hz, the high-passed voltage is dominated by
//! the ohmic drop: the initial OCV is constant and removed, the SoC variation and the RC pair
//! (`|R_t / (1 + jωτ)| ≈ 0.6 mΩ` at 0.5 Hz, mostly in quadrature) are small (paper eq. 6). So
//!
//! `v_f,k = −R_s i_f,k + e_k`, with `R_s` a random walk.
//!
//! This is linear in `R_s`: a scalar Kalman filter (its EKF is the same thing). The noise variance
//! is the sensor's times the high-pass white-noise gain `1/(1 + tan(π f_c T))`.

use super::config::{EstimatorConfig, ParameterBounds};
use super::gate::ExcitationGate;
use super::highpass::HighPass;
use super::{EstimationError, Measurement, checked_dt};

#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RsKf {
    hp_i: HighPass,
    hp_v: HighPass,
    gate: ExcitationGate,
    bounds: ParameterBounds,
    /// Random-walk intensity of `R_s` (Ω/√s).
    rw: f64,
    /// Sensor noise variance (V²).
    r_sensor: f64,
    /// `R̂_s` (Ω).
    r_s: f64,
    /// Its variance (Ω²).
    p: f64,
    t_prev: Option<f64>,
    /// Innovation of the last update (V, filtered domain).
    innovation: f64,
    excited: bool,
}

impl RsKf {
    pub fn new(cfg: &EstimatorConfig) -> Result<Self, EstimationError> {
        cfg.validate()?;
        Ok(Self {
            hp_i: HighPass::new(cfg.step1.cutoff_hz)?,
            hp_v: HighPass::new(cfg.step1.cutoff_hz)?,
            gate: ExcitationGate::new(cfg.gating),
            bounds: cfg.bounds,
            rw: cfg.step1.r_s_rw_ohm,
            r_sensor: cfg.model.v_noise_std_v.powi(2),
            r_s: cfg.initial.r_s_ohm,
            p: cfg.step1.r_s_std0_ohm.powi(2),
            t_prev: None,
            innovation: 0.0,
            excited: false,
        })
    }

    /// `R̂_s` (Ω).
    pub fn r_s(&self) -> f64 {
        self.r_s
    }

    /// Variance of `R̂_s` (Ω²).
    pub fn var_r_s(&self) -> f64 {
        self.p
    }

    pub fn innovation(&self) -> f64 {
        self.innovation
    }

    pub fn excited(&self) -> bool {
        self.excited
    }

    /// Take one measurement; on error nothing changes.
    pub fn update(&mut self, m: &Measurement) -> Result<(), EstimationError> {
        let Some(dt) = checked_dt(m, self.t_prev)? else {
            self.hp_i.prime(m.i_cell);
            self.hp_v.prime(m.v_cell);
            self.t_prev = Some(m.t);
            return Ok(());
        };
        let mut next = *self;
        let i_f = next.hp_i.filter(m.i_cell, dt)?;
        let v_f = next.hp_v.filter(m.v_cell, dt)?;
        let r = self.r_sensor * HighPass::white_noise_gain(self.hp_v.cutoff_hz(), dt)?;
        next.excited = next.gate.push(i_f, dt);
        let h = -i_f;
        next.innovation = v_f - h * self.r_s;
        if next.excited {
            // Random walk, then the scalar update in Joseph form.
            let p = self.p + self.rw * self.rw * dt;
            let s = h * h * p + r;
            let k = p * h / s;
            next.r_s = (self.r_s + k * next.innovation)
                .clamp(self.bounds.r_min_ohm, self.bounds.r_max_ohm);
            next.p = (1.0 - k * h).powi(2) * p + k * k * r;
            if !(next.r_s.is_finite() && next.p.is_finite() && next.p > 0.0) {
                return Err(EstimationError::Numerical {
                    filter: "step-1 KF",
                    what: "non-finite or non-positive R_s variance",
                });
            }
        }
        next.t_prev = Some(m.t);
        *self = next;
        Ok(())
    }
}
