//! Instantiate/step/free cycles of the controller FMU through the importer, for
//! `tools/valgrind_check.sh`: `controller_leak_cycles FMU [CYCLES]` (default 1000). Each cycle
//! picks an arm (all five in turn), initialises, steps 10 times (the first with the zero inputs a
//! master starts with, then varying measurements), reads every output, takes, serializes,
//! deserializes and frees FMU states, forces one refused step (crossing a sample instant) and
//! one refused call, resets and drops the instance. The FMU is reopened every 250 cycles
//! (unzip, dlopen, dlclose). Under valgrind any definite or indirect leak fails the run.

use orchestrator::fmi::model_description::FmiVersion;
use orchestrator::fmi::{Fmu, ValueType};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = args
        .next()
        .ok_or("usage: controller_leak_cycles FMU [CYCLES]")?;
    let cycles: usize = args.next().map_or(Ok(1000), |s| s.parse())?;
    let mut fmu = Fmu::open(&path)?;
    let md = fmu.model_description();
    let real_out: Vec<u32> = md
        .outputs()
        .filter(|v| matches!(v.value_type, ValueType::Real | ValueType::Float64))
        .map(|v| v.value_reference)
        .collect();
    let int_out: Vec<u32> = md
        .outputs()
        .filter(|v| matches!(v.value_type, ValueType::Integer | ValueType::Int32))
        .map(|v| v.value_reference)
        .collect();
    let mut checksum = 0.0;
    for cycle in 0..cycles {
        if cycle > 0 && cycle % 250 == 0 {
            fmu = Fmu::open(&path)?;
        }
        let mut inst = fmu.instantiate(&format!("leak{cycle}"))?;
        // An Integer code in FMI 2.0, an Enumeration (set as Int64) in FMI 3.0.
        let fmi3 = fmu.model_description().fmi == FmiVersion::Fmi3;
        let arm_type = if fmi3 {
            ValueType::Int64
        } else {
            ValueType::Integer
        };
        let arm = inst.value_reference("arm", arm_type)?;
        let inputs: Vec<u32> = ["soc_b", "v_sc", "i_cell", "v_cell", "v_b"]
            .iter()
            .map(|n| inst.value_reference(n, ValueType::Real))
            .collect::<Result<_, _>>()?;
        let code = (cycle % 5) as i32 + 1;
        if fmi3 {
            inst.set_int64(&[arm], &[i64::from(code)])?;
        } else {
            inst.set_integer(&[arm], &[code])?;
        }
        inst.setup_experiment(None, 0.0, None)?;
        inst.enter_initialization_mode()?;
        inst.exit_initialization_mode()?;
        let mut out = vec![0.0; real_out.len()];
        let mut iout = vec![0; int_out.len()];
        let mut t = 0.0;
        for k in 0..10 {
            if k > 0 {
                let x = (cycle * 10 + k) as f64;
                inst.set_real(
                    &inputs,
                    &[
                        0.8,
                        560.0 + (0.3 * x).sin(),
                        2.0 * (0.7 * x).cos(),
                        4.0,
                        390.0,
                    ],
                )?;
            }
            inst.do_step(t, 0.2)?;
            t += 0.2;
            inst.get_real(&real_out, &mut out)?;
            inst.get_integer(&int_out, &mut iout)?;
            checksum += out.iter().filter(|x| x.is_finite()).sum::<f64>();
        }
        let state = inst.get_fmu_state()?;
        let bytes = inst.serialize_fmu_state(&state)?;
        let copy = inst.deserialize_fmu_state(&bytes)?;
        inst.set_fmu_state(&copy)?;
        inst.free_fmu_state(copy)?;
        // A state not freed explicitly: the FMU frees it with the instance.
        let _kept = inst.get_fmu_state()?;
        inst.free_fmu_state(state)?;
        // A step crossing a sample instant, then a refused call.
        assert!(
            inst.do_step(t, 1.3).is_err(),
            "a crossing step must be refused"
        );
        let _ = inst.set_real(&[9999], &[1.0]);
        inst.reset()?;
        drop(inst);
    }
    println!("{cycles} instantiate/step/free cycles done (checksum {checksum:.6e})");
    Ok(())
}
