//! Mean and 95 % confidence interval over seeds, from Student's t distribution, and how the
//! reports write it. Used by the report and by the sweep above it.

use serde::{Deserialize, Serialize};

/// Mean of a sample and the half-width of its 95 % interval for the mean, `t_{0.975, n−1} s/√n`
/// (NaN for n < 2: one seed gives no interval).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MeanCi {
    pub n: usize,
    pub mean: f64,
    pub std: f64,
    pub ci95: f64,
}

impl MeanCi {
    /// Over the finite values of `x` (a run that stopped early may leave NaN).
    pub fn of(x: impl IntoIterator<Item = f64>) -> Self {
        let v: Vec<f64> = x.into_iter().filter(|v| v.is_finite()).collect();
        let n = v.len();
        if n == 0 {
            return MeanCi {
                n,
                mean: f64::NAN,
                std: f64::NAN,
                ci95: f64::NAN,
            };
        }
        let mean = v.iter().sum::<f64>() / n as f64;
        if n == 1 {
            return MeanCi {
                n,
                mean,
                std: f64::NAN,
                ci95: f64::NAN,
            };
        }
        let var = v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1) as f64;
        let std = var.sqrt();
        MeanCi {
            n,
            mean,
            std,
            ci95: t_975(n - 1) * std / (n as f64).sqrt(),
        }
    }
}

/// Two-sided 95 % quantile `t_{0.975}` of Student's t with `df` degrees of freedom: tabulated to
/// 30, then the Cornish–Fisher expansion about the normal quantile (error < 1e-5 past 30).
pub fn t_975(df: usize) -> f64 {
    const TABLE: [f64; 30] = [
        12.706_204_736,
        4.302_652_730,
        3.182_446_305,
        2.776_445_105,
        2.570_581_836,
        2.446_911_851,
        2.364_624_252,
        2.306_004_135,
        2.262_157_163,
        2.228_138_852,
        2.200_985_160,
        2.178_812_830,
        2.160_368_656,
        2.144_786_688,
        2.131_449_546,
        2.119_905_299,
        2.109_815_578,
        2.100_922_040,
        2.093_024_054,
        2.085_963_447,
        2.079_613_845,
        2.073_873_068,
        2.068_657_610,
        2.063_898_562,
        2.059_538_553,
        2.055_529_439,
        2.051_830_516,
        2.048_407_142,
        2.045_229_642,
        2.042_272_456,
    ];
    match df {
        0 => f64::NAN,
        1..=30 => TABLE[df - 1],
        _ => {
            let z: f64 = 1.959_963_984_540_054;
            let n = df as f64;
            let (z3, z5, z7) = (z.powi(3), z.powi(5), z.powi(7));
            z + (z3 + z) / (4.0 * n)
                + (5.0 * z5 + 16.0 * z3 + 3.0 * z) / (96.0 * n * n)
                + (3.0 * z7 + 19.0 * z5 + 17.0 * z3 - 15.0 * z) / (384.0 * n * n * n)
        }
    }
}

/// `mean ± interval`; one seed gives no interval and says so, no seed gives no number.
pub fn pm(m: &MeanCi, digits: usize) -> String {
    match m.n {
        0 => "no data (every run stopped before it)".into(),
        _ if m.ci95.is_finite() => format!("{:.d$} ± {:.d$}", m.mean, m.ci95, d = digits),
        n => format!("{:.d$} (n = {n}, no interval)", m.mean, d = digits),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn t_quantiles_match_the_tables() {
        assert_eq!(t_975(9), 2.262_157_163);
        // The expansion joins the table smoothly and tends to the normal quantile.
        assert!((t_975(31) - 2.039_513_446).abs() < 1e-5, "{}", t_975(31));
        assert!((t_975(60) - 2.000_297_822).abs() < 1e-5, "{}", t_975(60));
        assert!((t_975(1_000_000) - 1.959_963_985).abs() < 1e-5);
        assert!(t_975(0).is_nan());
    }

    #[test]
    fn mean_and_interval_of_a_small_sample() {
        let m = MeanCi::of([1.0, 2.0, 3.0, f64::NAN]);
        assert_eq!((m.n, m.mean, m.std), (3, 2.0, 1.0));
        assert!((m.ci95 - 4.302_652_730 / 3f64.sqrt()).abs() < 1e-12);
        assert!(MeanCi::of([5.0]).ci95.is_nan());
        assert!(MeanCi::of([]).mean.is_nan());
    }
}
