//! The controller: the warm active set, else our interior point, else Clarabel (built once) +
//! polish, else a fallback; it keeps what the next step's solve starts from.

use std::cell::OnceCell;
use std::time::Instant;

use super::fallback::{self, StoredPlan};
use crate::control::params::MpcParams;
use crate::control::problem::StepData;
use crate::control::problem::feasible;
use crate::control::problem::plan::Plan;
use crate::control::problem::smooth::Nlp;
use crate::control::solvers::active_set::{self, ActiveSet};
use crate::control::solvers::clarabel::Clarabel;
use crate::control::solvers::ipm;
use crate::control::solvers::search::{Polisher, RecentMemory, SetMemory, WarmMemory, cold_start};
use crate::control::{
    Command, ControlError, Controller, ControllerInput, Decision, Diagnostics, Fallback, Polish,
    SolvePath, SolveStatus,
};

/// Our interior-point method runs up to this horizon (the largest the bench measures; its
/// Newton matrix is dense, of order N + 3, its rows O(N) each: `solvers/ipm.rs`). Cold median on the
/// bench's instances, ours / Clarabel, each + polish (`benches/mpc.rs`, one run, this VM):
/// 557–928 / 1863–3127 µs at N = 50, 2384–3470 / 4321–6740 µs at N = 100. (It was 20 while the
/// Newton matrix was of order 2N + 3 with O(N³) assembly: 4.0–4.7 against 2.0–2.2 ms at N = 50.)
const IPM_MAX_HORIZON: usize = 100;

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
    /// Clarabel on the conic statement, built once.
    clarabel: Clarabel,
    prev: Option<StoredPlan>,
    /// The active-set path's memory (certified sets).
    sets: SetMemory,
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

impl Mpc {
    /// Validate the parameters and build the solver once (with nominal data).
    pub fn new(params: MpcParams) -> Result<Self, ControlError> {
        params.validate()?;
        Ok(Self {
            clarabel: Clarabel::new(&params)?,
            params,
            prev: None,
            sets: SetMemory::default(),
            nlp: None,
        })
    }

    pub fn params(&self) -> &MpcParams {
        &self.params
    }

    /// Change the iteration limit of the solver in place (tests use it to force a fallback).
    pub fn set_max_iter(&mut self, max_iter: u32) -> Result<(), ControlError> {
        self.params.solver.max_iter = max_iter;
        self.clarabel.update_settings(&self.params)
    }

    /// Forget the stored plan and active set (e.g. after a jump in time): the next step is a
    /// cold Clarabel solve.
    pub fn reset(&mut self) {
        self.prev = None;
        self.sets = SetMemory::default();
    }

    /// What the next solve depends on besides its input: the stored plan (fallback) and the
    /// certified active set of the warm path. Restoring it with [`Mpc::restore_memory`] on an
    /// `Mpc` built from the same parameters makes the next solves identical (FMU states).
    pub fn memory(&self) -> MpcMemory {
        let (warm, recent) = self.sets.to_memory();
        MpcMemory {
            prev: self
                .prev
                .as_ref()
                .map(|p| (p.t0, p.i_b, p.i_ex, p.p_sc_kw.clone())),
            warm,
            recent,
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
        let nominal = Nlp::new(&self.params, &StepData::nominal(&self.params));
        let sets =
            SetMemory::from_memory(m.warm.as_ref(), &m.recent, &nominal).ok_or_else(|| {
                ControlError::InvalidParams("stored active set does not fit the horizon".into())
            })?;
        self.prev = m.prev.as_ref().map(|(t0, i_b, i_ex, p)| StoredPlan {
            t0: *t0,
            i_b: *i_b,
            i_ex: *i_ex,
            p_sc_kw: p.clone(),
        });
        self.sets = sets;
        Ok(())
    }

    /// Solve one step and return the full plan with the decision (None plan on fallback).
    ///
    /// Order: (1) the warm path, if the previous step left a certified active set: a KKT solve
    /// on it (and its repairs, `solvers/search.rs`), accepted only if it passes the full KKT
    /// check; (2) our interior point (N ≤ 100), its iterates polished; (3) Clarabel, then the
    /// polish of its solution on the active set it identifies; (4) the fallbacks.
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
        let solved = self.solve_nlp(&nlp, d, cos0, start);
        self.nlp = Some(nlp);
        Ok(solved)
    }

    /// [`Mpc::solve`] once the step's problem is built (`start`: when the solve began).
    fn solve_nlp(
        &mut self,
        nlp: &Nlp,
        d: StepData,
        cos0: f64,
        start: Instant,
    ) -> (Decision, Option<Plan>) {
        let mut kkt_solves = 0;
        let cold = OnceCell::new();

        if self.params.solver.warm_active_set
            && let Some((cert, set, path)) =
                self.sets
                    .solve(&self.params, nlp, &d, &cold, &mut kkt_solves)
        {
            let solved = Solved {
                status: SolveStatus::Solved,
                path,
                iterations: 0,
                kkt_solves,
                polish: certified(&cert),
            };
            let us = start.elapsed().as_secs_f64() * 1e6;
            let (decision, plan) = self.accept(&d, nlp, cos0, cert.y, Some(set), solved, us);
            return (decision, Some(plan));
        }
        if self.params.solver.interior_point && nlp.n <= IPM_MAX_HORIZON {
            let y_start = &cold.get_or_init(|| cold_start(&self.params, nlp, &d)).y;
            let mut polisher = Polisher::new(nlp, &mut kkt_solves);
            let solved = ipm::solve(nlp, y_start, |it| polisher.offer(it));
            if let Ok(((cert, set), iterations)) = solved {
                let solved = Solved {
                    status: SolveStatus::Solved,
                    path: SolvePath::InteriorPoint,
                    iterations,
                    kkt_solves,
                    polish: certified(&cert),
                };
                let us = start.elapsed().as_secs_f64() * 1e6;
                let (decision, plan) = self.accept(&d, nlp, cos0, cert.y, Some(set), solved, us);
                return (decision, Some(plan));
            }
        }

        let (status, iterations) = self.clarabel.solve(&self.params, &d);
        let usable = status == SolveStatus::Solved
            || (status == SolveStatus::AlmostSolved && self.params.solver.accept_almost_solved);
        let y0 = usable.then(|| self.clarabel.solution(nlp)).flatten();
        let Some(y0) = y0 else {
            let us = start.elapsed().as_secs_f64() * 1e6;
            let mut decision = self.fallback(&d, cos0, status, iterations, us);
            decision.diagnostics.kkt_solves = kkt_solves;
            return (decision, None);
        };
        let (y, set, polish) = if self.params.solver.polish {
            let (slack, dual) = self.clarabel.nonnegative_block();
            let mut polisher = Polisher::new(nlp, &mut kkt_solves);
            match polisher.converged(&y0, slack, dual) {
                Some((cert, set)) => {
                    let polish = certified(&cert);
                    (cert.y, Some(set), polish)
                }
                None => {
                    let reason = polisher.reason();
                    (y0, None, Polish::Rejected { reason })
                }
            }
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
        let command = feasible::clamp(&self.params, d, cos0, raw);
        self.prev = Some(StoredPlan {
            t0: d.t,
            i_b,
            i_ex,
            p_sc_kw: p_sc,
        });
        self.sets.remember(set, &y, d.p_demand_kw);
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
                    feasible::rule_based(&self.params, d, cos0),
                    Fallback::RuleBasedSplit,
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

/// The diagnostics of a certified polish.
fn certified(cert: &active_set::Certified) -> Polish {
    Polish::Certified {
        newton_iterations: cert.newton_iterations,
        dependent_rows: cert.dependent_rows,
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
mod tests {
    use super::*;
    use crate::control::ControllerInput;
    use crate::control::solvers::active_set;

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
        let seed = crate::test_seed::test_seed(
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
                let best = mpc.sets.warm_set().expect("certified set").clone();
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
