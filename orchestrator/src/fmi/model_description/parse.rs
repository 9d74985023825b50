//! XML → [`ModelDescription`] with quick-xml. Elements are recognised by their path from the root;
//! anything else (vendor annotations, tool-specific children, FMI 2.0 elements an importer does
//! not need) is skipped, so other exporters' files load.

use quick_xml::XmlVersion;
use quick_xml::events::{BytesStart, Event};
use quick_xml::reader::Reader;

use super::rules::{self, PendingValue, PendingVariable};
use super::*;

/// Parse and check `modelDescription.xml`.
pub fn parse(xml: &str) -> Result<ModelDescription, ModelDescriptionError> {
    let mut reader = Reader::from_str(xml);
    let mut lines = Lines::new(xml);
    let mut stack: Vec<String> = Vec::new();
    let mut builder = Builder::default();
    loop {
        let start = reader.buffer_position() as usize;
        let event = reader
            .read_event()
            .map_err(|e| ModelDescriptionError::Xml {
                line: line_at(xml, reader.error_position() as usize),
                message: e.to_string(),
            })?;
        match event {
            Event::Start(tag) => {
                let element = Element::read(&tag, lines.at(start))?;
                builder.open(&stack, &element)?;
                stack.push(element.name);
            }
            Event::Empty(tag) => {
                let element = Element::read(&tag, lines.at(start))?;
                builder.open(&stack, &element)?;
                builder.close(&stack, &element.name)?;
            }
            Event::End(_) => {
                let name = stack.pop().unwrap_or_default();
                builder.close(&stack, &name)?;
            }
            Event::Eof => break,
            _ => {}
        }
    }
    if let Some(open) = stack.last() {
        return Err(ModelDescriptionError::Xml {
            line: line_at(xml, xml.len()),
            message: format!("unexpected end of file: element <{open}> is not closed"),
        });
    }
    builder.finish(line_at(xml, xml.len()))
}

/// The element path for matching; no element the builder reads lies deeper than 3, so a deeper
/// path (vendor annotations, or hostile nesting) is not copied: copying it for every element made
/// parsing quadratic in the depth.
fn known_path(stack: &[String]) -> Vec<&str> {
    if stack.len() > 3 {
        return vec!["(deeper than any element the importer reads)"; 4];
    }
    stack.iter().map(String::as_str).collect()
}

/// Line numbers of increasing byte offsets, counted incrementally (counting from the start for
/// every element made parsing quadratic in the file size).
struct Lines<'a> {
    xml: &'a str,
    pos: usize,
    line: usize,
}

impl<'a> Lines<'a> {
    fn new(xml: &'a str) -> Self {
        Self {
            xml,
            pos: 0,
            line: 1,
        }
    }

    fn at(&mut self, pos: usize) -> usize {
        let end = pos.min(self.xml.len());
        if end < self.pos {
            return line_at(self.xml, end);
        }
        self.line += self.xml.as_bytes()[self.pos..end]
            .iter()
            .filter(|&&b| b == b'\n')
            .count();
        self.pos = end;
        self.line
    }
}

/// 1-based line number of byte offset `pos`.
fn line_at(xml: &str, pos: usize) -> usize {
    let end = pos.min(xml.len());
    xml.as_bytes()[..end]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// A start tag: local name, attributes (unescaped) and line.
struct Element {
    name: String,
    attrs: Vec<(String, String)>,
    line: usize,
}

impl Element {
    fn read(tag: &BytesStart<'_>, line: usize) -> Result<Self, ModelDescriptionError> {
        let name = tag.local_name().as_ref().to_owned();
        let mut attrs = Vec::new();
        for attr in tag.attributes() {
            let attr = attr.map_err(|e| ModelDescriptionError::Xml {
                line,
                message: e.to_string(),
            })?;
            let key = attr.key.local_name().as_ref().to_owned();
            let value = attr
                .normalized_value(XmlVersion::Implicit1_0)
                .map_err(|e| ModelDescriptionError::Xml {
                    line,
                    message: e.to_string(),
                })?;
            attrs.push((key, value.into_owned()));
        }
        Ok(Self { name, attrs, line })
    }

    fn get(&self, key: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }

    fn string(&self, key: &str) -> Option<String> {
        self.get(key).map(str::to_owned)
    }

    fn required(&self, key: &str) -> Result<String, ModelDescriptionError> {
        self.string(key).ok_or_else(|| {
            ModelDescriptionError::rule(
                self.line,
                format!("<{}> lacks the required attribute {key}", self.name),
            )
        })
    }

    /// xs:boolean: "true"/"false"/"1"/"0".
    fn boolean(&self, key: &str, default: bool) -> Result<bool, ModelDescriptionError> {
        match self.get(key).map(str::trim) {
            None => Ok(default),
            Some("true" | "1") => Ok(true),
            Some("false" | "0") => Ok(false),
            Some(other) => Err(self.bad_value(key, other, "a boolean (true/false)")),
        }
    }

    fn number<T: std::str::FromStr>(
        &self,
        key: &str,
        what: &str,
    ) -> Result<Option<T>, ModelDescriptionError> {
        match self.get(key) {
            None => Ok(None),
            Some(text) => text
                .trim()
                .parse()
                .map(Some)
                .map_err(|_| self.bad_value(key, text, what)),
        }
    }

    /// A whitespace-separated list of unsigned integers (`dependencies`).
    fn index_list(&self, key: &str) -> Result<Option<Vec<usize>>, ModelDescriptionError> {
        let Some(text) = self.get(key) else {
            return Ok(None);
        };
        text.split_whitespace()
            .map(|item| {
                item.parse()
                    .map_err(|_| self.bad_value(key, text, "a list of indices"))
            })
            .collect::<Result<Vec<_>, _>>()
            .map(Some)
    }

    fn bad_value(&self, key: &str, value: &str, what: &str) -> ModelDescriptionError {
        ModelDescriptionError::rule(
            self.line,
            format!("<{}> attribute {key}=\"{value}\" is not {what}", self.name),
        )
    }
}

#[derive(Default)]
struct Builder {
    root_seen: bool,
    md: Option<ModelDescription>,
    co_simulation_seen: bool,
    variable: Option<PendingVariable>,
    simple_type: Option<(String, Option<String>, usize)>,
}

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

impl Builder {
    fn md(&mut self) -> &mut ModelDescription {
        self.md.as_mut().expect("root element read before children")
    }

    fn open(&mut self, stack: &[String], el: &Element) -> Result<(), ModelDescriptionError> {
        let path = known_path(stack);
        match (path.as_slice(), el.name.as_str()) {
            ([], _) => self.root(el)?,
            (["fmiModelDescription"], "CoSimulation") => {
                self.co_simulation_seen = true;
                self.md().co_simulation = co_simulation(el)?;
            }
            (["fmiModelDescription"], "ModelExchange") => {
                self.md().model_exchange_identifier = Some(el.required("modelIdentifier")?);
            }
            (["fmiModelDescription"], "DefaultExperiment") => {
                self.md().default_experiment = Some(default_experiment(el)?);
            }
            (["fmiModelDescription", "UnitDefinitions"], "Unit") => {
                let unit = UnitDefinition {
                    name: el.required("name")?,
                    base_unit: None,
                    display_units: Vec::new(),
                };
                self.md().unit_definitions.push(unit);
            }
            (["fmiModelDescription", "UnitDefinitions", "Unit"], "BaseUnit") => {
                let base = base_unit(el)?;
                if let Some(unit) = self.md().unit_definitions.last_mut() {
                    unit.base_unit = Some(base);
                }
            }
            (["fmiModelDescription", "UnitDefinitions", "Unit"], "DisplayUnit") => {
                let display = DisplayUnit {
                    name: el.required("name")?,
                    factor: el.number("factor", "a number")?.unwrap_or(1.0),
                    offset: el.number("offset", "a number")?.unwrap_or(0.0),
                };
                if let Some(unit) = self.md().unit_definitions.last_mut() {
                    unit.display_units.push(display);
                }
            }
            (["fmiModelDescription", "TypeDefinitions"], "SimpleType") => {
                self.simple_type = Some((el.required("name")?, el.string("description"), el.line));
            }
            (["fmiModelDescription", "TypeDefinitions", "SimpleType"], child) => {
                if let (Some(value_type), Some((name, description, _))) =
                    (value_type(child), self.simple_type.take())
                {
                    let simple = SimpleType {
                        name,
                        value_type,
                        unit: el.string("unit"),
                        description,
                    };
                    self.md().type_definitions.push(simple);
                }
            }
            (["fmiModelDescription", "LogCategories"], "Category") => {
                let category = LogCategory {
                    name: el.required("name")?,
                    description: el.string("description"),
                };
                self.md().log_categories.push(category);
            }
            (["fmiModelDescription", "ModelVariables"], "ScalarVariable") => {
                self.variable = Some(PendingVariable {
                    name: el.required("name")?,
                    value_reference: el
                        .number("valueReference", "an unsigned 32-bit integer")?
                        .ok_or_else(|| {
                            ModelDescriptionError::rule(
                                el.line,
                                "<ScalarVariable> lacks the required attribute valueReference",
                            )
                        })?,
                    description: el.string("description"),
                    causality: el.string("causality"),
                    variability: el.string("variability"),
                    initial: el.string("initial"),
                    line: el.line,
                    value: None,
                });
            }
            (["fmiModelDescription", "ModelVariables", "ScalarVariable"], child) => {
                if let (Some(value_type), Some(variable)) = (value_type(child), &mut self.variable)
                {
                    if variable.value.is_some() {
                        return Err(ModelDescriptionError::rule(
                            el.line,
                            format!(
                                "variable \"{}\" has more than one type element (FMI 2.0 §2.2.7: exactly one of Real, Integer, Boolean, String, Enumeration)",
                                variable.name
                            ),
                        ));
                    }
                    variable.value = Some(PendingValue {
                        value_type,
                        declared_type: el.string("declaredType"),
                        start: el.string("start"),
                        unit: el.string("unit"),
                        derivative: el.number("derivative", "an index")?,
                        line: el.line,
                    });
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
                let structure = &mut self.md().model_structure;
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

    fn close(&mut self, stack: &[String], name: &str) -> Result<(), ModelDescriptionError> {
        let path = known_path(stack);
        match (path.as_slice(), name) {
            (["fmiModelDescription", "ModelVariables"], "ScalarVariable") => {
                if let Some(pending) = self.variable.take() {
                    let variable = rules::check_variable(pending)?;
                    self.md().variables.push(variable);
                }
            }
            (["fmiModelDescription", "TypeDefinitions"], "SimpleType") => {
                if let Some((name, _, line)) = self.simple_type.take() {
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

    fn root(&mut self, el: &Element) -> Result<(), ModelDescriptionError> {
        if self.root_seen {
            return Err(ModelDescriptionError::Xml {
                line: el.line,
                message: "more than one root element".into(),
            });
        }
        self.root_seen = true;
        if el.name != "fmiModelDescription" {
            return Err(ModelDescriptionError::rule(
                el.line,
                format!(
                    "the root element must be <fmiModelDescription>, found <{}>",
                    el.name
                ),
            ));
        }
        let version = el.required("fmiVersion")?;
        if version.trim() != "2.0" {
            let family = if version.starts_with("1.") {
                "1.0".to_owned()
            } else if version.starts_with("3.") {
                "3.0".to_owned()
            } else {
                version.clone()
            };
            return Err(ModelDescriptionError::UnsupportedVersion {
                line: el.line,
                found: version,
                family,
            });
        }
        self.md = Some(ModelDescription {
            fmi_version: version,
            model_name: el.required("modelName")?,
            guid: el.required("guid")?,
            description: el.string("description"),
            author: el.string("author"),
            version: el.string("version"),
            generation_tool: el.string("generationTool"),
            generation_date_and_time: el.string("generationDateAndTime"),
            variable_naming_convention: el.string("variableNamingConvention"),
            number_of_event_indicators: el
                .number("numberOfEventIndicators", "an unsigned integer")?
                .unwrap_or(0),
            co_simulation: CoSimulation::default(),
            model_exchange_identifier: None,
            unit_definitions: Vec::new(),
            type_definitions: Vec::new(),
            log_categories: Vec::new(),
            default_experiment: None,
            variables: Vec::new(),
            model_structure: ModelStructure::default(),
        });
        Ok(())
    }

    fn finish(self, last_line: usize) -> Result<ModelDescription, ModelDescriptionError> {
        let Some(md) = self.md else {
            return Err(ModelDescriptionError::Xml {
                line: last_line,
                message: "no root element".into(),
            });
        };
        if !self.co_simulation_seen {
            return Err(ModelDescriptionError::rule(
                1,
                "no <CoSimulation> element: this FMU offers no Co-Simulation interface (Model Exchange only FMUs are not supported)",
            ));
        }
        rules::check_model(&md)?;
        Ok(md)
    }
}

fn co_simulation(el: &Element) -> Result<CoSimulation, ModelDescriptionError> {
    let model_identifier = el.required("modelIdentifier")?;
    // It names the binary (`binaries/linux64/<modelIdentifier>.so`): anything but a C identifier
    // (FMI 2.0 §2.2.1) could point outside the FMU, e.g. "../../../tmp/x".
    let mut chars = model_identifier.chars();
    let c_identifier = chars
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_');
    if !c_identifier {
        return Err(ModelDescriptionError::rule(
            el.line,
            format!(
                "CoSimulation modelIdentifier={model_identifier:?} is not a C identifier (FMI 2.0 §2.2.1); it names the binary, so it must not contain a path"
            ),
        ));
    }
    Ok(CoSimulation {
        model_identifier,
        needs_execution_tool: el.boolean("needsExecutionTool", false)?,
        can_handle_variable_communication_step_size: el
            .boolean("canHandleVariableCommunicationStepSize", false)?,
        can_interpolate_inputs: el.boolean("canInterpolateInputs", false)?,
        max_output_derivative_order: el
            .number("maxOutputDerivativeOrder", "an unsigned integer")?
            .unwrap_or(0),
        can_run_asynchronuously: el.boolean("canRunAsynchronuously", false)?,
        can_be_instantiated_only_once_per_process: el
            .boolean("canBeInstantiatedOnlyOncePerProcess", false)?,
        can_not_use_memory_management_functions: el
            .boolean("canNotUseMemoryManagementFunctions", false)?,
        can_get_and_set_fmu_state: el.boolean("canGetAndSetFMUstate", false)?,
        can_serialize_fmu_state: el.boolean("canSerializeFMUstate", false)?,
        provides_directional_derivative: el.boolean("providesDirectionalDerivative", false)?,
    })
}

fn default_experiment(el: &Element) -> Result<DefaultExperiment, ModelDescriptionError> {
    Ok(DefaultExperiment {
        start_time: el.number("startTime", "a number")?,
        stop_time: el.number("stopTime", "a number")?,
        tolerance: el.number("tolerance", "a number")?,
        step_size: el.number("stepSize", "a number")?,
        raw_start_time: el.string("startTime"),
        raw_stop_time: el.string("stopTime"),
        raw_tolerance: el.string("tolerance"),
        raw_step_size: el.string("stepSize"),
    })
}

fn base_unit(el: &Element) -> Result<BaseUnit, ModelDescriptionError> {
    let exponent = |key: &str| -> Result<i32, _> { Ok(el.number(key, "an integer")?.unwrap_or(0)) };
    Ok(BaseUnit {
        kg: exponent("kg")?,
        m: exponent("m")?,
        s: exponent("s")?,
        a: exponent("A")?,
        k: exponent("K")?,
        mol: exponent("mol")?,
        cd: exponent("cd")?,
        rad: exponent("rad")?,
        factor: el.number("factor", "a number")?.unwrap_or(1.0),
        offset: el.number("offset", "a number")?.unwrap_or(0.0),
    })
}
