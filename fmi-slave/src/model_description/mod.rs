//! `modelDescription.xml` of a Co-Simulation slave in either standard, written from one
//! [`Description`]: each FMU says what it has (its units, log categories, enumerations,
//! variables and outputs) and [`fmi2`] / [`fmi3`] write the XML the same way for every FMU —
//! the capability flags, the element order, the layout and the escaping.

pub mod fmi2;
pub mod fmi3;

/// The value reference of FMI 3.0's independent variable `time` (FMI 2.0 has none); no FMU
/// variable may use it.
pub const TIME_VALUE_REFERENCE: u32 = 1_000_000;

/// What one FMU's model description says, in both standards.
pub struct Description<'a> {
    pub model_name: &'a str,
    pub model_identifier: &'a str,
    /// The file the XML is generated from (named in the header comment).
    pub generated_from: &'a str,
    /// The crate named in `generationTool` (`hess-sic <tool> <version>`) and its version.
    pub tool: &'a str,
    pub version: &'a str,
    pub description: &'a str,
    /// FMI 2.0's `guid`, FMI 3.0's `instantiationToken`.
    pub guid: &'a str,
    /// Unit name and its `<BaseUnit …/>` element ([`units`]).
    pub units: Vec<(&'static str, &'static str)>,
    /// Name and description of each debug-logging category ([`log_categories`]).
    pub log_categories: Vec<(&'static str, String)>,
    /// The choices a variable of [`Kind::Enumeration`] names.
    pub enumerations: Vec<EnumerationType>,
    /// `DefaultExperiment`: start time, stop time and step size as written.
    pub default_experiment: (&'a str, &'a str, &'a str),
    pub variables: Vec<Variable>,
    /// The outputs in `ModelStructure` order.
    pub outputs: Vec<Output>,
}

/// Every unit the FMUs use, with its SI base-unit exponents and factor.
const UNITS: &[(&str, &str)] = &[
    ("1", r#"<BaseUnit/>"#),
    (
        "1/h",
        r#"<BaseUnit s="-1" factor="0.0002777777777777778"/>"#,
    ),
    ("A", r#"<BaseUnit A="1"/>"#),
    ("Ah", r#"<BaseUnit A="1" s="1" factor="3600"/>"#),
    ("F", r#"<BaseUnit kg="-1" m="-2" s="4" A="2"/>"#),
    ("Ohm", r#"<BaseUnit kg="1" m="2" s="-3" A="-2"/>"#),
    ("V", r#"<BaseUnit kg="1" m="2" s="-3" A="-1"/>"#),
    ("kJ", r#"<BaseUnit kg="1" m="2" s="-2" factor="1000"/>"#),
    ("kW", r#"<BaseUnit kg="1" m="2" s="-3" factor="1000"/>"#),
    ("s", r#"<BaseUnit s="1"/>"#),
    ("us", r#"<BaseUnit s="1" factor="1e-06"/>"#),
];

/// The definitions of the named units, in that order (a name not in the table is a programming
/// error, caught when the model description is generated).
pub fn units(names: &[&str]) -> Vec<(&'static str, &'static str)> {
    names
        .iter()
        .map(|n| {
            *UNITS
                .iter()
                .find(|(name, _)| name == n)
                .unwrap_or_else(|| panic!("unit {n:?} has no definition in fmi-slave"))
        })
        .collect()
}

/// The log categories of [`crate::logger::CATEGORY_NAMES`] with their descriptions: what
/// `logEvents` covers, and what the Warning, Discard and Error messages are about (each
/// ` (…)` or empty).
pub fn log_categories(events: &str, about: [&str; 3]) -> Vec<(&'static str, String)> {
    let [warning, discard, error] = about;
    let names = crate::logger::CATEGORY_NAMES;
    vec![
        (names[0], events.to_string()),
        (
            names[1],
            format!("Messages with status fmi2Warning{warning}"),
        ),
        (
            names[2],
            format!("Messages with status fmi2Discard{discard}"),
        ),
        (names[3], format!("Messages with status fmi2Error{error}")),
        (names[4], "Messages with status fmi2Fatal".to_string()),
        (names[5], "All messages".to_string()),
    ]
}

/// A choice: FMI 3.0 declares it as an `EnumerationType`, FMI 2.0 as an Integer code whose
/// values the variable's description lists (every FMI 2.0 master can set an Integer; libcosim
/// ignores FMI 2.0 Enumerations).
pub struct EnumerationType {
    pub name: &'static str,
    /// `(name, description)` of the items, numbered from 1.
    pub items: Vec<(&'static str, &'static str)>,
}

impl EnumerationType {
    /// "Integer code: 1 = sic, 2 = baseline, …".
    pub fn codes(&self) -> String {
        let items: Vec<String> = self
            .items
            .iter()
            .enumerate()
            .map(|(i, (name, _))| format!("{} = {name}", i + 1))
            .collect();
        format!("Integer code: {}", items.join(", "))
    }
}

/// One variable and its type.
pub struct Variable {
    pub name: String,
    pub value_reference: u32,
    pub description: String,
    pub causality: &'static str,
    pub variability: &'static str,
    pub initial: Option<&'static str>,
    pub element: Element,
}

impl Variable {
    /// `name="…" valueReference="…" description="…" causality="…" variability="…"` and
    /// ` initial="…"` if set: what both standards write of a variable, with `description`.
    fn common_attributes(&self, description: &str) -> String {
        let initial = self
            .initial
            .map(|s| format!(" initial=\"{s}\""))
            .unwrap_or_default();
        format!(
            "name=\"{}\" valueReference=\"{}\" description=\"{}\" causality=\"{}\" variability=\"{}\"{initial}",
            escape(&self.name),
            self.value_reference,
            escape(description),
            self.causality,
            self.variability,
        )
    }
}

/// An output's entry in `ModelStructure`.
pub struct Output {
    /// 1-based index into `ModelVariables` (FMI 2.0's way of naming it; FMI 3.0 uses the
    /// value reference).
    pub index: usize,
    pub dependencies: Dependencies,
}

pub enum Dependencies {
    /// `dependencies=""`: the output depends on no input (no direct feedthrough).
    None,
    /// `dependencies="…" dependenciesKind="dependent …"`: the inputs (1-based indices) it
    /// depends on.
    Dependent(Vec<usize>),
}

/// A variable's type, named in either standard.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Kind {
    /// FMI 2.0 `Real`, FMI 3.0 `Float64`.
    Real,
    /// FMI 2.0 `Integer`, FMI 3.0 `Int32`.
    Integer,
    Boolean,
    /// An item of the named [`EnumerationType`]: FMI 2.0 `Integer`, FMI 3.0 `Enumeration`.
    Enumeration(&'static str),
}

/// A type and its attributes (`unit="A" min="0" start="1.5"`), in the order added.
pub struct Element {
    pub kind: Kind,
    attributes: String,
}

impl Element {
    pub fn new(kind: Kind) -> Self {
        Self {
            kind,
            attributes: String::new(),
        }
    }

    /// ` name="value"` (escaped).
    pub fn attr(mut self, name: &str, value: impl std::fmt::Display) -> Self {
        self.attributes
            .push_str(&format!(" {name}=\"{}\"", escape(&value.to_string())));
        self
    }

    /// ` unit="…"` unless `unit` is empty.
    pub fn unit(self, unit: &str) -> Self {
        if unit.is_empty() {
            self
        } else {
            self.attr("unit", unit)
        }
    }

    /// ` name="…"` with the shortest decimal of `bound`, unless it is infinite (no bound).
    pub fn bound(self, name: &str, bound: f64) -> Self {
        if bound.is_finite() {
            self.attr(name, real(bound))
        } else {
            self
        }
    }

    /// The attributes as written, each with its leading space.
    pub fn attributes(&self) -> &str {
        &self.attributes
    }
}

pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Shortest decimal that reads back to the same f64 (Rust's `Debug` of f64 guarantees this).
pub fn real(x: f64) -> String {
    format!("{x:?}")
}

impl Description<'_> {
    fn enumeration(&self, name: &str) -> Option<&EnumerationType> {
        self.enumerations.iter().find(|e| e.name == name)
    }

    /// The first lines of either file: the XML declaration, what it is generated from, and the
    /// root element's opening tag — `fmiVersion`, the GUID under `token` (FMI 2.0 `guid`,
    /// FMI 3.0 `instantiationToken`), then `extra` attributes.
    fn prologue(&self, x: &mut String, fmi_version: &str, token: &str, extra: &str) {
        x.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
        x.push_str(&format!(
            "<!-- Generated by `cargo xtask model-description` from {}. Do not edit. -->\n",
            self.generated_from
        ));
        x.push_str(&format!(
            "<fmiModelDescription fmiVersion=\"{fmi_version}\" modelName=\"{}\" {token}=\"{}\"\n  \
             description=\"{}\"\n  \
             generationTool=\"hess-sic {} {}\" version=\"{}\" variableNamingConvention=\"flat\"{extra}>\n",
            self.model_name,
            self.guid,
            escape(self.description),
            self.tool,
            self.version,
            self.version
        ));
    }

    /// Units, log categories and the default experiment, written alike in both standards but
    /// for the statuses' names; `types` (FMI 3.0's type definitions) goes between the units and
    /// the categories.
    fn definitions(&self, x: &mut String, types: &str, status_prefix: &str) {
        x.push_str("  <UnitDefinitions>\n");
        for (name, base) in &self.units {
            x.push_str(&format!(
                "    <Unit name=\"{}\">{base}</Unit>\n",
                escape(name)
            ));
        }
        x.push_str("  </UnitDefinitions>\n");
        x.push_str(types);
        x.push_str("  <LogCategories>\n");
        for (name, desc) in &self.log_categories {
            x.push_str(&format!(
                "    <Category name=\"{name}\" description=\"{}\"/>\n",
                escape(&desc.replace("status fmi2", status_prefix))
            ));
        }
        x.push_str("  </LogCategories>\n");
        let (start, stop, step) = self.default_experiment;
        x.push_str(&format!(
            "  <DefaultExperiment startTime=\"{start}\" stopTime=\"{stop}\" stepSize=\"{step}\"/>\n"
        ));
    }

    /// ` dependencies="…" dependenciesKind="…"` of an output, the inputs named by `name_of`
    /// (their index in FMI 2.0, their value reference in FMI 3.0).
    fn dependencies(&self, output: &Output, name_of: impl Fn(usize) -> String) -> String {
        match &output.dependencies {
            Dependencies::None => " dependencies=\"\"".to_string(),
            Dependencies::Dependent(inputs) => {
                let deps: Vec<String> = inputs.iter().map(|&k| name_of(k)).collect();
                let kinds = vec!["dependent"; deps.len()].join(" ");
                format!(
                    " dependencies=\"{}\" dependenciesKind=\"{kinds}\"",
                    deps.join(" ")
                )
            }
        }
    }
}
