//! `hess info FMU`: the report `fmpy info FMU` prints (`fmpy.util.fmu_info`), line for line:
//! model info, default experiment, and the inputs and outputs table.

use std::path::PathBuf;

use crate::fmi::fmu::inspect;
use crate::fmi::model_description::{Causality, ModelDescription};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// The FMU file (.fmu)
    pub fmu: PathBuf,
}

pub fn run(args: &Args) -> Result<(), String> {
    let (model, files) = inspect(&args.fmu).map_err(|e| e.to_string())?;
    println!("{}", render(&model, &files));
    Ok(())
}

/// fmpy `supported_platforms` from the archive's file names.
pub fn platforms(files: &[String]) -> Vec<&'static str> {
    let split = |name: &str| -> (String, String) {
        match name.rsplit_once('/') {
            Some((head, tail)) => (head.to_owned(), tail.to_owned()),
            None => (String::new(), name.to_owned()),
        }
    };
    let any = |dirs: &[&str], suffix: &str| {
        files.iter().any(|f| {
            let (head, tail) = split(f);
            dirs.contains(&head.as_str()) && tail.ends_with(suffix)
        })
    };
    let mut out = Vec::new();
    if any(&["sources"], ".c") {
        out.push("c-code");
    }
    let darwin = [
        "binaries/darwin64",
        "binaries/aarch64-darwin",
        "binaries/x86_64-darwin",
    ];
    if any(&darwin, ".dylib") {
        out.push("darwin64");
    }
    if any(&["binaries/linux32", "binaries/i686-linux"], ".so") {
        out.push("linux32");
    }
    if any(&["binaries/linux64", "binaries/x86_64-linux"], ".so") {
        out.push("linux64");
    }
    if any(&["binaries/win32", "binaries/x86-windows"], ".dll") {
        out.push("win32");
    }
    if any(&["binaries/win64", "binaries/x86_64-windows"], ".dll") {
        out.push("win64");
    }
    out
}

/// Python's `str()` of an optional string attribute (`None` when absent).
fn or_none(value: &Option<String>) -> &str {
    value.as_deref().unwrap_or("None")
}

/// The text `fmpy info` prints for this model (without the final newline `print` adds).
pub fn render(model: &ModelDescription, files: &[String]) -> String {
    let mut fmi_types = Vec::new();
    if model.model_exchange_identifier.is_some() {
        fmi_types.push("Model Exchange");
    }
    fmi_types.push("Co-Simulation");
    let mut lines = vec![format!(
        "\nModel Info\n\n  FMI Version        {}\n  FMI Type           {}\n  Model Name         {}\n  Description        {}\n  Platforms          {}\n  Continuous States  {}\n  Event Indicators   {}\n  Variables          {}\n  Generation Tool    {}\n  Generation Date    {}\n",
        model.fmi_version,
        fmi_types.join(", "),
        model.model_name,
        or_none(&model.description),
        platforms(files).join(", "),
        model.number_of_continuous_states(),
        model.number_of_event_indicators,
        model.variables.len(),
        or_none(&model.generation_tool),
        or_none(&model.generation_date_and_time),
    )];
    if let Some(ex) = &model.default_experiment {
        lines.push("Default Experiment".into());
        lines.push(String::new());
        // fmpy tests the attribute text for truthiness: present and non-empty.
        let rows = [
            ("Start Time", &ex.raw_start_time),
            ("Stop Time", &ex.raw_stop_time),
            ("Tolerance", &ex.raw_tolerance),
            ("Step Size", &ex.raw_step_size),
        ];
        for (label, value) in rows {
            if let Some(text) = value.as_deref().filter(|t| !t.is_empty()) {
                lines.push(format!("  {label:<19}{text}"));
            }
        }
    }
    lines.push(String::new());
    lines.push("Variables (input, output)".into());
    lines.push(String::new());
    lines.push(
        "  Name               Causality              Start Value  Unit     Description".into(),
    );
    for v in &model.variables {
        if !matches!(v.causality, Causality::Input | Causality::Output) {
            continue;
        }
        let chars: Vec<char> = v.name.chars().collect();
        let name = if chars.len() > 18 {
            format!(
                "...{}",
                chars[chars.len() - 15..].iter().collect::<String>()
            )
        } else {
            v.name.clone()
        };
        let unit = match &v.declared_type {
            Some(t) => model.simple_type(t).and_then(|t| t.unit.clone()),
            None => v.unit.clone(),
        };
        lines.push(format!(
            "  {:18} {:10} {:>23}  {:8} {}",
            name,
            v.causality.as_str(),
            v.start.as_deref().unwrap_or(""),
            unit.as_deref().unwrap_or(""),
            v.description.as_deref().unwrap_or(""),
        ));
    }
    lines.join("\n")
}
