//! DNV's libcosim (the Open Simulation Platform's master, through `libcosimpy`) as a second
//! co-simulation master beside fmpy (`tools/libcosim_checks.py`): the packaged plant alone,
//! and `HessSystem.ssp` loaded by libcosim natively. Each is compared bit for bit with fmpy
//! stepping the same binaries under libcosim's conventions (the script's docstring: every
//! connection passed once in initialization mode, a Jacobi step, time in integer nanoseconds) —
//! not fmpy's own SSP master, whose connections start at 0.0 (`ssp_fmpy.rs`).

use std::ffi::OsStr;
use std::path::Path;

fn run(check: &str, path: &Path, extra: &[&str]) {
    let mut args: Vec<&OsStr> = vec![OsStr::new(check), path.as_os_str()];
    args.extend(extra.iter().map(OsStr::new));
    let stdout = e2e::run_tool("libcosim_checks.py", &args);
    assert!(
        stdout.contains("bit-identical"),
        "libcosim_checks.py {check} did not report its comparison:\n{stdout}"
    );
}

#[test]
fn libcosim_steps_the_plant_as_fmpy_does() {
    let seed = e2e::seed::test_seed("libcosim_steps_the_plant_as_fmpy_does", 20261223);
    run(
        "plant",
        &e2e::plant_fmu(),
        &["--steps", "2000", "--seed", &seed.to_string()],
    );
}

#[test]
fn libcosim_runs_the_ssp_system_as_fmpy_does_under_its_conventions() {
    // 1200 s at 0.2 s: across the SIC switch from MPC+ 0.5 Hz to MPC+ 0.05 Hz at 1089 s.
    run("ssp", &e2e::system_ssp(), &["--steps", "6000"]);
}

#[test]
fn a_libcosim_user_sets_the_controller_s_arm() {
    // 3 = mpc-minus (the Integer code the model description documents): set before
    // initialization in both masters, read back from libcosim, the runs bit-identical.
    run(
        "ssp",
        &e2e::system_ssp(),
        &["--steps", "600", "--integer", "controller.arm=3"],
    );
}
