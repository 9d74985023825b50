//! The sequencer end to end (1 → 2 → 3) on one plant, both switching modes. The profile follows
//! the step the estimator reports, as the closed loop will: 0.5 Hz injection at Ts 0.2 s in step
//! 1, 0.05 Hz at Ts 1 s in step 2, the MPC−-like load (no injection) in step 3.

mod estimation_support;

use estimation_support::*;
use orchestrator::estimation::{
    Estimates, Estimator, EstimatorConfig, EstimatorStep, SequentialEstimator, Switching,
};

use std::f64::consts::TAU as TWO_PI;

/// Runs until `t_end` (or until the cell is empty); returns the estimates and the true SoC at
/// the end.
fn closed_loop(
    cfg: EstimatorConfig,
    t_end: f64,
    seed: i32,
) -> (SequentialEstimator, Vec<Estimates>, f64) {
    let mut p = plant(seed, 0.9);
    let mut est = SequentialEstimator::new(cfg).unwrap();
    let load = mpc_minus_series(6000);
    let mut out = Vec::new();
    let mut t3 = None;
    let mut soc = 0.9;
    while p.time() < t_end - 1e-9 {
        let t = p.time();
        let step = est.estimates().step;
        let (i_b, ts) = match step {
            EstimatorStep::Step1Resistance => (20.0 + 5.0 * (TWO_PI * 0.5 * t).cos(), 0.2),
            EstimatorStep::Step2RcPair => (10.0 + 10.0 * (TWO_PI * 0.05 * t).cos(), 1.0),
            _ => {
                let t0 = *t3.get_or_insert(t);
                (load[(t - t0).round() as usize], 1.0)
            }
        };
        let o = p.outputs(i_b, 0.0);
        est.update(&orchestrator::estimation::Measurement {
            t,
            i_cell: o.i_cell,
            v_cell: o.v_cell,
        })
        .unwrap();
        out.push(est.estimates());
        soc = o.soc_cell;
        if p.step(i_b, 0.0, ts).is_err() {
            break;
        }
    }
    (est, out, soc)
}

fn report(name: &str, est: &SequentialEstimator, out: &[Estimates], soc: f64) -> Estimates {
    let e = *out.last().unwrap();
    let tm = est.step_times();
    println!(
        "{name}: times {tm:?}\n  final R_s {:+.2} %, R_t {:+.1} %, τ {:+.1} %, Q {:+.2} %, SoC err {:+.3} % (step {:?})",
        100.0 * rel(e.r_s_hat, R_S),
        100.0 * rel(e.r_t_hat, R_T),
        100.0 * rel(e.tau_hat, TAU),
        100.0 * rel(e.q_hat_ah, Q_AH),
        100.0 * (e.soc_hat - soc),
        e.step
    );
    e
}

fn cfg() -> EstimatorConfig {
    let mut c = EstimatorConfig::default();
    c.model.v_noise_std_v = V_NOISE_STD;
    c
}

fn durations() -> EstimatorConfig {
    let mut c = cfg();
    c.sequencer.switching = Switching::Durations {
        step1_s: 300.0,
        step2_s: 1500.0,
    };
    c
}

/// The paper's step 1 (no lag basis, no OCV-drift regressor), for comparison.
fn paper_step1(mut c: EstimatorConfig) -> EstimatorConfig {
    c.step1.rc_regressor = false;
    c.step1.ocv_drift_regressor = false;
    c
}

/// Errors at the end of a run (relative for R_s, R_t, τ, Q; absolute for the SoC).
struct Errors {
    r_s: f64,
    r_t: f64,
    tau: f64,
    soc: f64,
    q: f64,
}

fn errors(cfg: EstimatorConfig, t_end: f64, seed: i32) -> Errors {
    let (_, out, soc) = closed_loop(cfg, t_end, seed);
    let e = out.last().unwrap();
    Errors {
        r_s: rel(e.r_s_hat, R_S),
        r_t: rel(e.r_t_hat, R_T),
        tau: rel(e.tau_hat, TAU),
        soc: e.soc_hat - soc,
        q: rel(e.q_hat_ah, Q_AH),
    }
}

fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(f64::total_cmp);
    let n = xs.len();
    0.5 * (xs[(n - 1) / 2] + xs[n / 2])
}

const SEEDS: std::ops::RangeInclusive<i32> = 1..=12;

#[test]
fn durations_mode_runs_1_2_3() {
    let (est, out, soc) = closed_loop(durations(), 300.0 + 1500.0 + 2000.0, 7);
    let e = report("durations 300 / 1500 s", &est, &out, soc);
    let tm = est.step_times();
    assert_eq!(tm.step1_start, Some(0.0));
    assert!((tm.step2_start.unwrap() - 300.0).abs() < 0.1);
    // Within one sample: the harness picks the Ts of a sample before the update that switches.
    assert!((tm.step3_start.unwrap() - 1800.0).abs() <= 0.2 + 1e-6);
    assert!(tm.step1_converged.is_some_and(|t| t < 300.0));
    assert_eq!(e.step, EstimatorStep::Step3SocCapacity);
    // Steps in order, never back.
    let order: Vec<_> = out.iter().map(|e| e.step as u8).collect();
    assert!(order.windows(2).all(|w| w[0] <= w[1]));
}

/// Accuracy of the chain on this synthetic profile, over 12 noise seeds (one seed decides
/// nothing: step 2 on a pure 0.05 Hz tone of 0.8 A at 1 mV is noise-limited to about ±13 % on
/// R_t after 1500 s, and every R_s error from step 1 moves it further, since the RC pair's in-phase
/// response at 0.05 Hz is only 1.1 mΩ; the SoC and Q errors of step 3 follow R_t's). Measured
/// (this profile; the drive cycle excites far better): the paper's step 1 ends −0.22 % off in R_s on
/// average, the lag basis +0.04 %, with the same spread (0.13 %).
#[test]
fn durations_mode_accuracy_over_seeds() {
    let t_end = 300.0 + 1500.0 + 2000.0;
    let ours: Vec<Errors> = SEEDS.map(|s| errors(durations(), t_end, s)).collect();
    let paper: Vec<Errors> = SEEDS
        .map(|s| errors(paper_step1(durations()), t_end, s))
        .collect();
    for (seed, (o, p)) in SEEDS.zip(ours.iter().zip(&paper)) {
        println!(
            "seed {seed:2}: R_s {:+.3} % (paper's step 1 {:+.3} %), R_t {:+.1} %, τ {:+.1} %, SoC {:+.2} %, Q {:+.1} %",
            100.0 * o.r_s,
            100.0 * p.r_s,
            100.0 * o.r_t,
            100.0 * o.tau,
            100.0 * o.soc,
            100.0 * o.q
        );
    }
    let mean_abs = |v: &[Errors], f: fn(&Errors) -> f64| {
        v.iter().map(|e| f(e).abs()).sum::<f64>() / v.len() as f64
    };
    let (ours_rs, paper_rs) = (mean_abs(&ours, |e| e.r_s), mean_abs(&paper, |e| e.r_s));
    println!(
        "mean |R_s error|: {:.3} % (paper's step 1: {:.3} %)",
        100.0 * ours_rs,
        100.0 * paper_rs
    );
    assert!(
        ours.iter().all(|e| e.r_s.abs() < 0.005),
        "R_s within 0.5 % at every seed"
    );
    assert!(
        ours_rs < 0.8 * paper_rs,
        "the lag basis removes most of step 1's RC bias"
    );
    assert!(ours.iter().all(|e| e.r_t.abs() < 0.5 && e.tau.abs() < 0.5));
    let med = |f: fn(&Errors) -> f64| median(ours.iter().map(|e| f(e).abs()).collect());
    assert!(
        med(|e| e.r_t) < 0.15 && med(|e| e.tau) < 0.15,
        "median R_t, τ error"
    );
    assert!(med(|e| e.soc) < 0.05, "median SoC error");
    assert!(med(|e| e.q) < 0.12, "median Q error");
}

#[test]
fn convergence_mode_switches_on_the_test() {
    let mut c = cfg();
    c.sequencer.switching = Switching::Convergence;
    let (est, out, soc) = closed_loop(c.clone(), 4000.0, 7);
    let e = report("convergence mode", &est, &out, soc);
    let tm = est.step_times();
    // The switch happens exactly when the step's test first passes.
    assert_eq!(tm.step2_start, tm.step1_converged);
    assert!(tm.step2_start.is_some());
    assert_eq!(tm.step3_start, tm.step2_converged);
    assert!(tm.step3_start.is_some());
    assert_eq!(e.step, EstimatorStep::Step3SocCapacity);
    let _ = soc;
    // Accuracy over seeds: step 1 hands over after ≈ 50–60 s, with R_s within 1 %; the SoC is
    // then tracked (median error below 1 %), whatever R_t's error.
    let all: Vec<Errors> = SEEDS.map(|s| errors(c.clone(), 4000.0, s)).collect();
    assert!(
        all.iter().all(|e| e.r_s.abs() < 0.01),
        "R_s within 1 % at every seed"
    );
    assert!(median(all.iter().map(|e| e.soc.abs()).collect()) < 0.01);
}
