//! The plant's FMI 3.0 functions under random call sequences (proptest, a fixed printed seed):
//! initialization, stepping, the getters and setters of every type (with unknown, read-only and
//! wrongly typed value references, `nValues` that do not match), FMU states taken, restored,
//! serialized and freed, functions the FMU does not provide, debug logging — in every state.
//! With `HESS_FUZZ_SO` the calls go to the packaged binary (see `e2e::plant_abi`).
//!
//! An independent model of the FMI 3.0 Co-Simulation state machine (without Event Mode) is the
//! oracle. Invariants:
//! - no crash, never `fmi3Fatal`; every status is the oracle's (a step with legal arguments may
//!   be `fmi3OK` or `fmi3Discard`: the physics decides);
//! - every `fmi3Error` is logged through `logMessage`, naming the FMI 3.0 function;
//! - `time` (the independent variable) is the oracle's clock, bit for bit, after every call;
//! - after `fmi3Reset`, a normal run gives, bit for bit, what a fresh instance gives.
//!
//! Directed cases cover the refused instantiations and an FMI 2.0 instance handed to FMI 3.0.

use std::ffi::{CString, c_void};
use std::ptr::{null, null_mut};

use e2e::plant_abi::*;
use e2e::{messages, record_log3};
use fmi2_sys::*;
use fmi3_sys::*;
use hess_plant::fmi::variables::{Access, VARIABLES, guid};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;

const OK: fmi3Status = fmi3Status_fmi3OK;
const DISCARD: fmi3Status = fmi3Status_fmi3Discard;
const ERROR: fmi3Status = fmi3Status_fmi3Error;
const TIME: u32 = 1_000_000;
const I_B: u32 = 0;
const SOC_B_START: u32 = 140;
const SEED: u32 = 151;

/// The FMI 3.0 CS states (Step Mode after a discarded step is `StepFailed`).
#[derive(Clone, Copy, Debug, PartialEq)]
enum M {
    Instantiated,
    Init,
    Step,
    StepFailed,
    Terminated,
    Error,
}
use M::*;

const SETTERS: &[M] = &[Instantiated, Init, Step];
const GETTERS: &[M] = &[Init, Step, StepFailed, Terminated, Error];

#[derive(Clone, Debug)]
enum A {
    EnterInit(f64),
    ExitInit,
    Step { off_clock: bool, h: f64 },
    Terminate,
    Reset,
    SetInput(f64),
    SetParameter(f64),
    SetOutputOrTime(bool),
    GetOutputs,
    GetTime,
    CountMismatch,
    GetInt32,
    SetInt32(i32),
    WrongType(u8),
    GetState,
    SetState(usize),
    FreeState(usize),
    Serialize(usize),
    ForeignState,
    NotProvided(u8),
    Logging(bool),
}

fn real() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(0.0),
        Just(30.0),
        Just(-250.0),
        Just(1e30),
        Just(f64::NAN),
        Just(f64::INFINITY),
        -200.0..200.0f64,
    ]
}

fn action() -> impl Strategy<Value = A> {
    prop_oneof![
        3 => prop_oneof![Just(0.0), Just(10.0), Just(-5.0), Just(f64::NAN), Just(f64::INFINITY)]
            .prop_map(A::EnterInit),
        3 => Just(A::ExitInit),
        6 => (any::<bool>(), prop_oneof![Just(0.2), Just(1.0), Just(5.0), Just(0.0), Just(-1.0),
                Just(f64::NAN), Just(f64::INFINITY), Just(1e308)])
            .prop_map(|(b, h)| A::Step { off_clock: b && h == 1.0, h }),
        1 => Just(A::Terminate),
        1 => Just(A::Reset),
        4 => real().prop_map(A::SetInput),
        2 => prop_oneof![Just(0.5), Just(0.8), Just(5.0), Just(-1.0), Just(f64::NAN)]
            .prop_map(A::SetParameter),
        1 => any::<bool>().prop_map(A::SetOutputOrTime),
        3 => Just(A::GetOutputs),
        2 => Just(A::GetTime),
        1 => Just(A::CountMismatch),
        1 => Just(A::GetInt32),
        1 => any::<i32>().prop_map(A::SetInt32),
        1 => (0u8..4).prop_map(A::WrongType),
        2 => Just(A::GetState),
        2 => any::<usize>().prop_map(A::SetState),
        1 => any::<usize>().prop_map(A::FreeState),
        1 => any::<usize>().prop_map(A::Serialize),
        1 => Just(A::ForeignState),
        1 => (0u8..3).prop_map(A::NotProvided),
        1 => any::<bool>().prop_map(A::Logging),
    ]
}

/// One FMI 3.0 instance, its environment (which tells its log records apart) and the oracle.
struct Fmu {
    c: fmi3Instance,
    env: usize,
    mode: M,
    time: f64,
    /// The FMU states handed out, with the mode and time they captured.
    states: Vec<(fmi3FMUState, M, f64)>,
    calls: u64,
}

fn instantiate(env: usize) -> fmi3Instance {
    let token = CString::new(guid()).unwrap();
    unsafe {
        fmi3InstantiateCoSimulation(
            c"fuzz3".as_ptr(),
            token.as_ptr(),
            null(),
            false,
            false,
            false,
            false,
            null(),
            0,
            env as *mut c_void,
            Some(record_log3),
            None,
        )
    }
}

fn outputs() -> Vec<u32> {
    VARIABLES
        .iter()
        .filter(|v| matches!(v.access, Access::RealOutput { .. }))
        .map(|v| v.vr)
        .collect()
}

impl Fmu {
    fn new(env: usize) -> Self {
        let c = instantiate(env);
        assert!(
            !c.is_null(),
            "fmi3InstantiateCoSimulation refused a valid call"
        );
        Fmu {
            c,
            env,
            mode: Instantiated,
            time: 0.0,
            states: Vec::new(),
            calls: 0,
        }
    }

    fn in_(&self, allowed: &[M]) -> bool {
        allowed.contains(&self.mode)
    }

    /// Run `call`, check its status against `expected` and the logging of a refusal, and move
    /// the oracle to `Error` on one.
    fn expect(
        &mut self,
        function: &str,
        expected: &[fmi3Status],
        call: impl FnOnce(&mut Self) -> fmi3Status,
    ) -> Result<fmi3Status, TestCaseError> {
        let logged = messages(self.env).len();
        let st = call(self);
        self.calls += 1;
        prop_assert!(
            expected.contains(&st),
            "{function} in {:?}: status {st}, expected one of {expected:?}",
            self.mode
        );
        if st == ERROR {
            let log = messages(self.env);
            prop_assert!(
                log.len() > logged
                    && log[logged..]
                        .iter()
                        .any(|r| r.message.starts_with(function)),
                "{function}: fmi3Error without a log line naming it: {:?}",
                &log[logged..]
            );
            self.mode = Error;
        }
        Ok(st)
    }

    fn status(ok: bool) -> &'static [fmi3Status] {
        if ok { &[OK] } else { &[ERROR] }
    }

    fn set_f64(&mut self, vr: u32, v: f64) -> fmi3Status {
        unsafe { fmi3SetFloat64(self.c, &vr, 1, &v, 1) }
    }

    fn act(&mut self, a: &A) -> Result<(), TestCaseError> {
        match *a {
            A::EnterInit(start) => {
                let ok = self.mode == Instantiated && start.is_finite();
                let st = self.expect(
                    "fmi3EnterInitializationMode",
                    Self::status(ok),
                    |f| unsafe { fmi3EnterInitializationMode(f.c, false, 0.0, start, false, 0.0) },
                )?;
                if st == OK {
                    (self.mode, self.time) = (Init, start);
                }
            }
            A::ExitInit => {
                let st = self.expect(
                    "fmi3ExitInitializationMode",
                    Self::status(self.mode == Init),
                    |f| unsafe { fmi3ExitInitializationMode(f.c) },
                )?;
                if st == OK {
                    self.mode = Step;
                }
            }
            A::Step { off_clock, h } => self.step(off_clock, h)?,
            A::Terminate => {
                let st = self.expect(
                    "fmi3Terminate",
                    Self::status(self.in_(&[Step, StepFailed])),
                    |f| unsafe { fmi3Terminate(f.c) },
                )?;
                if st == OK {
                    self.mode = Terminated;
                }
            }
            A::Reset => {
                self.expect("fmi3Reset", &[OK], |f| unsafe { fmi3Reset(f.c) })?;
                (self.mode, self.time) = (Instantiated, 0.0);
            }
            A::SetInput(v) => {
                let ok = self.in_(SETTERS) && v.is_finite();
                self.expect("fmi3SetFloat64", Self::status(ok), |f| f.set_f64(I_B, v))?;
            }
            A::SetParameter(v) => {
                // Fixed: settable until initialization mode is left, within [0, 1].
                let ok = self.in_(&[Instantiated, Init]) && (0.0..=1.0).contains(&v);
                self.expect("fmi3SetFloat64", Self::status(ok), |f| {
                    f.set_f64(SOC_B_START, v)
                })?;
            }
            A::SetOutputOrTime(time) => {
                let vr = if time { TIME } else { outputs()[0] };
                self.expect("fmi3SetFloat64", &[ERROR], |f| f.set_f64(vr, 1.0))?;
            }
            A::GetOutputs => {
                let vrs = outputs();
                let mut out = vec![0.0; vrs.len()];
                self.expect(
                    "fmi3GetFloat64",
                    Self::status(self.in_(GETTERS)),
                    |f| unsafe {
                        fmi3GetFloat64(f.c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr(), out.len())
                    },
                )?;
            }
            A::GetTime => {
                let mut t = 0.0;
                self.expect(
                    "fmi3GetFloat64",
                    Self::status(self.in_(GETTERS)),
                    |f| unsafe { fmi3GetFloat64(f.c, &TIME, 1, &mut t, 1) },
                )?;
            }
            A::CountMismatch => {
                let vrs = [I_B, TIME];
                let mut out = [0.0; 3];
                self.expect("fmi3GetFloat64", &[ERROR], |f| unsafe {
                    fmi3GetFloat64(f.c, vrs.as_ptr(), 2, out.as_mut_ptr(), 3)
                })?;
            }
            A::GetInt32 => {
                let mut v = 0;
                self.expect(
                    "fmi3GetInt32",
                    Self::status(self.in_(GETTERS)),
                    |f| unsafe { fmi3GetInt32(f.c, &SEED, 1, &mut v, 1) },
                )?;
            }
            A::SetInt32(v) => {
                let ok = self.in_(&[Instantiated, Init]);
                self.expect("fmi3SetInt32", Self::status(ok), |f| unsafe {
                    fmi3SetInt32(f.c, &SEED, 1, &v, 1)
                })?;
            }
            A::WrongType(k) => self.wrong_type(k)?,
            A::GetState | A::SetState(_) | A::FreeState(_) | A::Serialize(_) | A::ForeignState => {
                self.fmu_state(a)?
            }
            A::NotProvided(k) => {
                let (name, call): (&str, fn(fmi3Instance) -> fmi3Status) = match k {
                    0 => ("fmi3EnterEventMode", |c| unsafe { fmi3EnterEventMode(c) }),
                    1 => ("fmi3SetTime", |c| unsafe { fmi3SetTime(c, 1.0) }),
                    _ => ("fmi3GetClock", |c| unsafe {
                        let mut clock = false;
                        fmi3GetClock(c, &I_B, 1, &mut clock)
                    }),
                };
                self.expect(name, &[ERROR], |f| call(f.c))?;
            }
            A::Logging(known) => {
                let category = if known {
                    c"logEvents"
                } else {
                    c"logNoSuchCategory"
                };
                let cats = [category.as_ptr()];
                self.expect("fmi3SetDebugLogging", Self::status(known), |f| unsafe {
                    fmi3SetDebugLogging(f.c, true, 1, cats.as_ptr())
                })?;
            }
        }
        self.check_time()
    }

    /// The FMU-state calls: take, restore, free, serialize (a restored state brings back the
    /// mode and time it captured), and a foreign pointer.
    fn fmu_state(&mut self, a: &A) -> Result<(), TestCaseError> {
        match *a {
            A::GetState => {
                let mut s: fmi3FMUState = null_mut();
                self.expect("fmi3GetFMUState", &[OK], |f| unsafe {
                    fmi3GetFMUState(f.c, &mut s)
                })?;
                prop_assert!(!s.is_null());
                self.states.push((s, self.mode, self.time));
            }
            A::SetState(i) if !self.states.is_empty() => {
                let (s, mode, time) = self.states[i % self.states.len()];
                self.expect("fmi3SetFMUState", &[OK], |f| unsafe {
                    fmi3SetFMUState(f.c, s)
                })?;
                (self.mode, self.time) = (mode, time);
            }
            A::FreeState(i) if !self.states.is_empty() => {
                let (mut s, _, _) = self.states.remove(i % self.states.len());
                self.expect("fmi3FreeFMUState", &[OK], |f| unsafe {
                    fmi3FreeFMUState(f.c, &mut s)
                })?;
                prop_assert!(s.is_null(), "fmi3FreeFMUState left the pointer set");
            }
            A::Serialize(i) if !self.states.is_empty() => self.serialize(i)?,
            A::SetState(_) | A::FreeState(_) | A::Serialize(_) => {}
            A::ForeignState => {
                let foreign = 0xdead_beef_usize as fmi3FMUState;
                self.expect("fmi3SetFMUState", &[ERROR], |f| unsafe {
                    fmi3SetFMUState(f.c, foreign)
                })?;
            }
            _ => unreachable!("not an FMU-state action"),
        }
        Ok(())
    }

    fn step(&mut self, off_clock: bool, h: f64) -> Result<(), TestCaseError> {
        let t = if off_clock {
            self.time + 1.0
        } else {
            self.time
        };
        let on_clock = (t - self.time).abs() <= 1e-9 * self.time.abs().max(1.0);
        let legal =
            self.mode == Step && h.is_finite() && h > 0.0 && on_clock && (t + h).is_finite();
        let expected: &[fmi3Status] = if legal { &[OK, DISCARD] } else { &[ERROR] };
        let (mut event, mut terminate, mut early, mut last) = (true, false, true, f64::NAN);
        let st = self.expect("fmi3DoStep", expected, |f| unsafe {
            fmi3DoStep(
                f.c,
                t,
                h,
                true,
                &mut event,
                &mut terminate,
                &mut early,
                &mut last,
            )
        })?;
        match st {
            OK => self.time = t + h,
            DISCARD => self.mode = StepFailed,
            _ => return Ok(()),
        }
        prop_assert!(!event && !early, "eventHandlingNeeded or earlyReturn set");
        prop_assert_eq!(terminate, st == DISCARD, "terminateSimulation");
        prop_assert_eq!(last.to_bits(), self.time.to_bits(), "lastSuccessfulTime");
        Ok(())
    }

    /// `time` where a getter is legal (elsewhere the call itself would be the error).
    fn check_time(&mut self) -> Result<(), TestCaseError> {
        if !self.in_(GETTERS) {
            return Ok(());
        }
        let mut t = f64::NAN;
        let expected = Self::status(self.in_(GETTERS));
        let st = self.expect("fmi3GetFloat64", expected, |f| unsafe {
            fmi3GetFloat64(f.c, &TIME, 1, &mut t, 1)
        })?;
        if st == OK {
            prop_assert_eq!(
                t.to_bits(),
                self.time.to_bits(),
                "time {} vs the oracle's {}",
                t,
                self.time
            );
        }
        Ok(())
    }

    /// The plant has no Int64 (Enumeration), Boolean or String variables: each is refused.
    fn wrong_type(&mut self, k: u8) -> Result<(), TestCaseError> {
        match k {
            0 => self.expect("fmi3GetInt64", &[ERROR], |f| unsafe {
                let mut v = 0i64;
                fmi3GetInt64(f.c, &SEED, 1, &mut v, 1)
            }),
            1 => self.expect("fmi3SetInt64", &[ERROR], |f| unsafe {
                fmi3SetInt64(f.c, &SEED, 1, &7, 1)
            }),
            2 => self.expect("fmi3GetBoolean", &[ERROR], |f| unsafe {
                let mut b = false;
                fmi3GetBoolean(f.c, &I_B, 1, &mut b, 1)
            }),
            _ => self.expect("fmi3GetString", &[ERROR], |f| unsafe {
                let mut s: fmi3String = null();
                fmi3GetString(f.c, &I_B, 1, &mut s, 1)
            }),
        }
        .map(|_| ())
    }

    /// Serialize one of the states and deserialize it into a new one (same mode and time).
    fn serialize(&mut self, i: usize) -> Result<(), TestCaseError> {
        let (s, mode, time) = self.states[i % self.states.len()];
        let mut size = 0;
        self.expect("fmi3SerializedFMUStateSize", &[OK], |f| unsafe {
            fmi3SerializedFMUStateSize(f.c, s, &mut size)
        })?;
        let mut bytes = vec![0u8; size];
        self.expect("fmi3SerializeFMUState", &[OK], |f| unsafe {
            fmi3SerializeFMUState(f.c, s, bytes.as_mut_ptr(), size)
        })?;
        let mut copy: fmi3FMUState = null_mut();
        self.expect("fmi3DeserializeFMUState", &[OK], |f| unsafe {
            fmi3DeserializeFMUState(f.c, bytes.as_ptr(), size, &mut copy)
        })?;
        self.states.push((copy, mode, time));
        Ok(())
    }

    /// A normal run: initialization, an input, three steps; the outputs after them.
    fn normal_run(&mut self) -> Result<Vec<f64>, TestCaseError> {
        self.act(&A::EnterInit(0.0))?;
        self.act(&A::SetInput(30.0))?;
        self.act(&A::ExitInit)?;
        for _ in 0..3 {
            self.act(&A::Step {
                off_clock: false,
                h: 1.0,
            })?;
        }
        let vrs = outputs();
        let mut out = vec![0.0; vrs.len()];
        let st =
            unsafe { fmi3GetFloat64(self.c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr(), out.len()) };
        prop_assert_eq!(st, OK);
        Ok(out)
    }
}

impl Drop for Fmu {
    fn drop(&mut self) {
        unsafe { fmi3FreeInstance(self.c) };
    }
}

fn run_case(actions: &[A], env: usize, fresh: &[f64]) -> Result<u64, TestCaseError> {
    let mut fmu = Fmu::new(env);
    for a in actions {
        fmu.act(a)?;
    }
    fmu.act(&A::Reset)?;
    let after_reset = fmu.normal_run()?;
    let same = after_reset
        .iter()
        .zip(fresh)
        .all(|(a, b)| a.to_bits() == b.to_bits());
    prop_assert!(
        same,
        "after fmi3Reset a normal run differs from a fresh instance's: {:?} vs {:?}",
        after_reset,
        fresh
    );
    Ok(fmu.calls)
}

#[test]
fn random_fmi3_call_sequences_follow_the_state_machine() {
    if let Some(so) = loaded_so() {
        println!("fuzz_fmi3: calling {}", so.display());
    }
    let fresh = Fmu::new(1).normal_run().expect("a fresh instance runs");
    let mut runner = e2e::seed::seeded_runner(
        "random_fmi3_call_sequences_follow_the_state_machine",
        20261225,
        cases(),
    );
    let calls = std::cell::Cell::new(0u64);
    let env = std::cell::Cell::new(2usize);
    runner
        .run(&prop::collection::vec(action(), 1..200), |actions| {
            env.set(env.get() + 1);
            calls.set(calls.get() + run_case(&actions, env.get(), &fresh)?);
            Ok(())
        })
        .unwrap();
    println!(
        "fuzz_fmi3: {} FMI 3.0 calls in {} sequences",
        calls.get(),
        cases()
    );
    assert!(
        calls.get() > 10 * cases() as u64,
        "the sequences made too few calls"
    );
}

fn cases() -> u32 {
    std::env::var("HESS_FUZZ_FMI3_CASES")
        .ok()
        .map(|s| s.parse().expect("HESS_FUZZ_FMI3_CASES is a number"))
        .unwrap_or(512)
}

#[test]
fn refused_instantiations_return_null_and_say_why() {
    let token = CString::new(guid()).unwrap();
    let make = |env: usize, name: *const i8, token: *const i8, event_mode: bool| unsafe {
        fmi3InstantiateCoSimulation(
            name,
            token,
            null(),
            false,
            false,
            event_mode,
            false,
            null(),
            0,
            env as *mut c_void,
            Some(record_log3),
            None,
        )
    };
    let cases: [(usize, *const i8, *const i8, bool, &str); 4] = [
        (
            9001,
            c"x".as_ptr(),
            c"{wrong}".as_ptr(),
            false,
            "instantiationToken {wrong} does not match",
        ),
        (
            9002,
            c"x".as_ptr(),
            null(),
            false,
            "instantiationToken is NULL",
        ),
        (9003, null(), token.as_ptr(), false, "instanceName is NULL"),
        (
            9004,
            c"x".as_ptr(),
            token.as_ptr(),
            true,
            "eventModeUsed must be false",
        ),
    ];
    for (env, name, token, event_mode, why) in cases {
        assert!(
            make(env, name, token, event_mode).is_null(),
            "{why}: not refused"
        );
        let log = messages(env);
        assert!(
            log.iter()
                .any(|r| r.message.starts_with("fmi3InstantiateCoSimulation: ")
                    && r.message.contains(why)),
            "{why}: {log:?}"
        );
    }
    let me = unsafe {
        fmi3InstantiateModelExchange(
            c"x".as_ptr(),
            token.as_ptr(),
            null(),
            false,
            false,
            9005 as *mut c_void,
            Some(record_log3),
        )
    };
    assert!(me.is_null());
    assert!(
        messages(9005)
            .iter()
            .any(|r| r.message.contains("Co-Simulation only"))
    );
}

#[test]
fn an_fmi2_instance_is_refused_by_the_fmi3_functions() {
    let callbacks = e2e::callbacks(9100);
    let token = CString::new(guid()).unwrap();
    let c = unsafe {
        fmi2Instantiate(
            c"two".as_ptr(),
            fmi2Type_fmi2CoSimulation,
            token.as_ptr(),
            null(),
            &callbacks,
            0,
            0,
        )
    };
    assert!(!c.is_null());
    let st = unsafe { fmi3EnterInitializationMode(c, false, 0.0, 0.0, false, 0.0) };
    assert_eq!(st, ERROR);
    assert!(
        messages(9100)
            .iter()
            .any(|r| r.message.contains("made by fmi2Instantiate")),
        "{:?}",
        messages(9100)
    );
    unsafe { fmi2FreeInstance(c) };
}
