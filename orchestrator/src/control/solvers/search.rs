//! The active-set path of the MPC (FORMULATION.md, "Solver use"): which active sets are tried
//! in which order and with what budget, what it remembers between steps ([`SetMemory`]), where
//! its cold guesses start ([`cold_start`]), and the search along failed certificates
//! ([`Search`]) that the polish of our interior point's and Clarabel's answers shares.

use std::cell::OnceCell;

use super::active_set::{self, ActiveSet};
use super::ipm;
use crate::control::params::MpcParams;
use crate::control::problem::smooth::Nlp;
use crate::control::problem::{self, StepData, feasible};
use crate::control::{Reject, SolvePath};

/// KKT solves the active-set path spends on the previous step's set with its repairs. 8, not 4:
/// in a real closed loop (the `hess reproduce` arms' recorded inputs replayed,
/// `examples/mpc_replay.rs`) the optimum often moved one or two releases further than 4 solves
/// reach (in regeneration a run of short steps mid-horizon grows by one release per solve), and
/// the step then paid the cold guesses and our interior point (13–18 solves, ≈ 200 µs). Steps
/// with 10 or more KKT solves in the MPC+ 0.05 Hz / MPC+ 0.5 Hz / MPC− arms: 13 / 9 / 5 → 1 / 4 /
/// 0; interior-point steps in the bench's loop (Manhattan), N = 10: 3 / 10 / 1 → 0 / 5 / 0, N =
/// 100: 125 / 52 / 232 → 81 / 14 / 77. 6 did as well at N = 10 and less at N ≥ 20; 12 no better.
const WARM_SOLVES: usize = 8;
/// KKT solves on the previous step's set shifted one step in time, with its repairs (6: the same
/// steps certified, more solves spent).
const SHIFTED_SOLVES: usize = 4;
/// Then the structural guesses ([`ActiveSet::guesses`]) with their repairs, in all, before the path
/// hands over to our interior point (N ≤ 100) or Clarabel: 12, not 24, since our interior point
/// replaced Clarabel behind the guesses (`benches/mpc.rs`, 400 cold instances per preset at N = 10,
/// one run each): median 19 / 89 / 46 µs → 20 / 95 / 44 µs (MPC− / MPC+ 0.5 Hz / MPC+ 0.05 Hz), p99
/// 579 / 681 / 854 → 345 / 494 / 591 µs. Then fewer as the interior point got faster and each guess
/// had its own share (`GUESS_SOLVES`; callgrind instructions per instance, `mpc_profile --cold`):
/// the largest 4.26 / 4.62 / 4.70 M (12) → 3.39 / 3.98 / 4.04 M (10, shares 4/3/3) → 2.98 / 3.64 /
/// 3.57 M (8, 4/2/2) → 2.21 / 2.83 / 2.86 M (6, 3/2/1, the saturated guess 4; from 2.75 / 3.28 /
/// 3.30 M at 8), all 400 together +11 / +2 / +16 % for the last step (more instances reach the
/// interior point), the medians the same or lower: the worst case is what sizes a real-time
/// controller. Below 6 the MPC+ medians become interior-point solves (5 solves as 3/1/1: 0.43 →
/// 1.82 M instructions).
const COLD_SOLVES: usize = 6;
/// Of these, each structural guess ([`ActiveSet::guesses`], in order) may spend at most so many
/// with its repairs: a search that follows one guess's certificates deep rarely ends well, and
/// the next guesses then had nothing left. On the bench's 400 cold instances per preset (N = 10)
/// the interior point was needed on 77 / 193 / 130 with 10 solves shared (and no second guess),
/// on 23 / 123 / 89 with 10 as 4/3/3 (3/3/2, 4/4/2, 4/4/1, 6/4: 26–34 / 124–148 / 88–135), on
/// 27 / 154 / 110 with 8 as 4/2/2, on 41 / 174 / 153 with 6 as 3/2/1 (2/2/2: 89 / 274 / 274,
/// the first guess's third solve certifies many).
const GUESS_SOLVES: [usize; 4] = [3, 2, 1, COLD_SOLVES];
/// The share of the saturated guess, tried first when the demand calls for one: its repairs
/// wander on the states outside the SC band (the band then pins the SC energy at its start, and
/// the certificates add one SC energy row after another). 4 of 6 against 6 of 6 (bench, N = 10):
/// the largest instance 2.42 / 3.04 / 2.93 → 2.21 / 2.83 / 2.86 M instructions, 3 no better.
const SATURATED_SOLVES: usize = 4;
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
/// Active-set thresholds of the polish (slack < tau · dual), tried in turn on a converged point.
const POLISH_THRESHOLDS: [f64; 4] = [1e-2, 1.0, 1e-4, 1e-6];
/// Active-set repairs of each polish set.
const MAX_REPAIRS: usize = 3;
/// Repairs of a set read off an iterate before convergence ([`Polisher::early`]).
const EARLY_REPAIRS: usize = 1;
/// KKT solves the polish may spend, once every threshold's set failed, on the repairs the
/// attempts left unexplored ([`Polisher::converged`]): a solve costs ≈ 0.1 M instructions at
/// N = 10, Clarabel + its polish, the alternative, ≈ 5–10 M.
const RESUMED_SOLVES: usize = 8;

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

/// Where the cold guesses and the interior point start ([`cold_start`]).
pub struct ColdStart {
    /// The Newton / interior-point start.
    pub y: Vec<f64>,
    /// The first step at which the SC would reach its current limit serving what the battery
    /// cannot, if within the horizon.
    pub saturation: Option<usize>,
}

/// The last certified solution: its active set is the first guess of the next step.
#[derive(Debug, Clone)]
struct Warm {
    set: ActiveSet,
    y: Vec<f64>,
}

/// What the active-set path keeps between steps: the last certified set (tried first) and the
/// recently certified ones with their demands (kW). Part of [`MpcMemory`](crate::control::MpcMemory).
#[derive(Debug, Clone, Default)]
pub struct SetMemory {
    warm: Option<Warm>,
    /// See [`RECENT_SETS`]: each set with the demand it was certified at (kW).
    recent: Vec<(ActiveSet, f64)>,
}

impl SetMemory {
    /// Keep this step's outcome: its certified set (None: the next step starts cold) and point.
    pub fn remember(&mut self, set: Option<ActiveSet>, y: &[f64], p_demand_kw: f64) {
        if let Some(set) = &set {
            self.recent.retain(|(s, _)| s != set);
            self.recent.insert(0, (set.clone(), p_demand_kw));
            self.recent.truncate(RECENT_SETS);
        }
        self.warm = set.map(|set| Warm { set, y: y.to_vec() });
    }

    /// The last certified set, if the last step certified one.
    #[cfg(test)]
    pub fn warm_set(&self) -> Option<&ActiveSet> {
        self.warm.as_ref().map(|w| &w.set)
    }

    /// In plain data (FMU states).
    pub fn to_memory(&self) -> (Option<WarmMemory>, Vec<RecentMemory>) {
        let warm = self.warm.as_ref().map(|w| WarmMemory {
            sigma: w.set.sigma.clone(),
            balance: w.set.balance,
            ineqs: w.set.ineqs.clone(),
            y: w.y.clone(),
        });
        let recent = self
            .recent
            .iter()
            .map(|(s, p_demand_kw)| RecentMemory {
                sigma: s.sigma.clone(),
                balance: s.balance,
                ineqs: s.ineqs.clone(),
                p_demand_kw: *p_demand_kw,
            })
            .collect();
        (warm, recent)
    }

    /// From plain data, if every set fits `nominal`'s problem (the horizon, the row count, signs
    /// in −1..1, rows sorted, finite values).
    pub fn from_memory(
        warm: Option<&WarmMemory>,
        recent: &[RecentMemory],
        nominal: &Nlp,
    ) -> Option<Self> {
        let set_fits = |sigma: &[i8], ineqs: &[usize]| {
            sigma.len() == nominal.n
                && sigma.iter().all(|s| (-1..=1).contains(s))
                && ineqs.windows(2).all(|p| p[0] < p[1])
                && ineqs.iter().all(|&i| i < nominal.ineqs.len())
        };
        let warm_fits = warm.is_none_or(|w| {
            set_fits(&w.sigma, &w.ineqs)
                && w.y.len() == nominal.dim
                && w.y.iter().all(|y| y.is_finite())
        });
        let recent_fit = recent.len() <= RECENT_SETS
            && recent
                .iter()
                .all(|r| set_fits(&r.sigma, &r.ineqs) && r.p_demand_kw.is_finite());
        if !(warm_fits && recent_fit) {
            return None;
        }
        let set = |sigma: &[i8], balance: bool, ineqs: &[usize]| ActiveSet {
            sigma: sigma.to_vec(),
            balance,
            ineqs: ineqs.to_vec(),
        };
        Some(Self {
            warm: warm.map(|w| Warm {
                set: set(&w.sigma, w.balance, &w.ineqs),
                y: w.y.clone(),
            }),
            recent: recent
                .iter()
                .map(|r| (set(&r.sigma, r.balance, &r.ineqs), r.p_demand_kw))
                .collect(),
        })
    }

    /// The active-set path: KKT solves on guessed active sets, each certified or rejected
    /// (FORMULATION.md, "Solver use"), in order: the previous step's set with its repairs; the
    /// saturated guess, if the demand calls for one; the two recently certified sets nearest in
    /// demand, once each; the previous set shifted one step in time, with its repairs; the
    /// structural guesses with their repairs. None if nothing certified. `cold` holds the cold
    /// start, computed on first use only (most steps certify the previous set) and shared with
    /// the interior point.
    pub fn solve(
        &self,
        params: &MpcParams,
        nlp: &Nlp,
        d: &StepData,
        cold: &OnceCell<ColdStart>,
        kkt_solves: &mut u32,
    ) -> Option<(active_set::Certified, ActiveSet, SolvePath)> {
        let mut search = Search::new(nlp, kkt_solves);
        let cold = || cold.get_or_init(|| cold_start(params, nlp, d));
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
                .or_else(|| search.run(&mut start(&warm.set.shifted(nlp)), SHIFTED_SOLVES));
            if let Some((cert, set)) = found {
                return Some((cert, set, SolvePath::WarmActiveSet));
            }
        }
        if nlp.n > COLD_MAX_HORIZON {
            return None;
        }
        let mut guesses = ActiveSet::guesses(nlp, d.p_demand_kw).to_vec();
        guesses.splice(0..0, saturated());
        // Each guess may spend its share of what is left.
        let caps = std::iter::repeat_n(SATURATED_SOLVES, guesses.len() - GUESS_SOLVES.len());
        let mut budget = COLD_SOLVES;
        let found = guesses
            .into_iter()
            .zip(caps.chain(GUESS_SOLVES))
            .find_map(|(guess, cap)| {
                search.run_sharing(&mut vec![(guess, cold().y.clone())], &mut budget, cap)
            });
        found.map(|(cert, set)| (cert, set, SolvePath::ColdActiveSet))
    }
}

/// The Newton start of the cold guess: the rule-based split's battery current and I_ex (the
/// SC powers follow from the pinned mismatches), no slack. And, for a demand the battery
/// cannot serve alone, the first step at which the SC, covering the rest at constant power,
/// would exceed its current limit (its limit in power falls with v_SC as it discharges), if
/// that happens within the horizon and the SC is not at its band's edge in that direction (the
/// saturated guess's repairs then wandered, adding one SC energy row after another: the largest
/// cold instance of the bench, N = 10, 1.65 / 2.08 / 2.17 → 1.50 / 2.02 / 2.07 M instructions).
pub fn cold_start(params: &MpcParams, nlp: &Nlp, d: &StepData) -> ColdStart {
    let (l, ts) = (&params.limits, params.ts);
    let cos0 = (2.0 * std::f64::consts::PI * params.injection.f_hz() * d.t).cos();
    let rule = feasible::rule_based(params, d, cos0);
    let mut y = vec![0.0; nlp.dim];
    y[0] = rule.i_b_base;
    if let Some(j) = nlp.iex {
        y[j] = rule.i_ex_amplitude.max(1e-3);
    }
    // SC power (kW) the rest of the demand needs, against its limit at each step's voltage.
    let p_sc = d.p_demand_kw - l.v_b * rule.i_b_applied / 1000.0;
    let mut e = l.c_sc * d.v_sc * d.v_sc / 2000.0;
    // An SC at (or beyond) the band's edge in the demand's direction cannot serve it at all
    // (the band, relaxed to its voltage, pins its energy there): no saturated guess.
    let (v_lo, v_hi) = problem::sc_voltage_bounds(params, d.v_sc);
    let blocked = if p_sc > 0.0 {
        d.v_sc <= v_lo
    } else {
        d.v_sc >= v_hi
    };
    let saturation = if blocked {
        None
    } else {
        (0..nlp.n).find(|_| {
            let v = (2000.0 * e.max(0.0) / l.c_sc).sqrt();
            e -= ts * p_sc;
            p_sc > l.i_sc_max * v / 1000.0 + params.epsilon_kw
                || p_sc < l.i_sc_min * v / 1000.0 - params.epsilon_kw
        })
    };
    ColdStart { y, saturation }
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
pub struct Search<'a> {
    nlp: &'a Nlp,
    tried: Vec<ActiveSet>,
    /// KKT solves in this search.
    solves: usize,
    /// The step's count of KKT solves (diagnostics), incremented by each solve.
    total: &'a mut u32,
    /// Why the first rejected set was rejected.
    pub first_reason: Option<Reject>,
    /// The KKT solves' buffers, shared by the search's solves.
    ws: active_set::Workspace,
}

/// Sets still to solve, each with its Newton start; the top is solved next.
pub type Stack = Vec<(ActiveSet, Vec<f64>)>;

impl<'a> Search<'a> {
    pub fn new(nlp: &'a Nlp, total: &'a mut u32) -> Self {
        Self {
            nlp,
            tried: Vec::new(),
            solves: 0,
            total,
            first_reason: None,
            ws: active_set::Workspace::default(),
        }
    }

    /// [`Search::run`] with at most `cap` of the solves left in `budget`, deducting those spent.
    fn run_sharing(
        &mut self,
        stack: &mut Stack,
        budget: &mut usize,
        cap: usize,
    ) -> Option<(active_set::Certified, ActiveSet)> {
        let before = self.solves;
        let found = self.run(stack, (*budget).min(cap));
        *budget = budget.saturating_sub(self.solves - before);
        found
    }

    /// Solve from the top of `stack` until a set certifies or `budget` solves are spent; what is
    /// left on the stack can be resumed by a later call.
    pub fn run(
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
            match active_set::solve_in(self.nlp, &set, &y, &mut self.ws) {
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

/// The polish of interior points, ours or Clarabel's: KKT solves on the active sets read off
/// their complementarity, each distinct set tried once and repaired along its certificate (one
/// [`Search`], so a set tried on an iterate is not tried again at convergence).
pub struct Polisher<'a> {
    search: Search<'a>,
    /// The set read off the previous iterate offered to [`Polisher::early`].
    last: Option<ActiveSet>,
    /// What each attempt left unexplored (its repairs beyond its budget), oldest first: resumed
    /// by [`Polisher::converged`] once every threshold's set has had its repairs.
    unexplored: Vec<Stack>,
}

impl<'a> Polisher<'a> {
    pub fn new(nlp: &'a Nlp, kkt_solves: &'a mut u32) -> Self {
        Self {
            search: Search::new(nlp, kkt_solves),
            last: None,
            unexplored: Vec::new(),
        }
    }

    /// An iterate of our interior point ([`ipm::solve`]'s `accept`): polished as converged or
    /// as early as it says.
    pub fn offer(&mut self, it: &ipm::Iterate) -> Option<(active_set::Certified, ActiveSet)> {
        if it.converged {
            self.converged(it.y, it.slack, it.dual)
        } else {
            self.early(it.y, it.slack, it.dual)
        }
    }

    /// An iterate before convergence: its set (at the first threshold) is solved once it reads
    /// the same on two iterates in a row, a sign that the interior point has settled on it.
    pub fn early(
        &mut self,
        y: &[f64],
        slack: &[f64],
        dual: &[f64],
    ) -> Option<(active_set::Certified, ActiveSet)> {
        let set = self.read(y, slack, dual, POLISH_THRESHOLDS[0]);
        let settled = self.last.as_ref() == Some(&set);
        self.last = Some(set.clone());
        if !settled {
            return None;
        }
        self.attempt(set, y, 1 + EARLY_REPAIRS)
    }

    /// A converged point: the sets at decreasing thresholds in turn; the first certified wins.
    pub fn converged(
        &mut self,
        y: &[f64],
        slack: &[f64],
        dual: &[f64],
    ) -> Option<(active_set::Certified, ActiveSet)> {
        let mismatch = self.mismatches(y);
        let nlp = self.search.nlp;
        let found = POLISH_THRESHOLDS.iter().find_map(|&tau| {
            let set = ActiveSet::from_complementarity(nlp.n, slack, dual, &mismatch, tau);
            self.attempt(set, y, 1 + MAX_REPAIRS)
        });
        if found.is_some() {
            return found;
        }
        // The repairs the attempts had no budget for: the same set can be reached from several
        // thresholds' sets (and from an early attempt's) and is solved once, on the first path
        // that reaches it, so a set a few repairs deep along a later path was cut off.
        let mut budget = RESUMED_SOLVES;
        let unexplored = std::mem::take(&mut self.unexplored);
        unexplored.into_iter().find_map(|mut stack| {
            self.search
                .run_sharing(&mut stack, &mut budget, RESUMED_SOLVES)
        })
    }

    /// Solve `set` from `y` with its repairs, at most `budget` solves; keep what is left.
    fn attempt(
        &mut self,
        set: ActiveSet,
        y: &[f64],
        budget: usize,
    ) -> Option<(active_set::Certified, ActiveSet)> {
        let mut stack = vec![(set, y.to_vec())];
        let found = self.search.run(&mut stack, budget);
        if found.is_none() && !stack.is_empty() {
            self.unexplored.push(stack);
        }
        found
    }

    /// Why the first set tried was rejected (if none was tried: singular).
    pub fn reason(&self) -> Reject {
        self.search.first_reason.unwrap_or(Reject::Singular)
    }

    fn read(&self, y: &[f64], slack: &[f64], dual: &[f64], tau: f64) -> ActiveSet {
        let mismatch = self.mismatches(y);
        ActiveSet::from_complementarity(self.search.nlp.n, slack, dual, &mismatch, tau)
    }

    /// The mismatches give the sign of steps whose two mismatch rows are both inactive.
    fn mismatches(&self, y: &[f64]) -> Vec<f64> {
        let nlp = self.search.nlp;
        (0..nlp.n).map(|k| nlp.mismatch(y, k)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::params::Injection;

    /// Our interior point from the cold start, its iterates polished as in `Mpc::solve`: the
    /// certified point and set, and the KKT solves spent.
    fn interior_point_polished(
        params: &MpcParams,
        d: &StepData,
    ) -> (
        Result<(active_set::Certified, ActiveSet), ipm::Failure>,
        u32,
    ) {
        let nlp = Nlp::new(params, d);
        let y0 = cold_start(params, &nlp, d).y;
        let mut kkt_solves = 0;
        let mut polisher = Polisher::new(&nlp, &mut kkt_solves);
        let solved = ipm::solve(&nlp, &y0, |it| polisher.offer(it)).map(|(found, _)| found);
        drop(polisher);
        (solved, kkt_solves)
    }

    /// The three steps of the loop at N = 100 (MPC−, Manhattan: t = 10, 92, 631 s, demands near
    /// zero) whose interior-point answers the polish could not certify, so they went on to
    /// Clarabel (8–13 ms each): the interior point's mismatch signs put the step from which the
    /// demand is met exactly (m_k = 0) 5–8 steps too late, and pinning one wrong-signed step
    /// per repair walked that back one solve at a time until the budget was gone. Pinning the
    /// run of wrong-signed steps at once ([`Repair::Pin`]) certifies each.
    #[test]
    fn the_polish_pins_a_run_of_wrong_signed_steps_at_once() {
        let mut params = MpcParams::mpc_minus();
        params.horizon = 100;
        for (t, p_demand_kw, soc_b, v_sc) in [
            (10.0, 0.2685611299041711, 0.6, 562.5),
            (
                92.0,
                -1.0730839904329992,
                0.5984948527484782,
                562.4719006401843,
            ),
            (
                631.0,
                -1.0730839904329992,
                0.5896750569518706,
                562.379948297547,
            ),
        ] {
            let d = StepData {
                t,
                p_demand_kw,
                soc_b,
                v_sc,
                r_s_hat: 0.064,
            };
            let (solved, kkt_solves) = interior_point_polished(&params, &d);
            let (cert, set) = solved.unwrap_or_else(|e| panic!("t = {t} s: {e:?}"));
            let exact = set.sigma.iter().filter(|&&s| s == 0).count();
            println!("t = {t} s: {kkt_solves} KKT solves, m_k = 0 on {exact} of 100 steps");
            assert!(cert.y.iter().all(|v| v.is_finite()));
        }
    }

    /// The one step of `hess reproduce` (arm `mpc-minus-0.2s`, t = 10 s, the first demand after
    /// standstill) whose interior-point answer the polish could not certify, so it went on to
    /// Clarabel: the certified set is 5 repairs deep along the path from the first threshold's
    /// set, and an early attempt had already claimed a set on that path. Resuming what the
    /// attempts left unexplored certifies it.
    #[test]
    fn the_polish_resumes_the_repairs_its_attempts_left_unexplored() {
        let mut params = MpcParams::mpc_plus_0p5hz();
        params.injection = Injection::None;
        for r_s_hat in [0.064, 0.025] {
            let d = StepData {
                t: 10.0,
                p_demand_kw: 0.27,
                soc_b: 0.8,
                v_sc: 562.5,
                r_s_hat,
            };
            let (solved, kkt_solves) = interior_point_polished(&params, &d);
            let (cert, set) = solved.unwrap_or_else(|e| panic!("R_s = {r_s_hat}: {e:?}"));
            println!("R_s = {r_s_hat}: {kkt_solves} KKT solves, certified {set:?}");
            assert!(cert.y.iter().all(|v| v.is_finite()));
        }
    }
}
