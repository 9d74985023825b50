//! The FMU binaries per FMI 2.0 platform folder. The model crates know nothing of platforms:
//! each folder is one more build of the same cdylib here.
//!
//! | folder | target | built with | linked by |
//! | --- | --- | --- | --- |
//! | `linux64` | `x86_64-unknown-linux-gnu` (glibc 2.17) | rustup's cargo, `cargo zigbuild` | zig |
//! | `win64` | `x86_64-win7-windows-gnu` | Debian's cargo and rustc, std built from source | mingw-w64 gcc |
//! | `darwin64` | `x86_64-apple-darwin` + `aarch64-apple-darwin` | Debian's cargo and rustc, std built from source, `cargo zigbuild` | zig, then `llvm-lipo` |
//!
//! rustup here has the Linux standard library only and no other can be fetched, so the Windows
//! and macOS standard libraries are built from the sources of Debian's `rust-web-src` (`-Z
//! build-std`, allowed on a stable compiler by `RUSTC_BOOTSTRAP=1`) with Debian's `rustc-web`
//! and `cargo-web` (the std sources must match the compiler). Those builds go to
//! `target/platforms/`, apart from rustup's, and stay cached there. The `win7` target's std
//! runs on Windows 7 and later; `x86_64-pc-windows-gnu`'s needs `bcryptprimitives.dll`
//! (Windows 10), which Wine 8.0 lacks. The cross binaries carry no debug info (the profile's
//! `debug = 1` is turned off for them) and are stripped (mingw-w64's strip, `llvm-strip`).

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::{root, run, target_dir};

/// An FMI 2.0 platform folder under `binaries/`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Platform {
    Linux64,
    Win64,
    Darwin64,
}

/// Every platform, in the order the FMUs list them.
pub(crate) const ALL: &[Platform] = &[Platform::Linux64, Platform::Win64, Platform::Darwin64];

/// The Windows target: its std needs Windows 7 or later (and runs under Wine 8.0).
pub(crate) const WIN_TARGET: &str = "x86_64-win7-windows-gnu";
/// The two macOS targets of the universal binary.
const DARWIN_TARGETS: &[&str] = &["x86_64-apple-darwin", "aarch64-apple-darwin"];
/// Debian's `cargo-web` and `rustc-web` (1.9x, with the std sources of `rust-web-src`).
const DEBIAN_CARGO: &str = "/usr/bin/cargo";
const DEBIAN_RUSTC: &str = "/usr/bin/rustc";
const MINGW_GCC: &str = "x86_64-w64-mingw32-gcc";
const MINGW_STRIP: &str = "x86_64-w64-mingw32-strip";
const SETUP: &str = "run tools/setup.sh --packaging";

impl Platform {
    pub(crate) fn folder(self) -> &'static str {
        match self {
            Platform::Linux64 => "linux64",
            Platform::Win64 => "win64",
            Platform::Darwin64 => "darwin64",
        }
    }

    pub(crate) fn extension(self) -> &'static str {
        match self {
            Platform::Linux64 => "so",
            Platform::Win64 => "dll",
            Platform::Darwin64 => "dylib",
        }
    }

    /// `linux64,win64,darwin64` → the platforms, in that order.
    pub(crate) fn parse_list(text: &str) -> Result<Vec<Platform>, String> {
        let mut out = Vec::new();
        for name in text.split(',').filter(|s| !s.is_empty()) {
            let p = ALL
                .iter()
                .copied()
                .find(|p| p.folder() == name)
                .ok_or_else(|| format!("unknown platform {name:?} (linux64, win64 or darwin64)"))?;
            if !out.contains(&p) {
                out.push(p);
            }
        }
        if out.is_empty() {
            return Err("--platforms names no platform".into());
        }
        Ok(out)
    }

    /// What the binary needs, for the FMU's documentation.
    pub(crate) fn requirement_html(self) -> &'static str {
        match self {
            Platform::Linux64 => "",
            Platform::Win64 => {
                "<code>win64</code>: Windows 7 or later, x86_64 (also Wine 8.0); it imports only \
                 system DLLs (KERNEL32, ADVAPI32, ntdll, msvcrt, USERENV, WS2_32 and the like)"
            }
            Platform::Darwin64 => {
                "<code>darwin64</code>: one universal binary for macOS 11 (Big Sur) or later on \
                 Intel (x86_64) and Apple silicon (arm64), ad-hoc signed; it links only libSystem"
            }
        }
    }
}

/// The folder of the cross builds (Debian's compiler), apart from rustup's artifacts.
pub(crate) fn cross_target_dir() -> PathBuf {
    target_dir().join("platforms")
}

/// Debian's cargo and rustc, checked to be there with the std sources.
fn debian_toolchain() -> Result<(), String> {
    for tool in [DEBIAN_CARGO, DEBIAN_RUSTC] {
        let out = Command::new(tool)
            .arg("--version")
            .output()
            .map_err(|e| format!("{tool} is missing ({e}): {SETUP} (apt: cargo-web, rustc-web)"))?;
        let version = String::from_utf8_lossy(&out.stdout);
        if !out.status.success() {
            return Err(format!("{tool} --version failed: {SETUP}"));
        }
        println!("package-fmu: {}", version.trim());
    }
    let sysroot = Command::new(DEBIAN_RUSTC)
        .args(["--print", "sysroot"])
        .output()
        .map_err(|e| format!("{DEBIAN_RUSTC}: {e}"))?;
    let sysroot = PathBuf::from(String::from_utf8_lossy(&sysroot.stdout).trim());
    let library = sysroot.join("lib/rustlib/src/rust/library");
    if !library.join("std/Cargo.toml").is_file() {
        return Err(format!(
            "{} is missing (the std sources to build the Windows and macOS std from): {SETUP} \
             (apt: rust-web-src)",
            library.display()
        ));
    }
    Ok(())
}

/// `PROGRAM SUBCOMMAND --release` (cargo's `build` or cargo-zigbuild's `zigbuild`) with
/// Debian's cargo and rustc, std built from source, into [`cross_target_dir`].
fn debian_cargo(program: &Path, subcommand: &str) -> Command {
    let mut cmd = Command::new(program);
    cmd.args([
        subcommand,
        "--release",
        "--locked",
        "-Zbuild-std=std,panic_abort",
    ])
    .env("CARGO", DEBIAN_CARGO)
    .env("RUSTC", DEBIAN_RUSTC)
    .env("RUSTC_BOOTSTRAP", "1")
    .env("CARGO_TARGET_DIR", cross_target_dir())
    // No debug info in the cross binaries (halves their build; there is no split-off file).
    .env("CARGO_PROFILE_RELEASE_DEBUG", "0")
    // rustup's toolchain choice means nothing to Debian's cargo.
    .env_remove("RUSTUP_TOOLCHAIN")
    .current_dir(root());
    cmd
}

/// An LLVM tool (`llvm-strip`, `llvm-lipo`): on PATH, else the newest `/usr/lib/llvm-*/bin`.
pub(crate) fn llvm_tool(name: &str) -> Result<PathBuf, String> {
    if Command::new(name).arg("--version").output().is_ok() {
        return Ok(PathBuf::from(name));
    }
    let mut found: Vec<(u32, PathBuf)> = std::fs::read_dir("/usr/lib")
        .map_err(|e| format!("/usr/lib: {e}"))?
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let version = e
                .file_name()
                .to_str()?
                .strip_prefix("llvm-")?
                .parse()
                .ok()?;
            let tool = e.path().join("bin").join(name);
            tool.is_file().then_some((version, tool))
        })
        .collect();
    found.sort();
    found
        .pop()
        .map(|(_, tool)| tool)
        .ok_or_else(|| format!("{name} not found: {SETUP} (apt: llvm)"))
}

/// `llvm-strip` with `flags` of `input` into `output` (Mach-O).
fn llvm_strip(input: &Path, output: &Path, flags: &[&str]) -> Result<(), String> {
    run(
        Command::new(llvm_tool("llvm-strip")?)
            .args(flags)
            .arg(input)
            .arg("-o")
            .arg(output),
        &format!("llvm-strip of {}", input.display()),
    )
}

fn read(path: &Path) -> Result<Vec<u8>, String> {
    std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))
}

/// The stripped `binaries/win64` DLL of one cdylib crate.
pub(crate) fn win64_binary(package: &str, lib_name: &str) -> Result<Vec<u8>, String> {
    debian_toolchain()?;
    Command::new(MINGW_GCC)
        .arg("--version")
        .output()
        .map_err(|e| {
            format!("{MINGW_GCC} is missing ({e}): {SETUP} (apt: gcc-mingw-w64-x86-64)")
        })?;
    let mut cmd = debian_cargo(Path::new(DEBIAN_CARGO), "build");
    cmd.args(["--lib", "-p", package, "--target", WIN_TARGET]);
    windows_env(&mut cmd);
    run(
        &mut cmd,
        &format!("cargo build of {package} for {WIN_TARGET}"),
    )?;
    let built = cross_target_dir()
        .join(WIN_TARGET)
        .join("release")
        .join(format!("{lib_name}.dll"));
    let stripped = built.with_extension("stripped.dll");
    // --strip-all keeps the export table: the FMI functions stay exported. mingw-w64's strip,
    // not llvm-strip 14, which rejects the COMDAT symbols of function sections ("unexpected
    // associative section index").
    run(
        Command::new(MINGW_STRIP)
            .arg("--strip-all")
            .arg(&built)
            .arg("-o")
            .arg(&stripped),
        &format!("{MINGW_STRIP} of {}", built.display()),
    )?;
    let bytes = read(&stripped)?;
    let _ = std::fs::remove_file(&stripped);
    Ok(bytes)
}

/// The linker and the C compiler (the controller's orchestrator compiles its logger bridge) for
/// [`WIN_TARGET`], and function sections: rustc's windows-gnu targets turn them off, so the
/// linker's `--gc-sections` could drop no unused function (the controller's DLL was 10.7 MB, all
/// of the orchestrator's dependencies in it).
pub(crate) fn windows_env(cmd: &mut Command) {
    let upper = WIN_TARGET.to_uppercase().replace('-', "_");
    let lower = WIN_TARGET.replace('-', "_");
    cmd.env(
        format!("CARGO_TARGET_{upper}_RUSTFLAGS"),
        "-Zfunction-sections=yes",
    )
    .env(format!("CARGO_TARGET_{upper}_LINKER"), MINGW_GCC)
    .env(format!("CC_{lower}"), MINGW_GCC)
    .env(format!("AR_{lower}"), "x86_64-w64-mingw32-ar");
}

/// A Windows build of the importer `hess` (`target/platforms/x86_64-win7-windows-gnu/release/
/// hess.exe`), for the tests that run the win64 binaries under Wine.
pub(crate) fn windows_importer() -> Result<PathBuf, String> {
    debian_toolchain()?;
    let mut cmd = debian_cargo(Path::new(DEBIAN_CARGO), "build");
    cmd.args([
        "-p",
        "orchestrator",
        "--bin",
        "hess",
        "--target",
        WIN_TARGET,
    ]);
    windows_env(&mut cmd);
    run(&mut cmd, &format!("cargo build of hess for {WIN_TARGET}"))?;
    Ok(cross_target_dir()
        .join(WIN_TARGET)
        .join("release")
        .join("hess.exe"))
}

/// The oldest macOS the darwin64 binary loads on: Big Sur, the first with Apple silicon (and
/// the oldest zig links for), for both architectures.
pub(crate) const MACOS_BASELINE: &str = "11.0";

/// The stripped `binaries/darwin64` universal binary (x86_64 + arm64) of one cdylib crate.
pub(crate) fn darwin64_binary(
    package: &str,
    lib_name: &str,
    model_identifier: &str,
    zigbuild: &Path,
    zig: &Path,
) -> Result<Vec<u8>, String> {
    debian_toolchain()?;
    let lipo = llvm_tool("llvm-lipo")?;
    let install_name_tool = llvm_tool("llvm-install-name-tool")?;
    let mut cmd = debian_cargo(zigbuild, "zigbuild");
    cmd.args(["--lib", "-p", package]);
    for target in DARWIN_TARGETS {
        cmd.args(["--target", target]);
    }
    cmd.env("CARGO_ZIGBUILD_ZIG_PATH", zig)
        .env("MACOSX_DEPLOYMENT_TARGET", MACOS_BASELINE);
    run(&mut cmd, &format!("cargo zigbuild of {package} for macOS"))?;
    let file_name = format!("{model_identifier}.dylib");
    let mut slices = Vec::new();
    for target in DARWIN_TARGETS {
        let release = cross_target_dir().join(target).join("release");
        let built = release.join(format!("lib{lib_name}.dylib"));
        let dir = release.join("fmu");
        std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let stripped = dir.join(&file_name);
        // Local and debug symbols go; the exported FMI functions (export trie, global symbols)
        // stay. llvm-strip and llvm-install-name-tool renew the ad-hoc code signature that zig
        // wrote (arm64 macOS loads no unsigned code), named after the output file.
        llvm_strip(&built, &stripped, &["--strip-debug", "--discard-all"])?;
        // The install name: not the build machine's path.
        run(
            Command::new(&install_name_tool)
                .arg("-id")
                .arg(format!("@rpath/{file_name}"))
                .arg(&stripped),
            "llvm-install-name-tool -id",
        )?;
        slices.push(stripped);
    }
    let universal = cross_target_dir().join(&file_name);
    run(
        Command::new(lipo)
            .arg("-create")
            .args(&slices)
            .arg("-output")
            .arg(&universal),
        "llvm-lipo -create",
    )?;
    read(&universal)
}
