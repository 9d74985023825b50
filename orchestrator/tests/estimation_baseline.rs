//! The paper's comparison: the multi-scale EKF on MPC−-like data (no injection, standstills) vs
//! the sequential algorithm on injected data, same noise (1 mV), same tuning, same initial guesses.

mod estimation_support;

use estimation_support::*;
use orchestrator::estimation::{EstimatorConfig, MultiScaleEkf, RcEkf, RsKf};

use std::f64::consts::TAU as TWO_PI;

#[test]
fn multiscale_without_injection_is_worse_on_rt_tau_than_sequential_with_injection() {
    let mut cfg = EstimatorConfig::default();
    cfg.model.v_noise_std_v = V_NOISE_STD;

    // Baseline: three 1090 s cycles of the MPC−-like load, Ts = 1 s, from 90 % SoC.
    let n = 3 * 1090;
    let load = mpc_minus_series(n + 1);
    let mut p = plant(7, 0.9);
    let samples = record(&mut p, 1.0, n + 1, |t| load[t.round() as usize]);
    let mut ms = MultiScaleEkf::new(&cfg).unwrap();
    let est = run(&mut ms, &samples);
    let fin = est.last().unwrap();
    let ms_rt = rel(fin.r_t_hat, R_T);
    let ms_tau = rel(fin.tau_hat, TAU);
    let ms_rs = rel(fin.r_s_hat, R_S);
    let ms_q = rel(fin.q_hat_ah, Q_AH);
    let ms_soc = fin.soc_hat - samples.last().unwrap().soc;
    let all = 0..est.len();
    let late = est.len() / 2..est.len();
    let rms_rt = rms(&est, &samples, all.clone(), |e, _| rel(e.r_t_hat, R_T));
    let rms_tau = rms(&est, &samples, all.clone(), |e, _| rel(e.tau_hat, TAU));
    let rms_rs = rms(&est, &samples, all.clone(), |e, _| e.r_s_hat - R_S);
    let rms_v = rms(&est, &samples, late.clone(), |e, _| e.voltage_error_v);
    println!(
        "multi-scale EKF, MPC−-like load 3270 s: final R_s {:+.2} %, R_t {:+.1} %, τ {:+.1} %, Q {:+.2} %, SoC err {:+.3} %; RMS over the run: R_s {:.2} mΩ, R_t {:.1} %, τ {:.1} %; voltage error RMS (2nd half) {:.3} mV",
        100.0 * ms_rs,
        100.0 * ms_rt,
        100.0 * ms_tau,
        100.0 * ms_q,
        100.0 * ms_soc,
        1e3 * rms_rs,
        100.0 * rms_rt,
        100.0 * rms_tau,
        1e3 * rms_v
    );

    // Sequential on injected data: step 1 (200 s, 0.5 Hz, Ts 0.2 s) then step 2 with the step-1
    // R̂_s (1500 s, 0.05 Hz, Ts 1 s), on one plant.
    let mut p = plant(7, 0.9);
    let s1 = record(&mut p, 0.2, 1001, |t| 20.0 + 5.0 * (TWO_PI * 0.5 * t).cos());
    let mut kf = RsKf::new(&cfg).unwrap();
    for s in &s1 {
        kf.update(&s.m).unwrap();
    }
    let s2 = record(&mut p, 1.0, 1501, |t| {
        10.0 + 10.0 * (TWO_PI * 0.05 * t).cos()
    });
    let mut ekf = RcEkf::new(&cfg, kf.r_s()).unwrap();
    let (mut e_rt, mut e_tau) = (0.0, 0.0);
    for s in &s2 {
        ekf.update(&s.m).unwrap();
        e_rt += rel(ekf.r_t(), R_T).powi(2);
        e_tau += rel(ekf.tau(), TAU).powi(2);
    }
    let k = s2.len() as f64;
    let seq_rt = rel(ekf.r_t(), R_T);
    let seq_tau = rel(ekf.tau(), TAU);
    println!(
        "sequential, injected: R_s {:+.2} % (step 1, 200 s); final R_t {:+.1} %, τ {:+.1} % (step 2, 1500 s); RMS over step 2: R_t {:.1} %, τ {:.1} %",
        100.0 * rel(kf.r_s(), R_S),
        100.0 * seq_rt,
        100.0 * seq_tau,
        100.0 * (e_rt / k).sqrt(),
        100.0 * (e_tau / k).sqrt()
    );
    // The claim, on the RMS error over each arm's identification window from its first sample
    // (the paper's figures include the convergence): the final value alone is one draw of a
    // wandering estimate (the baseline's R̂_t crosses the truth on its way, see the report).
    let (seq_rms_rt, seq_rms_tau) = ((e_rt / k).sqrt(), (e_tau / k).sqrt());
    assert!(
        seq_rms_rt < rms_rt,
        "R_t RMS: sequential {seq_rms_rt} vs multi-scale {rms_rt}"
    );
    assert!(
        seq_rms_tau < rms_tau,
        "τ RMS: sequential {seq_rms_tau} vs multi-scale {rms_tau}"
    );
    assert!(
        seq_tau.abs() < ms_tau.abs(),
        "final τ: sequential {seq_tau} vs multi-scale {ms_tau}"
    );
}
