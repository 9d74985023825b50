//! The MPC step's problem, stated twice (paper eq. 8 / eq. 11, FORMULATION.md):
//!
//! | file | what it is |
//! |---|---|
//! | `mod.rs` | what both statements are built from: the step's data, the bands, the cosines |
//! | `conic.rs` | the conic program for Clarabel: variable layout, scaling, data P, q, A, b, cones |
//! | `sparse.rs` | fixed-pattern CSC assembly of the conic data (updated in place each step) |
//! | `smooth.rs` | the same step as a smooth problem in y = (i_b, [I_ex], p_k, s), exact derivatives |
//! | `plan.rs` | a plan in the paper's variables: SC voltages, currents, objective, checks |
//! | `feasible.rs` | one-step current ranges, a command clamped into them, the rule-based split |
//!
//! May use: `control::params` and the interface types of `control` (`Command`). Nothing here
//! solves anything: the solvers (`control::solvers`) and the controller (`control::controller`)
//! use this layer, never the other way.
//!
//! **How the two statements are kept equal.** Both read the step from one [`StepData`] through
//! the functions below (bands relaxed to the measured state, the injected cosines, the reference
//! voltage), so a bound or a cosine cannot differ between them; what each adds is its own
//! encoding of the same cost and rows (the conic one in scaled variables with epigraph cones,
//! the smooth one in closed form). That the encodings agree is tested, not argued:
//! `tests/mpc_active_set.rs` (`cold_solves_match_clarabel_and_polish`,
//! `drive_cycle_steps_match_clarabel_and_polish`) solves the same steps through Clarabel on
//! the conic statement and through the smooth one's active-set path and asserts the same
//! command and objective; `smooth.rs`'s `cost_matches_plan` checks the smooth cost against
//! [`plan::Plan::evaluate`], the paper's variables; `tests/mpc_optimality.rs` checks both
//! against IPOPT on the paper's nonlinear problem.

pub mod conic;
pub mod feasible;
pub mod plan;
pub mod smooth;
pub mod sparse;

use super::params::MpcParams;

/// Data of one step, already validated.
#[derive(Debug, Clone, Copy)]
pub struct StepData {
    pub t: f64,
    pub p_demand_kw: f64,
    pub soc_b: f64,
    pub v_sc: f64,
    pub r_s_hat: f64,
}

impl StepData {
    /// The state a solver is built at: no demand, mid SoC band, the SC at 0.9 v_SC,max, R̂_s the
    /// nominal R_s.
    pub fn nominal(p: &MpcParams) -> Self {
        Self {
            t: 0.0,
            p_demand_kw: 0.0,
            soc_b: 0.5 * (p.limits.soc_b_min + p.limits.soc_b_max),
            v_sc: 0.9 * p.limits.v_sc_max,
            r_s_hat: p.limits.r_s,
        }
    }
}

/// Reference SC voltage 0.9 v_SC,max (V).
pub fn v_ref(p: &MpcParams) -> f64 {
    0.9 * p.limits.v_sc_max
}

/// SC voltage band (V), relaxed to include the measured voltage so the problem stays feasible
/// when the SC is already outside its band (it may then not move further out).
pub fn sc_voltage_bounds(p: &MpcParams, v0: f64) -> (f64, f64) {
    let l = &p.limits;
    (
        (l.soc_sc_min * l.v_sc_max).min(v0),
        (l.soc_sc_max * l.v_sc_max).max(v0),
    )
}

/// Battery SoC band, relaxed in the same way.
pub fn soc_b_bounds(p: &MpcParams, soc_b: f64) -> (f64, f64) {
    (p.limits.soc_b_min.min(soc_b), p.limits.soc_b_max.max(soc_b))
}

/// Cosines `c_k = cos(2π f (t + k T_s))`, k = 0..N−1, at absolute time.
pub fn cosines(p: &MpcParams, t: f64) -> Vec<f64> {
    let mut c = Vec::with_capacity(p.horizon);
    cosines_into(p, t, &mut c);
    c
}

/// [`cosines`] into `c` (overwritten, its storage reused).
pub fn cosines_into(p: &MpcParams, t: f64, c: &mut Vec<f64>) {
    let f = p.injection.f_hz();
    c.clear();
    c.extend(
        (0..p.horizon).map(|k| (2.0 * std::f64::consts::PI * f * (t + k as f64 * p.ts)).cos()),
    );
}
