//! The FMU's shared library: `binaries/<platform>/<modelIdentifier>.<ext>` for the OS the
//! importer runs on and the FMU's FMI version ([`platform_folder`], [`BINARY_EXTENSION`]:
//! FMI 2.0 `linux64`/`win64`/`darwin64`, FMI 3.0 `x86_64-linux`/`x86_64-windows`/
//! `x86_64-darwin`/`aarch64-darwin`), opened with libloading, with every function of the
//! version's common and Co-Simulation API resolved up front as the bindgen function-pointer
//! types of `fmi2-sys` ([`fmi2`]) or `fmi3-sys` ([`fmi3`]). Resolving everything at load time
//! turns a missing export into one clear error instead of a failure in the middle of a run.

use std::path::{Path, PathBuf};

use libloading::Library as DlLibrary;
use thiserror::Error;

use super::model_description::{FmiVersion, ModelDescription};

/// `T` for `Option<T>`: the bindgen typedefs are `Option<unsafe extern "C" fn(..)>`, and a
/// resolved symbol is never null, so the table stores the bare function pointer.
pub trait FnPointer {
    type Bare: Copy;
}
impl<T: Copy> FnPointer for Option<T> {
    type Bare = T;
}

/// The symbol `name` of `lib` as the bare function pointer `F`, if exported (and not null).
///
/// # Safety
/// `F` must be the C signature the standard declares for `name` (of the bindgen typedef).
unsafe fn symbol<F: Copy>(lib: &DlLibrary, name: &str) -> Option<F> {
    let mut bytes = name.as_bytes().to_vec();
    bytes.push(0);
    // SAFETY: as the caller's.
    let found = unsafe { lib.get::<Option<F>>(bytes.as_slice()) };
    found.ok().and_then(|s| *s)
}

/// One version's table of functions: `required` symbols fail the load when missing,
/// `optional` ones are `None` (the FMU declares whether it offers them).
macro_rules! function_table {
    (
        version: $version:expr;
        required { $($field:ident: $ty:ident = $symbol:literal,)* }
        optional { $($ofield:ident: $oty:ident = $osymbol:literal,)* }
    ) => {
        /// The resolved common + Co-Simulation functions of one loaded binary.
        #[allow(non_snake_case)]
        #[derive(Clone, Copy)]
        pub struct Functions {
            $(pub $field: <$ty as super::FnPointer>::Bare,)*
            $(pub $ofield: Option<<$oty as super::FnPointer>::Bare>,)*
        }

        /// Names of the symbols every binary must export, in the order of the headers.
        pub const REQUIRED_SYMBOLS: &[&str] = &[$($symbol,)*];

        fn resolve_all(
            lib: &libloading::Library,
            path: &std::path::Path,
        ) -> Result<Functions, super::LibraryError> {
            Ok(Functions {
                $($field: {
                    // SAFETY: the symbol is declared by the standard with exactly this C
                    // signature (bindgen of the official header).
                    match unsafe { super::symbol::<<$ty as super::FnPointer>::Bare>(lib, $symbol) } {
                        Some(f) => f,
                        None => return Err(super::LibraryError::MissingSymbol {
                            path: path.to_owned(),
                            version: $version,
                            symbol: $symbol,
                        }),
                    }
                },)*
                // SAFETY: as above.
                $($ofield: unsafe { super::symbol::<<$oty as super::FnPointer>::Bare>(lib, $osymbol) },)*
            })
        }
    };
}

pub mod fmi2;
pub mod fmi3;

/// The FMI 2.0 platform folder under `binaries/` of the OS this importer runs on.
#[cfg(windows)]
pub const PLATFORM_FOLDER: &str = "win64";
/// The FMI 2.0 platform folder under `binaries/` of the OS this importer runs on.
#[cfg(target_os = "macos")]
pub const PLATFORM_FOLDER: &str = "darwin64";
/// The FMI 2.0 platform folder under `binaries/` of the OS this importer runs on.
#[cfg(not(any(windows, target_os = "macos")))]
pub const PLATFORM_FOLDER: &str = "linux64";

/// The FMI 3.0 platform tuple (FMI 3.0 §2.5.1.1) of the machine this importer runs on.
#[cfg(all(target_arch = "x86_64", windows))]
pub const PLATFORM_TUPLE: &str = "x86_64-windows";
/// The FMI 3.0 platform tuple (FMI 3.0 §2.5.1.1) of the machine this importer runs on.
#[cfg(all(target_arch = "x86_64", target_os = "macos"))]
pub const PLATFORM_TUPLE: &str = "x86_64-darwin";
/// The FMI 3.0 platform tuple (FMI 3.0 §2.5.1.1) of the machine this importer runs on.
#[cfg(all(target_arch = "aarch64", target_os = "macos"))]
pub const PLATFORM_TUPLE: &str = "aarch64-darwin";
/// The FMI 3.0 platform tuple (FMI 3.0 §2.5.1.1) of the machine this importer runs on.
#[cfg(not(any(windows, target_os = "macos")))]
pub const PLATFORM_TUPLE: &str = "x86_64-linux";

/// The folder under `binaries/` that holds this machine's binary in an FMU of version `fmi`.
pub fn platform_folder(fmi: FmiVersion) -> &'static str {
    match fmi {
        FmiVersion::Fmi2 => PLATFORM_FOLDER,
        FmiVersion::Fmi3 => PLATFORM_TUPLE,
    }
}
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
    #[error("the FMU binary {path} does not export the {version} function {symbol}")]
    MissingSymbol {
        path: PathBuf,
        version: FmiVersion,
        symbol: &'static str,
    },
}

/// The resolved functions of one binary, of the FMU's FMI version.
#[derive(Clone, Copy)]
pub enum Functions {
    Fmi2(fmi2::Functions),
    Fmi3(fmi3::Functions),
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
    /// The binary's path inside an unpacked FMU of version `fmi`.
    pub fn binary_path(fmu_root: &Path, fmi: FmiVersion, model_identifier: &str) -> PathBuf {
        fmu_root
            .join("binaries")
            .join(platform_folder(fmi))
            .join(format!("{model_identifier}.{BINARY_EXTENSION}"))
    }

    /// Load `binaries/<platform>/<modelIdentifier>.<ext>` of an unpacked FMU described by
    /// `model`, with the functions of its FMI version.
    pub fn load(fmu_root: &Path, model: &ModelDescription) -> Result<Self, LibraryError> {
        let model_identifier = &model.co_simulation.model_identifier;
        let path = Self::binary_path(fmu_root, model.fmi, model_identifier);
        if !path.is_file() {
            return Err(LibraryError::MissingBinary {
                path,
                model_identifier: model_identifier.clone(),
            });
        }
        Self::load_path(&path, model)
    }

    /// Load a shared library at `path` and resolve the CS functions of `model`'s FMI version.
    pub fn load_path(path: &Path, model: &ModelDescription) -> Result<Self, LibraryError> {
        // SAFETY: loading runs the library's initialisers; an FMU is trusted code once the
        // user asks to simulate it, exactly as for any other importer.
        let handle = unsafe { open(path) }.map_err(|e| LibraryError::Load {
            path: path.to_owned(),
            message: with_sources(&e),
        })?;
        let functions = match model.fmi {
            FmiVersion::Fmi2 => Functions::Fmi2(fmi2::resolve(&handle, path)?),
            FmiVersion::Fmi3 => Functions::Fmi3(fmi3::resolve(
                &handle,
                path,
                model.co_simulation.can_get_and_set_fmu_state,
            )?),
        };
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
