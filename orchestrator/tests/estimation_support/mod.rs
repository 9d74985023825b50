//! Shared by the `estimation_*` tests: data from the plant physics (seeded sensor noise).
#![allow(dead_code)]

use hess_plant::physics::{Plant, PlantParams};
use orchestrator::estimation::{Estimates, Estimator, Measurement};

/// Cell-voltage sensor noise of the must-show tests and the baseline comparison (V): 1 mV, a
/// BMS analogue front end's class (e.g. the LTC681x family specifies ≤ 1.2 mV total measurement
/// error). At the plant's default 5 mV step 2 cannot reach R_t within 5 % with the paper's
/// injection amplitude in any reasonable run (see `estimation_steps::step2_at_5mv_is_consistent`).
pub const V_NOISE_STD: f64 = 0.001;
/// The plant's default sensor noise (V), for the informative runs.
pub const V_NOISE_STD_DEFAULT: f64 = 0.005;

/// Table II truth.
pub const R_S: f64 = 0.100;
pub const R_T: f64 = 0.033;
pub const TAU: f64 = 17.0;
pub const Q_AH: f64 = 2.44;

/// One sample: what the estimator sees and the truth behind it.
#[derive(Debug, Clone, Copy)]
pub struct Sample {
    pub m: Measurement,
    pub soc: f64,
    pub v_c: f64,
}

pub fn plant(seed: i32, soc_start: f64) -> Plant {
    plant_with_noise(seed, soc_start, V_NOISE_STD)
}

pub fn plant_with_noise(seed: i32, soc_start: f64, noise: f64) -> Plant {
    Plant::new(
        PlantParams {
            v_cell_noise_std: noise,
            seed,
            soc_cell_start: soc_start,
            ..PlantParams::default()
        },
        0.0,
    )
    .expect("valid plant")
}

/// Run `plant` for `n` steps of `ts` s with pack current `i_b(t)` (SC current 0), recording the
/// sample at the start of every step (the current applied over the step, the voltage with it).
pub fn record(plant: &mut Plant, ts: f64, n: usize, i_b: impl Fn(f64) -> f64) -> Vec<Sample> {
    let mut out = Vec::with_capacity(n);
    for _ in 0..n {
        let t = plant.time();
        let i = i_b(t);
        let o = plant.outputs(i, 0.0);
        out.push(Sample {
            m: Measurement {
                t,
                i_cell: o.i_cell,
                v_cell: o.v_cell,
            },
            soc: o.soc_cell,
            v_c: o.v_c_cell,
        });
        plant.step(i, 0.0, ts).expect("plant step");
    }
    out
}

/// Run the plant without recording (pre-conditioning: the RC pair reaches its steady state).
pub fn settle(plant: &mut Plant, ts: f64, seconds: f64, i_b: impl Fn(f64) -> f64) {
    let n = (seconds / ts).round() as usize;
    let _ = record(plant, ts, n, i_b);
}

/// A bus-like pack-current profile (A) as MPC− produces: 0…100 A plateaus and ramps, short regen
/// (negative) pulses and standstills at zero, period 300 s, mean ≈ 27 A.
pub fn bus_load(t: f64) -> f64 {
    const SEG: [(f64, f64); 14] = [
        (25.0, 0.0),
        (10.0, 60.0),
        (15.0, 100.0),
        (30.0, 40.0),
        (10.0, -30.0),
        (20.0, 0.0),
        (20.0, 80.0),
        (25.0, 25.0),
        (15.0, 70.0),
        (10.0, -20.0),
        (40.0, 0.0),
        (30.0, 55.0),
        (20.0, 10.0),
        (30.0, 35.0),
    ];
    let period: f64 = SEG.iter().map(|s| s.0).sum();
    let mut tau = t.rem_euclid(period);
    for (d, level) in SEG {
        if tau < d {
            return level;
        }
        tau -= d;
    }
    0.0
}

/// The MPC−-like battery current (A, pack) on the 1 s grid from 0 to `n` s: [`bus_load`]
/// through a first-order low-pass of 20 s (under MPC− the SC takes the fast transients), so the
/// standstills stay near zero and there is little content above ~0.01 Hz: the RC pair is hardly
/// excited.
pub fn mpc_minus_series(n: usize) -> Vec<f64> {
    let a = (-1.0f64 / 20.0).exp();
    let mut y = 0.0;
    (0..n)
        .map(|k| {
            y = a * y + (1.0 - a) * bus_load(k as f64);
            y
        })
        .collect()
}

/// Run `est` over `samples`, returning the estimates after each.
pub fn run(est: &mut impl Estimator, samples: &[Sample]) -> Vec<Estimates> {
    samples
        .iter()
        .map(|s| {
            est.update(&s.m).expect("update");
            est.estimates()
        })
        .collect()
}

/// RMS of `f(estimate, sample)` over `range`.
pub fn rms(
    est: &[Estimates],
    samples: &[Sample],
    range: std::ops::Range<usize>,
    f: impl Fn(&Estimates, &Sample) -> f64,
) -> f64 {
    let n = range.len() as f64;
    (range.map(|k| f(&est[k], &samples[k]).powi(2)).sum::<f64>() / n).sqrt()
}

pub fn rel(x: f64, truth: f64) -> f64 {
    (x - truth) / truth
}
