//! The controller FMU's C ABI under fuzzed call sequences, hostile values and damaged FMU-state
//! bytes (an adaptation of the plant's `fuzz_c_abi.rs` / `fuzz_fmu_state.rs` to the controller's
//! interface; fixed printed seeds, `HESS_TEST_SEED` overrides). Checked on every call: no
//! `fmi2Fatal` (nothing panics across the ABI), every `fmi2Error` is logged with a message, and
//! after a successful step every output is finite.

use std::ffi::CString;
use std::ptr::null_mut;

use e2e::{callbacks, messages, seed::seeded_runner};
use fmi2_sys::*;
use hess_controller::fmi::exports::*;
use hess_controller::fmi::variables::{Access, VARIABLES, guid};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;

const OK: fmi2Status = fmi2Status_fmi2OK;
const WARNING: fmi2Status = fmi2Status_fmi2Warning;
const DISCARD: fmi2Status = fmi2Status_fmi2Discard;
const ERROR: fmi2Status = fmi2Status_fmi2Error;

#[derive(Debug, Clone)]
enum Action {
    Setup(f64),
    Enter,
    Exit,
    SetReal(u32, f64),
    SetInteger(u32, i32),
    SetBoolean(u32, bool),
    Get(u32),
    /// Step from the FMU's time plus an offset (0 most of the time) by `h`.
    Step(f64, f64),
    Terminate,
    Reset,
    SaveState,
    RestoreState,
    RoundTripState,
}

fn hostile_real() -> impl Strategy<Value = f64> + Clone {
    prop_oneof![
        4 => -1e3..1e3f64,
        2 => 0.0..1.0f64,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(-f64::INFINITY),
        1 => Just(1e300),
        1 => Just(-1e-300),
        1 => Just(0.0),
    ]
}

fn any_vr() -> impl Strategy<Value = u32> + Clone {
    let vrs: Vec<u32> = VARIABLES.iter().map(|v| v.vr).collect();
    prop_oneof![
        8 => proptest::sample::select(vrs),
        1 => any::<u32>(),
    ]
}

fn step_size() -> impl Strategy<Value = f64> + Clone {
    prop_oneof![
        6 => Just(0.2),
        3 => Just(0.1),
        2 => Just(1.0),
        1 => Just(0.3),
        1 => Just(-0.2),
        1 => Just(f64::NAN),
        1 => Just(0.0),
    ]
}

fn action() -> impl Strategy<Value = Action> {
    prop_oneof![
        1 => hostile_real().prop_map(Action::Setup),
        2 => Just(Action::Enter),
        2 => Just(Action::Exit),
        6 => (any_vr(), hostile_real()).prop_map(|(v, x)| Action::SetReal(v, x)),
        2 => (any_vr(), -3..12i32).prop_map(|(v, x)| Action::SetInteger(v, x)),
        1 => (any_vr(), any::<bool>()).prop_map(|(v, x)| Action::SetBoolean(v, x)),
        3 => any_vr().prop_map(Action::Get),
        12 => (prop_oneof![8 => Just(0.0), 1 => Just(0.05), 1 => Just(-1.0)], step_size())
            .prop_map(|(o, h)| Action::Step(o, h)),
        1 => Just(Action::Terminate),
        1 => Just(Action::Reset),
        1 => Just(Action::SaveState),
        1 => Just(Action::RestoreState),
        1 => Just(Action::RoundTripState),
    ]
}

struct Harness {
    c: fmi2Component,
    env: usize,
    _cb: Box<fmi2CallbackFunctions>,
    time: f64,
    state: fmi2FMUstate,
}

impl Drop for Harness {
    fn drop(&mut self) {
        unsafe { fmi2FreeInstance(self.c) };
    }
}

impl Harness {
    fn new(env: usize) -> Self {
        let cb = Box::new(callbacks(env));
        let name = CString::new(format!("fuzz{env}")).unwrap();
        let guid = CString::new(guid()).unwrap();
        let c = unsafe {
            fmi2Instantiate(
                name.as_ptr(),
                fmi2Type_fmi2CoSimulation,
                guid.as_ptr(),
                c"".as_ptr(),
                &*cb,
                0,
                0,
            )
        };
        assert!(!c.is_null());
        Self {
            c,
            env,
            _cb: cb,
            time: 0.0,
            state: null_mut(),
        }
    }

    fn check(
        &self,
        what: &str,
        status: fmi2Status,
        logged_before: usize,
    ) -> Result<(), TestCaseError> {
        prop_assert!(
            [OK, WARNING, DISCARD, ERROR].contains(&status),
            "{what}: status {status} (fmi2Fatal or unknown)"
        );
        if status == ERROR {
            let log = messages(self.env);
            prop_assert!(
                log.len() > logged_before && !log.last().unwrap().message.is_empty(),
                "{what}: fmi2Error without a log message"
            );
        }
        Ok(())
    }

    fn outputs_finite(&self) -> Result<(), TestCaseError> {
        for v in VARIABLES.iter() {
            if let Access::RealOutput(_) = v.access {
                let mut x = f64::NAN;
                let s = unsafe { fmi2GetReal(self.c, &v.vr, 1, &mut x) };
                prop_assert_eq!(s, OK);
                prop_assert!(x.is_finite(), "{} = {}", v.name, x);
            }
        }
        Ok(())
    }

    fn run(&mut self, a: &Action) -> Result<(), TestCaseError> {
        let before = messages(self.env).len();
        let what = format!("{a:?}");
        let s = unsafe {
            match *a {
                Action::Setup(t) => {
                    let s = fmi2SetupExperiment(self.c, 0, 0.0, t, 0, 0.0);
                    if s == OK {
                        self.time = t;
                    }
                    s
                }
                Action::Enter => fmi2EnterInitializationMode(self.c),
                Action::Exit => fmi2ExitInitializationMode(self.c),
                Action::SetReal(vr, x) => fmi2SetReal(self.c, &vr, 1, &x),
                Action::SetInteger(vr, x) => fmi2SetInteger(self.c, &vr, 1, &x),
                Action::SetBoolean(vr, x) => {
                    let b = x as fmi2Boolean;
                    fmi2SetBoolean(self.c, &vr, 1, &b)
                }
                Action::Get(vr) => {
                    let mut x = 0.0;
                    let mut i = 0;
                    let s = fmi2GetReal(self.c, &vr, 1, &mut x);
                    self.check(&what, s, before)?;
                    fmi2GetInteger(self.c, &vr, 1, &mut i)
                }
                Action::Step(offset, h) => {
                    let s = fmi2DoStep(self.c, self.time + offset, h, 1);
                    if s == OK {
                        self.time += h;
                        self.check(&what, s, before)?;
                        self.outputs_finite()?;
                    }
                    s
                }
                Action::Terminate => fmi2Terminate(self.c),
                Action::Reset => {
                    let s = fmi2Reset(self.c);
                    if s == OK {
                        self.time = 0.0;
                    }
                    s
                }
                Action::SaveState => fmi2GetFMUstate(self.c, &mut self.state),
                Action::RestoreState => {
                    if self.state.is_null() {
                        return Ok(());
                    }
                    let mut t = 0.0;
                    let s = fmi2SetFMUstate(self.c, self.state);
                    if s == OK
                        && fmi2GetRealStatus(self.c, fmi2StatusKind_fmi2LastSuccessfulTime, &mut t)
                            == OK
                    {
                        self.time = t;
                    }
                    s
                }
                Action::RoundTripState => {
                    if self.state.is_null() {
                        return Ok(());
                    }
                    let mut size = 0;
                    let s = fmi2SerializedFMUstateSize(self.c, self.state, &mut size);
                    if s != OK {
                        s
                    } else {
                        let mut bytes = vec![0u8; size];
                        let s = fmi2SerializeFMUstate(
                            self.c,
                            self.state,
                            bytes.as_mut_ptr() as *mut fmi2Byte,
                            size,
                        );
                        self.check(&what, s, before)?;
                        fmi2DeSerializeFMUstate(
                            self.c,
                            bytes.as_ptr() as *const fmi2Byte,
                            size,
                            &mut self.state,
                        )
                    }
                }
            }
        };
        self.check(&what, s, before)
    }
}

#[test]
fn fuzzed_call_sequences_never_panic_and_log_every_error() {
    let mut runner = seeded_runner("fuzz_controller::sequences", 14, 96);
    let env = std::cell::Cell::new(10_000);
    runner
        .run(&proptest::collection::vec(action(), 1..80), |actions| {
            env.set(env.get() + 1);
            let mut h = Harness::new(env.get());
            // Most cases start initialised with plausible measurements, so the steps reach the
            // solver and the estimator.
            unsafe {
                fmi2SetupExperiment(h.c, 0, 0.0, 0.0, 0, 0.0);
                fmi2EnterInitializationMode(h.c);
                fmi2ExitInitializationMode(h.c);
            }
            for (name, x) in [
                ("soc_b", 0.7),
                ("v_sc", 550.0),
                ("i_cell", 1.0),
                ("v_cell", 3.9),
                ("v_b", 380.0),
            ] {
                let vr = VARIABLES.iter().find(|v| v.name == name).unwrap().vr;
                unsafe { fmi2SetReal(h.c, &vr, 1, &x) };
            }
            for a in &actions {
                h.run(a)?;
            }
            Ok(())
        })
        .unwrap();
}

#[test]
fn damaged_fmu_state_bytes_are_refused_or_restore_a_working_controller() {
    let h = Harness::new(20_000);
    unsafe {
        fmi2SetupExperiment(h.c, 0, 0.0, 0.0, 0, 0.0);
        fmi2EnterInitializationMode(h.c);
        fmi2ExitInitializationMode(h.c);
    }
    for (name, x) in [
        ("soc_b", 0.7),
        ("v_sc", 550.0),
        ("i_cell", 1.0),
        ("v_cell", 3.9),
        ("v_b", 380.0),
    ] {
        let vr = VARIABLES.iter().find(|v| v.name == name).unwrap().vr;
        unsafe { fmi2SetReal(h.c, &vr, 1, &x) };
    }
    for k in 0..25 {
        assert_eq!(unsafe { fmi2DoStep(h.c, 0.2 * k as f64, 0.2, 1) }, OK);
    }
    let mut state: fmi2FMUstate = null_mut();
    let mut size = 0;
    unsafe {
        assert_eq!(fmi2GetFMUstate(h.c, &mut state), OK);
        assert_eq!(fmi2SerializedFMUstateSize(h.c, state, &mut size), OK);
    }
    let mut good = vec![0u8; size];
    unsafe {
        assert_eq!(
            fmi2SerializeFMUstate(h.c, state, good.as_mut_ptr() as *mut fmi2Byte, size),
            OK
        );
    }
    let mut runner = seeded_runner("fuzz_controller::state_bytes", 41, 300);
    let (refused, accepted) = (std::cell::Cell::new(0u32), std::cell::Cell::new(0u32));
    runner
        .run(
            &(
                proptest::collection::vec((0..size, any::<u8>()), 0..6),
                prop_oneof![6 => Just(size), 1 => 0..size, 1 => size..size + 64],
            ),
            |(flips, len)| {
                let mut bytes = good.clone();
                bytes.resize(len, 0xA5);
                for (i, b) in flips {
                    if i < bytes.len() {
                        bytes[i] ^= b.max(1);
                    }
                }
                let before = messages(h.env).len();
                let mut s: fmi2FMUstate = null_mut();
                let st = unsafe {
                    fmi2DeSerializeFMUstate(
                        h.c,
                        bytes.as_ptr() as *const fmi2Byte,
                        bytes.len(),
                        &mut s,
                    )
                };
                h.check("deserialize", st, before)?;
                if st == OK {
                    let before = messages(h.env).len();
                    let st = unsafe { fmi2SetFMUstate(h.c, s) };
                    h.check("set state", st, before)?;
                    if st == OK {
                        accepted.set(accepted.get() + 1);
                        let mut t = 0.0;
                        unsafe {
                            fmi2GetRealStatus(h.c, fmi2StatusKind_fmi2LastSuccessfulTime, &mut t)
                        };
                        let before = messages(h.env).len();
                        let st = unsafe { fmi2DoStep(h.c, t, 0.2, 1) };
                        h.check("step after restore", st, before)?;
                        if st == OK {
                            h.outputs_finite()?;
                        }
                    } else {
                        refused.set(refused.get() + 1);
                    }
                    unsafe { fmi2FreeFMUstate(h.c, &mut s) };
                } else {
                    refused.set(refused.get() + 1);
                }
                // Back to a usable instance for the next case.
                unsafe {
                    fmi2Reset(h.c);
                    fmi2SetupExperiment(h.c, 0, 0.0, 0.0, 0, 0.0);
                    fmi2EnterInitializationMode(h.c);
                    fmi2ExitInitializationMode(h.c);
                }
                Ok(())
            },
        )
        .unwrap();
    let (refused, accepted) = (refused.get(), accepted.get());
    println!("damaged states: {refused} refused, {accepted} accepted and stepped");
    assert!(
        refused > 0 && accepted > 0,
        "{refused} refused, {accepted} accepted"
    );
    unsafe { fmi2FreeFMUstate(h.c, &mut state) };
}
