//! The packaged plant FMU checked by fmpy, the reference importer (`tools/fmu_checks.py`):
//! validation, closed-form trajectories at several step sizes, two instances in one process, and
//! an FMU state serialized in one process and restored in another; and the same results, byte for
//! byte, from the FMU with the native (host-glibc) binary.

fn run_check(check: &str) {
    run_check_with(check, &[]);
}

fn run_check_with(check: &str, extra: &[&std::path::Path]) {
    let fmu = e2e::plant_fmu();
    let mut args = vec![fmu.as_os_str(), std::ffi::OsStr::new(check)];
    args.extend(extra.iter().map(|p| p.as_os_str()));
    e2e::run_tool("fmu_checks.py", &args);
}

#[test]
fn fmpy_validate_reports_no_problem() {
    run_check("validate");
}

#[test]
fn fmpy_reads_the_parameter_ranges_the_fmu_enforces() {
    run_check("ranges");
}

#[test]
fn fmpy_simulation_matches_the_closed_form_at_several_step_sizes() {
    run_check("closed-form");
}

#[test]
fn two_instances_in_one_fmpy_process_do_not_interfere() {
    run_check("two-instances");
}

#[test]
fn fmu_state_serialized_in_one_process_continues_identically_in_another() {
    run_check("state-across-processes");
}

#[test]
fn portable_and_native_binaries_give_byte_identical_results() {
    run_check_with("same-results", &[&e2e::native_plant_fmu()]);
}
