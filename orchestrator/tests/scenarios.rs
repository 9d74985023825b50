//! Any drive cycle, any pack: every built-in cycle with both presets either completes every arm
//! or is refused by the pre-flight check before any arm runs; synthetic random cycles never put
//! NaN in the report or the summary; the cycle formats (m/s, km/h, mph, power logs) give the same
//! energies. Needs the packaged plant FMU (`HESS_FMU`).

#[path = "fixtures/support.rs"]
mod support;

use std::fmt::Write as _;
use std::path::Path;

use orchestrator::cli::run::{Options, experiment};
use orchestrator::runner::config::{CONSISTENT_PACK_PRESET, PAPER_PRESET, RunConfig};
use orchestrator::runner::experiment::arm_specs;
use orchestrator::runner::preflight;
use orchestrator::scenario::DriveCycle;

const QUIET: Options = Options {
    quiet: true,
    preflight: true,
    timing: orchestrator::runner::experiment::Timing::Loop,
    seeds: 1,
    drift: false,
};

fn config(preset: &str, text: &str, cycle: &str, cycles: usize) -> RunConfig {
    let mut cfg = RunConfig::from_toml(preset, text).unwrap();
    cfg.plant.fmu = support::plant_fmu();
    cfg.scenario.cycle = cycle.into();
    cfg.scenario.cycles = cycles;
    // The step durations follow the cycle, as a file naming this cycle would have them.
    cfg.estimator.sequencer.switching = orchestrator::runner::config::PAPER_SWITCHING;
    cfg.resolve_step_durations().unwrap();
    cfg
}

/// The arm folders written to `out` (none may exist after a refusal).
fn arm_dirs(out: &Path) -> Vec<String> {
    std::fs::read_dir(out)
        .map(|d| {
            d.flatten()
                .filter(|e| e.path().is_dir() && e.file_name() != "figures")
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default()
}

/// Every `null` number of the summary has its reason; no NaN anywhere in the report or summary.
fn assert_no_nan(out: &Path) {
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    let text = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(!report.contains("NaN"), "NaN in report.md:\n{report}");
    assert!(!text.contains("NaN"), "NaN in summary.json");
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    let reasons = &json["reasons"];
    let mut missing = Vec::new();
    for (prefix, obj) in [
        ("", &json),
        ("sic.", &json["sic"]),
        ("baseline.", &json["baseline"]),
    ] {
        for (k, v) in obj.as_object().unwrap() {
            if v.is_null() && k != "step_times" && reasons[format!("{prefix}{k}")].is_null() {
                missing.push(format!("{prefix}{k}"));
            }
        }
    }
    assert!(missing.is_empty(), "null without a reason: {missing:?}");
}

#[test]
fn every_built_in_cycle_and_preset_completes_or_is_refused_before_any_arm() {
    let mut table = String::from(
        "cycle      preset           n  verdict    pack needed/certain/drawn (Ah)  cell SoC predicted/lowest\n",
    );
    for cycle in ["manhattan", "nybus", "cbdbus"] {
        for (preset, text) in [
            ("paper", PAPER_PRESET),
            ("consistent-pack", CONSISTENT_PACK_PRESET),
        ] {
            for cycles in [1, 3] {
                let cfg = config(preset, text, cycle, cycles);
                let dir = tempfile::tempdir().unwrap();
                let what = format!("{cycle} × {preset} × {cycles}");
                match experiment(cfg, dir.path(), QUIET) {
                    Ok(s) => {
                        for a in &s.arms {
                            assert!(a.error.is_none(), "{what}: {}: {:?}", a.name, a.error);
                        }
                        assert_no_nan(dir.path());
                        let c = &s.preflight.check;
                        for d in &s.preflight.drawn {
                            // The certain bound sits below what the arms drew; the needed estimate
                            // near it (it errs both ways: the SC's swing within a cycle, the
                            // losses it leaves out).
                            assert!(
                                c.pack.certain_ah <= d.pack_ah
                                    && (c.pack.needed_ah / d.pack_ah - 1.0).abs() < 0.15,
                                "{what}: {}: certain {:.3} Ah, needed {:.3} Ah, drawn {:.3} Ah",
                                d.arm,
                                c.pack.certain_ah,
                                c.pack.needed_ah,
                                d.pack_ah
                            );
                        }
                        let d = &s.preflight.drawn[0];
                        let _ = writeln!(
                            table,
                            "{cycle:<10} {preset:<16} {cycles}  completes  {:>6.2} / {:>6.2} / {:>6.2}             {:.3} / {:.3}",
                            c.pack.needed_ah,
                            c.pack.certain_ah,
                            d.pack_ah,
                            c.cell.soc_min_needed,
                            d.soc_cell_min
                        );
                    }
                    Err(e) => {
                        assert!(e.starts_with("pre-flight check: "), "{what}: {e}");
                        assert!(arm_dirs(dir.path()).is_empty(), "{what}: an arm ran");
                        let _ =
                            writeln!(table, "{cycle:<10} {preset:<16} {cycles}  refused    {e}");
                    }
                }
            }
        }
    }
    println!("{table}");
}

/// A bus cycle longer and heavier than Manhattan: Manhattan twice, 15 % faster.
fn heavy_cycle(dir: &Path) -> String {
    let m = DriveCycle::load("manhattan").unwrap();
    let mut csv = String::from("time_s,speed_kmh\n");
    let speeds: Vec<f64> = m
        .speed_mps
        .iter()
        .chain(&m.speed_mps[1..])
        .copied()
        .collect();
    for (k, v) in speeds.iter().enumerate() {
        let _ = writeln!(csv, "{k},{:?}", 1.15 * 3.6 * v);
    }
    let path = dir.join("heavy.csv");
    std::fs::write(&path, csv).unwrap();
    path.display().to_string()
}

#[test]
fn a_heavier_cycle_is_refused_before_any_arm_and_would_have_stopped_where_predicted() {
    let dir = tempfile::tempdir().unwrap();
    let cycle = heavy_cycle(dir.path());
    let cfg = config("paper", PAPER_PRESET, &cycle, 3);
    let out = dir.path().join("out");
    let e = experiment(cfg.clone(), &out, QUIET).unwrap_err();
    for needle in [
        "pre-flight check: the monitored cell would be empty at about t = ",
        "soc_cell_start = 0.9",
        "scenario.cycles",
        "cell_current_scale",
        "consistent-pack",
    ] {
        assert!(e.contains(needle), "{needle:?} not in {e}");
    }
    assert!(arm_dirs(&out).is_empty());
    // The raw behaviour: the identification arm stops from the empty cell, near the predicted
    // time (the estimate errs by a few %).
    let (demand, specs) = arm_specs(&cfg).unwrap();
    let check = preflight::for_experiment(&cfg, &demand, &specs).unwrap();
    let predicted = check.cell.empty_at_s.expect("predicted empty");
    let sic = specs.iter().find(|s| s.name == "sic").unwrap();
    let r = orchestrator::runner::run_arm(sic, |_| {});
    let stop = r.samples.last().map_or(0.0, |s| s.t + s.h);
    println!("cell empty: predicted {predicted:.0} s, the sic arm stopped at {stop:.0} s");
    assert!(
        r.error.as_deref().unwrap_or("").contains("soc_cell"),
        "{:?}",
        r.error
    );
    assert!(
        (stop - predicted).abs() < 0.05 * predicted,
        "{stop} vs {predicted}"
    );
    // The consistent pack runs the same cycle.
    let cfg = config("consistent-pack", CONSISTENT_PACK_PRESET, &cycle, 3);
    let (demand, specs) = arm_specs(&cfg).unwrap();
    let check = preflight::for_experiment(&cfg, &demand, &specs).unwrap();
    assert!(check.refusal.is_none(), "{:?}", check.refusal);
}

/// Internal, delivered and lost energy of the `mpc-minus` arm over one cycle of `cfg`.
fn mpc_minus_energies(cfg: &RunConfig) -> [f64; 3] {
    let (_, specs) = arm_specs(cfg).unwrap();
    let spec = specs.iter().find(|s| s.name == "mpc-minus").unwrap();
    let r = orchestrator::runner::run_arm(spec, |_| {});
    assert!(r.error.is_none(), "{:?}", r.error);
    let e = orchestrator::report::metrics::energy(&r);
    [e.internal_kj, e.delivered_kj, e.loss_kj]
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0)
}

#[test]
fn km_h_and_mph_copies_of_a_built_in_cycle_give_the_same_energies() {
    let dir = tempfile::tempdir().unwrap();
    let m = DriveCycle::load("nybus").unwrap();
    let base = config("paper", PAPER_PRESET, "nybus", 1);
    let reference = mpc_minus_energies(&base);
    let demand = base.demand().unwrap();
    for (column, factor) in [("speed_kmh", 3.6), ("speed_mph", 1.0 / 0.44704)] {
        let mut csv = format!("time_s,{column}\n");
        for (k, v) in m.speed_mps.iter().enumerate() {
            let _ = writeln!(csv, "{k},{:?}", v * factor);
        }
        let path = dir.path().join(format!("{column}.csv"));
        std::fs::write(&path, csv).unwrap();
        let cfg = config("paper", PAPER_PRESET, path.to_str().unwrap(), 1);
        let copy = cfg.demand().unwrap();
        let net = |d: &orchestrator::scenario::DemandProfile| d.net_energy_per_cycle_kj();
        assert!(close(net(&copy), net(&demand)), "{column}: demand");
        let e = mpc_minus_energies(&cfg);
        for (a, b) in e.iter().zip(&reference) {
            assert!(close(*a, *b), "{column}: {a} vs {b} kJ");
        }
    }
}

#[test]
fn a_power_log_of_a_runs_demand_reproduces_its_energies() {
    let dir = tempfile::tempdir().unwrap();
    let base = config("paper", PAPER_PRESET, "cbdbus", 1);
    let reference = mpc_minus_energies(&base);
    let demand = base.demand().unwrap();
    // Row k holds p_kw[k] over [k dt, (k+1) dt); the last row ends the log.
    let mut csv = String::from("time_s,power_kw\n");
    for (k, p) in demand.p_kw.iter().enumerate() {
        let _ = writeln!(csv, "{:?},{p:?}", k as f64 * demand.dt);
    }
    let _ = writeln!(csv, "{:?},0", demand.cycle_duration());
    let path = dir.path().join("log.csv");
    std::fs::write(&path, csv).unwrap();
    let text = format!(
        "[scenario]\ndemand = {:?}\ncycles = 1\n[plant]\nfmu = {:?}\n",
        path.display().to_string(),
        support::plant_fmu().display().to_string()
    );
    let cfg = RunConfig::from_toml("log.toml", &text).unwrap();
    assert_eq!(cfg.demand().unwrap().p_kw, demand.p_kw);
    let e = mpc_minus_energies(&cfg);
    for (a, b) in e.iter().zip(&reference) {
        assert!(close(*a, *b), "{a} vs {b} kJ");
    }
    // Both a cycle and a log is refused, naming the keys.
    let e = RunConfig::from_toml(
        "both.toml",
        &format!(
            "[scenario]\ncycle = \"nybus\"\ndemand = {:?}\n",
            path.display().to_string()
        ),
    )
    .unwrap_err();
    assert!(
        e.contains("both.toml") && e.contains("`cycle`") && e.contains("`demand`"),
        "{e}"
    );
    let e = RunConfig::from_toml("bad.toml", "[scenario]\ndemand = \"/no/such/log.csv\"\n")
        .unwrap_err();
    assert!(
        e.contains("scenario.demand") && e.contains("/no/such/log.csv"),
        "{e}"
    );
}

#[test]
fn an_unknown_plant_parameter_is_named_before_any_arm() {
    let dir = tempfile::tempdir().unwrap();
    let mut cfg = config("paper", PAPER_PRESET, "nybus", 1);
    cfg.plant.parameters.insert("q_cel".into(), 2.0);
    let e = experiment(cfg, dir.path(), QUIET).unwrap_err();
    assert!(
        e.contains("plant.parameters.q_cel") && e.contains("hess info"),
        "{e}"
    );
    assert!(arm_dirs(dir.path()).is_empty());
}

/// SplitMix64: a small seeded generator for the synthetic cycles.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }

    fn uniform(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.next()
    }
}

/// A stop-and-go speed trace (1 s step) of `length_s` seconds with about `idle` of the time at
/// rest, scaled so that its peak demand with the default bus is near `peak_kw`.
fn synthetic_cycle(rng: &mut Rng, length_s: usize, idle: f64, peak_kw: f64) -> Vec<f64> {
    let mut v = vec![0.0];
    while v.len() < length_s + 1 {
        let rest = (rng.uniform(0.5, 1.5) * idle * 120.0).round() as usize;
        v.extend(std::iter::repeat_n(0.0, rest));
        let (top, acc, dec) = (
            rng.uniform(4.0, 20.0),
            rng.uniform(0.3, 1.3),
            rng.uniform(0.4, 1.5),
        );
        let cruise = (rng.uniform(0.0, 1.0) * (1.0 - idle) * 120.0).round() as usize;
        let mut s: f64 = 0.0;
        while s < top {
            s = (s + acc).min(top);
            v.push(s);
        }
        v.extend(std::iter::repeat_n(top, cruise));
        while s > 0.0 {
            s = (s - dec).max(0.0);
            v.push(s);
        }
    }
    v.truncate(length_s + 1);
    let cycle = DriveCycle {
        name: "synthetic".into(),
        dt: 1.0,
        speed_mps: v.clone(),
        grade_percent: vec![0.0; v.len()],
    };
    let d = orchestrator::scenario::DemandProfile::new(&Default::default(), &cycle, 1);
    let peak = d.p_kw.iter().copied().fold(1e-9, f64::max);
    // Traction power grows about as the square of a common speed factor.
    let k = (peak_kw / peak).sqrt();
    v.iter().map(|x| k * x).collect()
}

#[test]
fn random_cycles_never_give_nan_and_are_refused_only_before_the_first_arm() {
    let seed: u64 = std::env::var("HESS_TEST_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(20_261_214);
    let cases: usize = std::env::var("HESS_TEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(6);
    println!("seed {seed} (HESS_TEST_SEED), {cases} cases (HESS_TEST_CASES)");
    let mut rng = Rng(seed);
    let dir = tempfile::tempdir().unwrap();
    for case in 0..cases {
        let length = rng.uniform(200.0, 4000.0) as usize;
        let idle = rng.uniform(0.0, 0.6);
        let peak = rng.uniform(30.0, 250.0);
        let cycles = 1 + (rng.next() * 2.0) as usize;
        let (preset, text) = if rng.next() < 0.5 {
            ("paper", PAPER_PRESET)
        } else {
            ("consistent-pack", CONSISTENT_PACK_PRESET)
        };
        let speeds = synthetic_cycle(&mut rng, length, idle, peak);
        let mut csv = String::from("time_s,speed_mps\n");
        for (k, v) in speeds.iter().enumerate() {
            let _ = writeln!(csv, "{k},{v:?}");
        }
        let path = dir.path().join(format!("case{case}.csv"));
        std::fs::write(&path, csv).unwrap();
        let cfg = config(preset, text, path.to_str().unwrap(), cycles);
        let out = dir.path().join(format!("out{case}"));
        let what = format!(
            "case {case}: {length} s, idle {idle:.2}, peak {peak:.0} kW, {cycles} cycle(s), {preset}"
        );
        match experiment(cfg, &out, QUIET) {
            Err(e) if e.starts_with("pre-flight check: ") => {
                println!("{what}: refused");
                assert!(
                    arm_dirs(&out).is_empty(),
                    "{what}: an arm ran before the refusal"
                );
            }
            other => {
                // Completed, or an arm stopped (e.g. overcharged by regeneration): scored anyway.
                println!(
                    "{what}: {}",
                    other.as_ref().map_or_else(
                        |e| e.lines().next().unwrap_or("").to_string(),
                        |_| "completes".into()
                    )
                );
                assert_no_nan(&out);
            }
        }
    }
}

/// A standstill (zero demand): MPC− draws nothing, so the energy percentages against it are not
/// defined, and say so, instead of a ratio of rounding noise (once printed as 3e54 %).
#[test]
fn a_zero_demand_gives_reasons_not_percentages_of_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("standstill.csv");
    std::fs::write(&log, "time_s,power_kw\n0,0\n200,0\n").unwrap();
    let text = format!(
        "[scenario]\ndemand = {:?}\ncycles = 1\n[plant]\nfmu = {:?}\n",
        log.display().to_string(),
        support::plant_fmu().display().to_string()
    );
    let cfg = RunConfig::from_toml("standstill.toml", &text).unwrap();
    let out = dir.path().join("out");
    let s = experiment(cfg, &out, QUIET).unwrap();
    assert_no_nan(&out);
    for (key, v) in [
        (
            "energy_increase_0p5hz_percent",
            s.energy_increase_0p5hz_percent,
        ),
        (
            "injection_cost_0p05hz_percent",
            s.injection_cost_0p05hz_percent,
        ),
    ] {
        assert!(v.is_none(), "{key} = {v:?}");
        assert!(
            s.reasons[key].contains("demand is about zero"),
            "{}",
            s.reasons[key]
        );
    }
}
