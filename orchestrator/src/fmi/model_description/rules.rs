//! What the FMI standards forbid in a model description, checked after parsing. The rules are
//! shared by FMI 2.0 and 3.0 where the standards agree; each error names the rule (section of
//! the FMI 2.0.4 or FMI 3.0 standard, as the file's version) and the line.

use std::collections::{HashMap, HashSet};

use super::element::Element;
use super::*;

/// The section to cite: FMI 2.0's or FMI 3.0's.
pub(super) fn section(fmi: FmiVersion, fmi2: &'static str, fmi3: &'static str) -> String {
    match fmi {
        FmiVersion::Fmi2 => format!("FMI 2.0 {fmi2}"),
        FmiVersion::Fmi3 => format!("FMI 3.0 {fmi3}"),
    }
}

/// `<ScalarVariable>` attributes, completed by its type child and checked on `</ScalarVariable>`.
pub(super) struct PendingVariable {
    pub name: String,
    pub value_reference: u32,
    pub description: Option<String>,
    pub causality: Option<String>,
    pub variability: Option<String>,
    pub initial: Option<String>,
    pub line: usize,
    pub value: Option<PendingValue>,
    /// FMI 3.0 `<Dimension start="n"/>` sizes.
    pub dimensions: Vec<u64>,
}

impl PendingVariable {
    /// The variable's own attributes (`<ScalarVariable>` in FMI 2.0, `<Float64>` … in FMI 3.0).
    pub fn read(el: &Element, value: Option<PendingValue>) -> Result<Self> {
        Ok(Self {
            name: el.required("name")?,
            value_reference: el
                .number("valueReference", "an unsigned 32-bit integer")?
                .ok_or_else(|| {
                    ModelDescriptionError::rule(
                        el.line,
                        format!("<{}> lacks the required attribute valueReference", el.name),
                    )
                })?,
            description: el.string("description"),
            causality: el.string("causality"),
            variability: el.string("variability"),
            initial: el.string("initial"),
            line: el.line,
            value,
            dimensions: Vec::new(),
        })
    }
}

impl PendingValue {
    /// The type attributes (`start`, `unit`, …) of the element `el`.
    pub fn read(el: &Element, value_type: ValueType) -> Result<Self> {
        Ok(Self {
            value_type,
            declared_type: el.string("declaredType"),
            start: el.string("start"),
            unit: el.string("unit"),
            derivative: el.number("derivative", "an index")?,
            line: el.line,
        })
    }
}

/// The type element of a variable (`<Real start=".." unit=".."/>` …).
pub(super) struct PendingValue {
    pub value_type: ValueType,
    pub declared_type: Option<String>,
    pub start: Option<String>,
    pub unit: Option<String>,
    pub derivative: Option<usize>,
    pub line: usize,
}

type Result<T> = std::result::Result<T, ModelDescriptionError>;

fn causality(text: &str, line: usize, fmi: FmiVersion) -> Result<Causality> {
    Ok(match text {
        "parameter" => Causality::Parameter,
        "structuralParameter" if fmi == FmiVersion::Fmi3 => Causality::StructuralParameter,
        "calculatedParameter" => Causality::CalculatedParameter,
        "input" => Causality::Input,
        "output" => Causality::Output,
        "local" => Causality::Local,
        "independent" => Causality::Independent,
        other => {
            return Err(ModelDescriptionError::rule(
                line,
                match fmi {
                    FmiVersion::Fmi2 => format!(
                        "causality=\"{other}\" is not one of parameter, calculatedParameter, input, output, local, independent (FMI 2.0 §2.2.7)"
                    ),
                    FmiVersion::Fmi3 => format!(
                        "causality=\"{other}\" is not one of parameter, structuralParameter, calculatedParameter, input, output, local, independent (FMI 3.0 §2.4.7.4)"
                    ),
                },
            ));
        }
    })
}

fn variability(text: &str, line: usize) -> Result<Variability> {
    Ok(match text {
        "constant" => Variability::Constant,
        "fixed" => Variability::Fixed,
        "tunable" => Variability::Tunable,
        "discrete" => Variability::Discrete,
        "continuous" => Variability::Continuous,
        other => {
            return Err(ModelDescriptionError::rule(
                line,
                format!(
                    "variability=\"{other}\" is not one of constant, fixed, tunable, discrete, continuous (FMI 2.0 §2.2.7)"
                ),
            ));
        }
    })
}

fn initial(text: &str, line: usize) -> Result<Initial> {
    Ok(match text {
        "exact" => Initial::Exact,
        "approx" => Initial::Approx,
        "calculated" => Initial::Calculated,
        other => {
            return Err(ModelDescriptionError::rule(
                line,
                format!(
                    "initial=\"{other}\" is not one of exact, approx, calculated (FMI 2.0 §2.2.7)"
                ),
            ));
        }
    })
}

/// Is the causality/variability pair allowed (FMI 2.0 §2.2.7, table of combinations)?
fn combination_allowed(c: Causality, v: Variability) -> bool {
    use Causality as C;
    use Variability as V;
    matches!(
        (c, v),
        (C::Output | C::Local, V::Constant)
            | (
                C::Parameter | C::StructuralParameter | C::CalculatedParameter | C::Local,
                V::Fixed | V::Tunable
            )
            | (C::Input | C::Output | C::Local, V::Discrete)
            | (
                C::Input | C::Output | C::Local | C::Independent,
                V::Continuous
            )
    )
}

/// Default `initial` and the values allowed to be written (FMI 2.0 §2.2.7, second table).
/// `None` default with an empty list means the attribute must be absent.
fn initial_rule(c: Causality, v: Variability) -> (Option<Initial>, &'static [Initial]) {
    use Causality as C;
    use Initial as I;
    use Variability as V;
    match (c, v) {
        (_, V::Constant) => (Some(I::Exact), &[I::Exact]),
        (C::Parameter | C::StructuralParameter, _) => (Some(I::Exact), &[I::Exact]),
        (C::CalculatedParameter | C::Local, V::Fixed | V::Tunable) => {
            (Some(I::Calculated), &[I::Approx, I::Calculated])
        }
        (C::Output | C::Local, _) => (Some(I::Calculated), &[I::Exact, I::Approx, I::Calculated]),
        // fmpy treats inputs as `exact` for setting start values; the standard forbids writing it.
        (C::Input, _) => (Some(I::Exact), &[]),
        _ => (None, &[]),
    }
}

/// The default variability: FMI 2.0 "continuous"; FMI 3.0 as fmpy reads it ("fixed" for
/// parameters, "continuous" for floats, otherwise "discrete").
fn default_variability(
    fmi: FmiVersion,
    causality: Causality,
    value_type: ValueType,
) -> Variability {
    match fmi {
        FmiVersion::Fmi2 => Variability::Continuous,
        FmiVersion::Fmi3 => match causality {
            Causality::Parameter
            | Causality::CalculatedParameter
            | Causality::StructuralParameter => Variability::Fixed,
            _ if value_type.is_float() => Variability::Continuous,
            _ => Variability::Discrete,
        },
    }
}

/// Arrays: the importer reads and writes one value per value reference, so it accepts arrays
/// of exactly one element (fmpy records them as 1-element columns) and refuses larger ones.
fn check_dimensions(name: &str, dimensions: &[u64], line: usize) -> Result<()> {
    let size = dimensions
        .iter()
        .try_fold(1u64, |acc, &d| acc.checked_mul(d));
    if size != Some(1) {
        let shape: Vec<String> = dimensions.iter().map(u64::to_string).collect();
        return Err(ModelDescriptionError::rule(
            line,
            format!(
                "variable \"{name}\" is an array of shape [{}]; this importer supports FMI 3.0 arrays of exactly one element only (FMI 3.0 §2.4.7.6)",
                shape.join(", ")
            ),
        ));
    }
    Ok(())
}

pub(super) fn check_variable(p: PendingVariable, fmi: FmiVersion) -> Result<ScalarVariable> {
    let line = p.line;
    let name = &p.name;
    let sec = section(fmi, "§2.2.7", "§2.4.7");
    let float = match fmi {
        FmiVersion::Fmi2 => "Real",
        FmiVersion::Fmi3 => "floating-point",
    };
    let Some(value) = p.value else {
        return Err(ModelDescriptionError::rule(
            line,
            format!(
                "variable \"{name}\" has no type element (one of Real, Integer, Boolean, String, Enumeration; {sec})"
            ),
        ));
    };
    check_dimensions(name, &p.dimensions, line)?;
    let causality = causality(p.causality.as_deref().unwrap_or("local"), line, fmi)?;
    let variability = match p.variability.as_deref() {
        Some(text) => variability(text, line)?,
        None => default_variability(fmi, causality, value.value_type),
    };

    // FMI 2.0's default variability is "continuous", so a non-Real without the attribute is an
    // error too (fmpy's validation rejects it the same way).
    if !value.value_type.is_float() && variability == Variability::Continuous {
        return Err(ModelDescriptionError::rule(
            line,
            format!(
                "variable \"{name}\" is {} with variability=\"continuous\" (written or by default); only {float} variables may be continuous ({sec})",
                value.value_type
            ),
        ));
    }
    if !combination_allowed(causality, variability) {
        return Err(ModelDescriptionError::rule(
            line,
            format!(
                "variable \"{name}\": causality=\"{causality}\" with variability=\"{variability}\" is not an allowed combination ({sec})"
            ),
        ));
    }
    let (default_initial, allowed) = initial_rule(causality, variability);
    let initial = match p.initial.as_deref() {
        None => default_initial,
        Some(text) => {
            let written = initial(text, line)?;
            if !allowed.contains(&written) {
                return Err(ModelDescriptionError::rule(
                    line,
                    format!(
                        "variable \"{name}\": initial=\"{written}\" is not allowed with causality=\"{causality}\" and variability=\"{variability}\" ({sec})"
                    ),
                ));
            }
            Some(written)
        }
    };
    let needs_start =
        causality == Causality::Input || matches!(initial, Some(Initial::Exact | Initial::Approx));
    if needs_start && value.start.is_none() {
        return Err(ModelDescriptionError::rule(
            value.line,
            format!(
                "variable \"{name}\" (causality=\"{causality}\", initial=\"{}\") must have a start value ({sec})",
                initial.map_or("none", Initial::as_str)
            ),
        ));
    }
    let forbids_start = causality == Causality::Independent || initial == Some(Initial::Calculated);
    if forbids_start && value.start.is_some() {
        return Err(ModelDescriptionError::rule(
            value.line,
            format!(
                "variable \"{name}\" (causality=\"{causality}\", initial=\"{}\") must not have a start value ({sec})",
                initial.map_or("none", Initial::as_str)
            ),
        ));
    }
    if causality == Causality::Independent && !value.value_type.is_float() {
        return Err(ModelDescriptionError::rule(
            line,
            format!("the independent variable \"{name}\" must be {float} ({sec})"),
        ));
    }
    if value.derivative.is_some() && !value.value_type.is_float() {
        return Err(ModelDescriptionError::rule(
            value.line,
            format!("variable \"{name}\": only {float} variables have a derivative attribute"),
        ));
    }
    Ok(ScalarVariable {
        name: p.name,
        value_reference: p.value_reference,
        description: p.description,
        causality,
        variability,
        initial,
        value_type: value.value_type,
        declared_type: value.declared_type,
        start: value.start,
        unit: value.unit,
        derivative: value.derivative,
        dimensions: p.dimensions,
        line,
    })
}

pub(super) fn check_model(md: &ModelDescription) -> Result<()> {
    let units: HashSet<&str> = md
        .unit_definitions
        .iter()
        .map(|u| u.name.as_str())
        .collect();
    check_type_units(md, &units)?;
    check_variables(md, &units)?;
    match md.fmi {
        // FMI 3.0 value references are unique (checked while resolving them), so no aliases.
        FmiVersion::Fmi2 => check_settable_aliases(md)?,
        FmiVersion::Fmi3 => check_one_independent(md)?,
    }
    check_structure_indices(md)?;
    check_outputs_listed(md)?;
    check_derivatives_listed(md)
}

/// Every SimpleType's unit is defined.
fn check_type_units(md: &ModelDescription, units: &HashSet<&str>) -> Result<()> {
    let sec = section(md.fmi, "§2.2.2", "§2.4.3");
    for t in &md.type_definitions {
        if let Some(unit) = t.unit.as_deref().filter(|u| !units.contains(u)) {
            return Err(ModelDescriptionError::rule(
                1,
                format!(
                    "SimpleType \"{}\" has unit=\"{unit}\", which UnitDefinitions does not define ({sec})",
                    t.name
                ),
            ));
        }
    }
    Ok(())
}

/// Each variable on its own and against the definitions: a unique name, at most one
/// independent variable, a defined declared type and unit, a derivative inside the list.
fn check_variables(md: &ModelDescription, units: &HashSet<&str>) -> Result<()> {
    let sec = section(md.fmi, "§2.2.2", "§2.4.3");
    let n = md.variables.len();
    let mut names: HashMap<&str, usize> = HashMap::new();
    let mut independent = None;
    let type_names: HashSet<&str> = md
        .type_definitions
        .iter()
        .map(|t| t.name.as_str())
        .collect();
    for v in &md.variables {
        if let Some(first) = names.insert(&v.name, v.line) {
            return Err(ModelDescriptionError::rule(
                v.line,
                format!(
                    "duplicate variable name \"{}\" (first defined on line {first}); names must be unique (FMI 2.0 §2.2.7)",
                    v.name
                ),
            ));
        }
        if v.causality == Causality::Independent
            && let Some(first) = independent.replace(v.line)
        {
            return Err(ModelDescriptionError::rule(
                v.line,
                format!(
                    "a second independent variable \"{}\" (the first is on line {first}); at most one is allowed (FMI 2.0 §2.2.7)",
                    v.name
                ),
            ));
        }
        if let Some(declared) = &v.declared_type
            && !type_names.contains(declared.as_str())
        {
            return Err(ModelDescriptionError::rule(
                v.line,
                format!(
                    "variable \"{}\" has declaredType=\"{declared}\", which TypeDefinitions does not define",
                    v.name
                ),
            ));
        }
        if let Some(unit) = &v.unit
            && !units.contains(unit.as_str())
        {
            return Err(ModelDescriptionError::rule(
                v.line,
                format!(
                    "variable \"{}\" has unit=\"{unit}\", which UnitDefinitions does not define ({sec})",
                    v.name
                ),
            ));
        }
        if let Some(state) = v.derivative
            && (state == 0 || state > n)
        {
            return Err(ModelDescriptionError::rule(
                v.line,
                format!(
                    "variable \"{}\" has derivative=\"{state}\", outside the variable list 1..={n}",
                    v.name
                ),
            ));
        }
    }

    Ok(())
}

/// FMI 3.0 §2.4.7.4: exactly one variable has causality="independent" (fmpy refuses others).
fn check_one_independent(md: &ModelDescription) -> Result<()> {
    if md
        .variables
        .iter()
        .any(|v| v.causality == Causality::Independent)
    {
        Ok(())
    } else {
        Err(ModelDescriptionError::rule(
            1,
            "no variable has causality=\"independent\"; an FMI 3.0 model description must define exactly one (FMI 3.0 §2.4.7.4)",
        ))
    }
}

/// Variables of one base type sharing a value reference are aliases of one value; an alias
/// set can hold at most one input or parameter (FMI 2.0 §2.2.7), or setting one would
/// silently overwrite the other.
fn check_settable_aliases(md: &ModelDescription) -> Result<()> {
    let mut settable: HashMap<(&str, u32), &ScalarVariable> = HashMap::new();
    for v in &md.variables {
        if !matches!(v.causality, Causality::Input | Causality::Parameter) {
            continue;
        }
        let base = match v.value_type {
            ValueType::Integer | ValueType::Enumeration => "Integer",
            other => other.as_str(),
        };
        if let Some(first) = settable.insert((base, v.value_reference), v) {
            return Err(ModelDescriptionError::rule(
                v.line,
                format!(
                    "duplicate value reference {vr}: \"{}\" ({}) and \"{}\" on line {} ({}) are both {base} and settable; an alias set may hold at most one input or parameter (FMI 2.0 §2.2.7)",
                    v.name,
                    v.causality,
                    first.name,
                    first.line,
                    first.causality,
                    vr = v.value_reference,
                ),
            ));
        }
    }

    Ok(())
}

/// ModelStructure's indices and dependencies point into the variable list, with as many
/// dependency kinds as dependencies.
fn check_structure_indices(md: &ModelDescription) -> Result<()> {
    let sec = section(md.fmi, "§2.2.8", "§2.4.8");
    let n = md.variables.len();
    let structure = &md.model_structure;
    for (list, unknowns) in [
        ("Outputs", &structure.outputs),
        ("Derivatives", &structure.derivatives),
        ("InitialUnknowns", &structure.initial_unknowns),
    ] {
        for u in unknowns.iter() {
            check_index(list, "index", u.index, n, u.line)?;
            for &dep in u.dependencies.iter().flatten() {
                check_index(list, "dependencies", dep, n, u.line)?;
            }
            if let (Some(deps), Some(kinds)) = (&u.dependencies, &u.dependencies_kind)
                && deps.len() != kinds.len()
            {
                return Err(ModelDescriptionError::rule(
                    u.line,
                    format!(
                        "ModelStructure/{list}: dependencies has {} entries but dependenciesKind {} ({sec})",
                        deps.len(),
                        kinds.len()
                    ),
                ));
            }
        }
    }

    Ok(())
}

/// ModelStructure/Outputs lists every output variable exactly once, and nothing else.
fn check_outputs_listed(md: &ModelDescription) -> Result<()> {
    let sec = section(md.fmi, "§2.2.8", "§2.4.8");
    let structure = &md.model_structure;
    let mut listed = HashSet::new();
    for u in &structure.outputs {
        let v = &md.variables[u.index - 1];
        if v.causality != Causality::Output {
            return Err(ModelDescriptionError::rule(
                u.line,
                format!(
                    "ModelStructure/Outputs lists index {} (\"{}\", causality=\"{}\"), which is not an output ({sec})",
                    u.index, v.name, v.causality
                ),
            ));
        }
        if !listed.insert(u.index) {
            return Err(ModelDescriptionError::rule(
                u.line,
                format!(
                    "ModelStructure/Outputs lists index {} (\"{}\") twice ({sec})",
                    u.index, v.name
                ),
            ));
        }
    }
    for (i, v) in md.variables.iter().enumerate() {
        if v.causality == Causality::Output && !listed.contains(&(i + 1)) {
            return Err(ModelDescriptionError::rule(
                v.line,
                format!(
                    "output \"{}\" (index {}) is missing from ModelStructure/Outputs ({sec})",
                    v.name,
                    i + 1
                ),
            ));
        }
    }
    Ok(())
}

/// ModelStructure/Derivatives lists only variables with a derivative attribute.
fn check_derivatives_listed(md: &ModelDescription) -> Result<()> {
    let sec = section(md.fmi, "§2.2.8", "§2.4.8");
    for u in &md.model_structure.derivatives {
        let v = &md.variables[u.index - 1];
        if v.derivative.is_none() {
            return Err(ModelDescriptionError::rule(
                u.line,
                format!(
                    "ModelStructure/Derivatives lists index {} (\"{}\"), which has no derivative attribute ({sec})",
                    u.index, v.name
                ),
            ));
        }
    }
    Ok(())
}

fn check_index(list: &str, attr: &str, index: usize, n: usize, line: usize) -> Result<()> {
    if index == 0 || index > n {
        return Err(ModelDescriptionError::rule(
            line,
            format!(
                "ModelStructure/{list}: {attr} {index} is out of range; indices are 1-based into the {n} ScalarVariables (FMI 2.0 §2.2.8)"
            ),
        ));
    }
    Ok(())
}
