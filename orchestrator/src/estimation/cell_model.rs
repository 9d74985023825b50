//! The discrete cell model the joint EKF and the information bound share (paper eq. 2–4, exact
//! under a zero-order hold of the current over each step):
//!
//! `z⁺ = z − η Δt u / 3600 · (1/Q)`, `v_C⁺ = e v_C + R_t (1 − e) u` with `e = exp(−Δt/τ)`,
//! `v = v_OC(z) − R_s i − v_C`,
//!
//! `u` the current held over the step (A, positive discharges), `i` the current at the voltage
//! sample. One model, so the bound of [`super::fisher`] is the bound of what the joint filter sees.

use super::ocv::OcvModel;

/// The cell as the estimators model it: OCV curve and coulombic efficiency.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellModel {
    pub ocv: OcvModel,
    /// Coulombic efficiency `η`.
    pub eta: f64,
}

/// The ECM parameters (SI units but the capacity's inverse in Ah⁻¹).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellParams {
    /// `R_s` (Ω).
    pub r_s: f64,
    /// `R_t` (Ω).
    pub r_t: f64,
    /// `τ` (s).
    pub tau: f64,
    /// `1/Q` (Ah⁻¹).
    pub inv_q: f64,
}

/// One step of the model and its first derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// `z⁺`.
    pub z: f64,
    /// `v_C⁺` (V).
    pub v_c: f64,
    /// `∂v_C⁺/∂v_C = e` (and `∂z⁺/∂z = 1`).
    pub e: f64,
    /// `∂z⁺/∂(1/Q)` (Ah).
    pub dz_dinv_q: f64,
    /// `∂v_C⁺/∂R_t` (A).
    pub dvc_dr_t: f64,
    /// `∂v_C⁺/∂τ` (V/s).
    pub dvc_dtau: f64,
}

impl CellModel {
    /// Propagate `(z, v_C)` over `dt` s with the current `u` held.
    pub fn step(&self, z: f64, v_c: f64, u: f64, dt: f64, p: &CellParams) -> Step {
        let e = (-dt / p.tau).exp();
        let dz_dinv_q = -self.eta * dt * u / 3600.0;
        Step {
            z: z + dz_dinv_q * p.inv_q,
            v_c: e * v_c + p.r_t * (1.0 - e) * u,
            e,
            dz_dinv_q,
            dvc_dr_t: (1.0 - e) * u,
            dvc_dtau: e * dt / (p.tau * p.tau) * (v_c - p.r_t * u),
        }
    }

    /// Terminal voltage `v_OC(z) − R_s i − v_C` (V) and `dv_OC/dz`.
    pub fn voltage(&self, z: f64, v_c: f64, i: f64, r_s: f64) -> (f64, f64) {
        let z = OcvModel::clamp_soc(z);
        (self.ocv.v_oc(z) - r_s * i - v_c, self.ocv.dv_dz(z))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_derivatives_match_finite_differences() {
        let m = CellModel {
            ocv: OcvModel::default(),
            eta: 0.98,
        };
        let p = CellParams {
            r_s: 0.1,
            r_t: 0.02,
            tau: 12.0,
            inv_q: 0.4,
        };
        let (z, v_c, u, dt) = (0.7, 0.03, 2.5, 0.2);
        let s = m.step(z, v_c, u, dt, &p);
        let h = 1e-7;
        let fd = |q: CellParams| {
            let a = m.step(z, v_c, u, dt, &q);
            (a.z, a.v_c)
        };
        let d_iq = fd(CellParams {
            inv_q: p.inv_q + h,
            ..p
        });
        let d_rt = fd(CellParams {
            r_t: p.r_t + h,
            ..p
        });
        let d_tau = fd(CellParams {
            tau: p.tau + h,
            ..p
        });
        assert!(((d_iq.0 - s.z) / h - s.dz_dinv_q).abs() < 1e-8);
        assert!(((d_rt.1 - s.v_c) / h - s.dvc_dr_t).abs() < 1e-6);
        assert!(((d_tau.1 - s.v_c) / h - s.dvc_dtau).abs() < 1e-6);
        let d_vc = m.step(z, v_c + h, u, dt, &p);
        assert!(((d_vc.v_c - s.v_c) / h - s.e).abs() < 1e-6);
    }
}
