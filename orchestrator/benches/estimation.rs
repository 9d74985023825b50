//! Cost of one update of each estimator (ns), on a synthetic cell signal. Never asserted.

use criterion::{Criterion, criterion_group, criterion_main};
use orchestrator::estimation::dual_ekf::FixedRc;
use orchestrator::estimation::{
    DualEkf, Estimator, EstimatorConfig, HighPass, Measurement, MultiScaleEkf, RcEkf, RsKf,
    SequentialEstimator,
};
use std::hint::black_box;

/// A cell-like measurement at sample `k` (Ts = 1 s): 1.6 A + 0.8 A at 0.05 Hz, a plausible voltage.
fn meas(k: u64) -> Measurement {
    let t = k as f64;
    let i = 1.6 + 0.8 * (std::f64::consts::TAU * 0.05 * t).cos();
    Measurement {
        t,
        i_cell: i,
        v_cell: 3.9 - 0.1 * i - 1e-5 * t,
    }
}

fn bench(c: &mut Criterion) {
    let cfg = EstimatorConfig::default();
    let mut g = c.benchmark_group("estimation_update");
    let mut hp = HighPass::new(0.1).unwrap();
    let mut k = 0u64;
    g.bench_function("highpass", |b| {
        b.iter(|| {
            k += 1;
            black_box(hp.filter(black_box(meas(k).v_cell), 0.2).unwrap())
        })
    });
    macro_rules! one {
        ($name:literal, $est:expr) => {{
            let mut est = $est;
            let mut k = 0u64;
            g.bench_function($name, |b| {
                b.iter(|| {
                    k += 1;
                    est.update(black_box(&meas(k))).unwrap();
                })
            });
        }};
    }
    one!("step1_kf_rs", RsKf::new(&cfg).unwrap());
    one!("step2_ekf_rc", RcEkf::new(&cfg, 0.1).unwrap());
    one!(
        "step3_dual_ekf",
        DualEkf::new(
            &cfg,
            FixedRc {
                r_s: 0.1,
                r_t: 0.033,
                tau: 17.0
            }
        )
        .unwrap()
    );
    one!("multiscale_ekf", MultiScaleEkf::new(&cfg).unwrap());
    let mut seq_cfg = cfg.clone();
    seq_cfg.sequencer.switching = orchestrator::estimation::Switching::Durations {
        step1_s: 1e12,
        step2_s: 1e12,
    };
    one!(
        "sequencer_step1",
        SequentialEstimator::new(seq_cfg).unwrap()
    );
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
