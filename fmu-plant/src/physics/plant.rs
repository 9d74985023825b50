//! The HESS plant: battery pack ECM, the monitored 18650 cell, the supercapacitor, the noisy
//! cell-voltage sensor and the energy meters, advanced together over one communication step.

use super::PhysicsError;
use super::ecm::{EcmParams, EcmState};
use super::noise::NoiseRng;
use super::ocv::OcvCurve;
use super::sc::ScParams;

/// Every parameter of the plant. Defaults: the paper's Table I (pack, SC) and Table II (cell).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantParams {
    pub ocv: OcvCurve,
    /// Battery pack (Table I: R_s = 64 mΩ, Q = 300 Ah, 384 V ≈ 106 × 3.63 V). The paper gives no
    /// pack RC pair; we scale the cell's by the pack/cell ohmic ratio (R_t = 0.64 × 33 mΩ, τ = 17 s).
    pub pack: EcmParams,
    /// The monitored cell (Table II), driven by `cell_current_scale × i_b`.
    pub cell: EcmParams,
    /// Ratio of cell current to pack current (paper: 0.08).
    pub cell_current_scale: f64,
    pub sc: ScParams,
    /// Initial states.
    pub soc_b_start: f64,
    pub soc_cell_start: f64,
    pub soc_sc_start: f64,
    /// Standard deviation of the cell-voltage sensor noise (V).
    pub v_cell_noise_std: f64,
    /// Seed of the noise generator.
    pub seed: i32,
    /// Resistance growth (R_s and R_t of pack and cell), fraction per hour of simulated time.
    pub resistance_growth_per_hour: f64,
    /// Capacity fade (pack and cell), fraction per hour of simulated time.
    pub capacity_fade_per_hour: f64,
}

impl Default for PlantParams {
    fn default() -> Self {
        let cell = EcmParams {
            r_s: 0.100,
            r_t: 0.033,
            tau: 17.0,
            q_ah: 2.44,
            eta: 0.98,
            n_series: 1.0,
        };
        let ratio = 0.064 / cell.r_s;
        Self {
            ocv: OcvCurve::default(),
            pack: EcmParams {
                r_s: 0.064,
                r_t: ratio * cell.r_t,
                tau: cell.tau,
                q_ah: 300.0,
                eta: 0.98,
                n_series: 106.0,
            },
            cell,
            cell_current_scale: 0.08,
            sc: ScParams {
                c: 63.0,
                r: 0.043,
                v_max: 625.0,
            },
            soc_b_start: 0.8,
            soc_cell_start: 0.9,
            soc_sc_start: 0.9,
            // A BMS cell-voltage front end of the LTC681x class: about 1 mV.
            v_cell_noise_std: 0.001,
            seed: 1,
            resistance_growth_per_hour: 0.0,
            capacity_fade_per_hour: 0.0,
        }
    }
}

impl PlantParams {
    /// Check every value; the error names the parameter and the accepted range.
    pub fn validate(&self) -> Result<(), PhysicsError> {
        let positive = |name: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(PhysicsError::Parameter {
                    name,
                    value: v,
                    rule: "finite and > 0",
                })
            }
        };
        let nonneg = |name: &'static str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(PhysicsError::Parameter {
                    name,
                    value: v,
                    rule: "finite and >= 0",
                })
            }
        };
        let open_unit = |name: &'static str, v: f64| {
            if v > 0.0 && v < 1.0 {
                Ok(())
            } else {
                Err(PhysicsError::Parameter {
                    name,
                    value: v,
                    rule: "strictly between 0 and 1",
                })
            }
        };
        let o = &self.ocv;
        for (name, v) in [
            ("K0", o.k0),
            ("K1", o.k1),
            ("K2", o.k2),
            ("K3", o.k3),
            ("K4", o.k4),
        ] {
            if !v.is_finite() {
                return Err(PhysicsError::Parameter {
                    name,
                    value: v,
                    rule: "finite",
                });
            }
        }
        let ecms = [
            (
                &self.pack,
                [
                    "r_s_pack", "r_t_pack", "tau_pack", "q_b_pack", "eta_pack", "n_series",
                ],
            ),
            (
                &self.cell,
                [
                    "r_s_cell",
                    "r_t_cell",
                    "tau_cell",
                    "q_cell",
                    "eta_cell",
                    "n_series_cell",
                ],
            ),
        ];
        for (e, [r_s, r_t, tau, q, eta, n]) in ecms {
            nonneg(r_s, e.r_s)?;
            nonneg(r_t, e.r_t)?;
            positive(tau, e.tau)?;
            positive(q, e.q_ah)?;
            if !(e.eta > 0.0 && e.eta <= 1.0) {
                return Err(PhysicsError::Parameter {
                    name: eta,
                    value: e.eta,
                    rule: "in (0, 1]",
                });
            }
            positive(n, e.n_series)?;
        }
        nonneg("cell_current_scale", self.cell_current_scale)?;
        positive("c_sc", self.sc.c)?;
        nonneg("r_sc", self.sc.r)?;
        positive("v_sc_max", self.sc.v_max)?;
        open_unit("soc_b_start", self.soc_b_start)?;
        open_unit("soc_cell_start", self.soc_cell_start)?;
        if !(0.0..=1.0).contains(&self.soc_sc_start) {
            return Err(PhysicsError::Parameter {
                name: "soc_sc_start",
                value: self.soc_sc_start,
                rule: "in [0, 1]",
            });
        }
        nonneg("v_cell_noise_std", self.v_cell_noise_std)?;
        nonneg(
            "resistance_growth_per_hour",
            self.resistance_growth_per_hour,
        )?;
        if !(self.capacity_fade_per_hour.is_finite()
            && (0.0..1.0).contains(&self.capacity_fade_per_hour))
        {
            return Err(PhysicsError::Parameter {
                name: "capacity_fade_per_hour",
                value: self.capacity_fade_per_hour,
                rule: "in [0, 1)",
            });
        }
        Ok(())
    }

    /// Drift factors at time `t` (s): (resistance multiplier, capacity multiplier). Capacity never
    /// fades below 1 % so that a long run with fade stays defined.
    fn drift(&self, t: f64) -> (f64, f64) {
        let hours = t / 3600.0;
        (
            1.0 + self.resistance_growth_per_hour * hours,
            (1.0 - self.capacity_fade_per_hour * hours).max(0.01),
        )
    }

    /// The ECM parameters in effect at time `t` (drift applied, held constant over a step).
    fn at_time(e: &EcmParams, (r, q): (f64, f64)) -> EcmParams {
        EcmParams {
            r_s: e.r_s * r,
            r_t: e.r_t * r,
            q_ah: e.q_ah * q,
            ..*e
        }
    }
}

/// Energy meters (J), integrated exactly over every step since the start.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EnergyMeters {
    /// `∫ v_OC,pack i_b dt`.
    pub battery_internal: f64,
    /// `∫ v_SC i_SC dt`.
    pub sc_internal: f64,
    /// `∫ (v_b i_b + v_t i_SC) dt`.
    pub delivered: f64,
    /// Internal − delivered: ohmic losses, the RC pair's share and the SC resistance.
    pub loss: f64,
}

/// Everything the plant shows at the current time, with the inputs currently applied.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantOutputs {
    pub v_b: f64,
    pub v_oc_b: f64,
    pub soc_b: f64,
    pub i_cell: f64,
    pub v_cell: f64,
    pub v_cell_true: f64,
    pub soc_cell: f64,
    pub v_c_cell: f64,
    pub r_s_cell: f64,
    pub q_cell_ah: f64,
    pub v_sc: f64,
    pub v_t: f64,
    pub soc_sc: f64,
    pub p_b_kw: f64,
    pub p_sc_kw: f64,
    pub e_b_internal_kj: f64,
    pub e_sc_internal_kj: f64,
    pub e_delivered_kj: f64,
    pub e_loss_kj: f64,
}

/// The plant's complete state: parameters, time, physical states, noise generator and meters.
#[derive(Debug, Clone, PartialEq)]
pub struct Plant {
    pub(crate) params: PlantParams,
    pub(crate) time: f64,
    pub(crate) pack: EcmState,
    pub(crate) cell: EcmState,
    pub(crate) v_sc: f64,
    pub(crate) rng: NoiseRng,
    /// Noise sample of the current step (drawn once per step, never in a getter).
    pub(crate) noise: f64,
    pub(crate) meters: EnergyMeters,
}

impl Plant {
    /// A plant at time `t0` in its initial state. Fails on an invalid parameter.
    pub fn new(params: PlantParams, t0: f64) -> Result<Self, PhysicsError> {
        params.validate()?;
        if !t0.is_finite() {
            return Err(PhysicsError::Parameter {
                name: "start time",
                value: t0,
                rule: "finite",
            });
        }
        let mut rng = NoiseRng::new(params.seed as u32 as u64);
        let noise = rng.standard_normal();
        Ok(Self {
            params,
            time: t0,
            pack: EcmState {
                soc: params.soc_b_start,
                v_c: 0.0,
            },
            cell: EcmState {
                soc: params.soc_cell_start,
                v_c: 0.0,
            },
            v_sc: params.soc_sc_start * params.sc.v_max,
            rng,
            noise,
            meters: EnergyMeters::default(),
        })
    }

    pub fn params(&self) -> &PlantParams {
        &self.params
    }

    pub fn time(&self) -> f64 {
        self.time
    }

    pub fn meters(&self) -> &EnergyMeters {
        &self.meters
    }

    /// Advance by `h` s with the battery current `i_b` and SC current `i_sc` (A, positive
    /// discharges) held over the step. On error nothing changes.
    pub fn step(&mut self, i_b: f64, i_sc: f64, h: f64) -> Result<(), PhysicsError> {
        if !(h.is_finite() && h > 0.0) {
            return Err(PhysicsError::StepSize { h });
        }
        for (name, value) in [("i_b", i_b), ("i_sc", i_sc)] {
            if !value.is_finite() {
                return Err(PhysicsError::Input { name, value });
            }
        }
        let drift = self.params.drift(self.time);
        let pack = PlantParams::at_time(&self.params.pack, drift);
        let cell = PlantParams::at_time(&self.params.cell, drift);
        let ocv = &self.params.ocv;
        let (pack_next, e_b) = pack
            .step(ocv, &self.pack, i_b, h)
            .map_err(|e| e.named("soc_b"))?;
        let i_cell = self.params.cell_current_scale * i_b;
        let (cell_next, _) = cell
            .step(ocv, &self.cell, i_cell, h)
            .map_err(|e| e.named("soc_cell"))?;
        let (v_sc_next, e_sc) = self.params.sc.step(self.v_sc, i_sc, h)?;

        self.pack = pack_next;
        self.cell = cell_next;
        self.v_sc = v_sc_next;
        self.time += h;
        let m = &mut self.meters;
        m.battery_internal += e_b.internal;
        m.sc_internal += e_sc.internal;
        m.loss += e_b.loss + e_sc.loss;
        m.delivered += (e_b.internal - e_b.loss) + (e_sc.internal - e_sc.loss);
        self.noise = self.rng.standard_normal();
        Ok(())
    }

    /// Set the time without changing the state (the importer's communication point is the clock).
    pub fn set_time(&mut self, t: f64) {
        self.time = t;
    }

    /// Outputs at the current time with inputs `i_b`, `i_sc` applied (terminal voltages and
    /// powers feed through directly).
    pub fn outputs(&self, i_b: f64, i_sc: f64) -> PlantOutputs {
        let p = &self.params;
        let drift = p.drift(self.time);
        let pack = PlantParams::at_time(&p.pack, drift);
        let cell = PlantParams::at_time(&p.cell, drift);
        let v_b = pack.terminal_voltage(&p.ocv, &self.pack, i_b);
        let i_cell = p.cell_current_scale * i_b;
        let v_cell_true = cell.terminal_voltage(&p.ocv, &self.cell, i_cell);
        let v_t = p.sc.terminal_voltage(self.v_sc, i_sc);
        let m = &self.meters;
        PlantOutputs {
            v_b,
            v_oc_b: pack.n_series * p.ocv.v_oc(self.pack.soc),
            soc_b: self.pack.soc,
            i_cell,
            v_cell: v_cell_true + p.v_cell_noise_std * self.noise,
            v_cell_true,
            soc_cell: self.cell.soc,
            v_c_cell: self.cell.v_c,
            r_s_cell: cell.r_s,
            q_cell_ah: cell.q_ah,
            v_sc: self.v_sc,
            v_t,
            soc_sc: self.v_sc / p.sc.v_max,
            p_b_kw: v_b * i_b / 1000.0,
            p_sc_kw: v_t * i_sc / 1000.0,
            e_b_internal_kj: m.battery_internal / 1000.0,
            e_sc_internal_kj: m.sc_internal / 1000.0,
            e_delivered_kj: m.delivered / 1000.0,
            e_loss_kj: m.loss / 1000.0,
        }
    }
}
