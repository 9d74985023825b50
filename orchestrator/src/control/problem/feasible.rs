//! Points of the problem found without a solver: the ranges of the one-step currents, a
//! command clamped into them, and the rule-based split (feasible at step 0 by construction).

use super::{StepData, sc_voltage_bounds, soc_b_bounds};
use crate::control::Command;
use crate::control::params::{Injection, MpcParams};

/// Range of one-step battery current (A) allowed by the current and (relaxed) SoC bounds.
pub fn battery_range(prm: &MpcParams, d: &StepData) -> (f64, f64) {
    let l = &prm.limits;
    let (lo, hi) = soc_b_bounds(prm, d.soc_b);
    let per = 3600.0 * l.q_b_ah / prm.ts;
    (
        l.i_b_min.max(-(hi - d.soc_b) * per),
        l.i_b_max.min((d.soc_b - lo) * per),
    )
}

/// Range of one-step SC current (A) allowed by the current and (relaxed) voltage bounds.
pub fn sc_range(prm: &MpcParams, d: &StepData) -> (f64, f64) {
    let l = &prm.limits;
    let (v_lo, v_hi) = sc_voltage_bounds(prm, d.v_sc);
    let e0 = l.c_sc * d.v_sc * d.v_sc / 2000.0;
    let e_lo = l.c_sc * v_lo * v_lo / 2000.0;
    let e_hi = l.c_sc * v_hi * v_hi / 2000.0;
    // E_1 = E_0 − T_s p_0 within [E_lo, E_hi], p_0 = v_0 i / 1000.
    let k = 1000.0 / (prm.ts * d.v_sc);
    (
        l.i_sc_min.max(-(e_hi - e0) * k),
        l.i_sc_max.min((e0 - e_lo) * k),
    )
}

/// Clamp a solved command into the bounds (removes solver-tolerance overshoot only).
pub fn clamp(prm: &MpcParams, d: &StepData, cos0: f64, cmd: Command) -> Command {
    let (b_lo, b_hi) = battery_range(prm, d);
    let applied = cmd.i_b_applied.clamp(b_lo, b_hi);
    let (s_lo, s_hi) = sc_range(prm, d);
    Command {
        i_b_base: cmd.i_b_base + (applied - cmd.i_b_applied),
        i_ex_amplitude: cmd.i_ex_amplitude,
        i_b_applied: applied,
        i_sc: cmd.i_sc.clamp(s_lo, s_hi.max(s_lo)),
    }
    .with_cos(cos0)
}

impl Command {
    /// Keep `i_b_applied = i_b_base + I_ex cos0` consistent after a change of the base.
    fn with_cos(mut self, cos0: f64) -> Self {
        self.i_b_applied = self.i_b_base + self.i_ex_amplitude * cos0;
        self
    }
}

/// The rule-based split (the fallback's last resort, and a start for the cold search): the battery takes the demand as far as its bounds allow (keeping the injection
/// at its minimum, or the fixed value, when there is headroom), the SC the rest within its
/// current and SoC limits.
pub fn rule_based(prm: &MpcParams, d: &StepData, cos0: f64) -> Command {
    let (b_lo, b_hi) = battery_range(prm, d);
    let mut i_ex = match prm.injection {
        Injection::None => 0.0,
        Injection::Optimised { i_ex_min, .. } => i_ex_min,
        Injection::Fixed { i_ex, .. } => i_ex,
    };
    if b_hi - b_lo < 2.0 * i_ex {
        i_ex = 0.0;
    }
    let wanted = 1000.0 * d.p_demand_kw / prm.limits.v_b;
    let i_b_base = wanted.clamp(b_lo + i_ex, (b_hi - i_ex).max(b_lo + i_ex));
    let i_b_applied = i_b_base + i_ex * cos0;
    let p_rest = d.p_demand_kw - prm.limits.v_b * i_b_applied / 1000.0;
    let (s_lo, s_hi) = sc_range(prm, d);
    let i_sc = (1000.0 * p_rest / d.v_sc).clamp(s_lo, s_hi.max(s_lo));
    Command {
        i_b_base,
        i_ex_amplitude: i_ex,
        i_b_applied,
        i_sc,
    }
}
