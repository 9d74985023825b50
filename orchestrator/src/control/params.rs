//! Configuration of MPC− / MPC+: the HESS limits of Table I, the weights of Sec. IV-A, the
//! injection mode and the Clarabel settings. Everything is plain serde data so a user can copy a
//! preset, edit it and pass it to `hess mpc solve`.

use serde::{Deserialize, Serialize};

use super::ControlError;

/// Pack data and bounds used inside the MPC (paper Table I). SI units unless noted.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HessLimits {
    /// Nominal battery pack ohmic resistance R_s (Ω). The controller uses the `r_s_hat` of each
    /// input; this value is what callers pass when they have no estimate.
    pub r_s: f64,
    /// SC pack resistance R_SC (Ω).
    pub r_sc: f64,
    /// Battery pack capacity Q_b (Ah).
    pub q_b_ah: f64,
    /// SC pack capacitance C_SC (F).
    pub c_sc: f64,
    /// Battery pack voltage (V), constant inside the MPC model as in the paper.
    pub v_b: f64,
    /// Maximum SC voltage v_SC,max (V); SoC_SC = v_SC / v_SC,max.
    pub v_sc_max: f64,
    /// Battery current bounds (A), positive = discharge. Apply to the current actually drawn,
    /// `i_b + I_ex cos(2π f t)`.
    pub i_b_min: f64,
    pub i_b_max: f64,
    /// SC current bounds (A), positive = discharge.
    pub i_sc_min: f64,
    pub i_sc_max: f64,
    /// Battery SoC band (fraction 0..1).
    pub soc_b_min: f64,
    pub soc_b_max: f64,
    /// SC SoC band (fraction 0..1 of v_SC,max).
    pub soc_sc_min: f64,
    pub soc_sc_max: f64,
}

impl Default for HessLimits {
    fn default() -> Self {
        Self {
            r_s: 0.064,
            r_sc: 0.043,
            q_b_ah: 300.0,
            c_sc: 63.0,
            v_b: 384.0,
            v_sc_max: 625.0,
            i_b_min: -200.0,
            i_b_max: 200.0,
            i_sc_min: -240.0,
            i_sc_max: 240.0,
            soc_b_min: 0.20,
            soc_b_max: 0.90,
            soc_sc_min: 0.50,
            soc_sc_max: 0.99,
        }
    }
}

/// How the injected current `I_ex cos(2π f t)` is chosen.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "mode", rename_all = "snake_case", deny_unknown_fields)]
pub enum Injection {
    /// MPC− (eq. 8): no injection.
    None,
    /// MPC+ (eq. 11): `I_ex ∈ [i_ex_min, i_ex_max]` is a decision, with the cost `λ2 / I_ex²`.
    Optimised {
        /// Injection frequency f (Hz).
        f_hz: f64,
        /// λ2, weight of `1 / I_ex²` (cost units · A²).
        lambda2: f64,
        /// I_ex,min (A), > 0.
        i_ex_min: f64,
        /// I_ex,max (A).
        i_ex_max: f64,
    },
    /// MPC+ with the amplitude fixed (trade-off sweep, Sec. IV-C). Any `i_ex ≥ 0`; no λ2 term.
    Fixed {
        /// Injection frequency f (Hz).
        f_hz: f64,
        /// I_ex (A).
        i_ex: f64,
    },
}

impl Injection {
    /// Injection frequency (Hz); 0 for MPC−.
    pub fn f_hz(&self) -> f64 {
        match self {
            Injection::None => 0.0,
            Injection::Optimised { f_hz, .. } | Injection::Fixed { f_hz, .. } => *f_hz,
        }
    }
}

/// Solver settings exposed to the user: Clarabel's (the rest stay at Clarabel's defaults, except
/// that presolve is off so that data updates are always allowed, and verbose is off), the polish
/// and the warm path (FORMULATION.md, "Solver use").
///
/// Iterative refinement is off by default: on 2000 random cold MPC+ instances it costs 1.5× the
/// median solve time (interleaved in one run, `cargo run --release -p orchestrator --example
/// mpc_settings`) and the polish ends both at the same point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SolverSettings {
    pub tol_gap_abs: f64,
    pub tol_gap_rel: f64,
    pub tol_feas: f64,
    pub max_iter: u32,
    pub equilibrate: bool,
    pub iterative_refinement: bool,
    /// Accept `AlmostSolved` (reduced accuracy) as a solution instead of falling back.
    pub accept_almost_solved: bool,
    /// Polish Clarabel's solution: KKT solve on its active set, kept only if certified.
    pub polish: bool,
    /// Try the previous step's certified active set before running Clarabel.
    pub warm_active_set: bool,
    /// When no active-set guess certifies, solve with our own interior-point method (polished
    /// and certified) before running Clarabel (FORMULATION.md, "Solver use").
    pub interior_point: bool,
}

impl Default for SolverSettings {
    fn default() -> Self {
        Self {
            tol_gap_abs: 1e-8,
            tol_gap_rel: 1e-8,
            tol_feas: 1e-8,
            max_iter: 100,
            equilibrate: true,
            iterative_refinement: false,
            accept_almost_solved: true,
            polish: true,
            warm_active_set: true,
            interior_point: true,
        }
    }
}

/// One MPC configuration: MPC− or MPC+ with its horizon, weights and limits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MpcParams {
    /// Prediction horizon N (steps).
    pub horizon: usize,
    /// Sampling time T_s (s).
    pub ts: f64,
    /// λ1, weight of `(v_SC − 0.9 v_SC,max)²` (cost units / V²).
    pub lambda1: f64,
    /// ε, tolerance of the output power regulation `Σ|P_d − P_b − P_SC| ≤ ε` (kW).
    pub epsilon_kw: f64,
    /// Penalty of the power-balance slack (cost units per kW of violation).
    pub slack_weight_per_kw: f64,
    pub injection: Injection,
    #[serde(default)]
    pub limits: HessLimits,
    #[serde(default)]
    pub solver: SolverSettings,
}

impl MpcParams {
    fn base(ts: f64, lambda1: f64, injection: Injection) -> Self {
        Self {
            horizon: 10,
            ts,
            lambda1,
            epsilon_kw: 0.1,
            slack_weight_per_kw: 1e4,
            injection,
            limits: HessLimits::default(),
            solver: SolverSettings::default(),
        }
    }

    /// MPC− (Sec. IV-A): λ1 = 4, T_s = 1 s.
    pub fn mpc_minus() -> Self {
        Self::base(1.0, 4.0, Injection::None)
    }

    /// MPC+ at 0.5 Hz (Sec. IV-A): λ1 = 20, λ2 = 1000, T_s = 0.2 s, I_ex ∈ [5, 10] A.
    pub fn mpc_plus_0p5hz() -> Self {
        Self::base(
            0.2,
            20.0,
            Injection::Optimised {
                f_hz: 0.5,
                lambda2: 1000.0,
                i_ex_min: 5.0,
                i_ex_max: 10.0,
            },
        )
    }

    /// MPC+ at 0.05 Hz (Sec. IV-A): λ1 = 4, λ2 = 200, T_s = 1 s, I_ex ∈ [5, 10] A.
    pub fn mpc_plus_0p05hz() -> Self {
        Self::base(
            1.0,
            4.0,
            Injection::Optimised {
                f_hz: 0.05,
                lambda2: 200.0,
                i_ex_min: 5.0,
                i_ex_max: 10.0,
            },
        )
    }

    /// This configuration with the injection amplitude fixed at `i_ex` (A) at the same frequency
    /// (the trade-off sweep of Sec. IV-C). For MPC− the frequency is 0 and `i_ex` is a DC offset
    /// the caller probably did not want, so use it on an MPC+ preset.
    pub fn with_fixed_injection(mut self, i_ex: f64) -> Self {
        self.injection = Injection::Fixed {
            f_hz: self.injection.f_hz(),
            i_ex,
        };
        self
    }

    /// Preset by name: `mpc-minus`, `mpc-plus-0.5hz`, `mpc-plus-0.05hz`.
    pub fn preset(name: &str) -> Result<Self, ControlError> {
        match name {
            "mpc-minus" => Ok(Self::mpc_minus()),
            "mpc-plus-0.5hz" => Ok(Self::mpc_plus_0p5hz()),
            "mpc-plus-0.05hz" => Ok(Self::mpc_plus_0p05hz()),
            _ => Err(ControlError::InvalidParams(format!(
                "unknown preset `{name}` (expected mpc-minus, mpc-plus-0.5hz or mpc-plus-0.05hz)"
            ))),
        }
    }

    /// Reject configurations the formulation does not cover (the messages name the field).
    pub fn validate(&self) -> Result<(), ControlError> {
        let l = &self.limits;
        let bad = |m: &str| Err(ControlError::InvalidParams(m.to_string()));
        let finite_pos = [
            ("ts", self.ts),
            ("limits.r_s", l.r_s),
            ("limits.r_sc", l.r_sc),
            ("limits.q_b_ah", l.q_b_ah),
            ("limits.c_sc", l.c_sc),
            ("limits.v_b", l.v_b),
            ("limits.v_sc_max", l.v_sc_max),
            ("epsilon_kw", self.epsilon_kw),
            ("slack_weight_per_kw", self.slack_weight_per_kw),
        ];
        for (name, v) in finite_pos {
            if !(v.is_finite() && v > 0.0) {
                return bad(&format!("{name} must be finite and > 0, got {v}"));
            }
        }
        if !(1..=1000).contains(&self.horizon) {
            return bad("horizon must be in 1..=1000");
        }
        if !(self.lambda1.is_finite() && self.lambda1 >= 0.0) {
            return bad("lambda1 must be finite and >= 0");
        }
        if !(l.i_b_min <= 0.0 && l.i_b_max >= 0.0 && l.i_b_min.is_finite() && l.i_b_max.is_finite())
        {
            return bad("limits.i_b_min <= 0 <= limits.i_b_max (finite) required");
        }
        if !(l.i_sc_min <= 0.0
            && l.i_sc_max >= 0.0
            && l.i_sc_min.is_finite()
            && l.i_sc_max.is_finite())
        {
            return bad("limits.i_sc_min <= 0 <= limits.i_sc_max (finite) required");
        }
        if !(0.0 <= l.soc_b_min && l.soc_b_min < l.soc_b_max && l.soc_b_max <= 1.0) {
            return bad("0 <= limits.soc_b_min < limits.soc_b_max <= 1 required");
        }
        if !(0.0 < l.soc_sc_min && l.soc_sc_min < l.soc_sc_max && l.soc_sc_max <= 1.0) {
            return bad("0 < limits.soc_sc_min < limits.soc_sc_max <= 1 required");
        }
        let head = 0.5 * l.i_b_max.min(-l.i_b_min);
        match &self.injection {
            Injection::None => {}
            Injection::Optimised {
                f_hz,
                lambda2,
                i_ex_min,
                i_ex_max,
            } => {
                if !(f_hz.is_finite() && *f_hz >= 0.0) {
                    return bad("injection.f_hz must be finite and >= 0");
                }
                if !(lambda2.is_finite() && *lambda2 >= 0.0) {
                    return bad("injection.lambda2 must be finite and >= 0");
                }
                if !(*i_ex_min > 0.0 && i_ex_min <= i_ex_max && *i_ex_max <= head) {
                    return bad(
                        "0 < injection.i_ex_min <= injection.i_ex_max <= half the battery current range required",
                    );
                }
            }
            Injection::Fixed { f_hz, i_ex } => {
                if !(f_hz.is_finite() && *f_hz >= 0.0) {
                    return bad("injection.f_hz must be finite and >= 0");
                }
                if !(*i_ex >= 0.0 && *i_ex <= head) {
                    return bad(
                        "injection.i_ex must be in [0, half the battery current range] (fixed mode)",
                    );
                }
            }
        }
        let s = &self.solver;
        if !(s.tol_gap_abs > 0.0 && s.tol_gap_rel > 0.0 && s.tol_feas > 0.0 && s.max_iter >= 1) {
            return bad("solver tolerances must be > 0 and solver.max_iter >= 1");
        }
        Ok(())
    }
}
