//! Helpers shared by the end-to-end tests in `tests/tests/`: a capturing FMI logger, and paths to
//! the packaged FMU and the Python interpreter that the test command provides.

use std::ffi::{CStr, c_char};
use std::path::PathBuf;
use std::sync::Mutex;

use fmi2_sys::*;

pub mod input_table;
pub mod macho;
pub mod plant_abi;
pub mod seed;

/// One message received by the logger.
#[derive(Debug, Clone)]
pub struct LogRecord {
    /// The `componentEnvironment` the FMU passed back (the tests use it to tell instances apart).
    pub env: usize,
    pub instance: String,
    pub status: fmi2Status,
    pub category: String,
    pub message: String,
}

static LOG: Mutex<Vec<LogRecord>> = Mutex::new(Vec::new());

unsafe extern "C" {
    fn e2e_capture_logger(
        env: fmi2ComponentEnvironment,
        instance: fmi2String,
        status: fmi2Status,
        category: fmi2String,
        message: fmi2String,
        ...
    );
}

fn lossy(s: *const c_char) -> String {
    if s.is_null() {
        "<NULL>".into()
    } else {
        unsafe { CStr::from_ptr(s) }.to_string_lossy().into_owned()
    }
}

#[unsafe(no_mangle)]
extern "C" fn e2e_record_log(
    env: fmi2ComponentEnvironment,
    instance: fmi2String,
    status: fmi2Status,
    category: fmi2String,
    message: *const c_char,
) {
    let record = LogRecord {
        env: env as usize,
        instance: lossy(instance),
        status,
        category: lossy(category),
        message: lossy(message),
    };
    LOG.lock().unwrap_or_else(|p| p.into_inner()).push(record);
}

/// The capturing logger of FMI 3.0 instances (`fmi3LogMessageCallback`, not variadic): records
/// land beside the FMI 2.0 ones, told apart by `env` (the `instanceEnvironment`; FMI 3.0 passes
/// no instance name).
///
/// # Safety
/// `category` and `message` are NULL or NUL-terminated C strings (an FMU calls it so).
pub unsafe extern "C" fn record_log3(
    env: fmi3_sys::fmi3InstanceEnvironment,
    status: fmi3_sys::fmi3Status,
    category: fmi3_sys::fmi3String,
    message: fmi3_sys::fmi3String,
) {
    let record = LogRecord {
        env: env as usize,
        instance: String::new(),
        status,
        category: lossy(category),
        message: lossy(message),
    };
    LOG.lock().unwrap_or_else(|p| p.into_inner()).push(record);
}

/// Callbacks with the capturing logger and `env` as the component environment.
pub fn callbacks(env: usize) -> fmi2CallbackFunctions {
    fmi2CallbackFunctions {
        logger: Some(e2e_capture_logger),
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: env as fmi2ComponentEnvironment,
    }
}

/// Messages logged so far with the given environment.
pub fn messages(env: usize) -> Vec<LogRecord> {
    LOG.lock()
        .unwrap_or_else(|p| p.into_inner())
        .iter()
        .filter(|r| r.env == env)
        .cloned()
        .collect()
}

pub fn workspace_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The packaged plant FMU (`HESS_FMU`, default `target/fmu/HessPlant.fmu`); panics with the fix if
/// it is missing, since a test that needs it must fail rather than skip.
pub fn plant_fmu() -> PathBuf {
    let path = std::env::var_os("HESS_FMU")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace_root().join("target/fmu/HessPlant.fmu"));
    assert!(
        path.is_file(),
        "{} is missing: run `cargo xtask package-fmu` (tools/test.sh does it)",
        path.display()
    );
    path
}

/// The packaged controller FMU (`HESS_CONTROLLER_FMU`, default
/// `target/fmu/HessController.fmu`); panics with the fix if it is missing.
pub fn controller_fmu() -> PathBuf {
    packaged(
        "HESS_CONTROLLER_FMU",
        "target/fmu/HessController.fmu",
        "cargo xtask package-controller-fmu",
    )
}

/// The packaged system (`HESS_SSP`, default `target/fmu/HessSystem.ssp`); panics with the fix
/// if it is missing.
pub fn system_ssp() -> PathBuf {
    packaged(
        "HESS_SSP",
        "target/fmu/HessSystem.ssp",
        "cargo xtask package-ssp",
    )
}

/// The FMI 3.0 archives of the plant and the controller (`HESS_FMU3`, `HESS_CONTROLLER_FMU3`,
/// default `target/fmu/fmi3/`); panics with the fix if one is missing.
pub fn plant_fmu3() -> PathBuf {
    packaged(
        "HESS_FMU3",
        "target/fmu/fmi3/HessPlant.fmu",
        "cargo xtask package-fmi3 (after the FMI 2.0 FMUs)",
    )
}

pub fn controller_fmu3() -> PathBuf {
    packaged(
        "HESS_CONTROLLER_FMU3",
        "target/fmu/fmi3/HessController.fmu",
        "cargo xtask package-fmi3 (after the FMI 2.0 FMUs)",
    )
}

fn packaged(var: &str, default: &str, fix: &str) -> PathBuf {
    let path = std::env::var_os(var)
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace_root().join(default));
    assert!(
        path.is_file(),
        "{} is missing: run `{fix}` (tools/test.sh does it) or set {var}",
        path.display()
    );
    path
}

/// The Python with fmpy (`HESS_PYTHON`); panics with the fix if it is missing.
pub fn python() -> PathBuf {
    let path = std::env::var_os("HESS_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace_root().join(".venv/bin/python"));
    assert!(
        path.is_file(),
        "{} is missing: run tools/setup.sh (tools/test.sh does it) or set HESS_PYTHON",
        path.display()
    );
    path
}

/// Run `tools/<script>` with the test Python and `args`, print its output, and fail with both
/// streams unless it exits 0; returns its standard output.
pub fn run_tool<S: AsRef<std::ffi::OsStr>>(script: &str, args: &[S]) -> String {
    let out = std::process::Command::new(python())
        .arg(workspace_root().join("tools").join(script))
        .args(args)
        .output()
        .expect("run python");
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&out.stderr);
    println!("{stdout}");
    assert!(out.status.success(), "{script} failed:\n{stdout}\n{stderr}");
    stdout
}

/// The plant FMU packaged with the native (host-glibc) binary (`HESS_FMU_NATIVE`, default
/// `target/fmu/native/HessPlant.fmu`), to compare against the portable one; panics with the fix
/// if it is missing.
pub fn native_plant_fmu() -> PathBuf {
    let path = std::env::var_os("HESS_FMU_NATIVE")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace_root().join("target/fmu/native/HessPlant.fmu"));
    assert!(
        path.is_file(),
        "{} is missing: run `cargo xtask package-fmu --native --out-dir target/fmu/native` \
         (tools/test.sh does it) or set HESS_FMU_NATIVE",
        path.display()
    );
    path
}
