//! Each step of the sequential algorithm alone on its intended excitation, on plant data (Table II
//! truth, the paper's initial guesses, seeded sensor noise). Upstream parameters a step needs are
//! given at their true values here ("alone"); the chained run is `estimation_sequencer`.

mod estimation_support;

use estimation_support::*;
use orchestrator::estimation::dual_ekf::FixedRc;
use orchestrator::estimation::{DualEkf, EstimatorConfig, RcEkf, RsKf};

use std::f64::consts::TAU as TWO_PI;

fn cfg(noise: f64) -> EstimatorConfig {
    let mut c = EstimatorConfig::default();
    c.model.v_noise_std_v = noise;
    c
}

fn rms_rel(xs: &[f64], truth: f64) -> f64 {
    (xs.iter().map(|x| rel(*x, truth).powi(2)).sum::<f64>() / xs.len() as f64).sqrt()
}

/// Last time the estimate was outside ±`tol` (relative), i.e. when it entered the band for good.
fn settle_time(ts: &[f64], xs: &[f64], truth: f64, tol: f64) -> f64 {
    ts.iter()
        .zip(xs)
        .rev()
        .find(|(_, x)| rel(**x, truth).abs() > tol)
        .map_or(ts[0], |(t, _)| *t)
        - ts[0]
}

/// Step 1: pack 20 A + 5 A cos(2π 0.5 t) (cell 1.6 A + 0.4 A), Ts = 0.2 s, 200 s.
fn run_step1(noise: f64, seed: i32) -> (Vec<f64>, Vec<f64>, f64) {
    let mut plant = plant_with_noise(seed, 0.9, noise);
    let ts = 0.2;
    let samples = record(&mut plant, ts, 1001, |t| {
        20.0 + 5.0 * (TWO_PI * 0.5 * t).cos()
    });
    let mut kf = RsKf::new(&cfg(noise)).unwrap();
    let mut r_s = Vec::new();
    for s in &samples {
        kf.update(&s.m).unwrap();
        r_s.push(kf.r_s());
    }
    let t: Vec<f64> = samples.iter().map(|s| s.m.t).collect();
    (t, r_s, kf.var_r_s().sqrt())
}

#[test]
fn step1_rs_within_2_percent_after_200_s() {
    for noise in [V_NOISE_STD, V_NOISE_STD_DEFAULT] {
        let (t, r_s, sigma) = run_step1(noise, 7);
        let fin = *r_s.last().unwrap();
        let n = r_s.len();
        println!(
            "step 1 (σ_v {:.0} mV): R_s(200 s) = {:.5} Ω ({:+.3} %), σ̂ {:.3} %, RMS err 0–200 s {:.2} %, 100–200 s {:.3} %, inside ±2 % from {:.1} s",
            noise * 1e3,
            fin,
            100.0 * rel(fin, R_S),
            100.0 * sigma / fin,
            100.0 * rms_rel(&r_s, R_S),
            100.0 * rms_rel(&r_s[n / 2..], R_S),
            settle_time(&t, &r_s, R_S, 0.02)
        );
        assert!((t[n - 1] - 200.0).abs() < 1e-9);
        assert!(rel(fin, R_S).abs() < 0.02, "R_s {fin}");
        assert!(rms_rel(&r_s[n / 2..], R_S) < 0.02);
    }
}

/// Step 2: pack 10 A + 10 A cos(2π 0.05 t) (cell 0.8 A + 0.8 A), Ts = 1 s, after 100 s of the same
/// profile unrecorded (the step starts mid-run), `run_s` s.
fn run_step2(noise: f64, seed: i32, run_s: usize) -> (Vec<f64>, Vec<(f64, f64)>, RcEkf) {
    let mut plant = plant_with_noise(seed, 0.9, noise);
    let profile = |t: f64| 10.0 + 10.0 * (TWO_PI * 0.05 * t).cos();
    settle(&mut plant, 1.0, 100.0, profile);
    let samples = record(&mut plant, 1.0, run_s + 1, profile);
    let mut ekf = RcEkf::new(&cfg(noise), R_S).unwrap();
    let mut est = Vec::new();
    for s in &samples {
        ekf.update(&s.m).unwrap();
        est.push((ekf.r_t(), ekf.tau()));
    }
    (samples.iter().map(|s| s.m.t).collect(), est, ekf)
}

#[test]
fn step2_rt_within_5_percent_tau_within_10_percent_after_1500_s() {
    for seed in [7, 11, 13] {
        let (t, est, ekf) = run_step2(V_NOISE_STD, seed, 1500);
        let r_t: Vec<f64> = est.iter().map(|e| e.0).collect();
        let tau: Vec<f64> = est.iter().map(|e| e.1).collect();
        let (rt, ta) = (*r_t.last().unwrap(), *tau.last().unwrap());
        let half = r_t.len() / 2;
        println!(
            "step 2 (σ_v 1 mV, seed {seed}, 1500 s): R_t {:.5} Ω ({:+.2} %, σ̂ {:.1} %), τ {:.2} s ({:+.2} %, σ̂ {:.1} %), ĝ {:.3e} V/(A s); RMS err 0–1500 s R_t {:.1} % τ {:.1} %, 750–1500 s R_t {:.2} % τ {:.2} %; inside ±5 % / ±10 % from {:.0} / {:.0} s",
            rt,
            100.0 * rel(rt, R_T),
            100.0 * ekf.var_r_t().sqrt() / rt,
            ta,
            100.0 * rel(ta, TAU),
            100.0 * ekf.var_tau().sqrt() / ta,
            ekf.g(),
            100.0 * rms_rel(&r_t, R_T),
            100.0 * rms_rel(&tau, TAU),
            100.0 * rms_rel(&r_t[half..], R_T),
            100.0 * rms_rel(&tau[half..], TAU),
            settle_time(&t, &r_t, R_T, 0.05),
            settle_time(&t, &tau, TAU, 0.10),
        );
        assert!(rel(rt, R_T).abs() < 0.05, "seed {seed}: R_t {rt}");
        assert!(rel(ta, TAU).abs() < 0.10, "seed {seed}: τ {ta}");
    }
}

#[test]
fn step2_at_5mv_is_consistent() {
    // At the plant's default 5 mV the information at 0.05 Hz / 0.8 A is ~25× smaller; the filter
    // must still be statistically consistent: error within 3 σ̂ after 3000 s.
    for seed in [7, 11, 13] {
        let (_, est, ekf) = run_step2(V_NOISE_STD_DEFAULT, seed, 3000);
        let (rt, ta) = *est.last().unwrap();
        let (s_rt, s_ta) = (ekf.var_r_t().sqrt(), ekf.var_tau().sqrt());
        println!(
            "step 2 (σ_v 5 mV, seed {seed}, 3000 s): R_t {:+.1} % (σ̂ {:.1} %), τ {:+.1} % (σ̂ {:.1} %)",
            100.0 * rel(rt, R_T),
            100.0 * s_rt / rt,
            100.0 * rel(ta, TAU),
            100.0 * s_ta / ta
        );
        assert!(
            (rt - R_T).abs() < 3.0 * s_rt,
            "seed {seed}: R_t {rt} ± {s_rt}"
        );
        assert!(
            (ta - TAU).abs() < 3.0 * s_ta,
            "seed {seed}: τ {ta} ± {s_ta}"
        );
    }
}

#[test]
fn step2_without_drift_regressor_is_biased() {
    // The paper's three-parameter model on the same data: the OCV drift is read as RC pair.
    let mut c = cfg(V_NOISE_STD);
    c.step2.ocv_drift_regressor = false;
    let mut plant = plant(7, 0.9);
    let profile = |t: f64| 10.0 + 10.0 * (TWO_PI * 0.05 * t).cos();
    settle(&mut plant, 1.0, 100.0, profile);
    let samples = record(&mut plant, 1.0, 1501, profile);
    let mut ekf = RcEkf::new(&c, R_S).unwrap();
    for s in &samples {
        ekf.update(&s.m).unwrap();
    }
    println!(
        "step 2 without the OCV-drift term (σ_v 1 mV, 1500 s): R_t {:+.1} %, τ {:+.1} %",
        100.0 * rel(ekf.r_t(), R_T),
        100.0 * rel(ekf.tau(), TAU)
    );
    assert!(rel(ekf.r_t(), R_T).abs() > 0.05);
}

/// Step 3 on the MPC−-like load (no injection, as the paper), Ts = 1 s, 2000 s from 90 % SoC.
#[test]
fn step3_soc_below_half_percent_capacity_within_3_percent() {
    for noise in [V_NOISE_STD, V_NOISE_STD_DEFAULT] {
        let mut plant = plant_with_noise(7, 0.9, noise);
        let n = 2000;
        let load = mpc_minus_series(n + 1);
        let samples = record(&mut plant, 1.0, n + 1, |t| load[t.round() as usize]);
        let rc = FixedRc {
            r_s: R_S,
            r_t: R_T,
            tau: TAU,
        };
        let mut ekf = DualEkf::new(&cfg(noise), rc).unwrap();
        let (mut soc_err, mut q) = (Vec::new(), Vec::new());
        for s in &samples {
            ekf.update(&s.m).unwrap();
            soc_err.push(ekf.soc() - s.soc);
            q.push(1.0 / ekf.inv_q());
        }
        let t: Vec<f64> = samples.iter().map(|s| s.m.t).collect();
        let soc_rms = |r: std::ops::Range<usize>| {
            (soc_err[r.clone()].iter().map(|e| e * e).sum::<f64>() / r.len() as f64).sqrt()
        };
        let soc_settle = t
            .iter()
            .zip(&soc_err)
            .rev()
            .find(|(_, e)| e.abs() > 0.005)
            .map_or(0.0, |(t, _)| *t);
        let fin_soc = *soc_err.last().unwrap();
        let fin_q = *q.last().unwrap();
        println!(
            "step 3 (σ_v {:.0} mV, 2000 s MPC−-like load, SoC 90 → {:.0} %): SoC err final {:+.3} %, RMS 0–2000 s {:.2} %, 1000–2000 s {:.3} %, inside ±0.5 % from {soc_settle:.0} s; Q {:.4} Ah ({:+.2} %), RMS 1000–2000 s {:.2} %, inside ±3 % from {:.0} s",
            noise * 1e3,
            100.0 * samples.last().unwrap().soc,
            100.0 * fin_soc,
            100.0 * soc_rms(0..soc_err.len()),
            100.0 * soc_rms(1000..soc_err.len()),
            fin_q,
            100.0 * rel(fin_q, Q_AH),
            100.0 * rms_rel(&q[1000..], Q_AH),
            settle_time(&t, &q, Q_AH, 0.03),
        );
        assert!(fin_soc.abs() < 0.005, "SoC error {fin_soc}");
        assert!(soc_rms(1000..soc_err.len()) < 0.005);
        assert!(rel(fin_q, Q_AH).abs() < 0.03, "Q {fin_q}");
    }
}
