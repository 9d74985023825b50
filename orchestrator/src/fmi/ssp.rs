//! `hess simulate SYSTEM.ssp`: a co-simulation master for connected FMUs with the semantics of
//! fmpy's SSP master (`fmpy.ssp.simulation.simulate_ssp`, fmpy 0.3.32), step for step:
//!
//! 1. every connector's value starts at `0.0`;
//! 2. the components are instantiated in document order (instance name = component name,
//!    `fmi2SetupExperiment(startTime)` without tolerance or stop time, then enter and exit
//!    initialization; no parameter bindings are applied, as fmpy's master applies none);
//! 3. while `time < stop_time`: for each component in order, set each input connector's value
//!    (converted to the variable's type: Real `float(v)`, Integer `int(v)`, Boolean `v != 0`),
//!    `fmi2DoStep(time, step)`, read each output connector; then apply every connection
//!    (`end = start`); record a row `time, connector values...`; `time += step` (accumulated, as
//!    fmpy does);
//! 4. terminate and free every component.
//!
//! The columns are fmpy's: `time`, then every connector (the system's own, then each element's
//! in document order), named `component.connector` (a system connector by its name). A value
//! row holds the connectors after the step that starts at the row's time. Supported: one flat
//! system of FMU components (fmpy also descends into sub-systems; those are refused here, as are
//! signal dictionaries and input connectors without a connection, which fmpy's master does not
//! handle either).

use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use quick_xml::Reader;
use quick_xml::events::Event;

use super::csv_format::{python_bool, python_float, quoted};
use super::fmu::Fmu;
use super::instance::Instance;
use super::model_description::ValueType;

/// Why a system could not be read or run.
#[derive(Debug, thiserror::Error)]
pub enum SspError {
    #[error("{path}: {message}")]
    Package { path: String, message: String },
    #[error("SystemStructure.ssd: {0}")]
    Ssd(String),
    #[error("component {component}: {message}")]
    Component { component: String, message: String },
}

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Connector {
    pub name: String,
    pub kind: String,
}

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Component {
    pub name: String,
    pub source: String,
    pub connectors: Vec<Connector>,
}

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Connection {
    pub start_element: Option<String>,
    pub start_connector: String,
    pub end_element: Option<String>,
    pub end_connector: String,
}

/// The parts of `SystemStructure.ssd` the master uses.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct System {
    pub name: String,
    pub connectors: Vec<Connector>,
    pub components: Vec<Component>,
    pub connections: Vec<Connection>,
}

/// Parse the system structure (namespaces by local name; unknown elements ignored).
pub fn parse_ssd(xml: &str) -> Result<System, SspError> {
    let err = |m: String| SspError::Ssd(m);
    let mut reader = Reader::from_str(xml);
    let mut system = System::default();
    // Element stack of local names.
    let mut stack: Vec<String> = Vec::new();
    let mut systems = 0usize;
    loop {
        let event = reader.read_event().map_err(|e| {
            err(format!(
                "XML error at byte {}: {e}",
                reader.buffer_position()
            ))
        })?;
        let (start, empty) = match &event {
            Event::Start(e) => (Some(e.clone()), false),
            Event::Empty(e) => (Some(e.clone()), true),
            Event::End(_) => {
                stack.pop();
                continue;
            }
            Event::Eof => break,
            _ => continue,
        };
        let Some(e) = start else { continue };
        let name = e.local_name().as_ref().to_owned();
        let mut attrs = std::collections::HashMap::new();
        for a in e.attributes() {
            let a = a.map_err(|x| err(format!("attribute of <{name}>: {x}")))?;
            let key = a.key.local_name().as_ref().to_owned();
            let value = a
                .normalized_value(quick_xml::XmlVersion::Implicit1_0)
                .map_err(|x| err(format!("attribute {key} of <{name}>: {x}")))?
                .into_owned();
            attrs.insert(key, value);
        }
        let get = |k: &str| -> Result<String, SspError> {
            attrs
                .get(k)
                .cloned()
                .ok_or_else(|| err(format!("<{name}> without the attribute {k}")))
        };
        let parent = stack.last().map(String::as_str);
        let grand = stack.len().checked_sub(2).map(|i| stack[i].as_str());
        match (name.as_str(), parent) {
            ("System", Some("SystemStructureDescription")) => {
                systems += 1;
                system.name = get("name")?;
            }
            ("System", _) => {
                return Err(err(
                    "nested systems are not supported (one flat system of FMUs)".into(),
                ));
            }
            ("SignalDictionaryReference", _) | ("SignalDictionary", _) => {
                return Err(err("signal dictionaries are not supported".into()));
            }
            ("Component", Some("Elements")) => {
                let ty = attrs
                    .get("type")
                    .cloned()
                    .unwrap_or_else(|| "application/x-fmu-sharedlibrary".into());
                if ty != "application/x-fmu-sharedlibrary" {
                    return Err(err(format!("component type {ty} is not an FMU")));
                }
                system.components.push(Component {
                    name: get("name")?,
                    source: get("source")?,
                    connectors: Vec::new(),
                });
            }
            ("Connector", Some("Connectors")) => {
                let c = Connector {
                    name: get("name")?,
                    kind: get("kind")?,
                };
                match grand {
                    Some("Component") => system
                        .components
                        .last_mut()
                        .expect("inside a Component")
                        .connectors
                        .push(c),
                    Some("System") => system.connectors.push(c),
                    _ => {}
                }
            }
            ("Connection", Some("Connections")) => system.connections.push(Connection {
                start_element: attrs.get("startElement").cloned(),
                start_connector: get("startConnector")?,
                end_element: attrs.get("endElement").cloned(),
                end_connector: get("endConnector")?,
            }),
            _ => {}
        }
        if !empty {
            stack.push(name);
        }
    }
    if systems != 1 {
        return Err(err(format!("{systems} <System> elements (one expected)")));
    }
    Ok(system)
}

/// A connector's place: `(Some(component index) | None for the system, connector index)`.
type Slot = (Option<usize>, usize);

impl System {
    fn slot(&self, element: Option<&str>, connector: &str) -> Result<Slot, SspError> {
        let missing = |what: String| SspError::Ssd(format!("connection to unknown {what}"));
        match element {
            None => self
                .connectors
                .iter()
                .position(|c| c.name == connector)
                .map(|i| (None, i))
                .ok_or_else(|| missing(format!("system connector {connector}"))),
            Some(e) => {
                let k = self
                    .components
                    .iter()
                    .position(|c| c.name == e)
                    .ok_or_else(|| missing(format!("element {e}")))?;
                self.components[k]
                    .connectors
                    .iter()
                    .position(|c| c.name == connector)
                    .map(|i| (Some(k), i))
                    .ok_or_else(|| missing(format!("connector {e}.{connector}")))
            }
        }
    }

    /// `(start, end)` pairs in the order of fmpy's `get_connections`: the system's output
    /// connectors, then each element's input connectors.
    pub fn resolved_connections(&self) -> Result<Vec<(Slot, Slot)>, SspError> {
        let mut out = Vec::new();
        for (i, c) in self.connectors.iter().enumerate() {
            if c.kind != "output" {
                continue;
            }
            let found = self.connections.iter().find_map(|x| {
                if x.end_element.is_none() && x.end_connector == c.name {
                    Some((x.start_element.as_deref(), x.start_connector.as_str()))
                } else if x.start_element.is_none() && x.start_connector == c.name {
                    // fmpy takes the start element/connector here as well.
                    Some((x.start_element.as_deref(), x.start_connector.as_str()))
                } else {
                    None
                }
            });
            let Some((e, n)) = found else {
                return Err(SspError::Ssd(format!(
                    "system output connector {} has no connection",
                    c.name
                )));
            };
            out.push((self.slot(e, n)?, (None, i)));
        }
        for (k, comp) in self.components.iter().enumerate() {
            for (i, c) in comp.connectors.iter().enumerate() {
                if c.kind != "input" {
                    continue;
                }
                let found = self.connections.iter().find_map(|x| {
                    if x.end_element.as_deref() == Some(&comp.name) && x.end_connector == c.name {
                        Some((x.start_element.as_deref(), x.start_connector.as_str()))
                    } else if x.start_element.as_deref() == Some(&comp.name)
                        && x.start_connector == c.name
                    {
                        Some((x.end_element.as_deref(), x.end_connector.as_str()))
                    } else {
                        None
                    }
                });
                let Some((e, n)) = found else {
                    return Err(SspError::Ssd(format!(
                        "input connector {}.{} has no connection (fmpy's master needs one)",
                        comp.name, c.name
                    )));
                };
                out.push((self.slot(e, n)?, (Some(k), i)));
            }
        }
        Ok(out)
    }

    /// Column names (after `time`), fmpy's connector paths.
    pub fn column_names(&self) -> Vec<String> {
        let mut names: Vec<String> = self.connectors.iter().map(|c| c.name.clone()).collect();
        for comp in &self.components {
            for c in &comp.connectors {
                names.push(format!("{}.{}", comp.name, c.name));
            }
        }
        names
    }
}

/// A connector value, typed as Python's would be in fmpy's master.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value {
    Real(f64),
    Integer(i32),
    Boolean(bool),
}

impl Value {
    fn as_f64(self) -> f64 {
        match self {
            Value::Real(x) => x,
            Value::Integer(i) => i as f64,
            Value::Boolean(b) => b as i32 as f64,
        }
    }

    /// Python's `repr` of the value, as fmpy's result (NumPy `str`) prints it.
    pub fn csv(self) -> String {
        match self {
            Value::Real(x) => python_float(x),
            Value::Integer(i) => i.to_string(),
            Value::Boolean(b) => python_bool(b).into(),
        }
    }
}

/// The result: column names and one row per step.
#[derive(Debug, Clone, PartialEq)]
pub struct SspResult {
    pub columns: Vec<String>,
    pub rows: Vec<(f64, Vec<Value>)>,
}

impl SspResult {
    pub fn write_csv(&self, path: &Path) -> std::io::Result<()> {
        let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
        let header: Vec<String> = std::iter::once("time".to_string())
            .chain(self.columns.iter().cloned())
            .map(|n| quoted(&n))
            .collect();
        writeln!(f, "{}", header.join(","))?;
        for (t, values) in &self.rows {
            let mut line = python_float(*t);
            for v in values {
                line.push(',');
                line.push_str(&v.csv());
            }
            writeln!(f, "{line}")?;
        }
        f.flush()
    }
}

struct Running {
    name: String,
    instance: Instance,
    /// Per connector: (value reference, type, kind).
    connectors: Vec<(u32, ValueType, String)>,
    _fmu: Fmu,
    _file: tempfile::NamedTempFile,
}

fn read_entry(archive: &mut zip::ZipArchive<std::fs::File>, name: &str) -> Result<Vec<u8>, String> {
    if name.starts_with('/') || name.split('/').any(|p| p == "..") || name.contains('\\') {
        return Err(format!("entry {name} points outside the package"));
    }
    let mut entry = archive
        .by_name(name)
        .map_err(|e| format!("entry {name}: {e}"))?;
    const MAX: u64 = 1 << 30;
    if entry.size() > MAX {
        return Err(format!("entry {name} is larger than 1 GiB"));
    }
    let mut bytes = Vec::with_capacity(entry.size() as usize);
    entry
        .by_ref()
        .take(MAX + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| format!("entry {name}: {e}"))?;
    Ok(bytes)
}

/// Run the system in `path` from `start_time` while `time < stop_time`, with `step_size`.
pub fn simulate_ssp(
    path: &Path,
    start_time: f64,
    stop_time: f64,
    step_size: f64,
) -> Result<SspResult, SspError> {
    let pkg = |message: String| SspError::Package {
        path: path.display().to_string(),
        message,
    };
    if !(step_size.is_finite() && step_size > 0.0) {
        return Err(pkg(format!("step size {step_size} must be finite and > 0")));
    }
    if !(start_time.is_finite() && stop_time.is_finite()) {
        return Err(pkg("start and stop time must be finite".into()));
    }
    let file = std::fs::File::open(path).map_err(|e| pkg(e.to_string()))?;
    let mut archive = zip::ZipArchive::new(file).map_err(|e| pkg(e.to_string()))?;
    let ssd = read_entry(&mut archive, "SystemStructure.ssd").map_err(pkg)?;
    let ssd = String::from_utf8(ssd).map_err(|e| pkg(format!("SystemStructure.ssd: {e}")))?;
    let system = parse_ssd(&ssd)?;
    let connections = system.resolved_connections()?;
    let mut running = Vec::new();
    for comp in &system.components {
        running.push(Running::start(&mut archive, comp, start_time)?);
    }

    // Every connector starts at 0.0 (a Python float).
    let mut sys_values = vec![Value::Real(0.0); system.connectors.len()];
    let mut values: Vec<Vec<Value>> = system
        .components
        .iter()
        .map(|c| vec![Value::Real(0.0); c.connectors.len()])
        .collect();
    let mut rows = Vec::new();
    let mut time = start_time;
    let mut outcome = Ok(());
    'steps: while time < stop_time {
        for (r, values) in running.iter_mut().zip(&mut values) {
            if let Err(message) = r.step(values, time, step_size) {
                outcome = Err(SspError::Component {
                    component: r.name.clone(),
                    message: format!("at t = {time}: {message}"),
                });
                break 'steps;
            }
        }
        for &((sk, si), (ek, ei)) in &connections {
            let v = match sk {
                None => sys_values[si],
                Some(k) => values[k][si],
            };
            match ek {
                None => sys_values[ei] = v,
                Some(k) => values[k][ei] = v,
            }
        }
        let row: Vec<Value> = sys_values
            .iter()
            .copied()
            .chain(values.iter().flatten().copied())
            .collect();
        rows.push((time, row));
        time += step_size;
    }
    for r in &mut running {
        let _ = r.instance.terminate();
    }
    drop(running);
    outcome?;
    Ok(SspResult {
        columns: system.column_names(),
        rows,
    })
}

impl Running {
    /// The component's FMU unpacked from the package, instantiated and initialised at
    /// `start_time`, its connectors resolved to value references.
    fn start(
        archive: &mut zip::ZipArchive<std::fs::File>,
        comp: &Component,
        start_time: f64,
    ) -> Result<Self, SspError> {
        let cerr = |message: String| SspError::Component {
            component: comp.name.clone(),
            message,
        };
        let bytes = read_entry(archive, &comp.source).map_err(cerr)?;
        let mut tmp = tempfile::Builder::new()
            .suffix(".fmu")
            .tempfile()
            .map_err(|e| cerr(e.to_string()))?;
        tmp.write_all(&bytes).map_err(|e| cerr(e.to_string()))?;
        tmp.flush().map_err(|e| cerr(e.to_string()))?;
        let fmu = Fmu::open(tmp.path()).map_err(|e| cerr(e.to_string()))?;
        let mut instance = fmu
            .instantiate(&comp.name)
            .map_err(|e| cerr(e.to_string()))?;
        let mut connectors = Vec::new();
        for c in &comp.connectors {
            let v = instance
                .variable(&c.name)
                .map_err(|e| cerr(format!("connector {}: {e}", c.name)))?;
            if !matches!(
                v.value_type,
                ValueType::Real | ValueType::Integer | ValueType::Enumeration | ValueType::Boolean
            ) {
                return Err(cerr(format!(
                    "connector {}: {:?} is not supported (as in fmpy)",
                    c.name, v.value_type
                )));
            }
            connectors.push((v.value_reference, v.value_type, c.kind.clone()));
        }
        instance
            .setup_experiment(None, start_time, None)
            .and_then(|_| instance.enter_initialization_mode())
            .and_then(|_| instance.exit_initialization_mode())
            .map_err(|e| cerr(e.to_string()))?;
        Ok(Running {
            name: comp.name.clone(),
            instance,
            connectors,
            _fmu: fmu,
            _file: tmp,
        })
    }

    /// One step: the inputs set from `values`, `fmi2DoStep`, the outputs read into `values`
    /// (one value per connector, in the component's order).
    fn step(&mut self, values: &mut [Value], time: f64, step_size: f64) -> Result<(), String> {
        self.set_inputs(values)?;
        self.instance
            .do_step(time, step_size)
            .map_err(|e| e.to_string())?;
        self.get_outputs(values)
    }

    fn set_inputs(&mut self, values: &[Value]) -> Result<(), String> {
        for (i, (vr, ty, kind)) in self.connectors.iter().enumerate() {
            if kind != "input" {
                continue;
            }
            let v = values[i];
            match ty {
                ValueType::Real => self.instance.set_real(&[*vr], &[v.as_f64()]),
                ValueType::Integer | ValueType::Enumeration => {
                    let x = v.as_f64();
                    if !x.is_finite() || x.trunc().abs() > i32::MAX as f64 {
                        return Err(format!("int({x}) does not fit an Integer input"));
                    }
                    self.instance.set_integer(&[*vr], &[x.trunc() as i32])
                }
                _ => self.instance.set_boolean(&[*vr], &[v.as_f64() != 0.0]),
            }
            .map_err(|e| e.to_string())?;
        }
        Ok(())
    }

    fn get_outputs(&mut self, values: &mut [Value]) -> Result<(), String> {
        for (i, (vr, ty, kind)) in self.connectors.iter().enumerate() {
            if kind != "output" {
                continue;
            }
            values[i] = match ty {
                ValueType::Real => {
                    let mut x = [0.0];
                    self.instance
                        .get_real(&[*vr], &mut x)
                        .map_err(|e| e.to_string())?;
                    Value::Real(x[0])
                }
                ValueType::Integer | ValueType::Enumeration => {
                    let mut x = [0];
                    self.instance
                        .get_integer(&[*vr], &mut x)
                        .map_err(|e| e.to_string())?;
                    Value::Integer(x[0])
                }
                _ => {
                    let mut x = [false];
                    self.instance
                        .get_boolean(&[*vr], &mut x)
                        .map_err(|e| e.to_string())?;
                    Value::Boolean(x[0])
                }
            };
        }
        Ok(())
    }
}

/// Default arguments as fmpy's `simulate_ssp`: stop time 1, step size stop time / 100.
pub fn defaults(start: Option<f64>, stop: Option<f64>, step: Option<f64>) -> (f64, f64, f64) {
    let stop = stop.unwrap_or(1.0);
    (start.unwrap_or(0.0), stop, step.unwrap_or(stop * 1e-2))
}

/// Whether `path` names an SSP package (by extension).
pub fn is_ssp(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("ssp"))
}

/// Default output file of a system run (`<stem>_out.csv`, as `hess simulate` does for FMUs).
pub fn default_output(path: &Path) -> PathBuf {
    let stem = path
        .file_stem()
        .map_or("result".into(), |s| s.to_string_lossy().into_owned());
    PathBuf::from(format!("{stem}_out.csv"))
}

#[cfg(test)]
mod tests {
    use super::*;

    const SSD: &str = r#"<?xml version="1.0"?>
<ssd:SystemStructureDescription xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" version="1.0" name="S">
  <ssd:System name="S">
    <ssd:Connectors><ssd:Connector name="y" kind="output"/></ssd:Connectors>
    <ssd:Elements>
      <ssd:Component name="a" source="resources/a.fmu">
        <ssd:Connectors><ssd:Connector name="u" kind="input"><ssc:Real/></ssd:Connector><ssd:Connector name="x" kind="output"/></ssd:Connectors>
      </ssd:Component>
      <ssd:Component name="b" source="resources/b.fmu">
        <ssd:Connectors><ssd:Connector name="u" kind="input"/><ssd:Connector name="x" kind="output"/></ssd:Connectors>
      </ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="b" startConnector="x" endElement="a" endConnector="u"/>
      <ssd:Connection startElement="a" startConnector="x" endElement="b" endConnector="u"/>
      <ssd:Connection startElement="b" startConnector="x" endConnector="y"/>
    </ssd:Connections>
  </ssd:System>
</ssd:SystemStructureDescription>"#;

    #[test]
    fn columns_and_connections_follow_fmpys_order() {
        let s = parse_ssd(SSD).unwrap();
        assert_eq!(s.column_names(), ["y", "a.u", "a.x", "b.u", "b.x"]);
        // The system's outputs first, then each element's inputs.
        let c = s.resolved_connections().unwrap();
        assert_eq!(
            c,
            [
                ((Some(1), 1), (None, 0)),
                ((Some(1), 1), (Some(0), 0)),
                ((Some(0), 1), (Some(1), 0))
            ]
        );
    }

    #[test]
    fn what_the_master_cannot_run_is_refused_by_name() {
        let unconnected = SSD.replace(
            r#"<ssd:Connection startElement="b" startConnector="x" endElement="a" endConnector="u"/>"#,
            "",
        );
        let e = parse_ssd(&unconnected)
            .unwrap()
            .resolved_connections()
            .unwrap_err();
        assert!(e.to_string().contains("a.u has no connection"), "{e}");
        let nested = SSD.replace(
            "<ssd:Elements>",
            r#"<ssd:Elements><ssd:System name="inner"/>"#,
        );
        let e = parse_ssd(&nested).unwrap_err();
        assert!(e.to_string().contains("nested systems"), "{e}");
    }
}
