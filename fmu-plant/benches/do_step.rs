//! Cost of one `fmi2DoStep` through the exported C function (instance registry lookup, state
//! machine, exact integration, noise draw), and of the physics step alone for comparison.

use std::ffi::CString;
use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use fmi2_sys::*;
use hess_plant::fmi::exports::*;
use hess_plant::fmi::variables::guid;
use hess_plant::physics::{Plant, PlantParams};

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
    unsafe {
        fmi2SetupExperiment(inst, 0, 0.0, 0.0, 0, 0.0);
        fmi2EnterInitializationMode(inst);
        fmi2ExitInitializationMode(inst);
    }
    // Currents alternate in sign so that no SoC drifts to its bound however long criterion runs.
    let (mut t, mut sign) = (0.0, 1.0);
    let vr = [0u32, 1];
    c.bench_function("fmi2SetReal(i_b, i_sc) + fmi2DoStep (h = 0.2 s)", |b| {
        b.iter(|| {
            sign = -sign;
            let v = [100.0 * sign, -50.0 * sign];
            let s = unsafe {
                fmi2SetReal(inst, vr.as_ptr(), 2, v.as_ptr())
                    | fmi2DoStep(inst, black_box(t), 0.2, 1)
            };
            t += 0.2;
            assert_eq!(s, fmi2Status_fmi2OK);
        })
    });
    unsafe { fmi2FreeInstance(inst) };

    let mut plant = Plant::new(PlantParams::default(), 0.0).unwrap();
    c.bench_function("physics Plant::step (h = 0.2 s)", |b| {
        b.iter(|| {
            sign = -sign;
            plant
                .step(black_box(100.0 * sign), black_box(-50.0 * sign), 0.2)
                .unwrap()
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
