//! Nelder–Mead simplex minimisation with a budget of function evaluations (Lagarias et al.,
//! "Convergence properties of the Nelder–Mead simplex method in low dimensions", 1998: the
//! standard coefficients, reflection 1, expansion 2, contraction 0.5, shrink 0.5).
//! Deterministic: no random numbers; ties are broken by index.

/// The best point found.
#[derive(Debug, Clone)]
pub struct Minimum {
    pub x: Vec<f64>,
    pub f: f64,
    pub evaluations: usize,
}

/// Minimise `f` from `x0` with an initial simplex of `x0` and `x0 + step e_i`, stopping after
/// `budget` evaluations of `f` (at least `n + 1`) or when the simplex has collapsed.
pub fn nelder_mead(
    mut f: impl FnMut(&[f64]) -> f64,
    x0: &[f64],
    step: f64,
    budget: usize,
) -> Minimum {
    let n = x0.len();
    let mut evaluations = 0;
    let mut eval = |x: &[f64], count: &mut usize| {
        *count += 1;
        let v = f(x);
        if v.is_nan() { f64::INFINITY } else { v }
    };
    let mut simplex: Vec<(Vec<f64>, f64)> = Vec::with_capacity(n + 1);
    for i in 0..=n {
        let mut x = x0.to_vec();
        if i > 0 {
            x[i - 1] += step;
        }
        let v = eval(&x, &mut evaluations);
        simplex.push((x, v));
    }
    let point = |a: &[f64], b: &[f64], t: f64| -> Vec<f64> {
        a.iter().zip(b).map(|(a, b)| a + t * (b - a)).collect()
    };
    while evaluations < budget {
        simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
        let spread = simplex[n].1 - simplex[0].1;
        let size = simplex
            .iter()
            .flat_map(|(x, _)| x.iter().zip(&simplex[0].0).map(|(a, b)| (a - b).abs()))
            .fold(0.0, f64::max);
        if size < 1e-6 || (spread.abs() < 1e-12 && simplex[0].1.is_finite()) {
            break;
        }
        let centroid: Vec<f64> = (0..n)
            .map(|j| simplex[..n].iter().map(|(x, _)| x[j]).sum::<f64>() / n as f64)
            .collect();
        let worst = simplex[n].clone();
        // x_r = c + (c − x_worst)
        let xr = point(&centroid, &worst.0, -1.0);
        let fr = eval(&xr, &mut evaluations);
        if fr < simplex[0].1 {
            let xe = point(&centroid, &worst.0, -2.0);
            let fe = eval(&xe, &mut evaluations);
            simplex[n] = if fe < fr { (xe, fe) } else { (xr, fr) };
        } else if fr < simplex[n - 1].1 {
            simplex[n] = (xr, fr);
        } else {
            // Contract: outside if the reflection improved on the worst, inside otherwise.
            let (xc, fc) = if fr < worst.1 {
                let xc = point(&centroid, &worst.0, -0.5);
                let fc = eval(&xc, &mut evaluations);
                (xc, fc)
            } else {
                let xc = point(&centroid, &worst.0, 0.5);
                let fc = eval(&xc, &mut evaluations);
                (xc, fc)
            };
            if fc < worst.1.min(fr) {
                simplex[n] = (xc, fc);
            } else {
                let best = simplex[0].0.clone();
                for v in simplex.iter_mut().skip(1) {
                    if evaluations >= budget {
                        break;
                    }
                    v.0 = point(&best, &v.0, 0.5);
                    v.1 = eval(&v.0, &mut evaluations);
                }
            }
        }
    }
    simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
    let (x, f) = simplex.swap_remove(0);
    Minimum { x, f, evaluations }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_the_minimum_of_the_rosenbrock_function_within_its_budget() {
        let rosen = |x: &[f64]| (1.0 - x[0]).powi(2) + 100.0 * (x[1] - x[0] * x[0]).powi(2);
        let m = nelder_mead(rosen, &[-1.2, 1.0], 0.5, 2000);
        assert!(m.evaluations <= 2000);
        assert!(
            (m.x[0] - 1.0).abs() < 1e-3 && (m.x[1] - 1.0).abs() < 1e-3,
            "{m:?}"
        );
        // Deterministic, and the budget binds.
        let again = nelder_mead(rosen, &[-1.2, 1.0], 0.5, 2000);
        assert_eq!(m.x, again.x);
        let short = nelder_mead(rosen, &[-1.2, 1.0], 0.5, 20);
        assert!(short.evaluations <= 20 + 2 && short.f > m.f);
    }

    #[test]
    fn a_failing_region_scores_infinity_and_is_left() {
        let f = |x: &[f64]| {
            if x[0] < 0.0 {
                f64::NAN
            } else {
                (x[0] - 2.0).powi(2)
            }
        };
        let m = nelder_mead(f, &[0.1], 0.5, 200);
        assert!((m.x[0] - 2.0).abs() < 1e-3, "{m:?}");
    }
}
