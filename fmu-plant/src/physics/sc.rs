//! Supercapacitor: an ideal capacitor behind a series resistance (paper Fig. 2(a), eq. 1),
//! integrated exactly at constant current.

use super::PhysicsError;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScParams {
    /// Capacitance `C_SC` (F).
    pub c: f64,
    /// Series resistance `R_SC` (Ω).
    pub r: f64,
    /// Maximum voltage `v_SC,max` (V); `SoC_SC = v_SC / v_SC,max`.
    pub v_max: f64,
}

/// Energies over one step (J).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ScEnergy {
    /// `∫ v_SC i dt = ½ C (v0² − v1²)`.
    pub internal: f64,
    /// `∫ R_SC i² dt`.
    pub loss: f64,
}

impl ScParams {
    /// Terminal voltage `v_t = v_SC − R_SC i` (V).
    pub fn terminal_voltage(&self, v_sc: f64, i: f64) -> f64 {
        v_sc - self.r * i
    }

    /// Advance the open-circuit voltage `v_sc` by `h` s at constant current `i` (A, positive
    /// discharges). Refuses a step that would take `SoC_SC` out of [0, 1].
    pub fn step(&self, v_sc: f64, i: f64, h: f64) -> Result<(f64, ScEnergy), PhysicsError> {
        let v1 = v_sc - h * i / self.c;
        let soc = v1 / self.v_max;
        if !(0.0..=1.0).contains(&soc) {
            return Err(PhysicsError::ScSocOutOfRange { soc });
        }
        let internal = i * h * (v_sc - 0.5 * i * h / self.c);
        Ok((
            v1,
            ScEnergy {
                internal,
                loss: self.r * i * i * h,
            },
        ))
    }
}
