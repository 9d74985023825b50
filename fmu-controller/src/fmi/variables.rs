//! The controller's FMI interface as one table: inputs, outputs and parameters with their value
//! references, types, ranges and descriptions. `modelDescription.xml` and the GUID are generated
//! from it; `fmi2Set*`/`fmi2Get*` dispatch on it.
//!
//! The Real/Integer/Boolean parameters are the keys of the `hess run` configuration's
//! `[controller]`, `[estimator]` and `[vehicle]` sections (the per-MPC `limits` are copies of
//! `controller.limits` and are not separate keys), named by their path, e.g.
//! `controller.mpc_plus_0p5hz.lambda1`; their defaults are the paper preset's SIC arm as `hess
//! reproduce` scores it (`[sequential_tuned]` over `[estimator]`; the joint EKF's keys are not
//! the unit's and are left out). String-valued keys
//! (`injection.mode`, `sequencer.switching.mode`) are fixed by the preset and the `arm` choice.

use std::sync::LazyLock;

use orchestrator::runner::digital::{Arm, DemandSource, DigitalConfig, DigitalOutput};

pub type ValueReference = u32;

/// Index of each input in the input vector.
pub const P_DEMAND: usize = 0;
pub const SOC_B: usize = 1;
pub const V_SC: usize = 2;
pub const I_CELL: usize = 3;
pub const V_CELL: usize = 4;
pub const V_B: usize = 5;
pub const N_INPUTS: usize = 6;

/// How a variable maps onto the controller.
#[derive(Clone)]
pub enum Access {
    RealInput(usize),
    RealOutput(fn(&DigitalOutput) -> f64),
    IntegerOutput(fn(&DigitalOutput) -> i32),
    /// A configuration key (path into the JSON form of [`DigitalConfig`]) with its closed range.
    RealParameter {
        path: Vec<String>,
        min: f64,
        max: f64,
    },
    IntegerParameter {
        path: Vec<String>,
        min: i64,
        max: i64,
    },
    BooleanParameter(BoolParameter),
    /// An enumeration parameter (`fmi2SetInteger`), items numbered from 1.
    EnumParameter(EnumParameter),
}

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum EnumParameter {
    Arm,
    DemandSource,
}

#[derive(Clone, PartialEq, Eq, Debug)]
pub enum BoolParameter {
    PowerTracking,
    Key(Vec<String>),
}

impl EnumParameter {
    pub fn type_name(self) -> &'static str {
        match self {
            EnumParameter::Arm => "Arm",
            EnumParameter::DemandSource => "DemandSource",
        }
    }

    /// `(name, description)` of the items 1..=n.
    pub fn items(self) -> Vec<(&'static str, &'static str)> {
        match self {
            EnumParameter::Arm => Arm::ALL
                .iter()
                .map(|a| {
                    (
                        a.name(),
                        match a {
                            Arm::Sic => "MPC+ 0.5 Hz -> MPC+ 0.05 Hz -> MPC- following the sequential estimator, R_s estimate fed back",
                            Arm::Baseline => "MPC- with the multi-scale EKF",
                            Arm::MpcMinus => "MPC- alone, nominal R_s",
                            Arm::MpcPlus0p5Hz => "MPC+ 0.5 Hz alone, nominal R_s",
                            Arm::MpcPlus0p05Hz => "MPC+ 0.05 Hz alone, nominal R_s",
                        },
                    )
                })
                .collect(),
            EnumParameter::DemandSource => DemandSource::ALL
                .iter()
                .map(|d| {
                    (
                        d.name(),
                        match d {
                            DemandSource::Input => "the p_demand input",
                            DemandSource::Manhattan => "built-in Manhattan bus cycle through the vehicle model, repeated",
                            DemandSource::Nybus => "built-in New York bus cycle through the vehicle model, repeated",
                            DemandSource::Cbdbus => "built-in CBD bus cycle through the vehicle model, repeated",
                        },
                    )
                })
                .collect(),
        }
    }
}

pub struct Variable {
    pub name: String,
    pub vr: ValueReference,
    pub unit: &'static str,
    pub description: String,
    pub access: Access,
}

macro_rules! out_r {
    ($name:literal, $vr:literal, $unit:literal, $desc:literal, $field:ident) => {
        Variable {
            name: $name.into(),
            vr: $vr,
            unit: $unit,
            description: $desc.into(),
            access: Access::RealOutput(|o| o.$field),
        }
    };
}
macro_rules! out_i {
    ($name:literal, $vr:literal, $desc:literal, $get:expr) => {
        Variable {
            name: $name.into(),
            vr: $vr,
            unit: "",
            description: $desc.into(),
            access: Access::IntegerOutput($get),
        }
    };
}

fn input(name: &str, vr: ValueReference, unit: &'static str, desc: &str, i: usize) -> Variable {
    Variable {
        name: name.into(),
        vr,
        unit,
        description: desc.into(),
        access: Access::RealInput(i),
    }
}

/// Closed ranges of the configuration keys, by the key's last component (`None`: unbounded,
/// finite). Every key must have a rule (tested).
pub fn key_range(path: &[String]) -> Option<Option<(f64, f64)>> {
    let leaf = path.last()?.as_str();
    let r = |a: f64, b: f64| Some(Some((a, b)));
    match leaf {
        "r_s_cell_to_pack" => r(1e-6, 1e6),
        "r_s" => r(1e-6, 100.0),
        "r_sc" => r(0.0, 100.0),
        "q_b_ah" | "c_sc" => r(1e-3, 1e6),
        "v_b" | "v_sc_max" => r(1.0, 1e5),
        "i_b_min" | "i_sc_min" => r(-1e5, 0.0),
        "i_b_max" | "i_sc_max" => r(0.0, 1e5),
        "soc_b_min" | "soc_b_max" | "soc_sc_min" | "soc_sc_max" | "soc" => r(0.0, 1.0),
        "horizon" => r(1.0, 200.0),
        "ts" => r(1e-3, 3600.0),
        "lambda1" => r(0.0, 1e9),
        "epsilon_kw" => r(0.0, 1e4),
        "slack_weight_per_kw" | "lambda2" => r(0.0, 1e12),
        "f_hz" => r(1e-4, 100.0),
        "i_ex_min" | "i_ex_max" => r(0.0, 1e4),
        "tol_gap_abs" | "tol_gap_rel" | "tol_feas" => r(1e-14, 1.0),
        "max_iter" => r(1.0, 100_000.0),
        "eta" | "eta_drivetrain" | "eta_regen" | "k_regen" => r(0.0, 1.0),
        "v_noise_std_v" => r(1e-9, 1.0),
        "k0" | "k1" | "k2" | "k3" | "k4" => Some(None),
        "r_s_ohm" | "r_t_ohm" => r(1e-6, 10.0),
        "tau_s" => r(1e-3, 1e5),
        "inv_q_per_ah" => r(1e-4, 1e3),
        "v_c_v" => r(-10.0, 10.0),
        "r_min_ohm" | "r_max_ohm" => r(0.0, 100.0),
        "tau_min_s" | "tau_max_s" => r(1e-3, 1e6),
        "inv_q_min_per_ah" | "inv_q_max_per_ah" => r(1e-6, 1e4),
        "window_s" => r(0.0, 1e6),
        "min_current_rms_a" => r(0.0, 1e4),
        "cutoff_hz" => r(1e-6, 100.0),
        "g0" => r(-1.0, 1.0),
        "inv_q_max_soc_std" => r(0.0, 1.0),
        "iterations" => r(1.0, 1000.0),
        "macro_samples" => r(1.0, 1e6),
        "max_rel_step" | "max_rel_change" | "max_rel_std" => r(0.0, 10.0),
        "step1_s" | "step2_s" => r(0.0, 1e9),
        "mass_kg" => r(1.0, 1e6),
        "drag_coefficient" => r(0.0, 10.0),
        "frontal_area_m2" => r(0.0, 1e3),
        "rolling_coefficient" => r(0.0, 1.0),
        "air_density" => r(0.0, 100.0),
        "r_growth_per_hour" | "q_fade_per_hour" => r(0.0, 1.0),
        "memory_s" | "settle_s" | "reidentify_period_s" => r(0.0, 1e9),
        "nis_z" => r(1e-3, 100.0),
        "r_s_min_ohm" | "r_s_max_ohm" | "r_t_min_ohm" | "r_t_max_ohm" => r(0.0, 100.0),
        "q_min_ah" | "q_max_ah" => r(1e-6, 1e6),
        l if l.contains("_std0") || l.ends_with("_rw") || l.contains("_rw_") => r(0.0, 1e6),
        _ => None,
    }
}

/// The JSON form of the configuration keys (`controller`, `estimator`, `vehicle`).
pub fn config_json(cfg: &DigitalConfig) -> serde_json::Value {
    serde_json::to_value(cfg).expect("the configuration serializes")
}

/// Leaves of the configuration that are parameters, in sorted path order.
fn flatten(
    v: &serde_json::Value,
    path: &mut Vec<String>,
    out: &mut Vec<(Vec<String>, serde_json::Value)>,
) {
    match v {
        serde_json::Value::Object(map) => {
            for (k, child) in map {
                // Per-MPC limits are copies of controller.limits; the joint EKF is not one of the
                // unit's estimators (it is `hess identify`'s and the study's).
                if (k == "limits" && path.len() == 2) || (k == "joint" && path.len() == 1) {
                    continue;
                }
                path.push(k.clone());
                flatten(child, path, out);
                path.pop();
            }
        }
        serde_json::Value::Number(_) | serde_json::Value::Bool(_) => {
            out.push((path.clone(), v.clone()))
        }
        _ => {}
    }
}

pub fn parameter_keys() -> Vec<(Vec<String>, serde_json::Value)> {
    let json = config_json(&DigitalConfig::default());
    let mut out = Vec::new();
    for section in ["controller", "estimator", "vehicle"] {
        let mut path = vec![section.to_string()];
        flatten(&json[section], &mut path, &mut out);
    }
    out
}

fn build() -> Vec<Variable> {
    let mut v = vec![
        input(
            "p_demand",
            0,
            "kW",
            "Power demand (positive = traction), used when demand_source = input",
            P_DEMAND,
        ),
        input("soc_b", 1, "1", "Measured battery pack state of charge", SOC_B),
        input("v_sc", 2, "V", "Measured supercapacitor open-circuit voltage", V_SC),
        input(
            "i_cell",
            3,
            "A",
            "Measured current of the monitored cell (positive discharges)",
            I_CELL,
        ),
        input(
            "v_cell",
            4,
            "V",
            "Measured terminal voltage of the monitored cell",
            V_CELL,
        ),
        input(
            "v_b",
            5,
            "V",
            "Measured battery pack terminal voltage (power-tracking layer)",
            V_B,
        ),
        out_r!("i_b", 100, "A", "Commanded battery pack current, injection included", i_b),
        out_r!("i_sc", 101, "A", "Commanded supercapacitor current (after power tracking)", i_sc),
        out_r!("i_b_base", 102, "A", "Base battery current of the MPC, without the injection", i_b_base),
        out_r!("i_ex", 103, "A", "Injection amplitude I_ex (0 for MPC-)", i_ex),
        out_r!("i_sc_planned", 104, "A", "SC current of the MPC plan, before power tracking", i_sc_planned),
        out_r!("p_demand_used", 105, "kW", "Demand the command was decided for", p_demand_kw),
        out_r!("r_s_pack_used", 106, "Ohm", "Pack ohmic resistance given to the MPC (estimate x r_s_cell_to_pack, or nominal)", r_s_pack),
        out_r!("r_s_hat", 107, "Ohm", "Estimated ohmic resistance of the monitored cell", r_s_hat),
        out_r!("r_t_hat", 108, "Ohm", "Estimated RC-pair resistance of the monitored cell", r_t_hat),
        out_r!("tau_hat", 109, "s", "Estimated RC-pair time constant of the monitored cell", tau_hat),
        out_r!("soc_hat", 110, "1", "Estimated state of charge of the monitored cell", soc_hat),
        out_r!("q_hat", 111, "Ah", "Estimated capacity of the monitored cell", q_hat_ah),
        out_r!("voltage_error", 112, "V", "Innovation of the estimator's last update", voltage_error_v),
        out_r!("solve_time", 113, "us", "Wall time of the MPC solve (diagnostic; not reproducible)", solve_time_us),
        out_r!("sample_time", 114, "s", "Sample time of the controller that decided the command", sample_time),
        out_r!("t_sample", 115, "s", "Time of the sample whose measurements decided the command", t_sample),
        out_i!("controller", 200, "Which controller decided the command: 0 none (zero command), 1 MPC-, 2 MPC+ 0.5 Hz, 3 MPC+ 0.05 Hz, 4 other MPC+", |o| o.controller),
        out_i!("estimator_step", 201, "Estimator in charge: 0 none, 1-3 sequential steps 1-3, 4 multi-scale EKF", |o| o.estimator_step),
        out_i!("solver_status", 202, "MPC solve status: 0 none, 1 solved, 2 almost solved, 3 max iterations, 4 max time, 5 infeasible, 6 numerical error, 7 insufficient progress, 8 other", |o| o.solver_status),
        out_i!("solve_path", 203, "Solve path: 0 none, 1 warm active set (certified), 2 Clarabel, 3 cold active set (a structural guess, certified), 4 our interior point (polished, certified)", |o| o.solve_path),
        out_i!("polish", 204, "KKT polish: 0 not run, 1 certified, 2 rejected", |o| o.polish),
        out_i!("iterations", 205, "Interior-point iterations of the solve", |o| o.iterations),
        out_i!("fallback", 206, "Fallback: 0 none, 1 previous plan shifted, 2 rule-based split", |o| o.fallback),
        out_i!("inputs_valid", 207, "1 if the inputs of the deciding sample were valid, else 0 (zero command)", |o| o.valid as i32),
        Variable {
            name: "arm".into(),
            vr: 1000,
            unit: "",
            description: "Which arm runs (default: sic, the paper's SIC sequence)".into(),
            access: Access::EnumParameter(EnumParameter::Arm),
        },
        Variable {
            name: "demand_source".into(),
            vr: 1001,
            unit: "",
            description: "Where the demand comes from (default: the built-in Manhattan cycle, so a system needs no demand source)".into(),
            access: Access::EnumParameter(EnumParameter::DemandSource),
        },
        Variable {
            name: "power_tracking".into(),
            vr: 1002,
            unit: "",
            description: "Apply the terminal power-tracking layer (the SC current closes the power balance)".into(),
            access: Access::BooleanParameter(BoolParameter::PowerTracking),
        },
    ];
    for (i, (path, value)) in parameter_keys().into_iter().enumerate() {
        let name = path.join(".");
        let vr = 2000 + i as ValueReference;
        let description = format!("Configuration key {name} (hess run --print-config)");
        let access = match value {
            serde_json::Value::Bool(_) => Access::BooleanParameter(BoolParameter::Key(path)),
            serde_json::Value::Number(n) if n.is_u64() || n.is_i64() => {
                let (min, max) = key_range(&path).flatten().unwrap_or((0.0, i32::MAX as f64));
                Access::IntegerParameter {
                    path,
                    min: min as i64,
                    max: max as i64,
                }
            }
            _ => {
                let (min, max) = key_range(&path)
                    .flatten()
                    .unwrap_or((f64::NEG_INFINITY, f64::INFINITY));
                Access::RealParameter { path, min, max }
            }
        };
        v.push(Variable {
            name,
            vr,
            unit: "",
            description,
            access,
        });
    }
    v
}

/// Every variable, in the order of `modelDescription.xml`.
pub static VARIABLES: LazyLock<Vec<Variable>> = LazyLock::new(build);

pub fn by_vr(vr: ValueReference) -> Option<&'static Variable> {
    // Value references are sorted within each block; a linear scan over ~140 entries is cheap
    // next to a solve, but the hot path (outputs, inputs) sits at the front.
    VARIABLES.iter().find(|v| v.vr == vr)
}

/// The GUID: a hash of the interface (names, value references, kinds, defaults and ranges).
pub fn guid() -> &'static str {
    static GUID: std::sync::OnceLock<[u8; 38]> = std::sync::OnceLock::new();
    let bytes = GUID.get_or_init(|| {
        let defaults = config_json(&DigitalConfig::default());
        let mut text = String::new();
        for v in VARIABLES.iter() {
            let kind = match &v.access {
                Access::RealInput(i) => format!("ri:{i}"),
                Access::RealOutput(_) => "ro".into(),
                Access::IntegerOutput(_) => "io".into(),
                Access::RealParameter { path, min, max } => {
                    format!("rp:{}:[{min:e},{max:e}]", lookup(&defaults, path))
                }
                Access::IntegerParameter { path, min, max } => {
                    format!("ip:{}:[{min},{max}]", lookup(&defaults, path))
                }
                Access::BooleanParameter(b) => format!("bp:{b:?}"),
                // "ec": an Enumeration written as an Integer code (was "ep", a declared type).
                Access::EnumParameter(e) => format!("ec:{e:?}:{:?}", e.items()),
            };
            text.push_str(&format!("{}|{}|{}|{}\n", v.name, v.vr, v.unit, kind));
        }
        fmi_slave::guid::of_interface(&text)
    });
    std::str::from_utf8(bytes).expect("ASCII")
}

pub fn lookup<'a>(json: &'a serde_json::Value, path: &[String]) -> &'a serde_json::Value {
    path.iter().fold(json, |v, k| &v[k.as_str()])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_key_has_a_range_holding_its_default() {
        let keys = parameter_keys();
        assert!(keys.len() > 60, "{} keys", keys.len());
        for (path, value) in keys {
            let name = path.join(".");
            let rule = key_range(&path);
            if value.is_boolean() {
                continue;
            }
            let Some(range) = rule else {
                panic!("{name} has no range rule in key_range");
            };
            if let Some((lo, hi)) = range {
                let x = value.as_f64().unwrap();
                assert!(lo <= x && x <= hi, "{name} = {x} outside [{lo}, {hi}]");
            }
        }
    }

    #[test]
    fn value_references_and_names_are_unique() {
        let mut vrs: Vec<_> = VARIABLES.iter().map(|v| v.vr).collect();
        let mut names: Vec<_> = VARIABLES.iter().map(|v| v.name.clone()).collect();
        vrs.sort();
        names.sort();
        let n = VARIABLES.len();
        vrs.dedup();
        names.dedup();
        assert_eq!((vrs.len(), names.len()), (n, n));
    }
}
