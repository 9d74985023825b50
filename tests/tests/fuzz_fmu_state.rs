//! `fmi2DeSerializeFMUstate` with untrusted bytes (nightly and `cargo fuzz` are not available, so
//! this is exhaustive enumeration plus proptest): every truncation and every single-bit flip of a
//! valid buffer, extensions, other layout versions, random buffers, random tails behind a valid
//! header, and random field overwrites.
//!
//! Every buffer is handed to the FMU in an exact-size heap allocation (`Box<[u8]>`), so a read
//! past its end is an invalid read that valgrind reports (`tools/valgrind_check.sh` runs this test
//! under memcheck with `HESS_FUZZ_STATE_CASES` lowered).
//!
//! Invariants: a buffer of the wrong length or layout version is refused with `fmi2Error` and a
//! log line saying why; random bytes are refused; a buffer of the right length that the FMU
//! accepts yields a usable state: `fmi2SetFMUstate` succeeds, every stored value read back is
//! finite, outputs are finite while every stored value is of moderate magnitude, a step from it
//! returns OK or Discard, and `fmi2Reset` works afterwards.

use std::ffi::CString;
use std::ptr::null_mut;
use std::sync::atomic::{AtomicUsize, Ordering};

use e2e::plant_abi::*;
use e2e::{callbacks, messages};
use fmi2_sys::*;
use hess_plant::fmi::variables::{Access, VARIABLES, guid};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;

const OK: fmi2Status = fmi2Status_fmi2OK;
const DISCARD: fmi2Status = fmi2Status_fmi2Discard;
const ERROR: fmi2Status = fmi2Status_fmi2Error;

// Layout v1 (fmu-plant/src/fmi/snapshot.rs): magic 8 | version u32 | GUID 38 | mode u8 |
// 25 parameter f64 | seed i32 | 2 drift f64 | time, soc_b, v_c_b, soc_cell, v_c_cell, v_sc |
// rng 4 × u64 | noise | 4 meters | 2 inputs | start time, last successful time | flag u8.
const VERSION_AT: usize = 8;
const MODE_AT: usize = 50;
const PARAMS_AT: usize = 51;
const TIME_AT: usize = 271;

static ENV: AtomicUsize = AtomicUsize::new(1);
static TRIED: AtomicUsize = AtomicUsize::new(0);
static ACCEPTED: AtomicUsize = AtomicUsize::new(0);

struct Fmu {
    c: fmi2Component,
    env: usize,
    _cb: Box<fmi2CallbackFunctions>,
}

impl Drop for Fmu {
    fn drop(&mut self) {
        unsafe { fmi2FreeInstance(self.c) };
    }
}

/// An instance after 20 steps with varying currents (state StepComplete at t = 10 s).
fn stepped() -> Fmu {
    let env = ENV.fetch_add(1, Ordering::Relaxed);
    let cb = Box::new(callbacks(env));
    let guid = CString::new(guid()).unwrap();
    let c = unsafe {
        fmi2Instantiate(
            c"state".as_ptr(),
            fmi2Type_fmi2CoSimulation,
            guid.as_ptr(),
            std::ptr::null(),
            &*cb,
            0,
            0,
        )
    };
    assert!(!c.is_null());
    unsafe {
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(fmi2EnterInitializationMode(c), OK);
        assert_eq!(fmi2ExitInitializationMode(c), OK);
        for k in 0..20 {
            let u = [40.0 * (k as f64 * 0.7).sin(), 30.0 * (k as f64 * 0.3).cos()];
            assert_eq!(fmi2SetReal(c, [0u32, 1].as_ptr(), 2, u.as_ptr()), OK);
            assert_eq!(fmi2DoStep(c, 0.5 * k as f64, 0.5, 1), OK);
        }
    }
    Fmu { c, env, _cb: cb }
}

/// The serialized state of [`stepped`], through the FMU's own functions.
fn valid_buffer() -> Vec<u8> {
    let fmu = stepped();
    unsafe {
        let mut s: fmi2FMUstate = null_mut();
        assert_eq!(fmi2GetFMUstate(fmu.c, &mut s), OK);
        let mut n = 0usize;
        assert_eq!(fmi2SerializedFMUstateSize(fmu.c, s, &mut n), OK);
        let mut buf = vec![0u8; n];
        assert_eq!(
            fmi2SerializeFMUstate(fmu.c, s, buf.as_mut_ptr() as *mut fmi2Byte, n),
            OK
        );
        assert_eq!(fmi2FreeFMUstate(fmu.c, &mut s), OK);
        buf
    }
}

fn all_real_vrs() -> Vec<u32> {
    VARIABLES
        .iter()
        .filter(|v| !matches!(v.access, Access::IntegerParameter { .. }))
        .map(|v| v.vr)
        .collect()
}

/// Value references of values stored in the state (inputs, parameters, states, meters), as
/// opposed to outputs computed from them.
fn stored_vrs() -> Vec<u32> {
    let stored_outputs = [12u32, 16, 17, 20, 22, 25, 26, 27, 28];
    VARIABLES
        .iter()
        .filter(|v| match v.access {
            Access::RealInput(_) | Access::RealParameter { .. } => true,
            Access::RealOutput { .. } => stored_outputs.contains(&v.vr),
            Access::IntegerParameter { .. } => false,
        })
        .map(|v| v.vr)
        .collect()
}

fn moderate(x: f64) -> bool {
    x == 0.0 || (1e-30..=1e30).contains(&x.abs())
}

fn f64_at(b: &[u8], at: usize) -> f64 {
    f64::from_le_bytes(b[at..at + 8].try_into().unwrap())
}

/// Every f64 stored in a v1 buffer (parameters, drift, states, noise, meters, inputs, times).
fn stored_f64s(b: &[u8]) -> Vec<f64> {
    let mut v: Vec<f64> = (0..25).map(|i| f64_at(b, PARAMS_AT + 8 * i)).collect();
    v.extend((0..8).map(|i| f64_at(b, 255 + 8 * i)));
    v.extend((0..9).map(|i| f64_at(b, 351 + 8 * i)));
    v
}

/// Hand `bytes` to a fresh stepped instance in an exact-size allocation; check the invariants.
/// Returns whether the FMU accepted the buffer.
fn try_deserialize(bytes: &[u8], expected_len: usize) -> Result<bool, TestCaseError> {
    TRIED.fetch_add(1, Ordering::Relaxed);
    let fmu = stepped();
    let exact: Box<[u8]> = bytes.to_vec().into_boxed_slice();
    let mut state: fmi2FMUstate = null_mut();
    let st = unsafe {
        fmi2DeSerializeFMUstate(
            fmu.c,
            exact.as_ptr() as *const fmi2Byte,
            exact.len(),
            &mut state,
        )
    };
    drop(exact);
    prop_assert!(st == OK || st == ERROR, "status {}", st);
    let version_ok = bytes.len() >= 12 && bytes[VERSION_AT..12] == 1u32.to_le_bytes();
    if bytes.len() != expected_len || !version_ok {
        prop_assert_eq!(
            st,
            ERROR,
            "a buffer of wrong length or version was accepted"
        );
    }
    if st == ERROR {
        prop_assert!(state.is_null(), "no state handed out on refusal");
        let log = messages(fmu.env);
        let last = log.last().map(|r| r.message.clone()).unwrap_or_default();
        prop_assert!(
            last.starts_with("fmi2DeSerializeFMUstate: "),
            "refusal without a log line: {:?}",
            last
        );
        if bytes.len() != expected_len {
            prop_assert!(
                last.contains(&format!(
                    "buffer of {} bytes, expected {expected_len}",
                    bytes.len()
                )),
                "{}",
                last
            );
        } else if !version_ok && bytes[..8] == *b"HESSFMU\0" {
            prop_assert!(last.contains("layout version"), "{}", last);
        }
        // The instance is in the Error state: reset must bring it back.
        prop_assert_eq!(unsafe { fmi2Reset(fmu.c) }, OK);
        return Ok(false);
    }
    ACCEPTED.fetch_add(1, Ordering::Relaxed);
    unsafe {
        prop_assert!(!state.is_null());
        prop_assert_eq!(fmi2SetFMUstate(fmu.c, state), OK);
        let mode = bytes[MODE_AT];
        prop_assert!(mode <= 5, "mode code {} accepted", mode);
        let stored: Vec<f64> = stored_f64s(bytes);
        prop_assert!(
            stored.iter().all(|x| x.is_finite()),
            "non-finite value accepted"
        );
        let moderate_state = stored.iter().all(|&x| moderate(x));
        // Getters are legal in every restored mode except Instantiated (code 0).
        if mode != 0 {
            let vrs = stored_vrs();
            let mut v = vec![f64::NAN; vrs.len()];
            prop_assert_eq!(
                fmi2GetReal(fmu.c, vrs.as_ptr(), vrs.len(), v.as_mut_ptr()),
                OK
            );
            prop_assert!(v.iter().all(|x| x.is_finite()), "stored values {:?}", v);
            if moderate_state {
                let all = all_real_vrs();
                let mut o = vec![f64::NAN; all.len()];
                prop_assert_eq!(
                    fmi2GetReal(fmu.c, all.as_ptr(), all.len(), o.as_mut_ptr()),
                    OK
                );
                prop_assert!(o.iter().all(|x| x.is_finite()), "outputs {:?}", o);
            }
        }
        if mode == 2 {
            // StepComplete: a step from the restored time is taken or refused by the physics.
            let t = f64_at(bytes, TIME_AT);
            let st = fmi2DoStep(fmu.c, t, 1.0, 0);
            prop_assert!(
                st == OK || st == DISCARD,
                "step from a restored state: {}",
                st
            );
        }
        prop_assert_eq!(fmi2FreeFMUstate(fmu.c, &mut state), OK);
        prop_assert_eq!(fmi2Reset(fmu.c), OK);
    }
    Ok(true)
}

fn run(bytes: &[u8], n: usize) -> bool {
    match try_deserialize(bytes, n) {
        Ok(accepted) => accepted,
        Err(e) => panic!("{e}\nbuffer ({} bytes): {bytes:02x?}", bytes.len()),
    }
}

fn cases() -> u32 {
    std::env::var("HESS_FUZZ_STATE_CASES")
        .ok()
        .map(|s| s.parse().expect("HESS_FUZZ_STATE_CASES is a number"))
        .unwrap_or(20_000)
}

#[test]
fn the_valid_buffer_round_trips() {
    let b = valid_buffer();
    assert_eq!(b.len(), 424, "layout v1 length");
    assert!(run(&b, b.len()));
}

#[test]
fn every_truncation_extension_and_version_is_refused() {
    let b = valid_buffer();
    let n = b.len();
    for len in 0..n {
        assert!(!run(&b[..len], n), "truncated to {len} bytes");
    }
    for extra in 1..=64 {
        let mut longer = b.clone();
        longer.extend(std::iter::repeat_n(0xa5, extra));
        assert!(!run(&longer, n), "{extra} bytes appended");
    }
    for version in [0u32, 2, 3, 255, 0x0100_0000, u32::MAX] {
        let mut other = b.clone();
        other[VERSION_AT..VERSION_AT + 4].copy_from_slice(&version.to_le_bytes());
        assert!(!run(&other, n), "version {version}");
    }
    println!("{n} truncations, 64 extensions, 6 other versions refused");
}

#[test]
fn every_single_bit_flip_is_refused_or_yields_a_usable_state() {
    let b = valid_buffer();
    let n = b.len();
    let mut accepted = 0;
    for bit in 0..8 * n {
        let mut flipped = b.clone();
        flipped[bit / 8] ^= 1 << (bit % 8);
        let ok = run(&flipped, n);
        // Magic, version and GUID identify the layout: any flip there is refused.
        assert!(
            !(ok && bit / 8 < MODE_AT),
            "flip of bit {bit} in the header accepted"
        );
        accepted += ok as usize;
    }
    println!(
        "{} single-bit flips: {accepted} accepted as usable states, {} refused",
        8 * n,
        8 * n - accepted
    );
    assert!(8 * n - accepted >= 8 * MODE_AT);
}

#[derive(Clone, Debug)]
enum Mutation {
    Random(Vec<u8>),
    RandomExactLength(Vec<u8>),
    HeaderThenRandom(Vec<u8>),
    BitFlips(Vec<(usize, u8)>),
    Overwrite(Vec<(usize, f64)>),
    Bytes(Vec<(usize, u8)>),
}

fn special_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        any::<f64>(),
        prop::sample::select(vec![
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            0.0,
            -0.0,
            1.0,
            -1.0,
            1e300,
            -1e300,
            5e-324,
            f64::MAX,
        ]),
        -2.0..2.0f64,
    ]
}

#[test]
fn random_and_mutated_buffers_are_refused_or_yield_a_usable_state() {
    let b = valid_buffer();
    let n = b.len();
    let strategy = prop_oneof![
        prop::collection::vec(any::<u8>(), 0..2 * n).prop_map(Mutation::Random),
        prop::collection::vec(any::<u8>(), n..=n).prop_map(Mutation::RandomExactLength),
        prop::collection::vec(any::<u8>(), n - MODE_AT..=n - MODE_AT)
            .prop_map(Mutation::HeaderThenRandom),
        prop::collection::vec((0..n, 0u8..8), 1..12).prop_map(Mutation::BitFlips),
        prop::collection::vec(((0..42usize).prop_map(|i| i), special_f64()), 1..4)
            .prop_map(Mutation::Overwrite),
        prop::collection::vec((MODE_AT..n, any::<u8>()), 1..6).prop_map(Mutation::Bytes),
    ];
    let mut runner = e2e::seed::seeded_runner("fuzz_fmu_state", 0x5EED_0F57, cases());
    let result = runner.run(&strategy, |m| {
        let mut buf = b.clone();
        match &m {
            Mutation::Random(r) => buf = r.clone(),
            Mutation::RandomExactLength(r) => buf = r.clone(),
            Mutation::HeaderThenRandom(tail) => {
                buf.truncate(MODE_AT);
                buf.extend_from_slice(tail);
            }
            Mutation::BitFlips(f) => {
                for &(at, bit) in f {
                    buf[at] ^= 1 << bit;
                }
            }
            Mutation::Overwrite(w) => {
                // Field i of the 42 stored f64 (parameters, drift, states, noise, meters, ...).
                for &(i, x) in w {
                    let at = match i {
                        0..25 => PARAMS_AT + 8 * i,
                        25..33 => 255 + 8 * (i - 25),
                        _ => 351 + 8 * (i - 33),
                    };
                    buf[at..at + 8].copy_from_slice(&x.to_le_bytes());
                }
            }
            Mutation::Bytes(w) => {
                for &(at, x) in w {
                    buf[at] = x;
                }
            }
        }
        let accepted = try_deserialize(&buf, n)?;
        if matches!(m, Mutation::Random(_) | Mutation::RandomExactLength(_)) {
            prop_assert!(!accepted, "random bytes accepted as an FMU state");
        }
        Ok(())
    });
    if let Err(e) = result {
        panic!("{e}");
    }
    println!(
        "{} mutated/random buffers tried; {} buffers accepted as usable states by all tests of this binary so far",
        cases(),
        ACCEPTED.load(Ordering::Relaxed)
    );
}
