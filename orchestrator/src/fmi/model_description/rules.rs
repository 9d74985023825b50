//! What the FMI 2.0 standard forbids in a model description, checked after parsing. Each
//! error names the rule (section of the FMI 2.0.4 standard) and the line.

use std::collections::{HashMap, HashSet};

use super::*;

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

fn causality(text: &str, line: usize) -> Result<Causality> {
    Ok(match text {
        "parameter" => Causality::Parameter,
        "calculatedParameter" => Causality::CalculatedParameter,
        "input" => Causality::Input,
        "output" => Causality::Output,
        "local" => Causality::Local,
        "independent" => Causality::Independent,
        other => {
            return Err(ModelDescriptionError::rule(
                line,
                format!(
                    "causality=\"{other}\" is not one of parameter, calculatedParameter, input, output, local, independent (FMI 2.0 §2.2.7)"
                ),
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
                C::Parameter | C::CalculatedParameter | C::Local,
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
        (C::Parameter, _) => (Some(I::Exact), &[I::Exact]),
        (C::CalculatedParameter | C::Local, V::Fixed | V::Tunable) => {
            (Some(I::Calculated), &[I::Approx, I::Calculated])
        }
        (C::Output | C::Local, _) => (Some(I::Calculated), &[I::Exact, I::Approx, I::Calculated]),
        // fmpy treats inputs as `exact` for setting start values; the standard forbids writing it.
        (C::Input, _) => (Some(I::Exact), &[]),
        _ => (None, &[]),
    }
}

pub(super) fn check_variable(p: PendingVariable) -> Result<ScalarVariable> {
    let line = p.line;
    let name = &p.name;
    let Some(value) = p.value else {
        return Err(ModelDescriptionError::rule(
            line,
            format!(
                "variable \"{name}\" has no type element (one of Real, Integer, Boolean, String, Enumeration; FMI 2.0 §2.2.7)"
            ),
        ));
    };
    let causality = causality(p.causality.as_deref().unwrap_or("local"), line)?;
    let variability = variability(p.variability.as_deref().unwrap_or("continuous"), line)?;

    // The default variability is "continuous", so a non-Real without the attribute is an
    // error too (fmpy's validation rejects it the same way).
    if value.value_type != ValueType::Real && variability == Variability::Continuous {
        return Err(ModelDescriptionError::rule(
            line,
            format!(
                "variable \"{name}\" is {} with variability=\"continuous\" (written or by default); only Real variables may be continuous (FMI 2.0 §2.2.7)",
                value.value_type
            ),
        ));
    }
    if !combination_allowed(causality, variability) {
        return Err(ModelDescriptionError::rule(
            line,
            format!(
                "variable \"{name}\": causality=\"{causality}\" with variability=\"{variability}\" is not an allowed combination (FMI 2.0 §2.2.7)"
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
                        "variable \"{name}\": initial=\"{written}\" is not allowed with causality=\"{causality}\" and variability=\"{variability}\" (FMI 2.0 §2.2.7)"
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
                "variable \"{name}\" (causality=\"{causality}\", initial=\"{}\") must have a start value (FMI 2.0 §2.2.7)",
                initial.map_or("none", Initial::as_str)
            ),
        ));
    }
    let forbids_start = causality == Causality::Independent || initial == Some(Initial::Calculated);
    if forbids_start && value.start.is_some() {
        return Err(ModelDescriptionError::rule(
            value.line,
            format!(
                "variable \"{name}\" (causality=\"{causality}\", initial=\"{}\") must not have a start value (FMI 2.0 §2.2.7)",
                initial.map_or("none", Initial::as_str)
            ),
        ));
    }
    if causality == Causality::Independent && value.value_type != ValueType::Real {
        return Err(ModelDescriptionError::rule(
            line,
            format!("the independent variable \"{name}\" must be Real (FMI 2.0 §2.2.7)"),
        ));
    }
    if value.derivative.is_some() && value.value_type != ValueType::Real {
        return Err(ModelDescriptionError::rule(
            value.line,
            format!("variable \"{name}\": only Real variables have a derivative attribute"),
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
    check_settable_aliases(md)?;
    check_structure_indices(md)?;
    check_outputs_listed(md)?;
    check_derivatives_listed(md)
}

/// Every SimpleType's unit is defined.
fn check_type_units(md: &ModelDescription, units: &HashSet<&str>) -> Result<()> {
    for t in &md.type_definitions {
        if let Some(unit) = t.unit.as_deref().filter(|u| !units.contains(u)) {
            return Err(ModelDescriptionError::rule(
                1,
                format!(
                    "SimpleType \"{}\" has unit=\"{unit}\", which UnitDefinitions does not define (FMI 2.0 §2.2.2)",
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
                    "variable \"{}\" has unit=\"{unit}\", which UnitDefinitions does not define (FMI 2.0 §2.2.2)",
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
            ValueType::Real => "Real",
            ValueType::Integer | ValueType::Enumeration => "Integer",
            ValueType::Boolean => "Boolean",
            ValueType::String => "String",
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
                        "ModelStructure/{list}: dependencies has {} entries but dependenciesKind {} (FMI 2.0 §2.2.8)",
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
    let structure = &md.model_structure;
    let mut listed = HashSet::new();
    for u in &structure.outputs {
        let v = &md.variables[u.index - 1];
        if v.causality != Causality::Output {
            return Err(ModelDescriptionError::rule(
                u.line,
                format!(
                    "ModelStructure/Outputs lists index {} (\"{}\", causality=\"{}\"), which is not an output (FMI 2.0 §2.2.8)",
                    u.index, v.name, v.causality
                ),
            ));
        }
        if !listed.insert(u.index) {
            return Err(ModelDescriptionError::rule(
                u.line,
                format!(
                    "ModelStructure/Outputs lists index {} (\"{}\") twice (FMI 2.0 §2.2.8)",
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
                    "output \"{}\" (index {}) is missing from ModelStructure/Outputs (FMI 2.0 §2.2.8)",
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
    for u in &md.model_structure.derivatives {
        let v = &md.variables[u.index - 1];
        if v.derivative.is_none() {
            return Err(ModelDescriptionError::rule(
                u.line,
                format!(
                    "ModelStructure/Derivatives lists index {} (\"{}\"), which has no derivative attribute (FMI 2.0 §2.2.8)",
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
