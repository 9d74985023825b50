//! One MPC step as a smooth problem in the paper's own variables (FORMULATION.md, "Polish and
//! warm path"): `y = (i_b, [I_ex], p_0 … p_{N−1}, s)` with the SC energy substituted
//! (`E_k = E_0 − T_s Σ_{j<k} p_j`, `v_k = √(2000 E_k / C)`), so the cost and every constraint are
//! explicit functions of y with exact first and second derivatives. `solvers/active_set.rs` solves its
//! KKT conditions on a fixed active set.
//!
//! Units: i_b, I_ex in A; p_k, s, m_k in kW; E in kJ; v in V; the cost J in W-equivalent cost
//! units (the same J as `Plan::evaluate`).

use nalgebra::DMatrix;

use super::{StepData, cosines_into, sc_voltage_bounds, soc_b_bounds, v_ref};
use crate::control::params::{Injection, MpcParams};

/// An inequality `g(y) ≤ 0`.
#[derive(Debug, Clone)]
pub enum Ineq {
    /// `aᵀy − b ≤ 0`, a sparse.
    Linear { a: Vec<(usize, f64)>, b: f64 },
    /// SC current bound at step k ≥ 1 (FORMULATION.md): upper `p_k − i_lim v_k / 1000 ≤ 0`
    /// (i_lim = i_SC,max), lower `i_lim v_k / 1000 − p_k ≤ 0` (i_lim = i_SC,min).
    ScCurrent { k: usize, i_lim: f64, upper: bool },
}

/// The problem data of one step.
#[derive(Debug, Clone)]
pub struct Nlp {
    pub n: usize,
    /// Index of I_ex in y (optimised injection only).
    pub iex: Option<usize>,
    /// Index of p_0 in y; p_k is at `p0 + k`.
    pub p0: usize,
    /// Index of the balance slack s in y (the last one).
    pub s: usize,
    pub dim: usize,
    ts: f64,
    r_s: f64,
    /// R_SC (1000 / v_0)²: step-0 SC loss per kW² (v_0 is data).
    beta0: f64,
    /// R_SC · 10⁶ / κ: the SC loss at k ≥ 1 is `alpha p_k² / E_k`.
    alpha: f64,
    /// κ = 2000 / C (V² per kJ): `v² = κ E`.
    kappa: f64,
    lambda1: f64,
    v_ref: f64,
    /// N λ2 (optimised injection), else 0.
    n_lambda2: f64,
    rho: f64,
    pub epsilon: f64,
    e0: f64,
    p_d: f64,
    /// V_b / 1000 (kW per A).
    kb: f64,
    c: Vec<f64>,
    /// I_ex as data (fixed mode), else 0.
    i_fixed: f64,
    /// Inequalities in the order of the conic rows they correspond to (`conic.rs`): s ≥ 0, the
    /// SC SoC band, the step-0 SC current, the SC current k ≥ 1, the battery current, the battery
    /// SoC band, the I_ex bounds.
    pub ineqs: Vec<Ineq>,
}

/// Writes the rows in order over the previous step's: the same parameters give the same rows
/// (kinds, order, sparsity), only their values change, so a refresh allocates nothing (at
/// N = 100 building the O(N²) SC band entries afresh was a third of a warm step).
struct RowWriter<'a> {
    ineqs: &'a mut Vec<Ineq>,
    next: usize,
}

impl RowWriter<'_> {
    fn linear(&mut self, a: impl Iterator<Item = (usize, f64)>, b: f64) {
        match self.ineqs.get_mut(self.next) {
            Some(Ineq::Linear { a: old_a, b: old_b }) => {
                old_a.clear();
                old_a.extend(a);
                *old_b = b;
            }
            _ => {
                self.ineqs.truncate(self.next);
                self.ineqs.push(Ineq::Linear { a: a.collect(), b });
            }
        }
        self.next += 1;
    }

    fn sc_current(&mut self, k: usize, i_lim: f64, upper: bool) {
        let row = Ineq::ScCurrent { k, i_lim, upper };
        match self.ineqs.get_mut(self.next) {
            Some(old) => *old = row,
            None => self.ineqs.push(row),
        }
        self.next += 1;
    }

    fn finish(self) {
        self.ineqs.truncate(self.next);
    }
}

/// ∇²L of the smooth problem as an operator. Its p-block (N × N) is dense, but it is a sum of
/// suffix sums (the terms in E_k = E_0 − T_s Σ_{j<k} p_j), a diagonal and rank-one couplings, so
/// a product costs O(N) where the dense matrix has N² entries: the active-set Newton step needs
/// H only on the d columns of its reduction (`solvers/active_set.rs`), a handful at N = 100.
#[derive(Debug, Clone, Default)]
pub struct Curvature {
    n: usize,
    p0: usize,
    dim: usize,
    iex: Option<usize>,
    /// The p-block's entry (j, l) from the E_k terms is `suffix[max(j, l)]`.
    suffix: Vec<f64>,
    /// The p-block's diagonal beyond that: 2β0 (k = 0), 2α / E_k (k ≥ 1).
    diag: Vec<f64>,
    /// `cross[k]` at the entries (j, k) and (k, j) for every j < k (∂²g_k/∂p_k∂E_k · ∂E_k/∂p_j).
    cross: Vec<f64>,
    /// i_b and I_ex: (i_b, i_b), (i_b, I_ex), (I_ex, I_ex).
    h_bb: f64,
    h_be: f64,
    h_ee: f64,
    /// Constant blocks (first index, size k, value h): h on every entry (j, l) with j, l in
    /// first..first + k (the SC current rows' λ ∇²g, p_0 .. p_{k−1}).
    blocks: Vec<(usize, usize, f64)>,
    /// Scratch of [`Curvature::dense_into`]: the blocks' values summed per size.
    block_sums: Vec<f64>,
}

impl Curvature {
    /// Add `weight · ∇²g_i` of a nonlinear row (an SC current bound; linear rows add nothing).
    pub fn add_row(&mut self, nlp: &Nlp, i: usize, y: &[f64], weight: f64) {
        self.blocks.extend(nlp.ineq_curvature(i, y, weight));
    }

    /// `out = H v`.
    pub fn apply(&self, v: &[f64], out: &mut [f64]) {
        let (n, p0) = (self.n, self.p0);
        // y = (i_b, [I_ex], p_0 … p_{N−1}, s): every entry assigned below, s has no curvature
        out[p0 + n] = 0.0;
        out[0] = self.h_bb * v[0];
        if let Some(j) = self.iex {
            out[0] += self.h_be * v[j];
            out[j] = self.h_be * v[0] + self.h_ee * v[j];
        }
        if n > 0 {
            let (vp, op) = (&v[p0..p0 + n], &mut out[p0..p0 + n]);
            // forward: prefix sums P_j = Σ_{l<j} v_l; backward: Q_j = Σ_{l>j} suffix[l] v_l and
            // R_j = Σ_{k>j} cross[k] v_k.
            let mut prefix = 0.0;
            for j in 0..n {
                op[j] = (self.suffix[j] + self.cross[j]) * prefix
                    + (self.suffix[j] + self.diag[j]) * vp[j];
                prefix += vp[j];
            }
            let (mut q, mut r) = (0.0, 0.0);
            for j in (0..n).rev() {
                op[j] += q + r;
                q += self.suffix[j] * vp[j];
                r += self.cross[j] * vp[j];
            }
        }
        for &(first, k, h) in &self.blocks {
            let sum: f64 = v[first..first + k].iter().sum();
            for o in &mut out[first..first + k] {
                *o += h * sum;
            }
        }
    }

    /// The dense matrix (overwritten; size dim × dim), entry by entry from the same pieces
    /// (the interior point factorises it; [`Curvature::apply`] is checked against it).
    pub fn dense_into(&mut self, hess: &mut DMatrix<f64>) {
        let (dim, n, p0) = (self.dim, self.n, self.p0);
        let h = hess.as_mut_slice();
        h.fill(0.0);
        h[0] = self.h_bb;
        if let Some(j) = self.iex {
            h[j * dim] = self.h_be;
            h[j] = self.h_be;
            h[j * dim + j] = self.h_ee;
        }
        for l in 0..n {
            let col = &mut h[(p0 + l) * dim + p0..(p0 + l) * dim + p0 + n];
            // suffix[max(j, l)]: two plain loops (the `max` kept it from vectorising)
            let (before, after) = col.split_at_mut(l);
            before.fill(self.suffix[l]);
            after.copy_from_slice(&self.suffix[l..n]);
            col[l] += self.diag[l];
            for v in &mut col[..l] {
                *v += self.cross[l];
            }
            for j in 0..l {
                h[(p0 + j) * dim + p0 + l] += self.cross[l];
            }
        }
        // The blocks all start at p_0 (the SC current rows'): nested from that corner, summed
        // per size and added in O(N²) (block by block it was O(N³): at N = 100 the SC current
        // rows' curvature was most of an interior-point iteration).
        self.block_sums.clear();
        self.block_sums.resize(n + 1, 0.0);
        for &(first, k, h) in &self.blocks {
            debug_assert_eq!(first, p0);
            self.block_sums[k] += h;
        }
        add_nested_blocks(hess, p0, &self.block_sums);
    }
}

/// `Σ_k sums[k]` added to every entry (j, l) of `hess` with j, l in first..first + k: nested
/// blocks from one corner, in O(N²) by suffix sums.
fn add_nested_blocks(hess: &mut DMatrix<f64>, first: usize, sums: &[f64]) {
    let dim = hess.nrows();
    let mut suffix = 0.0;
    // entry (j, l) gets Σ_{k > max(j, l)} sums[k]: row / column i = max(j, l) in turn
    for i in (0..sums.len().saturating_sub(1)).rev() {
        suffix += sums[i + 1];
        let (c, slice) = (first + i, hess.as_mut_slice());
        for v in &mut slice[c * dim + first..c * dim + first + i + 1] {
            *v += suffix;
        }
        for l in first..first + i {
            slice[l * dim + c] += suffix;
        }
    }
}

/// `h` added to every entry (j, l) of `hess` with j, l in first..first + k (the tests'
/// reference).
#[cfg(test)]
fn add_block(hess: &mut DMatrix<f64>, first: usize, k: usize, h: f64) {
    let dim = hess.nrows();
    for l in first..first + k {
        for v in &mut hess.as_mut_slice()[l * dim + first..l * dim + first + k] {
            *v += h;
        }
    }
}

impl Nlp {
    pub fn new(prm: &MpcParams, d: &StepData) -> Self {
        let mut nlp = Self {
            n: 0,
            iex: None,
            p0: 0,
            s: 0,
            dim: 0,
            ts: 0.0,
            r_s: 0.0,
            beta0: 0.0,
            alpha: 0.0,
            kappa: 0.0,
            lambda1: 0.0,
            v_ref: 0.0,
            n_lambda2: 0.0,
            rho: 0.0,
            epsilon: 0.0,
            e0: 0.0,
            p_d: 0.0,
            kb: 0.0,
            c: Vec::new(),
            i_fixed: 0.0,
            ineqs: Vec::new(),
        };
        nlp.refresh(prm, d);
        nlp
    }

    /// This step's problem in place of the previous one's: every field recomputed, the rows'
    /// storage reused ([`RowWriter`]).
    pub fn refresh(&mut self, prm: &MpcParams, d: &StepData) {
        let l = &prm.limits;
        let n = prm.horizon;
        let optimised = matches!(prm.injection, Injection::Optimised { .. });
        let iex = optimised.then_some(1);
        let p0 = if optimised { 2 } else { 1 };
        let s = p0 + n;
        cosines_into(prm, d.t, &mut self.c);
        let c = &self.c;
        let i_fixed = match prm.injection {
            Injection::Fixed { i_ex, .. } => i_ex,
            _ => 0.0,
        };
        let n_lambda2 = match prm.injection {
            Injection::Optimised { lambda2, .. } => n as f64 * lambda2,
            _ => 0.0,
        };
        let kappa = 2000.0 / l.c_sc;
        let e0 = d.v_sc * d.v_sc / kappa;
        let ts = prm.ts;

        // 6N + 3 rows, + 2 for an optimised I_ex (the layout `row_one_step_earlier` knows).
        let mut rows = RowWriter {
            ineqs: &mut self.ineqs,
            next: 0,
        };
        rows.linear([(s, -1.0)].into_iter(), 0.0);
        // SC SoC band: E_lo ≤ E_0 − T_s Σ_{j<k} p_j ≤ E_hi, k = 1..N.
        let (v_lo, v_hi) = sc_voltage_bounds(prm, d.v_sc);
        let (e_lo, e_hi) = (v_lo * v_lo / kappa, v_hi * v_hi / kappa);
        for k in 1..=n {
            rows.linear((0..k).map(|j| (p0 + j, -ts)), e_hi - e0);
            rows.linear((0..k).map(|j| (p0 + j, ts)), e0 - e_lo);
        }
        // Step-0 SC current: v_0 is data.
        rows.linear([(p0, 1.0)].into_iter(), l.i_sc_max * d.v_sc / 1000.0);
        rows.linear([(p0, -1.0)].into_iter(), -l.i_sc_min * d.v_sc / 1000.0);
        for k in 1..n {
            rows.sc_current(k, l.i_sc_max, true);
            rows.sc_current(k, l.i_sc_min, false);
        }
        // Battery current drawn, at the extreme cosines (I_ex ≥ 0).
        let c_max = c.iter().copied().fold(f64::MIN, f64::max);
        let c_min = c.iter().copied().fold(f64::MAX, f64::min);
        let with_iex = |ib: f64, ie: f64| [(0, ib)].into_iter().chain(iex.map(|j| (j, ie)));
        rows.linear(with_iex(1.0, c_max), l.i_b_max - i_fixed * c_max);
        rows.linear(with_iex(-1.0, -c_min), -(l.i_b_min - i_fixed * c_min));
        // Battery SoC band: k i_b + I_ex Σ_{j<k} c_j within the charge the band allows (A·steps).
        let (soc_lo, soc_hi) = soc_b_bounds(prm, d.soc_b);
        let per = 3600.0 * l.q_b_ah / ts;
        let mut partial = 0.0;
        for k in 1..=n {
            partial += c[k - 1];
            rows.linear(
                with_iex(k as f64, partial),
                (d.soc_b - soc_lo) * per - i_fixed * partial,
            );
            rows.linear(
                with_iex(-(k as f64), -partial),
                (soc_hi - d.soc_b) * per + i_fixed * partial,
            );
        }
        if let (
            Some(j),
            Injection::Optimised {
                i_ex_min, i_ex_max, ..
            },
        ) = (iex, &prm.injection)
        {
            rows.linear([(j, 1.0)].into_iter(), *i_ex_max);
            rows.linear([(j, -1.0)].into_iter(), -i_ex_min);
        }
        rows.finish();

        self.n = n;
        self.iex = iex;
        self.p0 = p0;
        self.s = s;
        self.dim = s + 1;
        self.ts = ts;
        self.r_s = d.r_s_hat;
        self.beta0 = l.r_sc * (1000.0 / d.v_sc).powi(2);
        self.alpha = l.r_sc * 1e6 / kappa;
        self.kappa = kappa;
        self.lambda1 = prm.lambda1;
        self.v_ref = v_ref(prm);
        self.n_lambda2 = n_lambda2;
        self.rho = prm.slack_weight_per_kw;
        self.epsilon = prm.epsilon_kw;
        self.e0 = e0;
        self.p_d = d.p_demand_kw;
        self.kb = l.v_b / 1000.0;
        self.i_fixed = i_fixed;
    }

    /// I_ex of y (the data value in fixed mode, 0 for MPC−).
    pub fn i_ex(&self, y: &[f64]) -> f64 {
        self.iex.map_or(self.i_fixed, |j| y[j])
    }

    /// Whether y is inside the domain of the cost (every E_k > 0, I_ex > 0 when optimised).
    pub fn in_domain(&self, y: &[f64]) -> bool {
        let mut acc = self.e0;
        for k in 0..self.n {
            acc -= self.ts * y[self.p0 + k];
            if acc <= 0.0 || acc.is_nan() {
                return false;
            }
        }
        self.iex.is_none_or(|j| y[j] > 0.0) && y.iter().all(|v| v.is_finite())
    }

    /// Indices in [`Nlp::ineqs`] of the SC current bounds of steps 0..N−1, upper (discharge) or
    /// lower (order of `Nlp::new`: s ≥ 0, 2N SC band rows, step 0's two, then two per step).
    pub fn sc_current_rows(&self, upper: bool) -> impl Iterator<Item = usize> {
        let first = 2 * self.n + if upper { 1 } else { 2 };
        (0..self.n).map(move |k| first + 2 * k)
    }

    /// The row of the same bound one step earlier in the horizon: the previous solve's step k is
    /// this solve's step k − 1. A bound over the whole horizon (s ≥ 0, the battery current at the
    /// extreme cosine, the I_ex bounds) keeps its row; one of the step that left the horizon has
    /// none. Row order of `Nlp::new`: s ≥ 0; the SC energy band of steps 1..=N (two rows each);
    /// the SC current of steps 0..N−1 (two each); the battery current (two); the battery SoC band
    /// of steps 1..=N (two each); the I_ex bounds.
    pub fn row_one_step_earlier(&self, i: usize) -> Option<usize> {
        let n = self.n;
        match i {
            0 => Some(0),
            r if r <= 2 * n => (r >= 3).then(|| r - 2),
            r if r <= 4 * n => (r >= 2 * n + 3).then(|| r - 2),
            r if r <= 4 * n + 2 => Some(r),
            r if r <= 6 * n + 2 => (r >= 4 * n + 5).then(|| r - 2),
            r => Some(r),
        }
    }

    /// The rows of the SC energy band in [`Nlp::ineqs`] (steps 1..=N, two each: their
    /// coefficients are ∓T_s on p_0 … p_{k−1}).
    pub fn sc_band_rows(&self) -> std::ops::Range<usize> {
        1..2 * self.n + 1
    }

    /// Index in [`Nlp::ineqs`] of `I_ex ≥ I_ex,min` (optimised injection only; the last row).
    pub fn i_ex_min_row(&self) -> Option<usize> {
        self.iex.map(|_| self.ineqs.len() - 1)
    }

    /// I_ex's index in y and its bounds `(i_ex_min, i_ex_max)` (A): optimised injection only,
    /// read off the last two rows.
    pub fn i_ex_box(&self) -> Option<(usize, f64, f64)> {
        let j = self.iex?;
        match &self.ineqs[self.ineqs.len() - 2..] {
            [Ineq::Linear { b: hi, .. }, Ineq::Linear { b: lo, .. }] => Some((j, -lo, *hi)),
            _ => None,
        }
    }

    /// Index in [`Nlp::ineqs`] of the battery current bound at the extreme cosine.
    pub fn battery_current_row(&self, upper: bool) -> usize {
        4 * self.n + if upper { 1 } else { 2 }
    }

    /// The largest α ≤ 1 with every SC energy E_k and I_ex (optimised) at y + α dy at least
    /// `1 − fraction` of its value at y (y in the domain): a fraction-to-the-boundary rule.
    pub fn step_to_boundary(&self, y: &[f64], dy: &[f64], fraction: f64) -> f64 {
        let mut alpha = 1.0f64;
        let mut limit = |q: f64, dq: f64| {
            if dq < 0.0 {
                alpha = alpha.min(fraction * q / -dq);
            }
        };
        let (mut e, mut de) = (self.e0, 0.0);
        for k in 0..self.n {
            e -= self.ts * y[self.p0 + k];
            de -= self.ts * dy[self.p0 + k];
            limit(e, de);
        }
        if let Some(j) = self.iex {
            limit(y[j], dy[j]);
        }
        alpha
    }

    /// Power mismatch m_k = P_d − V_b (i_b + I_ex c_k) / 1000 − p_k (kW).
    pub fn mismatch(&self, y: &[f64], k: usize) -> f64 {
        self.p_d - self.kb * (y[0] + self.i_ex(y) * self.c[k]) - y[self.p0 + k]
    }

    /// ∇m_k (m is linear in y) as sparse entries.
    pub fn mismatch_grad(&self, k: usize) -> [(usize, f64); 3] {
        // I_ex's entry is a harmless zero at index 0 when I_ex is not a variable.
        let ie = self.iex.map_or((0, 0.0), |j| (j, -self.kb * self.c[k]));
        [(0, -self.kb), ie, (self.p0 + k, -1.0)]
    }

    /// The cost J(y); y must be in the domain. (The controller reports `Plan::evaluate`'s J; this
    /// one checks the derivatives.)
    #[cfg(test)]
    pub fn cost(&self, y: &[f64]) -> f64 {
        let ie = self.i_ex(y);
        let mut j: f64 = self
            .c
            .iter()
            .map(|ck| self.r_s * (y[0] + ie * ck).powi(2))
            .sum();
        j += self.beta0 * y[self.p0].powi(2);
        let mut e = self.e0;
        for k in 1..=self.n {
            e -= self.ts * y[self.p0 + k - 1];
            let v = (self.kappa * e).sqrt();
            j += self.lambda1 * (v - self.v_ref).powi(2);
            if k < self.n {
                j += self.alpha * y[self.p0 + k].powi(2) / e;
            }
        }
        if self.iex.is_some() {
            j += self.n_lambda2 / (ie * ie);
        }
        j + self.rho * y[self.s]
    }

    /// Gradient and Hessian of the cost at y (overwritten); y must be in the domain.
    #[cfg(test)]
    pub fn cost_derivatives(&self, y: &[f64], grad: &mut [f64], hess: &mut DMatrix<f64>) {
        let mut curv = Curvature::default();
        self.derivatives(y, grad, Some(&mut curv));
        curv.dense_into(hess);
    }

    /// The gradient and the Hessian as an operator ([`Curvature`], O(N) per product; the
    /// active-set Newton steps need it on a handful of directions only).
    pub fn cost_curvature(&self, y: &[f64], grad: &mut [f64], curv: &mut Curvature) {
        self.derivatives(y, grad, Some(curv));
    }

    /// The gradient alone (the certificate needs no Hessian).
    pub fn cost_gradient(&self, y: &[f64], grad: &mut [f64]) {
        self.derivatives(y, grad, None);
    }

    fn derivatives(&self, y: &[f64], grad: &mut [f64], mut curv: Option<&mut Curvature>) {
        let (n, p0, ts) = (self.n, self.p0, self.ts);
        grad.fill(0.0);
        // Battery loss R̂_s Σ (i_b + I_ex c_k)².
        let ie = self.i_ex(y);
        for &ck in &self.c {
            let ik = y[0] + ie * ck;
            grad[0] += 2.0 * self.r_s * ik;
            if let Some(j) = self.iex {
                grad[j] += 2.0 * self.r_s * ik * ck;
            }
        }
        if let Some(j) = self.iex {
            grad[j] += -2.0 * self.n_lambda2 / ie.powi(3);
        }
        // Step-0 SC loss.
        grad[p0] += 2.0 * self.beta0 * y[p0];
        if let Some(curv) = curv.as_deref_mut() {
            self.curvature_outside_energies(y, curv);
        }
        // Terms in E_k (k = 1..N): voltage penalty h(E_k), SC loss g(p_k, E_k) for k < N, with
        // the chain rule through E_k = E_0 − T_s Σ_{j<k} p_j: ∂/∂p_j = −T_s Σ_{k>j} ∂/∂E_k. One
        // pass from E_N backwards (E_{k−1} = E_k + T_s p_{k−1}) carries the suffix sums of ∂J/∂E_k
        // and ∂²J/∂E_k² (through h and g): no storage.
        let mut e = self.e0 - ts * y[p0..p0 + n].iter().sum::<f64>();
        let (mut suffix_d, mut suffix_dd) = (0.0, 0.0);
        for k in (1..=n).rev() {
            let v = (self.kappa * e).sqrt();
            let mut d_e = self.lambda1 * self.kappa * (1.0 - self.v_ref / v);
            let mut dd_e = self.lambda1 * self.kappa * self.kappa * self.v_ref / (2.0 * v.powi(3));
            if k < n {
                let (a, pk) = (self.alpha, y[p0 + k]);
                grad[p0 + k] += 2.0 * a * pk / e;
                d_e += -a * pk * pk / (e * e);
                dd_e += 2.0 * a * pk * pk / e.powi(3);
                // ∂²g/∂p_k², and ∂²g/∂p_k∂E_k · ∂E_k/∂p_j for every j < k
                if let Some(curv) = curv.as_deref_mut() {
                    curv.diag[k] = 2.0 * a / e;
                    curv.cross[k] = -2.0 * a * pk / (e * e) * (-ts);
                }
            }
            suffix_d += d_e; // E_k depends on p_{k−1}
            grad[p0 + k - 1] += -ts * suffix_d;
            suffix_dd += dd_e;
            if let Some(curv) = curv.as_deref_mut() {
                curv.suffix[k - 1] = ts * ts * suffix_dd;
            }
            e += ts * y[p0 + k - 1];
        }
        grad[self.s] += self.rho;
    }

    /// The pieces of ∇²J ([`Curvature`]) that do not involve the energies, and its storage sized
    /// (the energy terms are filled by [`Nlp::derivatives`]'s pass).
    fn curvature_outside_energies(&self, y: &[f64], curv: &mut Curvature) {
        let n = self.n;
        curv.n = n;
        curv.p0 = self.p0;
        curv.dim = self.dim;
        curv.iex = self.iex;
        curv.blocks.clear();
        for v in [&mut curv.suffix, &mut curv.diag, &mut curv.cross] {
            v.clear();
            v.resize(n, 0.0);
        }
        // step-0 SC loss (v_0 is data)
        curv.diag[0] = 2.0 * self.beta0;
        // Battery loss and λ2 / I_ex².
        curv.h_bb = 2.0 * self.r_s * n as f64;
        (curv.h_be, curv.h_ee) = (0.0, 0.0);
        if let Some(j) = self.iex {
            let ie = y[j];
            let (sc, sc2) = self
                .c
                .iter()
                .fold((0.0, 0.0), |(a, b), ck| (a + ck, b + ck * ck));
            curv.h_be = 2.0 * self.r_s * sc;
            curv.h_ee = 2.0 * self.r_s * sc2 + 6.0 * self.n_lambda2 / ie.powi(4);
        }
    }

    /// g(y) of inequality i.
    pub fn ineq_value(&self, i: usize, y: &[f64]) -> f64 {
        match &self.ineqs[i] {
            Ineq::Linear { a, b } => a.iter().map(|&(j, v)| v * y[j]).sum::<f64>() - b,
            Ineq::ScCurrent { k, i_lim, upper } => {
                self.sc_current_value(y[self.p0 + k], self.energy(y, *k), *i_lim, *upper)
            }
        }
    }

    /// g(y) of every inequality into `out` (length `ineqs.len()`), as [`Nlp::ineq_value`] row by
    /// row but with the sums over the horizon taken once: the SC energy band and SC current rows
    /// of step k depend on `Σ_{j<k} p_j`, O(N²) row by row (the bulk of a certificate at N = 100).
    pub fn ineq_values(&self, y: &[f64], out: &mut [f64]) {
        // partial[k] = Σ_{j<k} p_j
        let mut partial = Vec::with_capacity(self.n + 1);
        let mut acc = 0.0;
        partial.push(acc);
        for k in 0..self.n {
            acc += y[self.p0 + k];
            partial.push(acc);
        }
        for (i, (ineq, g)) in self.ineqs.iter().zip(out.iter_mut()).enumerate() {
            *g = match ineq {
                // the SC energy band of step k: the coefficients ∓T_s on p_0 … p_{k−1}
                Ineq::Linear { a, b } if self.sc_band_rows().contains(&i) => {
                    a[0].1 * partial[a.len()] - b
                }
                Ineq::ScCurrent { k, i_lim, upper } => {
                    let e = self.e0 - self.ts * partial[*k];
                    self.sc_current_value(y[self.p0 + k], e, *i_lim, *upper)
                }
                Ineq::Linear { .. } => self.ineq_value(i, y),
            };
        }
    }

    /// The SC current row's g at p_k and E_k.
    fn sc_current_value(&self, p_k: f64, e_k: f64, i_lim: f64, upper: bool) -> f64 {
        let v = (self.kappa * e_k).max(0.0).sqrt();
        if upper {
            p_k - i_lim * v / 1000.0
        } else {
            i_lim * v / 1000.0 - p_k
        }
    }

    /// ∇g_i(y) into `row` (overwritten, length dim); adds `weight · ∇²g_i(y)` to `hess` (the
    /// tests' reference; the interior point adds the curvature of all rows at once).
    #[cfg(test)]
    pub fn ineq_derivatives(
        &self,
        i: usize,
        y: &[f64],
        row: &mut [f64],
        weight: f64,
        hess: &mut DMatrix<f64>,
    ) {
        self.ineq_gradient(i, y, row);
        if let Some((first, k, h)) = self.ineq_curvature(i, y, weight) {
            add_block(hess, first, k, h);
        }
    }

    /// `weight · ∇²g_i(y)` as a constant block (first index, size, value; see [`Curvature`]):
    /// an SC current row's; None for a linear row or a zero weight.
    fn ineq_curvature(&self, i: usize, y: &[f64], weight: f64) -> Option<(usize, usize, f64)> {
        match (&self.ineqs[i], weight != 0.0) {
            (Ineq::ScCurrent { k, i_lim, upper }, true) => {
                let h = weight * self.sc_current_curvature(*k, *i_lim, *upper, y);
                Some((self.p0, *k, h))
            }
            _ => None,
        }
    }

    /// ∇g_i(y) into `row` (overwritten, length dim).
    pub fn ineq_gradient(&self, i: usize, y: &[f64], row: &mut [f64]) {
        row.fill(0.0);
        match &self.ineqs[i] {
            Ineq::Linear { a, .. } => {
                for &(j, v) in a {
                    row[j] += v;
                }
            }
            Ineq::ScCurrent { k, i_lim, upper } => {
                let (k, sign) = (*k, if *upper { 1.0 } else { -1.0 });
                let v = (self.kappa * self.energy(y, k)).sqrt();
                // v(E) = √(κE): v' = κ / (2v); ∂E_k/∂p_j = −T_s for j < k.
                let dv = self.kappa / (2.0 * v);
                let scale = -sign * i_lim / 1000.0;
                row[self.p0 + k] = sign;
                for j in 0..k {
                    row[self.p0 + j] = scale * dv * (-self.ts);
                }
            }
        }
    }

    /// ∂²g/∂p_j∂p_l of an SC current row (the same for every j, l < k): −(±) i_lim / 1000 ·
    /// v''(E_k) T_s², with v'' = −κ² / (4v³).
    fn sc_current_curvature(&self, k: usize, i_lim: f64, upper: bool, y: &[f64]) -> f64 {
        let sign = if upper { 1.0 } else { -1.0 };
        let v = (self.kappa * self.energy(y, k)).sqrt();
        let ddv = -self.kappa * self.kappa / (4.0 * v.powi(3));
        -sign * i_lim / 1000.0 * ddv * self.ts * self.ts
    }

    /// E_k (kJ), k = 1..N.
    fn energy(&self, y: &[f64], k: usize) -> f64 {
        self.e0 - self.ts * (0..k).map(|j| y[self.p0 + j]).sum::<f64>()
    }

    /// A scale for tolerances on the dual side: the largest cost-gradient entry (≥ 1).
    pub fn gradient_scale(&self, grad: &[f64]) -> f64 {
        grad.iter().fold(1.0f64, |m, g| m.max(g.abs()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DVector;

    #[test]
    fn nested_blocks_add_up_as_blocks_one_by_one() {
        let (dim, first) = (9, 2);
        let sums = [0.0, 1.5, -2.0, 0.25, 4.0, 0.0, 3.0];
        let mut nested = DMatrix::from_fn(dim, dim, |i, j| (i * dim + j) as f64);
        let mut one_by_one = nested.clone();
        add_nested_blocks(&mut nested, first, &sums);
        for (k, &h) in sums.iter().enumerate() {
            add_block(&mut one_by_one, first, k, h);
        }
        assert_eq!(nested, one_by_one);
    }

    fn setup(prm: &MpcParams) -> (Nlp, Vec<f64>) {
        let d = StepData {
            t: 3.7,
            p_demand_kw: 42.0,
            soc_b: 0.6,
            v_sc: 480.0,
            r_s_hat: 0.05,
        };
        let nlp = Nlp::new(prm, &d);
        let mut y = vec![0.0; nlp.dim];
        y[0] = 60.0;
        if let Some(j) = nlp.iex {
            y[j] = 7.0;
        }
        for k in 0..nlp.n {
            y[nlp.p0 + k] = 20.0 - 3.0 * k as f64;
        }
        y[nlp.s] = 0.3;
        (nlp, y)
    }

    /// The cost equals `Plan::evaluate`'s objective (apart from the slack term's definition).
    #[test]
    fn cost_matches_plan() {
        for prm in [
            MpcParams::mpc_minus(),
            MpcParams::mpc_plus_0p5hz(),
            MpcParams::mpc_plus_0p5hz().with_fixed_injection(3.0),
        ] {
            let (nlp, mut y) = setup(&prm);
            y[nlp.s] = 0.0;
            let p: Vec<f64> = (0..nlp.n).map(|k| y[nlp.p0 + k]).collect();
            let plan = super::super::plan::Plan::evaluate(
                &prm,
                3.7,
                42.0,
                0.6,
                480.0,
                0.05,
                y[0],
                nlp.i_ex(&y),
                &p,
            );
            let ours = nlp.cost(&y) + prm.slack_weight_per_kw * plan.slack_kw;
            assert!(
                (ours - plan.objective).abs() <= 1e-9 * plan.objective.abs(),
                "{ours} vs {}",
                plan.objective
            );
        }
    }

    /// The row indices the cold guesses use name the rows they mean.
    #[test]
    fn current_row_indices() {
        for prm in [MpcParams::mpc_minus(), MpcParams::mpc_plus_0p05hz()] {
            let (nlp, _) = setup(&prm);
            for upper in [true, false] {
                for (k, i) in nlp.sc_current_rows(upper).enumerate() {
                    match &nlp.ineqs[i] {
                        Ineq::ScCurrent {
                            k: kk, upper: u, ..
                        } => assert!(*kk == k && *u == upper),
                        Ineq::Linear { a, .. } => {
                            assert_eq!(k, 0);
                            assert_eq!(a, &vec![(nlp.p0, if upper { 1.0 } else { -1.0 })]);
                        }
                    }
                }
                let Ineq::Linear { a, .. } = &nlp.ineqs[nlp.battery_current_row(upper)] else {
                    panic!("battery row");
                };
                assert_eq!(a[0], (0, if upper { 1.0 } else { -1.0 }));
            }
        }
    }

    /// Every row moved one step earlier is the same kind of bound at the step before: the SC
    /// current of step k − 1, the energy / SoC band summed over one step fewer.
    #[test]
    fn rows_one_step_earlier_are_the_same_bounds_a_step_before() {
        for prm in [MpcParams::mpc_minus(), MpcParams::mpc_plus_0p05hz()] {
            let (nlp, _) = setup(&prm);
            let n = nlp.n;
            let extra = if nlp.iex.is_some() { 2 } else { 0 };
            assert_eq!(nlp.ineqs.len(), 6 * n + 3 + extra, "the row layout changed");
            let mut dropped = 0;
            for i in 0..nlp.ineqs.len() {
                let Some(j) = nlp.row_one_step_earlier(i) else {
                    dropped += 1;
                    continue;
                };
                match (&nlp.ineqs[i], &nlp.ineqs[j]) {
                    (
                        Ineq::ScCurrent { k, upper, .. },
                        Ineq::ScCurrent {
                            k: kj, upper: uj, ..
                        },
                    ) => assert!(*kj + 1 == *k && uj == upper, "row {i} → {j}"),
                    (Ineq::ScCurrent { k: 1, upper, .. }, Ineq::Linear { a, .. }) => {
                        assert_eq!(a, &vec![(nlp.p0, if *upper { 1.0 } else { -1.0 })]);
                    }
                    (Ineq::Linear { a: ai, .. }, Ineq::Linear { a: aj, .. }) if i == j => {
                        assert!(!ai.is_empty());
                    }
                    (Ineq::Linear { a: ai, .. }, Ineq::Linear { a: aj, .. }) => {
                        // A band: one step fewer in the sum (SC: one entry fewer; battery:
                        // i_b's coefficient one less).
                        let first = |a: &Vec<(usize, f64)>| a[0];
                        if first(ai).0 == 0 {
                            assert_eq!(first(ai).1.abs() - 1.0, first(aj).1.abs(), "row {i} → {j}");
                        } else {
                            assert_eq!(ai.len(), aj.len() + 1, "row {i} → {j}");
                        }
                    }
                    (a, b) => panic!("row {i} ({a:?}) → {j} ({b:?})"),
                }
            }
            // Step 1's two band rows of each band and step 0's SC current rows leave.
            assert_eq!(dropped, 6);
        }
    }

    /// All rows at once give the row-by-row values (the sums over the horizon are only ordered
    /// differently: rounding).
    #[test]
    fn all_rows_at_once_match_row_by_row() {
        for prm in [MpcParams::mpc_minus(), MpcParams::mpc_plus_0p05hz()] {
            let (nlp, y) = setup(&prm);
            let mut all = vec![0.0; nlp.ineqs.len()];
            nlp.ineq_values(&y, &mut all);
            for (i, g) in all.iter().enumerate() {
                let one = nlp.ineq_value(i, &y);
                assert!(
                    (g - one).abs() <= 1e-9 * (1.0 + one.abs()),
                    "row {i}: {g} vs {one}"
                );
            }
        }
    }

    /// The operator with the SC current rows' curvature added equals the dense ∇²L (cost + the
    /// weighted rows' Hessians, each checked against central differences below), a refreshed
    /// problem equals a new one.
    #[test]
    fn curvature_operator_is_the_dense_lagrangian_hessian() {
        for prm in [MpcParams::mpc_minus(), MpcParams::mpc_plus_0p05hz()] {
            let (mut nlp, y) = setup(&prm);
            let dim = nlp.dim;
            let mut grad = vec![0.0; dim];
            let mut dense = DMatrix::zeros(dim, dim);
            nlp.cost_derivatives(&y, &mut grad, &mut dense);
            let mut curv = Curvature::default();
            nlp.cost_curvature(&y, &mut grad, &mut curv);
            let mut row = vec![0.0; dim];
            for i in nlp.sc_current_rows(true).chain(nlp.sc_current_rows(false)) {
                let weight = 0.5 + i as f64;
                nlp.ineq_derivatives(i, &y, &mut row, weight, &mut dense);
                curv.add_row(&nlp, i, &y, weight);
            }
            let v: Vec<f64> = (0..dim).map(|j| ((j * 7 % 5) as f64) - 1.7).collect();
            let mut hv = vec![0.0; dim];
            curv.apply(&v, &mut hv);
            let want = &dense * DVector::from_column_slice(&v);
            for j in 0..dim {
                assert!(
                    (hv[j] - want[j]).abs() <= 1e-9 * (1.0 + want[j].abs()),
                    "(H v)_{j}: {} vs {}",
                    hv[j],
                    want[j]
                );
            }
            let other = StepData {
                t: 11.0,
                p_demand_kw: -80.0,
                soc_b: 0.95,
                v_sc: 300.0,
                r_s_hat: 0.07,
            };
            nlp.refresh(&prm, &other);
            let fresh = Nlp::new(&prm, &other);
            assert_eq!(format!("{nlp:?}"), format!("{fresh:?}"));
        }
    }

    /// Analytic gradients and Hessians against central differences.
    #[test]
    fn derivatives_match_finite_differences() {
        for prm in [MpcParams::mpc_minus(), MpcParams::mpc_plus_0p05hz()] {
            let (nlp, y) = setup(&prm);
            let dim = nlp.dim;
            let mut g = vec![0.0; dim];
            let mut h = DMatrix::zeros(dim, dim);
            nlp.cost_derivatives(&y, &mut g, &mut h);
            let step = 1e-4;
            for j in 0..dim {
                let (mut yp, mut ym) = (y.clone(), y.clone());
                yp[j] += step;
                ym[j] -= step;
                let fd = (nlp.cost(&yp) - nlp.cost(&ym)) / (2.0 * step);
                assert!((fd - g[j]).abs() < 1e-5 * (1.0 + g[j].abs()), "grad {j}");
                let (mut gp, mut gm) = (vec![0.0; dim], vec![0.0; dim]);
                let mut scratch = DMatrix::zeros(dim, dim);
                nlp.cost_derivatives(&yp, &mut gp, &mut scratch);
                nlp.cost_derivatives(&ym, &mut gm, &mut scratch);
                for i in 0..dim {
                    let fd = (gp[i] - gm[i]) / (2.0 * step);
                    assert!(
                        (fd - h[(i, j)]).abs() < 1e-5 * (1.0 + h[(i, j)].abs()),
                        "H {i},{j}"
                    );
                }
            }
            for i in 0..nlp.ineqs.len() {
                let mut row = vec![0.0; dim];
                let mut hi = DMatrix::zeros(dim, dim);
                nlp.ineq_derivatives(i, &y, &mut row, 1.0, &mut hi);
                for j in 0..dim {
                    let (mut yp, mut ym) = (y.clone(), y.clone());
                    yp[j] += step;
                    ym[j] -= step;
                    let fd = (nlp.ineq_value(i, &yp) - nlp.ineq_value(i, &ym)) / (2.0 * step);
                    assert!(
                        (fd - row[j]).abs() < 1e-6 * (1.0 + row[j].abs()),
                        "ineq {i} {j}"
                    );
                    let mut rp = vec![0.0; dim];
                    let mut rm = vec![0.0; dim];
                    let mut scratch = DMatrix::zeros(dim, dim);
                    nlp.ineq_derivatives(i, &yp, &mut rp, 0.0, &mut scratch);
                    nlp.ineq_derivatives(i, &ym, &mut rm, 0.0, &mut scratch);
                    for l in 0..dim {
                        let fd = (rp[l] - rm[l]) / (2.0 * step);
                        assert!((fd - hi[(l, j)]).abs() < 1e-7 * (1.0 + hi[(l, j)].abs()));
                    }
                }
            }
        }
    }
}
