//! `cargo xtask <task>`:
//! - `model-description [--check]`: write each FMU's committed `modelDescription.xml` from its
//!   variable table (or fail if a committed file differs);
//! - `package-fmu [--native] [--platforms LIST] [--out-dir DIR | --out PATH]`: build every FMU
//!   crate of [`FMUS`] in release and write `<modelIdentifier>.fmu` (default in `target/fmu/`)
//!   with the model description, one stripped binary per platform folder and a short HTML
//!   documentation. The platforms (`platforms.rs`) are `linux64,win64,darwin64` unless `LIST`
//!   names fewer. The linux64 binary is the portable build (`cargo zigbuild`, glibc
//!   [`GLIBC_BASELINE`] baseline); its debug info is split off to `<modelIdentifier>.so.debug`
//!   beside the FMU. `--native` packages the host-glibc build as linux64 instead, and only
//!   linux64 unless `--platforms` says more (for developers; such an FMU may not load on older
//!   distributions).
//! - the controller FMU: see `controller.rs` (`package-controller-fmu`; `model-description`
//!   covers both FMUs); the system of both: `ssp.rs` (`package-ssp`).
//! - the FMI 3.0 twins of both FMUs: see `fmi3.rs` (`package-fmi3`, after the FMI 2.0 ones).
//! - `windows-importer`: a Windows build of `hess` (`hess.exe`, see `platforms.rs`), which the
//!   tests run under Wine against the win64 binaries.

mod controller;
mod fmi3;
mod platforms;
mod ssp;

use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};
use std::time::Instant;

use hess_plant::fmi::model_description::{MODEL_IDENTIFIER, model_description_xml};
use hess_plant::fmi::variables::{Access, VARIABLES};
use hess_plant::physics::PlantParams;
use platforms::Platform;

/// The oldest glibc the packaged binaries must load on (RHEL/CentOS 7); zig links against the
/// symbol versions of that release, so the binary needs nothing newer.
const GLIBC_BASELINE: &str = "2.17";
/// The target of the FMU's `binaries/linux64` (the others: `platforms.rs`).
const TARGET: &str = "x86_64-unknown-linux-gnu";

/// One FMU crate of the workspace. A further FMU (the planned controller) is one more entry.
struct FmuCrate {
    /// Cargo package with the `cdylib`.
    package: &'static str,
    /// The cdylib's crate name: cargo writes `lib<lib_name>.so`.
    lib_name: &'static str,
    /// `modelIdentifier`: names the FMU, its binary and its debug file.
    model_identifier: &'static str,
    /// The committed copy of the model description, relative to the workspace root.
    committed_model_description: &'static str,
    model_description: fn() -> String,
    /// `documentation/index.html`, given what the binary needs to run.
    documentation: fn(&str) -> String,
}

const FMUS: &[FmuCrate] = &[FmuCrate {
    package: "fmu-plant",
    lib_name: "hess_plant",
    model_identifier: MODEL_IDENTIFIER,
    committed_model_description: "modelDescription/modelDescription.xml",
    model_description: model_description_xml,
    documentation: plant_documentation_html,
}];

#[derive(Clone, Copy, PartialEq)]
pub(crate) enum Build {
    /// `cargo zigbuild` against the glibc baseline: what users get.
    Portable,
    /// `cargo build`: linked against the build machine's glibc.
    Native,
}

pub(crate) fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .expect("workspace root")
}

pub(crate) fn target_dir() -> PathBuf {
    std::env::var("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|_| root().join("target"))
}

fn model_description(check: bool) -> Result<(), String> {
    for fmu in FMUS {
        let path = root().join(fmu.committed_model_description);
        write_or_check(&path, &(fmu.model_description)(), check)?;
    }
    Ok(())
}

/// Write a committed, generated file, or (`check`) fail if the committed one differs.
pub(crate) fn write_or_check(path: &Path, fresh: &str, check: bool) -> Result<(), String> {
    if check {
        let committed =
            std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
        if committed != fresh {
            return Err(format!(
                "{} is stale: run `cargo xtask model-description`",
                path.display()
            ));
        }
        println!("{} is up to date", path.display());
    } else {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        }
        std::fs::write(path, fresh).map_err(|e| format!("{}: {e}", path.display()))?;
        println!("wrote {}", path.display());
    }
    Ok(())
}

/// What the binaries need, for the documentation.
pub(crate) fn platform_html(build: Build, platforms: &[Platform]) -> String {
    let needs = match build {
        Build::Portable => format!(
            "Linux x86_64 with glibc {GLIBC_BASELINE} or newer (RHEL/CentOS 7 and every later \
             distribution); the binary needs no glibc symbol version above {GLIBC_BASELINE} and only \
             base-system libraries (libc, libm, libdl, libpthread, the dynamic loader; at most also \
             librt and libgcc_s)"
        ),
        Build::Native => "Linux x86_64 with at least the glibc of the machine it was built on \
             (a developer build, <code>cargo xtask package-fmu --native</code>)"
            .to_string(),
    };
    let mut items = String::new();
    for p in platforms {
        let text = match p {
            Platform::Linux64 => format!("<code>linux64</code>: {needs}"),
            _ => p.requirement_html().to_string(),
        };
        items.push_str(&format!("<li>{text}.</li>\n"));
    }
    format!("<h2>Platforms</h2>\n<p>This FMU contains binaries for:</p>\n<ul>\n{items}</ul>\n")
}

fn plant_documentation_html(platform: &str) -> String {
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
         {platform}\
         <h2>Variables</h2>\n\
         <table border=\"1\" cellspacing=\"0\" cellpadding=\"3\">\n\
         <tr><th>name</th><th>value reference</th><th>causality</th><th>unit</th><th>start</th><th>range</th><th>description</th></tr>\n\
         {rows}</table>\n</body></html>\n"
    )
}

/// Runs `cmd`, failing with `what` if it cannot start or exits non-zero.
pub(crate) fn run(cmd: &mut Command, what: &str) -> Result<(), String> {
    let status = cmd
        .status()
        .map_err(|e| format!("{what}: cannot run {:?}: {e}", cmd.get_program()))?;
    if status.success() {
        Ok(())
    } else {
        Err(format!("{what} failed ({status})"))
    }
}

/// The zig that cargo-zigbuild should use: `CARGO_ZIGBUILD_ZIG_PATH` if set, else the one of the
/// `ziglang` package pinned in tools/requirements.txt (in `.venv`). A zig found elsewhere on
/// PATH is not used, so that every machine links with the same pinned version.
fn zig() -> Result<PathBuf, String> {
    let setup = "run tools/setup.sh (it installs the pinned `ziglang` into .venv)";
    let zig = match std::env::var_os("CARGO_ZIGBUILD_ZIG_PATH") {
        Some(p) => PathBuf::from(p),
        None => {
            let python = root().join(".venv/bin/python");
            let out = Command::new(&python)
                .args([
                    "-c",
                    "import os, ziglang; print(os.path.join(os.path.dirname(ziglang.__file__), 'zig'))",
                ])
                .output()
                .map_err(|e| format!("zig not found ({}: {e}): {setup}", python.display()))?;
            if !out.status.success() {
                return Err(format!(
                    "zig not found (no `ziglang` in {}): {setup}",
                    python.display()
                ));
            }
            PathBuf::from(String::from_utf8_lossy(&out.stdout).trim())
        }
    };
    let version = Command::new(&zig)
        .arg("version")
        .output()
        .ok()
        .filter(|o| o.status.success())
        .ok_or_else(|| format!("{} does not run: {setup}", zig.display()))?;
    println!(
        "package-fmu: zig {} ({})",
        String::from_utf8_lossy(&version.stdout).trim(),
        zig.display()
    );
    Ok(zig)
}

/// `cargo-zigbuild`, where `cargo zigbuild` finds it: in `$CARGO_HOME/bin`, else on PATH.
fn cargo_zigbuild() -> Result<PathBuf, String> {
    let cargo_home = std::env::var_os("CARGO_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cargo")));
    let candidates = cargo_home
        .map(|h| h.join("bin/cargo-zigbuild"))
        .into_iter()
        .chain([PathBuf::from("cargo-zigbuild")]);
    for exe in candidates {
        if let Ok(out) = Command::new(&exe).arg("--version").output()
            && out.status.success()
        {
            println!(
                "package-fmu: {}",
                String::from_utf8_lossy(&out.stdout).trim()
            );
            return Ok(exe);
        }
    }
    Err(
        "cargo-zigbuild is not installed: run tools/setup.sh (it installs the pinned version \
         with `cargo install`)"
            .into(),
    )
}

/// Builds the cdylibs of every FMU crate and returns the directory cargo wrote them to.
fn build(cargo: &str, build: Build) -> Result<PathBuf, String> {
    let mut cmd = match build {
        Build::Native => {
            let mut cmd = Command::new(cargo);
            cmd.args(["build", "--release", "--lib"]);
            cmd
        }
        Build::Portable => {
            let zig = zig()?;
            // Run as cargo runs a subcommand, with this cargo.
            let mut cmd = Command::new(cargo_zigbuild()?);
            // The suffix selects the glibc whose symbol versions zig links against.
            let target = format!("{TARGET}.{GLIBC_BASELINE}");
            cmd.args(["zigbuild", "--release", "--lib", "--target", &target])
                .env("CARGO", cargo)
                .env("CARGO_ZIGBUILD_ZIG_PATH", zig);
            cmd
        }
    };
    cmd.current_dir(root());
    for fmu in FMUS {
        cmd.args(["-p", fmu.package]);
    }
    run(&mut cmd, "cargo build of the FMU crates")?;
    Ok(match build {
        Build::Native => target_dir().join("release"),
        // cargo-zigbuild drops the glibc suffix from the output folder.
        Build::Portable => target_dir().join(TARGET).join("release"),
    })
}

/// The stripped binary of one cdylib crate for a platform other than linux64 (`platforms.rs`),
/// as the FMU entry `binaries/<folder>/<model_identifier>.<ext>`.
pub(crate) fn cross_binary(
    platform: Platform,
    package: &str,
    lib_name: &str,
    model_identifier: &str,
) -> Result<(String, Vec<u8>), String> {
    let started = Instant::now();
    let bytes = match platform {
        Platform::Linux64 => unreachable!("linux64 is built by `build` / `portable_binary`"),
        Platform::Win64 => platforms::win64_binary(package, lib_name)?,
        Platform::Darwin64 => platforms::darwin64_binary(
            package,
            lib_name,
            model_identifier,
            &cargo_zigbuild()?,
            &zig()?,
        )?,
    };
    println!(
        "package-fmu: {package} for {}: {} bytes, stripped ({:.1} s)",
        platform.folder(),
        bytes.len(),
        started.elapsed().as_secs_f64()
    );
    Ok((
        format!(
            "binaries/{}/{model_identifier}.{}",
            platform.folder(),
            platform.extension()
        ),
        bytes,
    ))
}

/// The portable (glibc baseline), stripped binary of one cdylib crate outside [`FMUS`] (the
/// controller FMU), its debug info split off to `debug`.
pub(crate) fn portable_binary(
    package: &str,
    lib_name: &str,
    debug: &Path,
) -> Result<Vec<u8>, String> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let target = format!("{TARGET}.{GLIBC_BASELINE}");
    run(
        Command::new(cargo_zigbuild()?)
            .args([
                "zigbuild",
                "--release",
                "--lib",
                "--target",
                &target,
                "-p",
                package,
            ])
            .env("CARGO", &cargo)
            .env("CARGO_ZIGBUILD_ZIG_PATH", zig()?)
            .current_dir(root()),
        &format!("cargo zigbuild of {package}"),
    )?;
    let built = target_dir()
        .join(TARGET)
        .join("release")
        .join(format!("lib{lib_name}.so"));
    if let Some(dir) = debug.parent() {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    strip(&built, debug, &debug.with_extension("stripped"))
}

/// Splits the debug info of `built` off to `debug` and returns the stripped binary, which names
/// the debug file in a `.gnu_debuglink` section so that gdb finds it when it sits beside the .so.
fn strip(built: &Path, debug: &Path, scratch: &Path) -> Result<Vec<u8>, String> {
    let need = "objcopy (binutils; tools/setup.sh installs it)";
    run(
        Command::new("objcopy")
            .arg("--only-keep-debug")
            .arg(built)
            .arg(debug),
        need,
    )?;
    // --strip-all keeps .dynsym: the FMI functions stay exported.
    run(
        Command::new("objcopy")
            .arg("--strip-all")
            .arg(format!("--add-gnu-debuglink={}", debug.display()))
            .arg(built)
            .arg(scratch),
        need,
    )?;
    let bytes = std::fs::read(scratch).map_err(|e| format!("{}: {e}", scratch.display()))?;
    let _ = std::fs::remove_file(scratch);
    Ok(bytes)
}

/// Packages every FMU of [`FMUS`]: into `out_dir`, or to `out` (only with a single FMU).
/// The plant FMU, portable, at `out` (for the SSP package).
pub(crate) fn package_plant_fmu(out: &Path) -> Result<(), String> {
    let dir = out.parent().unwrap_or(Path::new("."));
    package_fmus(Build::Portable, platforms::ALL, dir, Some(out))
}

fn package_fmus(
    build_kind: Build,
    platforms: &[Platform],
    out_dir: &Path,
    out: Option<&Path>,
) -> Result<(), String> {
    if out.is_some() && FMUS.len() != 1 {
        return Err("--out names one FMU, but several are packaged: use --out-dir".into());
    }
    let started = Instant::now();
    model_description(true)?;
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let built_dir = if platforms.contains(&Platform::Linux64) {
        Some(build(&cargo, build_kind)?)
    } else {
        None
    };
    for fmu in FMUS {
        let path = out
            .map(Path::to_path_buf)
            .unwrap_or_else(|| out_dir.join(format!("{}.fmu", fmu.model_identifier)));
        let dir = path.parent().unwrap_or(Path::new("."));
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let mut entries = vec![(
            "modelDescription.xml".to_string(),
            (fmu.model_description)().into_bytes(),
        )];
        let mut linux = String::new();
        if let Some(built_dir) = &built_dir {
            let built = built_dir.join(format!("lib{}.so", fmu.lib_name));
            if !built.is_file() {
                return Err(format!("{} was not built", built.display()));
            }
            let debug = dir.join(format!("{}.so.debug", fmu.model_identifier));
            let scratch = dir.join(format!(".{}.so.stripped", fmu.model_identifier));
            let binary = strip(&built, &debug, &scratch)?;
            let kind = match build_kind {
                Build::Portable => format!("portable, glibc {GLIBC_BASELINE} baseline"),
                Build::Native => "native: host glibc".into(),
            };
            linux = format!(
                "; linux64 {} bytes, stripped, {kind}, debug info in {}",
                binary.len(),
                debug.display()
            );
            entries.push((
                format!("binaries/linux64/{}.so", fmu.model_identifier),
                binary,
            ));
        }
        for &p in platforms.iter().filter(|&&p| p != Platform::Linux64) {
            entries.push(cross_binary(
                p,
                fmu.package,
                fmu.lib_name,
                fmu.model_identifier,
            )?);
        }
        entries.push((
            "documentation/index.html".into(),
            (fmu.documentation)(&platform_html(build_kind, platforms)).into_bytes(),
        ));
        controller::write_zip(&path, &entries)?;
        let size = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
        let folders: Vec<_> = platforms.iter().map(|p| p.folder()).collect();
        println!(
            "wrote {} ({size} bytes; {}{linux})",
            path.display(),
            folders.join(", ")
        );
    }
    println!(
        "package-fmu: done in {:.1} s",
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

/// The path of `--out PATH`, else `default` under the workspace root.
pub(crate) fn out_arg(args: &[String], default: &str) -> PathBuf {
    args.iter()
        .position(|a| a == "--out")
        .and_then(|i| args.get(i + 1))
        .map(PathBuf::from)
        .unwrap_or_else(|| root().join(default))
}

/// The platforms of `--platforms LIST`, else `default`.
pub(crate) fn platforms_arg(
    args: &[String],
    default: &[Platform],
) -> Result<Vec<Platform>, String> {
    match args.iter().position(|a| a == "--platforms") {
        Some(i) => Platform::parse_list(
            args.get(i + 1)
                .ok_or("--platforms needs a list (linux64,win64,darwin64)")?,
        ),
        None => Ok(default.to_vec()),
    }
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let value = |flag: &str| {
        args.iter()
            .position(|a| a == flag)
            .and_then(|i| args.get(i + 1))
            .map(PathBuf::from)
    };
    let usage = "usage: cargo xtask model-description [--check] | \
                 package-fmu [--native] [--platforms LIST] [--out-dir DIR | --out PATH] | \
                 package-controller-fmu [--platforms LIST] [--out PATH] | \
                 package-ssp [--out PATH] | package-fmi3 [--from-dir DIR] [--out-dir DIR] | \
                 windows-importer \
                 (LIST: comma-separated of linux64, win64, darwin64; default all)";
    let result = match args.first().map(String::as_str) {
        Some("model-description") => {
            let check = args.iter().any(|a| a == "--check");
            model_description(check)
                .and_then(|()| controller::model_description(check))
                .and_then(|()| fmi3::model_descriptions(check))
        }
        Some("package-controller-fmu") => controller::run(&args),
        Some("package-fmi3") => fmi3::run(&args),
        Some("package-ssp") => ssp::package_ssp(&out_arg(&args, "target/fmu/HessSystem.ssp")),
        Some("windows-importer") => platforms::windows_importer().map(|exe| {
            println!("built {}", exe.display());
        }),
        Some("package-fmu") => {
            // Every argument is a known flag or the value after --out-dir / --out / --platforms.
            let with_value = ["--out-dir", "--out", "--platforms"];
            let unknown = (1..args.len()).find(|&j| {
                !(args[j] == "--native"
                    || with_value.contains(&args[j].as_str())
                    || with_value.contains(&args[j - 1].as_str()))
            });
            if let Some(j) = unknown {
                Err(format!("unknown argument {}; {usage}", args[j]))
            } else {
                let build = if args.iter().any(|a| a == "--native") {
                    Build::Native
                } else {
                    Build::Portable
                };
                let default = match build {
                    Build::Portable => platforms::ALL,
                    Build::Native => &[Platform::Linux64],
                };
                let out_dir = value("--out-dir").unwrap_or_else(|| root().join("target/fmu"));
                platforms_arg(&args, default).and_then(|platforms| {
                    package_fmus(build, &platforms, &out_dir, value("--out").as_deref())
                })
            }
        }
        _ => Err(usage.into()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("xtask: {e}");
            ExitCode::FAILURE
        }
    }
}
