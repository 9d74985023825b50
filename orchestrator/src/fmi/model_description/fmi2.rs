//! The FMI 2.0 parts of `modelDescription.xml`: `<SimpleType>` with a type child,
//! `<ScalarVariable>` with exactly one type child (`<Real>`, `<Integer>`, …), and
//! `ModelStructure/{Outputs,Derivatives,InitialUnknowns}/Unknown` by 1-based index.

use super::element::Element;
use super::rules::{self, PendingValue, PendingVariable};
use super::*;

type Result<T> = std::result::Result<T, ModelDescriptionError>;

fn value_type(name: &str) -> Option<ValueType> {
    Some(match name {
        "Real" => ValueType::Real,
        "Integer" => ValueType::Integer,
        "Boolean" => ValueType::Boolean,
        "String" => ValueType::String,
        "Enumeration" => ValueType::Enumeration,
        _ => return None,
    })
}

/// An FMI 2.0 start tag below the root that [`super::parse`] does not read itself.
pub(super) fn open(
    md: &mut ModelDescription,
    variable: &mut Option<PendingVariable>,
    simple_type: &mut Option<(String, Option<String>, usize)>,
    path: &[&str],
    el: &Element,
) -> Result<()> {
    match (path, el.name.as_str()) {
        (["fmiModelDescription", "TypeDefinitions"], "SimpleType") => {
            *simple_type = Some((el.required("name")?, el.string("description"), el.line));
        }
        (["fmiModelDescription", "TypeDefinitions", "SimpleType"], child) => {
            if let (Some(value_type), Some((name, description, _))) =
                (value_type(child), simple_type.take())
            {
                md.type_definitions.push(SimpleType {
                    name,
                    value_type,
                    unit: el.string("unit"),
                    description,
                });
            }
        }
        (["fmiModelDescription", "ModelVariables"], "ScalarVariable") => {
            *variable = Some(PendingVariable::read(el, None)?);
        }
        (["fmiModelDescription", "ModelVariables", "ScalarVariable"], child) => {
            if let (Some(value_type), Some(variable)) = (value_type(child), variable.as_mut()) {
                if variable.value.is_some() {
                    return Err(ModelDescriptionError::rule(
                        el.line,
                        format!(
                            "variable \"{}\" has more than one type element (FMI 2.0 §2.2.7: exactly one of Real, Integer, Boolean, String, Enumeration)",
                            variable.name
                        ),
                    ));
                }
                variable.value = Some(PendingValue::read(el, value_type)?);
            }
        }
        (["fmiModelDescription", "ModelStructure", list], "Unknown") => {
            let unknown = Unknown {
                index: el.number("index", "an index")?.ok_or_else(|| {
                    ModelDescriptionError::rule(
                        el.line,
                        "<Unknown> lacks the required attribute index",
                    )
                })?,
                dependencies: el.index_list("dependencies")?,
                dependencies_kind: el
                    .get("dependenciesKind")
                    .map(|s| s.split_whitespace().map(str::to_owned).collect()),
                line: el.line,
            };
            let structure = &mut md.model_structure;
            match *list {
                "Outputs" => structure.outputs.push(unknown),
                "Derivatives" => structure.derivatives.push(unknown),
                "InitialUnknowns" => structure.initial_unknowns.push(unknown),
                _ => {}
            }
        }
        _ => {} // vendor annotations and elements an importer does not need
    }
    Ok(())
}

/// An FMI 2.0 end tag: a finished `<ScalarVariable>` is checked and kept.
pub(super) fn close(
    md: &mut ModelDescription,
    variable: &mut Option<PendingVariable>,
    simple_type: &mut Option<(String, Option<String>, usize)>,
    path: &[&str],
    name: &str,
) -> Result<()> {
    match (path, name) {
        (["fmiModelDescription", "ModelVariables"], "ScalarVariable") => {
            if let Some(pending) = variable.take() {
                md.variables
                    .push(rules::check_variable(pending, FmiVersion::Fmi2)?);
            }
        }
        (["fmiModelDescription", "TypeDefinitions"], "SimpleType") => {
            if let Some((name, _, line)) = simple_type.take() {
                return Err(ModelDescriptionError::rule(
                    line,
                    format!(
                        "<SimpleType name=\"{name}\"> has no type element (Real, Integer, Boolean, String or Enumeration)"
                    ),
                ));
            }
        }
        _ => {}
    }
    Ok(())
}
