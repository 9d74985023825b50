//! The FMI 3.0 common + Co-Simulation functions the importer calls (FMI 3.0 §2.3, §4). The
//! getters and setters are those of the types it reads and writes (Float64, Int32, Int64,
//! Boolean, String); the FMU-state functions are required only when the model description
//! says `canGetAndSetFMUState="true"`.

use fmi3_sys::*;

use super::LibraryError;
use crate::fmi::model_description::FmiVersion;

function_table! {
    version: FmiVersion::Fmi3;
    required {
        get_version: fmi3GetVersionTYPE = "fmi3GetVersion",
        set_debug_logging: fmi3SetDebugLoggingTYPE = "fmi3SetDebugLogging",
        instantiate_co_simulation: fmi3InstantiateCoSimulationTYPE = "fmi3InstantiateCoSimulation",
        free_instance: fmi3FreeInstanceTYPE = "fmi3FreeInstance",
        enter_initialization_mode: fmi3EnterInitializationModeTYPE = "fmi3EnterInitializationMode",
        exit_initialization_mode: fmi3ExitInitializationModeTYPE = "fmi3ExitInitializationMode",
        terminate: fmi3TerminateTYPE = "fmi3Terminate",
        reset: fmi3ResetTYPE = "fmi3Reset",
        get_float64: fmi3GetFloat64TYPE = "fmi3GetFloat64",
        get_int32: fmi3GetInt32TYPE = "fmi3GetInt32",
        get_int64: fmi3GetInt64TYPE = "fmi3GetInt64",
        get_boolean: fmi3GetBooleanTYPE = "fmi3GetBoolean",
        get_string: fmi3GetStringTYPE = "fmi3GetString",
        set_float64: fmi3SetFloat64TYPE = "fmi3SetFloat64",
        set_int32: fmi3SetInt32TYPE = "fmi3SetInt32",
        set_int64: fmi3SetInt64TYPE = "fmi3SetInt64",
        set_boolean: fmi3SetBooleanTYPE = "fmi3SetBoolean",
        set_string: fmi3SetStringTYPE = "fmi3SetString",
        do_step: fmi3DoStepTYPE = "fmi3DoStep",
    }
    optional {
        get_fmu_state: fmi3GetFMUStateTYPE = "fmi3GetFMUState",
        set_fmu_state: fmi3SetFMUStateTYPE = "fmi3SetFMUState",
        free_fmu_state: fmi3FreeFMUStateTYPE = "fmi3FreeFMUState",
        serialized_fmu_state_size: fmi3SerializedFMUStateSizeTYPE = "fmi3SerializedFMUStateSize",
        serialize_fmu_state: fmi3SerializeFMUStateTYPE = "fmi3SerializeFMUState",
        deserialize_fmu_state: fmi3DeserializeFMUStateTYPE = "fmi3DeserializeFMUState",
    }
}

/// Resolve the FMI 3.0 CS functions of `lib`; with `fmu_state` (the FMU declares
/// `canGetAndSetFMUState`) the FMU-state functions are required too.
pub(super) fn resolve(
    lib: &libloading::Library,
    path: &std::path::Path,
    fmu_state: bool,
) -> Result<Functions, LibraryError> {
    let functions = resolve_all(lib, path)?;
    if fmu_state {
        let state_functions = [
            ("fmi3GetFMUState", functions.get_fmu_state.is_some()),
            ("fmi3SetFMUState", functions.set_fmu_state.is_some()),
            ("fmi3FreeFMUState", functions.free_fmu_state.is_some()),
        ];
        if let Some((symbol, _)) = state_functions.iter().find(|(_, found)| !found) {
            return Err(LibraryError::MissingSymbol {
                path: path.to_owned(),
                version: FmiVersion::Fmi3,
                symbol,
            });
        }
    }
    Ok(functions)
}
