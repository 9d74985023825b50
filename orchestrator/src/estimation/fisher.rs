//! The information bound (Cramér–Rao) of the cell parameters from a recorded current.
//!
//! For the voltage samples `v_k = h(θ, i_0..i_k) + n_k`, `n_k ~ N(0, σ²)` white, the Fisher
//! information of `θ = (R_s, R_t, τ, Q, SoC₀, v_C,0)` is `F = Σ_k g_k g_kᵀ / σ²` with `g_k = ∂v_k/∂θ`
//! at the truth, carried through the discrete cell model of [`super::cell_model`] as forward
//! sensitivities (`S_z = ∂z/∂θ`, `S_v = ∂v_C/∂θ`). No unbiased estimator of `θ` from those
//! samples has a covariance below `F⁻¹`; the bound on a function of `θ` (the SoC at the end of
//! the window) follows by its gradient. It depends on the current and σ only, not on any filter.
//!
//! The model is the estimators' (one RC pair, the OCV curve of the configuration): where the
//! plant is the same model (the presets), the bound is exact for the data; a plant with more
//! structure than the model would make it optimistic.

use nalgebra::{DMatrix, SMatrix, SVector};
use serde::Serialize;

use super::cell_model::{CellModel, CellParams};
use super::replay::{Span, Trace};

type V6 = SVector<f64, 6>;
type M6 = SMatrix<f64, 6, 6>;

/// Indices into `θ`.
pub const R_S: usize = 0;
pub const R_T: usize = 1;
pub const TAU: usize = 2;
pub const Q: usize = 3;
pub const SOC0: usize = 4;
pub const V_C0: usize = 5;

/// Names of `θ`'s entries, in order.
pub const THETA: [&str; 6] = ["r_s", "r_t", "tau", "q", "soc0", "v_c0"];

/// The Fisher information over one window, and the sensitivity of the final SoC.
#[derive(Debug, Clone, PartialEq)]
pub struct Information {
    pub fisher: M6,
    /// `∂z/∂θ` at the window's last sample.
    pub dsoc_end: V6,
    /// Samples in the window.
    pub samples: usize,
}

/// The bound on the standard deviation of each estimate (units: mΩ, mΩ, s, Ah, % of SoC);
/// `None` where the information is singular (the parameter is not identifiable from the data).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Bound {
    pub rs_mohm: Option<f64>,
    pub rt_mohm: Option<f64>,
    pub tau_s: Option<f64>,
    pub q_ah: Option<f64>,
    /// The SoC at the window's end.
    pub soc_end_percent: Option<f64>,
}

/// The information of `trace`'s voltage samples in `span` about `θ` at the truth the trace
/// records (its `R_s, R_t, τ, Q` at each sample, its SoC). `v_C` is simulated from 0 at the
/// trace's first sample (the plant starts at rest); `σ` is the sensor's standard deviation (V).
/// `held_before`: see `ModelConfig::current_held_before`.
pub fn information(
    model: &CellModel,
    trace: &Trace,
    span: Span,
    sigma: f64,
    held_before: bool,
) -> Information {
    let s = &trace.samples;
    let mut fisher = M6::zeros();
    let (mut s_z, mut s_v) = (V6::zeros(), V6::zeros());
    let mut v_c = 0.0;
    let mut inside = false;
    let mut samples = 0;
    let mut dsoc_end = V6::zeros();
    for k in 0..s.len() {
        let (t, i, z) = (s[k].m.t, s[k].m.i_cell, s[k].soc);
        if span.contains(t) {
            if !inside {
                // θ's initial states are the window's.
                inside = true;
                s_z = V6::zeros();
                s_v = V6::zeros();
                s_z[SOC0] = 1.0;
                s_v[V_C0] = 1.0;
            }
            let (_, dv_dz) = model.voltage(z, v_c, i, s[k].r_s);
            let mut g = dv_dz * s_z - s_v;
            g[R_S] -= i;
            fisher += g * g.transpose() / (sigma * sigma);
            samples += 1;
            dsoc_end = s_z;
        }
        let Some(next) = s.get(k + 1) else { break };
        let u = if held_before { next.m.i_cell } else { i };
        let p = CellParams {
            r_s: s[k].r_s,
            r_t: s[k].r_t,
            tau: s[k].tau,
            inv_q: 1.0 / s[k].q_ah,
        };
        let step = model.step(z, v_c, u, next.m.t - t, &p);
        if inside {
            // ∂(1/Q)/∂Q = −1/Q².
            s_z[Q] -= step.dz_dinv_q * p.inv_q * p.inv_q;
            s_v *= step.e;
            s_v[R_T] += step.dvc_dr_t;
            s_v[TAU] += step.dvc_dtau;
        }
        v_c = step.v_c;
    }
    Information {
        fisher,
        dsoc_end,
        samples,
    }
}

impl Information {
    /// `F⁻¹` restricted to the parameters in `free` (the others known): the covariance bound of
    /// their estimates, in `free`'s order. `None` if singular.
    pub fn covariance(&self, free: &[usize]) -> Option<DMatrix<f64>> {
        let n = free.len();
        let f = DMatrix::from_fn(n, n, |a, b| self.fisher[(free[a], free[b])]);
        // Scaled to a unit diagonal first: θ's entries span ten decades of units.
        let d: Vec<f64> = (0..n).map(|a| f[(a, a)].sqrt()).collect();
        if d.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
            return None;
        }
        let scaled = DMatrix::from_fn(n, n, |a, b| f[(a, b)] / (d[a] * d[b]));
        let inv = scaled.cholesky()?.inverse();
        // Numerically singular: a tiny pivot gives a huge, meaningless inverse.
        if inv.iter().any(|x| !x.is_finite()) || inv.diagonal().max() > 1e12 {
            return None;
        }
        Some(DMatrix::from_fn(n, n, |a, b| inv[(a, b)] / (d[a] * d[b])))
    }

    /// The bound on `R_s` alone (mΩ), every other parameter and initial state known: what an
    /// estimator that knows the rest of the cell could reach.
    pub fn rs_alone_mohm(&self) -> Option<f64> {
        self.covariance(&[R_S])
            .map(|c| 1e3 * c[(0, 0)].max(0.0).sqrt())
    }

    /// The bound of every estimate with all of `θ` unknown.
    pub fn bound(&self) -> Bound {
        let all = [R_S, R_T, TAU, Q, SOC0, V_C0];
        let Some(c) = self.covariance(&all) else {
            return Bound {
                rs_mohm: None,
                rt_mohm: None,
                tau_s: None,
                q_ah: None,
                soc_end_percent: None,
            };
        };
        let sd = |k: usize| Some(c[(k, k)].max(0.0).sqrt());
        let g = DMatrix::from_fn(6, 1, |a, _| self.dsoc_end[a]);
        let var_soc = (g.transpose() * &c * &g)[(0, 0)];
        Bound {
            rs_mohm: sd(R_S).map(|x| 1e3 * x),
            rt_mohm: sd(R_T).map(|x| 1e3 * x),
            tau_s: sd(TAU),
            q_ah: sd(Q),
            soc_end_percent: Some(100.0 * var_soc.max(0.0).sqrt()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimation::{Measurement, OcvModel, Switching, TraceSample};

    const R_S_TRUE: f64 = 0.1;

    fn model() -> CellModel {
        CellModel {
            ocv: OcvModel::default(),
            eta: 0.98,
        }
    }

    /// A trace of current `i(t)` at 1 s (voltages left 0: the bound does not read them).
    fn trace(n: usize, r_t: f64, i: impl Fn(f64) -> f64) -> Trace {
        let m = model();
        let (mut z, mut v_c) = (0.9, 0.0);
        let p = CellParams {
            r_s: R_S_TRUE,
            r_t,
            tau: 20.0,
            inv_q: 1.0 / 2.4,
        };
        let mut samples = Vec::new();
        for k in 0..n {
            let t = k as f64;
            let u = i(t);
            samples.push(TraceSample {
                m: Measurement {
                    t,
                    i_cell: u,
                    v_cell: 0.0,
                },
                r_s: p.r_s,
                r_t: p.r_t.max(1e-12),
                tau: p.tau,
                q_ah: 2.4,
                soc: z,
            });
            let s = m.step(z, v_c, u, 1.0, &p);
            (z, v_c) = (s.z, s.v_c);
        }
        Trace {
            seed: 0,
            switching: Switching::Convergence,
            samples,
        }
    }

    const ALL: Span = Span {
        from_s: f64::NEG_INFINITY,
        to_s: f64::INFINITY,
    };

    /// The linear case: `v = v_OC(z) − R_s i + n` with the OCV and everything else known. Least
    /// squares, `R̂_s = −Σ i (v − v_OC) / Σ i²`, is efficient, so its spread over many noise seeds
    /// equals the bound within the sampling error of a standard deviation.
    #[test]
    fn least_squares_attains_the_bound_in_the_linear_case() {
        let seed =
            crate::test_seed::test_seed("least_squares_attains_the_bound_in_the_linear_case", 11);
        let mut rng = hess_plant::physics::NoiseRng::new(seed);
        let sigma = 1e-3;
        let tr = trace(300, 0.0, |t| {
            2.0 * (std::f64::consts::TAU * 0.5 * t).cos() + 0.5
        });
        let info = information(&model(), &tr, ALL, sigma, false);
        let bound = info.covariance(&[R_S]).unwrap()[(0, 0)].sqrt();
        let runs = 2000;
        let mut est = Vec::with_capacity(runs);
        for _ in 0..runs {
            let (mut num, mut den) = (0.0, 0.0);
            for s in &tr.samples {
                let i = s.m.i_cell;
                let v = model().ocv.v_oc(s.soc) - R_S_TRUE * i + sigma * rng.standard_normal();
                num -= i * (v - model().ocv.v_oc(s.soc));
                den += i * i;
            }
            est.push(num / den);
        }
        let mean = est.iter().sum::<f64>() / runs as f64;
        let sd = (est.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (runs - 1) as f64).sqrt();
        // The standard error of a sample standard deviation is ≈ sd / √(2 (n − 1)).
        let se = bound / (2.0 * (runs - 1) as f64).sqrt();
        println!("bound {bound:e} Ω, LS spread {sd:e} Ω (± {se:e}), mean {mean}");
        assert!(
            (sd - bound).abs() < 4.0 * se,
            "spread {sd} vs bound {bound}"
        );
        assert!((mean - R_S_TRUE).abs() < 4.0 * bound / (runs as f64).sqrt());
        // And the analytic value: σ / √(Σ i²).
        let sum_i2: f64 = tr.samples.iter().map(|s| s.m.i_cell.powi(2)).sum();
        assert!((bound - sigma / sum_i2.sqrt()).abs() < 1e-9 * bound);
    }

    /// At standstill, a zero-mean injection `I_ex cos(2π f t)`: every parameter's column of
    /// sensitivities scales with `I_ex` and the initial states' do not, so the bound on `R_s`
    /// (all six unknown) is ∝ σ / I_ex: exactly in σ, and in I_ex up to the SoC's excursion
    /// (`dv_OC/dz` moves with it: 0.3 % at 2 A here).
    #[test]
    fn the_bound_scales_as_sigma_over_i_ex_at_standstill() {
        let b = |i_ex: f64, sigma: f64| {
            let tr = trace(1000, 0.02, |t| {
                i_ex * (std::f64::consts::TAU * 0.05 * t).cos()
            });
            information(&model(), &tr, ALL, sigma, false)
                .bound()
                .rs_mohm
                .unwrap()
        };
        let b1 = b(1.0, 1e-3);
        for (i_ex, sigma, tol) in [
            // Exact but for rounding in the (ill-conditioned: SoC₀ and Q) inverse.
            (1.0, 2e-3, 1e-5),
            (1.0, 0.3e-3, 1e-5),
            (2.0, 1e-3, 1e-2),
            (4.0, 1e-3, 1e-2),
            (8.0, 0.5e-3, 2e-2),
        ] {
            let ratio = b(i_ex, sigma) / b1;
            let expected = (sigma / 1e-3) / i_ex;
            println!("I_ex {i_ex} A, σ {sigma} V: bound ratio {ratio}, expected {expected}");
            assert!(
                (ratio / expected - 1.0).abs() < tol,
                "{ratio} vs {expected}"
            );
        }
    }

    #[test]
    fn no_current_is_no_information() {
        let tr = trace(100, 0.02, |_| 0.0);
        let info = information(&model(), &tr, ALL, 1e-3, false);
        assert_eq!(info.bound().rs_mohm, None);
        assert!(info.covariance(&[R_S]).is_none());
    }

    /// The sensitivities are those of the model: a finite difference of the simulated voltage
    /// in R_t equals the Fisher column (here, with one sample's g recovered from F's diagonal).
    #[test]
    fn a_single_parameter_information_matches_finite_differences() {
        let i = |t: f64| {
            if (t as usize / 30).is_multiple_of(2) {
                2.0
            } else {
                -1.0
            }
        };
        let (r_t, h) = (0.02, 1e-7);
        let tr = trace(200, r_t, i);
        let info = information(&model(), &tr, ALL, 1.0, false);
        // Σ (∂v/∂R_t)² from finite differences of the RC voltage.
        let rc = |r_t: f64| {
            let (mut v, mut out) = (0.0, Vec::new());
            for k in 0..200 {
                out.push(-v);
                let e = (-1.0f64 / 20.0).exp();
                v = e * v + r_t * (1.0 - e) * i(k as f64);
            }
            out
        };
        let (a, b) = (rc(r_t), rc(r_t + h));
        let fd: f64 = a.iter().zip(&b).map(|(x, y)| ((y - x) / h).powi(2)).sum();
        assert!(
            (info.fisher[(R_T, R_T)] / fd - 1.0).abs() < 1e-5,
            "{} vs {fd}",
            info.fisher[(R_T, R_T)]
        );
    }
}
