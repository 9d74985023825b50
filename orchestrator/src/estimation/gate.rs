//! Excitation gate: parameter updates are allowed only while the current carries information.
//!
//! The gate keeps an exponentially weighted mean of `i²` (the filtered current in steps 1–2, the
//! cell current in step 3 and the multi-scale EKF) over a window of `window_s` seconds and opens
//! when its square root reaches `min_current_rms_a`. A standstill (zero demand under MPC−) then
//! freezes the parameters and their covariance instead of letting noise and model error drag them.

use super::config::GatingConfig;

#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ExcitationGate {
    cfg: GatingConfig,
    /// Windowed mean square of the current (A²).
    mean_square: f64,
}

impl ExcitationGate {
    pub fn new(cfg: GatingConfig) -> Self {
        Self {
            cfg,
            mean_square: 0.0,
        }
    }

    /// Take the current `i` (A) held for `dt` s; returns whether the gate is open now.
    pub fn push(&mut self, i: f64, dt: f64) -> bool {
        let w = -(-dt / self.cfg.window_s).exp_m1();
        self.mean_square += w * (i * i - self.mean_square);
        self.is_open()
    }

    pub fn is_open(&self) -> bool {
        self.mean_square.sqrt() >= self.cfg.min_current_rms_a
    }

    /// Windowed RMS current (A).
    pub fn rms(&self) -> f64 {
        self.mean_square.sqrt()
    }
}
