//! Longitudinal vehicle model: speed trace → electric power demand on the HESS.
//!
//! Over each sample interval the speed and the grade are taken at their means and the
//! acceleration as the difference quotient: `F = m a + ½ ρ C_d A v² + m g C_r + m g sin θ` with
//! `θ = atan(grade / 100)`, `P_wheel = F v`. Traction draws
//! `P_wheel / η_dt`; braking returns `P_wheel · η_regen · k_regen` (k_regen: the share of braking
//! done electrically).

use serde::{Deserialize, Serialize};

use super::cycle::DriveCycle;

/// Default: the ADVISOR 40 ft transit bus (DESIGN.md).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Vehicle {
    /// Mass (kg).
    pub mass_kg: f64,
    /// Aerodynamic drag coefficient.
    pub drag_coefficient: f64,
    /// Frontal area (m²).
    pub frontal_area_m2: f64,
    /// Rolling-resistance coefficient.
    pub rolling_coefficient: f64,
    /// Air density (kg/m³).
    pub air_density: f64,
    /// Drivetrain efficiency in traction.
    pub eta_drivetrain: f64,
    /// Efficiency of regenerative braking.
    pub eta_regen: f64,
    /// Share of braking recovered electrically.
    pub k_regen: f64,
}

impl Default for Vehicle {
    fn default() -> Self {
        Self {
            mass_kg: 15_940.0,
            drag_coefficient: 0.79,
            frontal_area_m2: 7.24,
            rolling_coefficient: 0.00938,
            air_density: 1.23,
            eta_drivetrain: 0.9,
            eta_regen: 0.9,
            k_regen: 0.9,
        }
    }
}

const G: f64 = 9.81;

impl Vehicle {
    /// Check every value; the error names the field.
    pub fn validate(&self) -> Result<(), String> {
        let positive = [
            ("mass_kg", self.mass_kg),
            ("frontal_area_m2", self.frontal_area_m2),
            ("air_density", self.air_density),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("vehicle.{name} = {v}: must be finite and > 0"));
            }
        }
        let nonneg = [
            ("drag_coefficient", self.drag_coefficient),
            ("rolling_coefficient", self.rolling_coefficient),
        ];
        for (name, v) in nonneg {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("vehicle.{name} = {v}: must be finite and >= 0"));
            }
        }
        for (name, v) in [
            ("eta_drivetrain", self.eta_drivetrain),
            ("eta_regen", self.eta_regen),
        ] {
            if !(v > 0.0 && v <= 1.0) {
                return Err(format!("vehicle.{name} = {v}: must be in (0, 1]"));
            }
        }
        // k_regen = 0 is allowed: all braking by friction.
        if !(0.0..=1.0).contains(&self.k_regen) {
            return Err(format!(
                "vehicle.k_regen = {}: must be in [0, 1]",
                self.k_regen
            ));
        }
        Ok(())
    }

    /// Power demand (kW) on each interval `[k dt, (k+1) dt)` of the cycle.
    pub fn power_demand_kw(&self, cycle: &DriveCycle) -> Vec<f64> {
        cycle
            .speed_mps
            .windows(2)
            .zip(cycle.grade_percent.windows(2))
            .map(|(w, g)| {
                let v = 0.5 * (w[0] + w[1]);
                let a = (w[1] - w[0]) / cycle.dt;
                let grade = (0.5 * (g[0] + g[1]) / 100.0).atan().sin();
                let rolling = if v > 0.0 {
                    self.mass_kg * G * self.rolling_coefficient
                } else {
                    0.0
                };
                let force = self.mass_kg * a
                    + 0.5 * self.air_density * self.drag_coefficient * self.frontal_area_m2 * v * v
                    + rolling
                    + self.mass_kg * G * grade;
                let p_wheel = force * v;
                let p = if p_wheel >= 0.0 {
                    p_wheel / self.eta_drivetrain
                } else {
                    p_wheel * self.eta_regen * self.k_regen
                };
                p / 1000.0
            })
            .collect()
    }
}

/// A power-demand profile repeated over `cycles` drive cycles, piecewise constant.
#[derive(Debug, Clone, PartialEq)]
pub struct DemandProfile {
    pub dt: f64,
    pub p_kw: Vec<f64>,
    pub cycles: usize,
}

impl DemandProfile {
    pub fn new(vehicle: &Vehicle, cycle: &DriveCycle, cycles: usize) -> Self {
        Self {
            dt: cycle.dt,
            p_kw: vehicle.power_demand_kw(cycle),
            cycles,
        }
    }

    /// A measured power log as the demand, repeated over `cycles` (no vehicle model).
    pub fn from_log(log: &super::cycle::PowerLog, cycles: usize) -> Self {
        Self {
            dt: log.dt,
            p_kw: log.p_kw.clone(),
            cycles,
        }
    }

    /// Duration of one cycle (s).
    pub fn cycle_duration(&self) -> f64 {
        self.dt * self.p_kw.len() as f64
    }

    /// Total duration (s).
    pub fn duration(&self) -> f64 {
        self.cycle_duration() * self.cycles as f64
    }

    /// Demand (kW) at time `t` (s from the start), held over each interval, cycles repeated.
    pub fn at(&self, t: f64) -> f64 {
        let k = (t / self.dt + 1e-9).floor().max(0.0) as usize;
        self.p_kw[k % self.p_kw.len()]
    }

    /// Net energy per cycle (kJ).
    pub fn net_energy_per_cycle_kj(&self) -> f64 {
        self.p_kw.iter().sum::<f64>() * self.dt
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn manhattan_with_the_default_bus_matches_the_design_figures() {
        let cycle = DriveCycle::load("manhattan").unwrap();
        let d = DemandProfile::new(&Vehicle::default(), &cycle, 1);
        let net = d.net_energy_per_cycle_kj();
        let peak = d.p_kw.iter().cloned().fold(f64::MIN, f64::max);
        // DESIGN.md: about 9 886 kJ net per cycle, peaks near 226 kW.
        assert!((net - 9886.0).abs() < 10.0, "net {net} kJ");
        assert!((peak - 226.0).abs() < 3.0, "peak {peak} kW");
        assert_eq!(d.at(0.5), d.p_kw[0]);
        assert_eq!(d.at(d.cycle_duration() + 2.0), d.p_kw[2]);
    }

    #[test]
    fn invalid_vehicle_values_name_the_field() {
        let v = Vehicle {
            eta_regen: 1.5,
            ..Vehicle::default()
        };
        assert!(v.validate().unwrap_err().contains("vehicle.eta_regen"));
        let v = Vehicle {
            mass_kg: f64::NAN,
            ..Vehicle::default()
        };
        assert!(v.validate().unwrap_err().contains("vehicle.mass_kg"));
    }
}
