//! Commands when no solver returns a usable solution: (1) the previous plan shifted, if it is
//! still within the bounds at the measured state, else (2) the bounded rule-based split
//! ([`rule_based`](crate::control::problem::feasible::rule_based)).

use crate::control::params::MpcParams;
use crate::control::problem::StepData;
use crate::control::problem::feasible::{battery_range, sc_range};
use crate::control::{Command, Fallback};

/// The last accepted plan, kept for fallback (1).
#[derive(Debug, Clone)]
pub struct StoredPlan {
    /// Time of the solve (s).
    pub t0: f64,
    pub i_b: f64,
    pub i_ex: f64,
    pub p_sc_kw: Vec<f64>,
}

/// Fallback (1): the stored plan shifted to time `d.t`, if `d.t = t0 + m T_s` (1 ≤ m < N) and the
/// shifted step is within the bounds at the measured state.
pub fn shifted(
    prm: &MpcParams,
    d: &StepData,
    cos0: f64,
    prev: &StoredPlan,
) -> Option<(Command, Fallback)> {
    let m_real = (d.t - prev.t0) / prm.ts;
    let m = m_real.round();
    if !(m >= 1.0 && (m_real - m).abs() < 1e-6 && (m as usize) < prev.p_sc_kw.len()) {
        return None;
    }
    let m = m as usize;
    let cmd = Command {
        i_b_base: prev.i_b,
        i_ex_amplitude: prev.i_ex,
        i_b_applied: prev.i_b + prev.i_ex * cos0,
        i_sc: 1000.0 * prev.p_sc_kw[m] / d.v_sc,
    };
    let (b_lo, b_hi) = battery_range(prm, d);
    let (s_lo, s_hi) = sc_range(prm, d);
    let inside = (b_lo..=b_hi).contains(&cmd.i_b_applied) && (s_lo..=s_hi).contains(&cmd.i_sc);
    inside.then_some((cmd, Fallback::PreviousPlanShifted { steps: m }))
}
