//! Power tracking at the terminals: the MPC plans with the paper's simplified power model
//! (constant battery voltage, open-circuit SC power), so its plan misses the demand at the
//! terminals by the model error (a few kW at high currents). As the DC/DC converter of a real
//! HESS does, this layer keeps the MPC's battery current (with its injection) and sets the SC
//! current so that the predicted terminal power `v_b i_b + (v_SC − R_SC i_SC) i_SC` equals the
//! demand, within the SC's current and SoC limits. It can be switched off (`power_tracking =
//! false`) to apply the MPC's SC current unchanged.

/// SC current (A) that delivers `p_sc_w` (W) at the terminals: the smaller root of
/// `R i² − v i + p = 0`, or the current of maximum power when `p` exceeds it.
pub fn sc_current_for_power(p_sc_w: f64, v_sc: f64, r_sc: f64) -> f64 {
    if r_sc <= 0.0 {
        return p_sc_w / v_sc;
    }
    let disc = v_sc * v_sc - 4.0 * r_sc * p_sc_w;
    if disc <= 0.0 {
        return v_sc / (2.0 * r_sc);
    }
    // Numerically stable form of (v − √disc) / (2R).
    2.0 * p_sc_w / (v_sc + disc.sqrt())
}

/// Inputs of the tracking layer at one sample.
pub struct TrackingInput {
    /// Demand (kW).
    pub p_demand_kw: f64,
    /// Battery current to apply (A) and the one applied until now (A).
    pub i_b_new: f64,
    pub i_b_old: f64,
    /// Measured battery terminal voltage with `i_b_old` applied (V).
    pub v_b_measured: f64,
    /// Pack ohmic resistance estimate (Ω), to predict the voltage at `i_b_new`.
    pub r_s_pack: f64,
    /// Measured SC open-circuit voltage (V).
    pub v_sc: f64,
    pub r_sc: f64,
    pub c_sc: f64,
    /// SC current limits (A) and voltage window (V) from the controller's limits.
    pub i_sc_min: f64,
    pub i_sc_max: f64,
    pub v_sc_min: f64,
    pub v_sc_max: f64,
    /// Step length (s).
    pub h: f64,
}

/// The SC current to apply.
impl TrackingInput {
    /// The SC's terms (resistance, capacitance, current limits, voltage window) from the
    /// controller's limits; the sample's terms are zero, to be set with `..` struct update.
    pub fn for_limits(limits: &crate::control::HessLimits) -> Self {
        Self {
            p_demand_kw: 0.0,
            i_b_new: 0.0,
            i_b_old: 0.0,
            v_b_measured: 0.0,
            r_s_pack: 0.0,
            v_sc: 0.0,
            r_sc: limits.r_sc,
            c_sc: limits.c_sc,
            i_sc_min: limits.i_sc_min,
            i_sc_max: limits.i_sc_max,
            v_sc_min: limits.soc_sc_min * limits.v_sc_max,
            v_sc_max: limits.soc_sc_max * limits.v_sc_max,
            h: 0.0,
        }
    }
}

pub fn track(x: &TrackingInput) -> f64 {
    let v_b_new = x.v_b_measured - x.r_s_pack * (x.i_b_new - x.i_b_old);
    let p_sc_w = x.p_demand_kw * 1000.0 - v_b_new * x.i_b_new;
    let i = sc_current_for_power(p_sc_w, x.v_sc, x.r_sc);
    // Keep the SC voltage inside its window at the end of the step, then the current bounds.
    let i_soc_max = (x.v_sc - x.v_sc_min) * x.c_sc / x.h;
    let i_soc_min = (x.v_sc - x.v_sc_max) * x.c_sc / x.h;
    let lo = x.i_sc_min.max(i_soc_min.min(0.0));
    let hi = x.i_sc_max.min(i_soc_max.max(0.0));
    i.clamp(lo, hi.max(lo))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sc_current_delivers_the_power_at_the_terminals() {
        for p in [-150e3, -1e3, 0.0, 2e3, 80e3] {
            let (v, r) = (560.0, 0.043);
            let i = sc_current_for_power(p, v, r);
            assert!(
                ((v - r * i) * i - p).abs() < 1e-6 * p.abs().max(1.0),
                "p {p}: {}",
                (v - r * i) * i
            );
        }
    }

    #[test]
    fn limits_hold() {
        let x = TrackingInput {
            p_demand_kw: 400.0,
            i_b_new: 200.0,
            i_b_old: 200.0,
            v_b_measured: 400.0,
            r_s_pack: 0.064,
            v_sc: 500.0,
            r_sc: 0.043,
            c_sc: 63.0,
            i_sc_min: -240.0,
            i_sc_max: 240.0,
            v_sc_min: 312.5,
            v_sc_max: 618.75,
            h: 1.0,
        };
        assert_eq!(track(&x), 240.0);
        let low = TrackingInput { v_sc: 312.6, ..x };
        assert!(track(&low) <= (312.6 - 312.5) * 63.0 + 1e-9);
    }
}
