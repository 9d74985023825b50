//! KKT solve of the smooth problem (`problem/smooth.rs`) on a fixed active set, and its certificate.
//!
//! Given a guess of which constraints hold with equality, Newton's method on the KKT system
//! `[∇²L Jᵀ; J 0] [Δy; λ] = [−∇J; −c]` converges in a few steps; the point is then checked against
//! *all* the KKT conditions of the full problem (primal feasibility of every constraint, signs of
//! the multipliers, the subgradient of the L1 balance). The problem is convex (FORMULATION.md), so
//! a point that passes is the global optimum, whatever produced the guess. Linearly dependent
//! active rows (a state outside its band: all N SoC_b rows on i_b = 0) are dropped when the KKT
//! matrix is singular; their multipliers are then 0. Two producers:
//! - the polish: the active set read off Clarabel's solution (complementarity, `slack < τ·dual`),
//!   which turns an interior-point answer (≈1e-4 A from the optimum: the cost is flat in i_b)
//!   into the exact vertex of the active set;
//! - the warm path: the previous step's certified active set, tried before Clarabel runs at all,
//!   and repaired along the failed certificates ([`Repair`]).

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::dense;
use crate::control::problem::smooth::{Curvature, Nlp};

/// Which constraints hold with equality.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ActiveSet {
    /// σ_k ∈ {−1, 0, +1}: sign of the power mismatch m_k; 0 means m_k = 0 is imposed.
    pub sigma: Vec<i8>,
    /// Whether `Σ |m_k| ≤ ε + s` is active (then `Σ σ_k m_k = ε + s` is imposed).
    pub balance: bool,
    /// Active inequalities, indices into [`Nlp::ineqs`].
    pub ineqs: Vec<usize>,
}

/// Why a KKT solve was not certified.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Reject {
    /// The KKT matrix is singular even with the linearly dependent active rows dropped (the cost
    /// is flat along the active set).
    Singular,
    /// Newton's method did not converge within its iteration limit.
    NoConvergence,
    /// An iterate left the domain (SC energy ≤ 0, I_ex ≤ 0, non-finite).
    LeftDomain,
    /// A constraint outside the active set is violated, or a mismatch has the wrong sign.
    PrimalInfeasible,
    /// A multiplier has the wrong sign: the active set is not optimal.
    DualInfeasible,
}

/// A change of the active set, suggested by a failed certificate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Repair {
    /// Impose a violated inequality.
    Add(usize),
    /// Release an inequality whose multiplier is negative.
    Drop(usize),
    /// Impose the balance, violated while inactive.
    AddBalance,
    /// Release the balance (negative multiplier).
    DropBalance,
    /// m_k changed sign on steps `first..=last` (a run): impose m_k = 0 on each. Near zero
    /// demand the optimum meets the demand exactly from some step on, and an interior point's
    /// signs often put that step a few too late: pinning one step per repair walked the run back
    /// one solve at a time (the MPC− loop at N = 100 sent 3 of its 1089 steps on to Clarabel).
    Pin(usize, usize),
    /// m_k = 0 is too tight: let it take this sign.
    Release(usize, i8),
}

impl ActiveSet {
    /// The active set of an interior-point solution of the conic program, from the
    /// complementarity of its nonnegative block (`slack`, `dual`: rows in `problem/conic.rs` order:
    /// 2N mismatch rows, the balance row, then one row per [`Nlp::ineqs`] entry). A row is active
    /// when `slack < tau · dual`. Near the end of the interior-point path slack·dual ≈ μ for every
    /// row, so active rows have slack/dual ≈ μ/dual² and inactive ones ≈ slack²/μ; `tau` = 1 is
    /// the usual split, a smaller one marks fewer rows active (primal and dual units differ).
    pub fn from_complementarity(
        n: usize,
        slack: &[f64],
        dual: &[f64],
        mismatch: &[f64],
        tau: f64,
    ) -> Self {
        let active = |r: usize| slack[r] < tau * dual[r];
        let sigma = (0..n)
            .map(|k| match (active(2 * k), active(2 * k + 1)) {
                (true, true) => 0,
                (true, false) => 1,
                (false, true) => -1,
                // |m_k| < a_k: only possible with the balance inactive; the sign is then free.
                (false, false) => {
                    if mismatch[k] < 0.0 {
                        -1
                    } else {
                        1
                    }
                }
            })
            .collect();
        Self {
            sigma,
            balance: active(2 * n),
            ineqs: (2 * n + 1..slack.len())
                .filter(|&r| active(r))
                .map(|r| r - (2 * n + 1))
                .collect(),
        }
    }

    /// The set moved one step forward in time, as the horizon moves (its step k is step k − 1
    /// now, the last step repeats the one before it): the next guess after the previous step's
    /// set itself, for an optimum whose pattern travels with the horizon (at zero demand, the
    /// mismatch signs follow the injected cosine).
    pub fn shifted(&self, nlp: &Nlp) -> Self {
        let Some(&last) = self.sigma.last() else {
            return self.clone();
        };
        let mut sigma: Vec<i8> = self.sigma[1..].to_vec();
        sigma.push(last);
        let mut ineqs: Vec<usize> = self
            .ineqs
            .iter()
            .filter_map(|&i| nlp.row_one_step_earlier(i))
            .collect();
        ineqs.sort_unstable();
        ineqs.dedup();
        Self {
            sigma,
            balance: self.balance,
            ineqs,
        }
    }

    /// Apply a repair (keeps `ineqs` sorted).
    pub fn apply(&mut self, repair: Repair) {
        match repair {
            Repair::Add(i) => {
                if let Err(pos) = self.ineqs.binary_search(&i) {
                    self.ineqs.insert(pos, i);
                }
            }
            Repair::Drop(i) => self.ineqs.retain(|&j| j != i),
            Repair::AddBalance => self.balance = true,
            Repair::DropBalance => self.balance = false,
            Repair::Pin(first, last) => self.sigma[first..=last].fill(0),
            Repair::Release(k, s) => self.sigma[k] = s,
        }
    }
}

/// Why a KKT solve failed, the last Newton iterate when it converged (a good start for the next
/// attempt), and the suggested change of the active set when the certificate failed.
#[derive(Debug, Clone)]
pub struct Failure {
    pub reason: Reject,
    pub repair: Option<Repair>,
    /// The dual-side update (every wrong-signed multiplier addressed at once), when the point
    /// was primal feasible; see [`next_set`].
    pub next: Option<Box<ActiveSet>>,
    /// Every violated inequality added at once (primal side of the textbook primal–dual update).
    pub all_violated: Option<Box<ActiveSet>>,
    pub y: Option<Vec<f64>>,
}

impl Failure {
    fn plain(reason: Reject) -> Self {
        Self {
            reason,
            repair: None,
            next: None,
            all_violated: None,
            y: None,
        }
    }
}

impl ActiveSet {
    /// Cold-start guesses from the problem's structure alone, in the order tried. Inside the
    /// bands the optimum meets the demand exactly at every step but one, which takes the ε
    /// allowance (usually at step 0), with s = 0; the bounds that bind (an I_ex bound, the
    /// battery current at the extreme cosine, the SC current where the SC alone cannot follow)
    /// are then named by the certificates that follow. First in the direction of the demand,
    /// second against it: under MPC+ the injected current at step 0 often sets the direction
    /// (of the 193 MPC+ 0.5 Hz cold instances of the bench no guess certified, 76 had this
    /// pattern with step 0 short against the demand). Third: every step pinned, the balance
    /// inactive (the first certificate names the step that gains most). Fourth, for a demand
    /// beyond what the HESS can serve (the peaks of a drive cycle): every step short in the
    /// direction of the demand, slack positive, the battery and the SC at their current limits
    /// at every step (the dual-side update then drops the rows that do not bind, all at once).
    pub fn guesses(nlp: &Nlp, p_demand_kw: f64) -> [Self; 4] {
        let n = nlp.n;
        let dir: i8 = if p_demand_kw < 0.0 { -1 } else { 1 };
        let mut sigma = vec![0; n];
        sigma[0] = dir;
        let mut flipped = sigma.clone();
        flipped[0] = -dir;
        [
            Self {
                sigma,
                balance: true,
                ineqs: vec![0],
            },
            Self {
                sigma: flipped,
                balance: true,
                ineqs: vec![0],
            },
            Self {
                sigma: vec![0; n],
                balance: false,
                ineqs: vec![0],
            },
            Self::saturated_from(nlp, dir, 0),
        ]
    }

    /// A demand beyond the battery's limit that the SC serves while its current allows: steps
    /// before `first` pinned (the SC covers the rest), steps from `first` on short in the
    /// demand's direction `dir` with the SC at its current limit; the battery at its limit, the
    /// balance active, s > 0, an optimised I_ex at its minimum. `first = 0` is the third of [`ActiveSet::guesses`]; a peak along a
    /// drive cycle is usually one with `first` > 0 (the SC current limit falls with v_SC).
    pub fn saturated_from(nlp: &Nlp, dir: i8, first: usize) -> Self {
        let upper = dir > 0;
        let mut ineqs: Vec<usize> = nlp.sc_current_rows(upper).skip(first).collect();
        ineqs.push(nlp.battery_current_row(upper));
        // A larger injection would only lower the battery's mean current at its limit.
        ineqs.extend(nlp.i_ex_min_row());
        ineqs.sort_unstable();
        Self {
            sigma: (0..nlp.n)
                .map(|k| if k < first { 0 } else { dir })
                .collect(),
            balance: true,
            ineqs,
        }
    }
}

/// A certified KKT point.
#[derive(Debug, Clone)]
pub struct Certified {
    pub y: Vec<f64>,
    pub newton_iterations: u32,
    /// Active rows dropped as linearly dependent on the others (multiplier 0).
    pub dependent_rows: u32,
}

const MAX_NEWTON: u32 = 20;
/// A Newton step may take at most this fraction of the way from an SC energy or I_ex to 0 (the
/// cost's singularities: λ2/I_ex², p²/E): a step landing next to one would need many more.
const BOUNDARY_FRACTION: f64 = 0.5;
/// Smallest fraction of a Newton step tried before the iterate counts as having left the domain.
const MIN_DAMPING: f64 = 1.0 / 1024.0;
/// Primal tolerance (A or kW: the variables are O(1..100)).
const TOL_PRIMAL: f64 = 1e-7;
/// Dual tolerance, relative to the largest cost-gradient entry (≈ ρ = 1e4 per kW of slack, so
/// ≈ 1e-5 W/A). A multiplier of the wrong sign δ moves the point by about δ / (∂²J/∂i_b²) ≈ δ A
/// (the cost curvature in i_b is ≈ 1 W/A²), so this bounds the error of a certified point to
/// ≈ 1e-5 A.
const TOL_DUAL_REL: f64 = 1e-9;
/// Newton stops when the step is below this (relative to max(1, |y|∞)). Convergence is quadratic
/// with a small constant (typical steps on Manhattan: 2, 2e-4, 3e-12 A or kW), so the next step,
/// the distance left to the exact KKT point, is then ≈ 1e-10 relative or less: three orders
/// inside the certificate's tolerances, which are checked at the point returned. At 1e-10 the
/// extra step to confirm it was a fifth of the loop's KKT work.
const TOL_STEP_REL: f64 = 1e-6;
/// Newton steps after the first reuse its matrix (chord steps, [`Newton::chord_step`]) when the
/// system has at least this order: below it the assembly and the LU cost little. A chord step
/// that does not shrink the step by `CHORD_MAX_RATE` is followed by a Newton step. A chord
/// iteration stops when the distance left (estimated from the rate) is below `TOL_CHORD_REL`.
const CHORD_MIN_ORDER: usize = 16;
const CHORD_MAX_RATE: f64 = 0.5;
const TOL_CHORD_REL: f64 = 1e-10;
/// An active row is dependent when its gradient (in the free variables) lies within this
/// (relative to its norm) of the span of the rows before it. Exact dependence leaves rounding,
/// ~1e-16.
const TOL_DEPENDENT_REL: f64 = 1e-9;
/// A dependent row whose value, where the rows it depends on hold, is above this (A or kW, to first
/// order in the step) makes the set's equalities inconsistent: no point satisfies them, and the
/// solve on the independent rows would end on that row's violation.
const TOL_INCONSISTENT: f64 = 1e-6;

/// One constraint row of the equality system (the pinned mismatches m_k = 0 are eliminated).
#[derive(Debug, Clone, Copy)]
enum Row {
    /// Σ σ_k m_k − s − ε = 0.
    Balance,
    /// g_i(y) = 0 for an active inequality.
    Ineq(usize),
}

/// [`solve_in`] with fresh buffers.
#[cfg(test)]
pub fn solve(nlp: &Nlp, set: &ActiveSet, y0: &[f64]) -> Result<Certified, Failure> {
    solve_in(nlp, set, y0, &mut Workspace::default())
}

/// Solve the KKT conditions on `set` from `y0` and certify the result.
///
/// The pinned mismatches (σ_k = 0) are eliminated rather than carried as rows: m_k = 0 fixes
/// `p_k = P_d − V_b (i_b + I_ex c_k) / 1000`, an affine function of the other variables, so
/// `y = T u` with u the remaining variables, and Newton works on `[TᵀHT (JT)ᵀ; JT 0]`. Most steps
/// are pinned in practice, so this keeps the system at a handful of rows whatever N is. Their
/// multipliers η_k follow from stationarity in p_k (∂m_k/∂p_k = −1): `η_k = (∇J + Jᵀλ)_{p_k}`.
///
/// `ws`: the buffers of an earlier solve, reused (the sets of one search).
pub fn solve_in(
    nlp: &Nlp,
    set: &ActiveSet,
    y0: &[f64],
    ws: &mut Workspace,
) -> Result<Certified, Failure> {
    solve_on_rows(nlp, set, y0, None, ws)
}

/// The buffers of KKT solves, kept across the solves of a search (a step solves up to ≈ 20
/// sets; allocating them per solve was a sixth of a short one).
pub struct Workspace {
    newton: Newton,
    dy: Vec<f64>,
    trial: Vec<f64>,
    values: Vec<f64>,
}

impl Default for Workspace {
    fn default() -> Self {
        Self {
            newton: Newton::new(0, 0, 0),
            dy: Vec::new(),
            trial: Vec::new(),
            values: Vec::new(),
        }
    }
}

/// `v` as `n` zeros, its storage reused.
fn zeroed(v: &mut Vec<f64>, n: usize) {
    v.clear();
    v.resize(n, 0.0);
}

/// `y = T u`: the identity on the free variables u (every variable but the pinned steps' p_k),
/// plus the pinned powers' dependence on i_b and I_ex (`p_k = p_k + m_k(y)`, so
/// `∂p_k/∂y_j = ∂m_k/∂y_j`). Column c of T is `entries[start[c]..start[c + 1]]`, as (row, value);
/// only the columns of i_b and I_ex have more than one entry.
struct Reduction {
    pinned: Vec<usize>,
    start: Vec<usize>,
    entries: Vec<(usize, f64)>,
}

impl Reduction {
    fn new(nlp: &Nlp, set: &ActiveSet) -> Self {
        let pinned: Vec<usize> = (0..nlp.n).filter(|&k| set.sigma[k] == 0).collect();
        let is_pinned =
            |j: usize| (nlp.p0..nlp.p0 + nlp.n).contains(&j) && set.sigma[j - nlp.p0] == 0;
        let mut start = Vec::with_capacity(nlp.dim + 1);
        let mut entries = Vec::with_capacity(nlp.dim + 2 * pinned.len());
        for j in (0..nlp.dim).filter(|&j| !is_pinned(j)) {
            start.push(entries.len());
            entries.push((j, 1.0));
            if j == 0 || Some(j) == nlp.iex {
                for &k in &pinned {
                    for (jj, v) in nlp.mismatch_grad(k) {
                        if jj == j && v != 0.0 {
                            entries.push((nlp.p0 + k, v));
                        }
                    }
                }
            }
        }
        start.push(entries.len());
        Self {
            pinned,
            start,
            entries,
        }
    }

    /// Number of free variables d.
    fn cols(&self) -> usize {
        self.start.len() - 1
    }

    fn col(&self, c: usize) -> &[(usize, f64)] {
        &self.entries[self.start[c]..self.start[c + 1]]
    }

    /// `dy = T u` (dy overwritten).
    fn expand(&self, u: &[f64], dy: &mut [f64]) {
        dy.fill(0.0);
        for (c, uc) in u.iter().enumerate().take(self.cols()) {
            for &(r, v) in self.col(c) {
                dy[r] += v * uc;
            }
        }
    }

    /// Put the pinned mismatches back to 0 (exact already after a step, the map being affine:
    /// this removes rounding drift).
    fn pin(&self, nlp: &Nlp, y: &mut [f64]) {
        for &k in &self.pinned {
            y[nlp.p0 + k] += nlp.mismatch(y, k);
        }
    }
}

/// The buffers of one KKT solve, kept across its Newton iterations.
struct Newton {
    grad: Vec<f64>,
    /// ∇²L as an operator.
    curv: Curvature,
    /// A column of T, dense (length dim; zero between uses).
    t_col: Vec<f64>,
    /// `∇J + Jᵀλ` at the iterate (length dim), for a chord step.
    residual: Vec<f64>,
    jac: DMatrix<f64>,
    cval: Vec<f64>,
    row: Vec<f64>,
    /// H T (dim × d, column-major).
    ht: Vec<f64>,
    /// The reduced KKT matrix (order d + m, column-major), LU-factored in place.
    kkt: Vec<f64>,
    swaps: Vec<usize>,
    /// Right-hand side, then the solution (u, λ).
    rhs: Vec<f64>,
}

impl Newton {
    /// Sized for dim variables, d free ones and m rows, every buffer zero; the storage kept.
    fn reset(&mut self, dim: usize, d: usize, m: usize) {
        for (v, n) in [
            (&mut self.grad, dim),
            (&mut self.t_col, dim),
            (&mut self.residual, dim),
            (&mut self.cval, m),
            (&mut self.row, dim),
            (&mut self.ht, dim * d),
            (&mut self.kkt, (d + m) * (d + m)),
            (&mut self.rhs, d + m),
        ] {
            zeroed(v, n);
        }
        self.swaps.clear();
        self.swaps.resize(d + m, 0);
        if self.jac.shape() != (m, dim) {
            self.jac = DMatrix::zeros(m, dim);
        }
    }

    fn new(dim: usize, d: usize, m: usize) -> Self {
        let mut newton = Self {
            grad: Vec::new(),
            curv: Curvature::default(),
            t_col: Vec::new(),
            residual: Vec::new(),
            jac: DMatrix::zeros(0, 0),
            cval: Vec::new(),
            row: Vec::new(),
            ht: Vec::new(),
            kkt: Vec::new(),
            swaps: Vec::new(),
            rhs: Vec::new(),
        };
        newton.reset(dim, d, m);
        newton
    }

    /// The Newton step (u, λ) at y into `rhs`: `[TᵀHT (JT)ᵀ; JT 0] (u, λ) = −(Tᵀ∇J, c)`, with
    /// `∇²L` including `λ_r ∇²g_r` of the previous multipliers. `None` when the matrix is
    /// singular (a pivot below 1e-13 of the largest: an exactly zero one is rare in floating
    /// point). T is sparse (at most 3 nonzeros per column, 2 more per pinned step), so the
    /// products cost O(dim · nnz(T)) where dense ones cost O(d · dim²).
    fn step(
        &mut self,
        nlp: &Nlp,
        active: (&ActiveSet, &[Row], &[f64]),
        t: &Reduction,
        y: &[f64],
    ) -> Option<()> {
        let (dim, d, m) = (nlp.dim, t.cols(), active.1.len());
        let n = d + m;
        nlp.cost_curvature(y, &mut self.grad, &mut self.curv);
        self.fill_rows(nlp, active, y);
        self.kkt.fill(0.0);
        for c in 0..d {
            // column c of T, dense (zero again after the product)
            for &(r, v) in t.col(c) {
                self.t_col[r] = v;
            }
            self.curv
                .apply(&self.t_col, &mut self.ht[c * dim..(c + 1) * dim]);
            for &(r, _) in t.col(c) {
                self.t_col[r] = 0.0;
            }
            let mut g_u = 0.0;
            for &(r, v) in t.col(c) {
                for i in 0..m {
                    // (J T)_{i c} below the d × d block, and its transpose right of it
                    self.kkt[c * n + d + i] += v * self.jac[(i, r)];
                }
                g_u += v * self.grad[r];
            }
            self.rhs[c] = -g_u;
        }
        for c2 in 0..d {
            let ht = &self.ht[c2 * dim..(c2 + 1) * dim];
            for c1 in 0..d {
                self.kkt[c2 * n + c1] = t.col(c1).iter().map(|&(r, v)| v * ht[r]).sum();
            }
        }
        for c in 0..d {
            for i in 0..m {
                self.kkt[(d + i) * n + c] = self.kkt[c * n + d + i];
            }
        }
        for i in 0..m {
            self.rhs[d + i] = -self.cval[i];
        }
        factor_and_solve(&mut self.kkt, n, &mut self.swaps, &mut self.rhs).then_some(())
    }

    /// A chord step: the Newton matrix of an earlier iterate (its LU kept in `kkt`) against this
    /// iterate's exact residual, `M₀ (Δu, Δλ) = −(Tᵀ(∇J + Jᵀλ), c)`, into `rhs`. The same fixed
    /// point as Newton's (the residual is exact); a linear rate instead of a quadratic one, small
    /// here (the cost is nearly quadratic); O(n²) per step instead of the assembly and an O(n³)
    /// LU.
    fn chord_step(
        &mut self,
        nlp: &Nlp,
        (set, rows, lambda): (&ActiveSet, &[Row], &[f64]),
        t: &Reduction,
        y: &[f64],
        zeros: &[f64],
    ) {
        let (dim, d, m) = (nlp.dim, t.cols(), rows.len());
        nlp.cost_gradient(y, &mut self.grad);
        self.fill_rows(nlp, (set, rows, zeros), y);
        for j in 0..dim {
            self.residual[j] =
                self.grad[j] + (0..m).map(|i| self.jac[(i, j)] * lambda[i]).sum::<f64>();
        }
        for c in 0..d {
            self.rhs[c] = -t
                .col(c)
                .iter()
                .map(|&(r, v)| v * self.residual[r])
                .sum::<f64>();
        }
        for i in 0..m {
            self.rhs[d + i] = -self.cval[i];
        }
        dense::lu_solve(&self.kkt, d + m, &self.swaps, &mut self.rhs);
    }

    /// Values and gradients of the active rows at y (into `jac`, `cval`); adds `λ_r ∇²g_r` of
    /// the nonlinear rows to `curv`.
    fn fill_rows(
        &mut self,
        nlp: &Nlp,
        (set, rows, lambda): (&ActiveSet, &[Row], &[f64]),
        y: &[f64],
    ) {
        for (r, row) in rows.iter().enumerate() {
            self.row.fill(0.0);
            self.cval[r] = match *row {
                Row::Balance => balance_row(nlp, set, y, &mut self.row),
                Row::Ineq(i) => {
                    nlp.ineq_gradient(i, y, &mut self.row);
                    self.curv.add_row(nlp, i, y, lambda[r]);
                    nlp.ineq_value(i, y)
                }
            };
            for (j, v) in self.row.iter().enumerate() {
                self.jac[(r, j)] = *v;
            }
        }
    }
}

/// LU-factor `a` (order n) in place and solve `a x = b` in place; false when `a` is singular (a
/// pivot below 1e-13 of the largest: an exactly zero one is rare in floating point; NaN fails
/// too).
fn factor_and_solve(a: &mut [f64], n: usize, swaps: &mut [usize], b: &mut [f64]) -> bool {
    let (pmin, pmax) = dense::lu_factor(a, n, swaps);
    let regular = pmin > 1e-13 * pmax;
    if regular {
        dense::lu_solve(a, n, swaps, b);
    }
    regular
}

/// [`solve`] on the rows of `set`, or on `independent` (a subset of them) when a first attempt
/// found the KKT matrix singular: the rows left out get multiplier 0, one valid choice when the
/// multipliers are not unique; the certificate still checks every row of the full problem. Only
/// a singular (degenerate) set pays for this.
fn solve_on_rows(
    nlp: &Nlp,
    set: &ActiveSet,
    y0: &[f64],
    independent: Option<Vec<Row>>,
    ws: &mut Workspace,
) -> Result<Certified, Failure> {
    let dim = nlp.dim;
    let t = Reduction::new(nlp, set);
    let d = t.cols();
    let all_rows = set.ineqs.len() + usize::from(set.balance);
    let rows = independent.unwrap_or_else(|| {
        let mut rows = Vec::with_capacity(all_rows);
        if set.balance {
            rows.push(Row::Balance);
        }
        rows.extend(set.ineqs.iter().map(|&i| Row::Ineq(i)));
        rows
    });
    let m = rows.len();
    // Singular: retry once on an independent subset of the rows, if that is smaller.
    let singular = |y: &[f64], ws: &mut Workspace| {
        if m == all_rows {
            let (kept, inconsistent) = independent_rows(nlp, set, &t, &rows, y, &mut ws.newton);
            if inconsistent {
                return Err(Failure {
                    y: Some(y.to_vec()),
                    ..Failure::plain(Reject::PrimalInfeasible)
                });
            }
            if kept.len() < m {
                return solve_on_rows(nlp, set, y0, Some(kept), ws);
            }
        }
        Err(Failure::plain(Reject::Singular))
    };

    let mut y = y0.to_vec();
    t.pin(nlp, &mut y);
    if !nlp.in_domain(&y) {
        return Err(Failure::plain(Reject::LeftDomain));
    }
    if m > d {
        return singular(&y, ws);
    }
    // the multipliers of the previous iterate (∇²L needs λ_i ∇²g_i)
    let mut lambda = vec![0.0; m];
    ws.newton.reset(dim, d, m);
    zeroed(&mut ws.dy, dim);
    zeroed(&mut ws.trial, dim);
    let mut iterations = 0;
    let mut converged = false;
    let zeros = vec![0.0; m];
    // whether `ws.newton.kkt` holds a factorised Newton matrix a chord step may reuse
    let (mut factored, mut last_step) = (false, f64::INFINITY);
    while iterations < MAX_NEWTON {
        iterations += 1;
        let chord = factored && d + m >= CHORD_MIN_ORDER;
        if chord {
            ws.newton
                .chord_step(nlp, (set, &rows, &lambda), &t, &y, &zeros);
        } else if ws.newton.step(nlp, (set, &rows, &lambda), &t, &y).is_none() {
            return singular(&y, ws);
        }
        factored = true;
        t.expand(&ws.newton.rhs[..d], &mut ws.dy);
        let step = ws.dy.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        // A full step from a poor start (a cold guess) can leave the domain (an SC energy ≤ 0,
        // I_ex ≤ 0) or land next to its boundary: shorten it to at most half the way there
        // (then halve it while still outside). Near the solution the full step is taken.
        let mut alpha = nlp.step_to_boundary(&y, &ws.dy, BOUNDARY_FRACTION);
        loop {
            for ((x, y), dy) in ws.trial.iter_mut().zip(&y).zip(&ws.dy) {
                *x = y + alpha * dy;
            }
            t.pin(nlp, &mut ws.trial);
            if nlp.in_domain(&ws.trial) {
                break;
            }
            alpha *= 0.5;
            if alpha < MIN_DAMPING {
                return Err(Failure::plain(Reject::LeftDomain));
            }
        }
        std::mem::swap(&mut y, &mut ws.trial);
        let scale = y.iter().fold(1.0f64, |a, v| a.max(v.abs()));
        if chord {
            for (l, dl) in lambda.iter_mut().zip(&ws.newton.rhs[d..]) {
                *l += dl;
            }
            // linear convergence: the distance left is about rate / (1 − rate) of this step
            let rate = step / last_step;
            if rate < 1.0 && rate / (1.0 - rate) * step <= TOL_CHORD_REL * scale {
                converged = true;
                break;
            }
            // too slow: a Newton step (a new matrix) next
            factored = rate <= CHORD_MAX_RATE;
        } else {
            lambda.copy_from_slice(&ws.newton.rhs[d..]);
            if step <= TOL_STEP_REL * scale {
                converged = true;
                break;
            }
        }
        last_step = step;
    }
    if !converged {
        return Err(Failure::plain(Reject::NoConvergence));
    }
    let y = certify_solution(nlp, set, &rows, &lambda, &t.pinned, y, ws)?;
    Ok(Certified {
        y,
        newton_iterations: iterations,
        dependent_rows: (all_rows - m) as u32,
    })
}

/// The KKT certificate of the converged point `y` with multipliers `lambda` on `rows`: `y` back
/// if it is the optimum of the full problem, else why not with the repairs to try.
fn certify_solution(
    nlp: &Nlp,
    set: &ActiveSet,
    rows: &[Row],
    lambda: &[f64],
    pinned: &[usize],
    y: Vec<f64>,
    ws: &mut Workspace,
) -> Result<Vec<f64>, Failure> {
    let zeros = vec![0.0; rows.len()];
    // The certificate needs gradients only (λ = 0 adds no curvature).
    nlp.cost_gradient(&y, &mut ws.newton.grad);
    ws.newton.fill_rows(nlp, (set, rows, &zeros), &y);
    let residual = DVector::from_column_slice(&ws.newton.grad)
        + ws.newton.jac.transpose() * DVector::from_column_slice(lambda);
    let etas: Vec<f64> = pinned.iter().map(|&k| residual[nlp.p0 + k]).collect();
    let grad_scale = nlp.gradient_scale(&ws.newton.grad);
    // g_i(y) of every inequality, once (the SC band rows are O(N) each).
    zeroed(&mut ws.values, nlp.ineqs.len());
    nlp.ineq_values(&y, &mut ws.values);
    if let Err((reason, repair)) = certify(
        nlp,
        set,
        rows,
        lambda,
        (pinned, &etas),
        (&y, &ws.values),
        grad_scale,
    ) {
        // the dual-side update needs a primal feasible point: certify checks primal first
        let next = (reason == Reject::DualInfeasible)
            .then(|| next_set(set, rows, lambda, (pinned, &etas), grad_scale));
        let mut all = set.clone();
        for (i, _) in ws
            .values
            .iter()
            .enumerate()
            .filter(|(_, g)| **g > TOL_PRIMAL)
        {
            all.apply(Repair::Add(i));
        }
        return Err(Failure {
            reason,
            repair,
            next: next.map(Box::new),
            all_violated: (all != *set).then(|| Box::new(all)),
            y: Some(y),
        });
    }
    Ok(y)
}

/// The rows whose gradients in the free variables u (`y = T u`, at y) are independent of the
/// rows before them: a greedy basis by modified Gram–Schmidt in row order, so the balance row
/// (first) is kept and ν stays its multiplier. Which row of a dependent group is kept does not
/// matter when their gradients are positive multiples of one another (the SoC_b rows of a state
/// outside its band): nonnegative multipliers can be moved onto the kept row.
fn independent_rows(
    nlp: &Nlp,
    set: &ActiveSet,
    t: &Reduction,
    rows: &[Row],
    y: &[f64],
    work: &mut Newton,
) -> (Vec<Row>, bool) {
    let (m, d) = (rows.len(), t.cols());
    // the orthonormal basis, row after row (d each), each with the same combination of the
    // rows' values at y; plain slices (nalgebra's small-vector operations were 80 % of this)
    let mut basis = vec![0.0; m * d];
    let mut basis_values = Vec::with_capacity(m);
    let mut kept = Vec::with_capacity(m);
    let mut inconsistent = false;
    work.reset(nlp.dim, 0, m);
    work.fill_rows(nlp, (set, rows, &vec![0.0; m]), y);
    let mut r = vec![0.0; d];
    let norm = |v: &[f64]| dense::dot(v, v).sqrt();
    for (i, row) in rows.iter().enumerate() {
        // row i of J T, reduced against the basis in place
        for (c, r_c) in r.iter_mut().enumerate() {
            *r_c = t.col(c).iter().map(|&(j, v)| work.jac[(i, j)] * v).sum();
        }
        let mut value = work.cval[i];
        let before = norm(&r);
        for (q, q_value) in basis.chunks_exact(d).zip(&basis_values) {
            let coef = dense::dot(q, &r);
            for (x, q) in r.iter_mut().zip(q) {
                *x -= coef * q;
            }
            value -= coef * q_value;
        }
        let rest = norm(&r);
        if rest > TOL_DEPENDENT_REL * before {
            let q = &mut basis[kept.len() * d..(kept.len() + 1) * d];
            for (q, x) in q.iter_mut().zip(&r) {
                *q = x / rest;
            }
            basis_values.push(value / rest);
            kept.push(*row);
        } else {
            // where the kept rows hold, this one is `value` to first order
            inconsistent |= value > TOL_INCONSISTENT;
        }
    }
    (kept, inconsistent)
}

/// `Σ_{σ≠0} σ_k m_k − s − ε` and its gradient (into `row`, pre-zeroed).
fn balance_row(nlp: &Nlp, set: &ActiveSet, y: &[f64], row: &mut [f64]) -> f64 {
    let mut value = -y[nlp.s] - nlp.epsilon;
    row[nlp.s] -= 1.0;
    for k in 0..nlp.n {
        let sg = f64::from(set.sigma[k]);
        if sg != 0.0 {
            value += sg * nlp.mismatch(y, k);
            for (j, v) in nlp.mismatch_grad(k) {
                row[j] += sg * v;
            }
        }
    }
    value
}

/// The KKT conditions of the full problem at y, with the multipliers of the active rows. On
/// failure, the change of the active set that addresses the worst violation: the most violated
/// primal condition first, else the multiplier furthest on the wrong side.
fn certify(
    nlp: &Nlp,
    set: &ActiveSet,
    rows: &[Row],
    lambda: &[f64],
    (pinned, etas): (&[usize], &[f64]),
    (y, values): (&[f64], &[f64]),
    grad_scale: f64,
) -> Result<(), (Reject, Option<Repair>)> {
    let tol_d = TOL_DUAL_REL * grad_scale;
    let primal = |repair| Err((Reject::PrimalInfeasible, repair));
    // Primal: every inequality, the L1 balance, and the mismatch signs the active set assumed.
    let worst = values
        .iter()
        .copied()
        .enumerate()
        .fold((0, f64::MIN), |w, c| if c.1 > w.1 { c } else { w });
    if worst.1 > TOL_PRIMAL {
        // A violated row of the set was dropped as dependent: the set's equalities are
        // inconsistent, and adding it again would change nothing.
        let dropped = set.ineqs.binary_search(&worst.0).is_ok();
        return primal((!dropped).then_some(Repair::Add(worst.0)));
    }
    if set.balance {
        let wrong = |k: usize| f64::from(set.sigma[k]) * nlp.mismatch(y, k) < -TOL_PRIMAL;
        if let Some(first) = (0..nlp.n).find(|&k| wrong(k)) {
            let last = (first..nlp.n)
                .take_while(|&k| wrong(k))
                .last()
                .unwrap_or(first);
            return primal(Some(Repair::Pin(first, last)));
        }
    }
    let l1: f64 = (0..nlp.n).map(|k| nlp.mismatch(y, k).abs()).sum();
    if l1 - y[nlp.s] - nlp.epsilon > TOL_PRIMAL {
        return primal((!set.balance).then_some(Repair::AddBalance));
    }
    // Dual: inequality and balance multipliers ≥ 0; the multiplier η_k of m_k = 0 must be a
    // subgradient of ν|m_k| at 0, i.e. |η_k| ≤ ν (ν = 0 when the balance is inactive).
    let nu = rows
        .iter()
        .zip(lambda)
        .find(|(r, _)| matches!(r, Row::Balance))
        .map_or(0.0, |(_, &l)| l);
    let rows = rows.iter().zip(lambda).map(|(row, &l)| match *row {
        Row::Ineq(i) => (-l, Repair::Drop(i)),
        Row::Balance => (-l, Repair::DropBalance),
    });
    // |η| > ν: the cost gains more from moving m_k off 0 (towards sign η) than the budget
    // charges.
    let pins = pinned
        .iter()
        .zip(etas)
        .map(|(&k, &eta)| (eta.abs() - nu.max(0.0), Repair::Release(k, sign(eta))));
    let mut worst: Option<(f64, Repair)> = None;
    for (excess, repair) in rows.chain(pins) {
        if excess > tol_d && worst.as_ref().is_none_or(|w| excess > w.0) {
            worst = Some((excess, repair));
        }
    }
    match worst {
        Some((_, repair)) => Err((Reject::DualInfeasible, Some(repair))),
        None => Ok(()),
    }
}

/// The dual-side update at a primal feasible point that failed its certificate (a multiplier of
/// the wrong sign), every violation addressed at once where [`Repair`] makes the single worst
/// change: every row with a negative multiplier dropped, the balance dropped if its multiplier is
/// negative, and the one pinned step with the largest `|η_k| − ν` released (sign of η_k), with
/// the balance imposed along, since a released step then takes the ε allowance. Releasing every
/// such step at once (the textbook primal–dual active-set rule) was measured worse: with ν = 0
/// it frees every step, whose unconstrained optimum charges the SC at its limits; on the primal
/// side, adding every violated row at once is kept as an alternative only (one added bound often
/// removes the other violations). Only a certified point is accepted, so this affects speed only.
fn next_set(
    set: &ActiveSet,
    rows: &[Row],
    lambda: &[f64],
    (pinned, etas): (&[usize], &[f64]),
    grad_scale: f64,
) -> ActiveSet {
    let tol_d = TOL_DUAL_REL * grad_scale;
    let mut next = set.clone();
    let mut nu = 0.0f64;
    for (row, &l) in rows.iter().zip(lambda) {
        match *row {
            Row::Ineq(i) if l < -tol_d => next.apply(Repair::Drop(i)),
            Row::Balance if l < -tol_d => next.balance = false,
            Row::Balance => nu = l.max(0.0),
            Row::Ineq(_) => {}
        }
    }
    let release = pinned
        .iter()
        .zip(etas)
        .map(|(&k, &eta)| (k, eta, eta.abs() - nu))
        .filter(|c| c.2 > tol_d)
        .max_by(|a, b| a.2.total_cmp(&b.2));
    if let Some((k, eta, _)) = release {
        next.sigma[k] = sign(eta);
        next.balance = true;
    }
    next
}

fn sign(x: f64) -> i8 {
    if x < 0.0 { -1 } else { 1 }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::params::MpcParams;
    use crate::control::problem::StepData;

    /// A wrong active set (every SoC row imposed) is refused, never certified.
    #[test]
    fn wrong_active_set_is_refused() {
        let prm = MpcParams::mpc_minus();
        let d = StepData {
            t: 0.0,
            p_demand_kw: 30.0,
            soc_b: 0.5,
            v_sc: 500.0,
            r_s_hat: 0.05,
        };
        let nlp = Nlp::new(&prm, &d);
        let mut y = vec![0.0; nlp.dim];
        y[0] = 50.0;
        let set = ActiveSet {
            sigma: vec![0; nlp.n],
            balance: true,
            // step-0 SC current at its upper bound: far from optimal for 30 kW
            ineqs: vec![0, 1 + 2 * nlp.n],
        };
        assert!(solve(&nlp, &set, &y).is_err());
    }
}
