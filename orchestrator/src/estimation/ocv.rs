//! The estimator's own model of the cell's open-circuit voltage (paper eq. 3, with the sign of the
//! `ln z` term corrected: as printed the curve gives 2.82 V at 50 %, not a Li-ion cell):
//!
//! `v_OC(z) = K0 − K1/z − K2 z − K3 ln z + K4 ln(1 − z)` (V), `z` the normalised SoC.
//!
//! The paper's coefficients (Sec. IV-B) give 3.21 / 3.69 / 4.19 V at 5 / 50 / 99 %. The SoC is
//! clamped into `[Z_MIN, 1 − Z_MIN]` before the logarithms so an EKF excursion cannot produce NaN.

use serde::{Deserialize, Serialize};

/// Clamp margin of the SoC before the OCV's logarithms.
pub const Z_MIN: f64 = 1e-4;

/// Coefficients `K0..K4` of the corrected OCV curve (V).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OcvModel {
    pub k0: f64,
    pub k1: f64,
    pub k2: f64,
    pub k3: f64,
    pub k4: f64,
}

impl Default for OcvModel {
    /// The paper's coefficients: 2.6031, 0.0674, −1.527, 0.6265, −0.0297.
    fn default() -> Self {
        Self {
            k0: 2.6031,
            k1: 0.0674,
            k2: -1.527,
            k3: 0.6265,
            k4: -0.0297,
        }
    }
}

impl OcvModel {
    /// `z` clamped into `[Z_MIN, 1 − Z_MIN]`.
    pub fn clamp_soc(z: f64) -> f64 {
        z.clamp(Z_MIN, 1.0 - Z_MIN)
    }

    /// `v_OC(z)` (V), `z` clamped first.
    pub fn v_oc(&self, z: f64) -> f64 {
        let z = Self::clamp_soc(z);
        self.k0 - self.k1 / z - self.k2 * z - self.k3 * z.ln() + self.k4 * (1.0 - z).ln()
    }

    /// `dv_OC/dz` (V per unit SoC), `z` clamped first.
    pub fn dv_dz(&self, z: f64) -> f64 {
        let z = Self::clamp_soc(z);
        self.k1 / (z * z) - self.k2 - self.k3 / z - self.k4 / (1.0 - z)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_curve_values() {
        let o = OcvModel::default();
        assert!((o.v_oc(0.05) - 3.21).abs() < 0.01);
        assert!((o.v_oc(0.5) - 3.69).abs() < 0.01);
        assert!((o.v_oc(0.99) - 4.19).abs() < 0.01);
    }

    #[test]
    fn derivative_matches_finite_difference() {
        let o = OcvModel::default();
        for z in [0.1, 0.3, 0.5, 0.8, 0.95] {
            let h = 1e-6;
            let fd = (o.v_oc(z + h) - o.v_oc(z - h)) / (2.0 * h);
            assert!(
                (fd - o.dv_dz(z)).abs() < 1e-6,
                "z {z}: {fd} vs {}",
                o.dv_dz(z)
            );
        }
    }

    #[test]
    fn clamped_outside_unit_interval() {
        let o = OcvModel::default();
        assert!(o.v_oc(-0.2).is_finite() && o.v_oc(1.5).is_finite());
        assert!(o.dv_dz(0.0).is_finite() && o.dv_dz(1.0).is_finite());
    }
}
