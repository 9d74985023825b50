//! `modelDescription.xml` of an FMI 2.0 or FMI 3.0 Co-Simulation FMU as one set of typed Rust
//! structs; [`ModelDescription::fmi`] says which version it is.
//!
//! | module | what it is |
//! |---|---|
//! | `element` | one XML start tag: attributes read and converted with errors naming the line |
//! | `parse` | the XML event loop and what both versions share (units, types, experiment, …) |
//! | `fmi2` | FMI 2.0 only: `<ScalarVariable>` with a type child, `ModelStructure/*/Unknown index` |
//! | `fmi3` | FMI 3.0 only: typed variable elements, `<Dimension>`, `ModelStructure/Output valueReference` |
//! | `rules` | what the standards forbid (shared rules, with the version's section numbers) |
//!
//! Unknown elements and attributes (vendor annotations, …) are skipped; every rejection names
//! the line and the rule.

mod element;
mod fmi2;
mod fmi3;
mod parse;
mod rules;

use std::fmt;

use thiserror::Error;

pub use parse::parse;

#[derive(Debug, Error, PartialEq)]
pub enum ModelDescriptionError {
    #[error("cannot read modelDescription.xml: {0}")]
    Io(String),
    #[error("modelDescription.xml is not well-formed XML (line {line}): {message}")]
    Xml { line: usize, message: String },
    #[error(
        "modelDescription.xml line {line}: fmiVersion=\"{found}\" is FMI {family}; this importer supports FMI 2.0 and FMI 3.0"
    )]
    UnsupportedVersion {
        line: usize,
        found: String,
        family: String,
    },
    #[error("modelDescription.xml line {line}: {rule}")]
    Rule { line: usize, rule: String },
}

impl ModelDescriptionError {
    pub(crate) fn rule(line: usize, rule: impl Into<String>) -> Self {
        Self::Rule {
            line,
            rule: rule.into(),
        }
    }
}

/// The FMI version of a model description (and so of the binary's C API).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FmiVersion {
    Fmi2,
    Fmi3,
}

impl FmiVersion {
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Fmi2 => "FMI 2.0",
            Self::Fmi3 => "FMI 3.0",
        }
    }
}

/// How a variable's values travel through the C API: which `fmi2Get/Set*` or `fmi3Get/Set*`
/// pair reads and writes it. Enumerations are `Int32` in FMI 2.0 (fmi2Integer) and `Int64` in
/// FMI 3.0 (fmpy uses fmi3GetInt64 for them, as the standard says).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Storage {
    Float64,
    Int32,
    Int64,
    Boolean,
    String,
    /// A type the importer parses but does not read or write (Float32, Int8, …, Binary, Clock).
    Unsupported,
}

/// The whole model description (only what an importer needs; see the FMI 2.0 standard §2.2 and
/// the FMI 3.0 standard §2.4).
#[derive(Debug, Clone, PartialEq)]
pub struct ModelDescription {
    /// The `fmiVersion` attribute as written (`fmpy info` prints it).
    pub fmi_version: String,
    pub fmi: FmiVersion,
    pub model_name: String,
    /// FMI 2.0's `guid`, or FMI 3.0's `instantiationToken`: both are handed to instantiate.
    pub guid: String,
    pub description: Option<String>,
    pub author: Option<String>,
    pub version: Option<String>,
    pub generation_tool: Option<String>,
    pub generation_date_and_time: Option<String>,
    pub variable_naming_convention: Option<String>,
    pub number_of_event_indicators: u32,
    pub co_simulation: CoSimulation,
    /// Model identifier of the Model Exchange interface, if the FMU also offers one (not used).
    pub model_exchange_identifier: Option<String>,
    pub unit_definitions: Vec<UnitDefinition>,
    pub type_definitions: Vec<SimpleType>,
    pub log_categories: Vec<LogCategory>,
    pub default_experiment: Option<DefaultExperiment>,
    pub variables: Vec<ScalarVariable>,
    pub model_structure: ModelStructure,
}

impl ModelDescription {
    pub fn variable(&self, name: &str) -> Option<&ScalarVariable> {
        self.variables.iter().find(|v| v.name == name)
    }

    /// Variables with `causality="output"`, in document order.
    pub fn outputs(&self) -> impl Iterator<Item = &ScalarVariable> {
        self.variables
            .iter()
            .filter(|v| v.causality == Causality::Output)
    }

    /// Variables with `causality="input"`, in document order.
    pub fn inputs(&self) -> impl Iterator<Item = &ScalarVariable> {
        self.variables
            .iter()
            .filter(|v| v.causality == Causality::Input)
    }

    pub fn simple_type(&self, name: &str) -> Option<&SimpleType> {
        self.type_definitions.iter().find(|t| t.name == name)
    }

    /// `ModelStructure/Derivatives/Unknown` (FMI 3.0: `ContinuousStateDerivative`) count, which
    /// is how fmpy counts continuous states (every array the importer accepts has one element).
    pub fn number_of_continuous_states(&self) -> usize {
        self.model_structure.derivatives.len()
    }

    /// Which C getter/setter pair carries `v`'s values.
    pub fn storage(&self, v: &ScalarVariable) -> Storage {
        storage_of(v.value_type, self.fmi)
    }
}

/// Which C getter/setter pair carries values of `value_type` in FMI version `fmi`.
pub fn storage_of(value_type: ValueType, fmi: FmiVersion) -> Storage {
    match (value_type, fmi) {
        (ValueType::Real | ValueType::Float64, _) => Storage::Float64,
        (ValueType::Integer | ValueType::Int32, _) => Storage::Int32,
        (ValueType::Enumeration, FmiVersion::Fmi2) => Storage::Int32,
        (ValueType::Enumeration, FmiVersion::Fmi3) | (ValueType::Int64, _) => Storage::Int64,
        (ValueType::Boolean, _) => Storage::Boolean,
        (ValueType::String, _) => Storage::String,
        _ => Storage::Unsupported,
    }
}

/// Attributes of the `<CoSimulation>` element.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CoSimulation {
    pub model_identifier: String,
    pub needs_execution_tool: bool,
    pub can_handle_variable_communication_step_size: bool,
    pub can_interpolate_inputs: bool,
    pub max_output_derivative_order: u32,
    pub can_run_asynchronuously: bool,
    pub can_be_instantiated_only_once_per_process: bool,
    pub can_not_use_memory_management_functions: bool,
    pub can_get_and_set_fmu_state: bool,
    pub can_serialize_fmu_state: bool,
    pub provides_directional_derivative: bool,
    /// FMI 3.0 `fixedInternalStepSize`: fmpy takes it as the default output interval.
    pub fixed_internal_step_size: Option<f64>,
    /// FMI 3.0 `canReturnEarlyAfterIntermediateUpdate` (the importer never allows early return).
    pub can_return_early: bool,
}

#[derive(Debug, Clone, PartialEq)]
pub struct UnitDefinition {
    pub name: String,
    pub base_unit: Option<BaseUnit>,
    pub display_units: Vec<DisplayUnit>,
}

/// SI exponents and the affine map `value_SI = factor * value + offset`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BaseUnit {
    pub kg: i32,
    pub m: i32,
    pub s: i32,
    pub a: i32,
    pub k: i32,
    pub mol: i32,
    pub cd: i32,
    pub rad: i32,
    pub factor: f64,
    pub offset: f64,
}

#[derive(Debug, Clone, PartialEq)]
pub struct DisplayUnit {
    pub name: String,
    pub factor: f64,
    pub offset: f64,
}

/// A `<SimpleType>` of `<TypeDefinitions>` (only what variables inherit from it).
#[derive(Debug, Clone, PartialEq)]
pub struct SimpleType {
    pub name: String,
    pub value_type: ValueType,
    pub unit: Option<String>,
    pub description: Option<String>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct LogCategory {
    pub name: String,
    pub description: Option<String>,
}

/// `<DefaultExperiment>`; the raw attribute text is kept because `fmpy info` prints it verbatim.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DefaultExperiment {
    pub start_time: Option<f64>,
    pub stop_time: Option<f64>,
    pub tolerance: Option<f64>,
    pub step_size: Option<f64>,
    pub raw_start_time: Option<String>,
    pub raw_stop_time: Option<String>,
    pub raw_tolerance: Option<String>,
    pub raw_step_size: Option<String>,
}

/// A variable's type element: FMI 2.0's `Real`, `Integer`, `Boolean`, `String`, `Enumeration`
/// or FMI 3.0's element name (`Boolean`, `String` and `Enumeration` are in both).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ValueType {
    Real,
    Integer,
    Boolean,
    String,
    Enumeration,
    Float32,
    Float64,
    Int8,
    UInt8,
    Int16,
    UInt16,
    Int32,
    UInt32,
    Int64,
    UInt64,
    Binary,
    Clock,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    Parameter,
    /// FMI 3.0 only.
    StructuralParameter,
    CalculatedParameter,
    Input,
    Output,
    Local,
    Independent,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variability {
    Constant,
    Fixed,
    Tunable,
    Discrete,
    Continuous,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Initial {
    Exact,
    Approx,
    Calculated,
}

/// One `<ScalarVariable>` with its type element folded in.
#[derive(Debug, Clone, PartialEq)]
pub struct ScalarVariable {
    pub name: String,
    pub value_reference: u32,
    pub description: Option<String>,
    pub causality: Causality,
    pub variability: Variability,
    /// `initial` as written, or the default of FMI 2.0 Table 2.2.7 for the causality and
    /// variability (inputs get `Exact`, as fmpy does, though the standard forbids writing it).
    pub initial: Option<Initial>,
    pub value_type: ValueType,
    pub declared_type: Option<String>,
    /// The `start` attribute text, unparsed (fmpy prints and converts it the same way).
    pub start: Option<String>,
    pub unit: Option<String>,
    /// 1-based index of the variable this one is the derivative of (Real/Float only; FMI 3.0
    /// writes a value reference, resolved to the index after parsing).
    pub derivative: Option<usize>,
    /// FMI 3.0 `<Dimension start="n"/>` sizes; empty for a scalar. The importer accepts only
    /// arrays of one element in total, so a non-empty list is all ones.
    pub dimensions: Vec<u64>,
    /// Line of the `<ScalarVariable>` start tag, for error messages.
    pub line: usize,
}

/// `<ModelStructure>`: 1-based indices into the variable list.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ModelStructure {
    pub outputs: Vec<Unknown>,
    pub derivatives: Vec<Unknown>,
    pub initial_unknowns: Vec<Unknown>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Unknown {
    pub index: usize,
    /// `None` when the attribute is absent (dependent on all knowns, per the standard).
    pub dependencies: Option<Vec<usize>>,
    pub dependencies_kind: Option<Vec<String>>,
    pub line: usize,
}

impl ValueType {
    /// Real (FMI 2.0) or Float32/Float64 (FMI 3.0): the types that may be continuous.
    pub fn is_float(self) -> bool {
        matches!(self, Self::Real | Self::Float32 | Self::Float64)
    }

    pub fn as_str(self) -> &'static str {
        match self {
            Self::Real => "Real",
            Self::Integer => "Integer",
            Self::Boolean => "Boolean",
            Self::String => "String",
            Self::Enumeration => "Enumeration",
            Self::Float32 => "Float32",
            Self::Float64 => "Float64",
            Self::Int8 => "Int8",
            Self::UInt8 => "UInt8",
            Self::Int16 => "Int16",
            Self::UInt16 => "UInt16",
            Self::Int32 => "Int32",
            Self::UInt32 => "UInt32",
            Self::Int64 => "Int64",
            Self::UInt64 => "UInt64",
            Self::Binary => "Binary",
            Self::Clock => "Clock",
        }
    }
}

impl Causality {
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Parameter => "parameter",
            Self::StructuralParameter => "structuralParameter",
            Self::CalculatedParameter => "calculatedParameter",
            Self::Input => "input",
            Self::Output => "output",
            Self::Local => "local",
            Self::Independent => "independent",
        }
    }
}

impl Variability {
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Constant => "constant",
            Self::Fixed => "fixed",
            Self::Tunable => "tunable",
            Self::Discrete => "discrete",
            Self::Continuous => "continuous",
        }
    }
}

impl Initial {
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Exact => "exact",
            Self::Approx => "approx",
            Self::Calculated => "calculated",
        }
    }
}

macro_rules! display_as_str {
    ($($t:ty),*) => {$(
        impl fmt::Display for $t {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(self.as_str())
            }
        }
    )*};
}
display_as_str!(FmiVersion, ValueType, Causality, Variability, Initial);
