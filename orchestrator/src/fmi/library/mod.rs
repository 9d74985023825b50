//! The FMU's shared library: `binaries/<platform>/<modelIdentifier>.<ext>` for the OS the
//! importer runs on ([`PLATFORM_FOLDER`], [`BINARY_EXTENSION`]: `linux64`/`.so` on Linux,
//! `win64`/`.dll` on Windows, `darwin64`/`.dylib` on macOS), opened with libloading, with every
//! FMI 2.0 common and Co-Simulation function resolved up front as the bindgen function-pointer
//! types of `fmi2-sys`. Resolving everything at load time turns a missing export into one clear
//! error instead of a failure in the middle of a run.

use std::path::{Path, PathBuf};

use fmi2_sys::*;
use libloading::Library as DlLibrary;
use thiserror::Error;

/// The FMI 2.0 platform folder under `binaries/` of the OS this importer runs on.
#[cfg(windows)]
pub const PLATFORM_FOLDER: &str = "win64";
/// The FMI 2.0 platform folder under `binaries/` of the OS this importer runs on.
#[cfg(target_os = "macos")]
pub const PLATFORM_FOLDER: &str = "darwin64";
/// The FMI 2.0 platform folder under `binaries/` of the OS this importer runs on.
#[cfg(not(any(windows, target_os = "macos")))]
pub const PLATFORM_FOLDER: &str = "linux64";
/// The shared library's extension on the OS this importer runs on.
pub const BINARY_EXTENSION: &str = std::env::consts::DLL_EXTENSION;

#[derive(Debug, Error)]
pub enum LibraryError {
    #[error(
        "the FMU has no binary for this platform: {path} is missing (modelIdentifier \"{model_identifier}\")"
    )]
    MissingBinary {
        path: PathBuf,
        model_identifier: String,
    },
    #[error("cannot load the FMU binary {path}: {message}")]
    Load { path: PathBuf, message: String },
    #[error("the FMU binary {path} does not export the FMI 2.0 function {symbol}")]
    MissingSymbol { path: PathBuf, symbol: &'static str },
}

/// `T` for `Option<T>`: the bindgen typedefs are `Option<unsafe extern "C" fn(..)>`, and a
/// resolved symbol is never null, so the table stores the bare function pointer.
pub trait FnPointer {
    type Bare: Copy;
}
impl<T: Copy> FnPointer for Option<T> {
    type Bare = T;
}

macro_rules! function_table {
    ($($field:ident: $ty:ident = $symbol:literal,)*) => {
        /// Every FMI 2.0 common + Co-Simulation function of one loaded binary.
        #[allow(non_snake_case)]
        #[derive(Clone, Copy)]
        pub struct Functions {
            $(pub $field: <$ty as FnPointer>::Bare,)*
        }

        /// Names of all resolved symbols, in the order of the standard's headers.
        pub const FMI2_CS_SYMBOLS: &[&str] = &[$($symbol,)*];

        fn resolve(lib: &DlLibrary, path: &Path) -> Result<Functions, LibraryError> {
            Ok(Functions {
                $($field: {
                    // SAFETY: the symbol is declared by the FMI 2.0 standard with exactly this
                    // C signature (bindgen of the official header).
                    let symbol = unsafe { lib.get::<$ty>(concat!($symbol, "\0").as_bytes()) };
                    match symbol.ok().and_then(|s| *s) {
                        Some(f) => f,
                        None => return Err(LibraryError::MissingSymbol {
                            path: path.to_owned(),
                            symbol: $symbol,
                        }),
                    }
                },)*
            })
        }
    };
}

function_table! {
    get_types_platform: fmi2GetTypesPlatformTYPE = "fmi2GetTypesPlatform",
    get_version: fmi2GetVersionTYPE = "fmi2GetVersion",
    set_debug_logging: fmi2SetDebugLoggingTYPE = "fmi2SetDebugLogging",
    instantiate: fmi2InstantiateTYPE = "fmi2Instantiate",
    free_instance: fmi2FreeInstanceTYPE = "fmi2FreeInstance",
    setup_experiment: fmi2SetupExperimentTYPE = "fmi2SetupExperiment",
    enter_initialization_mode: fmi2EnterInitializationModeTYPE = "fmi2EnterInitializationMode",
    exit_initialization_mode: fmi2ExitInitializationModeTYPE = "fmi2ExitInitializationMode",
    terminate: fmi2TerminateTYPE = "fmi2Terminate",
    reset: fmi2ResetTYPE = "fmi2Reset",
    get_real: fmi2GetRealTYPE = "fmi2GetReal",
    get_integer: fmi2GetIntegerTYPE = "fmi2GetInteger",
    get_boolean: fmi2GetBooleanTYPE = "fmi2GetBoolean",
    get_string: fmi2GetStringTYPE = "fmi2GetString",
    set_real: fmi2SetRealTYPE = "fmi2SetReal",
    set_integer: fmi2SetIntegerTYPE = "fmi2SetInteger",
    set_boolean: fmi2SetBooleanTYPE = "fmi2SetBoolean",
    set_string: fmi2SetStringTYPE = "fmi2SetString",
    get_fmu_state: fmi2GetFMUstateTYPE = "fmi2GetFMUstate",
    set_fmu_state: fmi2SetFMUstateTYPE = "fmi2SetFMUstate",
    free_fmu_state: fmi2FreeFMUstateTYPE = "fmi2FreeFMUstate",
    serialized_fmu_state_size: fmi2SerializedFMUstateSizeTYPE = "fmi2SerializedFMUstateSize",
    serialize_fmu_state: fmi2SerializeFMUstateTYPE = "fmi2SerializeFMUstate",
    deserialize_fmu_state: fmi2DeSerializeFMUstateTYPE = "fmi2DeSerializeFMUstate",
    get_directional_derivative: fmi2GetDirectionalDerivativeTYPE = "fmi2GetDirectionalDerivative",
    set_real_input_derivatives: fmi2SetRealInputDerivativesTYPE = "fmi2SetRealInputDerivatives",
    get_real_output_derivatives: fmi2GetRealOutputDerivativesTYPE = "fmi2GetRealOutputDerivatives",
    do_step: fmi2DoStepTYPE = "fmi2DoStep",
    cancel_step: fmi2CancelStepTYPE = "fmi2CancelStep",
    get_status: fmi2GetStatusTYPE = "fmi2GetStatus",
    get_real_status: fmi2GetRealStatusTYPE = "fmi2GetRealStatus",
    get_integer_status: fmi2GetIntegerStatusTYPE = "fmi2GetIntegerStatus",
    get_boolean_status: fmi2GetBooleanStatusTYPE = "fmi2GetBooleanStatus",
    get_string_status: fmi2GetStringStatusTYPE = "fmi2GetStringStatus",
}

/// A loaded FMU binary. Instances hold it in an `Arc`, so it is unloaded only after the last
/// instance is freed (field order: the table is dropped before the handle it points into).
pub struct Library {
    functions: Functions,
    path: PathBuf,
    _handle: DlLibrary,
}

impl std::fmt::Debug for Library {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Library").field("path", &self.path).finish()
    }
}

impl Library {
    /// The binary's path inside an unpacked FMU.
    pub fn binary_path(fmu_root: &Path, model_identifier: &str) -> PathBuf {
        fmu_root
            .join("binaries")
            .join(PLATFORM_FOLDER)
            .join(format!("{model_identifier}.{BINARY_EXTENSION}"))
    }

    /// Load `binaries/<platform>/<model_identifier>.<ext>` of an unpacked FMU.
    pub fn load(fmu_root: &Path, model_identifier: &str) -> Result<Self, LibraryError> {
        let path = Self::binary_path(fmu_root, model_identifier);
        if !path.is_file() {
            return Err(LibraryError::MissingBinary {
                path,
                model_identifier: model_identifier.to_owned(),
            });
        }
        Self::load_path(&path)
    }

    /// Load a shared library at `path` and resolve all FMI 2.0 CS functions.
    pub fn load_path(path: &Path) -> Result<Self, LibraryError> {
        // SAFETY: loading runs the library's initialisers; an FMU is trusted code once the
        // user asks to simulate it, exactly as for any other importer.
        let handle = unsafe { open(path) }.map_err(|e| LibraryError::Load {
            path: path.to_owned(),
            message: with_sources(&e),
        })?;
        let functions = resolve(&handle, path)?;
        Ok(Self {
            functions,
            path: path.to_owned(),
            _handle: handle,
        })
    }

    pub fn functions(&self) -> &Functions {
        &self.functions
    }

    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// `dlopen` with RTLD_NOW as Python's ctypes (so fmpy) does: unresolved references fail here,
/// not later; RTLD_LOCAL so two FMUs exporting the same names do not interfere.
///
/// # Safety
/// Runs the library's initialisers.
#[cfg(unix)]
unsafe fn open(path: &Path) -> Result<DlLibrary, libloading::Error> {
    use libloading::os::unix::{Library, RTLD_LOCAL, RTLD_NOW};
    // SAFETY: as the caller's.
    unsafe { Library::open(Some(path), RTLD_NOW | RTLD_LOCAL) }.map(DlLibrary::from)
}

/// `LoadLibraryExW` with LOAD_WITH_ALTERED_SEARCH_PATH: DLLs the binary needs are looked for
/// beside it first (what FMI 2.0 asks of an importer on Windows).
///
/// # Safety
/// Runs the library's initialisers.
#[cfg(windows)]
unsafe fn open(path: &Path) -> Result<DlLibrary, libloading::Error> {
    use libloading::os::windows::{LOAD_WITH_ALTERED_SEARCH_PATH, Library};
    // SAFETY: as the caller's.
    unsafe { Library::load_with_flags(path, LOAD_WITH_ALTERED_SEARCH_PATH) }.map(DlLibrary::from)
}

/// An error and its chain of causes ("dlopen failed: libfoo.so: cannot open shared object…").
fn with_sources(error: &dyn std::error::Error) -> String {
    let mut text = error.to_string();
    let mut cause = error.source();
    while let Some(e) = cause {
        text.push_str(": ");
        text.push_str(&e.to_string());
        cause = e.source();
    }
    text
}
