//! `cargo xtask <task>`:
//! - `model-description [--check]`: write `modelDescription/modelDescription.xml` from the
//!   plant's variable table (or fail if the committed file differs);
//! - `package-fmu [--out PATH]`: build the plant cdylib in release and write `HessPlant.fmu`
//!   (default `target/fmu/HessPlant.fmu`) with the model description, the binary and a short
//!   HTML documentation of the variables.
//! - the controller FMU and the system: see `controller.rs` (`package-controller-fmu`,
//!   `package-ssp`; `model-description` covers both FMUs).

mod controller;
mod ssp;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

use hess_plant::fmi::model_description::{MODEL_IDENTIFIER, model_description_xml};
use hess_plant::fmi::variables::{Access, VARIABLES};
use hess_plant::physics::PlantParams;

pub(crate) fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .expect("workspace root")
}

fn model_description(check: bool) -> Result<(), String> {
    let path = root().join("modelDescription/modelDescription.xml");
    let fresh = model_description_xml();
    if check {
        let committed =
            std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        if committed != fresh {
            return Err(format!(
                "{} is stale: run `cargo xtask model-description`",
                path.display()
            ));
        }
        println!("{} is up to date", path.display());
    } else {
        std::fs::write(&path, fresh).map_err(|e| format!("{}: {e}", path.display()))?;
        println!("wrote {}", path.display());
    }
    Ok(())
}

fn documentation_html() -> String {
    let defaults = PlantParams::default();
    let mut rows = String::new();
    for v in VARIABLES {
        let (causality, start, range) = match v.access {
            Access::RealInput(_) => ("input", "0".to_string(), String::new()),
            Access::RealOutput { .. } => ("output", String::new(), String::new()),
            Access::RealParameter { get, min, max, .. } => (
                "parameter",
                format!("{:?}", get(&defaults)),
                if min.is_finite() {
                    format!("[{min:?}, {max:?}]")
                } else {
                    "finite".into()
                },
            ),
            Access::IntegerParameter { get, .. } => {
                ("parameter", get(&defaults).to_string(), "any".into())
            }
        };
        rows.push_str(&format!(
            "<tr><td><code>{}</code></td><td>{}</td><td>{causality}</td><td>{}</td><td>{start}</td><td>{range}</td><td>{}</td></tr>\n",
            v.name, v.vr, v.unit, v.description
        ));
    }
    format!(
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>HessPlant</title></head><body>\n\
         <h1>HessPlant: battery/supercapacitor HESS plant (FMI 2.0 Co-Simulation)</h1>\n\
         <p>First-order battery pack ECM with the nonlinear OCV of the paper's eq. 3 (with the sign of the\n\
         ln z term corrected: 3.21 / 3.69 / 4.19 V at 5 / 50 / 99 %), a monitored 18650 cell driven by\n\
         <code>cell_current_scale &times; i_b</code> whose voltage is measured with seeded Gaussian noise\n\
         (drawn once per fmi2DoStep), a supercapacitor RC model, and energy meters. Every step is\n\
         integrated exactly with the inputs held over the step. Positive currents discharge. A step that\n\
         would take a state of charge out of range returns fmi2Discard and changes nothing. A parameter\n\
         outside its declared range (the min/max of modelDescription.xml, the range column below) is refused\n\
         by fmi2SetReal with fmi2Error and a log line naming it.</p>\n\
         <p><b>Sensor noise timing.</b> The noise of <code>v_cell</code> is drawn once when the instance is\n\
         initialised (so the t = start sample already carries noise) and once per fmi2DoStep: N steps give\n\
         N + 1 draws, and the k-th draw depends only on the seed, not on the step size.</p>\n\
         <p><b>Drift and fade.</b> With <code>resistance_growth_per_hour</code> or\n\
         <code>capacity_fade_per_hour</code> non-zero, the drifted parameters are evaluated at each step's\n\
         start and held over the step, so results depend on the communication step size. Measured over one\n\
         hour at 20 A with 0.5 /h growth and 0.2 /h fade (extreme rates), against h = 0.01 s: at h = 1 s the\n\
         cell SoC differs by 2.2e-5 and the losses by 0.006 %; at h = 60 s by 1.3e-3 and 0.33 %. The\n\
         difference is proportional to h and to the rates; without drift every step is exact for any h.</p>\n\
         <table border=\"1\" cellspacing=\"0\" cellpadding=\"3\">\n\
         <tr><th>name</th><th>value reference</th><th>causality</th><th>unit</th><th>start</th><th>range</th><th>description</th></tr>\n\
         {rows}</table>\n</body></html>\n"
    )
}

fn package_fmu(out: &Path) -> Result<(), String> {
    model_description(true)?;
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let status = Command::new(cargo)
        .args(["build", "--release", "-p", "fmu-plant", "--lib"])
        .current_dir(root())
        .status()
        .map_err(|e| format!("cannot run cargo: {e}"))?;
    if !status.success() {
        return Err("cargo build of fmu-plant failed".into());
    }
    let target = std::env::var("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|_| root().join("target"));
    let so = target.join("release/libhess_plant.so");
    let binary = std::fs::read(&so).map_err(|e| format!("{}: {e}", so.display()))?;
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    let file = std::fs::File::create(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let mut zip = zip::ZipWriter::new(file);
    let options = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        .last_modified_time(zip::DateTime::default());
    let entries: [(String, Vec<u8>); 3] = [
        (
            "modelDescription.xml".into(),
            model_description_xml().into_bytes(),
        ),
        (format!("binaries/linux64/{MODEL_IDENTIFIER}.so"), binary),
        (
            "documentation/index.html".into(),
            documentation_html().into_bytes(),
        ),
    ];
    for (name, bytes) in entries {
        zip.start_file(name.as_str(), options)
            .map_err(|e| format!("zip {name}: {e}"))?;
        zip.write_all(&bytes)
            .map_err(|e| format!("zip {name}: {e}"))?;
    }
    zip.finish().map_err(|e| format!("zip: {e}"))?;
    println!("wrote {}", out.display());
    Ok(())
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("model-description") => {
            let check = args.iter().any(|a| a == "--check");
            model_description(check).and_then(|()| controller::model_description(check))
        }
        Some(task @ ("package-controller-fmu" | "package-ssp")) => controller::run(task, &args),
        Some("package-fmu") => {
            let out = args
                .iter()
                .position(|a| a == "--out")
                .and_then(|i| args.get(i + 1))
                .map(PathBuf::from)
                .unwrap_or_else(|| root().join("target/fmu/HessPlant.fmu"));
            package_fmu(&out)
        }
        _ => {
            Err("usage: cargo xtask model-description [--check] | package-fmu [--out PATH] | package-controller-fmu [--out PATH] | package-ssp [--out PATH]".into())
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("xtask: {e}");
            ExitCode::FAILURE
        }
    }
}
