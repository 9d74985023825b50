//! `hess run --timing fmu` and `HessSystem.ssp` (under the SSP master of `hess simulate`, which
//! matches fmpy's bit for bit, `ssp_fmpy.rs`) agree sample for sample: the SIC arm of the paper
//! preset over 1200 s (across the switch from MPC+ 0.5 Hz to MPC+ 0.05 Hz at 1089 s), with the
//! plant at its defaults as in the system and the controller at its defaults, which are the
//! tuned SIC arm `hess reproduce` scores (so the system runs what the report reports).

use orchestrator::fmi::ssp::{SspResult, Value, simulate_ssp};
use orchestrator::runner::config::{PAPER_PRESET, RunConfig};
use orchestrator::runner::experiment::arm_specs;
use orchestrator::runner::fmu_timing;

const STOP: f64 = 1200.0;
const STEP: f64 = 0.2;

fn column(r: &SspResult, name: &str) -> Vec<f64> {
    let j = r
        .columns
        .iter()
        .position(|c| c == name)
        .unwrap_or_else(|| panic!("no column {name}"));
    r.rows
        .iter()
        .map(|(_, v)| match v[j] {
            Value::Real(x) => x,
            Value::Integer(i) => i as f64,
            Value::Boolean(b) => b as i32 as f64,
        })
        .collect()
}

#[test]
fn hess_run_with_fmu_timing_agrees_with_the_system_sample_for_sample() {
    let system = simulate_ssp(&e2e::system_ssp(), 0.0, STOP, STEP).expect("system run");
    let mut cfg = RunConfig::from_toml("paper.toml", PAPER_PRESET).unwrap();
    cfg.plant.fmu = e2e::plant_fmu();
    // The system's controller FMU runs its estimator at its defaults, which are the SIC arm's as
    // `hess reproduce` scores it (`[sequential_tuned]` over `[estimator]`): the preset as it is.
    let (_, specs) = arm_specs(&cfg).unwrap();
    let mut spec = specs.into_iter().find(|s| s.name == "sic").unwrap();
    // The system's plant runs at its defaults (fmpy's SSP master applies no parameters).
    spec.plant_start_values.clear();
    spec.seed = 1;
    spec.duration_s = STOP;
    let run = fmu_timing::run_arm(&spec, |_| {});
    assert!(run.error.is_none(), "{:?}", run.error);

    // Row r of the system holds the values after the step that ends at (r + 1) STEP.
    let pairs = [
        ("controller.i_b", "i_b"),
        ("controller.i_sc", "i_sc"),
        ("controller.i_ex", "i_ex"),
        ("controller.r_s_hat", "r_s_hat"),
        ("controller.r_t_hat", "r_t_hat"),
        ("controller.tau_hat", "tau_hat"),
        ("controller.soc_hat", "soc_hat"),
        ("controller.q_hat", "q_hat_ah"),
        ("plant.soc_b", "soc_b"),
        ("plant.soc_sc", "soc_sc"),
        ("plant.soc_cell", "soc_cell"),
    ];
    let columns: Vec<Vec<f64>> = pairs.iter().map(|(c, _)| column(&system, c)).collect();
    let mut compared = 0;
    let mut switched = false;
    for s in run.samples.iter().skip(1) {
        let r = (s.t / STEP).round() as usize - 1;
        let ours = [
            s.i_b, s.i_sc, s.i_ex, s.r_s_hat, s.r_t_hat, s.tau_hat, s.soc_hat, s.q_hat_ah, s.soc_b,
            s.soc_sc, s.soc_cell,
        ];
        for ((name, _), (col, x)) in pairs.iter().zip(columns.iter().zip(ours)) {
            assert_eq!(
                col[r].to_bits(),
                x.to_bits(),
                "{name} at t = {}: system {} vs hess run {x}",
                s.t,
                col[r]
            );
        }
        switched |= (s.h - 1.0).abs() < 1e-6;
        compared += 1;
    }
    println!(
        "{compared} samples compared bit for bit on {} signals",
        pairs.len()
    );
    assert!(
        switched,
        "the run must reach the 1 s sample time of MPC+ 0.05 Hz"
    );
    assert!(compared > 5000);
}
