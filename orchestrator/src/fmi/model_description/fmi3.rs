//! The FMI 3.0 parts of `modelDescription.xml`: typed variable elements (`<Float64>`,
//! `<Int32>`, …) with `<Dimension>` and `<Start>` children, `<Float64Type>` … type definitions,
//! and `ModelStructure/{Output,ContinuousStateDerivative,InitialUnknown,EventIndicator}` by
//! value reference. References are resolved to the 1-based variable indices FMI 2.0 uses once
//! the whole file is read, so the rest of the importer sees one shape for both versions.

use std::collections::HashMap;

use super::element::Element;
use super::rules::{self, PendingValue, PendingVariable};
use super::*;

type Result<T> = std::result::Result<T, ModelDescriptionError>;

/// A variable element name (FMI 3.0 §2.4.7) as its type.
fn value_type(name: &str) -> Option<ValueType> {
    Some(match name {
        "Float32" => ValueType::Float32,
        "Float64" => ValueType::Float64,
        "Int8" => ValueType::Int8,
        "UInt8" => ValueType::UInt8,
        "Int16" => ValueType::Int16,
        "UInt16" => ValueType::UInt16,
        "Int32" => ValueType::Int32,
        "UInt32" => ValueType::UInt32,
        "Int64" => ValueType::Int64,
        "UInt64" => ValueType::UInt64,
        "Boolean" => ValueType::Boolean,
        "String" => ValueType::String,
        "Binary" => ValueType::Binary,
        "Enumeration" => ValueType::Enumeration,
        "Clock" => ValueType::Clock,
        _ => return None,
    })
}

/// An FMI 3.0 start tag below the root that [`super::parse`] does not read itself.
pub(super) fn open(
    md: &mut ModelDescription,
    variable: &mut Option<PendingVariable>,
    path: &[&str],
    el: &Element,
) -> Result<()> {
    match (path, el.name.as_str()) {
        (["fmiModelDescription", "TypeDefinitions"], name) => {
            if let Some(value_type) = name.strip_suffix("Type").and_then(value_type) {
                md.type_definitions.push(SimpleType {
                    name: el.required("name")?,
                    value_type,
                    unit: el.string("unit"),
                    description: el.string("description"),
                });
            }
        }
        (["fmiModelDescription", "ModelVariables"], name) => {
            if let Some(value_type) = value_type(name) {
                let value = PendingValue::read(el, value_type)?;
                *variable = Some(PendingVariable::read(el, Some(value))?);
            }
        }
        (["fmiModelDescription", "ModelVariables", _], child) => {
            if let Some(variable) = variable.as_mut() {
                variable_child(variable, el, child)?;
            }
        }
        (["fmiModelDescription", "ModelStructure"], list) => {
            let unknown = Unknown {
                // A value reference until `resolve_value_references`.
                index: el
                    .number("valueReference", "a value reference")?
                    .ok_or_else(|| {
                        ModelDescriptionError::rule(
                            el.line,
                            format!("<{list}> lacks the required attribute valueReference"),
                        )
                    })?,
                dependencies: el.index_list("dependencies")?,
                dependencies_kind: el
                    .get("dependenciesKind")
                    .map(|s| s.split_whitespace().map(str::to_owned).collect()),
                line: el.line,
            };
            let structure = &mut md.model_structure;
            match list {
                "Output" => structure.outputs.push(unknown),
                "ContinuousStateDerivative" => structure.derivatives.push(unknown),
                "InitialUnknown" => structure.initial_unknowns.push(unknown),
                // fmpy adds the size of each event indicator (always 1 here) to the count.
                "EventIndicator" => md.number_of_event_indicators += 1,
                _ => {}
            }
        }
        _ => {} // vendor annotations and elements an importer does not need
    }
    Ok(())
}

/// `<Dimension>`, `<Start>` (String and Binary start values) and `<Alias>` of a variable.
fn variable_child(variable: &mut PendingVariable, el: &Element, child: &str) -> Result<()> {
    match child {
        "Dimension" => {
            let Some(size) = el.number::<u64>("start", "an unsigned integer")? else {
                return Err(ModelDescriptionError::rule(
                    el.line,
                    format!(
                        "variable \"{}\": a <Dimension> sized by a structural parameter (valueReference) is not supported; this importer supports arrays of exactly one element given by start=\"1\" (FMI 3.0 §2.4.7.6)",
                        variable.name
                    ),
                ));
            };
            variable.dimensions.push(size);
        }
        "Start" => {
            if let Some(value) = variable.value.as_mut() {
                if value.start.is_some() {
                    return Err(ModelDescriptionError::rule(
                        el.line,
                        format!(
                            "variable \"{}\" has more than one <Start> value; this importer supports arrays of exactly one element only (FMI 3.0 §2.4.7.6)",
                            variable.name
                        ),
                    ));
                }
                value.start = Some(el.required("value")?);
            }
        }
        "Alias" => {
            return Err(ModelDescriptionError::rule(
                el.line,
                format!(
                    "variable \"{}\" has an <Alias>; FMI 3.0 aliases are not supported by this importer",
                    variable.name
                ),
            ));
        }
        _ => {}
    }
    Ok(())
}

/// An FMI 3.0 end tag: a finished variable element is checked and kept.
pub(super) fn close(
    md: &mut ModelDescription,
    variable: &mut Option<PendingVariable>,
    path: &[&str],
    name: &str,
) -> Result<()> {
    if let (["fmiModelDescription", "ModelVariables"], Some(_)) = (path, value_type(name))
        && let Some(pending) = variable.take()
    {
        md.variables
            .push(rules::check_variable(pending, FmiVersion::Fmi3)?);
    }
    Ok(())
}

/// Value references are unique (FMI 3.0 §2.4.7); replace those of `ModelStructure`, of
/// `dependencies` and of `derivative` by 1-based variable indices.
pub(super) fn resolve_value_references(md: &mut ModelDescription) -> Result<()> {
    let mut index: HashMap<u32, (usize, usize)> = HashMap::new();
    for (i, v) in md.variables.iter().enumerate() {
        if let Some((_, first_line)) = index.insert(v.value_reference, (i + 1, v.line)) {
            return Err(ModelDescriptionError::rule(
                v.line,
                format!(
                    "duplicate value reference {}: \"{}\" and the variable on line {first_line}; value references must be unique (FMI 3.0 §2.4.7)",
                    v.value_reference, v.name
                ),
            ));
        }
    }
    let lookup = |vr: usize, line: usize, what: &str| -> Result<usize> {
        u32::try_from(vr)
            .ok()
            .and_then(|vr| index.get(&vr))
            .map(|&(i, _)| i)
            .ok_or_else(|| {
                ModelDescriptionError::rule(
                    line,
                    format!(
                        "{what} names value reference {vr}, which no variable has (FMI 3.0 §2.4.8)"
                    ),
                )
            })
    };
    let structure = &mut md.model_structure;
    for (list, unknowns) in [
        ("ModelStructure/Output", &mut structure.outputs),
        (
            "ModelStructure/ContinuousStateDerivative",
            &mut structure.derivatives,
        ),
        (
            "ModelStructure/InitialUnknown",
            &mut structure.initial_unknowns,
        ),
    ] {
        for u in unknowns.iter_mut() {
            u.index = lookup(u.index, u.line, list)?;
            for dep in u.dependencies.iter_mut().flatten() {
                *dep = lookup(*dep, u.line, list)?;
            }
        }
    }
    for v in &mut md.variables {
        if let Some(state) = v.derivative {
            let what = format!("variable \"{}\": derivative", v.name);
            v.derivative = Some(lookup(state, v.line, &what)?);
        }
    }
    Ok(())
}
