//! Writes `modelDescription.xml` from the variable table (the committed copy in
//! `modelDescription/HessController/` is checked against it: `cargo xtask model-description
//! --check`).

use orchestrator::runner::digital::DigitalConfig;

use fmi_slave::model_description::{
    self, Dependencies, Description, Element, EnumerationType, Kind, Output, real,
};

use super::variables::{
    Access, BoolParameter, EnumParameter, VARIABLES, Variable, config_json, guid, lookup,
};

pub const MODEL_NAME: &str = "HessController";
pub const MODEL_IDENTIFIER: &str = "HessController";

/// Units of the variables (defined once in `fmi-slave`).
const UNITS: &[&str] = &["1", "A", "Ah", "Ohm", "V", "kW", "s", "us"];

/// Log categories understood by `fmi2SetDebugLogging` / `fmi3SetDebugLogging`.
fn log_categories() -> Vec<(&'static str, String)> {
    model_description::log_categories(
        "Instantiation, initialization, termination, reset, samples with unusable inputs after the first",
        [
            " (first sample with unusable inputs: zero command)",
            "",
            " (bad parameter, illegal call sequence, step crossing a sample)",
        ],
    )
}

const DESCRIPTION: &str = "HESS controller: SIC supervisor over MPC+ 0.5 Hz / MPC+ 0.05 Hz / MPC- with the sequential estimator (or MPC- with the multi-scale EKF), power-tracking layer. \
Samples at its own sample times (0.2 s, 1 s); the measurements at sample k decide the command output over [t(k+1), t(k+2)) (one-sample delay); \
any communication step dividing the sample times gives the same result. Zero command until the inputs are valid.";

/// The model description of both standards (`.fmi2_xml()`, `.fmi3_xml()`).
pub fn description() -> Description<'static> {
    let defaults = config_json(&DigitalConfig::default());
    let cfg = DigitalConfig::default();
    Description {
        model_name: MODEL_NAME,
        model_identifier: MODEL_IDENTIFIER,
        generated_from: "fmu-controller/src/fmi/variables.rs",
        tool: "fmu-controller",
        version: env!("CARGO_PKG_VERSION"),
        description: DESCRIPTION,
        guid: guid(),
        units: model_description::units(UNITS),
        log_categories: log_categories(),
        enumerations: [EnumParameter::Arm, EnumParameter::DemandSource]
            .into_iter()
            .map(|e| EnumerationType {
                name: e.type_name(),
                items: e.items(),
            })
            .collect(),
        default_experiment: ("0", "3267", "0.2"),
        variables: VARIABLES
            .iter()
            .map(|v| variable(v, &defaults, &cfg))
            .collect(),
        // No direct feedthrough: the outputs change only at sample instants, from the inputs of
        // the previous sample.
        outputs: VARIABLES
            .iter()
            .enumerate()
            .filter(|(_, v)| matches!(v.access, Access::RealOutput(_) | Access::IntegerOutput(_)))
            .map(|(i, _)| Output {
                index: i + 1,
                dependencies: Dependencies::None,
            })
            .collect(),
    }
}

pub fn model_description_xml() -> String {
    description().fmi2_xml()
}

pub fn fmi3_model_description_xml() -> String {
    description().fmi3_xml()
}

/// A variable's entry; parameters start at the default configuration's values.
fn variable(
    v: &Variable,
    defaults: &serde_json::Value,
    cfg: &DigitalConfig,
) -> model_description::Variable {
    let parameter = |element: Element| ("parameter", "fixed", Some("exact"), element);
    let (causality, variability, initial, element) = match &v.access {
        Access::RealInput(_) => (
            "input",
            "continuous",
            None,
            Element::new(Kind::Real).unit(v.unit).attr("start", 0),
        ),
        Access::RealOutput(_) => (
            "output",
            "discrete",
            Some("calculated"),
            Element::new(Kind::Real).unit(v.unit),
        ),
        Access::IntegerOutput(_) => (
            "output",
            "discrete",
            Some("calculated"),
            Element::new(Kind::Integer),
        ),
        Access::RealParameter { path, min, max } => parameter(
            Element::new(Kind::Real)
                .bound("min", *min)
                .bound("max", *max)
                .attr(
                    "start",
                    real(lookup(defaults, path).as_f64().unwrap_or(0.0)),
                ),
        ),
        Access::IntegerParameter { path, min, max } => parameter(
            Element::new(Kind::Integer)
                .attr("min", min)
                .attr("max", max)
                .attr("start", lookup(defaults, path).as_i64().unwrap_or(0)),
        ),
        Access::BooleanParameter(b) => {
            let start = match b {
                BoolParameter::PowerTracking => cfg.power_tracking,
                BoolParameter::Key(path) => lookup(defaults, path).as_bool().unwrap_or(false),
            };
            parameter(Element::new(Kind::Boolean).attr("start", start))
        }
        // A choice: an Integer code in FMI 2.0 (its values in the description), an
        // Enumeration in FMI 3.0.
        Access::EnumParameter(e) => {
            let start = match e {
                EnumParameter::Arm => cfg.arm as i32,
                EnumParameter::DemandSource => cfg.demand_source as i32,
            };
            parameter(
                Element::new(Kind::Enumeration(e.type_name()))
                    .attr("min", 1)
                    .attr("max", e.items().len())
                    .attr("start", start),
            )
        }
    };
    model_description::Variable {
        name: v.name.clone(),
        value_reference: v.vr,
        description: v.description.clone(),
        causality,
        variability,
        initial,
        element,
    }
}
