//! Writes `modelDescription.xml` from the variable table (the committed copy in
//! `modelDescription/` is checked against this in a test, so the two cannot drift).

use fmi_slave::model_description::{self, Dependencies, Description, Element, Kind, Output, real};

use super::variables::{Access, VARIABLES, Variable, guid};
use crate::physics::PlantParams;

pub const MODEL_NAME: &str = "HessPlant";
pub const MODEL_IDENTIFIER: &str = "HessPlant";
/// Units of the variables (defined once in `fmi-slave`).
const UNITS: &[&str] = &["1", "1/h", "A", "Ah", "F", "Ohm", "V", "kJ", "kW", "s"];

/// Log categories understood by `fmi2SetDebugLogging` / `fmi3SetDebugLogging`.
fn log_categories() -> Vec<(&'static str, String)> {
    model_description::log_categories(
        "Instantiation, initialization, termination, reset, FMU state operations",
        [
            "",
            " (a step refused by the physics)",
            " (bad input, illegal call sequence)",
        ],
    )
}

/// The model description of both standards (`.fmi2_xml()`, `.fmi3_xml()`).
pub fn description() -> Description<'static> {
    let defaults = PlantParams::default();
    Description {
        model_name: MODEL_NAME,
        model_identifier: MODEL_IDENTIFIER,
        generated_from: "fmu-plant/src/fmi/variables.rs",
        tool: "fmu-plant",
        version: env!("CARGO_PKG_VERSION"),
        description: "Battery/supercapacitor HESS plant: first-order battery ECM with nonlinear OCV, monitored 18650 cell with noisy voltage sensor, SC RC model, energy meters",
        guid: guid(),
        units: model_description::units(UNITS),
        log_categories: log_categories(),
        enumerations: Vec::new(),
        default_experiment: ("0", "1089", "1"),
        variables: VARIABLES.iter().map(|v| variable(v, &defaults)).collect(),
        outputs: outputs(),
    }
}

pub fn model_description_xml() -> String {
    description().fmi2_xml()
}

pub fn fmi3_model_description_xml() -> String {
    description().fmi3_xml()
}

fn variable(v: &Variable, defaults: &PlantParams) -> model_description::Variable {
    let (causality, variability, initial, element) = match v.access {
        Access::RealInput(_) => (
            "input",
            "continuous",
            None,
            Element::new(Kind::Real).unit(v.unit).attr("start", 0),
        ),
        Access::RealOutput { .. } => (
            "output",
            "continuous",
            Some("calculated"),
            Element::new(Kind::Real).unit(v.unit),
        ),
        Access::RealParameter { get, min, max, .. } => (
            "parameter",
            "fixed",
            Some("exact"),
            Element::new(Kind::Real)
                .unit(v.unit)
                .bound("min", min)
                .bound("max", max)
                .attr("start", real(get(defaults))),
        ),
        Access::IntegerParameter { get, .. } => (
            "parameter",
            "fixed",
            Some("exact"),
            Element::new(Kind::Integer).attr("start", get(defaults)),
        ),
    };
    model_description::Variable {
        name: v.name.to_string(),
        value_reference: v.vr,
        description: v.description.to_string(),
        causality,
        variability,
        initial,
        element,
    }
}

/// Each output with the inputs it depends on directly (its `feedthrough`).
fn outputs() -> Vec<Output> {
    let input_index = |input: usize| {
        VARIABLES
            .iter()
            .position(|v| matches!(v.access, Access::RealInput(j) if j == input))
            .map(|p| p + 1)
    };
    VARIABLES
        .iter()
        .enumerate()
        .filter_map(|(i, v)| match v.access {
            Access::RealOutput { feedthrough, .. } => Some(Output {
                index: i + 1,
                dependencies: Dependencies::Dependent(
                    feedthrough.iter().filter_map(|&j| input_index(j)).collect(),
                ),
            }),
            _ => None,
        })
        .collect()
}
