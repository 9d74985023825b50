//! Open-circuit voltage of the cell (paper eq. 3), with the sign of the `ln z` term corrected.
//!
//! As printed, `v_OC(z) = K0 − K1/z − K2 z + K3 ln z + K4 ln(1 − z)` with
//! K0..K4 = 2.6031, 0.0674, −1.527, 0.6265, −0.0297 gives `v_OC(0.5) = 2.82 V`, which is not a
//! Li-ion cell. With the `ln z` term's sign flipped,
//! `v_OC(z) = K0 − K1/z − K2 z − K3 ln z + K4 ln(1 − z)`, the curve gives 3.21 V at 5 %,
//! 3.69 V at 50 % and 4.19 V at 99 %, consistent with the cell's 3.63 V nominal voltage. We keep
//! the paper's coefficients and use the corrected formula.

/// Coefficients of the corrected OCV curve (V; `z` is the normalised SoC in (0, 1)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OcvCurve {
    pub k0: f64,
    pub k1: f64,
    pub k2: f64,
    pub k3: f64,
    pub k4: f64,
}

impl Default for OcvCurve {
    /// The paper's coefficients (Sec. IV-B), used with the corrected `ln z` sign.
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

impl OcvCurve {
    /// `v_OC(z)` in V. Requires `0 < z < 1`.
    pub fn v_oc(&self, z: f64) -> f64 {
        self.k0 - self.k1 / z - self.k2 * z - self.k3 * z.ln() + self.k4 * (1.0 - z).ln()
    }

    /// `d v_OC / d z` in V per unit SoC (used by the EKFs).
    pub fn dv_dz(&self, z: f64) -> f64 {
        self.k1 / (z * z) - self.k2 - self.k3 / z - self.k4 / (1.0 - z)
    }

    /// `∫_{z0−dz}^{z0} v_OC(z) dz`, computed from `dz` directly (with `ln_1p`) rather than as a
    /// difference of antiderivatives, which would cancel catastrophically for the tiny SoC drops
    /// of a short step (1e-10 per step for the pack). This makes the internal-energy meter exact
    /// to rounding over any step length.
    pub fn integral_over_drop(&self, z0: f64, dz: f64) -> f64 {
        let z1 = z0 - dz;
        let (y0, y1) = (1.0 - z0, 1.0 - z1);
        let ln_ratio_z = (-dz / z0).ln_1p(); // ln(z1 / z0)
        let ln_ratio_y = (dz / y0).ln_1p(); // ln(y1 / y0)
        let t0 = self.k0 * dz;
        let t1 = self.k1 * ln_ratio_z; // ∫ −K1/z dz
        let t2 = -self.k2 * dz * 0.5 * (z0 + z1); // ∫ −K2 z dz
        let t3 = -self.k3 * (dz * z0.ln() - z1 * ln_ratio_z - dz); // ∫ −K3 ln z dz
        let t4 = self.k4 * (dz * y1.ln() + y0 * ln_ratio_y - dz); // ∫ K4 ln(1 − z) dz
        t0 + t1 + t2 + t3 + t4
    }
}
