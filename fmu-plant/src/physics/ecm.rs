//! First-order equivalent circuit of a battery (paper eq. 2 and 4), integrated exactly over a step
//! with the current held constant (zero-order hold): the model is linear in `v_C` and `z` then.

use super::PhysicsError;
use super::ocv::OcvCurve;

/// Parameters of one first-order ECM. For the pack the OCV is `n_series × v_OC,cell(z)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EcmParams {
    /// Ohmic resistance `R_s` (Ω).
    pub r_s: f64,
    /// Resistance of the RC pair `R_t` (Ω).
    pub r_t: f64,
    /// Time constant of the RC pair `τ = R_t C_t` (s).
    pub tau: f64,
    /// Capacity `Q_b` (Ah).
    pub q_ah: f64,
    /// Coulombic efficiency `η` (applied to charge and discharge, as in eq. 4).
    pub eta: f64,
    /// Number of cells in series that multiply the cell OCV (1 for a single cell).
    pub n_series: f64,
}

/// State of one ECM.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EcmState {
    /// State of charge `z` in (0, 1).
    pub soc: f64,
    /// Voltage over the RC pair `v_C` (V).
    pub v_c: f64,
}

/// Energies over one step (J), all exact for a constant current.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EcmEnergy {
    /// `∫ v_OC i dt`: energy drawn from the stored charge.
    pub internal: f64,
    /// `∫ (v_OC − v_b) i dt = ∫ (R_s i² + v_C i) dt`: ohmic loss plus the RC pair's share.
    pub loss: f64,
}

impl EcmParams {
    /// Terminal voltage `v_b = n_s v_OC(z) − R_s i − v_C` (V).
    pub fn terminal_voltage(&self, ocv: &OcvCurve, s: &EcmState, i: f64) -> f64 {
        self.n_series * ocv.v_oc(s.soc) - self.r_s * i - s.v_c
    }

    /// Advance `s` by `h` seconds at constant current `i` (A, positive discharges).
    ///
    /// Refuses (and leaves nothing changed) a step that would take the SoC out of (0, 1), where the
    /// OCV's logarithms are undefined.
    pub fn step(
        &self,
        ocv: &OcvCurve,
        s: &EcmState,
        i: f64,
        h: f64,
    ) -> Result<(EcmState, EcmEnergy), PhysicsError> {
        // dz/dt = −k i with k = η / (3600 Q).
        let k = self.eta / (3600.0 * self.q_ah);
        let soc = s.soc - k * i * h;
        if !(soc > 0.0 && soc < 1.0) {
            return Err(PhysicsError::SocOutOfRange { which: "soc", soc });
        }
        let decay = (-h / self.tau).exp();
        let one_minus = -(-h / self.tau).exp_m1();
        let v_c = decay * s.v_c + self.r_t * one_minus * i;

        // ∫ v_OC(z(t)) i dt with z linear in t: substitute dz = −k i dt.
        let internal = self.n_series * ocv.integral_over_drop(s.soc, k * i * h) / k;
        // ∫ v_C i dt with v_C(t) = R_t i + (v_C0 − R_t i) e^{−t/τ}.
        let rc = i * (self.r_t * i * h + (s.v_c - self.r_t * i) * self.tau * one_minus);
        let loss = self.r_s * i * i * h + rc;
        Ok((EcmState { soc, v_c }, EcmEnergy { internal, loss }))
    }
}
