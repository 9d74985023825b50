//! FMI 3.0 Co-Simulation: `hess simulate` against `fmpy.simulate_fmu` (fmpy 0.3.32's FMI 3.0
//! loop) through `tools/fmpy_compare.py`, and `hess info` against `fmpy info`, on FMUs of
//! different shapes: pythonfmu3 FMUs (Float64 only; Int32, Boolean and String; arrays of one
//! element), the C fixture `fixtures/cosim3.c` (Int64, an array, a String) and the project's
//! own FMI 3.0 plant and controller (`HESS_FMU3`, `HESS_CONTROLLER_FMU3`). Every comparison
//! must give the *byte-identical* CSV file, not only values within 1e-12.

#[path = "fixtures/support.rs"]
mod support;

#[path = "fixtures/fmi3_fixture.rs"]
mod fmi3_fixture;

use std::path::Path;
use std::process::Command;

use support::*;

/// `fmpy_compare` that also requires the two CSV files to be equal byte for byte.
fn compare_identical(fmu: &Path, args: &[&str], envs: &[(String, String)]) -> String {
    let report = fmpy_compare(fmu, args, envs);
    assert!(
        report.contains("byte-identical"),
        "{}: values agree but the CSV text differs from fmpy's: {report}",
        fmu.display()
    );
    eprintln!("{} {args:?}: {report}", fmu.display());
    report
}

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
        let args = [
            "--input",
            csv.to_str().unwrap(),
            "--stop-time",
            &stop.to_string(),
            "--output-interval",
            interval,
        ];
        eprint!("{case}: ");
        compare_identical(fmu, &args, envs);
    }
}

fn info_matches_fmpy(fmu: &Path, envs: &[(String, String)]) {
    let hess = Command::new(hess()).arg("info").arg(fmu).output().unwrap();
    let fmpy = Command::new(python())
        .args(["-m", "fmpy.cli", "info"])
        .arg(fmu)
        .envs(envs.iter().map(|(k, v)| (k.as_str(), v.as_str())))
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
    let hess = String::from_utf8_lossy(&hess.stdout);
    assert!(hess.contains("FMI Version        3.0"), "{hess}");
    assert_eq!(hess, String::from_utf8_lossy(&fmpy.stdout));
}

#[test]
fn pythonfmu3_float64_fmu_matches_fmpy() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = build_pythonfmu3(dir.path(), "PyAdder3");
    let env = pythonfmu3_env();
    // DefaultExperiment 0..2 s at 0.01 s; start values of a tunable parameter and an input.
    compare_identical(&fmu, &["--start", "k=-1.25", "--start", "u2=0.75"], &env);
    compare_all_inputs(&fmu, "u1", 2.0, 2.0, "0.05", &env);
    info_matches_fmpy(&fmu, &env);
}

#[test]
fn pythonfmu3_int32_boolean_string_fmu_matches_fmpy() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = build_pythonfmu3(dir.path(), "PyTypes3");
    let env = pythonfmu3_env();
    compare_identical(
        &fmu,
        &[
            "--start",
            "offset=5",
            "--start",
            "invert=true",
            "--start",
            "name=abc",
            "--start",
            "u=0.75",
            "--stop-time",
            "0.5",
            "--output-interval",
            "0.05",
        ],
        &env,
    );
    // Float64, Int32 and Boolean inputs from a table; the discrete ones change between and on
    // grid points (input events: variable communication steps).
    let csv = dir.path().join("types.csv");
    write_input(
        &csv,
        &["time", "u", "add", "enable"],
        &[
            &[0.0, 0.0, 0.0, 1.0],
            &[0.23, 0.9, 2.0, 1.0],
            &[0.5, 0.9, 2.7, 0.0],
            &[0.5, 0.2, -3.0, 0.0],
            &[0.81, 1.4, 4.0, 1.0],
            &[1.0, 1.0, 4.0, 1.0],
        ],
    );
    compare_identical(
        &fmu,
        &[
            "--input",
            csv.to_str().unwrap(),
            "--stop-time",
            "1",
            "--output-interval",
            "0.1",
        ],
        &env,
    );
    info_matches_fmpy(&fmu, &env);
}

#[test]
fn pythonfmu3_arrays_of_one_element_match_fmpy() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = build_pythonfmu3(dir.path(), "PyArray3");
    let env = pythonfmu3_env();
    // `y` is an array: fmpy writes it with '{:.16g}', not repr.
    compare_identical(
        &fmu,
        &[
            "--start",
            "gain=0.1",
            "--start",
            "u=0.7",
            "--stop-time",
            "1",
            "--output-interval",
            "0.01",
        ],
        &env,
    );
    compare_all_inputs(&fmu, "u", 3.0, 1.0, "0.02", &env);
    info_matches_fmpy(&fmu, &env);
}

#[test]
fn c_fixture_fmi3_int64_string_and_array_match_fmpy() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = fmi3_fixture::build(dir.path(), "cosim3", &fmi3_fixture::Variant::default());
    compare_identical(
        &fmu,
        &["--start", "gain=3", "--start", "big=-4000000000"],
        &[],
    );
    compare_all_inputs(&fmu, "u", 1.7, 4.0, "0.1", &[]);
    info_matches_fmpy(&fmu, &[]);
}

/// The project's FMI 3.0 plant (`HESS_FMU3`, default `target/fmu/fmi3/HessPlant.fmu`).
#[test]
fn project_fmi3_plant_matches_fmpy() {
    let fmu = project_fmu3("HESS_FMU3", "target/fmu/fmi3/HessPlant.fmu");
    compare_all_inputs(&fmu, "i_b", 80.0, 60.0, "0.1", &[]);
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("both.csv");
    write_both_currents(&csv);
    compare_identical(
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
    info_matches_fmpy(&fmu, &[]);
}

/// The project's FMI 3.0 controller (`HESS_CONTROLLER_FMU3`, default
/// `target/fmu/fmi3/HessController.fmu`), over its default experiment.
#[test]
fn project_fmi3_controller_matches_fmpy() {
    let fmu = project_fmu3("HESS_CONTROLLER_FMU3", "target/fmu/fmi3/HessController.fmu");
    compare_identical(&fmu, &["--stop-time", "20"], &[]);
    info_matches_fmpy(&fmu, &[]);
}
