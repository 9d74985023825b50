//! The controller's exported C functions called directly: parameters refused by name, the
//! sample timing (one-sample delay, same result for any step dividing T_s), zero command on
//! invalid inputs with a log line, FMU state get/set and serialization, NULL and foreign pointers.

use std::ffi::CString;
use std::ptr::null_mut;

use e2e::{callbacks, messages};
use fmi2_sys::*;
use hess_controller::fmi::exports::*;
use hess_controller::fmi::variables::{VARIABLES, guid};

const OK: fmi2Status = fmi2Status_fmi2OK;
const ERROR: fmi2Status = fmi2Status_fmi2Error;

fn vr(name: &str) -> u32 {
    VARIABLES
        .iter()
        .find(|v| v.name == name)
        .unwrap_or_else(|| panic!("no variable {name}"))
        .vr
}

struct Fmu {
    c: fmi2Component,
    env: usize,
    _callbacks: Box<fmi2CallbackFunctions>,
}

impl Drop for Fmu {
    fn drop(&mut self) {
        unsafe { fmi2FreeInstance(self.c) };
    }
}

/// Plant-like measurements at one sample (the cell current follows the commanded current).
const MEASURED: [(&str, f64); 5] = [
    ("soc_b", 0.8),
    ("v_sc", 560.0),
    ("i_cell", 1.2),
    ("v_cell", 4.0),
    ("v_b", 390.0),
];

impl Fmu {
    fn new(env: usize) -> Self {
        let cb = Box::new(callbacks(env));
        let name = CString::new(format!("ctl{env}")).unwrap();
        let guid = CString::new(guid()).unwrap();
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
        assert!(!c.is_null());
        Self {
            c,
            env,
            _callbacks: cb,
        }
    }

    fn init(&self) {
        unsafe {
            assert_eq!(fmi2SetupExperiment(self.c, 0, 0.0, 0.0, 0, 0.0), OK);
            assert_eq!(fmi2EnterInitializationMode(self.c), OK);
            assert_eq!(
                fmi2ExitInitializationMode(self.c),
                OK,
                "{:?}",
                messages(self.env)
            );
        }
    }

    fn set(&self, name: &str, v: f64) -> fmi2Status {
        let r = vr(name);
        unsafe { fmi2SetReal(self.c, &r, 1, &v) }
    }

    fn set_int(&self, name: &str, v: i32) -> fmi2Status {
        let r = vr(name);
        unsafe { fmi2SetInteger(self.c, &r, 1, &v) }
    }

    fn get(&self, name: &str) -> f64 {
        let r = vr(name);
        let mut v = f64::NAN;
        assert_eq!(unsafe { fmi2GetReal(self.c, &r, 1, &mut v) }, OK, "{name}");
        v
    }

    fn get_int(&self, name: &str) -> i32 {
        let r = vr(name);
        let mut v = -1;
        assert_eq!(
            unsafe { fmi2GetInteger(self.c, &r, 1, &mut v) },
            OK,
            "{name}"
        );
        v
    }

    fn measure(&self) {
        for (n, v) in MEASURED {
            assert_eq!(self.set(n, v), OK);
        }
    }

    fn step(&self, t: f64, h: f64) -> fmi2Status {
        unsafe { fmi2DoStep(self.c, t, h, 1) }
    }

    /// Outputs that must be reproducible (solve_time is wall time).
    fn outputs(&self) -> Vec<f64> {
        [
            "i_b", "i_sc", "i_ex", "r_s_hat", "r_t_hat", "tau_hat", "soc_hat", "q_hat",
        ]
        .iter()
        .map(|n| self.get(n))
        .chain(
            ["controller", "estimator_step", "solve_path", "inputs_valid"]
                .iter()
                .map(|n| self.get_int(n) as f64),
        )
        .collect()
    }

    fn log_contains(&self, text: &str) -> bool {
        messages(self.env).iter().any(|m| m.message.contains(text))
    }
}

#[test]
fn bad_parameters_are_refused_naming_the_key() {
    let fmu = Fmu::new(1);
    assert_eq!(fmu.set("controller.mpc_minus.lambda1", -1.0), ERROR);
    assert!(fmu.log_contains("controller.mpc_minus.lambda1 = -1"));
    unsafe { assert_eq!(fmi2Reset(fmu.c), OK) };
    assert_eq!(fmu.set_int("arm", 9), ERROR);
    assert!(fmu.log_contains("arm = 9 is not an item of Arm"));
    unsafe { assert_eq!(fmi2Reset(fmu.c), OK) };
    // In range on its own, inconsistent with another key: refused at initialization, by name.
    assert_eq!(
        fmu.set("controller.mpc_plus_0p5hz.injection.i_ex_min", 20.0),
        OK
    );
    unsafe {
        assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
        assert_eq!(fmi2ExitInitializationMode(fmu.c), ERROR);
    }
    assert!(
        fmu.log_contains("controller.mpc_plus_0p5hz"),
        "{:?}",
        messages(fmu.env)
    );
}

#[test]
fn zero_command_until_inputs_are_valid_then_one_sample_delay() {
    let fmu = Fmu::new(2);
    fmu.init();
    // All inputs 0 (a master's initial connectors): zero command, a warning saying why.
    assert_eq!(fmu.step(0.0, 0.2), OK);
    assert_eq!(fmu.get("i_b"), 0.0);
    assert_eq!(fmu.get_int("inputs_valid"), 0);
    assert!(
        fmu.log_contains("soc_b = 0 is not in (0, 1]"),
        "{:?}",
        messages(fmu.env)
    );
    fmu.measure();
    // Output at 0.2 s: the command of sample 0 (invalid inputs), zero.
    assert_eq!(fmu.get("t_sample"), 0.0);
    // The sample at 0.2 s decides; its command is the output from 0.4 s (one-sample delay).
    assert_eq!(fmu.step(0.2, 0.1), OK);
    assert_eq!(
        fmu.get("i_b"),
        0.0,
        "mid-sample: the previous command is held"
    );
    assert_eq!(fmu.step(0.3, 0.1), OK);
    assert_eq!(fmu.get_int("inputs_valid"), 1);
    assert_ne!(fmu.get("i_b"), 0.0);
    assert_eq!(fmu.get("t_sample"), 0.2);
    assert_eq!(fmu.get_int("controller"), 2, "SIC starts with MPC+ 0.5 Hz");
}

#[test]
fn any_step_dividing_the_sample_time_gives_the_same_outputs_at_the_samples() {
    let run = |h: f64, env: usize| {
        let fmu = Fmu::new(env);
        fmu.init();
        fmu.measure();
        let n = (0.2 / h).round() as usize;
        let mut at_samples = Vec::new();
        let mut t = 0.0;
        for k in 0..40 * n {
            assert_eq!(fmu.step(t, h), OK, "{:?}", messages(env));
            t += h;
            if (k + 1) % n == 0 {
                at_samples.push(fmu.outputs());
            }
        }
        at_samples
    };
    let a = run(0.2, 3);
    let b = run(0.05, 4);
    assert_eq!(a, b);
}

#[test]
fn a_step_crossing_a_sample_instant_is_refused() {
    let fmu = Fmu::new(5);
    fmu.init();
    fmu.measure();
    assert_eq!(fmu.step(0.0, 0.3), ERROR);
    assert!(fmu.log_contains("crosses the controller's sample instant 0.2"));
}

#[test]
fn fmu_state_restored_and_deserialized_continues_identically() {
    let fmu = Fmu::new(6);
    fmu.init();
    fmu.measure();
    let mut t = 0.0;
    for _ in 0..30 {
        assert_eq!(fmu.step(t, 0.2), OK);
        t += 0.2;
    }
    let mut state: fmi2FMUstate = null_mut();
    unsafe { assert_eq!(fmi2GetFMUstate(fmu.c, &mut state), OK) };
    let t0 = t;
    let run = |t: &mut f64| {
        let mut out = Vec::new();
        for k in 0..30 {
            // Vary the inputs so the estimator and the warm start have something to remember.
            assert_eq!(fmu.set("i_cell", 1.0 + 0.1 * (k % 3) as f64), OK);
            assert_eq!(fmu.step(*t, 0.2), OK);
            *t += 0.2;
            out.push(fmu.outputs());
        }
        out
    };
    let first = run(&mut t);
    unsafe { assert_eq!(fmi2SetFMUstate(fmu.c, state), OK) };
    t = t0;
    assert_eq!(run(&mut t), first, "after fmi2SetFMUstate");

    let mut size = 0usize;
    unsafe { assert_eq!(fmi2SerializedFMUstateSize(fmu.c, state, &mut size), OK) };
    let mut bytes = vec![0u8; size];
    unsafe {
        assert_eq!(
            fmi2SerializeFMUstate(fmu.c, state, bytes.as_mut_ptr() as *mut fmi2Byte, size),
            OK
        )
    };
    let other = Fmu::new(7);
    let mut restored: fmi2FMUstate = null_mut();
    unsafe {
        assert_eq!(
            fmi2DeSerializeFMUstate(
                other.c,
                bytes.as_ptr() as *const fmi2Byte,
                size,
                &mut restored
            ),
            OK,
            "{:?}",
            messages(other.env)
        );
        assert_eq!(
            fmi2SetFMUstate(other.c, restored),
            OK,
            "{:?}",
            messages(other.env)
        );
    }
    let mut t = t0;
    let mut again = Vec::new();
    for k in 0..30 {
        assert_eq!(other.set("i_cell", 1.0 + 0.1 * (k % 3) as f64), OK);
        for (n, v) in MEASURED.iter().filter(|(n, _)| *n != "i_cell") {
            assert_eq!(other.set(n, *v), OK);
        }
        assert_eq!(other.step(t, 0.2), OK);
        t += 0.2;
        again.push(other.outputs());
    }
    assert_eq!(again, first, "after serialization into another instance");

    // Damaged bytes are refused with a reason, never crash.
    for cut in [0, 10, 57, size - 1] {
        let mut s: fmi2FMUstate = null_mut();
        let st = unsafe {
            fmi2DeSerializeFMUstate(other.c, bytes.as_ptr() as *const fmi2Byte, cut, &mut s)
        };
        assert_eq!(st, ERROR, "{cut} bytes");
        unsafe { fmi2Reset(other.c) };
    }
    unsafe { assert_eq!(fmi2FreeFMUstate(fmu.c, &mut state), OK) };
}

#[test]
fn null_and_foreign_pointers_are_refused() {
    unsafe {
        assert_eq!(fmi2DoStep(null_mut(), 0.0, 0.2, 1), ERROR);
        let mut x = 0u8;
        assert_eq!(fmi2Terminate(&mut x as *mut u8 as fmi2Component), ERROR);
        fmi2FreeInstance(null_mut());
    }
    let fmu = Fmu::new(8);
    fmu.init();
    let r = vr("i_b");
    unsafe {
        assert_eq!(fmi2GetReal(fmu.c, &r, 1, null_mut()), ERROR);
    }
    assert!(fmu.log_contains("is NULL"));
}
