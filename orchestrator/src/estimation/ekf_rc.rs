//! Step 2 of the sequential algorithm: EKF on `[v_C, R_t, τ]` from high-passed signals, with
//! `R_s` from step 1.
//!
//! The measurement is the high-passed voltage `v_f = HP(v)`; the model carries the high-pass
//! explicitly instead of assuming it commutes with the RC pair. The physical RC voltage `v_C`
//! (driven by the unfiltered current, discretised exactly under a zero-order hold) and its
//! high-passed version `w = HP(v_C − v_C,0)` are both states:
//!
//! `v_C,k = e^{−T/τ} v_C,k−1 + R_t (1 − e^{−T/τ}) i_k−1`,
//! `w_k = a w_k−1 + b0 (v_C,k − v_C,k−1)` (the high-pass recursion, see [`super::highpass`]),
//! `v_f,k = −R_s i_f,k − w_k − g c_f,k + e_k`,
//!
//! with `∂v_C,k/∂τ = e^{−T/τ} T/τ² (v_C,k−1 − R_t i_k−1)`. Why not the shorter "filtered RC pair
//! driven by the filtered current": that commutation holds only if the plant was in the steady
//! state the high-pass's steady-state start assumes (the RC pair charged to `R_t i_0`). When the
//! step starts mid-run it is not, and the difference, a high-passed RC step response of tens of
//! mV, is larger than the RC signal at 0.05 Hz (≈ 5 mV at 0.8 A): it dragged `R_t, τ` far off in
//! the first 100 s, from which the EKF never recovered. With `v_C,0` an uncertain initial state
//! the transient is part of the model.
//!
//! **OCV-drift term (our addition, `Step2Config::ocv_drift_regressor`)**: the paper drops the SoC
//! term of eq. 6 at medium frequency. For the Table II cell it is not negligible here: linearising
//! the OCV, `v_OC,k ≈ v_OC,0 − g c_k` with `c_k = Σ i dt` (A s) and `g = (dv_OC/dz) η/(3600 Q)`
//! (≈ 1.3·10⁻⁴ V/(A s) at 90 % SoC), and a constant base current makes `c` a ramp whose high-passed
//! version is a constant offset of a few mV in `v_f`, the size of the RC signal itself. The same
//! term shifts the quadrature component at the injected frequency by ~7 % of the RC pair's. We
//! therefore high-pass `c` with the same filter (`c_f`) and estimate `g` as a slowly varying
//! state; with the option off, `g ≡ 0` with zero variance and the filter is the paper's EKF on
//! `[v_C, R_t, τ]` (plus the high-pass state `w`). `g` is identified by the base current (the
//! offset); on a zero-mean injection it is not, and the option should be off.

use nalgebra::{SMatrix, SVector};

use super::config::{EstimatorConfig, ParameterBounds, Step2Config};
use super::gate::ExcitationGate;
use super::highpass::HighPass;
use super::linalg::{covariance_ok, joseph};
use super::{EstimationError, Measurement, checked_dt};

type V5 = SVector<f64, 5>;
type M5 = SMatrix<f64, 5, 5>;

/// Indices into the state.
const VC: usize = 0;
const W: usize = 1;
const RT: usize = 2;
const TAU: usize = 3;
const G: usize = 4;

#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RcEkf {
    hp_i: HighPass,
    hp_v: HighPass,
    hp_c: HighPass,
    gate: ExcitationGate,
    bounds: ParameterBounds,
    cfg: Step2Config,
    r_sensor: f64,
    /// `R̂_s` from step 1 (Ω), fixed here.
    r_s: f64,
    /// `[v_C (V), w = HP(v_C − v_C,0) (V), R_t (Ω), τ (s), g (V/(A s))]`.
    x: V5,
    p: M5,
    /// Cumulative charge `c = Σ i dt` since the start of the step (A s).
    charge: f64,
    /// Current of the previous sample (A), held over the step since.
    i_prev: f64,
    /// `ModelConfig::current_held_before`.
    held_before: bool,
    t_prev: Option<f64>,
    innovation: f64,
    innovation_var: f64,
    excited: bool,
}

impl RcEkf {
    /// A step-2 EKF using `r_s` (Ω) from step 1, starting from the configured initial guesses.
    pub fn new(cfg: &EstimatorConfig, r_s: f64) -> Result<Self, EstimationError> {
        cfg.validate()?;
        let s = cfg.step2;
        let g0 = if s.ocv_drift_regressor { s.g0 } else { 0.0 };
        let g_var = if s.ocv_drift_regressor {
            s.g_std0.powi(2)
        } else {
            0.0
        };
        let p = M5::from_diagonal(&V5::new(
            s.v_c_std0_v.powi(2),
            0.0,
            s.r_t_std0_ohm.powi(2),
            s.tau_std0_s.powi(2),
            g_var,
        ));
        Ok(Self {
            hp_i: HighPass::new(s.cutoff_hz)?,
            hp_v: HighPass::new(s.cutoff_hz)?,
            hp_c: HighPass::new(s.cutoff_hz)?,
            gate: ExcitationGate::new(cfg.gating),
            bounds: cfg.bounds,
            cfg: s,
            r_sensor: cfg.model.v_noise_std_v.powi(2),
            r_s,
            x: V5::new(
                cfg.initial.v_c_v,
                0.0,
                cfg.initial.r_t_ohm,
                cfg.initial.tau_s,
                g0,
            ),
            p,
            charge: 0.0,
            i_prev: 0.0,
            held_before: cfg.model.current_held_before,
            t_prev: None,
            innovation: 0.0,
            innovation_var: 0.0,
            excited: false,
        })
    }

    /// A step-2 EKF that starts from `r_t` (Ω) and `tau` (s) with the configured uncertainties:
    /// re-identification.
    pub fn starting_at(
        cfg: &EstimatorConfig,
        r_s: f64,
        r_t: f64,
        tau: f64,
    ) -> Result<Self, EstimationError> {
        let mut ekf = Self::new(cfg, r_s)?;
        ekf.x[RT] = r_t.clamp(cfg.bounds.r_min_ohm, cfg.bounds.r_max_ohm);
        ekf.x[TAU] = tau.clamp(cfg.bounds.tau_min_s, cfg.bounds.tau_max_s);
        Ok(ekf)
    }

    /// The `R̂_s` (Ω) it runs on, from a step-1 filter that keeps tracking.
    pub fn set_r_s(&mut self, r_s: f64) {
        self.r_s = r_s;
    }

    /// Widen the random walks of `R_t` (Ω/√s) and `τ` (s/√s) to at least these.
    pub fn widen_random_walks(&mut self, r_t_rw: f64, tau_rw: f64) {
        self.cfg.r_t_rw_ohm = self.cfg.r_t_rw_ohm.max(r_t_rw);
        self.cfg.tau_rw_s = self.cfg.tau_rw_s.max(tau_rw);
    }

    /// `R̂_t` (Ω).
    pub fn r_t(&self) -> f64 {
        self.x[RT]
    }
    /// `τ̂` (s).
    pub fn tau(&self) -> f64 {
        self.x[TAU]
    }
    /// OCV-drift gain `ĝ` (V/(A s)).
    pub fn g(&self) -> f64 {
        self.x[G]
    }
    /// Physical RC voltage `v̂_C` (V) and its variance.
    pub fn v_c(&self) -> (f64, f64) {
        (self.x[VC], self.p[(VC, VC)])
    }
    pub fn var_r_t(&self) -> f64 {
        self.p[(RT, RT)]
    }
    pub fn var_tau(&self) -> f64 {
        self.p[(TAU, TAU)]
    }
    pub fn r_s(&self) -> f64 {
        self.r_s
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
            self.hp_c.prime(0.0);
            self.i_prev = m.i_cell;
            self.t_prev = Some(m.t);
            return Ok(());
        };
        let mut next = *self;
        // The current held over [t_prev, t].
        let held = if self.held_before {
            m.i_cell
        } else {
            self.i_prev
        };
        next.charge += held * dt;
        let i_f = next.hp_i.filter(m.i_cell, dt)?;
        let v_f = next.hp_v.filter(m.v_cell, dt)?;
        let c_f = next.hp_c.filter(next.charge, dt)?;
        let r = self.r_sensor * HighPass::white_noise_gain(self.cfg.cutoff_hz, dt)?;
        next.excited = next.gate.push(i_f, dt);

        // Time update with the previous (unfiltered) current, held over the step.
        let (v_c, w, r_t, tau, g) = (self.x[VC], self.x[W], self.x[RT], self.x[TAU], self.x[G]);
        let u = held;
        let e = (-dt / tau).exp();
        let (b0, a) = HighPass::coefficients(self.cfg.cutoff_hz, dt)?;
        let v_c_next = e * v_c + r_t * (1.0 - e) * u;
        let mut x = V5::new(v_c_next, a * w + b0 * (v_c_next - v_c), r_t, tau, g);
        let dvc_dtau = e * dt / (tau * tau) * (v_c - r_t * u);
        let mut f = M5::identity();
        f[(VC, VC)] = e;
        f[(VC, RT)] = (1.0 - e) * u;
        f[(VC, TAU)] = dvc_dtau;
        f[(W, W)] = a;
        f[(W, VC)] = b0 * (e - 1.0);
        f[(W, RT)] = b0 * (1.0 - e) * u;
        f[(W, TAU)] = b0 * dvc_dtau;
        let c = &self.cfg;
        // Parameters only wander while excited: a standstill freezes them and their covariance.
        let pw = if next.excited { 1.0 } else { 0.0 };
        let g_rw = if c.ocv_drift_regressor { c.g_rw } else { 0.0 };
        let q = M5::from_diagonal(&V5::new(
            c.v_c_rw_v.powi(2),
            0.0,
            pw * c.r_t_rw_ohm.powi(2),
            pw * c.tau_rw_s.powi(2),
            pw * g_rw.powi(2),
        )) * dt;
        let p = f * self.p * f.transpose() + q;

        // Measurement update.
        let h = V5::new(0.0, -1.0, 0.0, 0.0, -c_f);
        let y_hat = -self.r_s * i_f - x[W] - x[G] * c_f;
        next.innovation = v_f - y_hat;
        let s = (h.transpose() * p * h)[(0, 0)] + r;
        next.innovation_var = s;
        let mut k = p * h / s;
        if !next.excited {
            // Gate: correct the (filtered) v_C only.
            k[RT] = 0.0;
            k[TAU] = 0.0;
            k[G] = 0.0;
        }
        if !c.ocv_drift_regressor {
            k[G] = 0.0;
        }
        x += k * next.innovation;
        x[RT] = x[RT].clamp(self.bounds.r_min_ohm, self.bounds.r_max_ohm);
        x[TAU] = x[TAU].clamp(self.bounds.tau_min_s, self.bounds.tau_max_s);
        let p = joseph(&p, &h, &k, r);
        if !(s.is_finite() && s > 0.0 && x.iter().all(|v| v.is_finite()) && covariance_ok(&p)) {
            return Err(EstimationError::Numerical {
                filter: "step-2 EKF",
                what: "non-finite state or covariance",
            });
        }
        next.x = x;
        next.p = p;
        next.i_prev = m.i_cell;
        next.t_prev = Some(m.t);
        *self = next;
        Ok(())
    }
}
