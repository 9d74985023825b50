//! The FMI 3.0 twins of both FMUs:
//! - `model-description [--check]` also writes (or checks) `modelDescription/fmi3/<id>/modelDescription.xml`;
//! - `package-fmi3 [--from-dir DIR] [--out-dir DIR]`: `target/fmu/fmi3/HessPlant.fmu` and
//!   `HessController.fmu` from the FMI 2.0 archives in `DIR` (default `target/fmu`), which
//!   must be packaged first. Each binary exports the FMI 2.0 and the FMI 3.0 functions, so the
//!   FMI 3.0 archive carries the **same binaries**, byte for byte, under FMI 3.0's platform
//!   tuples; only the model description differs (and a note heads the documentation).

use std::io::Read;
use std::path::{Path, PathBuf};

use crate::{controller, root};

/// The FMI 2.0 platform folders and their FMI 3.0 tuples. The macOS binary is universal
/// (x86_64 + arm64), so it serves both macOS tuples.
const FOLDERS: &[(&str, &[&str])] = &[
    ("linux64", &["x86_64-linux"]),
    ("win64", &["x86_64-windows"]),
    ("darwin64", &["x86_64-darwin", "aarch64-darwin"]),
];

/// The FMUs: model identifier and its FMI 3.0 model description.
fn fmus() -> Result<Vec<(&'static str, String)>, String> {
    Ok(vec![
        (
            "HessPlant",
            hess_plant::fmi::model_description::fmi3_model_description_xml(),
        ),
        (
            "HessController",
            controller::describe("fmi3-model-description")?,
        ),
    ])
}

fn committed(model_identifier: &str) -> PathBuf {
    root().join(format!(
        "modelDescription/fmi3/{model_identifier}/modelDescription.xml"
    ))
}

pub fn model_descriptions(check: bool) -> Result<(), String> {
    for (id, fresh) in fmus()? {
        crate::write_or_check(&committed(id), &fresh, check)?;
    }
    Ok(())
}

/// `binaries/<fmi2 folder>/<file>` → the FMI 3.0 entries of the same bytes.
fn renamed(name: &str) -> Result<Vec<String>, String> {
    let Some(rest) = name.strip_prefix("binaries/") else {
        return Ok(vec![name.to_string()]);
    };
    let (folder, file) = rest
        .split_once('/')
        .ok_or_else(|| format!("unexpected entry {name}"))?;
    let (_, tuples) = FOLDERS
        .iter()
        .find(|(f, _)| *f == folder)
        .ok_or_else(|| format!("unknown platform folder in {name}"))?;
    Ok(tuples
        .iter()
        .map(|t| format!("binaries/{t}/{file}"))
        .collect())
}

const DOCUMENTATION_NOTE: &str = "<p><b>FMI 3.0.</b> This is the FMI 3.0 Co-Simulation archive of \
     the FMU; its binaries are those of the FMI 2.0 archive, which export both standards' functions. \
     Below, FMI 2.0 names stand for their FMI 3.0 counterparts: fmi2SetReal/fmi2GetReal for \
     fmi3SetFloat64/fmi3GetFloat64, Integer for Int32 (a choice's Integer code: an Enumeration, read \
     and written with fmi3GetInt64/fmi3SetInt64), fmi2SetupExperiment + fmi2EnterInitializationMode \
     for fmi3EnterInitializationMode, fmi2DoStep for fmi3DoStep. The independent variable \
     <code>time</code> has value reference 1000000.</p>\n";

fn fmi3_archive(from: &Path, out: &Path, model_description: &str) -> Result<(), String> {
    let file = std::fs::File::open(from)
        .map_err(|e| format!("{}: {e} (package the FMI 2.0 FMUs first)", from.display()))?;
    let mut zip = zip::ZipArchive::new(file).map_err(|e| format!("{}: {e}", from.display()))?;
    let mut entries = Vec::new();
    for i in 0..zip.len() {
        let mut entry = zip
            .by_index(i)
            .map_err(|e| format!("{}: {e}", from.display()))?;
        let name = entry
            .name()
            .map_err(|e| format!("{}: {e}", from.display()))?
            .to_string();
        let mut bytes = Vec::new();
        entry
            .read_to_end(&mut bytes)
            .map_err(|e| format!("{}: {name}: {e}", from.display()))?;
        match name.as_str() {
            "modelDescription.xml" => bytes = model_description.as_bytes().to_vec(),
            "documentation/index.html" => {
                let html = String::from_utf8_lossy(&bytes)
                    .replace("FMI 2.0 Co-Simulation", "FMI 3.0 Co-Simulation");
                bytes = match html.split_once("</h1>\n") {
                    Some((head, rest)) => format!("{head}</h1>\n{DOCUMENTATION_NOTE}{rest}"),
                    None => html,
                }
                .into_bytes();
            }
            _ => {}
        }
        for renamed in renamed(&name)? {
            entries.push((renamed, bytes.clone()));
        }
    }
    controller::write_zip(out, &entries)?;
    let size = std::fs::metadata(out).map(|m| m.len()).unwrap_or(0);
    println!(
        "wrote {} ({size} bytes, from {})",
        out.display(),
        from.display()
    );
    Ok(())
}

/// `package-fmi3 [--from-dir DIR] [--out-dir DIR]`.
pub fn run(args: &[String]) -> Result<(), String> {
    let dir = |flag: &str, default: &str| {
        args.iter()
            .position(|a| a == flag)
            .and_then(|i| args.get(i + 1))
            .map(PathBuf::from)
            .unwrap_or_else(|| root().join(default))
    };
    let from = dir("--from-dir", "target/fmu");
    let out = dir("--out-dir", "target/fmu/fmi3");
    model_descriptions(true)?;
    for (id, xml) in fmus()? {
        fmi3_archive(
            &from.join(format!("{id}.fmu")),
            &out.join(format!("{id}.fmu")),
            &xml,
        )?;
    }
    Ok(())
}
