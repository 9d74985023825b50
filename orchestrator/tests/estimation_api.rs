//! Determinism, rejection of bad measurements, configuration.

mod estimation_support;

use estimation_support::*;
use orchestrator::estimation::{
    EstimationError, Estimator, EstimatorConfig, Measurement, MultiScaleEkf, SequentialEstimator,
    Switching,
};

fn cfg() -> EstimatorConfig {
    let mut c = EstimatorConfig::default();
    c.model.v_noise_std_v = V_NOISE_STD;
    c.sequencer.switching = Switching::Durations {
        step1_s: 100.0,
        step2_s: 300.0,
    };
    c
}

fn samples(seed: i32) -> Vec<Sample> {
    let mut p = plant(seed, 0.9);
    let load = mpc_minus_series(1200);
    record(&mut p, 1.0, 1200, |t| {
        load[t.round() as usize] + 10.0 * (std::f64::consts::TAU * 0.05 * t).cos()
    })
}

fn bits(e: &orchestrator::estimation::Estimates) -> Vec<u64> {
    [
        e.r_s_hat,
        e.r_t_hat,
        e.tau_hat,
        e.soc_hat,
        e.q_hat_ah,
        e.v_c_hat,
        e.var_r_s,
        e.var_r_t,
        e.var_tau,
        e.var_soc,
        e.var_q_ah,
        e.var_v_c,
        e.voltage_error_v,
    ]
    .iter()
    .map(|v| v.to_bits())
    .collect()
}

#[test]
fn same_seed_gives_bit_identical_estimates() {
    let (a, b) = (samples(3), samples(3));
    let mut s1 = SequentialEstimator::new(cfg()).unwrap();
    let mut s2 = SequentialEstimator::new(cfg()).unwrap();
    let mut m1 = MultiScaleEkf::new(&cfg()).unwrap();
    let mut m2 = MultiScaleEkf::new(&cfg()).unwrap();
    for (x, y) in a.iter().zip(&b) {
        s1.update(&x.m).unwrap();
        s2.update(&y.m).unwrap();
        m1.update(&x.m).unwrap();
        m2.update(&y.m).unwrap();
        assert_eq!(bits(&s1.estimates()), bits(&s2.estimates()));
        assert_eq!(bits(&m1.estimates()), bits(&m2.estimates()));
    }
    // And a different seed does change them (the test can fail).
    let c = samples(4);
    let mut s3 = SequentialEstimator::new(cfg()).unwrap();
    for x in &c {
        s3.update(&x.m).unwrap();
    }
    assert_ne!(bits(&s1.estimates()), bits(&s3.estimates()));
}

#[test]
fn non_finite_measurement_is_refused_naming_the_field_state_unchanged() {
    let data = samples(5);
    let mut seq = SequentialEstimator::new(cfg()).unwrap();
    let mut ms = MultiScaleEkf::new(&cfg()).unwrap();
    for (k, s) in data.iter().enumerate() {
        if k % 97 == 50 {
            for (field, bad) in [
                ("t", Measurement { t: f64::NAN, ..s.m }),
                (
                    "i_cell",
                    Measurement {
                        i_cell: f64::INFINITY,
                        ..s.m
                    },
                ),
                (
                    "v_cell",
                    Measurement {
                        v_cell: f64::NAN,
                        ..s.m
                    },
                ),
            ] {
                let (before_s, before_m) = (seq.clone(), ms.clone());
                match seq.update(&bad) {
                    Err(EstimationError::NonFinite { field: f, .. }) => assert_eq!(f, field),
                    other => panic!("expected NonFinite({field}), got {other:?}"),
                }
                assert!(
                    matches!(ms.update(&bad), Err(EstimationError::NonFinite { field: f, .. }) if f == field)
                );
                assert_eq!(seq, before_s);
                assert_eq!(ms, before_m);
            }
            // A repeated time is refused too.
            let before = seq.clone();
            let again = Measurement {
                t: s.m.t - 1.0,
                ..s.m
            };
            assert!(matches!(
                seq.update(&again),
                Err(EstimationError::TimeNotIncreasing { .. })
            ));
            assert_eq!(seq, before);
        }
        seq.update(&s.m).unwrap();
        ms.update(&s.m).unwrap();
    }
    // The refused samples changed nothing: same result as a clean run.
    let mut clean = SequentialEstimator::new(cfg()).unwrap();
    for s in &data {
        clean.update(&s.m).unwrap();
    }
    assert_eq!(bits(&clean.estimates()), bits(&seq.estimates()));
}

#[test]
fn config_round_trips_and_refuses_unknown_fields() {
    let c = EstimatorConfig::default();
    let json = serde_json::to_string(&c).unwrap();
    let back: EstimatorConfig = serde_json::from_str(&json).unwrap();
    assert_eq!(c, back);
    let partial: EstimatorConfig = serde_json::from_str(
        r#"{"step1": {"cutoff_hz": 0.2}, "sequencer": {"switching": {"mode": "convergence"}}}"#,
    )
    .unwrap();
    assert_eq!(partial.step1.cutoff_hz, 0.2);
    assert_eq!(partial.step2, c.step2);
    assert_eq!(partial.sequencer.switching, Switching::Convergence);
    assert!(serde_json::from_str::<EstimatorConfig>(r#"{"step1": {"cutof_hz": 0.2}}"#).is_err());
    let mut bad = c.clone();
    bad.bounds.tau_max_s = 0.1;
    assert!(matches!(
        SequentialEstimator::new(bad),
        Err(EstimationError::Config {
            name: "bounds.tau_max_s",
            ..
        })
    ));
}

#[test]
fn standstill_does_not_drag_parameters() {
    // 200 s of injection, then 600 s at zero current: once the gate window (5 s) has emptied, R̂_s
    // must not move for the rest of the standstill (checked from 60 s after the stop).
    let mut p = plant(9, 0.9);
    let mut data = record(&mut p, 0.2, 1000, |t| {
        20.0 + 5.0 * (std::f64::consts::TAU * 0.5 * t).cos()
    });
    data.extend(record(&mut p, 0.2, 3000, |_| 0.0));
    let mut c = cfg();
    c.sequencer.switching = Switching::Durations {
        step1_s: 1e6,
        step2_s: 1e6,
    };
    let mut seq = SequentialEstimator::new(c).unwrap();
    let mut r_at_stop = 0.0;
    for (k, s) in data.iter().enumerate() {
        seq.update(&s.m).unwrap();
        if k == 1000 + 300 {
            r_at_stop = seq.estimates().r_s_hat;
        }
    }
    let e = seq.estimates();
    assert!(!e.excited);
    assert_eq!(e.r_s_hat.to_bits(), r_at_stop.to_bits());
}
