//! XML → [`ModelDescription`] with quick-xml. Elements are recognised by their path from the root;
//! anything else (vendor annotations, tool-specific children, elements an importer does not
//! need) is skipped, so other exporters' files load. The root's `fmiVersion` picks the version;
//! what both versions share is read here, the rest by [`super::fmi2`] or [`super::fmi3`].

use quick_xml::events::Event;
use quick_xml::reader::Reader;

use super::element::Element;
use super::rules::{self, PendingVariable};
use super::{fmi2, fmi3, *};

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
pub(super) fn known_path(stack: &[String]) -> Vec<&str> {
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

#[derive(Default)]
struct Builder {
    root_seen: bool,
    md: Option<ModelDescription>,
    co_simulation_seen: bool,
    variable: Option<PendingVariable>,
    /// FMI 2.0 `<SimpleType>` waiting for its type child: name, description, line.
    simple_type: Option<(String, Option<String>, usize)>,
}

impl Builder {
    fn md(&mut self) -> &mut ModelDescription {
        self.md.as_mut().expect("root element read before children")
    }

    fn open(&mut self, stack: &[String], el: &Element) -> Result<(), ModelDescriptionError> {
        let path = known_path(stack);
        if path.is_empty() {
            return self.root(el);
        }
        if self.shared(&path, el)? {
            return Ok(());
        }
        let md = self.md.as_mut().expect("root element read before children");
        match md.fmi {
            FmiVersion::Fmi2 => {
                fmi2::open(md, &mut self.variable, &mut self.simple_type, &path, el)
            }
            FmiVersion::Fmi3 => fmi3::open(md, &mut self.variable, &path, el),
        }
    }

    /// Elements with the same meaning in FMI 2.0 and 3.0; `false` if `el` is not one of them.
    fn shared(&mut self, path: &[&str], el: &Element) -> Result<bool, ModelDescriptionError> {
        match (path, el.name.as_str()) {
            (["fmiModelDescription"], "CoSimulation") => {
                self.co_simulation_seen = true;
                let fmi = self.md().fmi;
                self.md().co_simulation = co_simulation(el, fmi)?;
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
            (["fmiModelDescription", "LogCategories"], "Category") => {
                let category = LogCategory {
                    name: el.required("name")?,
                    description: el.string("description"),
                };
                self.md().log_categories.push(category);
            }
            _ => return Ok(false),
        }
        Ok(true)
    }

    fn close(&mut self, stack: &[String], name: &str) -> Result<(), ModelDescriptionError> {
        let path = known_path(stack);
        let Some(md) = self.md.as_mut() else {
            return Ok(());
        };
        match md.fmi {
            FmiVersion::Fmi2 => {
                fmi2::close(md, &mut self.variable, &mut self.simple_type, &path, name)
            }
            FmiVersion::Fmi3 => fmi3::close(md, &mut self.variable, &path, name),
        }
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
        let (fmi, token) = match version.trim() {
            "2.0" => (FmiVersion::Fmi2, "guid"),
            "3.0" => (FmiVersion::Fmi3, "instantiationToken"),
            _ => {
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
        };
        self.md = Some(ModelDescription {
            fmi_version: version,
            fmi,
            model_name: el.required("modelName")?,
            guid: el.required(token)?,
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
        let Some(mut md) = self.md else {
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
        if md.fmi == FmiVersion::Fmi3 {
            fmi3::resolve_value_references(&mut md)?;
        }
        rules::check_model(&md)?;
        Ok(md)
    }
}

fn co_simulation(el: &Element, fmi: FmiVersion) -> Result<CoSimulation, ModelDescriptionError> {
    let model_identifier = el.required("modelIdentifier")?;
    // It names the binary (`binaries/<platform>/<modelIdentifier>.so`): anything but a C
    // identifier (FMI 2.0 §2.2.1, FMI 3.0 §2.4.1) could point outside the FMU, e.g. "../../x".
    let mut chars = model_identifier.chars();
    let c_identifier = chars
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_');
    if !c_identifier {
        return Err(ModelDescriptionError::rule(
            el.line,
            format!(
                "CoSimulation modelIdentifier={model_identifier:?} is not a C identifier ({}); it names the binary, so it must not contain a path",
                rules::section(fmi, "§2.2.1", "§2.4.1")
            ),
        ));
    }
    // FMI 3.0 spells the FMU-state capabilities with a capital S.
    let (get_set_state, serialize_state) = match fmi {
        FmiVersion::Fmi2 => ("canGetAndSetFMUstate", "canSerializeFMUstate"),
        FmiVersion::Fmi3 => ("canGetAndSetFMUState", "canSerializeFMUState"),
    };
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
        can_get_and_set_fmu_state: el.boolean(get_set_state, false)?,
        can_serialize_fmu_state: el.boolean(serialize_state, false)?,
        provides_directional_derivative: el.boolean("providesDirectionalDerivative", false)?,
        fixed_internal_step_size: el.number("fixedInternalStepSize", "a number")?,
        can_return_early: el.boolean("canReturnEarlyAfterIntermediateUpdate", false)?,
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
