//! The plant's exported C functions called directly (not through a safe wrapper): bad input,
//! illegal call sequences, NULL pointers, FMU state, several instances. Each refused call must
//! return the status the standard prescribes and log a line naming the problem.

use std::ffi::CString;
use std::ptr::{null, null_mut};

use e2e::{callbacks, messages};
use fmi2_sys::*;
use hess_plant::fmi::exports::*;
use hess_plant::fmi::variables::guid;

const OK: fmi2Status = fmi2Status_fmi2OK;
const DISCARD: fmi2Status = fmi2Status_fmi2Discard;
const ERROR: fmi2Status = fmi2Status_fmi2Error;

// Value references from modelDescription.xml.
const I_B: u32 = 0;
const I_SC: u32 = 1;
const V_B: u32 = 10;
const SOC_B: u32 = 12;
const V_CELL: u32 = 14;
const SOC_CELL: u32 = 16;
const V_SC: u32 = 20;
const E_LOSS: u32 = 28;
const Q_CELL: u32 = 113;
const SOC_CELL_START: u32 = 141;
const SEED: u32 = 151;

struct Fmu {
    c: fmi2Component,
    env: usize,
    _callbacks: Box<fmi2CallbackFunctions>,
}

impl Fmu {
    fn instantiate(env: usize) -> Self {
        Self::try_instantiate(env, guid()).expect("instantiate")
    }

    fn try_instantiate(env: usize, guid: &str) -> Option<Self> {
        let cb = Box::new(callbacks(env));
        let name = CString::new(format!("inst{env}")).unwrap();
        let guid = CString::new(guid).unwrap();
        let c = unsafe {
            fmi2Instantiate(
                name.as_ptr(),
                fmi2Type_fmi2CoSimulation,
                guid.as_ptr(),
                c"file:///tmp".as_ptr(),
                &*cb,
                0,
                0,
            )
        };
        (!c.is_null()).then_some(Self {
            c,
            env,
            _callbacks: cb,
        })
    }

    fn init(&self) {
        unsafe {
            assert_eq!(fmi2SetupExperiment(self.c, 0, 0.0, 0.0, 0, 0.0), OK);
            assert_eq!(fmi2EnterInitializationMode(self.c), OK);
            assert_eq!(fmi2ExitInitializationMode(self.c), OK);
        }
    }

    fn set(&self, vr: u32, v: f64) -> fmi2Status {
        unsafe { fmi2SetReal(self.c, &vr, 1, &v) }
    }

    fn get(&self, vr: u32) -> f64 {
        let mut v = f64::NAN;
        assert_eq!(
            unsafe { fmi2GetReal(self.c, &vr, 1, &mut v) },
            OK,
            "get {vr}"
        );
        v
    }

    fn step(&self, t: f64, h: f64) -> fmi2Status {
        unsafe { fmi2DoStep(self.c, t, h, 1) }
    }

    /// The last message logged by this instance.
    fn last_log(&self) -> String {
        messages(self.env)
            .last()
            .map(|r| r.message.clone())
            .unwrap_or_default()
    }
}

impl Drop for Fmu {
    fn drop(&mut self) {
        unsafe { fmi2FreeInstance(self.c) };
    }
}

#[test]
fn version_and_platform() {
    let v = unsafe { std::ffi::CStr::from_ptr(fmi2GetVersion()) };
    assert_eq!(v.to_str().unwrap(), "2.0");
    let p = unsafe { std::ffi::CStr::from_ptr(fmi2GetTypesPlatform()) };
    assert_eq!(p.to_str().unwrap(), "default");
}

#[test]
fn wrong_guid_null_arguments_and_model_exchange_are_refused_at_instantiate() {
    assert!(Fmu::try_instantiate(101, "{00000000-0000-0000-0000-000000000000}").is_none());
    let log = messages(101);
    assert!(
        log.iter()
            .any(|r| r.message.contains("GUID") && r.status == ERROR),
        "{log:?}"
    );

    let cb = callbacks(102);
    let g = CString::new(guid()).unwrap();
    let c = unsafe {
        fmi2Instantiate(
            null(),
            fmi2Type_fmi2CoSimulation,
            g.as_ptr(),
            null(),
            &cb,
            0,
            0,
        )
    };
    assert!(c.is_null());
    assert!(
        messages(102)
            .iter()
            .any(|r| r.message.contains("instanceName is NULL"))
    );
    let c = unsafe {
        fmi2Instantiate(
            c"x".as_ptr(),
            fmi2Type_fmi2ModelExchange,
            g.as_ptr(),
            null(),
            &cb,
            0,
            0,
        )
    };
    assert!(c.is_null());
    assert!(
        messages(102)
            .iter()
            .any(|r| r.message.contains("Co-Simulation only"))
    );
    let c = unsafe {
        fmi2Instantiate(
            c"x".as_ptr(),
            fmi2Type_fmi2CoSimulation,
            g.as_ptr(),
            null(),
            null(),
            0,
            0,
        )
    };
    assert!(c.is_null());
}

#[test]
fn null_and_unknown_component_pointers_are_refused() {
    assert_eq!(unsafe { fmi2DoStep(null_mut(), 0.0, 1.0, 1) }, ERROR);
    let mut bogus = 0u64;
    assert_eq!(
        unsafe { fmi2Reset(&mut bogus as *mut u64 as fmi2Component) },
        ERROR
    );
    // Freeing NULL or twice is harmless.
    unsafe { fmi2FreeInstance(null_mut()) };
    let fmu = Fmu::instantiate(103);
    unsafe { fmi2FreeInstance(fmu.c) };
    assert_eq!(unsafe { fmi2Reset(fmu.c) }, ERROR);
    // (Drop frees again: a no-op.)
}

#[test]
fn non_finite_inputs_and_parameters_are_errors_naming_the_variable() {
    let fmu = Fmu::instantiate(104);
    assert_eq!(fmu.set(SOC_CELL_START, f64::NAN), ERROR);
    assert!(
        fmu.last_log().contains("soc_cell_start"),
        "{}",
        fmu.last_log()
    );
    assert_eq!(
        unsafe { fmi2Reset(fmu.c) },
        OK,
        "reset recovers from the error state"
    );
    assert_eq!(fmu.set(SOC_CELL_START, 1.5), ERROR);
    assert!(
        fmu.last_log().contains("soc_cell_start"),
        "{}",
        fmu.last_log()
    );
    assert_eq!(unsafe { fmi2Reset(fmu.c) }, OK);
    fmu.init();
    assert_eq!(fmu.set(I_B, f64::INFINITY), ERROR);
    assert!(fmu.last_log().contains("i_b"), "{}", fmu.last_log());
    // In the error state a step is illegal.
    assert_eq!(fmu.step(0.0, 1.0), ERROR);
    assert!(
        fmu.last_log().contains("illegal call in state Error"),
        "{}",
        fmu.last_log()
    );
}

#[test]
fn unknown_value_references_and_wrong_types_are_errors() {
    let fmu = Fmu::instantiate(105);
    fmu.init();
    let mut v = 0.0;
    assert_eq!(unsafe { fmi2GetReal(fmu.c, &9999, 1, &mut v) }, ERROR);
    assert!(fmu.last_log().contains("unknown Real value reference 9999"));
    unsafe { fmi2Reset(fmu.c) };
    fmu.init();
    let mut b: fmi2Boolean = 0;
    assert_eq!(unsafe { fmi2GetBoolean(fmu.c, &0, 1, &mut b) }, ERROR);
    unsafe { fmi2Reset(fmu.c) };
    fmu.init();
    assert_eq!(fmu.set(V_B, 1.0), ERROR);
    assert!(fmu.last_log().contains("output"), "{}", fmu.last_log());
    unsafe { fmi2Reset(fmu.c) };
    fmu.init();
    assert_eq!(
        fmu.set(Q_CELL, 3.0),
        ERROR,
        "a fixed parameter after initialization"
    );
    assert!(fmu.last_log().contains("fixed parameter"));
}

#[test]
fn null_array_arguments_are_errors() {
    let fmu = Fmu::instantiate(106);
    fmu.init();
    assert_eq!(unsafe { fmi2GetReal(fmu.c, null(), 1, null_mut()) }, ERROR);
    assert!(fmu.last_log().contains("NULL"));
    unsafe { fmi2Reset(fmu.c) };
    fmu.init();
    // Zero-length arrays may be NULL.
    assert_eq!(unsafe { fmi2GetReal(fmu.c, null(), 0, null_mut()) }, OK);
    assert_eq!(unsafe { fmi2SetDebugLogging(fmu.c, 1, 1, null()) }, ERROR);
}

#[test]
fn calls_in_the_wrong_state_are_errors() {
    let fmu = Fmu::instantiate(107);
    let mut v = 0.0;
    // Instantiated: no getters, no step, no exit.
    assert_eq!(unsafe { fmi2GetReal(fmu.c, &V_B, 1, &mut v) }, ERROR);
    unsafe { fmi2Reset(fmu.c) };
    assert_eq!(fmu.step(0.0, 1.0), ERROR);
    unsafe { fmi2Reset(fmu.c) };
    assert_eq!(unsafe { fmi2ExitInitializationMode(fmu.c) }, ERROR);
    unsafe { fmi2Reset(fmu.c) };
    // Inputs may be set while Instantiated.
    assert_eq!(fmu.set(I_B, 5.0), OK);
    fmu.init();
    assert_eq!(
        unsafe { fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 0, 0.0) },
        ERROR
    );
    unsafe { fmi2Reset(fmu.c) };
    fmu.init();
    assert_eq!(unsafe { fmi2Terminate(fmu.c) }, OK);
    assert_eq!(fmu.step(0.0, 1.0), ERROR);
    assert!(fmu.last_log().contains("illegal call in state Terminated"));
}

#[test]
fn bad_step_sizes_and_times_are_errors() {
    for (t, h) in [
        (0.0, -1.0),
        (0.0, 0.0),
        (0.0, f64::NAN),
        (0.0, f64::INFINITY),
        (5.0, 1.0),
        (f64::NAN, 1.0),
    ] {
        let fmu = Fmu::instantiate(108);
        fmu.init();
        assert_eq!(fmu.step(t, h), ERROR, "t {t} h {h}");
        assert!(fmu.last_log().contains("fmi2DoStep"), "{}", fmu.last_log());
    }
}

#[test]
fn a_step_past_a_soc_bound_is_discarded_and_the_time_stays() {
    let fmu = Fmu::instantiate(109);
    assert_eq!(fmu.set(SOC_CELL_START, 0.05), OK);
    fmu.init();
    assert_eq!(fmu.set(I_B, 200.0), OK);
    assert_eq!(fmu.step(0.0, 10.0), OK);
    let soc_before = fmu.get(SOC_CELL);
    assert_eq!(fmu.step(10.0, 3600.0), DISCARD);
    assert!(fmu.last_log().contains("soc_cell"), "{}", fmu.last_log());
    let mut t = 0.0;
    assert_eq!(
        unsafe { fmi2GetRealStatus(fmu.c, fmi2StatusKind_fmi2LastSuccessfulTime, &mut t) },
        OK
    );
    assert_eq!(t, 10.0);
    let mut terminated: fmi2Boolean = 0;
    assert_eq!(
        unsafe { fmi2GetBooleanStatus(fmu.c, fmi2StatusKind_fmi2Terminated, &mut terminated) },
        OK
    );
    assert_eq!(terminated, 1);
    assert_eq!(
        fmu.get(SOC_CELL),
        soc_before,
        "a refused step changes nothing"
    );
    assert_eq!(
        unsafe { fmi2Terminate(fmu.c) },
        OK,
        "terminate is legal in stepFailed"
    );
    assert_eq!(fmu.step(10.0, 1.0), ERROR, "no step after terminate");
}

#[test]
fn logging_categories_and_the_environment_pointer() {
    let fmu = Fmu::instantiate(110);
    assert_eq!(unsafe { fmi2SetDebugLogging(fmu.c, 1, 0, null()) }, OK);
    fmu.init();
    let log = messages(110);
    assert!(
        log.iter()
            .any(|r| r.category == "logEvents" && r.message.contains("fmi2ExitInitializationMode")),
        "{log:?}"
    );
    assert!(log.iter().all(|r| r.instance == "inst110"));
    let cats = [c"logBogus".as_ptr()];
    assert_eq!(
        unsafe { fmi2SetDebugLogging(fmu.c, 1, 1, cats.as_ptr()) },
        ERROR
    );
    assert!(fmu.last_log().contains("logBogus"));
    // A message with printf directives reaches the logger verbatim (the FMU formats with "%s").
    unsafe { fmi2Reset(fmu.c) };
    let cats = [c"logEvents".as_ptr()];
    assert_eq!(
        unsafe { fmi2SetDebugLogging(fmu.c, 0, 1, cats.as_ptr()) },
        OK
    );
}

#[test]
fn several_instances_do_not_interfere() {
    let a = Fmu::instantiate(111);
    let b = Fmu::instantiate(112);
    a.init();
    b.init();
    a.set(I_B, 100.0);
    b.set(I_B, -100.0);
    for k in 0..10 {
        assert_eq!(a.step(k as f64, 1.0), OK);
        assert_eq!(b.step(k as f64, 1.0), OK);
    }
    let alone = Fmu::instantiate(113);
    alone.init();
    alone.set(I_B, 100.0);
    for k in 0..10 {
        alone.step(k as f64, 1.0);
    }
    assert_eq!(a.get(SOC_B).to_bits(), alone.get(SOC_B).to_bits());
    assert_eq!(a.get(V_CELL).to_bits(), alone.get(V_CELL).to_bits());
    assert!(b.get(SOC_B) > a.get(SOC_B));
}

#[test]
fn fmu_state_round_trips_through_bytes_into_a_fresh_instance() {
    let a = Fmu::instantiate(114);
    unsafe { fmi2SetInteger(a.c, &SEED, 1, &42) };
    a.init();
    a.set(I_B, 80.0);
    a.set(I_SC, -60.0);
    for k in 0..5 {
        a.step(k as f64, 1.0);
    }
    let mut state: fmi2FMUstate = null_mut();
    let mut size = 0usize;
    unsafe {
        assert_eq!(fmi2GetFMUstate(a.c, &mut state), OK);
        assert_eq!(fmi2SerializedFMUstateSize(a.c, state, &mut size), OK);
    }
    let mut bytes = vec![0 as fmi2Byte; size];
    assert_eq!(
        unsafe { fmi2SerializeFMUstate(a.c, state, bytes.as_mut_ptr(), size) },
        OK
    );
    assert_eq!(
        unsafe { fmi2SerializeFMUstate(a.c, state, bytes.as_mut_ptr(), size - 1) },
        ERROR,
        "short buffer"
    );
    unsafe { fmi2Reset(a.c) };
    // Continue the original.
    unsafe { fmi2SetInteger(a.c, &SEED, 1, &42) };
    assert_eq!(unsafe { fmi2SetFMUstate(a.c, state) }, OK);
    for k in 5..10 {
        assert_eq!(a.step(k as f64, 1.0), OK);
    }
    // A fresh instance restored from the bytes continues identically.
    let b = Fmu::instantiate(115);
    let mut restored: fmi2FMUstate = null_mut();
    unsafe {
        assert_eq!(
            fmi2DeSerializeFMUstate(b.c, bytes.as_ptr(), size, &mut restored),
            OK
        );
        assert_eq!(fmi2SetFMUstate(b.c, restored), OK);
        assert_eq!(fmi2FreeFMUstate(b.c, &mut restored), OK);
        assert!(restored.is_null());
    }
    for k in 5..10 {
        assert_eq!(b.step(k as f64, 1.0), OK);
    }
    for vr in [SOC_B, V_B, V_CELL, V_SC, E_LOSS] {
        assert_eq!(a.get(vr).to_bits(), b.get(vr).to_bits(), "vr {vr}");
    }
    // Untrusted bytes: truncated and corrupted buffers are refused.
    let c = Fmu::instantiate(116);
    let mut s: fmi2FMUstate = null_mut();
    assert_eq!(
        unsafe { fmi2DeSerializeFMUstate(c.c, bytes.as_ptr(), size - 3, &mut s) },
        ERROR
    );
    assert!(c.last_log().contains("expected"), "{}", c.last_log());
    unsafe { fmi2Reset(c.c) };
    let mut bad = bytes.clone();
    bad[0] ^= 0x55;
    assert_eq!(
        unsafe { fmi2DeSerializeFMUstate(c.c, bad.as_ptr(), size, &mut s) },
        ERROR
    );
    assert!(s.is_null());
    // A foreign state pointer is refused.
    unsafe { fmi2Reset(c.c) };
    assert_eq!(unsafe { fmi2SetFMUstate(c.c, state) }, ERROR);
    unsafe { fmi2FreeFMUstate(a.c, &mut state) };
}

#[test]
fn unsupported_functions_return_error_with_a_reason() {
    let fmu = Fmu::instantiate(117);
    fmu.init();
    assert_eq!(unsafe { fmi2CancelStep(fmu.c) }, ERROR);
    assert!(fmu.last_log().contains("not supported"));
    unsafe { fmi2Reset(fmu.c) };
    fmu.init();
    let mut status = OK;
    assert_eq!(
        unsafe { fmi2GetStatus(fmu.c, fmi2StatusKind_fmi2DoStepStatus, &mut status) },
        DISCARD
    );
}
