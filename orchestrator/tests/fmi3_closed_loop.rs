//! `hess run`'s closed loop over the project's FMI 3.0 plant (`HESS_FMU3`) gives the FMI 2.0
//! plant's (`HESS_FMU`) results bit for bit: the same arms of the shortened paper scenario
//! (one Manhattan cycle), every recorded sample (all fields but the solver's wall-clock time),
//! applied input and measurement compared through their JSON or `Debug` text (both print
//! floats round-trip exactly, so equal text is equal bits).

#[path = "fixtures/support.rs"]
mod support;

use orchestrator::runner::config::{PAPER_PRESET, RunConfig};
use orchestrator::runner::experiment::arm_specs;
use orchestrator::runner::run_arm;

fn config(fmu: std::path::PathBuf) -> RunConfig {
    let mut cfg = RunConfig::from_toml("paper.toml", PAPER_PRESET).unwrap();
    cfg.plant.fmu = fmu;
    cfg.scenario.cycles = 1;
    cfg.estimator.sequencer.switching = orchestrator::estimation::Switching::Durations {
        step1_s: 300.0,
        step2_s: 400.0,
    };
    cfg
}

/// A sample as JSON without `solve_time_us` (wall-clock time, different in every run).
fn without_clock(s: &orchestrator::runner::Sample) -> serde_json::Value {
    let mut v = serde_json::to_value(s).unwrap();
    v.as_object_mut().unwrap().remove("solve_time_us");
    v
}

#[test]
fn the_fmi3_plant_gives_the_fmi2_plants_closed_loop_bit_for_bit() {
    let fmi2 = config(support::plant_fmu());
    let fmi3 = config(support::project_fmu3(
        "HESS_FMU3",
        "target/fmu/fmi3/HessPlant.fmu",
    ));
    let (_, specs2) = arm_specs(&fmi2).unwrap();
    let (_, specs3) = arm_specs(&fmi3).unwrap();
    assert_eq!(specs2.len(), specs3.len());
    let mut compared = 0;
    for (s2, s3) in specs2.iter().zip(&specs3) {
        if !matches!(s2.name.as_str(), "sic" | "baseline") {
            continue;
        }
        let a = run_arm(s2, |_| {});
        let b = run_arm(s3, |_| {});
        assert!(a.error.is_none(), "FMI 2.0 {}: {:?}", s2.name, a.error);
        assert!(b.error.is_none(), "FMI 3.0 {}: {:?}", s3.name, b.error);
        assert_eq!(a.samples.len(), b.samples.len(), "{}", s2.name);
        for (x, y) in a.samples.iter().zip(&b.samples) {
            assert_eq!(
                without_clock(x),
                without_clock(y),
                "{}: sample at t = {} differs",
                s2.name,
                x.t
            );
        }
        assert_eq!(format!("{:?}", a.applied), format!("{:?}", b.applied));
        assert_eq!(
            format!("{:?}", a.final_measurement),
            format!("{:?}", b.final_measurement)
        );
        assert_eq!(
            format!("{:?}", a.initial_measurement),
            format!("{:?}", b.initial_measurement)
        );
        println!(
            "{}: {} samples and {} applied inputs bit-identical",
            s2.name,
            a.samples.len(),
            a.applied.len()
        );
        compared += 1;
    }
    assert!(
        compared >= 1,
        "no arm named sic or baseline in {:?}",
        specs2.iter().map(|s| &s.name).collect::<Vec<_>>()
    );
}

/// A step the plant refuses (a charging ramp fills the cell at t = 338.99 s) ends the FMI 3.0
/// run as it ends the FMI 2.0 one: `fmi3Discard` with `terminateSimulation`, the last successful
/// time recorded, no error — the two result tables byte for byte (fmpy 0.3.32 raises on an FMI 3.0
/// Discard, so the FMI 2.0 run, itself compared with fmpy, is the reference).
#[test]
fn a_discarded_step_ends_the_fmi3_simulation_as_the_fmi2_one() {
    use orchestrator::fmi::input::InputTable;
    use orchestrator::fmi::simulate::{SimulationOptions, simulate_file};
    let dir = tempfile::tempdir().unwrap();
    let ramp = dir.path().join("ramp.csv");
    std::fs::write(&ramp, "\"time\",\"i_b\"\n0.0,-50.0\n1000.0,50.0\n").unwrap();
    let options = SimulationOptions {
        start_time: None,
        stop_time: Some(1000.0),
        output_interval: Some(0.01),
        start_values: Default::default(),
        input: Some(InputTable::read_csv(&ramp).unwrap()),
        output_names: None,
    };
    let mut tables = Vec::new();
    for fmu in [
        support::plant_fmu(),
        support::project_fmu3("HESS_FMU3", "target/fmu/fmi3/HessPlant.fmu"),
    ] {
        let result = simulate_file(&fmu, &options).unwrap();
        assert!(
            result.error.is_none(),
            "{}: {:?}",
            fmu.display(),
            result.error
        );
        let last = result.samples.last().expect("samples").time;
        assert!(
            (last - 338.99).abs() < 1e-9,
            "{}: ends at {last}, not at the refused step",
            fmu.display()
        );
        let mut csv = Vec::new();
        result.write_csv(&mut csv).unwrap();
        tables.push(csv);
    }
    assert!(
        tables[0] == tables[1],
        "the FMI 2.0 and FMI 3.0 tables differ"
    );
}
