//! The plant's FMI 2.0 and FMI 3.0 CS functions under the names and signatures of
//! `hess_plant::fmi::exports`, so that a test switches binaries by its `use` line alone.
//!
//! By default every call goes to the linked Rust exports (the native development build). With
//! `HESS_FUZZ_SO=/path/to/HessPlant.so` the calls go to that shared object instead, loaded at run
//! time: `tools/test.sh` points it at the binary extracted from the packaged FMU, so the fuzzed
//! call sequences also exercise the portable, stripped build that users get.

#![allow(non_snake_case)] // the FMI names and parameter names, as in the plant's exports

use std::ffi::c_char;
use std::path::PathBuf;
use std::sync::OnceLock;

use fmi2_sys::*;
use fmi3_sys::*;

/// Which binary the calls reach: `None` for the linked exports, else the loaded shared object.
pub fn loaded_so() -> Option<&'static PathBuf> {
    table().1.as_ref()
}

macro_rules! plant_abi {
    (
        safe { $( fn $sname:ident() -> $sret:ty; )* }
        unsafe { $( fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)?; )* }
    ) => {
        /// One function pointer per FMI function.
        struct Table {
            $( $sname: unsafe extern "C" fn() -> $sret, )*
            $( $name: unsafe extern "C" fn($($ty),*) $(-> $ret)?, )*
        }

        fn linked() -> Table {
            use hess_plant::fmi::exports as x;
            // Coercing each export to its field type also checks the signatures here match.
            Table { $( $sname: x::$sname, )* $( $name: x::$name, )* }
        }

        fn load(path: &std::path::Path) -> Table {
            // SAFETY: loading the plant runs no initialisers beyond Rust's std set-up.
            let lib = unsafe { libloading::Library::new(path) }
                .unwrap_or_else(|e| panic!("HESS_FUZZ_SO={}: cannot load: {e}", path.display()));
            let linked = linked();
            let table = Table {
                $( $sname: unsafe { symbol(&lib, path, stringify!($sname)) }, )*
                $( $name: unsafe { symbol(&lib, path, stringify!($name)) }, )*
            };
            // Guards against the loader resolving a name to the copy linked into the test.
            $( assert_ne!(table.$sname as usize, linked.$sname as usize, stringify!($sname)); )*
            $( assert_ne!(table.$name as usize, linked.$name as usize, stringify!($name)); )*
            // The library stays loaded for the life of the process, like an importer's FMU.
            std::mem::forget(lib);
            table
        }

        $(
            pub extern "C" fn $sname() -> $sret {
                // SAFETY: these take no arguments and return a static string.
                unsafe { (table().0.$sname)() }
            }
        )*
        $(
            /// # Safety
            /// As for the FMI function of that name.
            pub unsafe extern "C" fn $name($($arg: $ty),*) $(-> $ret)? {
                unsafe { (table().0.$name)($($arg),*) }
            }
        )*
    };
}

/// # Safety
/// `T` must be the function pointer type of the symbol `name`.
unsafe fn symbol<T: Copy>(lib: &libloading::Library, path: &std::path::Path, name: &str) -> T {
    match unsafe { lib.get::<T>(name.as_bytes()) } {
        Ok(f) => *f,
        Err(e) => panic!("{}: no symbol {name}: {e}", path.display()),
    }
}

fn table() -> &'static (Table, Option<PathBuf>) {
    static TABLE: OnceLock<(Table, Option<PathBuf>)> = OnceLock::new();
    TABLE.get_or_init(|| match std::env::var_os("HESS_FUZZ_SO") {
        Some(p) if !p.is_empty() => {
            let path = PathBuf::from(p);
            assert!(
                path.is_file(),
                "HESS_FUZZ_SO={} is not a file (tools/test.sh extracts it from the FMU)",
                path.display()
            );
            eprintln!("plant_abi: calling {}", path.display());
            (load(&path), Some(path))
        }
        _ => (linked(), None),
    })
}

plant_abi! {
    safe {
        fn fmi2GetTypesPlatform() -> *const c_char;
        fn fmi2GetVersion() -> *const c_char;
        fn fmi3GetVersion() -> *const c_char;
    }
    unsafe {
        fn fmi2SetDebugLogging(c: fmi2Component, loggingOn: fmi2Boolean, nCategories: usize, categories: *const fmi2String) -> fmi2Status;
        fn fmi2Instantiate(instanceName: fmi2String, fmuType: fmi2Type, fmuGUID: fmi2String, fmuResourceLocation: fmi2String, functions: *const fmi2CallbackFunctions, visible: fmi2Boolean, loggingOn: fmi2Boolean) -> fmi2Component;
        fn fmi2FreeInstance(c: fmi2Component);
        fn fmi2SetupExperiment(c: fmi2Component, toleranceDefined: fmi2Boolean, tolerance: fmi2Real, startTime: fmi2Real, stopTimeDefined: fmi2Boolean, stopTime: fmi2Real) -> fmi2Status;
        fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status;
        fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status;
        fn fmi2Terminate(c: fmi2Component) -> fmi2Status;
        fn fmi2Reset(c: fmi2Component) -> fmi2Status;
        fn fmi2GetReal(c: fmi2Component, vr: *const fmi2ValueReference, nvr: usize, value: *mut fmi2Real) -> fmi2Status;
        fn fmi2GetInteger(c: fmi2Component, vr: *const fmi2ValueReference, nvr: usize, value: *mut fmi2Integer) -> fmi2Status;
        fn fmi2GetBoolean(c: fmi2Component, vr: *const fmi2ValueReference, nvr: usize, value: *mut fmi2Boolean) -> fmi2Status;
        fn fmi2GetString(c: fmi2Component, vr: *const fmi2ValueReference, nvr: usize, value: *mut fmi2String) -> fmi2Status;
        fn fmi2SetReal(c: fmi2Component, vr: *const fmi2ValueReference, nvr: usize, value: *const fmi2Real) -> fmi2Status;
        fn fmi2SetInteger(c: fmi2Component, vr: *const fmi2ValueReference, nvr: usize, value: *const fmi2Integer) -> fmi2Status;
        fn fmi2SetBoolean(c: fmi2Component, vr: *const fmi2ValueReference, nvr: usize, value: *const fmi2Boolean) -> fmi2Status;
        fn fmi2SetString(c: fmi2Component, vr: *const fmi2ValueReference, nvr: usize, value: *const fmi2String) -> fmi2Status;
        fn fmi2GetFMUstate(c: fmi2Component, FMUstate: *mut fmi2FMUstate) -> fmi2Status;
        fn fmi2SetFMUstate(c: fmi2Component, FMUstate: fmi2FMUstate) -> fmi2Status;
        fn fmi2FreeFMUstate(c: fmi2Component, FMUstate: *mut fmi2FMUstate) -> fmi2Status;
        fn fmi2SerializedFMUstateSize(c: fmi2Component, FMUstate: fmi2FMUstate, size: *mut usize) -> fmi2Status;
        fn fmi2SerializeFMUstate(c: fmi2Component, FMUstate: fmi2FMUstate, serializedState: *mut fmi2Byte, size: usize) -> fmi2Status;
        fn fmi2DeSerializeFMUstate(c: fmi2Component, serializedState: *const fmi2Byte, size: usize, FMUstate: *mut fmi2FMUstate) -> fmi2Status;
        fn fmi2GetDirectionalDerivative(c: fmi2Component, vUnknown_ref: *const fmi2ValueReference, nUnknown: usize, vKnown_ref: *const fmi2ValueReference, nKnown: usize, dvKnown: *const fmi2Real, dvUnknown: *mut fmi2Real) -> fmi2Status;
        fn fmi2SetRealInputDerivatives(c: fmi2Component, vr: *const fmi2ValueReference, nvr: usize, order: *const fmi2Integer, value: *const fmi2Real) -> fmi2Status;
        fn fmi2GetRealOutputDerivatives(c: fmi2Component, vr: *const fmi2ValueReference, nvr: usize, order: *const fmi2Integer, value: *mut fmi2Real) -> fmi2Status;
        fn fmi2DoStep(c: fmi2Component, currentCommunicationPoint: fmi2Real, communicationStepSize: fmi2Real, noSetFMUStatePriorToCurrentPoint: fmi2Boolean) -> fmi2Status;
        fn fmi2CancelStep(c: fmi2Component) -> fmi2Status;
        fn fmi2GetStatus(c: fmi2Component, s: fmi2StatusKind, value: *mut fmi2Status) -> fmi2Status;
        fn fmi2GetRealStatus(c: fmi2Component, s: fmi2StatusKind, value: *mut fmi2Real) -> fmi2Status;
        fn fmi2GetIntegerStatus(c: fmi2Component, s: fmi2StatusKind, value: *mut fmi2Integer) -> fmi2Status;
        fn fmi2GetBooleanStatus(c: fmi2Component, s: fmi2StatusKind, value: *mut fmi2Boolean) -> fmi2Status;
        fn fmi2GetStringStatus(c: fmi2Component, s: fmi2StatusKind, value: *mut fmi2String) -> fmi2Status;
        fn fmi3InstantiateCoSimulation(instanceName: fmi3String, instantiationToken: fmi3String, resourcePath: fmi3String, visible: fmi3Boolean, loggingOn: fmi3Boolean, eventModeUsed: fmi3Boolean, earlyReturnAllowed: fmi3Boolean, requiredIntermediateVariables: *const fmi3ValueReference, nRequiredIntermediateVariables: usize, instanceEnvironment: fmi3InstanceEnvironment, logMessage: fmi3LogMessageCallback, intermediateUpdate: fmi3IntermediateUpdateCallback) -> fmi3Instance;
        fn fmi3InstantiateModelExchange(instanceName: fmi3String, instantiationToken: fmi3String, resourcePath: fmi3String, visible: fmi3Boolean, loggingOn: fmi3Boolean, instanceEnvironment: fmi3InstanceEnvironment, logMessage: fmi3LogMessageCallback) -> fmi3Instance;
        fn fmi3FreeInstance(instance: fmi3Instance);
        fn fmi3SetDebugLogging(instance: fmi3Instance, loggingOn: fmi3Boolean, nCategories: usize, categories: *const fmi3String) -> fmi3Status;
        fn fmi3EnterInitializationMode(instance: fmi3Instance, toleranceDefined: fmi3Boolean, tolerance: fmi3Float64, startTime: fmi3Float64, stopTimeDefined: fmi3Boolean, stopTime: fmi3Float64) -> fmi3Status;
        fn fmi3ExitInitializationMode(instance: fmi3Instance) -> fmi3Status;
        fn fmi3Terminate(instance: fmi3Instance) -> fmi3Status;
        fn fmi3Reset(instance: fmi3Instance) -> fmi3Status;
        fn fmi3GetFloat64(instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *mut fmi3Float64, nValues: usize) -> fmi3Status;
        fn fmi3SetFloat64(instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *const fmi3Float64, nValues: usize) -> fmi3Status;
        fn fmi3GetInt32(instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *mut fmi3Int32, nValues: usize) -> fmi3Status;
        fn fmi3SetInt32(instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *const fmi3Int32, nValues: usize) -> fmi3Status;
        fn fmi3GetInt64(instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *mut fmi3Int64, nValues: usize) -> fmi3Status;
        fn fmi3SetInt64(instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *const fmi3Int64, nValues: usize) -> fmi3Status;
        fn fmi3GetBoolean(instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *mut fmi3Boolean, nValues: usize) -> fmi3Status;
        fn fmi3GetString(instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *mut fmi3String, nValues: usize) -> fmi3Status;
        fn fmi3GetFMUState(instance: fmi3Instance, FMUState: *mut fmi3FMUState) -> fmi3Status;
        fn fmi3SetFMUState(instance: fmi3Instance, FMUState: fmi3FMUState) -> fmi3Status;
        fn fmi3FreeFMUState(instance: fmi3Instance, FMUState: *mut fmi3FMUState) -> fmi3Status;
        fn fmi3SerializedFMUStateSize(instance: fmi3Instance, FMUState: fmi3FMUState, size: *mut usize) -> fmi3Status;
        fn fmi3SerializeFMUState(instance: fmi3Instance, FMUState: fmi3FMUState, serializedState: *mut fmi3Byte, size: usize) -> fmi3Status;
        fn fmi3DeserializeFMUState(instance: fmi3Instance, serializedState: *const fmi3Byte, size: usize, FMUState: *mut fmi3FMUState) -> fmi3Status;
        fn fmi3DoStep(instance: fmi3Instance, currentCommunicationPoint: fmi3Float64, communicationStepSize: fmi3Float64, noSetFMUStatePriorToCurrentPoint: fmi3Boolean, eventHandlingNeeded: *mut fmi3Boolean, terminateSimulation: *mut fmi3Boolean, earlyReturn: *mut fmi3Boolean, lastSuccessfulTime: *mut fmi3Float64) -> fmi3Status;
        fn fmi3EnterEventMode(instance: fmi3Instance) -> fmi3Status;
        fn fmi3SetTime(instance: fmi3Instance, time: fmi3Float64) -> fmi3Status;
        fn fmi3GetClock(instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *mut fmi3Clock) -> fmi3Status;
    }
}
