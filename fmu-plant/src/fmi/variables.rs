//! The plant's FMI interface as one table: every variable with its value reference, causality,
//! unit and description, and how it maps onto the physics. `modelDescription.xml` is generated
//! from this table (`cargo xtask model-description`), and so is the GUID: there is no second copy.

use crate::physics::{PlantOutputs, PlantParams};

pub type ValueReference = u32;

/// Where a variable's value lives.
#[derive(Clone, Copy)]
pub enum Access {
    /// A Real parameter (`causality="parameter" variability="fixed" initial="exact"`), with the
    /// closed range `[min, max]` that `fmi2SetReal` accepts and `modelDescription.xml` declares
    /// (infinite bounds are not declared).
    RealParameter {
        get: fn(&PlantParams) -> f64,
        set: fn(&mut PlantParams, f64),
        min: f64,
        max: f64,
    },
    /// An Integer parameter.
    IntegerParameter {
        get: fn(&PlantParams) -> i32,
        set: fn(&mut PlantParams, i32),
    },
    /// A Real input (index into the input vector), held constant over a communication step.
    RealInput(usize),
    /// A Real output computed from the plant's state and the current inputs; `feedthrough` names
    /// the inputs it depends on directly (for `ModelStructure`).
    RealOutput {
        get: fn(&PlantOutputs) -> f64,
        feedthrough: &'static [usize],
    },
}

#[derive(Clone, Copy)]
pub struct Variable {
    pub name: &'static str,
    pub vr: ValueReference,
    pub unit: &'static str,
    pub description: &'static str,
    pub access: Access,
}

/// Index of each input in the input vector.
pub const I_B: usize = 0;
pub const I_SC: usize = 1;
pub const N_INPUTS: usize = 2;

macro_rules! param {
    ($name:literal, $vr:literal, $unit:literal, $desc:literal, [$min:expr, $max:expr], |$p:ident| $field:expr) => {
        Variable {
            name: $name,
            vr: $vr,
            unit: $unit,
            description: $desc,
            access: Access::RealParameter {
                get: |$p| $field,
                set: |$p, v| $field = v,
                min: $min,
                max: $max,
            },
        }
    };
}

// Ranges: physically meaningful closed intervals inside what the physics accepts
// (`PlantParams::validate`: resistances >= 0, time constants, capacities and sizes > 0,
// efficiencies in (0, 1], start SoCs of the ECMs in (0, 1)). Wide enough for any pack or cell a
// user may model, narrow enough that a unit slip (mAh for Ah, mOhm for Ohm) is caught.
const INF: f64 = f64::INFINITY;
/// Start SoC of an ECM: the OCV has ln(z) and ln(1 - z) terms, so 0 and 1 are excluded.
const SOC_MIN: f64 = 1e-6;
const SOC_MAX: f64 = 1.0 - 1e-6;

macro_rules! output {
    ($name:literal, $vr:literal, $unit:literal, $desc:literal, $field:ident, [$($ft:expr),*]) => {
        Variable {
            name: $name,
            vr: $vr,
            unit: $unit,
            description: $desc,
            access: Access::RealOutput { get: |o| o.$field, feedthrough: &[$($ft),*] },
        }
    };
}

/// Every variable, in the order of `modelDescription.xml` (the 1-based index of `ModelStructure`).
pub static VARIABLES: &[Variable] = &[
    // Inputs (A, positive discharges).
    Variable {
        name: "i_b",
        vr: 0,
        unit: "A",
        description: "Battery pack current (positive discharges)",
        access: Access::RealInput(I_B),
    },
    Variable {
        name: "i_sc",
        vr: 1,
        unit: "A",
        description: "Supercapacitor current (positive discharges)",
        access: Access::RealInput(I_SC),
    },
    // Outputs.
    output!("v_b", 10, "V", "Battery pack terminal voltage", v_b, [I_B]),
    output!(
        "v_oc_b",
        11,
        "V",
        "Battery pack open-circuit voltage",
        v_oc_b,
        []
    ),
    output!("soc_b", 12, "1", "Battery pack state of charge", soc_b, []),
    output!(
        "i_cell",
        13,
        "A",
        "Current of the monitored cell (cell_current_scale * i_b)",
        i_cell,
        [I_B]
    ),
    output!(
        "v_cell",
        14,
        "V",
        "Measured terminal voltage of the monitored cell (with sensor noise)",
        v_cell,
        [I_B]
    ),
    output!(
        "v_cell_true",
        15,
        "V",
        "Noise-free terminal voltage of the monitored cell",
        v_cell_true,
        [I_B]
    ),
    output!(
        "soc_cell",
        16,
        "1",
        "State of charge of the monitored cell (truth for the estimators)",
        soc_cell,
        []
    ),
    output!(
        "v_c_cell",
        17,
        "V",
        "RC-pair voltage of the monitored cell (truth)",
        v_c_cell,
        []
    ),
    output!(
        "r_s_cell_actual",
        18,
        "Ohm",
        "Ohmic resistance of the monitored cell now, with drift (truth)",
        r_s_cell,
        []
    ),
    output!(
        "q_cell_actual",
        19,
        "Ah",
        "Capacity of the monitored cell now, with fade (truth)",
        q_cell_ah,
        []
    ),
    output!(
        "v_sc",
        20,
        "V",
        "Supercapacitor open-circuit voltage",
        v_sc,
        []
    ),
    output!(
        "v_t",
        21,
        "V",
        "Supercapacitor terminal voltage",
        v_t,
        [I_SC]
    ),
    output!(
        "soc_sc",
        22,
        "1",
        "Supercapacitor state of charge (v_sc / v_sc_max)",
        soc_sc,
        []
    ),
    output!(
        "p_b",
        23,
        "kW",
        "Battery pack terminal power",
        p_b_kw,
        [I_B]
    ),
    output!(
        "p_sc",
        24,
        "kW",
        "Supercapacitor terminal power",
        p_sc_kw,
        [I_SC]
    ),
    output!(
        "e_b_internal",
        25,
        "kJ",
        "Energy drawn from the battery's stored charge, integral of v_oc_b * i_b",
        e_b_internal_kj,
        []
    ),
    output!(
        "e_sc_internal",
        26,
        "kJ",
        "Energy drawn from the supercapacitor, integral of v_sc * i_sc",
        e_sc_internal_kj,
        []
    ),
    output!(
        "e_delivered",
        27,
        "kJ",
        "Energy delivered at the terminals, integral of v_b * i_b + v_t * i_sc",
        e_delivered_kj,
        []
    ),
    output!(
        "e_loss",
        28,
        "kJ",
        "Losses: internal minus delivered energy (ohmic, RC pair, SC resistance)",
        e_loss_kj,
        []
    ),
    // Parameters: defaults are the paper's Table I (pack, SC) and Table II (cell).
    param!(
        "n_series",
        100,
        "1",
        "Cells in series in the pack (pack OCV = n_series * cell OCV)",
        [1.0, 10_000.0],
        |p| p.pack.n_series
    ),
    param!(
        "r_s_pack",
        101,
        "Ohm",
        "Pack ohmic resistance (Table I)",
        [0.0, 100.0],
        |p| p.pack.r_s
    ),
    param!(
        "r_t_pack",
        102,
        "Ohm",
        "Pack RC-pair resistance (cell value scaled by r_s_pack / r_s_cell)",
        [0.0, 100.0],
        |p| p.pack.r_t
    ),
    param!(
        "tau_pack",
        103,
        "s",
        "Pack RC-pair time constant",
        [1e-3, 1e5],
        |p| p.pack.tau
    ),
    param!(
        "q_b_pack",
        104,
        "Ah",
        "Pack capacity (Table I)",
        [1e-3, 1e5],
        |p| p.pack.q_ah
    ),
    param!(
        "eta_pack",
        105,
        "1",
        "Pack coulombic efficiency (eq. 4, both directions)",
        [0.5, 1.0],
        |p| p.pack.eta
    ),
    param!(
        "r_s_cell",
        110,
        "Ohm",
        "Monitored cell ohmic resistance (Table II)",
        [0.0, 10.0],
        |p| p.cell.r_s
    ),
    param!(
        "r_t_cell",
        111,
        "Ohm",
        "Monitored cell RC-pair resistance (Table II)",
        [0.0, 10.0],
        |p| p.cell.r_t
    ),
    param!(
        "tau_cell",
        112,
        "s",
        "Monitored cell RC-pair time constant (Table II)",
        [1e-3, 1e5],
        |p| p.cell.tau
    ),
    param!(
        "q_cell",
        113,
        "Ah",
        "Monitored cell capacity (Table II)",
        [1e-3, 1e4],
        |p| p.cell.q_ah
    ),
    param!(
        "eta_cell",
        114,
        "1",
        "Monitored cell coulombic efficiency (Table II)",
        [0.5, 1.0],
        |p| p.cell.eta
    ),
    param!(
        "cell_current_scale",
        115,
        "1",
        "Cell current / pack current (paper: 0.08)",
        [0.0, 1e3],
        |p| p.cell_current_scale
    ),
    param!(
        "K0",
        120,
        "V",
        "OCV coefficient K0 (eq. 3)",
        [-INF, INF],
        |p| p.ocv.k0
    ),
    param!(
        "K1",
        121,
        "V",
        "OCV coefficient K1 (eq. 3)",
        [-INF, INF],
        |p| p.ocv.k1
    ),
    param!(
        "K2",
        122,
        "V",
        "OCV coefficient K2 (eq. 3)",
        [-INF, INF],
        |p| p.ocv.k2
    ),
    param!(
        "K3",
        123,
        "V",
        "OCV coefficient K3; the ln(z) term enters with a minus sign (corrected eq. 3)",
        [-INF, INF],
        |p| p.ocv.k3
    ),
    param!(
        "K4",
        124,
        "V",
        "OCV coefficient K4 (eq. 3)",
        [-INF, INF],
        |p| p.ocv.k4
    ),
    param!(
        "c_sc",
        130,
        "F",
        "Supercapacitor capacitance (Table I)",
        [1e-3, 1e6],
        |p| p.sc.c
    ),
    param!(
        "r_sc",
        131,
        "Ohm",
        "Supercapacitor series resistance (Table I)",
        [0.0, 100.0],
        |p| p.sc.r
    ),
    param!(
        "v_sc_max",
        132,
        "V",
        "Supercapacitor maximum voltage (Table I)",
        [1.0, 1e4],
        |p| p.sc.v_max
    ),
    param!(
        "soc_b_start",
        140,
        "1",
        "Initial pack state of charge",
        [SOC_MIN, SOC_MAX],
        |p| p.soc_b_start
    ),
    param!(
        "soc_cell_start",
        141,
        "1",
        "Initial state of charge of the monitored cell",
        [SOC_MIN, SOC_MAX],
        |p| p.soc_cell_start
    ),
    param!(
        "soc_sc_start",
        142,
        "1",
        "Initial supercapacitor state of charge",
        [0.0, 1.0],
        |p| p.soc_sc_start
    ),
    param!(
        "v_cell_noise_std",
        150,
        "V",
        "Standard deviation of the cell-voltage sensor noise (drawn once per step)",
        [0.0, 1.0],
        |p| p.v_cell_noise_std
    ),
    Variable {
        name: "seed",
        vr: 151,
        unit: "",
        description: "Seed of the sensor-noise generator",
        access: Access::IntegerParameter {
            get: |p| p.seed,
            set: |p, v| p.seed = v,
        },
    },
    param!(
        "resistance_growth_per_hour",
        160,
        "1/h",
        "Growth of R_s and R_t (pack and cell), fraction per hour",
        [0.0, 10.0],
        |p| p.resistance_growth_per_hour
    ),
    param!(
        "capacity_fade_per_hour",
        161,
        "1/h",
        "Fade of capacity (pack and cell), fraction per hour",
        [0.0, 0.99],
        |p| p.capacity_fade_per_hour
    ),
];

/// The first Real parameter of `params` outside its declared range, as a message naming the key,
/// its value and the range (`None`: all inside). The FMU applies it to every parameter set it
/// accepts, from `fmi2SetReal` or from a deserialized FMU state.
pub fn out_of_range(params: &PlantParams) -> Option<String> {
    VARIABLES.iter().find_map(|v| match v.access {
        Access::RealParameter { get, min, max, .. } => {
            let x = get(params);
            (!(min..=max).contains(&x)).then(|| {
                let unit = match v.unit {
                    "" | "1" => String::new(),
                    u => format!(" {u}"),
                };
                format!(
                    "{} = {x:?}{unit} is outside its range [{min:?}, {max:?}] (declared in modelDescription.xml)",
                    v.name
                )
            })
        }
        _ => None,
    })
}

/// Look up a Real variable by value reference.
pub fn real(vr: ValueReference) -> Option<&'static Variable> {
    VARIABLES
        .iter()
        .find(|v| v.vr == vr && !matches!(v.access, Access::IntegerParameter { .. }))
}

/// Look up an Integer variable by value reference.
pub fn integer(vr: ValueReference) -> Option<&'static Variable> {
    VARIABLES
        .iter()
        .find(|v| v.vr == vr && matches!(v.access, Access::IntegerParameter { .. }))
}

/// The GUID: a hash of the interface (names, value references, kinds, units, default values), so
/// that it changes whenever the interface does and an FMU with stale metadata is refused.
pub fn guid() -> &'static str {
    static GUID: std::sync::OnceLock<[u8; 38]> = std::sync::OnceLock::new();
    let bytes = GUID.get_or_init(|| {
        let defaults = PlantParams::default();
        let mut text = String::new();
        for v in VARIABLES {
            let kind = match v.access {
                Access::RealParameter { get, min, max, .. } => {
                    format!("rp:{:e}:[{min:e},{max:e}]", get(&defaults))
                }
                Access::IntegerParameter { get, .. } => format!("ip:{}", get(&defaults)),
                Access::RealInput(i) => format!("ri:{i}"),
                Access::RealOutput { feedthrough, .. } => format!("ro:{feedthrough:?}"),
            };
            text.push_str(&format!("{}|{}|{}|{}\n", v.name, v.vr, v.unit, kind));
        }
        fmi_slave::guid::of_interface(&text)
    });
    std::str::from_utf8(bytes).expect("ASCII")
}
