//! A plan in the paper's variables (currents, SC voltages, SoCs) and its cost, evaluated from the
//! decisions alone with the model of FORMULATION.md. Used to report the objective of a solution,
//! to check constraints in tests, and by the fallbacks.

use serde::{Deserialize, Serialize};

use super::{cosines, soc_b_bounds, v_ref};
use crate::control::params::{Injection, MpcParams};

/// Trajectory over the horizon implied by `(i_b, I_ex, p_0..p_{N−1})`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// Base battery current (A) and injection amplitude (A).
    pub i_b: f64,
    pub i_ex: f64,
    /// SC internal power p_k = v_k i_SC,k (kW), k = 0..N−1.
    pub p_sc_kw: Vec<f64>,
    /// SC voltage v_k (V), k = 0..N (v_0 measured), from E_{k+1} = E_k − T_s p_k.
    pub v_sc: Vec<f64>,
    /// SC current i_SC,k = 1000 p_k / v_k (A).
    pub i_sc: Vec<f64>,
    /// Battery current drawn i_b + I_ex c_k (A).
    pub i_b_applied: Vec<f64>,
    /// Battery SoC soc_b,k, k = 0..N.
    pub soc_b: Vec<f64>,
    /// Power mismatch m_k = P_d − P_b,k − p_k (kW).
    pub mismatch_kw: Vec<f64>,
    /// Smallest slack for this plan: max(0, Σ|m_k| − ε) (kW).
    pub slack_kw: f64,
    /// J of FORMULATION.md ("Objective").
    pub objective: f64,
}

/// Largest violation of each constraint group (≤ 0 means satisfied; units as named).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlanCheck {
    pub battery_current_a: f64,
    pub sc_current_a: f64,
    pub sc_voltage_v: f64,
    pub soc_b: f64,
    pub i_ex_a: f64,
    /// Σ|m_k| − ε (kW): ≤ 0 when the demand is followed within ε.
    pub balance_kw: f64,
}

impl Plan {
    /// Evaluate the plan from the decisions at time `t` with demand `p_d` (kW), battery SoC
    /// `soc_b0`, SC voltage `v0` (V) and resistance estimate `r_s_hat` (Ω).
    #[allow(clippy::too_many_arguments)]
    pub fn evaluate(
        prm: &MpcParams,
        t: f64,
        p_d: f64,
        soc_b0: f64,
        v0: f64,
        r_s_hat: f64,
        i_b: f64,
        i_ex: f64,
        p_sc_kw: &[f64],
    ) -> Self {
        let l = &prm.limits;
        let n = prm.horizon;
        let c = cosines(prm, t);
        let vr = v_ref(prm);
        let mut v_sc = Vec::with_capacity(n + 1);
        let mut e = l.c_sc * v0 * v0 / 2000.0; // kJ
        v_sc.push(v0);
        for &p in p_sc_kw.iter().take(n) {
            e -= prm.ts * p;
            v_sc.push((2000.0 * e.max(0.0) / l.c_sc).sqrt());
        }
        let i_sc: Vec<f64> = (0..n).map(|k| 1000.0 * p_sc_kw[k] / v_sc[k]).collect();
        let i_b_applied: Vec<f64> = c.iter().map(|ck| i_b + i_ex * ck).collect();
        let mut soc_b = vec![soc_b0];
        for ik in &i_b_applied {
            let last = soc_b[soc_b.len() - 1];
            soc_b.push(last - prm.ts * ik / (3600.0 * l.q_b_ah));
        }
        let mismatch_kw: Vec<f64> = (0..n)
            .map(|k| p_d - l.v_b * i_b_applied[k] / 1000.0 - p_sc_kw[k])
            .collect();
        let abs_sum: f64 = mismatch_kw.iter().map(|m| m.abs()).sum();
        let slack_kw = (abs_sum - prm.epsilon_kw).max(0.0);
        let mut objective = 0.0;
        for k in 0..n {
            objective += r_s_hat * i_b_applied[k].powi(2) + l.r_sc * i_sc[k].powi(2);
            objective += prm.lambda1 * (v_sc[k + 1] - vr).powi(2);
        }
        if let Injection::Optimised { lambda2, .. } = prm.injection {
            objective += n as f64 * lambda2 / (i_ex * i_ex);
        }
        objective += prm.slack_weight_per_kw * slack_kw;
        Self {
            i_b,
            i_ex,
            p_sc_kw: p_sc_kw.to_vec(),
            v_sc,
            i_sc,
            i_b_applied,
            soc_b,
            mismatch_kw,
            slack_kw,
            objective,
        }
    }

    /// Constraint violations against the (relaxed, FORMULATION.md) bounds.
    pub fn check(&self, prm: &MpcParams) -> PlanCheck {
        let l = &prm.limits;
        let over = |x: f64, lo: f64, hi: f64| (lo - x).max(x - hi);
        let maxv = |it: &mut dyn Iterator<Item = f64>| it.fold(f64::MIN, f64::max);
        let v0 = self.v_sc[0];
        let (v_lo, v_hi) = super::sc_voltage_bounds(prm, v0);
        let (s_lo, s_hi) = soc_b_bounds(prm, self.soc_b[0]);
        let i_ex_a = match prm.injection {
            Injection::Optimised {
                i_ex_min, i_ex_max, ..
            } => over(self.i_ex, i_ex_min, i_ex_max),
            _ => f64::MIN,
        };
        PlanCheck {
            battery_current_a: maxv(
                &mut self
                    .i_b_applied
                    .iter()
                    .map(|&i| over(i, l.i_b_min, l.i_b_max)),
            ),
            sc_current_a: maxv(&mut self.i_sc.iter().map(|&i| over(i, l.i_sc_min, l.i_sc_max))),
            sc_voltage_v: maxv(&mut self.v_sc[1..].iter().map(|&v| over(v, v_lo, v_hi))),
            soc_b: maxv(&mut self.soc_b[1..].iter().map(|&s| over(s, s_lo, s_hi))),
            i_ex_a,
            balance_kw: self.mismatch_kw.iter().map(|m| m.abs()).sum::<f64>() - prm.epsilon_kw,
        }
    }
}
