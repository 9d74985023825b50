//! The C ABIs over any [`Slave`](crate::slave::Slave): FMI 2.0 ([`fmi2`], exported by
//! [`export_fmi2!`](crate::export_fmi2)) and FMI 3.0 ([`fmi3`], [`export_fmi3!`](crate::export_fmi3)).
//! One library may export both (the names differ): each FMU's binary does, so its FMI 2.0 and
//! FMI 3.0 archives run the same code.
//!
//! Instances are tracked in a registry ([`pointers`]), so a NULL, freed or foreign instance
//! pointer is refused with an error instead of being dereferenced (the one piece of global
//! state); a panic is caught and turned into `Fatal` (it must never unwind into the importer).

pub mod fmi2;
pub mod fmi3;
pub mod pointers;
pub mod shared;

/// The `#[no_mangle]` functions of one standard from a table `C name: header TYPE = generic
/// function (arguments) -> result;`: each hands its arguments to the generic function of
/// `$module` for the model `$slave`, and its signature is checked at compile time against the
/// header's function-pointer type.
#[doc(hidden)]
#[macro_export]
macro_rules! __c_functions {
    ($slave:ty, $module:ident;
     $($c_name:ident : $c_type:ident = $generic:ident ($($arg:ident : $ty:ty),*) $(-> $ret:ty)?;)*) => {
        $(
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn $c_name($($arg: $ty),*) $(-> $ret)? {
                unsafe { $crate::c_abi::$module::$generic::<$slave>($($arg),*) }
            }
            const _: $c_type = Some($c_name);
        )*
    };
}

/// The FMI 2.0 common and Co-Simulation functions of the model `$slave` (a
/// [`Slave`](crate::slave::Slave)), exported with the C ABI under their standard names: expand it
/// once in the model's cdylib (the functions are also `pub`, for tests that link the crate).
#[macro_export]
macro_rules! export_fmi2 {
    ($slave:ty) => {
        #[doc(hidden)]
        pub type __Fmi2Slave = $slave;
        pub use __fmi2::*;
        #[doc(hidden)]
        pub mod __fmi2 {
            #![allow(non_snake_case, clippy::missing_safety_doc)]
            use ::std::ffi::c_char;
            use $crate::fmi2_sys::*;
            $crate::__c_functions! { super::__Fmi2Slave, fmi2;
                fmi2GetTypesPlatform: fmi2GetTypesPlatformTYPE = get_types_platform() -> *const c_char;
                fmi2GetVersion: fmi2GetVersionTYPE = get_version() -> *const c_char;
                fmi2SetDebugLogging: fmi2SetDebugLoggingTYPE = set_debug_logging(c: fmi2Component, loggingOn: fmi2Boolean, nCategories: usize, categories: *const fmi2String) -> fmi2Status;
                fmi2Instantiate: fmi2InstantiateTYPE = instantiate(instanceName: fmi2String, fmuType: fmi2Type, fmuGUID: fmi2String, fmuResourceLocation: fmi2String, functions: *const fmi2CallbackFunctions, visible: fmi2Boolean, loggingOn: fmi2Boolean) -> fmi2Component;
                fmi2FreeInstance: fmi2FreeInstanceTYPE = free_instance(c: fmi2Component);
                fmi2SetupExperiment: fmi2SetupExperimentTYPE = setup_experiment(c: fmi2Component, toleranceDefined: fmi2Boolean, tolerance: fmi2Real, startTime: fmi2Real, stopTimeDefined: fmi2Boolean, stopTime: fmi2Real) -> fmi2Status;
                fmi2EnterInitializationMode: fmi2EnterInitializationModeTYPE = enter_initialization_mode(c: fmi2Component) -> fmi2Status;
                fmi2ExitInitializationMode: fmi2ExitInitializationModeTYPE = exit_initialization_mode(c: fmi2Component) -> fmi2Status;
                fmi2Terminate: fmi2TerminateTYPE = terminate(c: fmi2Component) -> fmi2Status;
                fmi2Reset: fmi2ResetTYPE = reset(c: fmi2Component) -> fmi2Status;
                fmi2GetReal: fmi2GetRealTYPE = get_real(c: fmi2Component, vr: *const fmi2ValueReference, nvr: usize, value: *mut fmi2Real) -> fmi2Status;
                fmi2GetInteger: fmi2GetIntegerTYPE = get_integer(c: fmi2Component, vr: *const fmi2ValueReference, nvr: usize, value: *mut fmi2Integer) -> fmi2Status;
                fmi2GetBoolean: fmi2GetBooleanTYPE = get_boolean(c: fmi2Component, vr: *const fmi2ValueReference, nvr: usize, value: *mut fmi2Boolean) -> fmi2Status;
                fmi2GetString: fmi2GetStringTYPE = get_string(c: fmi2Component, vr: *const fmi2ValueReference, nvr: usize, value: *mut fmi2String) -> fmi2Status;
                fmi2SetReal: fmi2SetRealTYPE = set_real(c: fmi2Component, vr: *const fmi2ValueReference, nvr: usize, value: *const fmi2Real) -> fmi2Status;
                fmi2SetInteger: fmi2SetIntegerTYPE = set_integer(c: fmi2Component, vr: *const fmi2ValueReference, nvr: usize, value: *const fmi2Integer) -> fmi2Status;
                fmi2SetBoolean: fmi2SetBooleanTYPE = set_boolean(c: fmi2Component, vr: *const fmi2ValueReference, nvr: usize, value: *const fmi2Boolean) -> fmi2Status;
                fmi2SetString: fmi2SetStringTYPE = set_string(c: fmi2Component, vr: *const fmi2ValueReference, nvr: usize, value: *const fmi2String) -> fmi2Status;
                fmi2GetFMUstate: fmi2GetFMUstateTYPE = get_fmustate(c: fmi2Component, FMUstate: *mut fmi2FMUstate) -> fmi2Status;
                fmi2SetFMUstate: fmi2SetFMUstateTYPE = set_fmustate(c: fmi2Component, FMUstate: fmi2FMUstate) -> fmi2Status;
                fmi2FreeFMUstate: fmi2FreeFMUstateTYPE = free_fmustate(c: fmi2Component, FMUstate: *mut fmi2FMUstate) -> fmi2Status;
                fmi2SerializedFMUstateSize: fmi2SerializedFMUstateSizeTYPE = serialized_fmustate_size(c: fmi2Component, FMUstate: fmi2FMUstate, size: *mut usize) -> fmi2Status;
                fmi2SerializeFMUstate: fmi2SerializeFMUstateTYPE = serialize_fmustate(c: fmi2Component, FMUstate: fmi2FMUstate, serializedState: *mut fmi2Byte, size: usize) -> fmi2Status;
                fmi2DeSerializeFMUstate: fmi2DeSerializeFMUstateTYPE = de_serialize_fmustate(c: fmi2Component, serializedState: *const fmi2Byte, size: usize, FMUstate: *mut fmi2FMUstate) -> fmi2Status;
                fmi2GetDirectionalDerivative: fmi2GetDirectionalDerivativeTYPE = get_directional_derivative(c: fmi2Component, vUnknown_ref: *const fmi2ValueReference, nUnknown: usize, vKnown_ref: *const fmi2ValueReference, nKnown: usize, dvKnown: *const fmi2Real, dvUnknown: *mut fmi2Real) -> fmi2Status;
                fmi2SetRealInputDerivatives: fmi2SetRealInputDerivativesTYPE = set_real_input_derivatives(c: fmi2Component, vr: *const fmi2ValueReference, nvr: usize, order: *const fmi2Integer, value: *const fmi2Real) -> fmi2Status;
                fmi2GetRealOutputDerivatives: fmi2GetRealOutputDerivativesTYPE = get_real_output_derivatives(c: fmi2Component, vr: *const fmi2ValueReference, nvr: usize, order: *const fmi2Integer, value: *mut fmi2Real) -> fmi2Status;
                fmi2DoStep: fmi2DoStepTYPE = do_step(c: fmi2Component, currentCommunicationPoint: fmi2Real, communicationStepSize: fmi2Real, noSetFMUStatePriorToCurrentPoint: fmi2Boolean) -> fmi2Status;
                fmi2CancelStep: fmi2CancelStepTYPE = cancel_step(c: fmi2Component) -> fmi2Status;
                fmi2GetStatus: fmi2GetStatusTYPE = get_status(c: fmi2Component, s: fmi2StatusKind, value: *mut fmi2Status) -> fmi2Status;
                fmi2GetRealStatus: fmi2GetRealStatusTYPE = get_real_status(c: fmi2Component, s: fmi2StatusKind, value: *mut fmi2Real) -> fmi2Status;
                fmi2GetIntegerStatus: fmi2GetIntegerStatusTYPE = get_integer_status(c: fmi2Component, s: fmi2StatusKind, value: *mut fmi2Integer) -> fmi2Status;
                fmi2GetBooleanStatus: fmi2GetBooleanStatusTYPE = get_boolean_status(c: fmi2Component, s: fmi2StatusKind, value: *mut fmi2Boolean) -> fmi2Status;
                fmi2GetStringStatus: fmi2GetStringStatusTYPE = get_string_status(c: fmi2Component, s: fmi2StatusKind, value: *mut fmi2String) -> fmi2Status;
            }
        }
    };
}

/// As [`__c_functions!`], for getters and setters of a type the model has no variables of:
/// `C name: TYPE = get|set (instance, valueReferences, nValueReferences, …)`.
#[doc(hidden)]
#[macro_export]
macro_rules! __c_no_variables {
    ($slave:ty;
     $($c_name:ident : $c_type:ident = $kind:ident
       ($inst:ident : $it:ty, $vr:ident : $vt:ty, $n:ident : $nt:ty $(, $rest:ident : $rt:ty)*);)*) => {
        $(
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn $c_name($inst: $it, $vr: $vt, $n: $nt $(, $rest: $rt)*) -> fmi3Status {
                $(let _ = $rest;)*
                unsafe {
                    $crate::c_abi::fmi3::no_variables::<$slave>(
                        $inst, stringify!($c_name), $vr, $n, $crate::__is_getter!($kind),
                    )
                }
            }
            const _: $c_type = Some($c_name);
        )*
    };
}

#[doc(hidden)]
#[macro_export]
macro_rules! __is_getter {
    (get) => {
        true
    };
    (set) => {
        false
    };
}

/// As [`__c_functions!`], for functions the FMU does not provide: `C name: TYPE = "why"
/// (instance, …)`, each an error that says why.
#[doc(hidden)]
#[macro_export]
macro_rules! __c_unsupported {
    ($slave:ty;
     $($c_name:ident : $c_type:ident = $why:literal ($inst:ident : $it:ty $(, $rest:ident : $rt:ty)*);)*) => {
        $(
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn $c_name($inst: $it $(, $rest: $rt)*) -> fmi3Status {
                $(let _ = $rest;)*
                $crate::c_abi::fmi3::unsupported::<$slave>($inst, stringify!($c_name), $why)
            }
            const _: $c_type = Some($c_name);
        )*
    };
}

/// Every function of `fmi3Functions.h` for the model `$slave`: the common and Co-Simulation
/// ones it provides, and the rest (Model Exchange, Scheduled Execution, Event Mode, clocks,
/// types it has no variables of) as errors that say why — so the library links against any
/// importer that resolves them all.
#[macro_export]
macro_rules! export_fmi3 {
    ($slave:ty) => {
        #[doc(hidden)]
        pub type __Fmi3Slave = $slave;
        pub use __fmi3::*;
        #[doc(hidden)]
        pub mod __fmi3 {
            #![allow(non_snake_case, clippy::missing_safety_doc, clippy::too_many_arguments)]
            use ::std::ffi::c_char;
            use $crate::fmi3_sys::*;
            $crate::__c_functions! { super::__Fmi3Slave, fmi3;
                fmi3GetVersion: fmi3GetVersionTYPE = get_version() -> *const c_char;
                fmi3SetDebugLogging: fmi3SetDebugLoggingTYPE = set_debug_logging(instance: fmi3Instance, loggingOn: fmi3Boolean, nCategories: usize, categories: *const fmi3String) -> fmi3Status;
                fmi3InstantiateModelExchange: fmi3InstantiateModelExchangeTYPE = instantiate_model_exchange(instanceName: fmi3String, instantiationToken: fmi3String, resourcePath: fmi3String, visible: fmi3Boolean, loggingOn: fmi3Boolean, instanceEnvironment: fmi3InstanceEnvironment, logMessage: fmi3LogMessageCallback) -> fmi3Instance;
                fmi3InstantiateCoSimulation: fmi3InstantiateCoSimulationTYPE = instantiate_co_simulation(instanceName: fmi3String, instantiationToken: fmi3String, resourcePath: fmi3String, visible: fmi3Boolean, loggingOn: fmi3Boolean, eventModeUsed: fmi3Boolean, earlyReturnAllowed: fmi3Boolean, requiredIntermediateVariables: *const fmi3ValueReference, nRequiredIntermediateVariables: usize, instanceEnvironment: fmi3InstanceEnvironment, logMessage: fmi3LogMessageCallback, intermediateUpdate: fmi3IntermediateUpdateCallback) -> fmi3Instance;
                fmi3InstantiateScheduledExecution: fmi3InstantiateScheduledExecutionTYPE = instantiate_scheduled_execution(instanceName: fmi3String, instantiationToken: fmi3String, resourcePath: fmi3String, visible: fmi3Boolean, loggingOn: fmi3Boolean, instanceEnvironment: fmi3InstanceEnvironment, logMessage: fmi3LogMessageCallback, clockUpdate: fmi3ClockUpdateCallback, lockPreemption: fmi3LockPreemptionCallback, unlockPreemption: fmi3UnlockPreemptionCallback) -> fmi3Instance;
                fmi3FreeInstance: fmi3FreeInstanceTYPE = free_instance(instance: fmi3Instance);
                fmi3EnterInitializationMode: fmi3EnterInitializationModeTYPE = enter_initialization_mode(instance: fmi3Instance, toleranceDefined: fmi3Boolean, tolerance: fmi3Float64, startTime: fmi3Float64, stopTimeDefined: fmi3Boolean, stopTime: fmi3Float64) -> fmi3Status;
                fmi3ExitInitializationMode: fmi3ExitInitializationModeTYPE = exit_initialization_mode(instance: fmi3Instance) -> fmi3Status;
                fmi3Terminate: fmi3TerminateTYPE = terminate(instance: fmi3Instance) -> fmi3Status;
                fmi3Reset: fmi3ResetTYPE = reset(instance: fmi3Instance) -> fmi3Status;
                fmi3GetFloat64: fmi3GetFloat64TYPE = get_float64(instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *mut fmi3Float64, nValues: usize) -> fmi3Status;
                fmi3SetFloat64: fmi3SetFloat64TYPE = set_float64(instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *const fmi3Float64, nValues: usize) -> fmi3Status;
                fmi3GetInt32: fmi3GetInt32TYPE = get_int32(instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *mut fmi3Int32, nValues: usize) -> fmi3Status;
                fmi3SetInt32: fmi3SetInt32TYPE = set_int32(instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *const fmi3Int32, nValues: usize) -> fmi3Status;
                fmi3GetInt64: fmi3GetInt64TYPE = get_int64(instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *mut fmi3Int64, nValues: usize) -> fmi3Status;
                fmi3SetInt64: fmi3SetInt64TYPE = set_int64(instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *const fmi3Int64, nValues: usize) -> fmi3Status;
                fmi3GetBoolean: fmi3GetBooleanTYPE = get_boolean(instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *mut fmi3Boolean, nValues: usize) -> fmi3Status;
                fmi3SetBoolean: fmi3SetBooleanTYPE = set_boolean(instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *const fmi3Boolean, nValues: usize) -> fmi3Status;
                fmi3GetFMUState: fmi3GetFMUStateTYPE = get_fmu_state(instance: fmi3Instance, FMUState: *mut fmi3FMUState) -> fmi3Status;
                fmi3SetFMUState: fmi3SetFMUStateTYPE = set_fmu_state(instance: fmi3Instance, FMUState: fmi3FMUState) -> fmi3Status;
                fmi3FreeFMUState: fmi3FreeFMUStateTYPE = free_fmu_state(instance: fmi3Instance, FMUState: *mut fmi3FMUState) -> fmi3Status;
                fmi3SerializedFMUStateSize: fmi3SerializedFMUStateSizeTYPE = serialized_fmu_state_size(instance: fmi3Instance, FMUState: fmi3FMUState, size: *mut usize) -> fmi3Status;
                fmi3SerializeFMUState: fmi3SerializeFMUStateTYPE = serialize_fmu_state(instance: fmi3Instance, FMUState: fmi3FMUState, serializedState: *mut fmi3Byte, size: usize) -> fmi3Status;
                fmi3DeserializeFMUState: fmi3DeserializeFMUStateTYPE = deserialize_fmu_state(instance: fmi3Instance, serializedState: *const fmi3Byte, size: usize, FMUState: *mut fmi3FMUState) -> fmi3Status;
                fmi3DoStep: fmi3DoStepTYPE = do_step(instance: fmi3Instance, currentCommunicationPoint: fmi3Float64, communicationStepSize: fmi3Float64, noSetFMUStatePriorToCurrentPoint: fmi3Boolean, eventHandlingNeeded: *mut fmi3Boolean, terminateSimulation: *mut fmi3Boolean, earlyReturn: *mut fmi3Boolean, lastSuccessfulTime: *mut fmi3Float64) -> fmi3Status;
            }
            $crate::__c_no_variables! { super::__Fmi3Slave;
                fmi3GetFloat32: fmi3GetFloat32TYPE = get (instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *mut fmi3Float32, nValues: usize);
                fmi3GetInt8: fmi3GetInt8TYPE = get (instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *mut fmi3Int8, nValues: usize);
                fmi3GetUInt8: fmi3GetUInt8TYPE = get (instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *mut fmi3UInt8, nValues: usize);
                fmi3GetInt16: fmi3GetInt16TYPE = get (instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *mut fmi3Int16, nValues: usize);
                fmi3GetUInt16: fmi3GetUInt16TYPE = get (instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *mut fmi3UInt16, nValues: usize);
                fmi3GetUInt32: fmi3GetUInt32TYPE = get (instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *mut fmi3UInt32, nValues: usize);
                fmi3GetUInt64: fmi3GetUInt64TYPE = get (instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *mut fmi3UInt64, nValues: usize);
                fmi3GetString: fmi3GetStringTYPE = get (instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *mut fmi3String, nValues: usize);
                fmi3GetBinary: fmi3GetBinaryTYPE = get (instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, valueSizes: *mut usize, values: *mut fmi3Binary, nValues: usize);
                fmi3GetClock: fmi3GetClockTYPE = get (instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *mut fmi3Clock);
                fmi3SetFloat32: fmi3SetFloat32TYPE = set (instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *const fmi3Float32, nValues: usize);
                fmi3SetInt8: fmi3SetInt8TYPE = set (instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *const fmi3Int8, nValues: usize);
                fmi3SetUInt8: fmi3SetUInt8TYPE = set (instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *const fmi3UInt8, nValues: usize);
                fmi3SetInt16: fmi3SetInt16TYPE = set (instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *const fmi3Int16, nValues: usize);
                fmi3SetUInt16: fmi3SetUInt16TYPE = set (instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *const fmi3UInt16, nValues: usize);
                fmi3SetUInt32: fmi3SetUInt32TYPE = set (instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *const fmi3UInt32, nValues: usize);
                fmi3SetUInt64: fmi3SetUInt64TYPE = set (instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *const fmi3UInt64, nValues: usize);
                fmi3SetString: fmi3SetStringTYPE = set (instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *const fmi3String, nValues: usize);
                fmi3SetBinary: fmi3SetBinaryTYPE = set (instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, valueSizes: *const usize, values: *const fmi3Binary, nValues: usize);
                fmi3SetClock: fmi3SetClockTYPE = set (instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *const fmi3Clock);
            }
            $crate::__c_unsupported! { super::__Fmi3Slave;
                fmi3EnterEventMode: fmi3EnterEventModeTYPE = "hasEventMode=\"false\"" (instance: fmi3Instance);
                fmi3EnterStepMode: fmi3EnterStepModeTYPE = "hasEventMode=\"false\": Step Mode follows initialization" (instance: fmi3Instance);
                fmi3UpdateDiscreteStates: fmi3UpdateDiscreteStatesTYPE = "hasEventMode=\"false\"" (instance: fmi3Instance, discreteStatesNeedUpdate: *mut fmi3Boolean, terminateSimulation: *mut fmi3Boolean, nominalsOfContinuousStatesChanged: *mut fmi3Boolean, valuesOfContinuousStatesChanged: *mut fmi3Boolean, nextEventTimeDefined: *mut fmi3Boolean, nextEventTime: *mut fmi3Float64);
                fmi3EvaluateDiscreteStates: fmi3EvaluateDiscreteStatesTYPE = "no clocks or discrete states to evaluate" (instance: fmi3Instance);
                fmi3GetNumberOfVariableDependencies: fmi3GetNumberOfVariableDependenciesTYPE = "the dependencies are in ModelStructure of the model description" (instance: fmi3Instance, valueReference: fmi3ValueReference, nDependencies: *mut usize);
                fmi3GetVariableDependencies: fmi3GetVariableDependenciesTYPE = "the dependencies are in ModelStructure of the model description" (instance: fmi3Instance, dependent: fmi3ValueReference, elementIndicesOfDependent: *mut usize, independents: *mut fmi3ValueReference, elementIndicesOfIndependents: *mut usize, dependencyKinds: *mut fmi3DependencyKind, nDependencies: usize);
                fmi3GetDirectionalDerivative: fmi3GetDirectionalDerivativeTYPE = "providesDirectionalDerivatives=\"false\"" (instance: fmi3Instance, unknowns: *const fmi3ValueReference, nUnknowns: usize, knowns: *const fmi3ValueReference, nKnowns: usize, seed: *const fmi3Float64, nSeed: usize, sensitivity: *mut fmi3Float64, nSensitivity: usize);
                fmi3GetAdjointDerivative: fmi3GetAdjointDerivativeTYPE = "providesAdjointDerivatives=\"false\"" (instance: fmi3Instance, unknowns: *const fmi3ValueReference, nUnknowns: usize, knowns: *const fmi3ValueReference, nKnowns: usize, seed: *const fmi3Float64, nSeed: usize, sensitivity: *mut fmi3Float64, nSensitivity: usize);
                fmi3EnterConfigurationMode: fmi3EnterConfigurationModeTYPE = "no structural parameters" (instance: fmi3Instance);
                fmi3ExitConfigurationMode: fmi3ExitConfigurationModeTYPE = "no structural parameters" (instance: fmi3Instance);
                fmi3GetIntervalDecimal: fmi3GetIntervalDecimalTYPE = "no clocks" (instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, intervals: *mut fmi3Float64, qualifiers: *mut fmi3IntervalQualifier);
                fmi3GetIntervalFraction: fmi3GetIntervalFractionTYPE = "no clocks" (instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, counters: *mut fmi3UInt64, resolutions: *mut fmi3UInt64, qualifiers: *mut fmi3IntervalQualifier);
                fmi3GetShiftDecimal: fmi3GetShiftDecimalTYPE = "no clocks" (instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, shifts: *mut fmi3Float64);
                fmi3GetShiftFraction: fmi3GetShiftFractionTYPE = "no clocks" (instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, counters: *mut fmi3UInt64, resolutions: *mut fmi3UInt64);
                fmi3SetIntervalDecimal: fmi3SetIntervalDecimalTYPE = "no clocks" (instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, intervals: *const fmi3Float64);
                fmi3SetIntervalFraction: fmi3SetIntervalFractionTYPE = "no clocks" (instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, counters: *const fmi3UInt64, resolutions: *const fmi3UInt64);
                fmi3SetShiftDecimal: fmi3SetShiftDecimalTYPE = "no clocks" (instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, shifts: *const fmi3Float64);
                fmi3SetShiftFraction: fmi3SetShiftFractionTYPE = "no clocks" (instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, counters: *const fmi3UInt64, resolutions: *const fmi3UInt64);
                fmi3ActivateModelPartition: fmi3ActivateModelPartitionTYPE = "Co-Simulation only (no Scheduled Execution)" (instance: fmi3Instance, clockReference: fmi3ValueReference, activationTime: fmi3Float64);
                fmi3EnterContinuousTimeMode: fmi3EnterContinuousTimeModeTYPE = "Co-Simulation only (no Model Exchange)" (instance: fmi3Instance);
                fmi3CompletedIntegratorStep: fmi3CompletedIntegratorStepTYPE = "Co-Simulation only (no Model Exchange)" (instance: fmi3Instance, noSetFMUStatePriorToCurrentPoint: fmi3Boolean, enterEventMode: *mut fmi3Boolean, terminateSimulation: *mut fmi3Boolean);
                fmi3SetTime: fmi3SetTimeTYPE = "Co-Simulation only (no Model Exchange)" (instance: fmi3Instance, time: fmi3Float64);
                fmi3SetContinuousStates: fmi3SetContinuousStatesTYPE = "Co-Simulation only (no Model Exchange)" (instance: fmi3Instance, continuousStates: *const fmi3Float64, nContinuousStates: usize);
                fmi3GetContinuousStateDerivatives: fmi3GetContinuousStateDerivativesTYPE = "Co-Simulation only (no Model Exchange)" (instance: fmi3Instance, derivatives: *mut fmi3Float64, nContinuousStates: usize);
                fmi3GetEventIndicators: fmi3GetEventIndicatorsTYPE = "Co-Simulation only (no Model Exchange)" (instance: fmi3Instance, eventIndicators: *mut fmi3Float64, nEventIndicators: usize);
                fmi3GetContinuousStates: fmi3GetContinuousStatesTYPE = "Co-Simulation only (no Model Exchange)" (instance: fmi3Instance, continuousStates: *mut fmi3Float64, nContinuousStates: usize);
                fmi3GetNominalsOfContinuousStates: fmi3GetNominalsOfContinuousStatesTYPE = "Co-Simulation only (no Model Exchange)" (instance: fmi3Instance, nominals: *mut fmi3Float64, nContinuousStates: usize);
                fmi3GetNumberOfEventIndicators: fmi3GetNumberOfEventIndicatorsTYPE = "Co-Simulation only (no Model Exchange)" (instance: fmi3Instance, nEventIndicators: *mut usize);
                fmi3GetNumberOfContinuousStates: fmi3GetNumberOfContinuousStatesTYPE = "Co-Simulation only (no Model Exchange)" (instance: fmi3Instance, nContinuousStates: *mut usize);
                fmi3GetOutputDerivatives: fmi3GetOutputDerivativesTYPE = "maxOutputDerivativeOrder=\"0\"" (instance: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, orders: *const fmi3Int32, values: *mut fmi3Float64, nValues: usize);
            }
        }
    };
}
