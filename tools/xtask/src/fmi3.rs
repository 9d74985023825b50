//! The FMI 3.0 twins of both FMUs:
//! - `model-description [--check]` also writes (or checks) `modelDescription/fmi3/<id>/modelDescription.xml`;
//! - `package-fmi3 [--from-dir DIR] [--out-dir DIR]`: `target/fmu/fmi3/HessPlant.fmu` and
//!   `HessController.fmu` from the FMI 2.0 archives in `DIR` (default `target/fmu`), which
//!   must be packaged first. Each binary exports the FMI 2.0 and the FMI 3.0 functions, so the
//!   FMI 3.0 archive carries the **same binaries**, byte for byte, under FMI 3.0's platform
//!   tuples (the universal macOS binary split into its x86_64 and arm64 slices); only the model
//!   description differs (and a note heads the documentation).

use std::io::Read;
use std::path::{Path, PathBuf};

use crate::{controller, root};

/// The FMI 2.0 platform folders and their FMI 3.0 tuples. The macOS binary is universal:
/// each macOS tuple gets its architecture's slice (a thin Mach-O, what `lipo -thin` writes).
const FOLDERS: &[(&str, &str)] = &[("linux64", "x86_64-linux"), ("win64", "x86_64-windows")];
/// `CPU_TYPE_X86_64`, `CPU_TYPE_ARM64` of a universal binary's slices, and their FMI 3.0 tuples.
const DARWIN: &[(u32, &str)] = &[
    (0x0100_0007, "x86_64-darwin"),
    (0x0100_000c, "aarch64-darwin"),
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

/// An FMI 2.0 archive entry as the FMI 3.0 entries: a binary under its tuple (the same bytes;
/// the universal macOS binary as one slice per tuple), anything else as it is.
fn renamed(name: &str, bytes: Vec<u8>) -> Result<Vec<(String, Vec<u8>)>, String> {
    let Some(rest) = name.strip_prefix("binaries/") else {
        return Ok(vec![(name.to_string(), bytes)]);
    };
    let (folder, file) = rest
        .split_once('/')
        .ok_or_else(|| format!("unexpected entry {name}"))?;
    if folder == "darwin64" {
        return thin_slices(&bytes, name)?
            .into_iter()
            .map(|(tuple, slice)| Ok((format!("binaries/{tuple}/{file}"), slice)))
            .collect();
    }
    let (_, tuple) = FOLDERS
        .iter()
        .find(|(f, _)| *f == folder)
        .ok_or_else(|| format!("unknown platform folder in {name}"))?;
    Ok(vec![(format!("binaries/{tuple}/{file}"), bytes)])
}

/// The slices of a universal Mach-O (big-endian `fat_header`, 20-byte `fat_arch` records) for
/// the tuples of [`DARWIN`]; each must be there.
fn thin_slices(data: &[u8], name: &str) -> Result<Vec<(&'static str, Vec<u8>)>, String> {
    let be32 = |at: usize| {
        data.get(at..at + 4)
            .map(|b| u32::from_be_bytes(b.try_into().expect("4 bytes")))
            .ok_or_else(|| format!("{name}: truncated Mach-O header"))
    };
    if be32(0)? != 0xcafe_babe {
        return Err(format!("{name}: not a universal Mach-O binary"));
    }
    let mut slices = Vec::new();
    for k in 0..be32(4)? as usize {
        let at = 8 + 20 * k;
        let (cpu, offset, size) = (be32(at)?, be32(at + 8)? as usize, be32(at + 12)? as usize);
        if let Some((_, tuple)) = DARWIN.iter().find(|(c, _)| *c == cpu) {
            let slice = data
                .get(offset..offset + size)
                .ok_or_else(|| format!("{name}: slice {k} runs past the end"))?;
            slices.push((*tuple, slice.to_vec()));
        }
    }
    if slices.len() != DARWIN.len() {
        return Err(format!(
            "{name}: not exactly one x86_64 and one arm64 slice"
        ));
    }
    Ok(slices)
}

const DOCUMENTATION_NOTE: &str = "<p><b>FMI 3.0.</b> This is the FMI 3.0 Co-Simulation archive of \
     the FMU; its binaries are those of the FMI 2.0 archive (the universal macOS binary as its two \
     slices), which export both standards' functions. \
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
        entries.extend(renamed(&name, bytes)?);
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
