//! The controller: one Clarabel solver built at construction, its data overwritten each step with
//! `update_P/q/A/b` (the sparsity pattern and the cones never change, FORMULATION.md).

use std::cell::OnceCell;
use std::time::Instant;

use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus};

use super::active_set::{self, ActiveSet};
use super::fallback::{self, StoredPlan};
use super::ipm;
use super::nlp::Nlp;
use super::params::MpcParams;
use super::plan::Plan;
use super::problem::{self, Layout, ProblemData, S_IB, S_IEX, S_P, S_S, StepData};
use super::sparse::Pattern;
use super::{
    Command, ControlError, Controller, ControllerInput, Decision, Diagnostics, Polish, Reject,
    SolvePath, SolveStatus,
};

/// Active-set thresholds of the polish (slack < tau · dual), tried in turn.
const POLISH_THRESHOLDS: [f64; 4] = [1e-2, 1.0, 1e-4, 1e-6];

/// Active-set repairs of each polish set.
const MAX_REPAIRS: usize = 3;

/// KKT solves the active-set path spends on the previous step's set (with its repairs), and on
/// it shifted one step, each; then on the structural guesses ([`ActiveSet::guesses`]) in all,
/// before it hands over to our interior point (N ≤ 20) or Clarabel.
const WARM_SOLVES: usize = 4;
/// 12, not 24, since our interior point replaced Clarabel behind the guesses (`benches/mpc.rs`,
/// 400 cold instances per preset at N = 10, one run each): median 19 / 89 / 46 µs → 20 / 95 /
/// 44 µs (MPC− / MPC+ 0.5 Hz / 0.05 Hz), p99 579 / 681 / 854 → 345 / 494 / 591 µs; at 6 the
/// MPC+ 0.5 Hz median doubled (half the instances then reach the interior point).
const COLD_SOLVES: usize = 12;
/// Distinct certified active sets kept (most recent first, with the demand they were certified
/// at); when the previous step's set and its repairs fail, the `RECENT_TRIES` certified at the
/// demands nearest this one are tried, once each. Along a drive cycle the optimum alternates
/// between a few patterns, chiefly by demand (meeting it with the ε allowance at step 0; at a
/// peak beyond what the HESS can serve, every step short with both currents at their limits),
/// and each change between them cost the warm repairs and the cold guesses, 8–24 solves: most of
/// the loop's p99.
const RECENT_SETS: usize = 8;
const RECENT_TRIES: usize = 2;
/// The cold guesses are tried up to this horizon only. Above it they pay off too rarely: a solve
/// costs O(N²) and far more with many active rows (the saturated guess at N = 100 has 101, a
/// dense LU of ≈ 200 rows per Newton step); measured at N = 50 / 100 (`benches/mpc.rs`, cold)
/// Clarabel was still needed on 53–81 % of instances, the median no better than Clarabel +
/// polish and the p99 3–4× worse (27 ms at N = 100, budget 4 solves).
const COLD_MAX_HORIZON: usize = 20;
/// Our interior-point method runs up to this horizon (its Newton matrix is dense, O((2N)³) per
/// iteration). Mean over 1200 cold instances (three presets), ours / Clarabel, each + polish:
/// 188–195 / 340–416 µs at N = 10, 534–561 / 732–780 at N = 20, 4036–4722 / 1982–2156 at N = 50.
const IPM_MAX_HORIZON: usize = 20;

/// Where the cold guesses and the interior point start ([`Mpc::cold_start`]).
struct ColdStart {
    /// The Newton / interior-point start.
    y: Vec<f64>,
    /// The first step at which the SC would reach its current limit serving what the battery
    /// cannot, if within the horizon.
    saturation: Option<usize>,
}

/// The last certified solution: its active set is the first guess of the next step.
#[derive(Debug, Clone)]
struct Warm {
    set: ActiveSet,
    y: Vec<f64>,
}

/// The memory of an [`Mpc`] between solves, in plain data (see [`Mpc::memory`]).
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct MpcMemory {
    /// The last accepted plan: solve time, i_b, I_ex, SC powers (kW).
    pub prev: Option<(f64, f64, f64, Vec<f64>)>,
    pub warm: Option<WarmMemory>,
    /// The last distinct certified active sets, most recent first.
    #[serde(default)]
    pub recent: Vec<RecentMemory>,
}

/// A recently certified active set and the demand it was certified at (kW).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RecentMemory {
    pub sigma: Vec<i8>,
    pub balance: bool,
    pub ineqs: Vec<usize>,
    pub p_demand_kw: f64,
}

/// A certified active set with its multipliers (see `active_set.rs`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WarmMemory {
    pub sigma: Vec<i8>,
    pub balance: bool,
    pub ineqs: Vec<usize>,
    pub y: Vec<f64>,
}

/// How a solution was obtained (the solver-side part of [`Diagnostics`]).
struct Solved {
    status: SolveStatus,
    path: SolvePath,
    iterations: u32,
    kkt_solves: u32,
    polish: Polish,
}

/// MPC− or MPC+ (per [`MpcParams::injection`]) solved by Clarabel.
pub struct Mpc {
    params: MpcParams,
    layout: Layout,
    p_pattern: Pattern,
    a_pattern: Pattern,
    data: ProblemData,
    p_nz: Vec<f64>,
    a_nz: Vec<f64>,
    solver: DefaultSolver<f64>,
    prev: Option<StoredPlan>,
    warm: Option<Warm>,
    /// See [`RECENT_SETS`]: each set with the demand it was certified at (kW).
    recent: Vec<(ActiveSet, f64)>,
    /// The last step's smooth problem: storage only (every field is recomputed each step), so
    /// not part of [`MpcMemory`].
    nlp: Option<Nlp>,
}

impl std::fmt::Debug for Mpc {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Mpc")
            .field("params", &self.params)
            .finish_non_exhaustive()
    }
}

fn settings(prm: &MpcParams) -> DefaultSettings<f64> {
    let s = &prm.solver;
    DefaultSettings {
        verbose: false,
        // Presolve would drop rows and forbid the data updates.
        presolve_enable: false,
        input_sparse_dropzeros: false,
        tol_gap_abs: s.tol_gap_abs,
        tol_gap_rel: s.tol_gap_rel,
        tol_feas: s.tol_feas,
        max_iter: s.max_iter,
        equilibrate_enable: s.equilibrate,
        iterative_refinement_enable: s.iterative_refinement,
        ..DefaultSettings::default()
    }
}

fn map_status(s: SolverStatus) -> SolveStatus {
    match s {
        SolverStatus::Solved => SolveStatus::Solved,
        SolverStatus::AlmostSolved => SolveStatus::AlmostSolved,
        SolverStatus::MaxIterations => SolveStatus::MaxIterations,
        SolverStatus::MaxTime => SolveStatus::MaxTime,
        SolverStatus::PrimalInfeasible
        | SolverStatus::DualInfeasible
        | SolverStatus::AlmostPrimalInfeasible
        | SolverStatus::AlmostDualInfeasible => SolveStatus::Infeasible,
        SolverStatus::NumericalError => SolveStatus::NumericalError,
        SolverStatus::InsufficientProgress => SolveStatus::InsufficientProgress,
        SolverStatus::Unsolved | SolverStatus::CallbackTerminated => SolveStatus::Other,
    }
}

impl Mpc {
    /// Validate the parameters and build the solver once (with nominal data).
    pub fn new(params: MpcParams) -> Result<Self, ControlError> {
        params.validate()?;
        let layout = Layout::new(&params);
        let nominal = StepData {
            t: 0.0,
            p_demand_kw: 0.0,
            soc_b: 0.5 * (params.limits.soc_b_min + params.limits.soc_b_max),
            v_sc: 0.9 * params.limits.v_sc_max,
            r_s_hat: params.limits.r_s,
        };
        let mut data = ProblemData::default();
        problem::assemble(&layout, &params, &nominal, &mut data);
        let n = layout.nvar;
        let p_pattern = Pattern::new(n, n, &data.p.entries);
        let a_pattern = Pattern::new(layout.rows(), n, &data.a.entries);
        let p = p_pattern.matrix(&data.p.values);
        let a = a_pattern.matrix(&data.a.values);
        let solver =
            DefaultSolver::new(&p, &data.q, &a, &data.b, &layout.cones(), settings(&params))
                .map_err(|e| ControlError::Setup(e.to_string()))?;
        Ok(Self {
            p_nz: p.nzval,
            a_nz: a.nzval,
            params,
            layout,
            p_pattern,
            a_pattern,
            data,
            solver,
            prev: None,
            warm: None,
            recent: Vec::new(),
            nlp: None,
        })
    }

    pub fn params(&self) -> &MpcParams {
        &self.params
    }

    /// Change the iteration limit of the solver in place (tests use it to force a fallback).
    pub fn set_max_iter(&mut self, max_iter: u32) -> Result<(), ControlError> {
        self.params.solver.max_iter = max_iter;
        self.solver
            .update_settings(settings(&self.params))
            .map_err(|e| ControlError::Setup(e.to_string()))
    }

    /// Forget the stored plan and active set (e.g. after a jump in time): the next step is a
    /// cold Clarabel solve.
    pub fn reset(&mut self) {
        self.prev = None;
        self.warm = None;
        self.recent.clear();
    }

    /// What the next solve depends on besides its input: the stored plan (fallback) and the
    /// certified active set of the warm path. Restoring it with [`Mpc::restore_memory`] on an
    /// `Mpc` built from the same parameters makes the next solves identical (FMU states).
    pub fn memory(&self) -> MpcMemory {
        MpcMemory {
            prev: self
                .prev
                .as_ref()
                .map(|p| (p.t0, p.i_b, p.i_ex, p.p_sc_kw.clone())),
            warm: self.warm.as_ref().map(|w| WarmMemory {
                sigma: w.set.sigma.clone(),
                balance: w.set.balance,
                ineqs: w.set.ineqs.clone(),
                y: w.y.clone(),
            }),
            recent: self
                .recent
                .iter()
                .map(|(s, p_demand_kw)| RecentMemory {
                    sigma: s.sigma.clone(),
                    balance: s.balance,
                    ineqs: s.ineqs.clone(),
                    p_demand_kw: *p_demand_kw,
                })
                .collect(),
        }
    }

    /// Restore a [`MpcMemory`] taken from an `Mpc` with the same parameters. A memory whose
    /// sizes do not fit this problem is refused (nothing changes).
    pub fn restore_memory(&mut self, m: &MpcMemory) -> Result<(), ControlError> {
        let n = self.params.horizon;
        if let Some((_, _, _, p)) = &m.prev
            && p.len() != n
        {
            return Err(ControlError::InvalidParams(format!(
                "stored plan has {} steps, the horizon is {n}",
                p.len()
            )));
        }
        let nominal = Nlp::new(
            &self.params,
            &StepData {
                t: 0.0,
                p_demand_kw: 0.0,
                soc_b: 0.5 * (self.params.limits.soc_b_min + self.params.limits.soc_b_max),
                v_sc: 0.9 * self.params.limits.v_sc_max,
                r_s_hat: self.params.limits.r_s,
            },
        );
        let set_fits = |sigma: &[i8], ineqs: &[usize]| {
            sigma.len() == n
                && sigma.iter().all(|s| (-1..=1).contains(s))
                && ineqs.windows(2).all(|p| p[0] < p[1])
                && ineqs.iter().all(|&i| i < nominal.ineqs.len())
        };
        let warm_fits = m.warm.as_ref().is_none_or(|w| {
            set_fits(&w.sigma, &w.ineqs)
                && w.y.len() == nominal.dim
                && w.y.iter().all(|y| y.is_finite())
        });
        if !warm_fits
            || m.recent.len() > RECENT_SETS
            || m.recent
                .iter()
                .any(|r| !set_fits(&r.sigma, &r.ineqs) || !r.p_demand_kw.is_finite())
        {
            return Err(ControlError::InvalidParams(
                "stored active set does not fit the horizon".into(),
            ));
        }
        self.prev = m.prev.as_ref().map(|(t0, i_b, i_ex, p)| StoredPlan {
            t0: *t0,
            i_b: *i_b,
            i_ex: *i_ex,
            p_sc_kw: p.clone(),
        });
        self.warm = m.warm.as_ref().map(|w| Warm {
            set: ActiveSet {
                sigma: w.sigma.clone(),
                balance: w.balance,
                ineqs: w.ineqs.clone(),
            },
            y: w.y.clone(),
        });
        self.recent = m
            .recent
            .iter()
            .map(|r| {
                let set = ActiveSet {
                    sigma: r.sigma.clone(),
                    balance: r.balance,
                    ineqs: r.ineqs.clone(),
                };
                (set, r.p_demand_kw)
            })
            .collect();
        Ok(())
    }

    /// Solve one step and return the full plan with the decision (None plan on fallback).
    ///
    /// Order: (1) the warm path, if the previous step left a certified active set: a KKT solve
    /// on it (repaired up to `MAX_REPAIRS` times), accepted only if it passes the full KKT
    /// check; (2) Clarabel, then the polish of its solution on the active set it identifies;
    /// (3) the fallbacks.
    pub fn solve(
        &mut self,
        input: &ControllerInput,
    ) -> Result<(Decision, Option<Plan>), ControlError> {
        input.validate()?;
        if input.v_sc > 2.0 * self.params.limits.v_sc_max {
            return Err(ControlError::InvalidInput {
                field: "v_sc",
                value: input.v_sc,
                reason: "must be <= 2 v_sc_max",
            });
        }
        let d = StepData {
            t: input.t,
            p_demand_kw: input.p_demand_kw,
            soc_b: input.soc_b,
            v_sc: input.v_sc,
            r_s_hat: input.r_s_hat,
        };
        let cos0 = (2.0 * std::f64::consts::PI * self.params.injection.f_hz() * d.t).cos();
        let start = Instant::now();
        // This step's problem written over the previous step's storage, taken out of `self`
        // while the solve borrows it.
        let nlp = match self.nlp.take() {
            Some(mut nlp) => {
                nlp.refresh(&self.params, &d);
                nlp
            }
            None => Nlp::new(&self.params, &d),
        };
        let solved = self.solve_nlp(&nlp, &d, cos0, start);
        self.nlp = Some(nlp);
        Ok(solved)
    }

    /// [`Mpc::solve`] once the step's problem is built (`start`: when the solve began).
    fn solve_nlp(
        &mut self,
        nlp: &Nlp,
        d: &StepData,
        cos0: f64,
        start: Instant,
    ) -> (Decision, Option<Plan>) {
        let d = *d;
        let mut kkt_solves = 0;
        let cold = OnceCell::new();

        if self.params.solver.warm_active_set
            && let Some((cert, set, path)) = self.warm_solve(nlp, &d, &cold, &mut kkt_solves)
        {
            let solved = Solved {
                status: SolveStatus::Solved,
                path,
                iterations: 0,
                kkt_solves,
                polish: Polish::Certified {
                    newton_iterations: cert.newton_iterations,
                    dependent_rows: cert.dependent_rows,
                },
            };
            let us = start.elapsed().as_secs_f64() * 1e6;
            let (decision, plan) = self.accept(&d, nlp, cos0, cert.y, Some(set), solved, us);
            return (decision, Some(plan));
        }
        if self.params.solver.interior_point
            && nlp.n <= IPM_MAX_HORIZON
            && let Ok(sol) = ipm::solve(nlp, &cold.get_or_init(|| self.cold_start(nlp, &d)).y)
            && let (y, Some(set), polish) =
                polish(nlp, sol.y, &sol.slack, &sol.dual, &mut kkt_solves)
        {
            let solved = Solved {
                status: SolveStatus::Solved,
                path: SolvePath::InteriorPoint,
                iterations: sol.iterations,
                kkt_solves,
                polish,
            };
            let us = start.elapsed().as_secs_f64() * 1e6;
            let (decision, plan) = self.accept(&d, nlp, cos0, y, Some(set), solved, us);
            return (decision, Some(plan));
        }

        problem::assemble(&self.layout, &self.params, &d, &mut self.data);
        self.p_pattern.scatter(&self.data.p.values, &mut self.p_nz);
        self.a_pattern.scatter(&self.data.a.values, &mut self.a_nz);
        let updated = self
            .solver
            .update_P(&self.p_nz)
            .and_then(|()| self.solver.update_q(&self.data.q))
            .and_then(|()| self.solver.update_A(&self.a_nz))
            .and_then(|()| self.solver.update_b(&self.data.b));
        let (status, iterations) = if updated.is_ok() {
            self.solver.solve();
            let sol = &self.solver.solution;
            (map_status(sol.status), sol.iterations)
        } else {
            (SolveStatus::Other, 0)
        };
        let usable = status == SolveStatus::Solved
            || (status == SolveStatus::AlmostSolved && self.params.solver.accept_almost_solved);
        let y0 = usable.then(|| self.conic_solution(nlp)).flatten();
        let Some(y0) = y0 else {
            let us = start.elapsed().as_secs_f64() * 1e6;
            let mut decision = self.fallback(&d, cos0, status, iterations, us);
            decision.diagnostics.kkt_solves = kkt_solves;
            return (decision, None);
        };
        let (y, set, polish) = if self.params.solver.polish {
            // Clarabel's nonnegative block (rows in the order the polish reads).
            let sol = &self.solver.solution;
            let nn = self.layout.n_eq..self.layout.n_eq + self.layout.n_nonneg;
            polish(nlp, y0, &sol.s[nn.clone()], &sol.z[nn], &mut kkt_solves)
        } else {
            (y0, None, Polish::NotRun)
        };
        let solved = Solved {
            status,
            path: SolvePath::Clarabel,
            iterations,
            kkt_solves,
            polish,
        };
        let us = start.elapsed().as_secs_f64() * 1e6;
        let (decision, plan) = self.accept(&d, nlp, cos0, y, set, solved, us);
        (decision, Some(plan))
    }

    /// The active-set path: KKT solves on guessed active sets, each certified or rejected
    /// (FORMULATION.md, "Solver use"), in order: the previous step's set with its repairs; the
    /// saturated guess, if the demand calls for one; the two recently certified sets nearest in
    /// demand, once each; the previous set shifted one step in time, with its repairs; the
    /// structural guesses with their repairs. None if nothing certified. `cold` holds the cold
    /// start, computed on first use only (most steps certify the previous set) and shared with
    /// the interior point.
    fn warm_solve(
        &self,
        nlp: &Nlp,
        d: &StepData,
        cold: &OnceCell<ColdStart>,
        kkt_solves: &mut u32,
    ) -> Option<(active_set::Certified, ActiveSet, SolvePath)> {
        let mut search = Search::new(nlp, kkt_solves);
        let cold = || cold.get_or_init(|| self.cold_start(nlp, d));
        let dir = if d.p_demand_kw < 0.0 { -1 } else { 1 };
        // Beyond what the HESS can serve within the horizon: the saturated guess is tried early.
        let saturated = || {
            cold()
                .saturation
                .map(|first| ActiveSet::saturated_from(nlp, dir, first))
        };
        if let Some(warm) = &self.warm {
            let start = |set: &ActiveSet| vec![(set.clone(), warm.y.clone())];
            let mut previous = start(&warm.set);
            let found = search
                .run(&mut previous, WARM_SOLVES)
                .or_else(|| {
                    let set = saturated()?;
                    search.run(&mut vec![(set, cold().y.clone())], 1)
                })
                .or_else(|| {
                    let mut near: Vec<&(ActiveSet, f64)> = self.recent.iter().collect();
                    near.sort_by(|a, b| {
                        (a.1 - d.p_demand_kw)
                            .abs()
                            .total_cmp(&(b.1 - d.p_demand_kw).abs())
                    });
                    near.iter()
                        .filter(|(set, _)| *set != warm.set)
                        .take(RECENT_TRIES)
                        .find_map(|(set, _)| search.run(&mut start(set), 1))
                })
                .or_else(|| search.run(&mut start(&warm.set.shifted(nlp)), WARM_SOLVES));
            if let Some((cert, set)) = found {
                return Some((cert, set, SolvePath::WarmActiveSet));
            }
        }
        if nlp.n > COLD_MAX_HORIZON {
            return None;
        }
        let mut guesses = ActiveSet::guesses(nlp, d.p_demand_kw).to_vec();
        guesses.splice(0..0, saturated());
        let mut budget = COLD_SOLVES;
        let found = guesses.into_iter().find_map(|guess| {
            let before = search.solves;
            let found = search.run(&mut vec![(guess, cold().y.clone())], budget);
            budget = budget.saturating_sub(search.solves - before);
            found
        });
        found.map(|(cert, set)| (cert, set, SolvePath::ColdActiveSet))
    }

    /// The Newton start of the cold guess: the rule-based split's battery current and I_ex (the
    /// SC powers follow from the pinned mismatches), no slack. And, for a demand the battery
    /// cannot serve alone, the first step at which the SC, covering the rest at constant power,
    /// would exceed its current limit (its limit in power falls with v_SC as it discharges), if
    /// that happens within the horizon.
    fn cold_start(&self, nlp: &Nlp, d: &StepData) -> ColdStart {
        let (l, ts) = (&self.params.limits, self.params.ts);
        let cos0 = (2.0 * std::f64::consts::PI * self.params.injection.f_hz() * d.t).cos();
        let rule = fallback::rule_based(&self.params, d, cos0);
        let mut y = vec![0.0; nlp.dim];
        y[0] = rule.i_b_base;
        if let Some(j) = nlp.iex {
            y[j] = rule.i_ex_amplitude.max(1e-3);
        }
        // SC power (kW) the rest of the demand needs, against its limit at each step's voltage.
        let p_sc = d.p_demand_kw - l.v_b * rule.i_b_applied / 1000.0;
        let mut e = l.c_sc * d.v_sc * d.v_sc / 2000.0;
        let saturation = (0..nlp.n).find(|_| {
            let v = (2000.0 * e.max(0.0) / l.c_sc).sqrt();
            e -= ts * p_sc;
            p_sc > l.i_sc_max * v / 1000.0 + self.params.epsilon_kw
                || p_sc < l.i_sc_min * v / 1000.0 - self.params.epsilon_kw
        });
        ColdStart { y, saturation }
    }

    /// Clarabel's x in the smooth problem's variables; None if not finite or outside the domain.
    fn conic_solution(&self, nlp: &Nlp) -> Option<Vec<f64>> {
        let x = &self.solver.solution.x;
        if x.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let lay = &self.layout;
        let mut y = vec![0.0; nlp.dim];
        y[0] = S_IB * x[lay.ib];
        if let (Some(j), Some((ie, _))) = (nlp.iex, lay.iex) {
            y[j] = S_IEX * x[ie];
        }
        for k in 0..lay.n {
            y[nlp.p0 + k] = S_P * x[lay.p(k)];
        }
        y[nlp.s] = (S_S * x[lay.s]).max(0.0);
        nlp.in_domain(&y).then_some(y)
    }

    /// Turn a solution y into a plan and a bounded command; keep it (and its certified active
    /// set, if any) for the warm path and the shifted-plan fallback.
    #[allow(clippy::too_many_arguments)]
    fn accept(
        &mut self,
        d: &StepData,
        nlp: &Nlp,
        cos0: f64,
        y: Vec<f64>,
        set: Option<ActiveSet>,
        solved: Solved,
        solve_time_us: f64,
    ) -> (Decision, Plan) {
        let i_b = y[0];
        let i_ex = nlp.i_ex(&y);
        let p_sc: Vec<f64> = (0..nlp.n).map(|k| y[nlp.p0 + k]).collect();
        let plan = Plan::evaluate(
            &self.params,
            d.t,
            d.p_demand_kw,
            d.soc_b,
            d.v_sc,
            d.r_s_hat,
            i_b,
            i_ex,
            &p_sc,
        );
        let raw = Command {
            i_b_base: i_b,
            i_ex_amplitude: i_ex,
            i_b_applied: i_b + i_ex * cos0,
            i_sc: plan.i_sc[0],
        };
        let command = fallback::clamp(&self.params, d, cos0, raw);
        self.prev = Some(StoredPlan {
            t0: d.t,
            i_b,
            i_ex,
            p_sc_kw: p_sc,
        });
        if let Some(set) = &set {
            self.recent.retain(|(s, _)| s != set);
            self.recent.insert(0, (set.clone(), d.p_demand_kw));
            self.recent.truncate(RECENT_SETS);
        }
        self.warm = set.map(|set| Warm { set, y: y.clone() });
        let diagnostics = Diagnostics {
            status: solved.status,
            path: solved.path,
            iterations: solved.iterations,
            kkt_solves: solved.kkt_solves,
            polish: solved.polish,
            solve_time_us,
            objective: Some(plan.objective),
            slack_kw: y[nlp.s].max(0.0),
            ..step0_balance(&self.params, d, &command)
        };
        (
            Decision {
                command,
                diagnostics,
            },
            plan,
        )
    }

    fn fallback(
        &mut self,
        d: &StepData,
        cos0: f64,
        status: SolveStatus,
        iterations: u32,
        solve_time_us: f64,
    ) -> Decision {
        let shifted = self
            .prev
            .as_ref()
            .and_then(|p| fallback::shifted(&self.params, d, cos0, p));
        let (command, which) = match shifted {
            Some((c, f)) => (c, f),
            None => {
                // The stored plan cannot be shifted again once the rule-based split was used.
                self.prev = None;
                (
                    fallback::rule_based(&self.params, d, cos0),
                    super::Fallback::RuleBasedSplit,
                )
            }
        };
        Decision {
            command,
            diagnostics: Diagnostics {
                status,
                path: SolvePath::Clarabel,
                iterations,
                polish: Polish::NotRun,
                solve_time_us,
                objective: None,
                fallback: Some(which),
                ..step0_balance(&self.params, d, &command)
            },
        }
    }
}

/// Polish an interior-point solution y0 (Clarabel's or ours): KKT solves on the active sets read
/// off its complementarity (`slack`, `dual`: rows in the order of `ActiveSet::from_complementarity`)
/// at decreasing thresholds, each distinct set tried once and repaired along its certificate; the
/// first certified one wins, else y0 is returned `Rejected`.
fn polish(
    nlp: &Nlp,
    y0: Vec<f64>,
    slack: &[f64],
    dual: &[f64],
    kkt_solves: &mut u32,
) -> (Vec<f64>, Option<ActiveSet>, Polish) {
    // The mismatches at y0 give the sign of steps whose two mismatch rows are both inactive.
    let mismatch: Vec<f64> = (0..nlp.n).map(|k| nlp.mismatch(&y0, k)).collect();
    let mut search = Search::new(nlp, kkt_solves);
    for tau in POLISH_THRESHOLDS {
        let set = ActiveSet::from_complementarity(nlp.n, slack, dual, &mismatch, tau);
        if let Some((cert, set)) = search.run(&mut vec![(set, y0.clone())], 1 + MAX_REPAIRS) {
            let polish = Polish::Certified {
                newton_iterations: cert.newton_iterations,
                dependent_rows: cert.dependent_rows,
            };
            return (cert.y, Some(set), polish);
        }
    }
    let reason = search.first_reason.unwrap_or(Reject::Singular);
    (y0, None, Polish::Rejected { reason })
}

/// A depth-first search over active sets: KKT solves along the failed certificates. Each failure
/// suggests, in order of preference, the dual-side update (a multiplier of the wrong sign:
/// `active_set::next_set`), the single worst repair (add the most violated row, drop the most
/// negative multiplier, pin / release a mismatch sign), and every violated row added at once;
/// they are pushed on the stack the failed set came from, the preferred one on top (solved next,
/// from the last Newton iterate), the others for when a branch ends without a suggestion. A set
/// is solved once per search (`tried`), whichever stack it comes from. Only a certified point is
/// returned.
///
/// The polish needs the repairs too: at an optimum where a bound binds with a tiny multiplier
/// (I_ex = I_ex,max on a state outside its band, the cost flat in I_ex), Clarabel's solution at
/// tolerance 1e-8 can stop 1e-2 A inside the bound, with slack and dual of the same size, so no
/// complementarity threshold marks the row active; the certificate then names it and one repair
/// certifies the optimum (seeds 18 and 20 of the optimality tests).
struct Search<'a> {
    nlp: &'a Nlp,
    tried: Vec<ActiveSet>,
    /// KKT solves in this search.
    solves: usize,
    /// The step's count of KKT solves (diagnostics), incremented by each solve.
    total: &'a mut u32,
    /// Why the first rejected set was rejected.
    first_reason: Option<Reject>,
}

/// Sets still to solve, each with its Newton start; the top is solved next.
type Stack = Vec<(ActiveSet, Vec<f64>)>;

impl<'a> Search<'a> {
    fn new(nlp: &'a Nlp, total: &'a mut u32) -> Self {
        Self {
            nlp,
            tried: Vec::new(),
            solves: 0,
            total,
            first_reason: None,
        }
    }

    /// Solve from the top of `stack` until a set certifies or `budget` solves are spent; what is
    /// left on the stack can be resumed by a later call.
    fn run(
        &mut self,
        stack: &mut Stack,
        budget: usize,
    ) -> Option<(active_set::Certified, ActiveSet)> {
        let mut spent = 0;
        while spent < budget {
            let (set, y) = stack.pop()?;
            if self.tried.contains(&set) {
                continue;
            }
            self.tried.push(set.clone());
            self.solves += 1;
            *self.total += 1;
            spent += 1;
            match active_set::solve(self.nlp, &set, &y) {
                Ok(cert) => return Some((cert, set)),
                Err(failure) => {
                    self.first_reason.get_or_insert(failure.reason);
                    let y = failure.y.unwrap_or(y);
                    let single = failure.repair.map(|r| {
                        let mut s = set.clone();
                        s.apply(r);
                        s
                    });
                    // pushed in reverse order of preference
                    let (all, next) = (failure.all_violated.map(|s| *s), failure.next.map(|s| *s));
                    for next in [all, single, next].into_iter().flatten() {
                        if !self.tried.contains(&next) {
                            stack.push((next, y.clone()));
                        }
                    }
                }
            }
        }
        None
    }
}

/// Step-0 balance fields of the diagnostics for a command (slack_kw is the step-0 |mismatch|
/// beyond ε, overwritten by the solver's slack when solved).
fn step0_balance(prm: &MpcParams, d: &StepData, c: &Command) -> Diagnostics {
    let p_sc = d.v_sc * c.i_sc / 1000.0;
    let mismatch = d.p_demand_kw - prm.limits.v_b * c.i_b_applied / 1000.0 - p_sc;
    let unmet = if d.p_demand_kw >= 0.0 {
        mismatch.max(0.0)
    } else {
        (-mismatch).max(0.0)
    };
    Diagnostics {
        status: SolveStatus::Other,
        path: SolvePath::Clarabel,
        iterations: 0,
        kkt_solves: 0,
        polish: Polish::NotRun,
        solve_time_us: 0.0,
        objective: None,
        slack_kw: (mismatch.abs() - prm.epsilon_kw).max(0.0),
        unmet_demand_kw: unmet,
        power_mismatch_kw: mismatch,
        fallback: None,
    }
}

impl Controller for Mpc {
    fn sample_time(&self) -> f64 {
        self.params.ts
    }

    fn step(&mut self, input: &ControllerInput) -> Result<Decision, ControlError> {
        self.solve(input).map(|(decision, _)| decision)
    }
}

#[cfg(test)]
#[path = "../../../tests/src/seed.rs"]
mod seed;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::ControllerInput;

    /// Uniform draws from the plant's seeded generator (a dev-dependency), for test cases.
    struct Rng(hess_plant::physics::NoiseRng);
    impl Rng {
        fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
            lo + (hi - lo) * (self.0.next_u64() >> 11) as f64 / (1u64 << 53) as f64
        }
        fn below(&mut self, n: usize) -> usize {
            (self.0.next_u64() % n as u64) as usize
        }
    }

    /// The certificate never accepts a point that is not the optimum: on random instances, the
    /// optimal active set (from a cold solve + polish) perturbed by one to three random changes,
    /// and fully random sets, are either rejected or certified at the cold optimum. A third of
    /// the instances have SoC_b or v_SC outside its band, where active sets are often
    /// degenerate (dependent rows dropped before the Newton solve).
    #[test]
    fn a_certified_point_is_the_optimum_whatever_the_active_set() {
        let seed = seed::test_seed(
            "a_certified_point_is_the_optimum_whatever_the_active_set",
            7,
        );
        let mut rng = Rng(hess_plant::physics::NoiseRng::new(seed));
        let (mut certified_other, mut tried, mut degenerate) = (0, 0, 0);
        for prm in [
            MpcParams::mpc_minus(),
            MpcParams::mpc_plus_0p5hz(),
            MpcParams::mpc_plus_0p05hz(),
        ] {
            let mut mpc = Mpc::new(prm.clone()).expect("controller");
            for i in 0..90 {
                let mut inp = ControllerInput {
                    t: rng.uniform(0.0, 2000.0),
                    p_demand_kw: rng.uniform(-120.0, 180.0),
                    soc_b: rng.uniform(0.2, 0.9),
                    v_sc: rng.uniform(300.0, 620.0),
                    r_s_hat: rng.uniform(0.02, 0.1),
                };
                if i >= 60 {
                    // one state outside its band (the other drawn inside as above)
                    match rng.below(4) {
                        0 => inp.soc_b = rng.uniform(0.1, 0.2),
                        1 => inp.soc_b = rng.uniform(0.9, 0.97),
                        2 => inp.v_sc = rng.uniform(0.3, 0.5) * prm.limits.v_sc_max,
                        _ => inp.v_sc = rng.uniform(0.99, 1.0) * prm.limits.v_sc_max,
                    }
                }
                mpc.reset();
                let (dec, plan) = mpc.solve(&inp).expect("valid input");
                let Polish::Certified { dependent_rows, .. } = dec.diagnostics.polish else {
                    panic!("{inp:?}: polish {:?}", dec.diagnostics.polish);
                };
                degenerate += usize::from(dependent_rows > 0);
                let plan = plan.expect("plan");
                let best = mpc.warm.clone().expect("certified set").set;
                let d = StepData {
                    t: inp.t,
                    p_demand_kw: inp.p_demand_kw,
                    soc_b: inp.soc_b,
                    v_sc: inp.v_sc,
                    r_s_hat: inp.r_s_hat,
                };
                let nlp = Nlp::new(&prm, &d);
                let n_ineq = nlp.ineqs.len();
                for trial in 0..30 {
                    let mut set = best.clone();
                    if trial < 20 {
                        for _ in 0..=rng.below(3) {
                            match rng.below(4) {
                                0 => set.sigma[rng.below(nlp.n)] = rng.below(3) as i8 - 1,
                                1 => set.balance = !set.balance,
                                2 => set.apply(active_set::Repair::Add(rng.below(n_ineq))),
                                _ if !set.ineqs.is_empty() => {
                                    let i = set.ineqs[rng.below(set.ineqs.len())];
                                    set.apply(active_set::Repair::Drop(i));
                                }
                                _ => {}
                            }
                        }
                    } else {
                        set.sigma = (0..nlp.n).map(|_| rng.below(3) as i8 - 1).collect();
                        set.balance = rng.below(2) == 0;
                        set.ineqs = vec![0];
                        set.apply(active_set::Repair::Add(rng.below(n_ineq)));
                    }
                    let mut y0 = vec![0.0; nlp.dim];
                    y0[0] = rng.uniform(-100.0, 100.0);
                    if let Some(j) = nlp.iex {
                        y0[j] = 7.5;
                    }
                    tried += 1;
                    if let Ok(cert) = active_set::solve(&nlp, &set, &y0) {
                        let (i_b, p0) = (cert.y[0], cert.y[nlp.p0]);
                        assert!(
                            (i_b - plan.i_b).abs() <= 1e-5 && (p0 - plan.p_sc_kw[0]).abs() <= 1e-5,
                            "{inp:?}: set {set:?} certified i_b {i_b}, p_0 {p0}; optimum {} {}",
                            plan.i_b,
                            plan.p_sc_kw[0]
                        );
                        certified_other += usize::from(set != best);
                    }
                }
            }
        }
        // Some perturbed sets are still optimal (a weakly active row added or dropped): they
        // must land on the same point, which is what was checked above.
        println!(
            "{tried} sets tried, {certified_other} other than the optimal one certified; \
             {degenerate} optimal sets degenerate"
        );
        assert!(tried >= 5000);
    }
}
