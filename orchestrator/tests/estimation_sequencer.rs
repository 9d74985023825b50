//! The sequencer end to end (1 → 2 → 3) on one plant, both switching modes. The profile follows
//! the step the estimator reports, as the closed loop will: 0.5 Hz injection at Ts 0.2 s in step
//! 1, 0.05 Hz at Ts 1 s in step 2, the MPC−-like load (no injection) in step 3.

mod estimation_support;

use estimation_support::*;
use orchestrator::estimation::{
    Estimates, Estimator, EstimatorConfig, EstimatorStep, SequentialEstimator, Switching,
};

use std::f64::consts::TAU as TWO_PI;

/// Runs until `t_end`; returns the estimates and the true SoC at the end.
fn closed_loop(cfg: EstimatorConfig, t_end: f64) -> (SequentialEstimator, Vec<Estimates>, f64) {
    let mut p = plant(7, 0.9);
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
        p.step(i_b, 0.0, ts).unwrap();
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

#[test]
fn durations_mode_runs_1_2_3() {
    let mut c = cfg();
    c.sequencer.switching = Switching::Durations {
        step1_s: 300.0,
        step2_s: 1500.0,
    };
    let (est, out, soc) = closed_loop(c, 300.0 + 1500.0 + 2000.0);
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
    assert!(rel(e.r_s_hat, R_S).abs() < 0.02);
    // Chained: R̂_t, τ̂ carry the step-1 R_s error (see the report), so looser than alone.
    assert!(rel(e.r_t_hat, R_T).abs() < 0.5 && rel(e.tau_hat, TAU).abs() < 0.5);
    assert!((e.soc_hat - soc).abs() < 0.01);
    assert!(rel(e.q_hat_ah, Q_AH).abs() < 0.05);
}

#[test]
fn convergence_mode_switches_on_the_test() {
    let mut c = cfg();
    c.sequencer.switching = Switching::Convergence;
    let (est, out, soc) = closed_loop(c, 4000.0);
    let e = report("convergence mode", &est, &out, soc);
    let tm = est.step_times();
    // The switch happens exactly when the step's test first passes.
    assert_eq!(tm.step2_start, tm.step1_converged);
    assert!(tm.step2_start.is_some());
    assert_eq!(tm.step3_start, tm.step2_converged);
    assert!(tm.step3_start.is_some());
    assert_eq!(e.step, EstimatorStep::Step3SocCapacity);
    assert!(rel(e.r_s_hat, R_S).abs() < 0.02);
    assert!((e.soc_hat - soc).abs() < 0.01);
}
