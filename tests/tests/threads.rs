//! N instances stepped concurrently from N threads give, bit for bit, the results of the same
//! instances stepped one after the other: through the C ABI (the plant linked in) and through the
//! importer on the packaged FMU (one loaded library shared by all threads).

use std::ffi::CString;
use std::sync::{Arc, Barrier};

use e2e::{callbacks, plant_fmu};
use fmi2_sys::*;
use hess_plant::fmi::exports::*;
use hess_plant::fmi::variables::guid;
use orchestrator::fmi::{Fmu, ValueType};

const N: usize = 6;
const STEPS: usize = 20_000;
const OK: fmi2Status = fmi2Status_fmi2OK;

/// Inputs of instance `k` at step `j` (different per instance; some steps charge, some discharge).
fn inputs(k: usize, j: usize) -> [f64; 2] {
    let x = j as f64 * 0.01 + k as f64;
    [
        60.0 * (0.7 * x).sin() + 5.0 * k as f64,
        40.0 * (1.3 * x).cos(),
    ]
}

/// Every output after every 100th step, as bits.
fn run_c_abi(k: usize, start: Option<&Barrier>) -> Vec<u64> {
    let cb = Box::new(callbacks(10_000 + k));
    let name = CString::new(format!("thread{k}")).unwrap();
    let guid = CString::new(guid()).unwrap();
    let outputs: Vec<u32> = (10..=28).collect();
    let mut trace = Vec::new();
    unsafe {
        let c = fmi2Instantiate(
            name.as_ptr(),
            fmi2Type_fmi2CoSimulation,
            guid.as_ptr(),
            std::ptr::null(),
            &*cb,
            0,
            0,
        );
        assert!(!c.is_null());
        let seed = 7 + k as i32;
        assert_eq!(fmi2SetInteger(c, &151, 1, &seed), OK);
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(fmi2EnterInitializationMode(c), OK);
        assert_eq!(fmi2ExitInitializationMode(c), OK);
        if let Some(b) = start {
            b.wait();
        }
        let mut out = vec![0.0; outputs.len()];
        for j in 0..STEPS {
            let u = inputs(k, j);
            assert_eq!(fmi2SetReal(c, [0u32, 1].as_ptr(), 2, u.as_ptr()), OK);
            assert_eq!(
                fmi2DoStep(c, 0.2 * j as f64, 0.2, 1),
                OK,
                "instance {k} step {j}"
            );
            if j % 100 == 0 {
                assert_eq!(
                    fmi2GetReal(c, outputs.as_ptr(), outputs.len(), out.as_mut_ptr()),
                    OK
                );
                trace.extend(out.iter().map(|x| x.to_bits()));
            }
        }
        fmi2FreeInstance(c);
    }
    trace
}

fn run_importer(fmu: &Fmu, k: usize, start: Option<&Barrier>) -> Vec<u64> {
    let mut inst = fmu.instantiate(&format!("thread{k}")).unwrap();
    let vrs = [
        inst.value_reference("i_b", ValueType::Real).unwrap(),
        inst.value_reference("i_sc", ValueType::Real).unwrap(),
    ];
    let outputs: Vec<u32> = fmu
        .model_description()
        .outputs()
        .map(|v| v.value_reference)
        .collect();
    inst.set_integer_by_name(&["seed"], &[7 + k as i32])
        .unwrap();
    inst.setup_experiment(None, 0.0, None).unwrap();
    inst.enter_initialization_mode().unwrap();
    inst.exit_initialization_mode().unwrap();
    if let Some(b) = start {
        b.wait();
    }
    let mut out = vec![0.0; outputs.len()];
    let mut trace = Vec::new();
    for j in 0..STEPS {
        inst.set_real(&vrs, &inputs(k, j)).unwrap();
        inst.do_step(0.2 * j as f64, 0.2).unwrap();
        if j % 100 == 0 {
            inst.get_real(&outputs, &mut out).unwrap();
            trace.extend(out.iter().map(|x| x.to_bits()));
        }
    }
    trace
}

#[test]
fn c_abi_instances_in_threads_match_sequential_bit_for_bit() {
    let sequential: Vec<Vec<u64>> = (0..N).map(|k| run_c_abi(k, None)).collect();
    let barrier = Arc::new(Barrier::new(N));
    let concurrent: Vec<Vec<u64>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..N)
            .map(|k| {
                let b = Arc::clone(&barrier);
                s.spawn(move || run_c_abi(k, Some(&b)))
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for k in 0..N {
        assert_eq!(sequential[k].len(), concurrent[k].len());
        assert!(
            sequential[k] == concurrent[k],
            "instance {k}: concurrent run differs from the sequential one"
        );
    }
    assert_ne!(
        sequential[0], sequential[1],
        "instances differ from each other"
    );
    println!(
        "C ABI: {N} threads × {STEPS} steps, {} values each, identical bit for bit",
        sequential[0].len()
    );
}

#[test]
fn importer_instances_in_threads_match_sequential_bit_for_bit() {
    let fmu = Fmu::open(plant_fmu()).unwrap();
    let sequential: Vec<Vec<u64>> = (0..N).map(|k| run_importer(&fmu, k, None)).collect();
    let barrier = Arc::new(Barrier::new(N));
    let concurrent: Vec<Vec<u64>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..N)
            .map(|k| {
                let b = Arc::clone(&barrier);
                let fmu = &fmu;
                s.spawn(move || run_importer(fmu, k, Some(&b)))
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for k in 0..N {
        assert!(
            sequential[k] == concurrent[k],
            "instance {k}: concurrent run differs from the sequential one"
        );
    }
    // The packaged FMU and the linked-in plant compute the same thing.
    assert!(
        sequential[2] == run_c_abi(2, None),
        "packaged FMU vs plant crate"
    );
    println!("importer: {N} threads × {STEPS} steps on one loaded FMU, identical bit for bit");
}
