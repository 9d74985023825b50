//! Amplitude spectra of sampled signals (the paper's Fig. 7): a direct DFT, exact at any length
//! (no padding to a power of two), fast enough for a few thousand samples.

/// Single-sided amplitude at frequency `f` (Hz) of `x` sampled every `dt` s: a lock-in
/// (single-bin DFT) estimate, equal to `A` for `A cos(2π f t + φ)` over whole periods.
pub fn amplitude_at(x: &[f64], dt: f64, f: f64) -> f64 {
    if x.is_empty() {
        return 0.0;
    }
    let w = std::f64::consts::TAU * f * dt;
    let (mut re, mut im) = (0.0, 0.0);
    for (k, &v) in x.iter().enumerate() {
        let (s, c) = (w * k as f64).sin_cos();
        re += v * c;
        im -= v * s;
    }
    2.0 * (re * re + im * im).sqrt() / x.len() as f64
}

/// As [`amplitude_at`] for samples `x[k]` taken at arbitrary times `t[k]` (s): the lock-in of a
/// record whose sample time changes (the SIC sequence switches from 0.2 s to 1 s).
pub fn amplitude_at_times(t: &[f64], x: &[f64], f: f64) -> f64 {
    let (re, im) = complex_amplitude_at_times(t, x, f);
    re.hypot(im)
}

/// The complex amplitude `(2/N) Σ x_k e^{−i 2π f t_k}`: for `A cos(2π f t + φ)` over whole
/// periods it is `A e^{iφ}`.
pub fn complex_amplitude_at_times(t: &[f64], x: &[f64], f: f64) -> (f64, f64) {
    if x.is_empty() {
        return (0.0, 0.0);
    }
    let w = std::f64::consts::TAU * f;
    let (mut re, mut im) = (0.0, 0.0);
    for (&tk, &v) in t.iter().zip(x) {
        let (s, c) = (w * tk).sin_cos();
        re += v * c;
        im -= v * s;
    }
    let n = x.len() as f64;
    (2.0 * re / n, 2.0 * im / n)
}

/// Single-sided amplitude spectrum on the DFT bins up to `f_max` (Hz), mean removed.
pub fn amplitude_spectrum(x: &[f64], dt: f64, f_max: f64) -> Vec<(f64, f64)> {
    let n = x.len();
    if n < 2 {
        return Vec::new();
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    let centred: Vec<f64> = x.iter().map(|v| v - mean).collect();
    let df = 1.0 / (n as f64 * dt);
    let bins = ((f_max / df) as usize).min(n / 2);
    (1..=bins)
        .map(|k| (k as f64 * df, amplitude_at(&centred, dt, k as f64 * df)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cosine_shows_its_amplitude_at_its_frequency_only() {
        let dt = 0.2;
        let x: Vec<f64> = (0..1000)
            .map(|k| 3.0 + 5.0 * (std::f64::consts::TAU * 0.5 * k as f64 * dt + 0.3).cos())
            .collect();
        assert!((amplitude_at(&x, dt, 0.5) - 5.0).abs() < 1e-9);
        let s = amplitude_spectrum(&x, dt, 2.5);
        let peak = s
            .iter()
            .cloned()
            .fold((0.0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
        assert!(
            (peak.0 - 0.5).abs() < 1e-9 && (peak.1 - 5.0).abs() < 1e-9,
            "{peak:?}"
        );
        assert!(
            s.iter()
                .filter(|p| (p.0 - 0.5).abs() > 1e-6)
                .all(|p| p.1 < 1e-9)
        );
        let t: Vec<f64> = (0..1000).map(|k| 7.0 + k as f64 * dt).collect();
        assert!((amplitude_at_times(&t, &x, 0.5) - 5.0).abs() < 1e-9);
    }
}
