//! Small helpers shared by the filters: the Joseph-form scalar measurement update.

use nalgebra::{SMatrix, SVector};

/// Scalar measurement update in Joseph form with an arbitrary gain `k`:
/// `P ← (I − k hᵀ) P (I − k hᵀ)ᵀ + r k kᵀ`, symmetrised. Valid (and PSD-preserving) for any `k`,
/// which lets a caller zero the gain of parameters whose update is gated off.
pub(crate) fn joseph<const N: usize>(
    p: &SMatrix<f64, N, N>,
    h: &SVector<f64, N>,
    k: &SVector<f64, N>,
    r: f64,
) -> SMatrix<f64, N, N> {
    let a = SMatrix::<f64, N, N>::identity() - k * h.transpose();
    let p = a * p * a.transpose() + k * k.transpose() * r;
    symmetrise(&p)
}

pub(crate) fn symmetrise<const N: usize>(p: &SMatrix<f64, N, N>) -> SMatrix<f64, N, N> {
    (p + p.transpose()) * 0.5
}

/// Whether every entry is finite and the diagonal is non-negative.
pub(crate) fn covariance_ok<const N: usize>(p: &SMatrix<f64, N, N>) -> bool {
    p.iter().all(|v| v.is_finite()) && (0..N).all(|i| p[(i, i)] >= 0.0)
}

/// Iterated-EKF scalar measurement update: Gauss–Newton on the MAP cost
/// `J(x) = (y − h(x))²/r + (x − x⁻)ᵀ P⁻¹ (x − x⁻)`, at most `iters` relinearisations, each step
/// halved until `J` decreases, each iterate passed through `project` (the SoC clamp). Returns the
/// posterior state, the final gain and the final Jacobian (for the Joseph covariance update).
/// With one iteration it is the plain EKF update. Used by the SoC filters: at the paper's initial
/// guess (50 % for a 90 % cell, an OCV error of ~0.35 V) one linearised step overshoots into the
/// clamp at SoC ≈ 1, where `dv_OC/dz` is huge, and the covariance collapses there.
pub(crate) fn iterated_update<const N: usize>(
    x_prior: &SVector<f64, N>,
    p: &SMatrix<f64, N, N>,
    y: f64,
    r: f64,
    iters: usize,
    project: impl Fn(SVector<f64, N>) -> SVector<f64, N>,
    h_of: impl Fn(&SVector<f64, N>) -> (f64, SVector<f64, N>),
) -> (SVector<f64, N>, SVector<f64, N>, SVector<f64, N>) {
    let p_inv = p.try_inverse();
    let cost = |x: &SVector<f64, N>| {
        let (y_hat, _) = h_of(x);
        let d = x - x_prior;
        let prior = p_inv.map_or(0.0, |pi| (d.transpose() * pi * d)[(0, 0)]);
        (y - y_hat).powi(2) / r + prior
    };
    let mut x = *x_prior;
    let mut j = cost(&x);
    for it in 0..iters.max(1) {
        let (y_hat, hi) = h_of(&x);
        let s = (hi.transpose() * p * hi)[(0, 0)] + r;
        let ki = p * hi / s;
        let full = x_prior + ki * (y - y_hat - hi.dot(&(x_prior - x)));
        if iters <= 1 {
            return (project(full), ki, hi);
        }
        // Backtrack: halve the step until the cost decreases (at most 20 halvings).
        let mut step = full - x;
        let mut accepted = None;
        for _ in 0..20 {
            let cand = project(x + step);
            let jc = cost(&cand);
            if jc <= j {
                accepted = Some((cand, jc));
                break;
            }
            step *= 0.5;
        }
        let Some((cand, jc)) = accepted else { break };
        let moved = (cand - x).norm();
        x = cand;
        j = jc;
        if moved < 1e-10 && it > 0 {
            break;
        }
    }
    // Gain and Jacobian at the final iterate, for the covariance.
    let (_, hf) = h_of(&x);
    let s = (hf.transpose() * p * hf)[(0, 0)] + r;
    (x, p * hf / s, hf)
}
