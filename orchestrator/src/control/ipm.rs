//! A primal-dual interior-point method for one step's smooth problem (`nlp.rs`), sized for it:
//! dense Newton systems of `dim + N` unknowns (≈ 23 at N = 10), one Cholesky factorisation per
//! iteration, Mehrotra's predictor–corrector. It is the cold solver ahead of Clarabel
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
use super::nlp::{Curvature, Ineq, Nlp};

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
/// of the module doc), and whether it meets the convergence tolerances.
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

/// The rows' fixed sparsity: row r has entries `col[start[r]..start[r + 1]]`; `row` names each
/// entry's row, so the products with J and Jᵀ are one flat loop over the entries (rows have 1–11
/// entries: a loop per row cost as much as the arithmetic).
struct Pattern {
    start: Vec<usize>,
    col: Vec<usize>,
    row: Vec<usize>,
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
        for ineq in &nlp.ineqs {
            match ineq {
                Ineq::Linear { a, .. } => col.extend(a.iter().map(|&(j, _)| j)),
                Ineq::ScCurrent { k, .. } => col.extend(nlp.p0..=nlp.p0 + k),
            }
            close(&mut col);
        }
        let row = (0..start.len() - 1)
            .flat_map(|r| std::iter::repeat_n(r, start[r + 1] - start[r]))
            .collect();
        Self { start, col, row }
    }

    fn rows(&self) -> usize {
        self.start.len() - 1
    }

    fn range(&self, r: usize) -> std::ops::Range<usize> {
        self.start[r]..self.start[r + 1]
    }

    /// `out += Jᵀ t` (J's values `jac`, laid out on this pattern; t per row).
    fn add_transpose_times(&self, jac: &[f64], t: &[f64], out: &mut [f64]) {
        for ((&c, &r), &v) in self.col.iter().zip(&self.row).zip(jac) {
            out[c] += v * t[r];
        }
    }

    /// `out = J x` (per row).
    fn times(&self, jac: &[f64], x: &[f64], out: &mut [f64]) {
        out.fill(0.0);
        for ((&c, &r), &v) in self.col.iter().zip(&self.row).zip(jac) {
            out[r] += v * x[c];
        }
    }
}

/// Everything evaluated at one point: g, the rows' gradients (values on [`Pattern`]), the cost
/// gradient, and the Lagrangian's Hessian in y (dense, column-major, dim × dim).
struct Eval {
    g: Vec<f64>,
    jac: Vec<f64>,
    grad: Vec<f64>,
    hess: nalgebra::DMatrix<f64>,
    /// The Hessian operator's storage (`hess` is filled from it).
    curv: Curvature,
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
    nlp.cost_derivatives_with(y, &mut ev.grad[..dim], &mut ev.hess, &mut ev.curv);
    for k in 0..n {
        let m = nlp.mismatch(y, k);
        for (side, sign) in [(0, 1.0), (1, -1.0)] {
            let r = 2 * k + side;
            ev.g[r] = sign * m - x[dim + k];
            if !first {
                continue;
            }
            let range = pat.range(r);
            let vals = &mut ev.jac[range];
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
        let vals = &mut ev.jac[pat.range(b)];
        vals[0] = -1.0;
        vals[1..].fill(1.0);
    }
    nlp.ineq_values(y, &mut ev.g[b + 1..]);
    for (i, ineq) in nlp.ineqs.iter().enumerate() {
        let r = b + 1 + i;
        if !first && matches!(ineq, Ineq::Linear { .. }) {
            continue;
        }
        // The active rows' curvature enters the Lagrangian's Hessian with their multiplier.
        nlp.ineq_derivatives(i, y, row, z[r], &mut ev.hess);
        for idx in pat.range(r) {
            ev.jac[idx] = row[pat.col[idx]];
        }
    }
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

    // Start: y as given; a_k just above |m_k|; slacks at least 1, duals 1.
    let mut x = vec![0.0; nx];
    x[..dim].copy_from_slice(y_start);
    // I_ex starts at the middle of its box and its two rows' slacks are their exact distances to
    // the bounds (linear rows, so they stay exact), so the steps keep I_ex strictly inside: below
    // I_ex,min the cost λ2 N / I_ex² steepens without bound (its gradient ≈ 10⁸ at 0.1 A) and
    // iterates that went there stalled with exploding duals (35–50 iterations; one instance of the
    // bench's 400 per preset went on to Clarabel). The rule-based amplitude clamped 5 % inside the
    // box instead of the middle: 10 % more iterations on the MPC+ cold instances.
    let iex_box = nlp.i_ex_box();
    if let Some((j, lo, hi)) = iex_box {
        x[j] = 0.5 * (lo + hi);
    }
    for k in 0..n {
        x[dim + k] = nlp.mismatch(&x[..dim], k).abs() + 1.0;
    }
    let mut ev = Eval {
        g: vec![0.0; m],
        jac: vec![0.0; pat.col.len()],
        grad: vec![0.0; nx],
        hess: nalgebra::DMatrix::zeros(dim, dim),
        curv: Curvature::default(),
    };
    let mut row = vec![0.0; dim];
    let mut z = vec![1.0; m];
    evaluate(nlp, &pat, &x, &z, &mut ev, &mut row, true);
    let mut s: Vec<f64> = ev.g.iter().map(|g| (-g).max(1.0)).collect();
    // The I_ex rows' slacks: their distances to the bounds (above).
    let exact = iex_box.map_or(0..0, |_| m - 2..m);
    for r in exact.clone() {
        s[r] = -ev.g[r];
    }

    let mut kkt = vec![0.0; nx * nx];
    let (mut r_d, mut r_p) = (vec![0.0; nx], vec![0.0; m]);
    let (mut dx, mut ds, mut dz) = (vec![0.0; nx], vec![0.0; m], vec![0.0; m]);
    let (mut dx_aff, mut ds_aff, mut dz_aff) = (vec![0.0; nx], vec![0.0; m], vec![0.0; m]);
    let mut w = vec![0.0; m];
    let mut r_c = vec![0.0; m];
    let mut trial = vec![0.0; nx];

    for iteration in 0..MAX_ITER {
        // Residuals: r_d = ∇f + Jᵀz, r_p = g + s, μ = sᵀz / m.
        r_d.copy_from_slice(&ev.grad);
        pat.add_transpose_times(&ev.jac, &z, &mut r_d);
        for r in 0..m {
            r_p[r] = ev.g[r] + s[r];
        }
        let mu = s.iter().zip(&z).map(|(s, z)| s * z).sum::<f64>() / m as f64;
        let scale = nlp.gradient_scale(&ev.grad[..dim]);
        let primal_ok = r_p
            .iter()
            .zip(&s)
            .all(|(r, s)| r.abs() <= TOL_PRIMAL * (1.0 + s));
        let dual_ok = r_d.iter().all(|r| r.abs() <= TOL_DUAL_REL * scale);
        let converged = primal_ok && dual_ok && mu <= TOL_GAP_REL * scale;
        let near = iteration > 0
            && mu <= PROBE_GAP_REL * scale
            && r_p
                .iter()
                .zip(&s)
                .all(|(r, s)| r.abs() <= PROBE_PRIMAL * (1.0 + s));
        if converged || near {
            let iterate = Iterate {
                y: &x[..dim],
                slack: &s,
                dual: &z,
                converged,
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

        // Newton matrix ∇²L + Jᵀ W J (W = Z S⁻¹), factorised once for both directions.
        kkt.fill(0.0);
        for j in 0..dim {
            // symmetric: column j of the Hessian is row j
            kkt[j * nx..j * nx + dim].copy_from_slice(&ev.hess.as_slice()[j * dim..(j + 1) * dim]);
        }
        // Lower triangle only (row-major: row ≥ column); each row's columns are increasing.
        for r in 0..m {
            w[r] = z[r] / s[r];
            let range = pat.range(r);
            let (cols, vals) = (&pat.col[range.clone()], &ev.jac[range]);
            for (a, (&ca, &ja)) in cols.iter().zip(vals).enumerate() {
                let va = w[r] * ja;
                let row = &mut kkt[ca * nx..ca * nx + ca + 1];
                for (&cb, &jb) in cols[..=a].iter().zip(&vals[..=a]) {
                    row[cb] += va * jb;
                }
            }
        }
        let biggest = (0..nx).fold(1.0f64, |b, j| b.max(kkt[j * nx + j]));
        for j in 0..nx {
            kkt[j * nx + j] += REGULARISATION * biggest;
        }
        if !cholesky(&mut kkt, nx, 1e-300) {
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
            cholesky_solve(&kkt, nx, dx);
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
            for r in exact.clone() {
                s[r] = -ev.g[r];
            }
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

        // One step length for all (the nonlinear rows couple primal and dual), inside the
        // cost's domain; halved while the point leaves it (rounding at the boundary).
        let mut alpha = step_to_zero(&s, &ds)
            .min(step_to_zero(&z, &dz))
            .min(nlp.step_to_boundary(&x[..dim], &dx[..dim], STEP_FRACTION));
        loop {
            for j in 0..nx {
                trial[j] = x[j] + alpha * dx[j];
            }
            if nlp.in_domain(&trial[..dim]) {
                break;
            }
            alpha *= 0.5;
            if alpha < 1e-12 {
                return Err(Failure::Numerical);
            }
        }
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
    use crate::control::search::{Polisher, cold_start};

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
                if it.converged {
                    polisher.converged(it.y, it.slack, it.dual)
                } else {
                    polisher.early(it.y, it.slack, it.dual)
                }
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
