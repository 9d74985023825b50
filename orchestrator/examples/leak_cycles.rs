//! Instantiate/step/free cycles of an FMU through the importer, for `tools/valgrind_check.sh`:
//! `leak_cycles FMU [CYCLES]` (default 1000). Each cycle instantiates, initialises, steps 10 times
//! with varying inputs, reads every output, takes, serializes, deserializes and frees FMU states,
//! forces one refused step (fmi2Discard) and one refused call (fmi2Error, then reset), and drops
//! the instance. The FMU is also opened and dropped a few times (unzip, dlopen, dlclose). Under
//! valgrind any definite or indirect leak fails the run.

use orchestrator::fmi::{Fmu, Status, ValueType};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = args.next().ok_or("usage: leak_cycles FMU [CYCLES]")?;
    let cycles: usize = args.next().map_or(Ok(1000), |s| s.parse())?;
    let reopen_every = 250;
    let mut fmu = Fmu::open(&path)?;
    let outputs: Vec<u32> = fmu
        .model_description()
        .outputs()
        .map(|v| v.value_reference)
        .collect();
    let mut checksum = 0.0;
    for cycle in 0..cycles {
        if cycle > 0 && cycle % reopen_every == 0 {
            fmu = Fmu::open(&path)?;
        }
        let mut inst = fmu.instantiate(&format!("leak{cycle}"))?;
        let (i_b, i_sc) = (
            inst.value_reference("i_b", ValueType::Real)?,
            inst.value_reference("i_sc", ValueType::Real)?,
        );
        inst.setup_experiment(None, 0.0, None)?;
        inst.enter_initialization_mode()?;
        inst.exit_initialization_mode()?;
        let mut out = vec![0.0; outputs.len()];
        let mut t = 0.0;
        for k in 0..10 {
            let x = (cycle * 10 + k) as f64;
            inst.set_real(
                &[i_b, i_sc],
                &[50.0 * (0.1 * x).sin(), 20.0 * (0.3 * x).cos()],
            )?;
            inst.do_step(t, 1.0)?;
            t += 1.0;
            inst.get_real(&outputs, &mut out)?;
            checksum += out.iter().sum::<f64>();
        }
        let state = inst.get_fmu_state()?;
        let bytes = inst.serialize_fmu_state(&state)?;
        let copy = inst.deserialize_fmu_state(&bytes)?;
        inst.set_fmu_state(&copy)?;
        inst.free_fmu_state(copy)?;
        // A state not freed explicitly: the FMU frees it with the instance.
        let _kept = inst.get_fmu_state()?;
        inst.free_fmu_state(state)?;
        // A step the physics refuses (SC discharged far beyond empty), then a refused call.
        inst.set_real(&[i_sc], &[1e5])?;
        let refused = inst.do_step(t, 100.0);
        assert!(
            matches!(refused, Ok(Status::Discard)),
            "expected fmi2Discard, got {refused:?}"
        );
        let _ = inst.set_real(&[9999], &[1.0]);
        inst.reset()?;
        drop(inst);
    }
    println!("{cycles} instantiate/step/free cycles done (checksum {checksum:.6e})");
    Ok(())
}
