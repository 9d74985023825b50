//! Baseline: multi-scale EKF estimating the states `[z, v_C]` on the fast (micro) time scale and
//! the parameters `θ = [R_s, R_t, τ, 1/Q]` on a slow (macro) scale of `L` samples, on the
//! unfiltered signals, all at once.
//!
//! Method: C. Hu, B. D. Youn, J. Chung, "A multiscale framework with extended Kalman filter for
//! lithium-ion battery SOC and capacity estimation", Applied Energy 92 (2012) 694–704 (the paper's
//! refs. [16]/[37]). As there, a micro EKF updates the states at every sample with the parameters
//! held, and a macro EKF updates the parameters once per `L` samples through the total derivative
//! of the predicted voltage w.r.t. `θ`, computed by carrying `S = dx/dθ` through the micro steps.
//!
//! Differences from Hu et al.:
//! - the macro filter estimates all four ECM parameters (Hu et al. estimate the capacity on the
//!   macro scale; the paper under reproduction applies the framework to `[R_s, R_t, τ, 1/Q]`);
//! - the macro measurement update uses every sample of the macro step, not only the last: the `L`
//!   innovations and Jacobians `H_θ,j = ∂h/∂θ + H_x S⁻_j` are stored and applied as `L` scalar
//!   Joseph updates at the macro step, each innovation corrected to first order for the parameter
//!   change already made (`e_j − H_θ,j Δθ`), i.e. one linearised batch update. This only makes
//!   the baseline stronger (more data per macro step);
//! - samples taken while the excitation gate is closed, or before the SoC has converged from its
//!   initial guess, are left out of the macro update, as in the sequential filters;
//! - each macro update may change a parameter by at most `max_rel_step` (relative), a trust
//!   region without which the first, badly linearised macro steps diverge;
//! - the state update is an iterated EKF (as in step 3), which only matters at the start.

use nalgebra::{SMatrix, SVector};

use super::config::{EstimatorConfig, ParameterBounds};
use super::gate::ExcitationGate;
use super::linalg::{covariance_ok, iterated_update, joseph};
use super::ocv::OcvModel;
use super::{Estimates, EstimationError, Estimator, EstimatorStep, Measurement, checked_dt};

type V2 = SVector<f64, 2>;
type M2 = SMatrix<f64, 2, 2>;

fn project_soc(mut x: V2) -> V2 {
    x[0] = OcvModel::clamp_soc(x[0]);
    x
}
type V4 = SVector<f64, 4>;
type M4 = SMatrix<f64, 4, 4>;
type M24 = SMatrix<f64, 2, 4>;

const RS: usize = 0;
const RT: usize = 1;
const TAU: usize = 2;
const IQ: usize = 3;

#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MultiScaleEkf {
    ocv: OcvModel,
    eta: f64,
    bounds: ParameterBounds,
    gate: ExcitationGate,
    r_sensor: f64,
    macro_samples: usize,
    iterations: usize,
    /// Largest relative parameter change per macro step.
    max_rel_step: f64,
    /// Parameter rows are taken only once the SoC standard deviation is below this.
    max_soc_std: f64,
    /// Random-walk intensities of the states `[z, v_C]` and of `θ`.
    q_x: V2,
    q_theta: V4,
    /// `[z, v_C (V)]`.
    x: V2,
    p: M2,
    /// `[R_s (Ω), R_t (Ω), τ (s), 1/Q (Ah⁻¹)]`.
    theta: V4,
    p_theta: M4,
    /// `dx/dθ`.
    sens: M24,
    /// Rows `(H_θ,j, e_j)` of the current macro step.
    rows: Vec<(V4, f64)>,
    /// Samples and time since the last macro update.
    micro_count: usize,
    macro_dt: f64,
    i_prev: f64,
    /// `ModelConfig::current_held_before`.
    held_before: bool,
    t_prev: Option<f64>,
    innovation: f64,
    innovation_var: f64,
    excited: bool,
}

impl MultiScaleEkf {
    pub fn new(cfg: &EstimatorConfig) -> Result<Self, EstimationError> {
        cfg.validate()?;
        let (s1, s2, s3, g) = (&cfg.step1, &cfg.step2, &cfg.step3, &cfg.initial);
        let l = cfg.multiscale.macro_samples;
        Ok(Self {
            ocv: cfg.model.ocv,
            eta: cfg.model.eta,
            bounds: cfg.bounds,
            gate: ExcitationGate::new(cfg.gating),
            r_sensor: cfg.model.v_noise_std_v.powi(2),
            macro_samples: l,
            iterations: s3.iterations,
            max_rel_step: cfg.multiscale.max_rel_step,
            max_soc_std: s3.inv_q_max_soc_std,
            q_x: V2::new(s3.soc_rw, s3.v_c_rw_v),
            q_theta: V4::new(
                s1.r_s_rw_ohm,
                s2.r_t_rw_ohm,
                s2.tau_rw_s,
                s3.inv_q_rw_per_ah,
            ),
            x: V2::new(g.soc, g.v_c_v),
            p: M2::from_diagonal(&V2::new(s3.soc_std0.powi(2), s3.v_c_std0_v.powi(2))),
            theta: V4::new(g.r_s_ohm, g.r_t_ohm, g.tau_s, g.inv_q_per_ah),
            p_theta: M4::from_diagonal(&V4::new(
                s1.r_s_std0_ohm.powi(2),
                s2.r_t_std0_ohm.powi(2),
                s2.tau_std0_s.powi(2),
                s3.inv_q_std0_per_ah.powi(2),
            )),
            sens: M24::zeros(),
            rows: Vec::with_capacity(l),
            micro_count: 0,
            macro_dt: 0.0,
            i_prev: 0.0,
            held_before: cfg.model.current_held_before,
            t_prev: None,
            innovation: 0.0,
            innovation_var: 0.0,
            excited: false,
        })
    }

    /// `[R̂_s, R̂_t, τ̂, 1/Q̂]`.
    pub fn theta(&self) -> V4 {
        self.theta
    }

    /// Macro update: `L` scalar Joseph updates of `θ` with the stored rows.
    fn macro_update(&self, rows: &[(V4, f64)], macro_dt: f64) -> Option<(V4, M4)> {
        let mut p =
            self.p_theta + M4::from_diagonal(&self.q_theta.component_mul(&self.q_theta)) * macro_dt;
        let theta0 = self.theta;
        let mut theta = theta0;
        let r = self.r_sensor;
        for (h, e) in rows {
            let innov = e - h.dot(&(theta - theta0));
            let s = (h.transpose() * p * h)[(0, 0)] + r;
            if !(s.is_finite() && s > 0.0) {
                return None;
            }
            let k = p * h / s;
            theta += k * innov;
            p = joseph(&p, h, &k, r);
        }
        // Trust region: at most `max_rel_step` relative change per macro step. Without it the
        // first macro steps, linearised far from the truth (R_s at a fifth of its value, the SoC
        // still absorbing the error), overshoot 1/Q to its bounds and the SoC never recovers.
        let lim = self.max_rel_step;
        for j in 0..4 {
            let d = lim * theta0[j].abs();
            theta[j] = theta[j].clamp(theta0[j] - d, theta0[j] + d);
        }
        let b = &self.bounds;
        theta[RS] = theta[RS].clamp(b.r_min_ohm, b.r_max_ohm);
        theta[RT] = theta[RT].clamp(b.r_min_ohm, b.r_max_ohm);
        theta[TAU] = theta[TAU].clamp(b.tau_min_s, b.tau_max_s);
        theta[IQ] = theta[IQ].clamp(b.inv_q_min_per_ah, b.inv_q_max_per_ah);
        (theta.iter().all(|v| v.is_finite()) && covariance_ok(&p)).then_some((theta, p))
    }
}

impl Estimator for MultiScaleEkf {
    fn update(&mut self, m: &Measurement) -> Result<(), EstimationError> {
        let dt = checked_dt(m, self.t_prev)?;
        let numerical = || EstimationError::Numerical {
            filter: "multi-scale EKF",
            what: "non-finite state or covariance",
        };
        let mut gate = self.gate;
        let mut excited = self.excited;
        let (mut x, mut p, mut sens) = (self.x, self.p, self.sens);
        let [r_s, r_t, tau, inv_q] = [
            self.theta[RS],
            self.theta[RT],
            self.theta[TAU],
            self.theta[IQ],
        ];
        if let Some(dt) = dt {
            // The current held over [t_prev, t].
            let held = if self.held_before {
                m.i_cell
            } else {
                self.i_prev
            };
            excited = gate.push(held, dt);
            let u = held;
            let e = (-dt / tau).exp();
            let dz_dq = -self.eta * dt * u / 3600.0;
            let v_c = x[1];
            x = V2::new(x[0] + dz_dq * inv_q, e * v_c + r_t * (1.0 - e) * u);
            let f = M2::new(1.0, 0.0, 0.0, e);
            p = f * p * f.transpose() + M2::from_diagonal(&self.q_x.component_mul(&self.q_x)) * dt;
            let mut df_dtheta = M24::zeros();
            df_dtheta[(0, IQ)] = dz_dq;
            df_dtheta[(1, RT)] = (1.0 - e) * u;
            df_dtheta[(1, TAU)] = e * dt / (tau * tau) * (v_c - r_t * u);
            sens = f * sens + df_dtheta;
        }
        // Micro (state) update, iterated like the dual EKF's.
        let r = self.r_sensor;
        let h_of = |x: &V2| {
            let z = OcvModel::clamp_soc(x[0]);
            (
                self.ocv.v_oc(z) - r_s * m.i_cell - x[1],
                V2::new(self.ocv.dv_dz(z), -1.0),
            )
        };
        let (y_hat, h_prior) = h_of(&x);
        let innovation = m.v_cell - y_hat;
        let s = (h_prior.transpose() * p * h_prior)[(0, 0)] + r;
        let (x_post, k, h) =
            iterated_update(&x, &p, m.v_cell, r, self.iterations, project_soc, h_of);
        let mut dh_dtheta = V4::zeros();
        dh_dtheta[RS] = -m.i_cell;
        let h_theta = dh_dtheta + sens.transpose() * h_prior;
        let mut x = x_post;
        x[0] = OcvModel::clamp_soc(x[0]);
        // Like the dual EKF: the parameters learn only once the SoC has converged.
        let soc_settled = p[(0, 0)] <= self.max_soc_std.powi(2);
        let p = joseph(&p, &h, &k, r);
        let sens = if soc_settled {
            sens - k * h_theta.transpose()
        } else {
            M24::zeros()
        };
        if !(s.is_finite() && s > 0.0 && x.iter().all(|v| v.is_finite()) && covariance_ok(&p)) {
            return Err(numerical());
        }

        // Macro (parameter) update every L samples.
        let take_row = excited && dt.is_some() && soc_settled;
        let micro_count = self.micro_count + usize::from(dt.is_some());
        let macro_dt = self.macro_dt + dt.unwrap_or(0.0);
        let macro_due = micro_count >= self.macro_samples;
        let new_theta = if macro_due {
            let mut rows = self.rows.clone();
            if take_row {
                rows.push((h_theta, innovation));
            }
            // A macro step with no excited sample leaves θ and its covariance alone.
            if rows.is_empty() {
                None
            } else {
                Some(self.macro_update(&rows, macro_dt).ok_or_else(numerical)?)
            }
        } else {
            None
        };

        // Commit.
        self.gate = gate;
        self.excited = excited;
        self.x = x;
        self.p = p;
        self.sens = sens;
        self.innovation = innovation;
        // The parameters' uncertainty reaches the voltage through h_θ.
        self.innovation_var = s + (h_theta.transpose() * self.p_theta * h_theta)[(0, 0)];
        self.i_prev = m.i_cell;
        self.t_prev = Some(m.t);
        if macro_due {
            if let Some((theta, p_theta)) = new_theta {
                self.theta = theta;
                self.p_theta = p_theta;
            }
            self.rows.clear();
            self.micro_count = 0;
            self.macro_dt = 0.0;
        } else {
            if take_row {
                self.rows.push((h_theta, innovation));
            }
            self.micro_count = micro_count;
            self.macro_dt = macro_dt;
        }
        Ok(())
    }

    fn estimates(&self) -> Estimates {
        let inv_q = self.theta[IQ];
        Estimates {
            t: self.t_prev.unwrap_or(f64::NAN),
            step: EstimatorStep::MultiScale,
            r_s_hat: self.theta[RS],
            r_t_hat: self.theta[RT],
            tau_hat: self.theta[TAU],
            soc_hat: self.x[0],
            q_hat_ah: 1.0 / inv_q,
            v_c_hat: self.x[1],
            var_r_s: self.p_theta[(RS, RS)],
            var_r_t: self.p_theta[(RT, RT)],
            var_tau: self.p_theta[(TAU, TAU)],
            var_soc: self.p[(0, 0)],
            var_q_ah: self.p_theta[(IQ, IQ)] / inv_q.powi(4),
            var_v_c: self.p[(1, 1)],
            voltage_error_v: self.innovation,
            voltage_error_var_v2: self.innovation_var,
            excited: self.excited,
        }
    }
}
