//! Step 3 of the sequential algorithm: dual EKF on the unfiltered signals (Plett's dual EKF), with
//! `R_s, R_t, τ` from steps 1–2 held fixed.
//!
//! State filter, `x = [z, v_C]`:
//! `z_k = z_k−1 − η T i_k−1 θ / 3600`, `v_C,k = e^{−T/τ} v_C,k−1 + R_t (1 − e^{−T/τ}) i_k−1`,
//! `v_k = v_OC(z_k) − R_s i_k − v_C,k + e_k`, linearised with `dv_OC/dz`.
//!
//! Parameter filter, `θ = 1/Q` (Ah⁻¹), a random walk, observed through the state: its measurement
//! Jacobian is the total derivative `H_θ = H_x dx⁻/dθ`, with the sensitivity `S = dx/dθ` carried
//! recursively: `S⁻_k = F S⁺_k−1 + ∂f/∂θ`, `S⁺_k = (I − K_x H_x) S⁻_k` (the gain's own dependence
//! on `θ` is neglected, as usual). Both filters use the same innovation.

use nalgebra::{SMatrix, SVector};

use super::config::{EstimatorConfig, ParameterBounds, Step3Config};
use super::gate::ExcitationGate;
use super::linalg::{covariance_ok, iterated_update, joseph};
use super::ocv::OcvModel;
use super::{EstimationError, Measurement, checked_dt};

type V2 = SVector<f64, 2>;
type M2 = SMatrix<f64, 2, 2>;

fn project_soc(mut x: V2) -> V2 {
    x[0] = OcvModel::clamp_soc(x[0]);
    x
}

/// The parameters step 3 takes from steps 1–2.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FixedRc {
    /// `R_s` (Ω).
    pub r_s: f64,
    /// `R_t` (Ω).
    pub r_t: f64,
    /// `τ` (s).
    pub tau: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DualEkf {
    ocv: OcvModel,
    eta: f64,
    rc: FixedRc,
    cfg: Step3Config,
    bounds: ParameterBounds,
    gate: ExcitationGate,
    r_sensor: f64,
    /// `[z, v_C (V)]`.
    x: V2,
    p: M2,
    /// `1/Q` (Ah⁻¹).
    theta: f64,
    p_theta: f64,
    /// `dx/dθ`.
    sens: V2,
    i_prev: f64,
    /// `ModelConfig::current_held_before`.
    held_before: bool,
    t_prev: Option<f64>,
    innovation: f64,
    innovation_var: f64,
    excited: bool,
}

impl DualEkf {
    /// A dual EKF with the parameters of steps 1–2, starting from the configured initial guesses
    /// of SoC, `v_C` and `1/Q`.
    pub fn new(cfg: &EstimatorConfig, rc: FixedRc) -> Result<Self, EstimationError> {
        cfg.validate()?;
        for (name, v) in [("r_s", rc.r_s), ("r_t", rc.r_t), ("tau", rc.tau)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(EstimationError::Config {
                    name,
                    value: v,
                    rule: "finite and > 0",
                });
            }
        }
        let s = cfg.step3;
        Ok(Self {
            ocv: cfg.model.ocv,
            eta: cfg.model.eta,
            rc,
            cfg: s,
            bounds: cfg.bounds,
            gate: ExcitationGate::new(cfg.gating),
            r_sensor: cfg.model.v_noise_std_v.powi(2),
            x: V2::new(cfg.initial.soc, cfg.initial.v_c_v),
            p: M2::from_diagonal(&V2::new(s.soc_std0.powi(2), s.v_c_std0_v.powi(2))),
            theta: cfg.initial.inv_q_per_ah,
            p_theta: s.inv_q_std0_per_ah.powi(2),
            sens: V2::zeros(),
            i_prev: 0.0,
            held_before: cfg.model.current_held_before,
            t_prev: None,
            innovation: 0.0,
            innovation_var: 0.0,
            excited: false,
        })
    }

    /// The RC parameters it runs on, from the filters of steps 1–2 that keep tracking (or that
    /// re-identified them).
    pub fn set_rc(&mut self, rc: FixedRc) {
        self.rc = rc;
    }

    /// Learn the capacity again from its configured initial uncertainty (after a
    /// re-identification: what it learnt while the RC parameters were wrong is suspect).
    pub fn reopen_capacity(&mut self) {
        self.p_theta = self.p_theta.max(self.cfg.inv_q_std0_per_ah.powi(2));
        self.sens = V2::zeros();
    }

    /// Widen `1/Q`'s random walk to at least `rw` (Ah⁻¹/√s).
    pub fn widen_inv_q_random_walk(&mut self, rw: f64) {
        self.cfg.inv_q_rw_per_ah = self.cfg.inv_q_rw_per_ah.max(rw);
    }

    pub fn soc(&self) -> f64 {
        self.x[0]
    }
    pub fn v_c(&self) -> f64 {
        self.x[1]
    }
    pub fn var_soc(&self) -> f64 {
        self.p[(0, 0)]
    }
    pub fn var_v_c(&self) -> f64 {
        self.p[(1, 1)]
    }
    /// `1/Q̂` (Ah⁻¹).
    pub fn inv_q(&self) -> f64 {
        self.theta
    }
    pub fn var_inv_q(&self) -> f64 {
        self.p_theta
    }
    pub fn rc(&self) -> FixedRc {
        self.rc
    }
    pub fn innovation(&self) -> f64 {
        self.innovation
    }

    /// Predicted variance of [`Self::innovation`] (V²).
    pub fn innovation_var(&self) -> f64 {
        self.innovation_var
    }
    pub fn excited(&self) -> bool {
        self.excited
    }

    /// Take one measurement; on error nothing changes.
    pub fn update(&mut self, m: &Measurement) -> Result<(), EstimationError> {
        let dt = checked_dt(m, self.t_prev)?;
        let mut next = *self;
        let (mut x, mut p, mut sens, mut p_theta) = (self.x, self.p, self.sens, self.p_theta);
        if let Some(dt) = dt {
            // The current held over [t_prev, t].
            let held = if self.held_before {
                m.i_cell
            } else {
                self.i_prev
            };
            next.excited = next.gate.push(held, dt);
            let u = held;
            let e = (-dt / self.rc.tau).exp();
            let dz_dtheta = -self.eta * dt * u / 3600.0;
            x = V2::new(
                x[0] + dz_dtheta * self.theta,
                e * x[1] + self.rc.r_t * (1.0 - e) * u,
            );
            let f = M2::new(1.0, 0.0, 0.0, e);
            p = f * p * f.transpose()
                + M2::from_diagonal(&V2::new(self.cfg.soc_rw.powi(2), self.cfg.v_c_rw_v.powi(2)))
                    * dt;
            sens = f * sens + V2::new(dz_dtheta, 0.0);
            if next.excited {
                p_theta += self.cfg.inv_q_rw_per_ah.powi(2) * dt;
            }
        }
        // Measurement update (also on the first sample: it pulls the SoC towards the OCV's),
        // iterated so that a large initial SoC error does not overshoot.
        let r = self.r_sensor;
        let h_of = |x: &V2| {
            let z = OcvModel::clamp_soc(x[0]);
            (
                self.ocv.v_oc(z) - self.rc.r_s * m.i_cell - x[1],
                V2::new(self.ocv.dv_dz(z), -1.0),
            )
        };
        let (y_hat, h_prior) = h_of(&x);
        let e = m.v_cell - y_hat;
        let s = (h_prior.transpose() * p * h_prior)[(0, 0)] + r;
        let (x_post, k, h) =
            iterated_update(&x, &p, m.v_cell, r, self.cfg.iterations, project_soc, h_of);
        // The capacity is observed through the SoC: learn it only once the SoC has converged,
        // or the SoC's own transient from the initial guess is read as a capacity error.
        let soc_settled = p[(0, 0)] <= self.cfg.inv_q_max_soc_std.powi(2);
        let h_theta = h_prior.dot(&sens);
        if next.excited && dt.is_some() && soc_settled {
            let s_theta = h_theta * h_theta * p_theta + r;
            let k_theta = p_theta * h_theta / s_theta;
            next.theta = (self.theta + k_theta * e)
                .clamp(self.bounds.inv_q_min_per_ah, self.bounds.inv_q_max_per_ah);
            p_theta = (1.0 - k_theta * h_theta).powi(2) * p_theta + k_theta * k_theta * r;
        }
        let mut x = x_post;
        x[0] = OcvModel::clamp_soc(x[0]);
        let p = joseph(&p, &h, &k, r);
        sens = if soc_settled {
            sens - k * h_theta
        } else {
            V2::zeros()
        };
        if !(s.is_finite()
            && s > 0.0
            && x.iter().all(|v| v.is_finite())
            && covariance_ok(&p)
            && next.theta.is_finite()
            && p_theta.is_finite()
            && p_theta > 0.0)
        {
            return Err(EstimationError::Numerical {
                filter: "step-3 dual EKF",
                what: "non-finite state or covariance",
            });
        }
        next.x = x;
        next.p = p;
        next.sens = sens;
        next.p_theta = p_theta;
        next.innovation = e;
        // The capacity's uncertainty reaches the voltage through the SoC's sensitivity to it.
        next.innovation_var = s + h_theta * h_theta * self.p_theta;
        next.i_prev = m.i_cell;
        next.t_prev = Some(m.t);
        *self = next;
        Ok(())
    }
}
