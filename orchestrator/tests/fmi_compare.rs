//! `hess simulate` against `fmpy.simulate_fmu`, through `tools/fmpy_compare.py`: same time
//! column, every output within 1e-12 relative. For the C fixture FMU, a pythonfmu FMU (a
//! different exporter) and the plant FMU, each with step, ramp and repeated-timestamp inputs.

#[path = "fixtures/support.rs"]
mod support;

use std::path::{Path, PathBuf};
use std::process::Command;

use support::*;

fn compare_all_inputs(
    fmu: &Path,
    input_name: &str,
    amplitude: f64,
    stop: f64,
    interval: &str,
    envs: &[(String, String)],
) {
    let dir = tempfile::tempdir().unwrap();
    for (case, csv) in standard_inputs(dir.path(), input_name, amplitude, stop) {
        let report = fmpy_compare(
            fmu,
            &[
                "--input",
                csv.to_str().unwrap(),
                "--stop-time",
                &stop.to_string(),
                "--output-interval",
                interval,
            ],
            envs,
        );
        eprintln!("{} / {case}: {report}", fmu.display());
    }
}

#[test]
fn c_fixture_default_experiment_matches_fmpy() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = build_fixture_fmu(dir.path(), "cosim", &Variant::default());
    // No options: DefaultExperiment (0..4 s, step 0.1), all outputs, start values applied.
    fmpy_compare(
        &fmu,
        &[
            "--start",
            "gain=3",
            "--start",
            "offset=-1.5",
            "--start",
            "mode=2",
        ],
        &[],
    );
}

#[test]
fn c_fixture_inputs_match_fmpy() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = build_fixture_fmu(dir.path(), "cosim", &Variant::default());
    compare_all_inputs(&fmu, "u", 3.7, 4.0, "0.1", &[]);
}

#[test]
fn c_fixture_fixed_step_ignores_input_events_like_fmpy() {
    // canHandleVariableCommunicationStepSize="false": no extra communication points at jumps.
    let dir = tempfile::tempdir().unwrap();
    let variant = Variant {
        variable_step: false,
        ..Variant::default()
    };
    let fmu = build_fixture_fmu(dir.path(), "cosim", &variant);
    compare_all_inputs(&fmu, "u", 1.3, 4.0, "0.1", &[]);
    // A stop time off the grid: fmpy stops at the last full step.
    fmpy_compare(
        &fmu,
        &["--stop-time", "1.05", "--output-interval", "0.1"],
        &[],
    );
}

#[test]
fn c_fixture_discrete_integer_input_matches_fmpy() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = build_fixture_fmu(dir.path(), "cosim", &Variant::default());
    let csv = dir.path().join("mode.csv");
    write_input(
        &csv,
        &["time", "u", "mode"],
        &[
            &[0.0, 1.0, 0.0],
            &[0.55, 2.0, 1.0],
            &[1.0, 2.0, 3.0],
            &[1.0, -1.0, 3.7],
            &[2.0, 0.0, -2.2],
        ],
    );
    fmpy_compare(
        &fmu,
        &[
            "--input",
            csv.to_str().unwrap(),
            "--stop-time",
            "2.5",
            "--output-interval",
            "0.2",
        ],
        &[],
    );
}

fn build_pythonfmu(dir: &Path) -> PathBuf {
    build_python_fmu(&python(), "pythonfmu", "PyIntegrator", dir)
}

#[test]
fn pythonfmu_fmu_matches_fmpy() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = build_pythonfmu(dir.path());
    let env = pythonfmu_env(&python());
    fmpy_compare(&fmu, &["--start", "k=-1.25"], &env);
    compare_all_inputs(&fmu, "u", 2.0, 2.0, "0.05", &env);
}

#[test]
fn pythonfmu_info_matches_fmpy_info() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = build_pythonfmu(dir.path());
    let hess = Command::new(hess()).arg("info").arg(&fmu).output().unwrap();
    let fmpy = Command::new(python())
        .args(["-m", "fmpy.cli", "info"])
        .arg(&fmu)
        .output()
        .unwrap();
    assert!(
        hess.status.success(),
        "{}",
        String::from_utf8_lossy(&hess.stderr)
    );
    assert!(
        fmpy.status.success(),
        "{}",
        String::from_utf8_lossy(&fmpy.stderr)
    );
    assert_eq!(
        String::from_utf8_lossy(&hess.stdout),
        String::from_utf8_lossy(&fmpy.stdout)
    );
}

#[test]
fn c_fixture_info_matches_fmpy_info() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = build_fixture_fmu(dir.path(), "cosim", &Variant::default());
    let hess = Command::new(hess()).arg("info").arg(&fmu).output().unwrap();
    let fmpy = Command::new(python())
        .args(["-m", "fmpy.cli", "info"])
        .arg(&fmu)
        .output()
        .unwrap();
    assert!(
        hess.status.success(),
        "{}",
        String::from_utf8_lossy(&hess.stderr)
    );
    assert_eq!(
        String::from_utf8_lossy(&hess.stdout),
        String::from_utf8_lossy(&fmpy.stdout)
    );
}

/// The plant FMU (`cargo xtask package-fmu`, or `HESS_FMU`).

#[test]
fn plant_fmu_battery_current_inputs_match_fmpy() {
    let fmu = plant_fmu();
    // Battery current i_b in A (SC current held at its start value), 0..60 s at 0.1 s.
    compare_all_inputs(&fmu, "i_b", 80.0, 60.0, "0.1", &[]);
}

#[test]
fn plant_fmu_both_currents_match_fmpy() {
    let fmu = plant_fmu();
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("both.csv");
    write_both_currents(&csv);
    fmpy_compare(
        &fmu,
        &[
            "--input",
            csv.to_str().unwrap(),
            "--stop-time",
            "45",
            "--output-interval",
            "0.2",
            "--start",
            "seed=7",
        ],
        &[],
    );
    drop(dir);
}
