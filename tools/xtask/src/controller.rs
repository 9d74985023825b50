//! Tasks of the controller FMU and the system (kept apart from the plant's tasks in `main.rs`):
//! - `model-description [--check]` also writes (or checks)
//!   `modelDescription/HessController/modelDescription.xml` from the controller's variable table;
//! - `package-controller-fmu [--platforms LIST] [--out PATH]`: `target/fmu/HessController.fmu`,
//!   with a binary per platform folder as the plant's (`platforms.rs`);
//! - `package-ssp [--out PATH]`: `target/fmu/HessSystem.ssp` (both FMUs under `resources/`,
//!   `SystemStructure.ssd` generated from both variable tables; see `ssp.rs`).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

const MODEL_IDENTIFIER: &str = "HessController";
const PACKAGE: &str = "fmu-controller";
const LIB_NAME: &str = "hess_controller";

/// Output of `hess-controller-describe <what>` (built from the controller's variable table).
pub fn describe(what: &str) -> Result<String, String> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .args([
            "run",
            "--release",
            "--quiet",
            "-p",
            "fmu-controller",
            "--bin",
            "hess-controller-describe",
            "--",
            what,
        ])
        .current_dir(root())
        .output()
        .map_err(|e| format!("cannot run cargo: {e}"))?;
    if !out.status.success() {
        return Err(format!(
            "hess-controller-describe {what} failed: {}",
            String::from_utf8_lossy(&out.stderr)
        ));
    }
    String::from_utf8(out.stdout).map_err(|e| format!("hess-controller-describe {what}: {e}"))
}

use crate::platforms::{self, Platform};
use crate::root;

fn committed_path() -> PathBuf {
    root().join("modelDescription/HessController/modelDescription.xml")
}

pub fn model_description(check: bool) -> Result<(), String> {
    crate::write_or_check(&committed_path(), &describe("model-description")?, check)
}

pub fn write_zip(out: &Path, entries: &[(String, Vec<u8>)]) -> Result<(), String> {
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    let file = std::fs::File::create(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let mut zip = zip::ZipWriter::new(file);
    let options = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        .last_modified_time(zip::DateTime::default());
    for (name, bytes) in entries {
        zip.start_file(name.as_str(), options)
            .map_err(|e| format!("zip {name}: {e}"))?;
        zip.write_all(bytes)
            .map_err(|e| format!("zip {name}: {e}"))?;
    }
    zip.finish().map_err(|e| format!("zip: {e}"))?;
    Ok(())
}

pub fn package_controller_fmu(out: &Path, platforms: &[Platform]) -> Result<(), String> {
    model_description(true)?;
    let mut entries = vec![(
        "modelDescription.xml".to_string(),
        describe("model-description")?.into_bytes(),
    )];
    if platforms.contains(&Platform::Linux64) {
        // The portable, stripped build, as the plant's (debug info beside the FMU).
        let debug = out.with_file_name(format!("{MODEL_IDENTIFIER}.so.debug"));
        let binary = crate::portable_binary(PACKAGE, LIB_NAME, &debug)?;
        entries.push((format!("binaries/linux64/{MODEL_IDENTIFIER}.so"), binary));
    }
    for &p in platforms.iter().filter(|&&p| p != Platform::Linux64) {
        entries.push(crate::cross_binary(p, PACKAGE, LIB_NAME, MODEL_IDENTIFIER)?);
    }
    entries.push((
        "documentation/index.html".into(),
        describe("documentation")?.into_bytes(),
    ));
    write_zip(out, &entries)?;
    let size = std::fs::metadata(out).map(|m| m.len()).unwrap_or(0);
    println!("wrote {} ({size} bytes)", out.display());
    Ok(())
}

/// `package-controller-fmu [--platforms LIST] [--out PATH]`.
pub fn run(args: &[String]) -> Result<(), String> {
    package_controller_fmu(
        &crate::out_arg(args, "target/fmu/HessController.fmu"),
        &crate::platforms_arg(args, platforms::ALL)?,
    )
}
