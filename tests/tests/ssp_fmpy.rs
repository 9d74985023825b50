//! `HessSystem.ssp` run by `hess simulate`'s SSP master and by fmpy's own
//! (`fmpy.ssp.simulation.simulate_ssp`, which also validates `SystemStructure.ssd` against the
//! SSP 1.0 schema): every column compared (`tools/ssp_compare.py`, ≤ 1e-9 relative; the run so
//! far is bit-identical). The run covers the SIC switch from MPC+ 0.5 Hz (T_s = 0.2 s) to MPC+
//! 0.05 Hz (T_s = 1 s) at the end of the first drive cycle (1089 s).

use orchestrator::fmi::ssp::simulate_ssp;

fn compare(stop: f64, step: f64) {
    let ssp = e2e::system_ssp();
    let dir = tempfile::tempdir().expect("temp dir");
    let csv = dir.path().join("hess.csv");
    let result = simulate_ssp(&ssp, 0.0, stop, step).expect("hess simulate HessSystem.ssp");
    assert_eq!(result.rows.len(), (stop / step).round() as usize);
    result.write_csv(&csv).expect("write csv");
    e2e::run_tool(
        "ssp_compare.py",
        &[
            ssp.as_os_str(),
            csv.as_os_str(),
            stop.to_string().as_ref(),
            step.to_string().as_ref(),
        ],
    );
}

#[test]
fn hess_and_fmpy_agree_on_every_column_across_the_sic_switch() {
    compare(1200.0, 0.2);
}

#[test]
fn hess_and_fmpy_agree_with_a_step_smaller_than_the_sample_time() {
    compare(30.0, 0.05);
}
