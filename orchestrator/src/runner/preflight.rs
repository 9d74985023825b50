//! Pre-flight check: before any arm is simulated, bound the charge each storage must deliver over
//! the planned run and refuse a configuration that would drive the monitored cell or the pack out
//! of the FMU's range `SoC ∈ (0, 1)` (the FMU then refuses the step with `fmi2Discard`).
//!
//! The bound, for every time `t` of the longest arm:
//!
//! ```text
//! E_b(t) ≥ E_d(t) − L        E_d: net demand energy over [0, t), each interval clipped to what
//!                                 the HESS can deliver / absorb at its current limits (kJ)
//!                             L: what the SC lends, ½ C (v_0² − v_end²)
//! E_b(z) = n_s (Q_b / η_b) ∫_z^{z_0} v_OC(ζ) dζ   exact: the battery's internal energy is a
//!                                                function of its SoC alone (no capacity fade)
//! charge through the pack  Q_b (z_0 − z) / η_b;  the cell carries cell_current_scale of it, and
//! its SoC falls by η_cell × that / Q_cell
//! ```
//!
//! Of the losses only the pack's ohmic loss is counted, by its least value for the charge `q`
//! drawn by `t`: `R_s,pack q² / t` (Cauchy–Schwarz); the SC's and the RC pair's losses are left
//! out, and the injection adds no net charge over whole periods. Two values of `L`:
//!
//! - **certain** (a lower bound): the SC gives all it can down to `soc_sc_min`,
//!   `L = ½ C (v_0² − v_min²)`. When even this leaves the range, no controller can finish the run.
//! - **needed** (an estimate of what the configured MPCs draw): the SC sits at their reference
//!   `v_ref = 0.9 v_SC,max` (the λ1 term), `L = ½ C (v_0² − v_ref²)`, zero from the presets' 90 %.
//!   It errs both ways by a few %: within a cycle the SC swings below its reference (lending up
//!   to ≈ 0.9 MJ on Manhattan), over several cycles the uncounted losses (≈ 3.5 % of the energy)
//!   weigh more. Measured on the built-in cycles with both presets (`tests/scenarios.rs`):
//!   needed / drawn from 0.99 (3 Manhattan cycles: 20.27 vs 20.45 Ah) to 1.12 (1 NY bus cycle:
//!   2.23 vs 2.00 Ah); the certain bound 2.25 and 15.57 Ah for 1 and 3 Manhattan cycles. A run
//!   is refused when the needed charge leaves the FMU's range; margins under 10 % are warned of.

use std::collections::BTreeMap;

use serde::Serialize;

use crate::control::HessLimits;
use crate::scenario::DemandProfile;

/// Warn when less than this share of the cell's (or pack's) charge is left at the worst time.
pub const MARGIN_WARNING: f64 = 0.10;

/// The corrected OCV curve of the plant (`fmu-plant/src/physics/ocv.rs`), from its parameters.
#[derive(Debug, Clone, Copy)]
struct Ocv([f64; 5]);

impl Ocv {
    fn v(&self, z: f64) -> f64 {
        let [k0, k1, k2, k3, k4] = self.0;
        k0 - k1 / z - k2 * z - k3 * z.ln() + k4 * (1.0 - z).ln()
    }

    /// An antiderivative of `v` on (0, 1).
    fn integral(&self, z: f64) -> f64 {
        let [k0, k1, k2, k3, k4] = self.0;
        let y = 1.0 - z;
        k0 * z - k1 * z.ln() - 0.5 * k2 * z * z - k3 * (z * z.ln() - z) + k4 * (y - y * y.ln())
    }

    /// Lowest SoC at which the OCV is still positive (below it the energy map is not monotone).
    fn z_positive(&self) -> f64 {
        let (mut lo, mut hi) = (1e-9, 0.5);
        if self.v(hi) <= 0.0 {
            return hi;
        }
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if self.v(mid) > 0.0 {
                hi = mid
            } else {
                lo = mid
            }
        }
        hi
    }
}

/// One storage's budget at the worst time of the run.
#[derive(Debug, Clone, Serialize)]
pub struct Budget {
    /// `pack` or `cell`.
    pub storage: &'static str,
    pub capacity_ah: f64,
    /// Coulombic efficiency (`dz/dt = −η i / Q`, both directions).
    pub eta: f64,
    pub soc_start: f64,
    /// Charge that following the demand needs at the worst time (Ah, SC at its reference).
    pub needed_ah: f64,
    /// Charge no controller can avoid (Ah, SC emptied to `soc_sc_min`).
    pub certain_ah: f64,
    /// Lowest SoC the needed charge leaves (may be < 0: the run cannot finish).
    pub soc_min_needed: f64,
    /// Highest SoC the regeneration pushes it to (SC at its reference; may be ≥ 1).
    pub soc_max_needed: f64,
    /// First time the needed charge empties it, if it does (s).
    pub empty_at_s: Option<f64>,
}

impl Budget {
    /// Charge it can give from its start SoC down to 0 (Ah).
    pub fn holds_ah(&self) -> f64 {
        self.soc_start * self.capacity_ah / self.eta
    }

    /// Share of the start charge still left at the worst time.
    pub fn margin(&self) -> f64 {
        1.0 - self.needed_ah / self.holds_ah()
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct Preflight {
    /// Length of the longest arm (s).
    pub run_s: f64,
    /// Net demand energy over the run, before and after clipping to the HESS's limits (kJ).
    pub demand_kj: f64,
    pub demand_clipped_kj: f64,
    /// Largest cumulative clipped demand over the run (kJ).
    pub peak_cumulative_kj: f64,
    /// Internal energy the pack must give at the worst time (kJ; SC at its reference).
    pub pack_energy_needed_kj: f64,
    /// What the SC lends in the "needed" and the "certain" bound (kJ).
    pub sc_lends_needed_kj: f64,
    pub sc_lends_certain_kj: f64,
    pub pack: Budget,
    pub cell: Budget,
    pub warnings: Vec<String>,
    /// Why the run cannot be done, or `None`.
    pub refusal: Option<String>,
    /// The plant parameters checked (every Real parameter of the FMU as it runs).
    pub plant: BTreeMap<String, f64>,
}

/// The plant parameters the check needs, by the FMU's names.
const NEEDED: [&str; 17] = [
    "n_series",
    "r_s_pack",
    "eta_pack",
    "eta_cell",
    "q_b_pack",
    "soc_b_start",
    "q_cell",
    "soc_cell_start",
    "cell_current_scale",
    "c_sc",
    "v_sc_max",
    "soc_sc_start",
    "K0",
    "K1",
    "K2",
    "K3",
    "K4",
];

/// Check the run of `run_s` seconds over `demand` with the plant `params` (every value in
/// effect: FMU start values overlaid by `plant.parameters`) and the controllers' `limits`.
pub fn check(
    demand: &DemandProfile,
    run_s: f64,
    params: &BTreeMap<String, f64>,
    limits: &HessLimits,
) -> Result<Preflight, String> {
    let p = |name: &str| {
        params.get(name).copied().ok_or_else(|| {
            format!("pre-flight check: the plant has no parameter `{name}` (needed: {NEEDED:?})")
        })
    };
    let (n_s, q_b, z_b0) = (p("n_series")?, p("q_b_pack")?, p("soc_b_start")?);
    let (q_c, z_c0, scale) = (p("q_cell")?, p("soc_cell_start")?, p("cell_current_scale")?);
    let (eta_b, eta_c) = (p("eta_pack")?, p("eta_cell")?);
    let r_s = p("r_s_pack")?;
    let (c_sc, v_sc_max, z_sc0) = (p("c_sc")?, p("v_sc_max")?, p("soc_sc_start")?);
    let ocv = Ocv([p("K0")?, p("K1")?, p("K2")?, p("K3")?, p("K4")?]);

    // The HESS's power limits: battery at its highest OCV of the run, SC at its top voltage.
    let z_hi = z_b0.max(limits.soc_b_max).min(1.0 - 1e-6);
    let v_b_hi = n_s * ocv.v(z_hi);
    let v_sc_hi = limits.soc_sc_max * limits.v_sc_max;
    let traction_cap_kw = (v_b_hi * limits.i_b_max + v_sc_hi * limits.i_sc_max) / 1e3;
    let regen_cap_kw = (v_b_hi * -limits.i_b_min + v_sc_hi * -limits.i_sc_min) / 1e3;

    // Cumulative clipped demand at the end of every interval (kJ).
    let mut cumulative = Vec::new();
    let (mut e, mut e_raw, mut t) = (0.0, 0.0, 0.0);
    while t < run_s - 1e-9 {
        let h = demand.dt.min(run_s - t);
        let p_kw = demand.at(t);
        e_raw += p_kw * h;
        e += p_kw.clamp(-regen_cap_kw, traction_cap_kw) * h;
        t += h;
        cumulative.push((t, e));
    }
    let peak = cumulative.iter().map(|c| c.1).fold(0.0, f64::max);
    let trough = cumulative.iter().map(|c| c.1).fold(0.0, f64::min);

    let v0 = z_sc0 * v_sc_max;
    let half_c = 0.5 * c_sc / 1e3; // kJ / V²
    let v_ref = 0.9 * limits.v_sc_max;
    let v_min = limits.soc_sc_min * limits.v_sc_max;
    let lends_needed = half_c * (v0 * v0 - v_ref * v_ref);
    let lends_certain = (half_c * (v0 * v0 - v_min * v_min)).max(lends_needed);

    // Pack SoC after an internal energy `e_kj` (> 0 discharges); None: it leaves (0, 1).
    let pack_kj_per_soc = n_s * q_b * 3.6 / eta_b; // kJ per (V·unit SoC)
    let z_pos = ocv.z_positive();
    let soc_after = |e_kj: f64| -> Option<f64> {
        let target = ocv.integral(z_b0) - e_kj / pack_kj_per_soc;
        let (lo, hi) = (z_pos, 1.0 - 1e-12);
        if !(ocv.integral(lo) < target && target < ocv.integral(hi)) {
            return None;
        }
        let (mut lo, mut hi) = (lo, hi);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if ocv.integral(mid) < target {
                lo = mid
            } else {
                hi = mid
            }
        }
        Some(0.5 * (lo + hi))
    };
    // Pack charge (Ah, > 0 discharges) for an internal energy, saturating at the range's ends.
    let pack_ah = |e_kj: f64| match soc_after(e_kj) {
        Some(z) => q_b * (z_b0 - z) / eta_b,
        None if e_kj > 0.0 => q_b * z_b0 / eta_b,
        None => -q_b * (1.0 - z_b0) / eta_b,
    };
    // Internal energy the pack must give by `t` (kJ): the net demand less the SC's loan, plus
    // the least ohmic loss for the charge that takes.
    let with_loss = |e_kj: f64, t: f64| {
        let q_c = pack_ah(e_kj).max(0.0) * 3600.0;
        e_kj + r_s * q_c * q_c / t / 1e3
    };
    let worst = |lends: f64| {
        cumulative
            .iter()
            .map(|(t, e)| with_loss(e - lends, *t))
            .fold(-lends, f64::max)
    };
    let (need_needed, need_certain) = (worst(lends_needed), worst(lends_certain));
    let needed_pack_ah = pack_ah(need_needed);
    let certain_pack_ah = pack_ah(need_certain).max(0.0);
    let charged_pack_ah = -pack_ah(trough - lends_needed).min(0.0);
    let pack_empty = soc_after(need_needed).is_none_or(|z| z <= 0.0);

    // The cell empties when the pack has given `z_c0 q_c / scale`; find when that happens.
    let cell_share = |pack_ah: f64| eta_c * scale * pack_ah / q_c;
    let first_time = |empty: &dyn Fn(f64) -> bool| {
        cumulative
            .iter()
            .find(|(t, e)| empty(with_loss(*e - lends_needed, *t)))
            .map(|(t, _)| *t)
    };
    let cell_empty_at = first_time(&|e| z_c0 - cell_share(pack_ah(e)) <= 0.0);
    let pack_empty_at = first_time(&|e| soc_after(e).is_none_or(|z| z <= 0.0) && e > 0.0);
    let pack = Budget {
        storage: "pack",
        capacity_ah: q_b,
        eta: eta_b,
        soc_start: z_b0,
        needed_ah: needed_pack_ah,
        certain_ah: certain_pack_ah,
        soc_min_needed: if pack_empty {
            0.0
        } else {
            z_b0 - eta_b * needed_pack_ah / q_b
        },
        soc_max_needed: z_b0 + eta_b * charged_pack_ah / q_b,
        empty_at_s: pack_empty_at,
    };
    let cell = Budget {
        storage: "cell",
        capacity_ah: q_c,
        eta: eta_c,
        soc_start: z_c0,
        needed_ah: scale * needed_pack_ah,
        certain_ah: scale * certain_pack_ah,
        soc_min_needed: z_c0 - cell_share(needed_pack_ah),
        soc_max_needed: z_c0 + cell_share(charged_pack_ah),
        empty_at_s: cell_empty_at,
    };
    let mut out = Preflight {
        run_s,
        demand_kj: e_raw,
        demand_clipped_kj: e,
        peak_cumulative_kj: peak,
        pack_energy_needed_kj: need_needed,
        sc_lends_needed_kj: lends_needed,
        sc_lends_certain_kj: lends_certain,
        pack,
        cell,
        warnings: Vec::new(),
        refusal: None,
        plant: params.clone(),
    };
    out.judge(demand, limits);
    Ok(out)
}

/// The check of an experiment's arms: the longest arm, the FMU's parameters as they will run.
pub fn for_experiment(
    cfg: &crate::runner::RunConfig,
    demand: &DemandProfile,
    specs: &[crate::runner::ArmSpec],
) -> Result<Preflight, String> {
    let params = super::plant::effective_parameters(&cfg.plant.fmu, &cfg.plant.parameters)?;
    let run_s = specs.iter().map(|s| s.duration_s).fold(0.0, f64::max);
    check(demand, run_s, &params, &cfg.controller.limits)
}

const FIXES: &str = "fewer or shorter cycles (`scenario.cycles`, `scenario.max_duration_s`), \
a fuller start (`plant.parameters.soc_cell_start`, `plant.parameters.soc_b_start`), or a cell that \
carries its share of a consistently built pack (`plant.parameters.cell_current_scale` = 1 / n_p with \
`q_b_pack` = n_p q_cell, as in the `consistent-pack` preset); `--no-preflight` runs anyway";

impl Preflight {
    fn judge(&mut self, demand: &DemandProfile, limits: &HessLimits) {
        let run = format!(
            "the planned {:.0} s ({} × {:.0} s cycle{})",
            self.run_s,
            demand.cycles,
            demand.cycle_duration(),
            if self.run_s < demand.duration() - 1e-9 {
                ", cut by scenario.max_duration_s"
            } else {
                ""
            }
        );
        let needs = format!(
            "following the demand needs {:.2} Ah from the pack ({:.0} kJ at the worst time: the \
             net demand less the {:.0} kJ the SC lends as the MPCs hold it at 0.9 v_SC,max, plus \
             the least ohmic loss; even if the SC gave all {:.0} kJ it could down to soc_sc_min, \
             {:.2} Ah)",
            self.pack.needed_ah,
            self.pack_energy_needed_kj,
            self.sc_lends_needed_kj,
            self.sc_lends_certain_kj,
            self.pack.certain_ah
        );
        let mut refusals = Vec::new();
        for b in [&self.cell, &self.pack] {
            let (what, key_start, key_cap) = match b.storage {
                "cell" => ("the monitored cell", "soc_cell_start", "q_cell"),
                _ => ("the pack", "soc_b_start", "q_b_pack"),
            };
            let holds = b.holds_ah();
            let share = if b.storage == "cell" {
                format!(
                    "; the cell carries cell_current_scale × i_b: {:.3} Ah",
                    b.needed_ah
                )
            } else {
                String::new()
            };
            if b.soc_min_needed <= 0.0 {
                let certainty = if b.certain_ah >= holds {
                    "no controller can finish it"
                } else {
                    "the configured MPCs would not finish it; the estimate errs by a few %"
                };
                refusals.push(format!(
                    "{what} would be empty{}: over {run}, {needs}{share}, but starting at {key_start} = {} of {key_cap} = {} Ah it can give {:.3} Ah ({certainty})",
                    b.empty_at_s
                        .map(|t| format!(" at about t = {t:.0} s"))
                        .unwrap_or_default(),
                    b.soc_start,
                    b.capacity_ah,
                    holds
                ));
            } else if b.soc_max_needed >= 1.0 {
                refusals.push(format!(
                    "{what} would be overcharged by the regeneration: over {run} its SoC would reach {:.3} from {key_start} = {} (SC at its reference, losses not counted)",
                    b.soc_max_needed, b.soc_start
                ));
            } else if b.margin() < MARGIN_WARNING {
                self.warnings.push(format!(
                    "{what} ends with only {:.1} % of its start charge left (needs {:.3} of {:.3} Ah; the bound leaves out losses, so the real margin is smaller)",
                    100.0 * b.margin(),
                    b.needed_ah,
                    holds
                ));
            }
        }
        if self.pack.soc_min_needed > 0.0 && self.pack.soc_min_needed < limits.soc_b_min {
            self.warnings.push(format!(
                "the pack would fall to SoC {:.3}, below the MPCs' controller.limits.soc_b_min = {}: demand will go unmet",
                self.pack.soc_min_needed, limits.soc_b_min
            ));
        }
        if !refusals.is_empty() {
            self.refusal = Some(format!(
                "pre-flight check: {}. Fix: {FIXES}.",
                refusals.join("; and ")
            ));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::runner::config::{PAPER_PRESET, RunConfig};

    /// The `paper` preset's plant (its `plant.parameters` over the FMU's other start values).
    fn paper_plant() -> (RunConfig, BTreeMap<String, f64>) {
        let cfg = RunConfig::from_toml("paper.toml", PAPER_PRESET).unwrap();
        let mut p: BTreeMap<String, f64> = [
            ("eta_pack", 0.98),
            ("eta_cell", 0.98),
            ("K0", 2.6031),
            ("K1", 0.0674),
            ("K2", -1.527),
            ("K3", 0.6265),
            ("K4", -0.0297),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
        p.extend(cfg.plant.parameters.clone());
        (cfg, p)
    }

    fn check_cycles(cycles: usize, params: &BTreeMap<String, f64>) -> Preflight {
        let (mut cfg, _) = paper_plant();
        cfg.scenario.cycles = cycles;
        let demand = cfg.demand().unwrap();
        check(&demand, demand.duration(), params, &cfg.controller.limits).unwrap()
    }

    #[test]
    fn the_paper_cell_lasts_four_manhattan_cycles_not_five() {
        let (_, params) = paper_plant();
        let three = check_cycles(3, &params);
        assert!(
            three.refusal.is_none() && three.warnings.is_empty(),
            "{three:?}"
        );
        // The needed bound sits between the certain one and the cell's charge.
        assert!(three.cell.certain_ah < three.cell.needed_ah);
        assert!(three.cell.needed_ah < three.cell.holds_ah());
        let four = check_cycles(4, &params);
        assert!(four.refusal.is_none(), "{four:?}");
        assert!(
            four.warnings.iter().any(|w| w.contains("monitored cell")),
            "{four:?}"
        );
        let five = check_cycles(5, &params);
        let r = five.refusal.clone().expect("refused");
        for needle in [
            "monitored cell would be empty at about t = ",
            "soc_cell_start = 0.9",
            "q_cell = 2.44",
            "scenario.cycles",
            "cell_current_scale",
            "consistent-pack",
            "--no-preflight",
            &format!("{:.2} Ah from the pack", five.pack.needed_ah),
        ] {
            assert!(r.contains(needle), "{needle:?} not in {r}");
        }
        // A fuller cell or a smaller share of the pack current fixes it.
        let mut p = params.clone();
        p.insert("cell_current_scale".into(), 0.04);
        assert!(check_cycles(5, &p).refusal.is_none());
        // An SC that starts low must be charged by the pack as well: more charge needed.
        p = params.clone();
        p.insert("soc_sc_start".into(), 0.6);
        assert!(check_cycles(3, &p).cell.needed_ah > three.cell.needed_ah);
    }

    #[test]
    fn a_missing_parameter_is_named() {
        let (_, mut params) = paper_plant();
        params.remove("q_cell");
        let (cfg, _) = paper_plant();
        let d = cfg.demand().unwrap();
        let e = check(&d, 10.0, &params, &cfg.controller.limits).unwrap_err();
        assert!(e.contains("`q_cell`"), "{e}");
    }

    #[test]
    fn the_ocv_antiderivative_matches_a_numerical_integral() {
        let ocv = Ocv([2.6031, 0.0674, -1.527, 0.6265, -0.0297]);
        let (a, b) = (0.2, 0.9);
        let n = 20_000;
        let h = (b - a) / n as f64;
        let simpson: f64 = (0..n)
            .map(|k| {
                let x = a + k as f64 * h;
                h / 6.0 * (ocv.v(x) + 4.0 * ocv.v(x + 0.5 * h) + ocv.v(x + h))
            })
            .sum();
        assert!((ocv.integral(b) - ocv.integral(a) - simpson).abs() < 1e-9);
        assert!(ocv.v(ocv.z_positive()).abs() < 1e-6);
    }
}
