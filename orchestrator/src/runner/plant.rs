//! The plant as the closed loop sees it: any FMI 2.0 CS FMU with the HESS interface (inputs
//! `i_b`, `i_sc`; the outputs of [`PlantMeasurement`]), loaded through the general importer.
//! Value references are looked up by name once; every applied input row is kept so that the run
//! can be replayed through another importer (fmpy) and compared.

use std::path::Path;

use crate::fmi::{Fmu, Instance, ValueType};

/// What the loop reads from the plant at a communication point (units as in the FMU).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct PlantMeasurement {
    pub v_b: f64,
    pub soc_b: f64,
    pub i_cell: f64,
    pub v_cell: f64,
    pub v_cell_true: f64,
    pub soc_cell: f64,
    pub v_c_cell: f64,
    pub r_s_cell_actual: f64,
    pub q_cell_actual: f64,
    pub v_sc: f64,
    pub v_t: f64,
    pub soc_sc: f64,
    pub p_b: f64,
    pub p_sc: f64,
    pub e_b_internal: f64,
    pub e_sc_internal: f64,
    pub e_delivered: f64,
    pub e_loss: f64,
}

/// Output names in the order of [`PlantMeasurement`]'s fields.
pub const OUTPUTS: [&str; 18] = [
    "v_b",
    "soc_b",
    "i_cell",
    "v_cell",
    "v_cell_true",
    "soc_cell",
    "v_c_cell",
    "r_s_cell_actual",
    "q_cell_actual",
    "v_sc",
    "v_t",
    "soc_sc",
    "p_b",
    "p_sc",
    "e_b_internal",
    "e_sc_internal",
    "e_delivered",
    "e_loss",
];

impl PlantMeasurement {
    fn from_slice(v: &[f64; 18]) -> Self {
        Self {
            v_b: v[0],
            soc_b: v[1],
            i_cell: v[2],
            v_cell: v[3],
            v_cell_true: v[4],
            soc_cell: v[5],
            v_c_cell: v[6],
            r_s_cell_actual: v[7],
            q_cell_actual: v[8],
            v_sc: v[9],
            v_t: v[10],
            soc_sc: v[11],
            p_b: v[12],
            p_sc: v[13],
            e_b_internal: v[14],
            e_sc_internal: v[15],
            e_delivered: v[16],
            e_loss: v[17],
        }
    }
}

/// One row of the applied-input table: inputs set at `t` and held until the next row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AppliedInput {
    pub t: f64,
    pub i_b: f64,
    pub i_sc: f64,
}

pub struct FmuPlant {
    instance: Instance,
    input_vrs: [u32; 2],
    output_vrs: [u32; 18],
    time: f64,
    pub applied: Vec<AppliedInput>,
}

#[derive(Debug, thiserror::Error)]
pub enum PlantError {
    #[error("plant FMU {path}: {message}")]
    Open { path: String, message: String },
    #[error("plant FMU at t = {t} s: {message}")]
    Step { t: f64, message: String },
}

impl FmuPlant {
    /// Open the FMU, instantiate it, apply `start_values` (Real parameters by name) and the noise
    /// `seed`, and initialise at `t0`.
    pub fn open(
        path: &Path,
        start_values: &[(String, f64)],
        seed: i32,
        t0: f64,
    ) -> Result<Self, PlantError> {
        let open_err = |message: String| PlantError::Open {
            path: path.display().to_string(),
            message,
        };
        let fmu = Fmu::open(path).map_err(|e| open_err(e.to_string()))?;
        let mut instance = fmu
            .instantiate("plant")
            .map_err(|e| open_err(e.to_string()))?;
        let vr = |inst: &Instance, name: &str| {
            inst.value_reference(name, ValueType::Real)
                .map_err(|e| open_err(e.to_string()))
        };
        let input_vrs = [vr(&instance, "i_b")?, vr(&instance, "i_sc")?];
        let mut output_vrs = [0u32; 18];
        for (slot, name) in output_vrs.iter_mut().zip(OUTPUTS) {
            *slot = vr(&instance, name)?;
        }
        let names: Vec<&str> = start_values.iter().map(|(n, _)| n.as_str()).collect();
        let values: Vec<f64> = start_values.iter().map(|(_, v)| *v).collect();
        instance
            .set_real_by_name(&names, &values)
            .map_err(|e| open_err(format!("setting start values: {e}")))?;
        let seed_vr = instance
            .value_reference("seed", ValueType::Integer)
            .map_err(|e| open_err(e.to_string()))?;
        instance
            .set_integer(&[seed_vr], &[seed])
            .map_err(|e| open_err(e.to_string()))?;
        instance
            .setup_experiment(None, t0, None)
            .map_err(|e| open_err(e.to_string()))?;
        instance
            .enter_initialization_mode()
            .map_err(|e| open_err(e.to_string()))?;
        instance
            .exit_initialization_mode()
            .map_err(|e| open_err(e.to_string()))?;
        Ok(Self {
            instance,
            input_vrs,
            output_vrs,
            time: t0,
            applied: Vec::new(),
        })
    }

    pub fn time(&self) -> f64 {
        self.time
    }

    /// Value of a Real variable by name (e.g. a parameter, for the truth of an estimate).
    pub fn real(&mut self, name: &str) -> Result<f64, PlantError> {
        let v = self
            .instance
            .get_real_by_name(&[name])
            .map_err(|e| PlantError::Step {
                t: self.time,
                message: e.to_string(),
            })?;
        Ok(v[0])
    }

    /// Read every output at the current communication point.
    pub fn measure(&mut self) -> Result<PlantMeasurement, PlantError> {
        let mut v = [0.0; 18];
        self.instance
            .get_real(&self.output_vrs, &mut v)
            .map_err(|e| PlantError::Step {
                t: self.time,
                message: e.to_string(),
            })?;
        Ok(PlantMeasurement::from_slice(&v))
    }

    /// Set `i_b`, `i_sc` (A) for the step that starts now; outputs with direct feedthrough
    /// (terminal voltages, the cell current) reflect them at once.
    pub fn set_inputs(&mut self, i_b: f64, i_sc: f64) -> Result<(), PlantError> {
        let t = self.time;
        self.instance
            .set_real(&self.input_vrs, &[i_b, i_sc])
            .map_err(|e| PlantError::Step {
                t,
                message: e.to_string(),
            })?;
        match self.applied.last_mut() {
            Some(last) if last.t == t => *last = AppliedInput { t, i_b, i_sc },
            _ => self.applied.push(AppliedInput { t, i_b, i_sc }),
        }
        Ok(())
    }

    /// Advance by `h` s with the inputs last set held.
    pub fn do_step(&mut self, h: f64) -> Result<(), PlantError> {
        let t = self.time;
        let err = |e: crate::fmi::InstanceError| PlantError::Step {
            t,
            message: e.to_string(),
        };
        let status = self.instance.do_step(t, h).map_err(err)?;
        if status != crate::fmi::Status::Ok {
            // The FMU says why in its log (e.g. which SoC would leave (0, 1)).
            let why = self
                .instance
                .log_messages()
                .iter()
                .rev()
                .find(|m| m.status != crate::fmi::Status::Ok)
                .map(|m| format!(": {}", m.message))
                .unwrap_or_default();
            return Err(PlantError::Step {
                t,
                message: format!("fmi2DoStep returned {status}{why}"),
            });
        }
        self.time = t + h;
        Ok(())
    }
}

/// Every Real parameter of the plant FMU in effect for a run, by name: the start values of its
/// modelDescription, overlaid by `overrides` (`plant.parameters`). A name the FMU does not have
/// as a Real parameter is refused, naming the key.
pub fn effective_parameters(
    fmu: &Path,
    overrides: &std::collections::BTreeMap<String, f64>,
) -> Result<std::collections::BTreeMap<String, f64>, String> {
    use crate::fmi::model_description::Causality;
    let (model, _) =
        crate::fmi::fmu::inspect(fmu).map_err(|e| format!("plant FMU {}: {e}", fmu.display()))?;
    let mut params = std::collections::BTreeMap::new();
    for v in &model.variables {
        if v.causality == Causality::Parameter && v.value_type == ValueType::Real {
            let start = v
                .start
                .as_deref()
                .and_then(|s| s.trim().parse::<f64>().ok());
            if let Some(x) = start {
                params.insert(v.name.clone(), x);
            }
        }
    }
    for (name, value) in overrides {
        match params.get_mut(name) {
            Some(slot) => *slot = *value,
            None => {
                return Err(format!(
                    "plant.parameters.{name}: the FMU {} has no Real parameter `{name}` (`hess info {}` lists them)",
                    fmu.display(),
                    fmu.display()
                ));
            }
        }
    }
    Ok(params)
}
