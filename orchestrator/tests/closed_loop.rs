//! The closed loop over the plant FMU on a shortened scenario (one Manhattan cycle, the SIC
//! steps switched at 300 s and 700 s): the paper's qualitative claims, the fmpy replay of the
//! applied inputs, determinism, and bad input. Needs the packaged plant FMU (`HESS_FMU`, built
//! by the test command) and fmpy (`HESS_PYTHON`).

#[path = "fixtures/support.rs"]
mod support;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use orchestrator::report::reproduce::{Summary, write_report};
use orchestrator::runner::config::{PAPER_PRESET, RunConfig};
use orchestrator::runner::experiment::{arm_specs, run_arms, write_arm};
use orchestrator::runner::{ArmResult, ArmSpec};

fn short_config() -> RunConfig {
    let mut cfg = RunConfig::from_toml("paper.toml", PAPER_PRESET).unwrap();
    cfg.plant.fmu = support::plant_fmu();
    cfg.scenario.cycles = 1;
    cfg.estimator.sequencer.switching = orchestrator::estimation::Switching::Durations {
        step1_s: 300.0,
        step2_s: 400.0,
    };
    cfg
}

struct Run {
    cfg: RunConfig,
    specs: Vec<ArmSpec>,
    results: Vec<ArmResult>,
    summary: Summary,
    out: tempfile::TempDir,
}

/// One shortened experiment shared by the tests of this file.
fn run() -> &'static Run {
    static RUN: OnceLock<Run> = OnceLock::new();
    RUN.get_or_init(|| {
        let cfg = short_config();
        let (demand, specs) = arm_specs(&cfg).unwrap();
        let results = run_arms(&specs, true);
        let out = tempfile::tempdir().unwrap();
        for (s, r) in specs.iter().zip(&results) {
            assert!(r.error.is_none(), "{}: {:?}", s.name, r.error);
            write_arm(out.path(), s, r).unwrap();
        }
        let check = orchestrator::runner::preflight::for_experiment(&cfg, &demand, &specs).unwrap();
        assert!(check.refusal.is_none(), "{:?}", check.refusal);
        let summary =
            write_report(out.path(), &cfg, &demand, &specs, &results, &check, None).unwrap();
        println!(
            "{}",
            std::fs::read_to_string(out.path().join("report.md")).unwrap()
        );
        Run {
            cfg,
            specs,
            results,
            summary,
            out,
        }
    })
}

/// A value of the summary that a complete run must have.
fn v(x: Option<f64>) -> f64 {
    x.expect("a complete run has every value")
}

fn arm<'a>(r: &'a Run, name: &str) -> &'a ArmResult {
    &r.results[r.specs.iter().position(|s| s.name == name).unwrap()]
}

#[test]
fn injection_costs_a_small_positive_amount_of_energy() {
    let s = &run().summary;
    println!(
        "extra losses from injection: 0.5 Hz {:.3} %, 0.05 Hz {:.3} %",
        v(s.injection_cost_0p5hz_percent),
        v(s.injection_cost_0p05hz_percent)
    );
    for cost in [
        v(s.injection_cost_0p5hz_percent),
        v(s.injection_cost_0p05hz_percent),
    ] {
        assert!(
            cost > 0.0 && cost < 1.0,
            "the injection's extra losses are {cost} % of the energy"
        );
    }
}

#[test]
fn sequential_with_injection_identifies_r_s_and_soc_better_than_the_baseline() {
    let s = &run().summary;
    println!(
        "R_s RMS: SIC {:.3} mΩ vs baseline {:.3} mΩ; SoC RMS (step-3 window): SIC {:.3} % vs baseline {:.3} %",
        v(s.sic.rs_rms_mohm),
        v(s.baseline.rs_rms_mohm),
        100.0 * v(s.sic.soc_rms),
        100.0 * v(s.baseline.soc_rms)
    );
    assert!(v(s.sic.rs_rms_mohm) < 0.5 * v(s.baseline.rs_rms_mohm));
    assert!(v(s.sic.soc_rms) < v(s.baseline.soc_rms));
    // R_s within 2 % of the truth at the end of step 1.
    assert!(
        v(s.sic.rs_final_error_mohm).abs() < 2.0,
        "{}",
        v(s.sic.rs_final_error_mohm)
    );
}

/// `R̂_s − R_s` (mΩ) at the last sample of step 1 of the `sic` arm.
fn step1_final_error_mohm(r: &ArmResult) -> f64 {
    let last = r
        .samples
        .iter()
        .rfind(|s| {
            s.estimator_step == Some(orchestrator::estimation::EstimatorStep::Step1Resistance)
        })
        .expect("step 1 samples");
    1e3 * (last.r_s_hat - last.r_s_cell)
}

/// Step 1 without the RC pair's bias: with the lag basis (the default) R̂_s ends step 1 within
/// 0.1 mΩ of the truth on the drive cycle, as tuned (`[sequential_tuned]`) and as configured
/// (`[estimator]`); the paper's filter (no basis, no OCV-drift regressor), on the same run
/// otherwise (as configured), is ≈ 0.5 mΩ high: the RC pair's in-phase response to the cycle's
/// low-frequency current, read as ohmic resistance.
#[test]
fn step1_ends_without_the_rc_bias() {
    let tuned = step1_final_error_mohm(arm(run(), "sic"));
    let sic_with = |rc_and_drift: bool| {
        let mut cfg = short_config();
        cfg.sequential_tuned = None;
        cfg.estimator.step1.rc_regressor = rc_and_drift;
        cfg.estimator.step1.ocv_drift_regressor = rc_and_drift;
        let (_, specs) = arm_specs(&cfg).unwrap();
        let sic: Vec<ArmSpec> = specs.into_iter().filter(|s| s.name == "sic").collect();
        step1_final_error_mohm(&run_arms(&sic, true)[0])
    };
    let (ours, paper) = (sic_with(true), sic_with(false));
    println!(
        "R_s error at the end of step 1: {tuned:+.4} mΩ as tuned, {ours:+.4} mΩ as configured \
         (the paper's step-1 filter: {paper:+.4} mΩ)"
    );
    assert!(tuned.abs() < 0.1, "{tuned}");
    assert!(ours.abs() < 0.1, "{ours}");
    assert!(paper > 0.3, "the bias the basis removes: {paper}");
}

#[test]
fn the_injected_lines_are_in_the_battery_current() {
    let s = &run().summary;
    println!(
        "0.5 Hz: |I_b| {:.2} A, without injection {:.2} A, line added {:.2} A for mean I_ex {:.2} A",
        v(s.injected_amplitude_0p5hz_a),
        v(s.reference_amplitude_0p5hz_a),
        v(s.line_added_0p5hz_a),
        v(s.mean_i_ex_0p5hz_a)
    );
    println!(
        "0.05 Hz: |I_b| {:.2} A, without injection {:.2} A, line added {:.2} A for mean I_ex {:.2} A",
        v(s.injected_amplitude_0p05hz_a),
        v(s.reference_amplitude_0p05hz_a),
        v(s.line_added_0p05hz_a),
        v(s.mean_i_ex_0p05hz_a)
    );
    assert!(
        v(s.mean_i_ex_0p5hz_a) >= 5.0 && v(s.mean_i_ex_0p05hz_a) >= 5.0,
        "I_ex within [5, 10] A"
    );
    assert!(v(s.line_added_0p5hz_a) >= 0.9 * v(s.mean_i_ex_0p5hz_a));
    assert!(v(s.line_added_0p05hz_a) >= 0.9 * v(s.mean_i_ex_0p05hz_a));
    assert!(v(s.reference_amplitude_0p5hz_a) < 0.2 * v(s.injected_amplitude_0p5hz_a));
}

#[test]
fn fmpy_replays_the_applied_inputs_to_the_same_outputs() {
    let r = run();
    for name in ["sic", "baseline"] {
        let out = Command::new(support::python())
            .arg(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../tools/replay_fmpy.py"
            ))
            .arg(r.out.path().join(name))
            .args([
                "--fmu",
                support::plant_fmu().to_str().unwrap(),
                "--rtol",
                "1e-9",
            ])
            .output()
            .unwrap();
        let text = format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        println!("{name}: {text}");
        assert!(out.status.success(), "{name}: {text}");
    }
}

#[test]
fn the_report_figures_and_csvs_are_written() {
    let r = run();
    let out = r.out.path();
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        report.contains("| HESS energy, MPC− (kJ, one cycle) | 9899.76 |"),
        "{report}"
    );
    for (f, _) in orchestrator::report::reproduce::FIGURES {
        let bytes = std::fs::read(out.join("figures").join(f)).unwrap();
        assert!(bytes.len() > 10_000 && &bytes[1..4] == b"PNG", "{f}");
    }
    for s in &r.specs {
        let csv = std::fs::read_to_string(out.join(&s.name).join("samples.csv")).unwrap();
        assert!(csv.lines().count() > 1000, "{}", s.name);
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(json["arms"].as_array().unwrap().len(), r.specs.len());
    assert_eq!(r.cfg.scenario.cycles, 1);
}

#[test]
fn the_same_seed_gives_bit_identical_runs() {
    let r = run();
    let spec = r.specs.iter().find(|s| s.name == "sic").unwrap();
    let again = orchestrator::runner::run_arm(spec, |_| {});
    let first = arm(r, "sic");
    assert_eq!(again.samples.len(), first.samples.len());
    for (a, b) in again.samples.iter().zip(&first.samples) {
        for (x, y) in [
            (a.i_b, b.i_b),
            (a.i_sc, b.i_sc),
            (a.v_cell, b.v_cell),
            (a.r_s_hat, b.r_s_hat),
            (a.soc_hat, b.soc_hat),
            (a.tau_hat, b.tau_hat),
        ] {
            assert_eq!(x.to_bits(), y.to_bits(), "t = {}", a.t);
        }
    }
}

fn hess(args: &[&str]) -> (bool, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_hess"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.success(),
        format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        ),
    )
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn bad_configs_and_cycles_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let (ok, text) = hess(&["run", "--config", "/no/such/config.toml", "--quiet"]);
    assert!(
        !ok && text.contains("cannot read config /no/such/config.toml"),
        "{text}"
    );
    let bad = write(dir.path(), "bad.toml", "[scenario]\ncycles = \"three\"\n");
    let (ok, text) = hess(&["run", "--config", bad.to_str().unwrap(), "--quiet"]);
    assert!(
        !ok && text.contains("bad.toml") && text.contains("cycles"),
        "{text}"
    );
    let unknown = write(dir.path(), "unknown.toml", "[plant]\nsed = 3\n");
    let (ok, text) = hess(&["run", "--config", unknown.to_str().unwrap(), "--quiet"]);
    assert!(!ok && text.contains("sed"), "{text}");
    // (A gap in time is resampled now; a bad value is refused with its line and column.)
    let gap = write(
        dir.path(),
        "gap.csv",
        "time_s,speed_kmh\n0,0\n1,1\n2,2\n4,fast\n",
    );
    let cfg = write(
        dir.path(),
        "gap.toml",
        &format!(
            "[scenario]\ncycle = \"{}\"\n[plant]\nfmu = \"{}\"\n",
            gap.display(),
            support::plant_fmu().display()
        ),
    );
    let (ok, text) = hess(&[
        "run",
        "--config",
        cfg.to_str().unwrap(),
        "--quiet",
        "--out",
        dir.path().join("o").to_str().unwrap(),
    ]);
    assert!(
        !ok && text.contains("line 5, column 2 (`speed_kmh`)") && text.contains("gap.csv"),
        "{text}"
    );
    let back = write(dir.path(), "back.csv", "time_s,speed_mps\n0,0\n1,1\n1,2\n");
    let cfg = write(
        dir.path(),
        "back.toml",
        &format!(
            "[scenario]\ncycle = \"{}\"\n[plant]\nfmu = \"{}\"\n",
            back.display(),
            support::plant_fmu().display()
        ),
    );
    let (ok, text) = hess(&["run", "--config", cfg.to_str().unwrap(), "--quiet"]);
    assert!(!ok && text.contains("does not increase"), "{text}");
    let cfg = write(
        dir.path(),
        "nofmu.toml",
        "[plant]\nfmu = \"/no/such/HessPlant.fmu\"\n",
    );
    let (ok, text) = hess(&["run", "--config", cfg.to_str().unwrap(), "--quiet"]);
    assert!(!ok && text.contains("cargo xtask package-fmu"), "{text}");
}

#[test]
fn an_fmu_failing_mid_run_stops_the_arm_and_keeps_what_was_computed() {
    let dir = tempfile::tempdir().unwrap();
    // The monitored cell starts nearly empty: after a few minutes the FMU refuses a step.
    let cfg = write(
        dir.path(),
        "empty.toml",
        &format!(
            "[scenario]\ncycles = 1\n[plant]\nfmu = \"{}\"\n[plant.parameters]\nsoc_cell_start = 0.05\n",
            support::plant_fmu().display()
        ),
    );
    let out = dir.path().join("out");
    let args = [
        "run",
        "--config",
        cfg.to_str().unwrap(),
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ];
    // The pre-flight check refuses it before any arm runs ...
    let (ok, text) = hess(&args);
    assert!(
        !ok && text.contains("pre-flight check: the monitored cell would be empty")
            && text.contains("soc_cell_start = 0.05")
            && text.contains("no controller can finish it"),
        "{text}"
    );
    assert!(
        !out.join("sic").exists(),
        "no arm may run before the refusal"
    );
    // ... and `--no-preflight` shows the raw behaviour, with the FMU's reason.
    let (ok, text) = hess(&[&args[..], &["--no-preflight"]].concat());
    assert!(
        !ok && text.contains("stopped early")
            && text.contains("fmi2DoStep returned")
            && text.contains("soc_cell"),
        "{text}"
    );
    let samples = std::fs::read_to_string(out.join("sic/samples.csv")).unwrap();
    let rows = samples.lines().count() - 1;
    assert!(rows > 10 && rows < 5445, "partial results: {rows} rows");
    // The stopped arm is scored over what it ran: step 1 up to the stop, the later steps "not
    // reached" with the reason, in the report and as null + reason in summary.json.
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let stop = json["arms"]
        .as_array()
        .unwrap()
        .iter()
        .find(|a| a["name"] == "sic")
        .unwrap()["duration_s"]
        .as_f64()
        .unwrap();
    assert!(stop > 10.0 && stop < 1089.0, "{stop}");
    let note = format!(
        "not reached (arm `sic` stopped at t = {stop:.0} s: the cell's SoC would leave (0, 1))"
    );
    assert!(!report.contains("NaN"), "{report}");
    assert!(
        report.contains(&format!("R_s over [0, {stop:.0}) s, R_t and τ over {note}")),
        "{report}"
    );
    assert!(
        report.contains(&format!("| R_t RMS error | {note} | {note} |")),
        "{report}"
    );
    assert_eq!(json["sic"]["window_rs"]["to_s"].as_f64(), Some(stop));
    for key in ["rt_rms_mohm", "tau_rms_s", "soc_rms", "window_rc"] {
        assert!(json["sic"][key].is_null(), "{key}");
        assert_eq!(
            json["reasons"][format!("sic.{key}")],
            note.as_str(),
            "{key}"
        );
    }
    assert!(json["sic"]["rs_rms_mohm"].as_f64().is_some());
}

#[test]
fn convergence_switching_moves_on_when_the_estimate_has_converged() {
    let mut cfg = short_config();
    cfg.estimator.sequencer.switching = orchestrator::estimation::Switching::Convergence;
    cfg.scenario.max_duration_s = Some(600.0);
    let (_, specs) = arm_specs(&cfg).unwrap();
    let sic = specs.iter().find(|s| s.name == "sic").unwrap();
    let r = orchestrator::runner::run_arm(sic, |_| {});
    assert!(r.error.is_none(), "{:?}", r.error);
    let times = r.step_times.unwrap();
    let (converged, step2) = (times.step1_converged.unwrap(), times.step2_start.unwrap());
    println!("step 1 converged at {converged:.1} s, step 2 started at {step2:.1} s");
    assert!(
        step2 < 300.0 && (step2 - converged).abs() < 1e-9,
        "{times:?}"
    );
    // The supervisor follows: MPC+ 0.05 Hz runs from the next sample on.
    let first_0p05 = r
        .samples
        .iter()
        .find(|s| s.controller == "MPC+ 0.05 Hz")
        .unwrap()
        .t;
    assert!(
        first_0p05 > step2 && first_0p05 - step2 <= 0.2 + 1e-9,
        "{first_0p05} vs {step2}"
    );
    let r_s = r.samples.iter().find(|s| s.t >= step2).unwrap();
    assert!(
        (r_s.r_s_hat / r_s.r_s_cell - 1.0).abs() < 0.02,
        "R_s at the switch {}",
        r_s.r_s_hat
    );
}

#[test]
fn the_consistent_pack_preset_runs_and_keeps_the_cell_and_pack_soc_together() {
    let mut cfg = RunConfig::from_toml(
        "consistent-pack.toml",
        orchestrator::runner::config::CONSISTENT_PACK_PRESET,
    )
    .unwrap();
    cfg.plant.fmu = support::plant_fmu();
    cfg.scenario.max_duration_s = Some(400.0);
    let (_, specs) = arm_specs(&cfg).unwrap();
    let baseline = specs.iter().find(|s| s.name == "baseline").unwrap();
    let r = orchestrator::runner::run_arm(baseline, |_| {});
    assert!(r.error.is_none(), "{:?}", r.error);
    let (a, b) = (&r.initial_measurement, &r.final_measurement);
    let (d_pack, d_cell) = (a.soc_b - b.soc_b, a.soc_cell - b.soc_cell);
    println!("SoC drop over 400 s: pack {d_pack:.5}, cell {d_cell:.5}");
    // 1/n_p of the pack current into a cell of capacity Q_pack/n_p: the same SoC drop.
    assert!(
        d_pack > 0.0 && (d_cell / d_pack - 1.0).abs() < 1e-3,
        "pack {d_pack} cell {d_cell}"
    );
}

/// The study over seeds scores each arm as the single run does: with the run's own seed alone
/// it gives the run's numbers bit for bit, arm by arm (so no column is another arm's), and with
/// three seeds every arm has three values and an interval.
#[test]
fn the_seed_study_scores_each_arm_as_its_own_run() {
    use orchestrator::report::seeds::{seeds_from, study};
    let r = run();
    let one = study(&r.cfg, &seeds_from(&r.cfg, 1)).unwrap();
    let s = &r.summary;
    let tuned = s
        .baseline_tuned
        .as_ref()
        .expect("the paper preset has a tuned baseline");
    let conv = s.sic_convergence.as_ref().expect("a sic-convergence arm");
    for (name, id) in [
        ("sic", &s.sic),
        ("sic-convergence", conv),
        ("baseline", &s.baseline),
        ("baseline-tuned", tuned),
    ] {
        let a = one
            .arm(name)
            .unwrap_or_else(|| panic!("{name} in the study"));
        assert_eq!(a.rs_rms_mohm.mean, v(id.rs_rms_mohm), "{name}");
        assert_eq!(a.soc_rms_percent.mean, 100.0 * v(id.soc_rms), "{name}");
        assert_eq!(
            a.rt_final_error_percent.mean,
            v(id.rt_final_error_percent),
            "{name}"
        );
    }
    let three = study(&r.cfg, &seeds_from(&r.cfg, 3)).unwrap();
    assert_eq!(
        three.seeds,
        vec![r.cfg.plant.seed, r.cfg.plant.seed + 1, r.cfg.plant.seed + 2]
    );
    assert!(three.stopped_early.is_empty(), "{:?}", three.stopped_early);
    for a in &three.arms {
        assert_eq!(a.rs_rms_mohm.n, 3, "{}", a.name);
        assert!(a.rs_rms_mohm.ci95.is_finite(), "{}", a.name);
    }
    let red = three
        .rs_rms_reduction_vs_tuned_percent
        .expect("against the tuned baseline");
    println!(
        "R_s RMS reduction vs the tuned baseline over 3 seeds: {:.2} ± {:.2} %",
        red.mean, red.ci95
    );
    assert!(
        red.mean > 0.0,
        "SIC identifies R_s better than the tuned baseline"
    );
}

/// The accuracy the sequential estimator reaches on the shortened run (steps of 300 s and
/// 400 s; the full preset's steps are one cycle each): R_t and τ at the end of step 2 (−0.49 % /
/// +0.13 % when written), and SoC over step 3 (final −0.05 %).
#[test]
fn the_sequential_estimator_reaches_its_accuracy_bounds() {
    let s = &run().summary.sic;
    let (rt, tau) = (v(s.rt_final_error_percent), v(s.tau_final_error_percent));
    let (soc_rms, soc_final) = (100.0 * v(s.soc_rms), 100.0 * v(s.soc_final_error));
    println!(
        "end of step 2: R_t {rt:+.2} %, τ {tau:+.2} %; step 3: SoC RMS {soc_rms:.3} %, final {soc_final:+.3} %"
    );
    assert!(rt.abs() < 5.0, "R_t {rt} %");
    assert!(tau.abs() < 5.0, "τ {tau} %");
    // Step 3 lasts 389 s here (1089 s in the preset), so its start, which SoC enters ≈ 3.5 % off,
    // weighs more in the RMS: 0.48 % here, 0.12 % over the preset's step 3 (seed 1).
    assert!(soc_rms < 1.0, "SoC RMS {soc_rms} %");
    assert!(soc_final.abs() < 0.5, "SoC final {soc_final} %");
}

/// The identification study: every (recording, estimator, tuning) of the preset in
/// `summary.json` with the keys, the bound of each window, and the replay of the SIC
/// arm's own estimator equal to the closed loop's estimates (the sequential estimator sees only
/// the measurements, so replaying it is exact).
#[test]
fn the_identification_study_is_in_the_summary_and_the_report() {
    let r = run();
    let out = r.out.path();
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let entries = json["identification_study"].as_array().unwrap();
    // 2 recordings × 3 estimators × {as described, tuned}: the paper preset has every section.
    assert_eq!(entries.len(), 12, "{entries:?}");
    for e in entries {
        assert!(["baseline", "sic"].contains(&e["data"].as_str().unwrap()));
        assert!(
            e["tuned"].is_boolean() && e["n_seeds"].as_u64() == Some(1),
            "{e}"
        );
        for k in [
            "rs_rms_mohm",
            "rt_rms_mohm",
            "tau_rms_s",
            "soc_rms_percent",
            "soc_final_error_percent",
            "q_final_error_ah",
        ] {
            assert!(e[k]["mean"].as_f64().unwrap().is_finite(), "{k}: {e}");
            assert!(e[k].get("ci95").is_some(), "{k}: {e}");
        }
    }
    let sic = entries
        .iter()
        .find(|e| e["data"] == "sic" && e["estimator"] == "sequential" && e["tuned"] == true)
        .unwrap();
    let closed_loop = r.summary.sic.rs_rms_mohm.unwrap();
    assert_eq!(sic["rs_rms_mohm"]["mean"].as_f64().unwrap(), closed_loop);
    let bounds = json["information_bound"].as_array().unwrap();
    assert_eq!(bounds.len(), 6);
    for b in bounds {
        let rs = b["from_start"]["rs_mohm"].as_f64().unwrap();
        assert!(rs > 0.0 && rs < 1.0, "a bound of a fraction of a mΩ: {b}");
    }
    let best = &json["identification_headline"];
    assert!(best["estimator"].is_string(), "{best}");
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    for heading in [
        "## What the injection buys, and what the estimator buys",
        "### What the injection buys (per estimator)",
        "### The information bound",
        "strongest MPC− estimator",
    ] {
        assert!(report.contains(heading), "{heading}");
    }
}

/// The drift study (`hess drift`) on the paper preset, seeds 1–2: without drift the SIC arm
/// raises no flag; at 30 %/h growth and 5 %/h fade, not told, it is flagged at the end of every
/// seed and re-identifies; told, it tracks (SoC within 2 %, R_s within 2 mΩ RMS over the last
/// cycle; measured: 0.16 ± 0.65 % and 0.76 mΩ over 10 seeds).
#[test]
fn drift_is_flagged_when_untracked_and_tracked_when_told() {
    use orchestrator::report::drift::{Rate, study};
    let mut cfg = RunConfig::from_toml("paper.toml", PAPER_PRESET).unwrap();
    cfg.plant.fmu = support::plant_fmu();
    let rates = [
        Rate::parse("0/0").unwrap(),
        Rate::parse("0.3/0.05").unwrap(),
    ];
    let st = study(&cfg, &rates, &[1, 2]).unwrap();
    assert!(st.stopped_early.is_empty(), "{:?}", st.stopped_early);
    let sic = |growth: f64, told: bool| {
        st.entries
            .iter()
            .find(|e| e.estimator == "sic" && e.rate.r_growth_per_hour == growth && e.told == told)
            .unwrap_or_else(|| panic!("sic at {growth} told={told}"))
    };
    let steady = sic(0.0, false);
    assert_eq!(
        steady.any_episode, 0,
        "false alarm without drift: {steady:?}"
    );
    let untold = sic(0.3, false);
    assert_eq!(untold.flagged_at_end, 2, "{untold:?}");
    assert!(untold.reidentifications.mean >= 1.0, "{untold:?}");
    let told = sic(0.3, true);
    assert!(told.soc_final_error_percent.mean.abs() < 2.0, "{told:?}");
    assert!(told.rs_last_cycle_rms_mohm.mean < 2.0, "{told:?}");
}
