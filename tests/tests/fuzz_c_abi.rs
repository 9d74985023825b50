//! The plant's exported C functions under random call sequences (proptest): every FMI 2.0 CS
//! function, in random order, with random arguments (NaN, ±inf, huge, tiny and negative values,
//! NULL pointers, unknown value references, foreign component and FMU-state pointers), in every
//! state of the state machine.
//!
//! An independent model of the FMI 2.0 Co-Simulation state machine is the oracle. Invariants:
//! - no crash, no panic (a caught panic would show as `fmi2Fatal`, which is never allowed);
//! - every status is one the standard allows for that call in the model's state ([`legal_states`],
//!   [`legal_statuses`]; an illegal call must be refused with `fmi2Error`), and calls whose
//!   arguments are all valid succeed;
//! - every `fmi2Error` / `fmi2Discard` is reported through the logger (a refusal never goes silent);
//! - `fmi2Reset` brings the instance back: a normal initialisation and a few steps then give,
//!   bit for bit, what a freshly instantiated FMU gives;
//! - outputs are finite whenever every value the FMU accepted is finite and of moderate magnitude
//!   (0 or 1e-30 ≤ |x| ≤ 1e30). Beyond that, IEEE overflow is legitimate (for example
//!   `p_b = v_b · i_b` with `i_b = 1e300 A`), so such runs only check statuses.
//!
//! Every (function, state) pair is exercised first by a directed case (coverage by construction),
//! then at least 100 000 FMI calls in random sequences from a fixed, printed seed
//! (`HESS_TEST_SEED` picks another; `tools/seed_sweep.sh` runs 20).

use std::collections::BTreeSet;
use std::ffi::{CStr, CString, c_char};
use std::ptr::{null, null_mut};

use e2e::plant_abi::*;
use e2e::{callbacks, messages};
use fmi2_sys::*;
use hess_plant::fmi::variables::{Access, VARIABLES, guid};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;

const OK: fmi2Status = fmi2Status_fmi2OK;
const WARNING: fmi2Status = fmi2Status_fmi2Warning;
const DISCARD: fmi2Status = fmi2Status_fmi2Discard;
const ERROR: fmi2Status = fmi2Status_fmi2Error;

const CASES: u32 = 1024;
const MAX_ACTIONS: usize = 640;
const MIN_CALLS: u64 = 100_000;

// ---------------------------------------------------------------------------------------------
// The standard: FMI 2.0.4 §4.2.4, the Co-Simulation state machine, written out as a table.

/// States of an instance as the standard names them (stepInProgress/stepCanceled cannot occur:
/// this FMU's fmi2DoStep is synchronous; fatal must never occur).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum S {
    Instantiated,
    InitializationMode,
    StepComplete,
    StepFailed,
    Terminated,
    Error,
}
use S::*;

const ALL_STATES: [S; 6] = [
    Instantiated,
    InitializationMode,
    StepComplete,
    StepFailed,
    Terminated,
    Error,
];

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum F {
    SetDebugLogging,
    SetupExperiment,
    EnterInitializationMode,
    ExitInitializationMode,
    Terminate,
    Reset,
    GetReal,
    GetInteger,
    GetBoolean,
    GetString,
    SetReal,
    SetInteger,
    SetBoolean,
    SetString,
    GetFMUstate,
    SetFMUstate,
    FreeFMUstate,
    SerializedFMUstateSize,
    SerializeFMUstate,
    DeSerializeFMUstate,
    GetDirectionalDerivative,
    SetRealInputDerivatives,
    GetRealOutputDerivatives,
    DoStep,
    CancelStep,
    GetStatus,
    GetRealStatus,
    GetIntegerStatus,
    GetBooleanStatus,
    GetStringStatus,
    FreeInstance,
}

const ALL_FUNCTIONS: [F; 31] = [
    F::SetDebugLogging,
    F::SetupExperiment,
    F::EnterInitializationMode,
    F::ExitInitializationMode,
    F::Terminate,
    F::Reset,
    F::GetReal,
    F::GetInteger,
    F::GetBoolean,
    F::GetString,
    F::SetReal,
    F::SetInteger,
    F::SetBoolean,
    F::SetString,
    F::GetFMUstate,
    F::SetFMUstate,
    F::FreeFMUstate,
    F::SerializedFMUstateSize,
    F::SerializeFMUstate,
    F::DeSerializeFMUstate,
    F::GetDirectionalDerivative,
    F::SetRealInputDerivatives,
    F::GetRealOutputDerivatives,
    F::DoStep,
    F::CancelStep,
    F::GetStatus,
    F::GetRealStatus,
    F::GetIntegerStatus,
    F::GetBooleanStatus,
    F::GetStringStatus,
    F::FreeInstance,
];

/// States in which the standard allows the call (the "x" cells of the table in §4.2.4).
fn legal_states(f: F) -> &'static [S] {
    const EVERYWHERE: &[S] = &ALL_STATES;
    match f {
        // Allowed in every state but fatal (and stepInProgress for some, which cannot occur).
        F::SetDebugLogging
        | F::Reset
        | F::FreeInstance
        | F::GetFMUstate
        | F::SetFMUstate
        | F::FreeFMUstate
        | F::SerializedFMUstateSize
        | F::SerializeFMUstate
        | F::DeSerializeFMUstate => EVERYWHERE,
        F::SetupExperiment | F::EnterInitializationMode => &[Instantiated],
        F::ExitInitializationMode => &[InitializationMode],
        F::Terminate => &[StepComplete, StepFailed],
        F::GetReal | F::GetInteger | F::GetBoolean | F::GetString => &[
            InitializationMode,
            StepComplete,
            StepFailed,
            Terminated,
            Error,
        ],
        F::SetReal | F::SetInteger | F::SetBoolean | F::SetString => {
            &[Instantiated, InitializationMode, StepComplete]
        }
        F::GetDirectionalDerivative => &[
            InitializationMode,
            StepComplete,
            StepFailed,
            Terminated,
            Error,
        ],
        F::SetRealInputDerivatives => &[Instantiated, InitializationMode, StepComplete],
        F::GetRealOutputDerivatives => &[StepComplete, StepFailed, Terminated, Error],
        F::DoStep => &[StepComplete],
        // Only in stepInProgress, which this synchronous FMU never enters.
        F::CancelStep => &[],
        F::GetStatus
        | F::GetRealStatus
        | F::GetIntegerStatus
        | F::GetBooleanStatus
        | F::GetStringStatus => &[StepComplete, StepFailed, Terminated],
    }
}

/// Statuses the standard allows for a call made in a legal state. `fmi2Pending` is never allowed
/// (the FMU does not declare `canRunAsynchronuously`), `fmi2Discard` only where the standard
/// gives it a meaning (a refused step; a status that is not available), `fmi2Fatal` never (the
/// FMU has no reason to give up on all its instances). A call in an illegal state may only
/// return `fmi2Error`.
fn legal_statuses(f: F) -> &'static [fmi2Status] {
    match f {
        // Unsupported by the capability flags: must be refused.
        F::GetDirectionalDerivative
        | F::SetRealInputDerivatives
        | F::GetRealOutputDerivatives
        | F::CancelStep => &[ERROR],
        F::DoStep
        | F::GetStatus
        | F::GetRealStatus
        | F::GetIntegerStatus
        | F::GetBooleanStatus
        | F::GetStringStatus => &[OK, WARNING, DISCARD, ERROR],
        _ => &[OK, WARNING, ERROR],
    }
}

// ---------------------------------------------------------------------------------------------
// Random calls

/// Which component pointer a call gets.
#[derive(Clone, Copy, Debug)]
enum Comp {
    Live,
    Null,
    /// The address of something that is not an instance.
    Foreign,
}

/// An `fmi2FMUstate*` argument (get, free, deserialize).
#[derive(Clone, Copy, Debug)]
enum StateOut {
    NullPointer,
    /// `*FMUstate == NULL`: a new state.
    Fresh,
    /// One of the states this instance handed out (index modulo their number).
    Existing(usize),
    Foreign,
}

/// An `fmi2FMUstate` argument (set, size, serialize).
#[derive(Clone, Copy, Debug)]
enum StateIn {
    Null,
    Existing(usize),
    Foreign,
}

#[derive(Clone, Debug)]
enum Bytes {
    /// A buffer serialized earlier by this instance (index modulo their number).
    Saved(usize),
    /// Random bytes (never a valid state).
    Random(Vec<u8>),
    /// NULL with a non-zero size.
    Null(usize),
}

#[derive(Clone, Copy, Debug)]
enum Buffer {
    Exact,
    Short(usize),
    Long(usize),
    Null,
}

#[derive(Clone, Copy, Debug)]
enum When {
    /// The FMU's current time (the only valid communication point).
    Now,
    /// Off by a relative amount (inside or outside the 1e-9 tolerance).
    Off(f64),
    Any(f64),
}

#[derive(Clone, Debug)]
enum Action {
    SetDebugLogging {
        comp: Comp,
        on: bool,
        categories: Option<Vec<Option<&'static str>>>,
    },
    SetupExperiment {
        comp: Comp,
        tolerance: (bool, f64),
        start: f64,
        stop: (bool, f64),
    },
    EnterInit(Comp),
    ExitInit(Comp),
    Terminate(Comp),
    Reset(Comp),
    GetReal {
        comp: Comp,
        vrs: Vec<u32>,
        vr_null: bool,
        out_null: bool,
    },
    GetOther {
        comp: Comp,
        kind: u8,
        vrs: Vec<u32>,
        vr_null: bool,
        out_null: bool,
    },
    SetReal {
        comp: Comp,
        vrs: Vec<u32>,
        values: Vec<f64>,
        vr_null: bool,
        value_null: bool,
    },
    SetInteger {
        comp: Comp,
        vrs: Vec<u32>,
        values: Vec<i32>,
        value_null: bool,
    },
    SetBoolean {
        comp: Comp,
        vrs: Vec<u32>,
        values: Vec<i32>,
    },
    SetString {
        comp: Comp,
        vrs: Vec<u32>,
        values: Vec<Option<String>>,
    },
    GetFMUstate(Comp, StateOut),
    SetFMUstate(Comp, StateIn),
    FreeFMUstate(Comp, StateOut),
    SerializedSize(Comp, StateIn, bool),
    Serialize(Comp, StateIn, Buffer),
    DeSerialize(Comp, Bytes, StateOut),
    Unsupported(Comp, u8),
    DoStep {
        comp: Comp,
        when: When,
        h: f64,
        no_set_prior: i32,
    },
    StatusQuery {
        comp: Comp,
        which: u8,
        kind: u32,
        value_null: bool,
    },
    Versions,
    /// The call that moves the model's state forward (so that every state is reached often):
    /// setup/enter/exit, a valid step (or, for `k % 8 == 0`, a step the physics must refuse),
    /// terminate, reset. `k` picks among the choices.
    Progress(u8),
    /// fmi2Instantiate with bad arguments (kind 0..5) or good ones (kind 5, then freed).
    Instantiate(u8),
}

/// Real values: plausible ones, special IEEE values, huge and tiny magnitudes of either sign.
fn any_real() -> impl Strategy<Value = f64> + Clone {
    prop_oneof![
        6 => -300.0..300.0f64,
        2 => 0.0..2.0f64,
        2 => (any::<bool>(), -40i32..40, 1.0..10.0f64)
            .prop_map(|(neg, e, m)| if neg { -m } else { m } * 10f64.powi(e)),
        2 => prop::sample::select(vec![
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MAX,
            -f64::MAX,
            f64::MIN_POSITIVE,
            5e-324,
            -0.0,
            0.0,
            1.0,
            -1.0,
            1e300,
            -1e300,
        ]),
        1 => any::<f64>(),
    ]
}

fn real_vrs() -> Vec<u32> {
    VARIABLES
        .iter()
        .filter(|v| !matches!(v.access, Access::IntegerParameter { .. }))
        .map(|v| v.vr)
        .collect()
}

/// Value references: the plant's own (inputs, outputs, parameters, the Integer seed) and unknown ones.
fn any_vr() -> impl Strategy<Value = u32> + Clone {
    let known: Vec<u32> = VARIABLES.iter().map(|v| v.vr).collect();
    prop_oneof![
        6 => prop::sample::select(known),
        3 => prop::sample::select(vec![0u32, 1, 0, 1, 140, 142, 151]),
        1 => prop::sample::select(vec![2u32, 9, 29, 99, 152, 162, 1000, u32::MAX]),
        1 => any::<u32>(),
    ]
}

fn comp() -> impl Strategy<Value = Comp> + Clone {
    prop_oneof![30 => Just(Comp::Live), 1 => Just(Comp::Null), 1 => Just(Comp::Foreign)]
}

fn state_out() -> impl Strategy<Value = StateOut> + Clone {
    prop_oneof![
        1 => Just(StateOut::NullPointer),
        4 => Just(StateOut::Fresh),
        4 => any::<usize>().prop_map(StateOut::Existing),
        1 => Just(StateOut::Foreign),
    ]
}

fn state_in() -> impl Strategy<Value = StateIn> + Clone {
    prop_oneof![
        1 => Just(StateIn::Null),
        8 => any::<usize>().prop_map(StateIn::Existing),
        1 => Just(StateIn::Foreign),
    ]
}

fn category() -> impl Strategy<Value = Option<&'static str>> + Clone {
    prop_oneof![
        8 => prop::sample::select(vec![
            "logEvents",
            "logStatusWarning",
            "logStatusDiscard",
            "logStatusError",
            "logStatusFatal",
            "logAll",
        ])
        .prop_map(Some),
        1 => Just(Some("noSuchCategory")),
        1 => Just(None),
    ]
}

fn action() -> impl Strategy<Value = Action> {
    let vrs = prop::collection::vec(any_vr(), 0..5);
    prop_oneof![
        2 => (comp(), any::<bool>(), prop::option::weighted(0.8, prop::collection::vec(category(), 0..3)))
            .prop_map(|(comp, on, categories)| Action::SetDebugLogging { comp, on, categories }),
        4 => (comp(), (any::<bool>(), any_real()), prop_oneof![3 => Just(0.0), 2 => any_real()], (any::<bool>(), any_real()))
            .prop_map(|(comp, tolerance, start, stop)| Action::SetupExperiment { comp, tolerance, start, stop }),
        6 => comp().prop_map(Action::EnterInit),
        6 => comp().prop_map(Action::ExitInit),
        2 => comp().prop_map(Action::Terminate),
        2 => comp().prop_map(Action::Reset),
        6 => (comp(), vrs.clone(), prop::bool::weighted(0.05), prop::bool::weighted(0.05))
            .prop_map(|(comp, vrs, vr_null, out_null)| Action::GetReal { comp, vrs, vr_null, out_null }),
        2 => (comp(), 0u8..3, vrs.clone(), prop::bool::weighted(0.05), prop::bool::weighted(0.05))
            .prop_map(|(comp, kind, vrs, vr_null, out_null)| Action::GetOther { comp, kind, vrs, vr_null, out_null }),
        8 => (comp(), prop::collection::vec((any_vr(), any_real()), 0..4), prop::bool::weighted(0.05), prop::bool::weighted(0.05))
            .prop_map(|(comp, pairs, vr_null, value_null)| {
                let (vrs, values) = pairs.into_iter().unzip();
                Action::SetReal { comp, vrs, values, vr_null, value_null }
            }),
        2 => (comp(), prop::collection::vec((any_vr(), any::<i32>()), 0..3), prop::bool::weighted(0.05))
            .prop_map(|(comp, pairs, value_null)| {
                let (vrs, values) = pairs.into_iter().unzip();
                Action::SetInteger { comp, vrs, values, value_null }
            }),
        1 => (comp(), prop::collection::vec((any_vr(), any::<i32>()), 0..3))
            .prop_map(|(comp, pairs)| {
                let (vrs, values) = pairs.into_iter().unzip();
                Action::SetBoolean { comp, vrs, values }
            }),
        1 => (comp(), prop::collection::vec((any_vr(), prop::option::of("[a-z%#]{0,6}")), 0..3))
            .prop_map(|(comp, pairs)| {
                let (vrs, values) = pairs.into_iter().unzip();
                Action::SetString { comp, vrs, values }
            }),
        3 => (comp(), state_out()).prop_map(|(c, s)| Action::GetFMUstate(c, s)),
        2 => (comp(), state_in()).prop_map(|(c, s)| Action::SetFMUstate(c, s)),
        2 => (comp(), state_out()).prop_map(|(c, s)| Action::FreeFMUstate(c, s)),
        1 => (comp(), state_in(), prop::bool::weighted(0.1)).prop_map(|(c, s, n)| Action::SerializedSize(c, s, n)),
        2 => (comp(), state_in(), prop_oneof![
                4 => Just(Buffer::Exact),
                1 => (0usize..400).prop_map(Buffer::Short),
                1 => (1usize..64).prop_map(Buffer::Long),
                1 => Just(Buffer::Null),
            ]).prop_map(|(c, s, b)| Action::Serialize(c, s, b)),
        2 => (comp(), prop_oneof![
                4 => any::<usize>().prop_map(Bytes::Saved),
                2 => prop::collection::vec(any::<u8>(), 0..400).prop_map(Bytes::Random),
                1 => (1usize..400).prop_map(Bytes::Null),
            ], state_out()).prop_map(|(c, b, s)| Action::DeSerialize(c, b, s)),
        2 => (comp(), 0u8..4).prop_map(|(c, k)| Action::Unsupported(c, k)),
        14 => (comp(), prop_oneof![
                8 => Just(When::Now),
                1 => prop::sample::select(vec![1e-12, -1e-12, 1e-6, -1.0]).prop_map(When::Off),
                1 => any_real().prop_map(When::Any),
            ], prop_oneof![6 => 0.001..5.0f64, 1 => 5.0..5000.0f64, 2 => any_real()], any::<i32>())
            .prop_map(|(comp, when, h, no_set_prior)| Action::DoStep { comp, when, h, no_set_prior }),
        3 => (comp(), 0u8..5, prop_oneof![4 => 0u32..4, 1 => any::<u32>()], prop::bool::weighted(0.1))
            .prop_map(|(comp, which, kind, value_null)| Action::StatusQuery { comp, which, kind, value_null }),
        1 => Just(Action::Versions),
        40 => any::<u8>().prop_map(Action::Progress),
        1 => (0u8..6).prop_map(Action::Instantiate),
    ]
}

// ---------------------------------------------------------------------------------------------
// The harness: one instance, the model, the bookkeeping

/// What the model knows about an instance or a saved FMU state.
#[derive(Clone, Copy, Debug)]
struct Model {
    state: S,
    /// The FMU's time (the valid communication point).
    time: f64,
    /// Some accepted value lies outside 0 ∪ [1e-30, 1e30]: outputs may overflow.
    extreme: bool,
}

fn moderate(x: f64) -> bool {
    x == 0.0 || (1e-30..=1e30).contains(&x.abs())
}

struct Stats {
    calls: u64,
    coverage: BTreeSet<(F, S)>,
    reset_checks: u64,
    finite_checks: u64,
    steps_ok: u64,
    steps_discarded: u64,
    time_overflows: u64,
}

struct Harness<'a> {
    c: fmi2Component,
    env: usize,
    _callbacks: Box<fmi2CallbackFunctions>,
    m: Model,
    /// FMU states handed out and not freed, with what the model knows of each.
    states: Vec<(fmi2FMUstate, Model)>,
    /// Serialized buffers and the model of the state they hold.
    saved: Vec<(Vec<u8>, Model)>,
    errors: usize,
    discards: usize,
    stats: &'a mut Stats,
    foreign: Box<u64>,
}

const FRESH: Model = Model {
    state: Instantiated,
    time: 0.0,
    extreme: false,
};

fn instantiate(env: usize, logging_on: bool) -> (fmi2Component, Box<fmi2CallbackFunctions>) {
    let cb = Box::new(callbacks(env));
    let name = CString::new(format!("fuzz{env}")).unwrap();
    let guid = CString::new(guid()).unwrap();
    let c = unsafe {
        fmi2Instantiate(
            name.as_ptr(),
            fmi2Type_fmi2CoSimulation,
            guid.as_ptr(),
            c"file:///nonexistent".as_ptr(),
            &*cb,
            0,
            logging_on as fmi2Boolean,
        )
    };
    assert!(!c.is_null(), "fmi2Instantiate with valid arguments");
    (c, cb)
}

impl<'a> Harness<'a> {
    fn new(env: usize, logging_on: bool, stats: &'a mut Stats) -> Self {
        let (c, cb) = instantiate(env, logging_on);
        stats.calls += 1;
        Self {
            c,
            env,
            _callbacks: cb,
            m: FRESH,
            states: Vec::new(),
            saved: Vec::new(),
            errors: 0,
            discards: 0,
            stats,
            foreign: Box::new(0xdead_beef),
        }
    }

    fn comp(&self, c: Comp) -> fmi2Component {
        match c {
            Comp::Live => self.c,
            Comp::Null => null_mut(),
            Comp::Foreign => &*self.foreign as *const u64 as fmi2Component,
        }
    }

    fn foreign_state(&self) -> fmi2FMUstate {
        &*self.foreign as *const u64 as fmi2FMUstate
    }

    /// Check a status against the table and the model; update the model for Error/Discard.
    /// `valid` says the arguments are all valid, so a legal call must not fail.
    fn check(
        &mut self,
        f: F,
        comp: Comp,
        st: fmi2Status,
        valid: bool,
    ) -> Result<(), TestCaseError> {
        self.stats.calls += 1;
        if !matches!(comp, Comp::Live) {
            prop_assert_eq!(st, ERROR, "{:?} with a {:?} component pointer", f, comp);
            return Ok(());
        }
        let state = self.m.state;
        self.stats.coverage.insert((f, state));
        let legal = legal_states(f).contains(&state);
        let allowed: &[fmi2Status] = if legal { legal_statuses(f) } else { &[ERROR] };
        prop_assert!(
            allowed.contains(&st),
            "{:?} in state {:?} returned status {}; the standard allows {:?}",
            f,
            state,
            st,
            allowed
        );
        if legal && valid {
            prop_assert!(
                st == OK || (f == F::DoStep && st == DISCARD),
                "{:?} in state {:?} with valid arguments returned {}",
                f,
                state,
                st
            );
        }
        match st {
            ERROR => {
                self.errors += 1;
                self.m.state = Error;
            }
            DISCARD => self.discards += 1,
            _ => {}
        }
        Ok(())
    }

    fn state_index(&self, i: usize) -> Option<usize> {
        (!self.states.is_empty()).then(|| i % self.states.len())
    }

    fn state_arg(&self, s: StateIn) -> (fmi2FMUstate, Option<usize>) {
        match s {
            StateIn::Null => (null_mut(), None),
            StateIn::Foreign => (self.foreign_state(), None),
            StateIn::Existing(i) => match self.state_index(i) {
                Some(k) => (self.states[k].0, Some(k)),
                None => (null_mut(), None),
            },
        }
    }

    /// The `fmi2FMUstate*` for get/free/deserialize: (slot, pointer to pass, index if existing).
    fn out_arg(&self, s: StateOut) -> (Box<fmi2FMUstate>, bool, Option<usize>) {
        match s {
            StateOut::NullPointer => (Box::new(null_mut()), true, None),
            StateOut::Fresh => (Box::new(null_mut()), false, None),
            StateOut::Foreign => (Box::new(self.foreign_state()), false, None),
            StateOut::Existing(i) => match self.state_index(i) {
                Some(k) => (Box::new(self.states[k].0), false, Some(k)),
                None => (Box::new(null_mut()), false, None),
            },
        }
    }

    /// After a successful GetReal: finite values unless the model is outside the moderate domain.
    fn check_finite(&mut self, vrs: &[u32], values: &[f64]) -> Result<(), TestCaseError> {
        if self.m.extreme {
            return Ok(());
        }
        self.stats.finite_checks += 1;
        for (vr, v) in vrs.iter().zip(values) {
            prop_assert!(
                v.is_finite(),
                "value reference {} = {} with every accepted value moderate (state {:?})",
                vr,
                v,
                self.m.state
            );
        }
        Ok(())
    }

    fn run(&mut self, a: &Action) -> Result<(), TestCaseError> {
        match a {
            Action::SetDebugLogging { .. }
            | Action::SetupExperiment { .. }
            | Action::EnterInit(..)
            | Action::ExitInit(..)
            | Action::Terminate(..)
            | Action::Reset(..) => self.run_lifecycle(a),
            Action::GetReal { .. }
            | Action::GetOther { .. }
            | Action::SetReal { .. }
            | Action::SetInteger { .. }
            | Action::SetBoolean { .. }
            | Action::SetString { .. } => self.run_values(a),
            Action::GetFMUstate(..)
            | Action::SetFMUstate(..)
            | Action::FreeFMUstate(..)
            | Action::SerializedSize(..)
            | Action::Serialize(..)
            | Action::DeSerialize(..) => self.run_state(a),
            Action::Unsupported(..) | Action::DoStep { .. } | Action::StatusQuery { .. } => {
                self.run_stepping(a)
            }
            Action::Progress(..) | Action::Versions | Action::Instantiate(..) => self.run_other(a),
        }
    }

    /// The actions on logging, instantiation, initialization, termination, reset.
    fn run_lifecycle(&mut self, a: &Action) -> Result<(), TestCaseError> {
        match a {
            Action::SetDebugLogging {
                comp,
                on,
                categories,
            } => {
                let names: Vec<Option<CString>> = categories
                    .iter()
                    .flatten()
                    .map(|c| c.map(|s| CString::new(s).unwrap()))
                    .collect();
                let ptrs: Vec<fmi2String> = names
                    .iter()
                    .map(|n| n.as_ref().map_or(null(), |s| s.as_ptr()))
                    .collect();
                let (ptr, n) = match categories {
                    None => (null(), 2),
                    Some(_) => (ptrs.as_ptr(), ptrs.len()),
                };
                let st = unsafe { fmi2SetDebugLogging(self.comp(*comp), *on as i32, n, ptr) };
                let valid = categories
                    .as_ref()
                    .is_some_and(|c| c.iter().all(|n| n.is_some_and(|n| n != "noSuchCategory")));
                self.check(F::SetDebugLogging, *comp, st, valid)?;
            }
            Action::SetupExperiment {
                comp,
                tolerance,
                start,
                stop,
            } => {
                let st = unsafe {
                    fmi2SetupExperiment(
                        self.comp(*comp),
                        tolerance.0 as i32,
                        tolerance.1,
                        *start,
                        stop.0 as i32,
                        stop.1,
                    )
                };
                self.check(F::SetupExperiment, *comp, st, start.is_finite())?;
                if st == OK && matches!(comp, Comp::Live) {
                    self.m.time = *start;
                    self.m.extreme |= !moderate(*start);
                }
            }
            Action::EnterInit(comp) => {
                let st = unsafe { fmi2EnterInitializationMode(self.comp(*comp)) };
                self.check(F::EnterInitializationMode, *comp, st, true)?;
                if st == OK {
                    self.m.state = InitializationMode;
                }
            }
            Action::ExitInit(comp) => {
                let st = unsafe { fmi2ExitInitializationMode(self.comp(*comp)) };
                self.check(F::ExitInitializationMode, *comp, st, true)?;
                if st == OK {
                    self.m.state = StepComplete;
                }
            }
            Action::Terminate(comp) => {
                let st = unsafe { fmi2Terminate(self.comp(*comp)) };
                self.check(F::Terminate, *comp, st, true)?;
                if st == OK {
                    self.m.state = Terminated;
                }
            }
            Action::Reset(comp) => {
                let st = unsafe { fmi2Reset(self.comp(*comp)) };
                self.check(F::Reset, *comp, st, true)?;
                if st == OK {
                    self.m = FRESH;
                }
            }
            _ => unreachable!("not handled by run_lifecycle"),
        }
        Ok(())
    }

    /// The actions on getters and setters.
    fn run_values(&mut self, a: &Action) -> Result<(), TestCaseError> {
        match a {
            Action::GetReal {
                comp,
                vrs,
                vr_null,
                out_null,
            } => {
                let mut out = vec![f64::NAN; vrs.len()];
                let vp = if *vr_null { null() } else { vrs.as_ptr() };
                let op = if *out_null {
                    null_mut()
                } else {
                    out.as_mut_ptr()
                };
                let st = unsafe { fmi2GetReal(self.comp(*comp), vp, vrs.len(), op) };
                let known = real_vrs();
                let valid = vrs.is_empty()
                    || (!vr_null && !out_null && vrs.iter().all(|v| known.contains(v)));
                self.check(F::GetReal, *comp, st, valid)?;
                if st == OK && !out_null {
                    self.check_finite(vrs, &out)?;
                }
            }
            Action::GetOther {
                comp,
                kind,
                vrs,
                vr_null,
                out_null,
            } => {
                let c = self.comp(*comp);
                let vp = if *vr_null { null() } else { vrs.as_ptr() };
                let n = vrs.len();
                let (f, st, valid) = match kind {
                    0 => {
                        let mut out = vec![0i32; n];
                        let op = if *out_null {
                            null_mut()
                        } else {
                            out.as_mut_ptr()
                        };
                        let valid =
                            n == 0 || (!vr_null && !out_null && vrs.iter().all(|&v| v == 151));
                        (
                            F::GetInteger,
                            unsafe { fmi2GetInteger(c, vp, n, op) },
                            valid,
                        )
                    }
                    1 => {
                        let mut out = vec![0i32; n];
                        let op = if *out_null {
                            null_mut()
                        } else {
                            out.as_mut_ptr()
                        };
                        (
                            F::GetBoolean,
                            unsafe { fmi2GetBoolean(c, vp, n, op) },
                            n == 0,
                        )
                    }
                    _ => {
                        let mut out = vec![null(); n];
                        let op = if *out_null {
                            null_mut()
                        } else {
                            out.as_mut_ptr()
                        };
                        (F::GetString, unsafe { fmi2GetString(c, vp, n, op) }, n == 0)
                    }
                };
                self.check(f, *comp, st, valid)?;
            }
            Action::SetReal {
                comp,
                vrs,
                values,
                vr_null,
                value_null,
            } => {
                let vp = if *vr_null { null() } else { vrs.as_ptr() };
                let xp = if *value_null { null() } else { values.as_ptr() };
                let st = unsafe { fmi2SetReal(self.comp(*comp), vp, vrs.len(), xp) };
                // Inputs with finite values are always accepted where setting is legal.
                let valid = vrs.is_empty()
                    || (!vr_null
                        && !value_null
                        && vrs.iter().all(|&v| v == 0 || v == 1)
                        && values.iter().all(|x| x.is_finite()));
                self.check(F::SetReal, *comp, st, valid)?;
                if st == OK && matches!(comp, Comp::Live) {
                    self.m.extreme |= !values.iter().all(|&x| moderate(x));
                }
            }
            Action::SetInteger {
                comp,
                vrs,
                values,
                value_null,
            } => {
                let xp = if *value_null { null() } else { values.as_ptr() };
                let st = unsafe { fmi2SetInteger(self.comp(*comp), vrs.as_ptr(), vrs.len(), xp) };
                let valid = vrs.is_empty()
                    || (!value_null
                        && vrs.iter().all(|&v| v == 151)
                        && self.m.state != StepComplete);
                self.check(F::SetInteger, *comp, st, valid)?;
            }
            Action::SetBoolean { comp, vrs, values } => {
                let st = unsafe {
                    fmi2SetBoolean(self.comp(*comp), vrs.as_ptr(), vrs.len(), values.as_ptr())
                };
                self.check(F::SetBoolean, *comp, st, vrs.is_empty())?;
            }
            Action::SetString { comp, vrs, values } => {
                let owned: Vec<Option<CString>> = values
                    .iter()
                    .map(|v| v.as_ref().map(|s| CString::new(s.as_str()).unwrap()))
                    .collect();
                let ptrs: Vec<fmi2String> = owned
                    .iter()
                    .map(|s| s.as_ref().map_or(null(), |s| s.as_ptr()))
                    .collect();
                let st = unsafe {
                    fmi2SetString(self.comp(*comp), vrs.as_ptr(), vrs.len(), ptrs.as_ptr())
                };
                self.check(F::SetString, *comp, st, vrs.is_empty())?;
            }
            _ => unreachable!("not handled by run_values"),
        }
        Ok(())
    }

    /// The actions on FMU states.
    fn run_state(&mut self, a: &Action) -> Result<(), TestCaseError> {
        match a {
            Action::GetFMUstate(comp, out) => {
                let (mut slot, null_slot, existing) = self.out_arg(*out);
                let p: *mut fmi2FMUstate = if null_slot { null_mut() } else { &mut *slot };
                let before = self.m;
                let st = unsafe { fmi2GetFMUstate(self.comp(*comp), p) };
                let valid = !null_slot && !matches!(out, StateOut::Foreign);
                self.check(F::GetFMUstate, *comp, st, valid)?;
                if st == OK && matches!(comp, Comp::Live) {
                    match existing {
                        Some(k) => {
                            prop_assert_eq!(
                                *slot,
                                self.states[k].0,
                                "the state was updated in place"
                            );
                            self.states[k].1 = before;
                        }
                        None => {
                            prop_assert!(!slot.is_null());
                            self.states.push((*slot, before));
                        }
                    }
                }
            }
            Action::SetFMUstate(comp, s) => {
                let (p, k) = self.state_arg(*s);
                let st = unsafe { fmi2SetFMUstate(self.comp(*comp), p) };
                self.check(F::SetFMUstate, *comp, st, k.is_some())?;
                if st == OK
                    && matches!(comp, Comp::Live)
                    && let Some(k) = k
                {
                    self.m = self.states[k].1;
                }
            }
            Action::FreeFMUstate(comp, out) => {
                let (mut slot, null_slot, existing) = self.out_arg(*out);
                let p: *mut fmi2FMUstate = if null_slot { null_mut() } else { &mut *slot };
                let st = unsafe { fmi2FreeFMUstate(self.comp(*comp), p) };
                let valid = !null_slot && !matches!(out, StateOut::Foreign);
                self.check(F::FreeFMUstate, *comp, st, valid)?;
                if st == OK
                    && matches!(comp, Comp::Live)
                    && let Some(k) = existing
                {
                    prop_assert!(slot.is_null(), "fmi2FreeFMUstate sets *FMUstate to NULL");
                    self.states.swap_remove(k);
                }
            }
            Action::SerializedSize(comp, s, size_null) => {
                let (p, k) = self.state_arg(*s);
                let mut size = 0usize;
                let sp = if *size_null {
                    null_mut()
                } else {
                    &mut size as *mut usize
                };
                let st = unsafe { fmi2SerializedFMUstateSize(self.comp(*comp), p, sp) };
                self.check(
                    F::SerializedFMUstateSize,
                    *comp,
                    st,
                    k.is_some() && !size_null,
                )?;
            }
            Action::Serialize(comp, s, buffer) => {
                let (p, k) = self.state_arg(*s);
                let n = hess_plant_state_len();
                let (len, null_buf) = match buffer {
                    Buffer::Exact => (n, false),
                    Buffer::Short(m) => ((*m).min(n - 1), false),
                    Buffer::Long(m) => (n + m, false),
                    Buffer::Null => (n, true),
                };
                let mut buf = vec![0u8; len].into_boxed_slice();
                let bp = if null_buf {
                    null_mut()
                } else {
                    buf.as_mut_ptr() as *mut fmi2Byte
                };
                let st = unsafe { fmi2SerializeFMUstate(self.comp(*comp), p, bp, len) };
                let valid = k.is_some() && !null_buf && len >= n;
                self.check(F::SerializeFMUstate, *comp, st, valid)?;
                if st == OK
                    && matches!(comp, Comp::Live)
                    && let Some(k) = k
                {
                    let model = self.states[k].1;
                    if self.saved.len() >= 8 {
                        self.saved.remove(0);
                    }
                    self.saved.push((buf[..n].to_vec(), model));
                }
            }
            Action::DeSerialize(comp, bytes, out) => {
                let (mut slot, null_slot, existing) = self.out_arg(*out);
                let p: *mut fmi2FMUstate = if null_slot { null_mut() } else { &mut *slot };
                let (data, model): (Option<Box<[u8]>>, Option<Model>) = match bytes {
                    Bytes::Saved(i) if !self.saved.is_empty() => {
                        let (b, m) = &self.saved[i % self.saved.len()];
                        (Some(b.clone().into_boxed_slice()), Some(*m))
                    }
                    Bytes::Saved(_) => (Some(Vec::new().into_boxed_slice()), None),
                    Bytes::Random(b) => (Some(b.clone().into_boxed_slice()), None),
                    Bytes::Null(_) => (None, None),
                };
                let (bp, len) = match (&data, bytes) {
                    (Some(d), _) => (d.as_ptr() as *const fmi2Byte, d.len()),
                    (None, Bytes::Null(n)) => (null(), *n),
                    (None, _) => unreachable!(),
                };
                let st = unsafe { fmi2DeSerializeFMUstate(self.comp(*comp), bp, len, p) };
                let valid = model.is_some() && !null_slot && !matches!(out, StateOut::Foreign);
                self.check(F::DeSerializeFMUstate, *comp, st, valid)?;
                if matches!(comp, Comp::Live) && matches!(bytes, Bytes::Random(_)) {
                    prop_assert_eq!(st, ERROR, "random bytes were accepted as an FMU state");
                }
                if st == OK
                    && matches!(comp, Comp::Live)
                    && let Some(m) = model
                {
                    match existing {
                        Some(k) => self.states[k].1 = m,
                        None => self.states.push((*slot, m)),
                    }
                }
            }
            _ => unreachable!("not handled by run_state"),
        }
        Ok(())
    }

    /// The actions on steps, status queries, unsupported functions.
    fn run_stepping(&mut self, a: &Action) -> Result<(), TestCaseError> {
        match a {
            Action::Unsupported(comp, k) => {
                let c = self.comp(*comp);
                let vr = [0u32];
                let order = [1i32];
                let mut x = [0.0f64];
                let (f, st) = match k {
                    0 => (F::GetDirectionalDerivative, unsafe {
                        fmi2GetDirectionalDerivative(
                            c,
                            vr.as_ptr(),
                            1,
                            vr.as_ptr(),
                            1,
                            x.as_ptr(),
                            x.as_mut_ptr(),
                        )
                    }),
                    1 => (F::SetRealInputDerivatives, unsafe {
                        fmi2SetRealInputDerivatives(c, vr.as_ptr(), 1, order.as_ptr(), x.as_ptr())
                    }),
                    2 => (F::GetRealOutputDerivatives, unsafe {
                        fmi2GetRealOutputDerivatives(
                            c,
                            vr.as_ptr(),
                            1,
                            order.as_ptr(),
                            x.as_mut_ptr(),
                        )
                    }),
                    _ => (F::CancelStep, unsafe { fmi2CancelStep(c) }),
                };
                self.check(f, *comp, st, false)?;
            }
            Action::DoStep {
                comp,
                when,
                h,
                no_set_prior,
            } => {
                let t = self.m.time;
                let current = match when {
                    When::Now => t,
                    When::Off(rel) => t + rel * t.abs().max(1.0),
                    When::Any(x) => *x,
                };
                let st = unsafe { fmi2DoStep(self.comp(*comp), current, *h, *no_set_prior) };
                // Valid: the FMU's time, a finite step > 0 that ends at a finite time.
                let valid = matches!(when, When::Now) && *h > 0.0 && (current + h).is_finite();
                self.check(F::DoStep, *comp, st, valid)?;
                if matches!(when, When::Now) && *h > 0.0 && h.is_finite() && !valid {
                    self.stats.time_overflows += 1;
                    prop_assert_eq!(st, ERROR, "a step ending at t = inf must be refused");
                }
                if matches!(comp, Comp::Live) {
                    match st {
                        OK => {
                            self.stats.steps_ok += 1;
                            self.m.time = current + h;
                            self.m.extreme |= !moderate(*h) || !moderate(self.m.time);
                        }
                        DISCARD => {
                            self.stats.steps_discarded += 1;
                            self.m.state = StepFailed;
                        }
                        _ => {}
                    }
                }
            }
            Action::StatusQuery {
                comp,
                which,
                kind,
                value_null,
            } => {
                let c = self.comp(*comp);
                let (f, st, valid) = match which {
                    0 => {
                        let mut v: fmi2Status = 0;
                        let p = if *value_null { null_mut() } else { &mut v };
                        (F::GetStatus, unsafe { fmi2GetStatus(c, *kind, p) }, false)
                    }
                    1 => {
                        let mut v = 0.0;
                        let p = if *value_null { null_mut() } else { &mut v };
                        let st = unsafe { fmi2GetRealStatus(c, *kind, p) };
                        if st == OK && matches!(comp, Comp::Live) {
                            prop_assert_eq!(v, self.m.time, "fmi2LastSuccessfulTime");
                        }
                        let valid = !value_null && *kind == fmi2StatusKind_fmi2LastSuccessfulTime;
                        (F::GetRealStatus, st, valid)
                    }
                    2 => {
                        let mut v = 0;
                        let p = if *value_null { null_mut() } else { &mut v };
                        (
                            F::GetIntegerStatus,
                            unsafe { fmi2GetIntegerStatus(c, *kind, p) },
                            false,
                        )
                    }
                    3 => {
                        let mut v = 0;
                        let p = if *value_null { null_mut() } else { &mut v };
                        let valid = !value_null && *kind == fmi2StatusKind_fmi2Terminated;
                        (
                            F::GetBooleanStatus,
                            unsafe { fmi2GetBooleanStatus(c, *kind, p) },
                            valid,
                        )
                    }
                    _ => {
                        let mut v: fmi2String = null();
                        let p = if *value_null { null_mut() } else { &mut v };
                        (
                            F::GetStringStatus,
                            unsafe { fmi2GetStringStatus(c, *kind, p) },
                            false,
                        )
                    }
                };
                self.check(f, *comp, st, valid)?;
            }
            _ => unreachable!("not handled by run_stepping"),
        }
        Ok(())
    }

    /// The actions on progress, versions, a second instance.
    fn run_other(&mut self, a: &Action) -> Result<(), TestCaseError> {
        match a {
            Action::Progress(k) => {
                let live = Comp::Live;
                let follow = match self.m.state {
                    Instantiated if k % 2 == 0 => Action::SetupExperiment {
                        comp: live,
                        tolerance: (false, 0.0),
                        start: [0.0, 10.0, -5.0, 1e6, 0.0, 1.7e308][(*k as usize / 2) % 6],
                        stop: (false, 0.0),
                    },
                    Instantiated => Action::EnterInit(live),
                    InitializationMode => Action::ExitInit(live),
                    StepComplete if k % 8 == 0 => {
                        // Discharge the SC far beyond empty: the physics refuses the step.
                        self.run(&Action::SetReal {
                            comp: live,
                            vrs: vec![1],
                            values: vec![1e4],
                            vr_null: false,
                            value_null: false,
                        })?;
                        Action::DoStep {
                            comp: live,
                            when: When::Now,
                            h: 10.0,
                            no_set_prior: 0,
                        }
                    }
                    StepComplete if k % 8 == 1 => Action::Terminate(live),
                    StepComplete if k % 16 == 2 => {
                        // At rest, a step of half the largest double: twice overflows the time.
                        self.run(&Action::SetReal {
                            comp: live,
                            vrs: vec![0, 1],
                            values: vec![0.0, 0.0],
                            vr_null: false,
                            value_null: false,
                        })?;
                        Action::DoStep {
                            comp: live,
                            when: When::Now,
                            h: f64::MAX / 2.0,
                            no_set_prior: 0,
                        }
                    }
                    StepComplete => {
                        let i = *k as f64;
                        self.run(&Action::SetReal {
                            comp: live,
                            vrs: vec![0, 1],
                            values: vec![i - 128.0, 0.5 * (64.0 - i)],
                            vr_null: false,
                            value_null: false,
                        })?;
                        Action::DoStep {
                            comp: live,
                            when: When::Now,
                            h: [0.2, 1.0, 0.05, 3.0, 0.2, 1.0, 0.05, 1e308][*k as usize % 8],
                            no_set_prior: 1,
                        }
                    }
                    StepFailed if k % 2 == 0 => Action::Terminate(live),
                    StepFailed | Terminated | Error => Action::Reset(live),
                };
                self.run(&follow)?;
            }
            Action::Versions => {
                let v = unsafe { CStr::from_ptr(fmi2GetVersion()) };
                let p = unsafe { CStr::from_ptr(fmi2GetTypesPlatform()) };
                self.stats.calls += 2;
                prop_assert_eq!(v.to_str().unwrap(), "2.0");
                prop_assert_eq!(p.to_str().unwrap(), "default");
            }
            Action::Instantiate(kind) => {
                let cb = callbacks(self.env + 1_000_000);
                let name = c"other";
                let good = CString::new(guid()).unwrap();
                let bad = c"{00000000-0000-0000-0000-000000000000}";
                let args: (
                    *const c_char,
                    fmi2Type,
                    *const c_char,
                    *const fmi2CallbackFunctions,
                ) = match kind {
                    0 => (null(), fmi2Type_fmi2CoSimulation, good.as_ptr(), &cb),
                    1 => (
                        name.as_ptr(),
                        fmi2Type_fmi2ModelExchange,
                        good.as_ptr(),
                        &cb,
                    ),
                    2 => (name.as_ptr(), fmi2Type_fmi2CoSimulation, bad.as_ptr(), &cb),
                    3 => (name.as_ptr(), fmi2Type_fmi2CoSimulation, null(), &cb),
                    4 => (
                        name.as_ptr(),
                        fmi2Type_fmi2CoSimulation,
                        good.as_ptr(),
                        null(),
                    ),
                    _ => (name.as_ptr(), fmi2Type_fmi2CoSimulation, good.as_ptr(), &cb),
                };
                let other =
                    unsafe { fmi2Instantiate(args.0, args.1, args.2, null(), args.3, 1, 1) };
                self.stats.calls += 1;
                if *kind < 5 {
                    prop_assert!(
                        other.is_null(),
                        "fmi2Instantiate accepted bad arguments ({kind})"
                    );
                } else {
                    prop_assert!(!other.is_null());
                    prop_assert_ne!(other, self.c);
                    unsafe { fmi2FreeInstance(other) };
                    self.stats.calls += 1;
                }
            }
            _ => unreachable!("not handled by run_other"),
        }
        Ok(())
    }

    /// Every Error and Discard this instance returned was reported through the logger.
    fn check_logged(&self) -> Result<(), TestCaseError> {
        let log = messages(self.env);
        let errors = log.iter().filter(|r| r.status == ERROR).count();
        let discards = log.iter().filter(|r| r.status == DISCARD).count();
        prop_assert_eq!(errors, self.errors, "one fmi2Error log line per fmi2Error");
        prop_assert_eq!(
            discards,
            self.discards,
            "one fmi2Discard log line per fmi2Discard"
        );
        let name = format!("fuzz{}", self.env);
        prop_assert!(
            log.iter().all(|r| r.instance == name),
            "instance name in the log"
        );
        Ok(())
    }

    fn free(self) {
        unsafe { fmi2FreeInstance(self.c) };
        self.stats.calls += 1;
        self.stats.coverage.insert((F::FreeInstance, self.m.state));
    }
}

fn hess_plant_state_len() -> usize {
    // Ask the FMU itself (a throw-away instance) once.
    static LEN: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    *LEN.get_or_init(|| {
        let (c, _cb) = instantiate(usize::MAX - 1, false);
        let mut s: fmi2FMUstate = null_mut();
        let mut n = 0usize;
        unsafe {
            assert_eq!(fmi2GetFMUstate(c, &mut s), OK);
            assert_eq!(fmi2SerializedFMUstateSize(c, s, &mut n), OK);
            fmi2FreeInstance(c);
        }
        n
    })
}

/// A normal initialisation and a few steps; returns every Real value after each step.
fn normal_run(c: fmi2Component) -> Result<Vec<f64>, TestCaseError> {
    let vrs = real_vrs();
    let mut trace = Vec::new();
    unsafe {
        prop_assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), OK);
        prop_assert_eq!(fmi2EnterInitializationMode(c), OK);
        prop_assert_eq!(fmi2ExitInitializationMode(c), OK);
        let mut t = 0.0;
        for (i_b, i_sc) in [(50.0, -20.0), (-30.0, 10.0), (120.0, 80.0), (0.0, 0.0)] {
            prop_assert_eq!(
                fmi2SetReal(c, [0u32, 1].as_ptr(), 2, [i_b, i_sc].as_ptr()),
                OK
            );
            prop_assert_eq!(fmi2DoStep(c, t, 0.5, 1), OK);
            t += 0.5;
            let mut v = vec![0.0; vrs.len()];
            prop_assert_eq!(fmi2GetReal(c, vrs.as_ptr(), vrs.len(), v.as_mut_ptr()), OK);
            prop_assert!(v.iter().all(|x| x.is_finite()));
            trace.extend(v);
        }
        prop_assert_eq!(fmi2Terminate(c), OK);
    }
    Ok(trace)
}

/// One case: a fresh instance, `actions` in turn, the logging check, then (every other case) a
/// reset check, and the instance freed in whatever state it ended in.
fn run_case(
    env: usize,
    logging_on: bool,
    actions: &[Action],
    stats: &mut Stats,
    reference: &[f64],
) -> Result<(), TestCaseError> {
    let mut h = Harness::new(env, logging_on, stats);
    for a in actions {
        h.run(a)?;
    }
    h.check_logged()?;
    if env.is_multiple_of(2) {
        // Reset from wherever the sequence ended, then a normal run must equal a fresh one's.
        let st = unsafe { fmi2Reset(h.c) };
        h.check(F::Reset, Comp::Live, st, true)?;
        let trace = normal_run(h.c)?;
        h.stats.calls += 15;
        h.stats.reset_checks += 1;
        prop_assert!(
            trace
                .iter()
                .zip(reference)
                .all(|(a, b)| a.to_bits() == b.to_bits()),
            "after fmi2Reset the instance does not behave like a fresh one"
        );
        h.m.state = Terminated;
    }
    // Free in whatever state the instance is in (FMU states still held are freed with it).
    h.free();
    Ok(())
}

/// The calls that take a fresh instance to state `s` (each checked against the model like any).
fn reach(s: S) -> Vec<Action> {
    let live = Comp::Live;
    match s {
        Instantiated => vec![],
        InitializationMode => vec![Action::EnterInit(live)],
        StepComplete => vec![Action::EnterInit(live), Action::ExitInit(live)],
        // Progress(0) in stepComplete is the step the physics refuses (SC far beyond empty).
        StepFailed => vec![
            Action::EnterInit(live),
            Action::ExitInit(live),
            Action::Progress(0),
        ],
        Terminated => vec![
            Action::EnterInit(live),
            Action::ExitInit(live),
            Action::Terminate(live),
        ],
        // An illegal call: refused with fmi2Error, which puts the instance in the error state.
        Error => vec![Action::ExitInit(live)],
    }
}

/// A call of `f` on the live instance with valid arguments.
fn call_of(f: F) -> Action {
    let comp = Comp::Live;
    let get_other = |kind| Action::GetOther {
        comp,
        kind,
        vrs: vec![],
        vr_null: false,
        out_null: false,
    };
    let status = |which| Action::StatusQuery {
        comp,
        which,
        kind: fmi2StatusKind_fmi2LastSuccessfulTime,
        value_null: false,
    };
    match f {
        F::SetDebugLogging => Action::SetDebugLogging {
            comp,
            on: true,
            categories: Some(vec![Some("logAll")]),
        },
        F::SetupExperiment => Action::SetupExperiment {
            comp,
            tolerance: (false, 0.0),
            start: 0.0,
            stop: (false, 0.0),
        },
        F::EnterInitializationMode => Action::EnterInit(comp),
        F::ExitInitializationMode => Action::ExitInit(comp),
        F::Terminate => Action::Terminate(comp),
        F::Reset => Action::Reset(comp),
        F::GetReal => Action::GetReal {
            comp,
            vrs: vec![0, 1],
            vr_null: false,
            out_null: false,
        },
        F::GetInteger => get_other(0),
        F::GetBoolean => get_other(1),
        F::GetString => get_other(2),
        F::SetReal => Action::SetReal {
            comp,
            vrs: vec![0, 1],
            values: vec![10.0, -5.0],
            vr_null: false,
            value_null: false,
        },
        F::SetInteger => Action::SetInteger {
            comp,
            vrs: vec![],
            values: vec![],
            value_null: false,
        },
        F::SetBoolean => Action::SetBoolean {
            comp,
            vrs: vec![],
            values: vec![],
        },
        F::SetString => Action::SetString {
            comp,
            vrs: vec![],
            values: vec![],
        },
        F::GetFMUstate => Action::GetFMUstate(comp, StateOut::Fresh),
        F::SetFMUstate => Action::SetFMUstate(comp, StateIn::Existing(0)),
        F::FreeFMUstate => Action::FreeFMUstate(comp, StateOut::Existing(0)),
        F::SerializedFMUstateSize => Action::SerializedSize(comp, StateIn::Existing(0), false),
        F::SerializeFMUstate => Action::Serialize(comp, StateIn::Existing(0), Buffer::Exact),
        F::DeSerializeFMUstate => Action::DeSerialize(comp, Bytes::Saved(0), StateOut::Fresh),
        F::GetDirectionalDerivative => Action::Unsupported(comp, 0),
        F::SetRealInputDerivatives => Action::Unsupported(comp, 1),
        F::GetRealOutputDerivatives => Action::Unsupported(comp, 2),
        F::CancelStep => Action::Unsupported(comp, 3),
        F::DoStep => Action::DoStep {
            comp,
            when: When::Now,
            h: 0.5,
            no_set_prior: 1,
        },
        F::GetStatus => status(0),
        F::GetRealStatus => status(1),
        F::GetIntegerStatus => status(2),
        F::GetBooleanStatus => status(3),
        F::GetStringStatus => status(4),
        // Every case ends with fmi2FreeInstance in the state it reached.
        F::FreeInstance => Action::Versions,
    }
}

/// The directed part: for every (function, state) pair, a case that reaches the state, then makes
/// the call. Calls on FMU states get one made (and serialized) first, in the same state, so they
/// have a real argument; the state is reached again after it in case that call left it.
fn directed_cases() -> Vec<Vec<Action>> {
    let comp = Comp::Live;
    let mut cases = Vec::new();
    for s in ALL_STATES {
        for f in ALL_FUNCTIONS {
            let mut actions = reach(s);
            if matches!(
                f,
                F::SetFMUstate
                    | F::FreeFMUstate
                    | F::SerializedFMUstateSize
                    | F::SerializeFMUstate
                    | F::DeSerializeFMUstate
            ) {
                // Made in stepComplete, where a state always holds something to come back to.
                actions = reach(StepComplete);
                actions.push(Action::GetFMUstate(comp, StateOut::Fresh));
                actions.push(Action::Serialize(comp, StateIn::Existing(0), Buffer::Exact));
                actions.push(Action::Reset(comp));
                actions.extend(reach(s));
            }
            actions.push(call_of(f));
            cases.push(actions);
        }
    }
    cases
}

#[test]
fn random_call_sequences_keep_to_the_standard() {
    let started = std::time::Instant::now();
    let reference = {
        let (c, _cb) = instantiate(usize::MAX - 2, false);
        let trace = normal_run(c).expect("reference run");
        unsafe { fmi2FreeInstance(c) };
        trace
    };
    let stats = std::cell::RefCell::new(Stats {
        calls: 0,
        coverage: BTreeSet::new(),
        reset_checks: 0,
        finite_checks: 0,
        steps_ok: 0,
        steps_discarded: 0,
        time_overflows: 0,
    });
    let case = std::cell::Cell::new(0usize);

    // Coverage by construction: every (function, state) pair, whatever the seed.
    let directed = directed_cases();
    for actions in &directed {
        case.set(case.get() + 1);
        let result = run_case(
            case.get(),
            true,
            actions,
            &mut stats.borrow_mut(),
            &reference,
        );
        if let Err(e) = result {
            panic!("directed case {actions:?}: {e}");
        }
    }
    let directed_coverage = stats.borrow().coverage.clone();

    // Then the random part.
    let mut runner = e2e::seed::seeded_runner("fuzz_c_abi", 0x00C0_FFEE, CASES);
    let strategy = (
        any::<bool>(),
        prop::collection::vec(action(), MAX_ACTIONS / 2..MAX_ACTIONS),
    );
    let result = runner.run(&strategy, |(logging_on, actions)| {
        case.set(case.get() + 1);
        run_case(
            case.get(),
            logging_on,
            &actions,
            &mut stats.borrow_mut(),
            &reference,
        )
    });
    if let Err(e) = result {
        panic!("{e}");
    }
    let stats = stats.into_inner();
    let wall = started.elapsed();
    let mut missing = Vec::new();
    for f in ALL_FUNCTIONS {
        for s in ALL_STATES {
            if !stats.coverage.contains(&(f, s)) {
                missing.push(format!("{f:?} in {s:?}"));
            }
        }
    }
    println!(
        "{} FMI calls in {} directed + {} random sequences ({:.1} s): {} steps OK, {} discarded, {} finite-output checks, {} reset checks, {} steps ending beyond f64::MAX refused, {} (function, state) pairs",
        stats.calls,
        directed.len(),
        CASES,
        wall.as_secs_f64(),
        stats.steps_ok,
        stats.steps_discarded,
        stats.finite_checks,
        stats.reset_checks,
        stats.time_overflows,
        stats.coverage.len()
    );
    assert!(
        stats.calls >= MIN_CALLS,
        "only {} calls fuzzed",
        stats.calls
    );
    assert!(missing.is_empty(), "never exercised: {missing:?}");
    let pairs = ALL_FUNCTIONS.len() * ALL_STATES.len();
    assert_eq!(
        directed_coverage.len(),
        pairs,
        "the directed cases ({}) reach only {} of the {pairs} (function, state) pairs",
        directed.len(),
        directed_coverage.len()
    );
}
