//! Cost of one controller sample: `fmi2SetReal` (6 inputs) + `fmi2DoStep` + `fmi2GetReal` (the
//! two commanded currents) through the exported C functions, against the same sample in-process
//! (`DigitalController::decide` + `publish`). SIC arm held in sequential step 1 (MPC+ 0.5 Hz with
//! the R_s Kalman filter, power tracking on; `estimator.sequencer.switching.step1_s` = 1e9 so
//! criterion's long runs stay in one step), T_s = 0.2 s, one doStep per sample, inputs varying
//! smoothly so that the MPC runs its warm path as in the closed loop.

use std::ffi::CString;
use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use fmi2_sys::*;
use hess_controller::fmi::exports::*;
use hess_controller::fmi::variables::{VARIABLES, guid};
use orchestrator::runner::digital::{DigitalConfig, DigitalController, DigitalInputs};

fn vr(name: &str) -> u32 {
    VARIABLES.iter().find(|v| v.name == name).unwrap().vr
}

fn measurements(k: u64) -> [f64; 6] {
    let x = k as f64;
    [
        0.0,
        0.8 - 1e-7 * x % 0.2,
        560.0 + 5.0 * (0.01 * x).sin(),
        1.0 + 0.5 * (0.5 * x).sin(),
        3.9 + 0.01 * (0.5 * x).cos(),
        385.0 + (0.1 * x).sin(),
    ]
}

fn bench(c: &mut Criterion) {
    let callbacks = fmi2CallbackFunctions {
        logger: None,
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: std::ptr::null_mut(),
    };
    let guid = CString::new(guid()).unwrap();
    let inst = unsafe {
        fmi2Instantiate(
            c"bench".as_ptr(),
            fmi2Type_fmi2CoSimulation,
            guid.as_ptr(),
            std::ptr::null(),
            &callbacks,
            0,
            0,
        )
    };
    assert!(!inst.is_null());
    let hold = vr("estimator.sequencer.switching.step1_s");
    unsafe {
        assert_eq!(fmi2SetReal(inst, &hold, 1, &1e9), fmi2Status_fmi2OK);
        fmi2SetupExperiment(inst, 0, 0.0, 0.0, 0, 0.0);
        fmi2EnterInitializationMode(inst);
        assert_eq!(fmi2ExitInitializationMode(inst), fmi2Status_fmi2OK);
    }
    let inputs: Vec<u32> = ["p_demand", "soc_b", "v_sc", "i_cell", "v_cell", "v_b"]
        .iter()
        .map(|n| vr(n))
        .collect();
    let outputs = [vr("i_b"), vr("i_sc")];
    let mut k = 0u64;
    let mut out = [0.0; 2];
    c.bench_function(
        "controller doStep through the C ABI (SIC step 1, warm path)",
        |b| {
            b.iter(|| {
                let y = measurements(k);
                unsafe {
                    fmi2SetReal(inst, inputs.as_ptr(), 6, y.as_ptr());
                    let s = fmi2DoStep(inst, k as f64 * 0.2, 0.2, 1);
                    debug_assert_eq!(s, fmi2Status_fmi2OK);
                    fmi2GetReal(inst, outputs.as_ptr(), 2, out.as_mut_ptr());
                }
                k += 1;
                black_box(out)
            })
        },
    );
    unsafe { fmi2FreeInstance(inst) };

    let mut cfg = DigitalConfig::default();
    if let orchestrator::estimation::Switching::Durations { step1_s, .. } =
        &mut cfg.estimator.sequencer.switching
    {
        *step1_s = 1e9;
    }
    let mut unit = DigitalController::new(cfg, 0.0).unwrap();
    let mut k = 0u64;
    c.bench_function("controller sample in-process (same arm and inputs)", |b| {
        b.iter(|| {
            let y = measurements(k);
            let m = DigitalInputs {
                p_demand_kw: y[0],
                soc_b: y[1],
                v_sc: y[2],
                i_cell: y[3],
                v_cell: y[4],
                v_b: y[5],
            };
            black_box(unit.decide(&m));
            unit.publish();
            k += 1;
            black_box((unit.output().i_b, unit.output().i_sc))
        })
    });
}

criterion_group! {
    name = benches;
    // No plots: a machine without fonts would fail to draw them.
    config = Criterion::default().without_plots();
    targets = bench
}
criterion_main!(benches);
