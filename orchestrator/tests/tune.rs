//! `hess tune`: the replay behind it is exact for the baseline, the search is deterministic, and
//! the tuned configuration is at least as good as the configured one on the stated objective.
//! Short tuning runs (300 s of `nybus`) over the packaged plant FMU (`HESS_FMU`).

#[path = "fixtures/support.rs"]
mod support;

use orchestrator::estimation::{Estimator, MultiScaleEkf};
use orchestrator::runner::config::{PAPER_PRESET, RunConfig};
use orchestrator::runner::experiment::arm_specs;
use orchestrator::runner::run_arm;
use orchestrator::tune::{Target, record, score, to_toml, tune};

fn tuning_config() -> RunConfig {
    let mut cfg = RunConfig::from_toml("paper.toml", PAPER_PRESET).unwrap();
    cfg.plant.fmu = support::plant_fmu();
    cfg.scenario.cycle = "nybus".into();
    cfg.scenario.max_duration_s = Some(300.0);
    cfg.estimator.sequencer.switching = orchestrator::estimation::Switching::Durations {
        step1_s: 100.0,
        step2_s: 100.0,
    };
    cfg
}

#[test]
fn replaying_the_baseline_arm_gives_its_estimates_bit_for_bit() {
    let cfg = tuning_config();
    let (_, specs) = arm_specs(&cfg).unwrap();
    let spec = specs.iter().find(|s| s.name == "baseline").unwrap();
    let r = run_arm(spec, |_| {});
    assert!(r.error.is_none(), "{:?}", r.error);
    let trace = r.trace(cfg.plant.seed, spec.estimator_config.sequencer.switching);
    let mut ekf = MultiScaleEkf::new(&cfg.estimator).unwrap();
    for (s, rec) in trace.samples.iter().zip(&r.samples) {
        ekf.update(&s.m).unwrap();
        let e = ekf.estimates();
        assert_eq!(e.r_s_hat.to_bits(), rec.r_s_hat.to_bits(), "t = {}", s.m.t);
        assert_eq!(e.soc_hat.to_bits(), rec.soc_hat.to_bits(), "t = {}", s.m.t);
    }
    assert_eq!(trace.samples.len(), r.samples.len());
}

#[test]
fn tuning_is_deterministic_and_never_worse_than_the_start() {
    let cfg = tuning_config();
    let joint = Target {
        method: orchestrator::estimation::Method::Joint,
        recording: orchestrator::tune::Recording::Sic,
    };
    for target in [Target::MULTI_SCALE, Target::SEQUENTIAL, joint] {
        let traces = record(&cfg, target.recording, &[101, 102]).unwrap();
        let a = tune(target, &cfg.estimator, &traces, 40);
        let b = tune(target, &cfg.estimator, &traces, 40);
        println!(
            "{target:?}: objective {:.4} -> {:.4} in {} evaluations",
            a.before.total(),
            a.after.total(),
            a.evaluations
        );
        assert!(a.evaluations >= 40 && a.evaluations <= 42);
        assert!(a.before.total().is_finite(), "every window has data");
        assert!(a.after.total() <= a.before.total());
        // The score of the written values is what `tune` reports.
        assert_eq!(
            score(target, &a.config, &traces).total().to_bits(),
            a.after.total().to_bits()
        );
        let bits = |t: &orchestrator::tune::Tuned| {
            t.values
                .iter()
                .map(|(_, _, v)| v.to_bits())
                .collect::<Vec<_>>()
        };
        assert_eq!(bits(&a), bits(&b), "same data and budget, same result");
        assert_eq!(to_toml(&a, "nybus"), to_toml(&b, "nybus"));
    }
}
