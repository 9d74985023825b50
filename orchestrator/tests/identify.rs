//! `hess identify` on a cycler log: a log simulated from the estimators' own cell model (fixed,
//! printed seed) is identified, and every kind of bad file gets an error naming its row or
//! column. No FMU needed.

#[path = "../../tests/src/seed.rs"]
mod seed;

use std::path::Path;

use orchestrator::estimation::cell_model::{CellModel, CellParams};
use orchestrator::estimation::{EstimatorConfig, Method, OcvModel, Switching};
use orchestrator::identify::log::{CurrentSign, read};
use orchestrator::identify::{Job, identify};

const SWITCHING: Switching = Switching::Durations {
    step1_s: 600.0,
    step2_s: 600.0,
};

/// A 1 Hz cycler log of a 2.4 Ah cell under a pulsed current with a 0.05 Hz tone, 1 mV noise.
fn cycler_log(seed: u64) -> String {
    let model = CellModel {
        ocv: OcvModel::default(),
        eta: 0.98,
    };
    let p = CellParams {
        r_s: 0.08,
        r_t: 0.03,
        tau: 15.0,
        inv_q: 1.0 / 2.4,
    };
    let mut rng = hess_plant::physics::NoiseRng::new(seed);
    let mut s = String::from("time_s,current_a,voltage_v,r_s_ohm,r_t_ohm,tau_s,q_ah,soc\n");
    let (mut z, mut v_c, mut u) = (0.9, 0.0, 0.0);
    for k in 0..1800 {
        let t = k as f64;
        if k > 0 {
            let st = model.step(z, v_c, u, 1.0, &p);
            (z, v_c) = (st.z, st.v_c);
        }
        u = 1.0 * (std::f64::consts::TAU * 0.05 * t).cos()
            + if (k / 60) % 2 == 0 { 2.5 } else { 0.2 };
        let v = model.voltage(z, v_c, u, p.r_s).0 + 1e-3 * rng.standard_normal();
        s.push_str(&format!("{t},{u},{v},0.08,0.03,15,2.4,{z}\n"));
    }
    s
}

fn write(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn a_cycler_log_is_identified_and_scored_against_its_truth() {
    let seed = seed::test_seed("a_cycler_log_is_identified_and_scored_against_its_truth", 3);
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), "log.csv", &cycler_log(seed));
    let log = read(&path, CurrentSign::DischargePositive, SWITCHING, true).unwrap();
    assert_eq!(log.truth, ["r_s", "r_t", "tau", "q", "soc"]);
    let jobs: Vec<Job> = Method::ALL
        .into_iter()
        .map(|method| Job {
            method,
            config: EstimatorConfig::default(),
            section: "estimator".into(),
        })
        .collect();
    let out = dir.path().join("out");
    let s = identify(
        &log,
        &path,
        &jobs,
        ("[estimator.model.ocv]".into(), None),
        CurrentSign::DischargePositive,
        &out,
    )
    .unwrap();
    for f in ["estimates.csv", "summary.json", "estimates.png"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let joint = s
        .estimators
        .iter()
        .find(|e| e.estimator == "joint")
        .unwrap();
    println!("{:?}", s.estimators);
    assert!(
        (joint.r_s_ohm - 0.08).abs() < 0.002,
        "R_s {}",
        joint.r_s_ohm
    );
    assert!(joint.errors.unwrap().rs_rms_mohm.is_finite());
    let seq = s
        .estimators
        .iter()
        .find(|e| e.estimator == "sequential")
        .unwrap();
    assert!((seq.r_s_ohm - 0.08).abs() < 0.002, "R_s {}", seq.r_s_ohm);
    // The same file read as charge-positive is refused by the sign check, naming the option.
    let e = read(&path, CurrentSign::ChargePositive, SWITCHING, true).unwrap_err();
    assert!(e.contains("--charge-positive"), "{e}");
}

#[test]
fn a_bad_log_gets_an_error_naming_its_row_or_column() {
    let dir = tempfile::tempdir().unwrap();
    let good = "time_s,current_a,voltage_v\n0,1,3.9\n1,2,3.8\n2,1,3.9\n";
    let cases: [(&str, String, &str); 7] = [
        (
            "missing",
            "time_s,voltage_v\n0,3.9\n".into(),
            "missing column `current_a`",
        ),
        (
            "nan",
            good.replace("1,2,3.8", "1,NaN,3.8"),
            "line 3, column `current_a`",
        ),
        (
            "text",
            good.replace("1,2,3.8", "1,2,abc"),
            "line 3, column `voltage_v`: `abc` is not a number",
        ),
        (
            "time",
            good.replace("2,1,3.9", "1,1,3.9"),
            "line 4, column `time_s`: time 1 s does not increase",
        ),
        (
            "millivolts",
            good.replace("1,2,3.8", "1,2,3800"),
            "line 3, column `voltage_v`: 3800 V is not a single cell's voltage",
        ),
        (
            "ma_column",
            "time_s,current_ma,voltage_v\n0,1000,3.9\n".into(),
            "column `current_ma`: give it as current_a",
        ),
        (
            "one_row",
            "time_s,current_a,voltage_v\n0,1,3.9\n".into(),
            "at least 2",
        ),
    ];
    for (name, text, expect) in cases {
        let p = write(dir.path(), &format!("{name}.csv"), &text);
        let e = read(&p, CurrentSign::DischargePositive, SWITCHING, false).unwrap_err();
        assert!(e.contains(expect), "{name}: {e}");
    }
}

#[test]
fn a_gap_too_long_for_the_high_pass_is_refused_before_any_replay() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(
        dir.path(),
        "gap.csv",
        "time_s,current_a,voltage_v\n0,1,3.9\n1,2,3.8\n30,1,3.9\n",
    );
    let log = read(&p, CurrentSign::DischargePositive, SWITCHING, false).unwrap();
    let jobs = [Job {
        method: Method::Sequential,
        config: EstimatorConfig::default(),
        section: "estimator".into(),
    }];
    let e = identify(
        &log,
        &p,
        &jobs,
        ("[estimator.model.ocv]".into(), None),
        CurrentSign::DischargePositive,
        &dir.path().join("out"),
    )
    .unwrap_err();
    assert!(
        e.contains("estimator.step1.cutoff_hz") && e.contains("29 s gap"),
        "{e}"
    );
    assert!(
        !dir.path().join("out").exists(),
        "nothing written before the check"
    );
}
