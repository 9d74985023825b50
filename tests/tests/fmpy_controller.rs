//! The packaged controller FMU checked by fmpy: `fmpy validate` finds no problem, and fmpy's
//! `simulate_fmu` drives it (zero command on the first sample's zero inputs is not what fmpy
//! sees: it sets the inputs before the first step; the command follows one sample later).

use std::process::Command;

fn python(script: &str) -> String {
    let fmu = e2e::controller_fmu();
    let out = Command::new(e2e::python())
        .arg("-c")
        .arg(script)
        .arg(&fmu)
        .output()
        .expect("run python");
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&out.stderr);
    println!("{stdout}");
    assert!(out.status.success(), "python failed:\n{stdout}\n{stderr}");
    stdout
}

#[test]
fn fmpy_validate_reports_no_problem() {
    python(
        "import sys\nfrom fmpy.validation import validate_fmu\n\
         problems = validate_fmu(sys.argv[1])\n\
         print('\\n'.join(problems) or 'no problems')\nsys.exit(1 if problems else 0)\n",
    );
}

#[test]
fn fmpy_simulates_it_with_a_command_one_sample_after_the_measurements() {
    let out = python(
        "import sys, numpy as np, fmpy\n\
         names = ['soc_b', 'v_sc', 'i_cell', 'v_cell', 'v_b']\n\
         inp = np.array([(0.0, 0.8, 560.0, 1.0, 4.0, 390.0), (10.0, 0.8, 560.0, 1.0, 4.0, 390.0)],\n\
             dtype=[('time', float)] + [(n, float) for n in names])\n\
         r = fmpy.simulate_fmu(sys.argv[1], stop_time=2.0, step_size=0.1, output_interval=0.1, input=inp,\n\
             output=['i_b', 't_sample', 'inputs_valid', 'controller'])\n\
         for row in r: print('ROW', repr(float(row['time'])), repr(float(row['i_b'])), repr(float(row['t_sample'])), int(row['inputs_valid']), int(row['controller']))\n",
    );
    let rows: Vec<Vec<f64>> = out
        .lines()
        .filter_map(|l| l.strip_prefix("ROW "))
        .map(|l| l.split(' ').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 21);
    for r in &rows {
        let (t, i_b, t_sample, valid, controller) = (r[0], r[1], r[2], r[3], r[4]);
        if t < 0.2 - 1e-9 {
            // Before the first sample's command is out: zero.
            assert_eq!((i_b, valid), (0.0, 0.0), "t = {t}");
        } else {
            // The command out at t was decided at the sample before t's sample interval.
            let k = ((t + 1e-9) / 0.2).floor();
            assert!(
                (t_sample - 0.2 * (k - 1.0)).abs() < 1e-9,
                "t = {t}: {t_sample}"
            );
            assert_eq!((valid, controller), (1.0, 2.0), "t = {t}");
            assert!(i_b != 0.0);
        }
    }
}

/// The README's example: the controller FMU driven by hand-written fmpy code against a plant FMU.
#[test]
fn the_readme_script_couples_the_controller_to_a_plant_in_fmpy() {
    let out = Command::new(e2e::python())
        .arg(e2e::workspace_root().join("tools/controller_with_fmpy.py"))
        .arg(e2e::controller_fmu())
        .arg(e2e::plant_fmu())
        .arg("20")
        .output()
        .expect("run python");
    let stdout = String::from_utf8_lossy(&out.stdout);
    println!("{stdout}");
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let end = stdout
        .lines()
        .find(|l| l.starts_with("end: SoC battery"))
        .expect("final line");
    // 20 s of the cycle under the SIC arm: the battery has delivered something, R_s is estimated.
    assert!(end.contains("(step 1)"), "{end}");
    assert!(!end.contains("SoC battery 0.8000"), "{end}");
}
