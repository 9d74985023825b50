//! First-order Butterworth high-pass filter, discretised by the bilinear (Tustin) transform **with
//! frequency pre-warping**, so that the discrete filter is exactly −3 dB at the cut-off `f_c`.
//!
//! Analogue prototype `H(s) = s / (s + ω_c)`. With `K = tan(π f_c T)` (pre-warped) the bilinear
//! transform gives
//!
//! `y_k = a y_{k−1} + b0 (x_k − x_{k−1})`, `b0 = 1 / (1 + K)`, `a = (1 − K) / (1 + K)`.
//!
//! **Steady-state start**: the first sample primes the filter as if the input had always been
//! equal to it (`x_{−1} = x_0`, `y_{−1} = 0`), so the output is 0 from the first sample and a
//! constant input (the base current, the initial OCV) never shows up in the filtered signals. A
//! filter started at rest instead would see a step of the full base current/voltage and its
//! decaying response would bias the estimate for several filter time constants.
//!
//! **Sample-time change**: the coefficients are designed for the step of the current sample. When
//! it changes (0.2 s → 1 s between steps 1 and 2 of the sequence) they are redesigned and the
//! recursion continues from the stored `(x_{k−1}, y_{k−1})`; a constant input still gives an
//! output decaying to 0, so the change injects no step.

use super::EstimationError;

/// Relative change of the sample time above which the coefficients are redesigned.
const REDESIGN_TOL: f64 = 1e-9;

#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct HighPass {
    /// Cut-off (−3 dB) frequency `f_c` (Hz).
    cutoff_hz: f64,
    /// Sample time the coefficients were designed for (s); 0 before the first design.
    designed_dt: f64,
    b0: f64,
    a: f64,
    x_prev: f64,
    y_prev: f64,
    primed: bool,
}

impl HighPass {
    /// A filter with cut-off `cutoff_hz` (Hz, finite and > 0), not yet primed.
    pub fn new(cutoff_hz: f64) -> Result<Self, EstimationError> {
        if !(cutoff_hz.is_finite() && cutoff_hz > 0.0) {
            return Err(EstimationError::Config {
                name: "cutoff_hz",
                value: cutoff_hz,
                rule: "finite and > 0",
            });
        }
        Ok(Self {
            cutoff_hz,
            designed_dt: 0.0,
            b0: 1.0,
            a: 0.0,
            x_prev: 0.0,
            y_prev: 0.0,
            primed: false,
        })
    }

    /// `(b0, a)` for cut-off `cutoff_hz` at sample time `dt` (pre-warped bilinear transform).
    pub fn coefficients(cutoff_hz: f64, dt: f64) -> Result<(f64, f64), EstimationError> {
        // tan(π f_c T) is finite and positive only below the Nyquist frequency.
        let w = std::f64::consts::PI * cutoff_hz * dt;
        if !(dt.is_finite() && dt > 0.0 && w < 0.5 * std::f64::consts::PI - 1e-9) {
            return Err(EstimationError::SampleTimeTooLong { dt, cutoff_hz });
        }
        let k = w.tan();
        Ok((1.0 / (1.0 + k), (1.0 - k) / (1.0 + k)))
    }

    pub fn cutoff_hz(&self) -> f64 {
        self.cutoff_hz
    }

    pub fn is_primed(&self) -> bool {
        self.primed
    }

    /// Start in steady state on `x0`: the output is 0 now and stays 0 while the input stays `x0`.
    pub fn prime(&mut self, x0: f64) {
        self.x_prev = x0;
        self.y_prev = 0.0;
        self.primed = true;
    }

    /// Filter the sample `x` taken `dt` s after the previous one; primes on the first call
    /// (returning 0). On error (sample time too long for the cut-off) nothing changes.
    pub fn filter(&mut self, x: f64, dt: f64) -> Result<f64, EstimationError> {
        if !self.primed {
            self.prime(x);
            return Ok(0.0);
        }
        if (dt - self.designed_dt).abs() > REDESIGN_TOL * dt.abs().max(self.designed_dt) {
            let (b0, a) = Self::coefficients(self.cutoff_hz, dt)?;
            self.b0 = b0;
            self.a = a;
            self.designed_dt = dt;
        }
        let y = self.a * self.y_prev + self.b0 * (x - self.x_prev);
        self.x_prev = x;
        self.y_prev = y;
        Ok(y)
    }

    /// Last output.
    pub fn output(&self) -> f64 {
        self.y_prev
    }

    /// Ratio of output to input variance for white input at sample time `dt`: `Σ h_n² = 1/(1+K)`.
    /// Used to set the measurement-noise variance of the filtered voltage from the sensor's.
    pub fn white_noise_gain(cutoff_hz: f64, dt: f64) -> Result<f64, EstimationError> {
        let (b0, _) = Self::coefficients(cutoff_hz, dt)?;
        Ok(b0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn magnitude_is_minus_3db_at_cutoff() {
        // Sample time well above the cut-off: f_c = 0.1 Hz at 5 Hz sampling, and 0.008 Hz at 1 Hz.
        for (fc, dt) in [(0.1, 0.2), (0.008, 1.0), (0.1, 1.0)] {
            let (b0, a) = HighPass::coefficients(fc, dt).unwrap();
            // H(e^{jωT}) = b0 (1 − e^{−jωT}) / (1 − a e^{−jωT}).
            let wt = 2.0 * std::f64::consts::PI * fc * dt;
            let (c, s) = (wt.cos(), wt.sin());
            let num = b0 * ((1.0 - c).powi(2) + s * s).sqrt();
            let den = ((1.0 - a * c).powi(2) + (a * s).powi(2)).sqrt();
            let db = 20.0 * (num / den).log10();
            assert!((db + 3.0103).abs() < 1e-6, "fc {fc} dt {dt}: {db} dB");
        }
    }

    #[test]
    fn simulated_sinusoid_at_cutoff_is_attenuated_3db() {
        let (fc, dt) = (0.1, 0.2);
        let mut hp = HighPass::new(fc).unwrap();
        let n = 20_000;
        let mut peak: f64 = 0.0;
        for k in 0..n {
            let t = k as f64 * dt;
            let y = hp
                .filter((2.0 * std::f64::consts::PI * fc * t).sin(), dt)
                .unwrap();
            if k > n / 2 {
                peak = peak.max(y.abs());
            }
        }
        let db = 20.0 * peak.log10();
        assert!((db + 3.0103).abs() < 0.01, "{db} dB");
    }

    #[test]
    fn constant_input_gives_zero_from_first_sample() {
        let mut hp = HighPass::new(0.008).unwrap();
        for _ in 0..1000 {
            assert_eq!(hp.filter(3.7, 1.0).unwrap(), 0.0);
        }
        // A sample-time change with a constant input does not inject anything either.
        for _ in 0..10 {
            assert_eq!(hp.filter(3.7, 0.2).unwrap(), 0.0);
        }
    }

    #[test]
    fn step_response_decays_geometrically() {
        let (fc, dt) = (0.1, 0.2);
        let (b0, a) = HighPass::coefficients(fc, dt).unwrap();
        let mut hp = HighPass::new(fc).unwrap();
        hp.filter(1.0, dt).unwrap();
        let y0 = hp.filter(3.0, dt).unwrap();
        assert!((y0 - 2.0 * b0).abs() < 1e-15);
        let mut expected = y0;
        for _ in 0..200 {
            expected *= a;
            let y = hp.filter(3.0, dt).unwrap();
            assert!((y - expected).abs() < 1e-12);
        }
        // After one analogue time constant 1/(2π f_c) the step has decayed to about 1/e.
        let n_tau = (1.0 / (2.0 * std::f64::consts::PI * fc) / dt).round() as i32;
        let decay = a.powi(n_tau);
        assert!((decay - (-1.0f64).exp()).abs() < 0.01, "{decay}");
    }

    #[test]
    fn sample_time_too_long_is_refused_unchanged() {
        let mut hp = HighPass::new(0.1).unwrap();
        hp.filter(1.0, 0.2).unwrap();
        hp.filter(2.0, 0.2).unwrap();
        let before = hp;
        assert!(matches!(
            hp.filter(5.0, 6.0),
            Err(EstimationError::SampleTimeTooLong { .. })
        ));
        assert_eq!(hp, before);
    }

    #[test]
    fn white_noise_gain_matches_impulse_response() {
        let (fc, dt) = (0.1, 0.2);
        let (b0, a) = HighPass::coefficients(fc, dt).unwrap();
        let mut sum = b0 * b0;
        let mut h = b0 * (a - 1.0);
        for _ in 0..100_000 {
            sum += h * h;
            h *= a;
        }
        let g = HighPass::white_noise_gain(fc, dt).unwrap();
        assert!((sum - g).abs() < 1e-12, "{sum} vs {g}");
    }
}
