//! Cost of one `fmi3DoStep` through the exported C function (instance registry lookup, state
//! machine, exact integration, noise draw), and of the physics step alone for comparison.

use std::ffi::CString;
use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use fmi3_sys::*;
use hess_plant::fmi::exports::*;
use hess_plant::fmi::variables::guid;
use hess_plant::physics::{Plant, PlantParams};

fn bench(c: &mut Criterion) {
    // Through the FMI 3.0 functions (the controller's bench takes the FMI 2.0 ones: both
    // standards share every call below the thin C wrappers of `fmi-slave`).
    let token = CString::new(guid()).unwrap();
    let inst = unsafe {
        fmi3InstantiateCoSimulation(
            c"bench".as_ptr(),
            token.as_ptr(),
            std::ptr::null(),
            false,
            false,
            false,
            false,
            std::ptr::null(),
            0,
            std::ptr::null_mut(),
            None,
            None,
        )
    };
    assert!(!inst.is_null());
    unsafe {
        fmi3EnterInitializationMode(inst, false, 0.0, 0.0, false, 0.0);
        fmi3ExitInitializationMode(inst);
    }
    // Currents alternate in sign so that no SoC drifts to its bound however long criterion runs.
    let (mut t, mut sign) = (0.0, 1.0);
    let vr = [0u32, 1];
    let (mut event, mut terminate, mut early, mut last) = (false, false, false, 0.0);
    c.bench_function("fmi3SetFloat64(i_b, i_sc) + fmi3DoStep (h = 0.2 s)", |b| {
        b.iter(|| {
            sign = -sign;
            let v = [100.0 * sign, -50.0 * sign];
            let s = unsafe {
                fmi3SetFloat64(inst, vr.as_ptr(), 2, v.as_ptr(), 2)
                    | fmi3DoStep(
                        inst,
                        black_box(t),
                        0.2,
                        true,
                        &mut event,
                        &mut terminate,
                        &mut early,
                        &mut last,
                    )
            };
            t += 0.2;
            assert_eq!(s, fmi3Status_fmi3OK);
        })
    });
    unsafe { fmi3FreeInstance(inst) };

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
