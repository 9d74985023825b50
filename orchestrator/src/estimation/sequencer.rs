//! The sequential algorithm (paper Sec. II-C): step 1 (`R_s`) → step 2 (`R_t, τ`) → step 3 (SoC,
//! capacity), switching when the step's convergence test passes or after configured durations.
//!
//! The closed loop reads [`Estimates::step`] to know which injection to apply (0.5 Hz in step 1,
//! 0.05 Hz in step 2, none in step 3). Each step's filters start in steady state on the first
//! sample of the step (that sample primes them), so a switch injects no step into the high-passes.
//! `R̂_s` is fixed once step 1 ends, `R̂_t, τ̂` once step 2 ends; step 3 then runs for good, starting
//! from the initial SoC guess (50 %).

use std::collections::VecDeque;

use serde::Serialize;

use super::config::{ConvergenceTest, EstimatorConfig, Switching};
use super::dual_ekf::{DualEkf, FixedRc};
use super::ekf_rc::RcEkf;
use super::kf_rs::RsKf;
use super::{Estimates, EstimationError, Estimator, EstimatorStep, Measurement, checked_dt};

/// When each step started and when its convergence test first passed (absolute times, s).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, serde::Deserialize)]
pub struct StepTimes {
    pub step1_start: Option<f64>,
    pub step1_converged: Option<f64>,
    pub step2_start: Option<f64>,
    pub step2_converged: Option<f64>,
    pub step3_start: Option<f64>,
    pub step3_converged: Option<f64>,
}

/// Convergence tracker of one step: windowed history of its parameters.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
struct Tracker {
    test: ConvergenceTest,
    start: f64,
    history: VecDeque<(f64, [f64; 2])>,
}

impl Tracker {
    fn new(test: ConvergenceTest, start: f64) -> Self {
        Self {
            test,
            start,
            history: VecDeque::new(),
        }
    }

    /// Push the parameters `theta` (with standard deviations `std`, `n` of them used) at `t`;
    /// returns whether the test passes now. Old samples are dropped later by [`Self::trim`], so
    /// that a push can be undone with `history.pop_back()`.
    fn push(&mut self, t: f64, theta: [f64; 2], std: [f64; 2], n: usize) -> bool {
        self.history.push_back((t, theta));
        if t - self.start < self.test.window_s {
            return false;
        }
        let t_from = t - self.test.window_s;
        (0..n).all(|j| {
            let now = theta[j];
            let rel_std_ok = std[j] / now.abs() <= self.test.max_rel_std;
            let change = self
                .history
                .iter()
                .filter(|(ti, _)| *ti >= t_from - 1e-9)
                .map(|(_, th)| (th[j] - now).abs())
                .fold(0.0, f64::max);
            rel_std_ok && change / now.abs() <= self.test.max_rel_change
        })
    }

    /// Drop the samples older than the window.
    fn trim(&mut self, t: f64) {
        while self
            .history
            .front()
            .is_some_and(|(t0, _)| *t0 < t - self.test.window_s - 1e-9)
        {
            self.history.pop_front();
        }
    }
}

// One stage per estimator, replaced in place: the size difference between variants is no cost.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
enum Stage {
    One(RsKf),
    Two {
        r_s: (f64, f64),
        ekf: RcEkf,
    },
    Three {
        r_s: (f64, f64),
        r_t: (f64, f64),
        tau: (f64, f64),
        ekf: DualEkf,
    },
}

/// Steps 1 → 2 → 3 of the sequential algorithm.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct SequentialEstimator {
    cfg: EstimatorConfig,
    stage: Stage,
    tracker: Option<Tracker>,
    times: StepTimes,
    t_prev: Option<f64>,
}

impl SequentialEstimator {
    pub fn new(cfg: EstimatorConfig) -> Result<Self, EstimationError> {
        cfg.validate()?;
        if let Switching::Cycles { step1_cycles, .. } = cfg.sequencer.switching {
            return Err(EstimationError::Config {
                name: "sequencer.switching.step1_cycles",
                value: step1_cycles,
                rule: "resolved to seconds against the drive cycle first (Switching::resolved)",
            });
        }
        Ok(Self {
            stage: Stage::One(RsKf::new(&cfg)?),
            cfg,
            tracker: None,
            times: StepTimes::default(),
            t_prev: None,
        })
    }

    /// Start times and convergence times of the steps so far.
    pub fn step_times(&self) -> StepTimes {
        self.times
    }

    pub fn config(&self) -> &EstimatorConfig {
        &self.cfg
    }

    fn step_start(&self) -> f64 {
        let t = &self.times;
        match self.stage {
            Stage::One(_) => t.step1_start,
            Stage::Two { .. } => t.step2_start,
            Stage::Three { .. } => t.step3_start,
        }
        .unwrap_or(f64::NAN)
    }

    /// The stage after `stage`, its filters primed on `m`.
    fn next_stage(&self, stage: &Stage, m: &Measurement) -> Result<Stage, EstimationError> {
        let mut next = match stage {
            Stage::One(kf) => Stage::Two {
                r_s: (kf.r_s(), kf.var_r_s()),
                ekf: RcEkf::new(&self.cfg, kf.r_s())?,
            },
            Stage::Two { r_s, ekf } => Stage::Three {
                r_s: *r_s,
                r_t: (ekf.r_t(), ekf.var_r_t()),
                tau: (ekf.tau(), ekf.var_tau()),
                ekf: DualEkf::new(
                    &self.cfg,
                    FixedRc {
                        r_s: r_s.0,
                        r_t: ekf.r_t(),
                        tau: ekf.tau(),
                    },
                )?,
            },
            Stage::Three { .. } => unreachable!("step 3 never switches"),
        };
        Self::feed(&mut next, m)?;
        Ok(next)
    }

    /// Feed `m` to the filter of the current stage.
    fn feed(stage: &mut Stage, m: &Measurement) -> Result<(), EstimationError> {
        match stage {
            Stage::One(kf) => kf.update(m),
            Stage::Two { ekf, .. } => ekf.update(m),
            Stage::Three { ekf, .. } => ekf.update(m),
        }
    }
}

impl Estimator for SequentialEstimator {
    fn update(&mut self, m: &Measurement) -> Result<(), EstimationError> {
        checked_dt(m, self.t_prev)?;
        let mut stage = self.stage.clone();
        Self::feed(&mut stage, m)?;
        let mut times = self.times;
        let first = self.t_prev.is_none();
        if first {
            times.step1_start = Some(m.t);
        }
        let start = if first { m.t } else { self.step_start() };
        let test = match stage {
            Stage::One(_) => self.cfg.sequencer.step1,
            Stage::Two { .. } => self.cfg.sequencer.step2,
            Stage::Three { .. } => self.cfg.sequencer.step3,
        };
        let tracker = self
            .tracker
            .get_or_insert_with(|| Tracker::new(test, start));
        let converged = match &stage {
            Stage::One(kf) => tracker.push(m.t, [kf.r_s(), 0.0], [kf.var_r_s().sqrt(), 0.0], 1),
            Stage::Two { ekf, .. } => tracker.push(
                m.t,
                [ekf.r_t(), ekf.tau()],
                [ekf.var_r_t().sqrt(), ekf.var_tau().sqrt()],
                2,
            ),
            Stage::Three { ekf, .. } => {
                tracker.push(m.t, [ekf.inv_q(), 0.0], [ekf.var_inv_q().sqrt(), 0.0], 1)
            }
        };
        let slot = match stage {
            Stage::One(_) => &mut times.step1_converged,
            Stage::Two { .. } => &mut times.step2_converged,
            Stage::Three { .. } => &mut times.step3_converged,
        };
        if converged && slot.is_none() {
            *slot = Some(m.t);
        }
        let elapsed = m.t - start;
        let switch = match (self.cfg.sequencer.switching, &stage) {
            (_, Stage::Three { .. }) => false,
            (Switching::Convergence, _) => converged,
            (Switching::Durations { step1_s, .. }, Stage::One(_)) => elapsed >= step1_s - 1e-6,
            (Switching::Durations { step2_s, .. }, Stage::Two { .. }) => elapsed >= step2_s - 1e-6,
            // Refused by `new`.
            (Switching::Cycles { .. }, _) => false,
        };
        if switch {
            // The next step's filters are primed on this same sample (steady-state start).
            let next = match self.next_stage(&stage, m) {
                Ok(next) => next,
                Err(err) => {
                    // Undo the tracker push: the estimator is left as it was.
                    if let Some(tr) = self.tracker.as_mut() {
                        tr.history.pop_back();
                    }
                    return Err(err);
                }
            };
            match next {
                Stage::Two { .. } => times.step2_start = Some(m.t),
                Stage::Three { .. } => times.step3_start = Some(m.t),
                Stage::One(_) => {}
            }
            stage = next;
            self.tracker = None;
        } else if let Some(tr) = self.tracker.as_mut() {
            tr.trim(m.t);
        }
        self.stage = stage;
        self.times = times;
        self.t_prev = Some(m.t);
        Ok(())
    }

    fn estimates(&self) -> Estimates {
        let c = &self.cfg;
        let g = &c.initial;
        let mut e = Estimates {
            t: self.t_prev.unwrap_or(f64::NAN),
            step: EstimatorStep::Step1Resistance,
            r_s_hat: g.r_s_ohm,
            r_t_hat: g.r_t_ohm,
            tau_hat: g.tau_s,
            soc_hat: g.soc,
            q_hat_ah: 1.0 / g.inv_q_per_ah,
            v_c_hat: g.v_c_v,
            var_r_s: c.step1.r_s_std0_ohm.powi(2),
            var_r_t: c.step2.r_t_std0_ohm.powi(2),
            var_tau: c.step2.tau_std0_s.powi(2),
            var_soc: c.step3.soc_std0.powi(2),
            var_q_ah: c.step3.inv_q_std0_per_ah.powi(2) * (1.0 / g.inv_q_per_ah).powi(4),
            var_v_c: c.step3.v_c_std0_v.powi(2),
            voltage_error_v: 0.0,
            excited: false,
        };
        match &self.stage {
            Stage::One(kf) => {
                e.r_s_hat = kf.r_s();
                e.var_r_s = kf.var_r_s();
                e.voltage_error_v = kf.innovation();
                e.excited = kf.excited();
            }
            Stage::Two { r_s, ekf } => {
                e.step = EstimatorStep::Step2RcPair;
                (e.r_s_hat, e.var_r_s) = *r_s;
                e.r_t_hat = ekf.r_t();
                e.var_r_t = ekf.var_r_t();
                e.tau_hat = ekf.tau();
                e.var_tau = ekf.var_tau();
                e.voltage_error_v = ekf.innovation();
                e.excited = ekf.excited();
            }
            Stage::Three { r_s, r_t, tau, ekf } => {
                e.step = EstimatorStep::Step3SocCapacity;
                (e.r_s_hat, e.var_r_s) = *r_s;
                (e.r_t_hat, e.var_r_t) = *r_t;
                (e.tau_hat, e.var_tau) = *tau;
                e.soc_hat = ekf.soc();
                e.var_soc = ekf.var_soc();
                e.q_hat_ah = 1.0 / ekf.inv_q();
                e.var_q_ah = ekf.var_inv_q() / ekf.inv_q().powi(4);
                e.v_c_hat = ekf.v_c();
                e.var_v_c = ekf.var_v_c();
                e.voltage_error_v = ekf.innovation();
                e.excited = ekf.excited();
            }
        }
        e
    }
}
