//! A primal-dual interior-point method for one step's smooth problem (`problem/smooth.rs`), sized for it:
//! dense Newton systems in y alone (`dim` unknowns, 13 at N = 10: the epigraph variables are
//! eliminated in closed form, [`Condensed`]), one Cholesky factorisation per iteration,
//! Mehrotra's predictor–corrector. It is the cold solver ahead of Clarabel
//! (FORMULATION.md, "Solver use"): its answer is never returned as it is, only through the polish
//! (the active set read off its complementarity, solved and certified by `active_set.rs`), so it
//! cannot change the optimum, only how fast it is found. Clarabel stays the fallback and the
//! reference of the tests. The polish is offered the iterates before convergence too: the active
//! set it reads off them is often final several iterations earlier.
//!
//! Variables `x = (y, a)`: the smooth problem's y and the L1 balance's epigraph `a_k ≥ |m_k|`
//! (the one reformulation the smooth form leaves to its active sets). Rows `g_r(x) ≤ 0`, in the
//! order of the conic program's nonnegative block so that `ActiveSet::from_complementarity` reads
//! either solver: `m_k − a_k`, `−m_k − a_k` (k = 0..N−1, interleaved), `Σ a_k − s − ε`, then
//! every [`Nlp::ineqs`] row.

use super::dense::{cholesky, cholesky_solve};
use crate::control::problem::smooth::{Curvature, Ineq, Nlp};

/// Iteration limit: the polish needs a well-converged point; on the benchmark's cold instances
/// (N = 10) it takes 12–25.
const MAX_ITER: u32 = 50;
/// Fraction of the way to the boundary of s, z ≥ 0 (and of SC energy, I_ex > 0) a step may go.
const STEP_FRACTION: f64 = 0.99;
/// Stop when every row is feasible within this (its units: A, kW, kJ, A·steps), relative to
/// 1 + its slack,
const TOL_PRIMAL: f64 = 1e-9;
/// the Lagrangian's gradient within this relative to the cost gradient's scale (loose: near the
/// end the condensed Newton matrix is ill-conditioned, W = z/s spans ≈ 10²⁰, and the dual
/// residual stalls at 10⁻⁸…10⁻⁶ relative on some instances while μ still falls; the polish only
/// needs the active set, and its certificate is the acceptance test),
const TOL_DUAL_REL: f64 = 1e-5;
/// and the mean complementarity sᵀz / rows below this relative to the same scale. Active rows
/// then have slack / dual ≈ μ / dual², far below the polish's thresholds.
const TOL_GAP_REL: f64 = 1e-9;
/// Iterates are offered to the caller before convergence from this mean complementarity
/// (relative to the cost gradient's scale) and primal residual (relative to 1 + slack) on:
/// the active set the polish reads off them is often final long before (N = 10 cold instances:
/// stable from μ ≈ 10⁻¹…10⁻³, while convergence takes 4–40 iterations more).
const PROBE_GAP_REL: f64 = 1e-1;
const PROBE_PRIMAL: f64 = 1e-3;
/// Diagonal added to the Newton matrix (relative to its largest diagonal entry): the epigraph
/// and slack variables have no curvature of their own.
const REGULARISATION: f64 = 1e-13;

/// An iterate offered to the caller of [`solve`]: the point, its rows' slacks and duals (order
/// of the module doc), and whether it meets the convergence tolerances (or, once, all but the
/// dual residual's: see `settled` in [`solve`]).
pub struct Iterate<'a> {
    pub y: &'a [f64],
    pub slack: &'a [f64],
    pub dual: &'a [f64],
    pub converged: bool,
}

/// Why no interior point was accepted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Failure {
    MaxIterations,
    /// The Newton matrix was not positive definite, or a value was not finite.
    Numerical,
    /// The caller refused the converged point.
    Refused,
}

/// The rows' fixed sparsity, in two kinds. Entry by entry: row r has entries
/// `col[start[r]..start[r + 1]]`, `row` naming each entry's row, so the products with J and Jᵀ
/// are one flat loop over the entries (rows have 1–4 entries: a loop per row cost as much as the
/// arithmetic). And the prefix rows ([`PrefixRow`]), whose gradient is one value on the SC powers
/// of the steps before theirs plus at most one on their own step's: the SC energy band of step k
/// (∓T_s on p_0 … p_{k−1}) and the SC current of step k ≥ 1 (the same ∂/∂p_j for every j < k,
/// ±1 on p_k). Entry by entry they were 218 of J's 358 entries and 90 % of JᵀWJ's pairs at
/// N = 10 (O(N²) and O(N³)); through prefix and suffix sums they cost O(N) and O(N²).
struct Pattern {
    start: Vec<usize>,
    col: Vec<usize>,
    row: Vec<usize>,
    /// Sorted by prefix length k; `by_k[k]..by_k[k + 1]` are those of length k (k = 0..=N).
    prefix: Vec<PrefixRow>,
    by_k: Vec<usize>,
    /// Per row, its index in `prefix` if it is a prefix row.
    slot: Vec<Option<usize>>,
    p0: usize,
}

/// A prefix row: IPM row `r`, the prefix p_0 … p_{k−1}, and whether it has an entry on p_k.
#[derive(Clone, Copy)]
struct PrefixRow {
    r: usize,
    k: usize,
    own: bool,
}

/// J's values: on [`Pattern`]'s entries (`vals`), and per prefix row (its prefix value `coef`,
/// its own step's `own`).
struct Jacobian {
    vals: Vec<f64>,
    coef: Vec<f64>,
    own: Vec<f64>,
}

impl Pattern {
    fn new(nlp: &Nlp) -> Self {
        let (n, dim) = (nlp.n, nlp.dim);
        let mut start = vec![0];
        let mut col = Vec::new();
        let mut close = |col: &mut Vec<usize>| start.push(col.len());
        for k in 0..n {
            for _ in 0..2 {
                col.push(0);
                col.extend(nlp.iex);
                col.extend([nlp.p0 + k, dim + k]);
                close(&mut col);
            }
        }
        col.push(nlp.s);
        col.extend((0..n).map(|k| dim + k));
        close(&mut col);
        let mut prefix = Vec::new();
        for (i, ineq) in nlp.ineqs.iter().enumerate() {
            let r = 2 * n + 1 + i;
            match ineq {
                Ineq::Linear { a, .. } if nlp.sc_band_rows().contains(&i) => {
                    prefix.push(PrefixRow {
                        r,
                        k: a.len(),
                        own: false,
                    });
                }
                Ineq::Linear { a, .. } => col.extend(a.iter().map(|&(j, _)| j)),
                &Ineq::ScCurrent { k, .. } => prefix.push(PrefixRow { r, k, own: true }),
            }
            close(&mut col);
        }
        let row = (0..start.len() - 1)
            .flat_map(|r| std::iter::repeat_n(r, start[r + 1] - start[r]))
            .collect();
        prefix.sort_by_key(|p| p.k);
        let by_k = (0..=n + 1)
            .map(|k| prefix.partition_point(|p| p.k < k))
            .collect();
        let mut slot = vec![None; start.len() - 1];
        for (i, p) in prefix.iter().enumerate() {
            slot[p.r] = Some(i);
        }
        Self {
            start,
            col,
            row,
            prefix,
            by_k,
            slot,
            p0: nlp.p0,
        }
    }

    fn rows(&self) -> usize {
        self.start.len() - 1
    }

    fn range(&self, r: usize) -> std::ops::Range<usize> {
        self.start[r]..self.start[r + 1]
    }

    /// J's storage for this pattern (zeros).
    fn jacobian(&self) -> Jacobian {
        Jacobian {
            vals: vec![0.0; self.col.len()],
            coef: vec![0.0; self.prefix.len()],
            own: vec![0.0; self.prefix.len()],
        }
    }

    /// `out += Jᵀ t` (t per row).
    fn add_transpose_times(&self, jac: &Jacobian, t: &[f64], out: &mut [f64]) {
        for ((&c, &r), &v) in self.col.iter().zip(&self.row).zip(&jac.vals) {
            out[c] += v * t[r];
        }
        // ∂/∂p_j: Σ over the prefix rows longer than j, a suffix sum
        let mut suffix = 0.0;
        for j in (0..self.by_k.len() - 2).rev() {
            for i in self.by_k[j + 1]..self.by_k[j + 2] {
                suffix += jac.coef[i] * t[self.prefix[i].r];
            }
            out[self.p0 + j] += suffix;
        }
        for (i, p) in self.prefix.iter().enumerate().filter(|(_, p)| p.own) {
            out[self.p0 + p.k] += jac.own[i] * t[p.r];
        }
    }

    /// `out = J x` (per row).
    fn times(&self, jac: &Jacobian, x: &[f64], out: &mut [f64]) {
        out.fill(0.0);
        for ((&c, &r), &v) in self.col.iter().zip(&self.row).zip(&jac.vals) {
            out[r] += v * x[c];
        }
        // Σ_{j<k} p_j, a prefix sum
        let mut partial = 0.0;
        for k in 0..self.by_k.len() - 1 {
            if k > 0 {
                partial += x[self.p0 + k - 1];
            }
            for i in self.by_k[k]..self.by_k[k + 1] {
                let p = self.prefix[i];
                out[p.r] = jac.coef[i] * partial;
                if p.own {
                    out[p.r] += jac.own[i] * x[self.p0 + k];
                }
            }
        }
    }

    /// Add `Σ_r w_r ∇g_r ∇g_rᵀ` of the prefix rows to `kkt` (lower triangle, row-major, order
    /// `order`): per prefix length k, `α_k 1 1ᵀ` on p_0 … p_{k−1} (a suffix sum per entry), `β_k`
    /// between p_k and each of them, `γ_k` on p_k. `sums`: scratch.
    fn add_prefix_weighted(
        &self,
        jac: &Jacobian,
        w: &[f64],
        order: usize,
        sums: &mut Vec<f64>,
        kkt: &mut [f64],
    ) {
        let n = self.by_k.len() - 2;
        sums.clear();
        sums.resize(3 * (n + 1), 0.0);
        let (alpha, rest) = sums.split_at_mut(n + 1);
        let (beta, gamma) = rest.split_at_mut(n + 1);
        for (i, p) in self.prefix.iter().enumerate() {
            let (c, o, w) = (jac.coef[i], jac.own[i], w[p.r]);
            alpha[p.k] += w * c * c;
            if p.own {
                beta[p.k] += w * c * o;
                gamma[p.k] += w * o * o;
            }
        }
        let p0 = self.p0;
        // entry (p_i, p_j), i ≥ j: Σ_{k > i} α_k
        let mut suffix = 0.0;
        for i in (0..n).rev() {
            suffix += alpha[i + 1];
            let row = &mut kkt[(p0 + i) * order + p0..(p0 + i) * order + p0 + i + 1];
            for entry in row.iter_mut() {
                *entry += suffix;
            }
        }
        for k in 0..n {
            let row = &mut kkt[(p0 + k) * order + p0..(p0 + k) * order + p0 + k + 1];
            let (before, diagonal) = row.split_at_mut(k);
            for entry in before {
                *entry += beta[k];
            }
            diagonal[0] += gamma[k];
        }
    }

    /// Row r of J, dense (length `out.len()`; tests).
    #[cfg(test)]
    fn dense_row(&self, jac: &Jacobian, r: usize, out: &mut [f64]) {
        out.fill(0.0);
        for idx in self.range(r) {
            out[self.col[idx]] += jac.vals[idx];
        }
        for (i, p) in self.prefix.iter().enumerate().filter(|(_, p)| p.r == r) {
            for v in &mut out[self.p0..self.p0 + p.k] {
                *v += jac.coef[i];
            }
            if p.own {
                out[self.p0 + p.k] += jac.own[i];
            }
        }
    }
}

/// Everything evaluated at one point: g, the rows' gradients, the cost gradient, and the
/// Lagrangian's Hessian in y (dense, column-major, dim × dim).
struct Eval {
    g: Vec<f64>,
    jac: Jacobian,
    grad: Vec<f64>,
    hess: nalgebra::DMatrix<f64>,
    /// The Hessian operator's storage (`hess` is filled from it).
    curv: Curvature,
}

impl Eval {
    /// Storage for `nlp`'s rows on `pat` (zeros).
    fn new(nlp: &Nlp, pat: &Pattern) -> Self {
        Self {
            g: vec![0.0; pat.rows()],
            jac: pat.jacobian(),
            grad: vec![0.0; nlp.dim + nlp.n],
            hess: nalgebra::DMatrix::zeros(nlp.dim, nlp.dim),
            curv: Curvature::default(),
        }
    }
}

/// `first`: also the gradients of the linear rows, which do not change with x (later calls
/// refresh only the SC current rows').
fn evaluate(
    nlp: &Nlp,
    pat: &Pattern,
    x: &[f64],
    z: &[f64],
    ev: &mut Eval,
    row: &mut [f64],
    first: bool,
) {
    let (n, dim) = (nlp.n, nlp.dim);
    let y = &x[..dim];
    ev.grad.fill(0.0);
    nlp.cost_curvature(y, &mut ev.grad[..dim], &mut ev.curv);
    for k in 0..n {
        let m = nlp.mismatch(y, k);
        for (side, sign) in [(0, 1.0), (1, -1.0)] {
            let r = 2 * k + side;
            ev.g[r] = sign * m - x[dim + k];
            if !first {
                continue;
            }
            let range = pat.range(r);
            let vals = &mut ev.jac.vals[range];
            // ∇m_k: i_b, [I_ex], p_k (the pattern of `Pattern::new`), then −a_k.
            let grad = nlp.mismatch_grad(k);
            let used = if nlp.iex.is_some() {
                &grad[..]
            } else {
                &grad[..1]
            };
            for (v, &(_, d)) in vals.iter_mut().zip(used) {
                *v = sign * d;
            }
            let last = vals.len() - 1;
            vals[last - 1] = sign * grad[2].1;
            vals[last] = -1.0;
        }
    }
    let b = 2 * n;
    ev.g[b] = x[dim..].iter().sum::<f64>() - y[nlp.s] - nlp.epsilon;
    if first {
        let vals = &mut ev.jac.vals[pat.range(b)];
        vals[0] = -1.0;
        vals[1..].fill(1.0);
    }
    nlp.ineq_values(y, &mut ev.g[b + 1..]);
    for (i, ineq) in nlp.ineqs.iter().enumerate() {
        let r = b + 1 + i;
        if !first && matches!(ineq, Ineq::Linear { .. }) {
            continue;
        }
        nlp.ineq_gradient(i, y, row);
        // The active rows' curvature enters the Lagrangian's Hessian with their multiplier.
        ev.curv.add_row(nlp, i, y, z[r]);
        for idx in pat.range(r) {
            ev.jac.vals[idx] = row[pat.col[idx]];
        }
        if let Some(slot) = pat.slot[r] {
            let p = pat.prefix[slot];
            // every prefix row has k ≥ 1: its value is p_0's
            ev.jac.coef[slot] = row[nlp.p0];
            if p.own {
                ev.jac.own[slot] = row[nlp.p0 + p.k];
            }
        }
    }
    ev.curv.dense_into(&mut ev.hess);
}

/// Mehrotra's starting point from the first affine step: the slacks and duals it asks for
/// (s + Δs, z + Δz), shifted to be nonnegative (1.5× the most negative), then each by half the
/// pairs' complementarity over the other's sum, so that no pair starts far from the centre. On
/// the bench's 1200 cold instances it took 11–16 % fewer iterations than Gertz and Wright's
/// |s + Δs|, |z + Δz| kept ≥ 1 (at most 15 / 17 / 17 against 17 / 20 / 20); the second shift at
/// 0.1, 0.25, 1 or 2 instead of ½ did no better. (z = 1 as it is was far off for this cost: the
/// slack's price ρ = 10⁴ per kW is what the balance rows' duals must carry; the first steps
/// were 1e-7 long.)
fn mehrotra_start(s: &mut [f64], z: &mut [f64], ds: &[f64], dz: &[f64]) {
    for (v, d) in s.iter_mut().zip(ds).chain(z.iter_mut().zip(dz)) {
        *v += d;
    }
    let lowest = |v: &[f64]| v.iter().copied().fold(f64::MAX, f64::min);
    let (shift_s, shift_z) = ((-1.5 * lowest(s)).max(0.0), (-1.5 * lowest(z)).max(0.0));
    s.iter_mut().for_each(|v| *v += shift_s);
    z.iter_mut().for_each(|v| *v += shift_z);
    let sz: f64 = s.iter().zip(z.iter()).map(|(a, b)| a * b).sum();
    let (sum_s, sum_z) = (s.iter().sum::<f64>(), z.iter().sum::<f64>());
    let (centre_s, centre_z) = (0.5 * sz / sum_z, 0.5 * sz / sum_s);
    // positive in theory; the floor only guards a point where both shifts vanish
    s.iter_mut().for_each(|v| *v = (*v + centre_s).max(1e-8));
    z.iter_mut().for_each(|v| *v = (*v + centre_z).max(1e-8));
}

/// The largest α ≤ 1 keeping `v + α dv` at least `1 − STEP_FRACTION` of v (v > 0).
fn step_to_zero(v: &[f64], dv: &[f64]) -> f64 {
    v.iter().zip(dv).fold(1.0f64, |a, (&v, &dv)| {
        if dv < 0.0 {
            a.min(-STEP_FRACTION * v / dv)
        } else {
            a
        }
    })
}

/// The Newton system with the epigraph variables a eliminated. Only the mismatch rows
/// `±m_k − a_k ≤ 0` (weights w₁, w₂) and the balance row `Σ a − s − ε ≤ 0` (w_b) hold a, so its
/// block is `D + w_b 11ᵀ` (D = diag(w₁ + w₂)), inverted in closed form (Sherman–Morrison), and the
/// Schur complement onto y is `Σ_k 4 w₁w₂/(w₁+w₂) ∇m_k∇m_kᵀ + β (u + e_s)(u + e_s)ᵀ` with
/// `β = w_b / (1 + w_b Σ 1/d_k)`, `u = Σ_k (w₂ − w₁)/(w₁ + w₂) ∇m_k`: every term bounded as the
/// weights grow (near the end they span ≈ 10²⁰), where the textbook `A − B D⁻¹ Bᵀ` cancels
/// huge terms. The Cholesky factorisation is then of order dim (13 at N = 10 for MPC+) instead
/// of dim + N: the factorisation was a fifth of an iteration.
struct Condensed {
    /// 1 / d_k per step, d_k = w₁ + w₂ + ρ (ρ: [`Condensed::a_regularisation`]).
    q: Vec<f64>,
    /// (w₂ − w₁) / d_k per step.
    cq: Vec<f64>,
    beta: f64,
    /// u + e_s (dim).
    u: Vec<f64>,
    /// Scratch of [`Pattern::add_prefix_weighted`] (the Newton matrix's other rows).
    sums: Vec<f64>,
}

impl Condensed {
    fn new(n: usize) -> Self {
        Self {
            q: vec![0.0; n],
            cq: vec![0.0; n],
            beta: 0.0,
            u: Vec::new(),
            sums: Vec::new(),
        }
    }

    /// The diagonal added to the a block, as to the y block's (relative to its largest entry):
    /// a step whose two rows have lost their weight keeps a finite Δa_k.
    fn a_regularisation(n: usize, w: &[f64]) -> f64 {
        let w_b = w[2 * n];
        REGULARISATION * (0..n).fold(1.0f64, |b, k| b.max(w[2 * k] + w[2 * k + 1] + w_b))
    }

    /// Add the condensed mismatch and balance rows to `kkt` (lower triangle, row-major, dim ×
    /// dim), from the rows' weights `w` (the order of the module doc).
    fn assemble(&mut self, nlp: &Nlp, w: &[f64], kkt: &mut [f64]) {
        let (n, dim) = (nlp.n, nlp.dim);
        self.u.clear();
        self.u.resize(dim, 0.0);
        let mut sum_q = 0.0;
        let w_b = w[2 * n];
        let rho = Self::a_regularisation(n, w);
        for k in 0..n {
            let (w1, w2) = (w[2 * k], w[2 * k + 1]);
            let d = w1 + w2 + rho;
            self.q[k] = 1.0 / d;
            self.cq[k] = (w2 - w1) / d;
            sum_q += self.q[k];
            // (w₁ + w₂) − (w₂ − w₁)² / d, without the cancellation
            let e = 4.0 * w1 * (w2 / d) + rho * ((w1 + w2) / d);
            let grad = nlp.mismatch_grad(k);
            for (a, &(ca, ga)) in grad.iter().enumerate() {
                self.u[ca] += self.cq[k] * ga;
                for &(cb, gb) in &grad[..=a] {
                    // I_ex's entry may be a zero at index 0 (MPC−): any order of the pair then
                    let (hi, lo) = (ca.max(cb), ca.min(cb));
                    kkt[hi * dim + lo] += e * ga * gb;
                }
            }
        }
        self.beta = w_b / (1.0 + w_b * sum_q);
        self.u[nlp.s] += 1.0;
        for i in 0..dim {
            let bu = self.beta * self.u[i];
            for (entry, &uj) in kkt[i * dim..i * dim + i + 1].iter_mut().zip(&self.u) {
                *entry += bu * uj;
            }
        }
    }

    /// Solve the full Newton system for `(Δy, Δa)` in place (`x`: the right-hand side, dim + N)
    /// with the factor of the condensed matrix.
    fn solve(&self, nlp: &Nlp, factor: &[f64], x: &mut [f64]) {
        let (n, dim) = (nlp.n, nlp.dim);
        let (y, a) = x.split_at_mut(dim);
        // the right-hand side condensed: r_y − V (D + w_b 11ᵀ)⁻¹ r_a, V's column k being
        // (w₂ − w₁) ∇m_k − w_b e_s
        let tau: f64 = self.q.iter().zip(a.iter()).map(|(q, t)| q * t).sum();
        for (k, (t, cq)) in a.iter().zip(&self.cq).enumerate() {
            let coef = cq * (t - self.beta * tau);
            for (j, g) in nlp.mismatch_grad(k) {
                y[j] -= coef * g;
            }
        }
        y[nlp.s] += self.beta * tau;
        cholesky_solve(factor, dim, y);
        // Δa = (D + w_b 11ᵀ)⁻¹ (r_a − Vᵀ Δy)
        for (k, (t, (cq, q))) in a.iter_mut().zip(self.cq.iter().zip(&self.q)).enumerate() {
            let dm: f64 = nlp.mismatch_grad(k).iter().map(|&(j, g)| g * y[j]).sum();
            *t -= cq / q * dm;
        }
        let tau: f64 = self.q.iter().zip(a.iter()).map(|(q, t)| q * t).sum();
        let shift = self.beta * (y[nlp.s] - tau);
        for (t, q) in a.iter_mut().zip(&self.q) {
            *t = q * (*t + shift);
        }
        debug_assert_eq!(a.len(), n);
    }
}

/// The Newton matrix `∇²L + Jᵀ W J` (W = Z S⁻¹, the rows' weights `w`) condensed onto y
/// ([`Condensed`]) into `kkt` (dim × dim), Cholesky-factorised in place; false if it is not
/// numerically positive definite.
fn newton_matrix(
    nlp: &Nlp,
    pat: &Pattern,
    ev: &Eval,
    w: &[f64],
    cond: &mut Condensed,
    kkt: &mut [f64],
) -> bool {
    let dim = nlp.dim;
    assemble_newton(nlp, pat, ev, w, cond, kkt);
    let biggest = (0..dim).fold(1.0f64, |b, j| b.max(kkt[j * dim + j]));
    for j in 0..dim {
        kkt[j * dim + j] += REGULARISATION * biggest;
    }
    cholesky(kkt, dim, 1e-300)
}

/// [`newton_matrix`] before its regularisation and factorisation.
fn assemble_newton(
    nlp: &Nlp,
    pat: &Pattern,
    ev: &Eval,
    w: &[f64],
    cond: &mut Condensed,
    kkt: &mut [f64],
) {
    let dim = nlp.dim;
    kkt.copy_from_slice(ev.hess.as_slice()); // symmetric: row-major = column-major
    cond.assemble(nlp, w, kkt);
    // The other rows hold y only. Lower triangle only (row-major: row ≥ column); each row's
    // columns are increasing.
    for (r, &w_r) in w.iter().enumerate().skip(2 * nlp.n + 1) {
        let range = pat.range(r);
        let (cols, vals) = (&pat.col[range.clone()], &ev.jac.vals[range]);
        for (a, (&ca, &ja)) in cols.iter().zip(vals).enumerate() {
            let va = w_r * ja;
            let row = &mut kkt[ca * dim..ca * dim + ca + 1];
            for (&cb, &jb) in cols[..=a].iter().zip(&vals[..=a]) {
                row[cb] += va * jb;
            }
        }
    }
    pat.add_prefix_weighted(&ev.jac, w, dim, &mut cond.sums, kkt);
}

/// The start: y as given; a_k just above |m_k|; slacks at least 1, duals 1. Returns x, its
/// evaluation (and the row buffer), s and z.
///
/// I_ex starts at the middle of its box and its two rows' slacks (`exact`) are their exact
/// distances to the bounds (linear rows, so they stay exact), so the steps keep I_ex strictly
/// inside: below I_ex,min the cost λ2 N / I_ex² steepens without bound (its gradient ≈ 10⁸ at
/// 0.1 A) and iterates that went there stalled with exploding duals (35–50 iterations; one
/// instance of the bench's 400 per preset went on to Clarabel). The rule-based amplitude clamped
/// 5 % inside the box instead of the middle: 10 % more iterations on the MPC+ cold instances.
#[allow(clippy::type_complexity)]
fn start(
    nlp: &Nlp,
    pat: &Pattern,
    y_start: &[f64],
    exact: std::ops::Range<usize>,
) -> (Vec<f64>, Eval, Vec<f64>, Vec<f64>, Vec<f64>) {
    let (n, dim) = (nlp.n, nlp.dim);
    let mut x = vec![0.0; dim + n];
    x[..dim].copy_from_slice(y_start);
    if let Some((j, lo, hi)) = nlp.i_ex_box() {
        x[j] = 0.5 * (lo + hi);
    }
    for k in 0..n {
        x[dim + k] = nlp.mismatch(&x[..dim], k).abs() + 1.0;
    }
    let mut ev = Eval::new(nlp, pat);
    let mut row = vec![0.0; dim];
    let z = vec![1.0; pat.rows()];
    evaluate(nlp, pat, &x, &z, &mut ev, &mut row, true);
    let mut s: Vec<f64> = ev.g.iter().map(|g| (-g).max(1.0)).collect();
    keep_exact(&mut s, &ev.g, exact);
    (x, ev, row, s, z)
}

/// The I_ex rows' slacks set to their exact distances to the bounds.
fn keep_exact(s: &mut [f64], g: &[f64], exact: std::ops::Range<usize>) {
    s[exact.clone()]
        .iter_mut()
        .zip(&g[exact])
        .for_each(|(s, g)| *s = -g)
}

/// Where an iteration stands: μ = sᵀz / m and the convergence tests.
struct Progress {
    mu: f64,
    /// Rows and complementarity converged (the dual residual perhaps not).
    settled: bool,
    converged: bool,
    /// Close enough to offer the iterate to the polish (from the second iteration on).
    near: bool,
}

fn progress(
    nlp: &Nlp,
    ev: &Eval,
    r_d: &[f64],
    r_p: &[f64],
    s: &[f64],
    z: &[f64],
    iteration: u32,
) -> Progress {
    let m = s.len();
    let mu = s.iter().zip(z).map(|(s, z)| s * z).sum::<f64>() / m as f64;
    let scale = nlp.gradient_scale(&ev.grad[..nlp.dim]);
    let primal_ok = r_p
        .iter()
        .zip(s)
        .all(|(r, s)| r.abs() <= TOL_PRIMAL * (1.0 + s));
    let dual_ok = r_d.iter().all(|r| r.abs() <= TOL_DUAL_REL * scale);
    // Complementarity and rows converged: the active set reads plainly even where the dual
    // residual has stalled above its tolerance (rounding in the ill-conditioned Newton
    // matrix: at N = 100 it stayed at 10⁻⁵…10⁻² relative for 30 iterations while μ fell to
    // 10⁻²¹, and 2 % of the bench's cold instances ran out of iterations), so it is offered
    // as converged once; refused, the iterations go on.
    let settled = primal_ok && mu <= TOL_GAP_REL * scale;
    let near = iteration > 0
        && mu <= PROBE_GAP_REL * scale
        && r_p
            .iter()
            .zip(s)
            .all(|(r, s)| r.abs() <= PROBE_PRIMAL * (1.0 + s));
    Progress {
        mu,
        settled,
        converged: settled && dual_ok,
        near,
    }
}

/// One step length for all (the nonlinear rows couple primal and dual), inside the cost's
/// domain; halved while the point leaves it (rounding at the boundary). `trial`: the new x.
#[allow(clippy::too_many_arguments)]
fn step_length(
    nlp: &Nlp,
    x: &[f64],
    dx: &[f64],
    s: &[f64],
    ds: &[f64],
    z: &[f64],
    dz: &[f64],
    trial: &mut [f64],
) -> Result<f64, Failure> {
    let dim = nlp.dim;
    let mut alpha = step_to_zero(s, ds)
        .min(step_to_zero(z, dz))
        .min(nlp.step_to_boundary(&x[..dim], &dx[..dim], STEP_FRACTION));
    loop {
        for j in 0..x.len() {
            trial[j] = x[j] + alpha * dx[j];
        }
        if nlp.in_domain(&trial[..dim]) {
            return Ok(alpha);
        }
        alpha *= 0.5;
        if alpha < 1e-12 {
            return Err(Failure::Numerical);
        }
    }
}

/// Solve the step's problem from `y_start` (in the domain: every E_k > 0, I_ex > 0). `accept` is
/// offered the converged point and, before it, every iterate near enough to be worth a look
/// (mean complementarity within `PROBE_GAP_REL`, rows within `PROBE_PRIMAL`): the first value
/// it returns ends the solve, with the iterations spent.
pub fn solve<T>(
    nlp: &Nlp,
    y_start: &[f64],
    mut accept: impl FnMut(&Iterate) -> Option<T>,
) -> Result<(T, u32), Failure> {
    let (n, dim) = (nlp.n, nlp.dim);
    let nx = dim + n;
    let pat = Pattern::new(nlp);
    let m = pat.rows();

    let exact = nlp.i_ex_box().map_or(0..0, |_| m - 2..m);
    let (mut x, mut ev, mut row, mut s, mut z) = start(nlp, &pat, y_start, exact.clone());
    // The I_ex rows' slacks: their distances to the bounds (`start`).
    let keep_exact = |s: &mut [f64], g: &[f64]| keep_exact(s, g, exact.clone());

    // The Newton matrix in y alone (the epigraph variables a eliminated: `Condensed`).
    let mut kkt = vec![0.0; dim * dim];
    let mut cond = Condensed::new(n);
    let (mut r_d, mut r_p) = (vec![0.0; nx], vec![0.0; m]);
    let (mut dx, mut ds, mut dz) = (vec![0.0; nx], vec![0.0; m], vec![0.0; m]);
    let (mut dx_aff, mut ds_aff, mut dz_aff) = (vec![0.0; nx], vec![0.0; m], vec![0.0; m]);
    let mut w = vec![0.0; m];
    let mut r_c = vec![0.0; m];
    let mut trial = vec![0.0; nx];

    let mut offered_settled = false;
    for iteration in 0..MAX_ITER {
        // Residuals: r_d = ∇f + Jᵀz, r_p = g + s, μ = sᵀz / m.
        r_d.copy_from_slice(&ev.grad);
        pat.add_transpose_times(&ev.jac, &z, &mut r_d);
        for r in 0..m {
            r_p[r] = ev.g[r] + s[r];
        }
        let Progress {
            mu,
            settled,
            converged,
            near,
        } = progress(nlp, &ev, &r_d, &r_p, &s, &z, iteration);
        if converged || near {
            let first_settled = settled && !offered_settled;
            offered_settled |= settled;
            let iterate = Iterate {
                y: &x[..dim],
                slack: &s,
                dual: &z,
                converged: converged || first_settled,
            };
            if let Some(t) = accept(&iterate) {
                return Ok((t, iteration));
            }
            if converged {
                return Err(Failure::Refused);
            }
        }
        if !(mu.is_finite() && r_d.iter().all(|v| v.is_finite())) {
            return Err(Failure::Numerical);
        }

        // Newton matrix ∇²L + Jᵀ W J (W = Z S⁻¹) condensed onto y, factorised once for both
        // directions.
        for ((w, z), s) in w.iter_mut().zip(&z).zip(&s) {
            *w = z / s;
        }
        if !newton_matrix(nlp, &pat, &ev, &w, &mut cond, &mut kkt) {
            return Err(Failure::Numerical);
        }

        // One direction for a complementarity target r_c (s∘z − σμ + corrections):
        // (∇²L + JᵀWJ) Δx = −r_d − Jᵀ S⁻¹ (Z r_p − r_c), Δs = −r_p − J Δx, Δz = −S⁻¹ (r_c + Z Δs).
        let direction = |r_c: &[f64], dx: &mut [f64], ds: &mut [f64], dz: &mut [f64]| {
            for (d, r) in dx.iter_mut().zip(&r_d) {
                *d = -r;
            }
            // −Jᵀ S⁻¹ (Z r_p − r_c), with Δs as the row buffer
            for r in 0..m {
                ds[r] = -(z[r] * r_p[r] - r_c[r]) / s[r];
            }
            pat.add_transpose_times(&ev.jac, ds, dx);
            cond.solve(nlp, &kkt, dx);
            pat.times(&ev.jac, dx, ds);
            for r in 0..m {
                ds[r] = -r_p[r] - ds[r];
                dz[r] = -(r_c[r] + z[r] * ds[r]) / s[r];
            }
        };

        // Predictor (affine scaling), then Mehrotra's centring and second-order correction.
        for r in 0..m {
            r_c[r] = s[r] * z[r];
        }
        direction(&r_c, &mut dx_aff, &mut ds_aff, &mut dz_aff);
        if iteration == 0 {
            mehrotra_start(&mut s, &mut z, &ds_aff, &dz_aff);
            keep_exact(&mut s, &ev.g);
            evaluate(nlp, &pat, &x, &z, &mut ev, &mut row, false);
            continue;
        }
        let alpha_aff = step_to_zero(&s, &ds_aff).min(step_to_zero(&z, &dz_aff));
        let mu_aff = (0..m)
            .map(|r| (s[r] + alpha_aff * ds_aff[r]) * (z[r] + alpha_aff * dz_aff[r]))
            .sum::<f64>()
            / m as f64;
        let sigma = (mu_aff / mu).clamp(0.0, 1.0).powi(3);
        for r in 0..m {
            r_c[r] = s[r] * z[r] + ds_aff[r] * dz_aff[r] - sigma * mu;
        }
        direction(&r_c, &mut dx, &mut ds, &mut dz);

        let alpha = step_length(nlp, &x, &dx, &s, &ds, &z, &dz, &mut trial)?;
        x.copy_from_slice(&trial);
        for r in 0..m {
            s[r] += alpha * ds[r];
            z[r] += alpha * dz[r];
        }
        evaluate(nlp, &pat, &x, &z, &mut ev, &mut row, false);
    }
    Err(Failure::MaxIterations)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::params::MpcParams;
    use crate::control::problem::StepData;
    use crate::control::solvers::search::{Polisher, cold_start};

    /// The rows' gradients as [`Pattern`] stores them are the NLP's; the condensed Newton system
    /// solves the full one, (Δy, Δa), against a dense LU of the full matrix (order dim + N, the y
    /// block regularised as the condensed one), seeded: with the weights within 10^±2 the solutions
    /// agree; spread over 10^±10 as at the end of a solve, the backward error stays small (at this
    /// seed at most 7e-12, the dense LU's 1e-16; the interior point needs directions, not exact
    /// solves, and took the same iterations on the bench's 1200 cold instances as with the full
    /// system).
    #[test]
    fn the_condensed_newton_system_solves_the_full_one() {
        let seed = 0x5EED_u64;
        println!("seed {seed:#x}");
        let mut state = seed;
        let mut uniform = |lo: f64, hi: f64| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            lo + (hi - lo) * ((state >> 11) as f64 / (1u64 << 53) as f64)
        };
        for (preset, params) in [
            ("MPC−", MpcParams::mpc_minus()),
            ("MPC+ 0.05 Hz", MpcParams::mpc_plus_0p05hz()),
        ] {
            for trial in 0..20 {
                let d = StepData {
                    t: uniform(0.0, 2000.0),
                    p_demand_kw: uniform(-120.0, 150.0),
                    soc_b: uniform(0.25, 0.85),
                    v_sc: uniform(330.0, 612.0),
                    r_s_hat: uniform(0.03, 0.09),
                };
                let nlp = Nlp::new(&params, &d);
                let pat = Pattern::new(&nlp);
                let (n, dim, m) = (nlp.n, nlp.dim, pat.rows());
                let nx = dim + n;
                let mut x = vec![0.0; nx];
                x[..dim].copy_from_slice(&cold_start(&params, &nlp, &d).y);
                let mut ev = Eval::new(&nlp, &pat);
                let z = vec![1.0; m];
                evaluate(&nlp, &pat, &x, &z, &mut ev, &mut vec![0.0; dim], true);
                // even trials: weights within 10^±2 (well conditioned: the solutions must agree);
                // odd: 10^±10, as at the end of a solve (only the backward error is bounded)
                let decades = if trial % 2 == 0 { 2.0 } else { 10.0 };
                let w: Vec<f64> = (0..m)
                    .map(|_| 10f64.powf(uniform(-decades, decades)))
                    .collect();
                let rhs: Vec<f64> = (0..nx).map(|_| uniform(-1.0, 1.0)).collect();

                let mut kkt = vec![0.0; dim * dim];
                let mut cond = Condensed::new(n);
                assert!(newton_matrix(&nlp, &pat, &ev, &w, &mut cond, &mut kkt));
                let mut condensed = rhs.clone();
                cond.solve(&nlp, &kkt, &mut condensed);

                // the full matrix, as the condensed one before its factorisation
                let mut full = nalgebra::DMatrix::<f64>::zeros(nx, nx);
                full.view_mut((0, 0), (dim, dim)).copy_from(&ev.hess);
                let mut grad = vec![0.0; nx];
                // the pattern's rows are the NLP's gradients
                let mut expected = vec![0.0; dim];
                for (i, r) in (2 * n + 1..m).enumerate() {
                    pat.dense_row(&ev.jac, r, &mut grad);
                    nlp.ineq_gradient(i, &x[..dim], &mut expected);
                    assert_eq!(grad[..dim], expected[..], "{preset}: row {i}");
                }
                for (r, &w_r) in w.iter().enumerate() {
                    pat.dense_row(&ev.jac, r, &mut grad);
                    let grad = nalgebra::DVector::from_column_slice(&grad);
                    full += w_r * &grad * grad.transpose();
                }
                // the regularisation of `newton_matrix`: relative to the condensed diagonal
                let mut plain = vec![0.0; dim * dim];
                assemble_newton(&nlp, &pat, &ev, &w, &mut Condensed::new(n), &mut plain);
                let biggest = (0..dim).fold(1.0f64, |b, j| b.max(plain[j * dim + j]));
                for j in 0..dim {
                    full[(j, j)] += REGULARISATION * biggest;
                }
                for k in 0..n {
                    full[(dim + k, dim + k)] += Condensed::a_regularisation(n, &w);
                }
                // backward error ‖K x − b‖ / (‖K‖ ‖x‖ + ‖b‖): what a stable solve guarantees
                // (the matrix's condition number, ≈ 10²⁰ here, bounds only the forward error)
                let b = nalgebra::DVector::from_column_slice(&rhs);
                let backward = |x: &nalgebra::DVector<f64>| {
                    (&full * x - &b).amax() / (full.amax() * x.amax() + b.amax())
                };
                let reference = full
                    .clone()
                    .lu()
                    .solve(&b)
                    .expect("a regular Newton matrix");
                let ours = backward(&nalgebra::DVector::from_column_slice(&condensed));
                let dense = backward(&reference);
                assert!(
                    ours <= 1e-10,
                    "{preset} trial {trial}: backward error {ours:e} (dense LU {dense:e})"
                );
                if trial % 2 == 0 {
                    let error = condensed
                        .iter()
                        .zip(reference.iter())
                        .fold(0.0f64, |e, (a, b)| e.max((a - b).abs()));
                    assert!(
                        error <= 1e-9 * reference.amax(),
                        "{preset} trial {trial}: |condensed − dense| = {error:e}"
                    );
                }
            }
        }
    }

    /// Two of the bench's cold instances (MPC+ 0.05 Hz, N = 10) on which the iterates once took
    /// I_ex below I_ex,min, where λ2 N / I_ex² is steep: the duals exploded and the solve stalled
    /// (35 iterations on the first; the second never converged and went on to Clarabel). Now
    /// every iterate offered keeps I_ex inside its box and the polished optimum comes within 25
    /// (14 and 14 at this writing).
    #[test]
    fn i_ex_stays_inside_its_box_and_the_stalled_instances_converge() {
        let params = MpcParams::mpc_plus_0p05hz();
        let instances = [
            (
                1799.3219043403108,
                12.56872779644118,
                0.10838918666995331,
                417.6381677060617,
                0.07781887558367076,
            ),
            (
                1150.6805758210614,
                -102.1869673859163,
                0.7298077275574568,
                620.814250287626,
                0.03397789318066397,
            ),
        ];
        for (t, p_demand_kw, soc_b, v_sc, r_s_hat) in instances {
            let d = StepData {
                t,
                p_demand_kw,
                soc_b,
                v_sc,
                r_s_hat,
            };
            let nlp = Nlp::new(&params, &d);
            let (j, lo, hi) = nlp.i_ex_box().expect("optimised injection");
            let y0 = cold_start(&params, &nlp, &d).y;
            let mut kkt_solves = 0;
            let mut polisher = Polisher::new(&nlp, &mut kkt_solves);
            let mut offered = Vec::new();
            let solved = solve(&nlp, &y0, |it| {
                offered.push(it.y[j]);
                polisher.offer(it)
            });
            let ((cert, _), iterations) = solved.expect("a certified optimum");
            println!("t = {t}: {iterations} iterations, I_ex offered {offered:?}");
            assert!(iterations <= 25, "t = {t}: {iterations} iterations");
            assert!(!offered.is_empty());
            for i_ex in offered {
                assert!(
                    lo < i_ex && i_ex < hi,
                    "t = {t}: I_ex = {i_ex} outside [{lo}, {hi}]"
                );
            }
            let i_ex = cert.y[j];
            assert!(
                lo - 1e-9 <= i_ex && i_ex <= hi + 1e-9,
                "certified I_ex = {i_ex}"
            );
        }
    }
}
