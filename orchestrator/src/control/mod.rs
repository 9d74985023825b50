//! MPC− (paper eq. 8) and MPC+ (eq. 11) solved with Clarabel.
//!
//! The closed loop sees only [`Controller`]: give it a [`ControllerInput`] each sample, apply the
//! [`Command`] of the returned [`Decision`]. The conic formulation is described in
//! `FORMULATION.md` next to this file.
//!
//! Three layers, each using only those below it:
//!
//! | folder / file | what it is |
//! |---|---|
//! | `mod.rs` | the interface: [`ControllerInput`], [`Command`], [`Decision`] and its diagnostics, [`Controller`] |
//! | `params.rs` | Table I limits, Sec. IV-A presets, injection mode, solver settings |
//! | `problem/` | the step's problem stated twice, conic (for Clarabel) and smooth (for the rest), and a plan in the paper's variables |
//! | `solvers/` | the active-set path and its certificate, our interior point, Clarabel |
//! | `controller/` | [`Mpc`]: the solvers in order, the fallbacks, the memory between steps |

mod controller;
mod params;
mod problem;
mod solvers;

use serde::{Deserialize, Serialize};

pub use controller::{Mpc, MpcMemory};
pub use params::{HessLimits, Injection, MpcParams, SolverSettings};
pub use problem::plan::{Plan, PlanCheck};
pub use solvers::active_set::Reject;
pub use solvers::search::{RecentMemory, WarmMemory};

/// What the controller is given each sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerInput {
    /// Absolute time (s); the injected cosine uses it, so it is phase-continuous across solves.
    pub t: f64,
    /// Power demand P_d (kW), positive = traction (HESS discharges), negative = regeneration.
    pub p_demand_kw: f64,
    /// Battery SoC (fraction 0..1).
    pub soc_b: f64,
    /// SC open-circuit voltage v_SC (V), > 0.
    pub v_sc: f64,
    /// Estimated battery pack ohmic resistance R̂_s (Ω), > 0.
    pub r_s_hat: f64,
}

/// Currents to apply over the next sample (A, positive = discharge).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Command {
    /// Base battery current i_b (A), constant over the horizon (control horizon 1).
    pub i_b_base: f64,
    /// Injection amplitude I_ex (A); 0 for MPC−.
    pub i_ex_amplitude: f64,
    /// Battery current to apply now: `i_b_base + I_ex cos(2π f t)` (A).
    pub i_b_applied: f64,
    /// SC current i_SC (A).
    pub i_sc: f64,
}

/// Outcome of the Clarabel solve, one-to-one with Clarabel's statuses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SolveStatus {
    Solved,
    AlmostSolved,
    MaxIterations,
    MaxTime,
    /// Primal or dual infeasible (also the "almost" variants). Should not happen: the problem is
    /// feasible by construction (FORMULATION.md).
    Infeasible,
    NumericalError,
    InsufficientProgress,
    /// Unsolved, callback-terminated or a data-update error.
    Other,
}

/// Which fallback produced the command when the solver did not return a usable solution.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Fallback {
    /// The previous plan shifted by this many steps, still within the bounds at the new state.
    PreviousPlanShifted { steps: usize },
    /// Battery takes what it can within its bounds, SC the rest within its current/SoC limits.
    RuleBasedSplit,
}

/// Which path produced the solution (FORMULATION.md, "Polish and warm path").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SolvePath {
    /// The previous step's active set (or a repair of it), solved and certified optimal by the
    /// KKT conditions; Clarabel did not run.
    WarmActiveSet,
    /// A structural guess of the active set (or a repair of it), when the previous step's failed
    /// or there was none, solved and certified the same way; Clarabel did not run.
    ColdActiveSet,
    /// Clarabel's interior-point solve (see [`Polish`] for what happened after it).
    Clarabel,
    /// Our own interior-point method on the smooth problem (`solvers/ipm.rs`), when neither kind of
    /// active-set guess certified: its solution polished and certified; Clarabel did not run.
    InteriorPoint,
}

impl SolvePath {
    const ALL: [SolvePath; 4] = [
        SolvePath::WarmActiveSet,
        SolvePath::Clarabel,
        SolvePath::ColdActiveSet,
        SolvePath::InteriorPoint,
    ];

    /// The name in `samples.csv`.
    pub fn name(self) -> &'static str {
        match self {
            SolvePath::WarmActiveSet => "warm_active_set",
            SolvePath::ColdActiveSet => "cold_active_set",
            SolvePath::Clarabel => "clarabel",
            SolvePath::InteriorPoint => "interior_point",
        }
    }

    /// The controller FMU's `solve_path` output (0 is "none": no solve).
    pub fn code(self) -> i32 {
        match self {
            SolvePath::WarmActiveSet => 1,
            SolvePath::Clarabel => 2,
            SolvePath::ColdActiveSet => 3,
            SolvePath::InteriorPoint => 4,
        }
    }

    /// The path of a `solve_path` code; `None` for 0 and unknown codes.
    pub fn from_code(code: i32) -> Option<Self> {
        Self::ALL.into_iter().find(|p| p.code() == code)
    }
}

/// The KKT solve on the active set (after Clarabel: the polish; on the warm path: the solve).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "outcome")]
pub enum Polish {
    /// Disabled, or no solver solution to polish (fallback).
    NotRun,
    /// Solved and certified: the plan is the exact optimum of the active set, which satisfies
    /// every KKT condition of the full problem. `dependent_rows`: active rows dropped as
    /// linearly dependent on the others (a degenerate active set), 0 in the common case.
    Certified {
        newton_iterations: u32,
        #[serde(default)]
        dependent_rows: u32,
    },
    /// Not certified: the plan is Clarabel's own solution.
    Rejected { reason: Reject },
}

/// What happened in this step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Diagnostics {
    /// Status of the Clarabel solve; `Solved` on the warm path (certified without Clarabel).
    pub status: SolveStatus,
    pub path: SolvePath,
    /// Interior-point iterations, Clarabel's or ours (0 on the active-set path).
    pub iterations: u32,
    /// KKT solves on active sets (the active-set path's guesses and repairs, the polish): with
    /// `iterations` the step's work, deterministic where the time is not.
    #[serde(default)]
    pub kkt_solves: u32,
    pub polish: Polish,
    /// Wall time of the whole solve (µs): warm attempt, data update, Clarabel, polish.
    pub solve_time_us: f64,
    /// Cost of the returned plan evaluated in the paper's variables (FORMULATION.md, "Objective");
    /// `None` when a fallback produced the command.
    pub objective: Option<f64>,
    /// Power-balance slack s (kW): `Σ_k |P_d − P_b,k − P_SC,k| ≤ ε + s`.
    pub slack_kw: f64,
    /// Demand not followed at step 0 (kW, ≥ 0): traction not delivered, or regeneration not
    /// absorbed, beyond nothing (ε is not subtracted).
    pub unmet_demand_kw: f64,
    /// Signed step-0 mismatch `P_d − P_b,0 − P_SC,0` (kW).
    pub power_mismatch_kw: f64,
    pub fallback: Option<Fallback>,
}

/// The controller's answer: always a bounded command, with diagnostics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Decision {
    pub command: Command,
    pub diagnostics: Diagnostics,
}

/// Errors: rejected configuration or input. Solver trouble is never an error (see [`Fallback`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControlError {
    #[error("invalid controller input: {field} = {value} ({reason})")]
    InvalidInput {
        field: &'static str,
        value: f64,
        reason: &'static str,
    },
    #[error("invalid MPC parameters: {0}")]
    InvalidParams(String),
    #[error("Clarabel set-up failed: {0}")]
    Setup(String),
}

/// A sampled controller for the closed loop.
pub trait Controller {
    /// Sampling time T_s (s): call [`Controller::step`] once per sample.
    fn sample_time(&self) -> f64;
    /// One decision. `Err` only for rejected input; any solver outcome yields a bounded command.
    fn step(&mut self, input: &ControllerInput) -> Result<Decision, ControlError>;
}

impl ControllerInput {
    /// Reject NaN/inf and out-of-range values before anything reaches the solver.
    pub fn validate(&self) -> Result<(), ControlError> {
        let err = |field, value, reason| {
            Err(ControlError::InvalidInput {
                field,
                value,
                reason,
            })
        };
        let fields = [
            ("t", self.t),
            ("p_demand_kw", self.p_demand_kw),
            ("soc_b", self.soc_b),
            ("v_sc", self.v_sc),
            ("r_s_hat", self.r_s_hat),
        ];
        for (field, value) in fields {
            if !value.is_finite() {
                return err(field, value, "must be finite");
            }
        }
        if !(0.0..=1.0).contains(&self.soc_b) {
            return err("soc_b", self.soc_b, "must be in [0, 1]");
        }
        if self.v_sc <= 0.0 {
            return err("v_sc", self.v_sc, "must be > 0");
        }
        if self.r_s_hat <= 0.0 {
            return err("r_s_hat", self.r_s_hat, "must be > 0");
        }
        if self.p_demand_kw.abs() > 1e5 {
            return err("p_demand_kw", self.p_demand_kw, "must be within ±1e5 kW");
        }
        Ok(())
    }
}
