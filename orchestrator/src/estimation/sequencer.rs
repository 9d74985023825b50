//! The sequential algorithm (paper Sec. II-C): step 1 (`R_s`) → step 2 (`R_t, τ`) → step 3 (SoC,
//! capacity), switching when the step's convergence test passes or after configured durations.
//!
//! The closed loop reads [`Estimates::step`] to know which injection to apply (0.5 Hz in step 1,
//! 0.05 Hz in step 2, none in step 3). Each step's filter starts in steady state on the first
//! sample of the step (that sample primes it), so a switch injects no step into the high-passes.
//!
//! Beyond the paper, for a cell that drifts (see [`super::monitor`]):
//! - with `[estimator.drift]` rates above zero, the filters of finished steps keep running (step
//!   1's in steps 2 and 3, step 2's in step 3) with random walks sized from the rates, and hand
//!   their estimates on at every sample; without, `R̂_s` is fixed once step 1 ends and `R̂_t, τ̂`
//!   once step 2 ends (the paper);
//! - when the monitor finds step 3 inconsistent ([`Estimator::on_alarm`]) and
//!   `sequencer.reidentify` is on (or every `sequencer.reidentify_period_s` of step 3), the
//!   sequence re-enters step 1 from the current estimates, then
//!   step 2, each until its convergence test passes or its duration ends, then step 3 again; the
//!   step-3 filter (SoC, capacity) keeps running throughout, so the SoC is never lost.

use std::collections::VecDeque;

use serde::Serialize;

use super::config::{ConvergenceTest, EstimatorConfig, Switching};
use super::dual_ekf::{DualEkf, FixedRc};
use super::ekf_rc::RcEkf;
use super::kf_rs::RsKf;
use super::{Estimates, EstimationError, Estimator, EstimatorStep, Measurement, checked_dt};

/// When each step started and when its convergence test first passed (absolute times, s), for
/// the first pass through the steps.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, serde::Deserialize)]
pub struct StepTimes {
    pub step1_start: Option<f64>,
    pub step1_converged: Option<f64>,
    pub step2_start: Option<f64>,
    pub step2_converged: Option<f64>,
    pub step3_start: Option<f64>,
    pub step3_converged: Option<f64>,
}

/// One re-identification: the alarm that started it and when its steps began (absolute, s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct Reidentification {
    pub alarm_s: f64,
    pub step1_start_s: f64,
    pub step2_start_s: Option<f64>,
    pub step3_start_s: Option<f64>,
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

/// The step in charge.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
enum Stage {
    One,
    Two,
    Three,
}

/// An estimate and its variance, as a finished step handed it on.
type Held = (f64, f64);

/// Steps 1 → 2 → 3 of the sequential algorithm.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct SequentialEstimator {
    cfg: EstimatorConfig,
    stage: Stage,
    /// Step 1's filter: while step 1 runs, and after it when drift is expected.
    rs: Option<RsKf>,
    /// Step 2's filter: likewise.
    rc: Option<RcEkf>,
    /// Step 3's filter, from step 3's first start on, for good.
    soc: Option<DualEkf>,
    /// The estimates finished steps handed on (used where their filter no longer runs).
    r_s: Held,
    r_t: Held,
    tau: Held,
    tracker: Option<Tracker>,
    times: StepTimes,
    reidentifications: Vec<Reidentification>,
    /// The alarm to act on at the next sample.
    alarm: Option<f64>,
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
        let g = cfg.initial;
        Ok(Self {
            stage: Stage::One,
            rs: Some(RsKf::new(&cfg)?),
            rc: None,
            soc: None,
            r_s: (g.r_s_ohm, cfg.step1.r_s_std0_ohm.powi(2)),
            r_t: (g.r_t_ohm, cfg.step2.r_t_std0_ohm.powi(2)),
            tau: (g.tau_s, cfg.step2.tau_std0_s.powi(2)),
            cfg,
            tracker: None,
            times: StepTimes::default(),
            reidentifications: Vec::new(),
            alarm: None,
            t_prev: None,
        })
    }

    /// Start times and convergence times of the first pass through the steps.
    pub fn step_times(&self) -> StepTimes {
        self.times
    }

    /// The re-identifications so far.
    pub fn reidentifications(&self) -> &[Reidentification] {
        &self.reidentifications
    }

    pub fn config(&self) -> &EstimatorConfig {
        &self.cfg
    }

    fn tracking(&self) -> bool {
        self.cfg.drift.expected()
    }

    fn step_start(&self) -> f64 {
        let (t, last) = (&self.times, self.reidentifications.last());
        match (self.stage, last) {
            (Stage::One, Some(r)) => Some(r.step1_start_s),
            (Stage::Two, Some(r)) if r.step2_start_s.is_some() => r.step2_start_s,
            (Stage::Three, Some(r)) if r.step3_start_s.is_some() => r.step3_start_s,
            (Stage::One, _) => t.step1_start,
            (Stage::Two, _) => t.step2_start,
            (Stage::Three, _) => t.step3_start,
        }
        .unwrap_or(f64::NAN)
    }

    /// The current `R̂_s`, `R̂_t`, `τ̂` with variances: from the running filters, else as handed on.
    fn current(&self) -> (Held, Held, Held) {
        let r_s = self.rs.map_or(self.r_s, |kf| (kf.r_s(), kf.var_r_s()));
        let (r_t, tau) = self.rc.map_or((self.r_t, self.tau), |ekf| {
            ((ekf.r_t(), ekf.var_r_t()), (ekf.tau(), ekf.var_tau()))
        });
        (r_s, r_t, tau)
    }

    fn fixed_rc(&self) -> FixedRc {
        let (r_s, r_t, tau) = self.current();
        FixedRc {
            r_s: r_s.0,
            r_t: r_t.0,
            tau: tau.0,
        }
    }

    /// Feed `m` to every running filter, each given the estimates of the others first.
    fn feed(&mut self, m: &Measurement) -> Result<(), EstimationError> {
        if let Some(kf) = self.rs.as_mut() {
            kf.update(m)?;
        }
        let r_s = self.current().0.0;
        if let Some(ekf) = self.rc.as_mut() {
            ekf.set_r_s(r_s);
            ekf.update(m)?;
        }
        let rc = self.fixed_rc();
        if let Some(ekf) = self.soc.as_mut() {
            ekf.set_rc(rc);
            ekf.update(m)?;
        }
        Ok(())
    }

    /// Push the step's parameters into its convergence tracker; whether its test passes.
    fn converged(&mut self, t: f64, start: f64) -> bool {
        let (r_s, r_t, tau) = self.current();
        let (test, theta, std, n) = match self.stage {
            Stage::One => (
                self.cfg.sequencer.step1,
                [r_s.0, 0.0],
                [r_s.1.sqrt(), 0.0],
                1,
            ),
            Stage::Two => (
                self.cfg.sequencer.step2,
                [r_t.0, tau.0],
                [r_t.1.sqrt(), tau.1.sqrt()],
                2,
            ),
            Stage::Three => {
                let ekf = self.soc.as_ref().expect("step 3 has its filter");
                (
                    self.cfg.sequencer.step3,
                    [ekf.inv_q(), 0.0],
                    [ekf.var_inv_q().sqrt(), 0.0],
                    1,
                )
            }
        };
        let tracker = self
            .tracker
            .get_or_insert_with(|| Tracker::new(test, start));
        let passed = tracker.push(t, theta, std, n);
        tracker.trim(t);
        passed
    }

    /// Whether the step in charge ends at `t` (it started at `start`; `converged` now or not).
    fn step_ends(&self, t: f64, start: f64, converged: bool) -> bool {
        let elapsed = t - start;
        let by_duration = match (self.cfg.sequencer.switching, self.stage) {
            (_, Stage::Three) => return false,
            (Switching::Durations { step1_s, .. }, Stage::One) => elapsed >= step1_s - 1e-6,
            (Switching::Durations { step2_s, .. }, Stage::Two) => elapsed >= step2_s - 1e-6,
            _ => false,
        };
        let reidentifying = self
            .reidentifications
            .last()
            .is_some_and(|r| r.step3_start_s.is_none());
        match self.cfg.sequencer.switching {
            Switching::Convergence => converged,
            // A re-identification ends each step as soon as it has converged.
            _ if reidentifying => converged || by_duration,
            _ => by_duration,
        }
    }

    /// Whether a periodic re-identification is due after `elapsed` s of step 3.
    fn period_due(&self, elapsed: f64) -> bool {
        let period = self.cfg.sequencer.reidentify_period_s;
        period > 0.0 && elapsed >= period - 1e-6
    }

    /// The next step begins at `m` (its filter primed on it).
    fn advance(&mut self, m: &Measurement) -> Result<(), EstimationError> {
        let (r_s, r_t, tau) = self.current();
        let reid = self
            .reidentifications
            .last_mut()
            .filter(|r| r.step3_start_s.is_none());
        match self.stage {
            Stage::One => {
                self.r_s = r_s;
                if !self.cfg.drift.expected() {
                    self.rs = None;
                }
                let mut ekf = match reid {
                    Some(r) => {
                        r.step2_start_s = Some(m.t);
                        RcEkf::starting_at(&self.cfg, r_s.0, r_t.0, tau.0)?
                    }
                    None => {
                        self.times.step2_start = Some(m.t);
                        RcEkf::new(&self.cfg, r_s.0)?
                    }
                };
                ekf.update(m)?;
                self.rc = Some(ekf);
                self.stage = Stage::Two;
            }
            Stage::Two => {
                (self.r_t, self.tau) = (r_t, tau);
                match reid {
                    Some(r) => r.step3_start_s = Some(m.t),
                    None => self.times.step3_start = Some(m.t),
                }
                if self.tracking() {
                    self.widen_for_drift();
                } else {
                    self.rc = None;
                }
                let rc = self.fixed_rc();
                match self.soc.as_mut() {
                    Some(ekf) => {
                        ekf.set_rc(rc);
                        ekf.reopen_capacity();
                    }
                    None => {
                        let mut ekf = DualEkf::new(&self.cfg, rc)?;
                        ekf.update(m)?;
                        self.soc = Some(ekf);
                    }
                }
                self.stage = Stage::Three;
            }
            Stage::Three => unreachable!("step 3 ends only by re-identification"),
        }
        self.tracker = None;
        Ok(())
    }

    /// The random walks of the filters that track on in step 3, sized from the expected drift at
    /// the estimates' current values.
    fn widen_for_drift(&mut self) {
        let d = self.cfg.drift;
        let (r_s, r_t, _) = self.current();
        if let Some(kf) = self.rs.as_mut() {
            kf.widen_r_s_random_walk(d.random_walk(r_s.0, d.r_growth_per_hour));
        }
        if let Some(ekf) = self.rc.as_mut() {
            ekf.widen_random_walks(d.random_walk(r_t.0, d.r_growth_per_hour), 0.0);
        }
        let inv_q = self
            .soc
            .map_or(self.cfg.initial.inv_q_per_ah, |e| e.inv_q());
        let rw = d.random_walk(inv_q, d.q_fade_per_hour);
        self.cfg.step3.inv_q_rw_per_ah = self.cfg.step3.inv_q_rw_per_ah.max(rw);
        if let Some(ekf) = self.soc.as_mut() {
            ekf.widen_inv_q_random_walk(rw);
        }
    }

    /// Back to step 1 from the current estimates (the alarm came at `alarm_s`); step 3's filter
    /// runs on. The new step-1 filter is primed on `m`.
    fn reidentify(&mut self, alarm_s: f64, m: &Measurement) -> Result<(), EstimationError> {
        let (r_s, r_t, tau) = self.current();
        (self.r_s, self.r_t, self.tau) = (r_s, r_t, tau);
        let mut kf = RsKf::starting_at(&self.cfg, r_s.0)?;
        kf.update(m)?;
        self.rs = Some(kf);
        self.rc = None;
        self.stage = Stage::One;
        self.tracker = None;
        self.reidentifications.push(Reidentification {
            alarm_s,
            step1_start_s: m.t,
            step2_start_s: None,
            step3_start_s: None,
        });
        Ok(())
    }

    /// One sample, on a copy: `update` commits it only if it succeeds.
    fn step(&mut self, m: &Measurement) -> Result<(), EstimationError> {
        let first = self.t_prev.is_none();
        if first {
            self.times.step1_start = Some(m.t);
        }
        if let Some(alarm_s) = self.alarm.take() {
            // The filters of finished steps are replaced: feed only step 3's.
            if let Some(ekf) = self.soc.as_mut() {
                ekf.update(m)?;
            }
            self.reidentify(alarm_s, m)?;
            self.t_prev = Some(m.t);
            return Ok(());
        }
        self.feed(m)?;
        let start = if first { m.t } else { self.step_start() };
        let converged = self.converged(m.t, start);
        let first_pass = self.reidentifications.is_empty();
        let slot = match self.stage {
            Stage::One => &mut self.times.step1_converged,
            Stage::Two => &mut self.times.step2_converged,
            Stage::Three => &mut self.times.step3_converged,
        };
        if converged && first_pass && slot.is_none() {
            *slot = Some(m.t);
        }
        if self.step_ends(m.t, start, converged) {
            self.advance(m)?;
        } else if self.stage == Stage::Three && self.period_due(m.t - start) {
            self.alarm = Some(m.t);
        }
        self.t_prev = Some(m.t);
        Ok(())
    }
}

impl Estimator for SequentialEstimator {
    fn update(&mut self, m: &Measurement) -> Result<(), EstimationError> {
        checked_dt(m, self.t_prev)?;
        let mut next = self.clone();
        next.step(m)?;
        *self = next;
        Ok(())
    }

    fn on_alarm(&mut self, t: f64) {
        if self.stage == Stage::Three && self.cfg.sequencer.reidentify {
            self.alarm = Some(t);
        }
    }

    fn estimates(&self) -> Estimates {
        let c = &self.cfg;
        let g = &c.initial;
        let ((r_s, var_r_s), (r_t, var_r_t), (tau, var_tau)) = self.current();
        let mut e = Estimates {
            t: self.t_prev.unwrap_or(f64::NAN),
            step: match self.stage {
                Stage::One => EstimatorStep::Step1Resistance,
                Stage::Two => EstimatorStep::Step2RcPair,
                Stage::Three => EstimatorStep::Step3SocCapacity,
            },
            r_s_hat: r_s,
            r_t_hat: r_t,
            tau_hat: tau,
            soc_hat: g.soc,
            q_hat_ah: 1.0 / g.inv_q_per_ah,
            v_c_hat: g.v_c_v,
            var_r_s,
            var_r_t,
            var_tau,
            var_soc: c.step3.soc_std0.powi(2),
            var_q_ah: c.step3.inv_q_std0_per_ah.powi(2) * (1.0 / g.inv_q_per_ah).powi(4),
            var_v_c: c.step3.v_c_std0_v.powi(2),
            voltage_error_v: 0.0,
            voltage_error_var_v2: f64::NAN,
            excited: false,
        };
        if let Some(ekf) = &self.soc {
            e.soc_hat = ekf.soc();
            e.var_soc = ekf.var_soc();
            e.q_hat_ah = 1.0 / ekf.inv_q();
            e.var_q_ah = ekf.var_inv_q() / ekf.inv_q().powi(4);
            e.v_c_hat = ekf.v_c();
            e.var_v_c = ekf.var_v_c();
        }
        // The innovations of the filter in charge.
        let (error, var, excited) = match self.stage {
            Stage::One => self
                .rs
                .map(|kf| (kf.innovation(), kf.innovation_var(), kf.excited())),
            Stage::Two => self
                .rc
                .map(|ekf| (ekf.innovation(), ekf.innovation_var(), ekf.excited())),
            Stage::Three => self
                .soc
                .map(|ekf| (ekf.innovation(), ekf.innovation_var(), ekf.excited())),
        }
        .unwrap_or((0.0, f64::NAN, false));
        (e.voltage_error_v, e.voltage_error_var_v2, e.excited) = (error, var, excited);
        e
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimation::Monitor;
    use crate::estimation::cell_model::{CellModel, CellParams};
    use crate::estimation::ocv::OcvModel;

    /// A cell of the estimators' own model under a square-wave current with two tones on top,
    /// sampled at 1 s with 1 mV noise; `r_s_at(t)` its ohmic resistance. The sequential estimator
    /// (steps of 1000 s) runs under the monitor; returns it and the monitor.
    fn run(seed: u64, t_end: f64, r_s_at: impl Fn(f64) -> f64) -> (SequentialEstimator, Monitor) {
        run_with(EstimatorConfig::default(), seed, t_end, r_s_at)
    }

    fn run_with(
        mut cfg: EstimatorConfig,
        seed: u64,
        t_end: f64,
        r_s_at: impl Fn(f64) -> f64,
    ) -> (SequentialEstimator, Monitor) {
        let model = CellModel {
            ocv: OcvModel::default(),
            eta: 0.98,
        };
        cfg.sequencer.switching = Switching::Durations {
            step1_s: 1000.0,
            step2_s: 1000.0,
        };
        let mut est = SequentialEstimator::new(cfg.clone()).unwrap();
        let mut monitor = Monitor::new(cfg.monitor);
        let mut rng = hess_plant::physics::NoiseRng::new(seed);
        let (mut z, mut v_c, mut u) = (0.9, 0.0, 0.0);
        let tone = |f: f64, t: f64| (std::f64::consts::TAU * f * t).sin();
        for k in 0..t_end as usize {
            let t = k as f64;
            let truth = CellParams {
                r_s: r_s_at(t),
                r_t: 0.02,
                tau: 20.0,
                inv_q: 1.0 / 2.4,
            };
            if k > 0 {
                let s = model.step(z, v_c, u, 1.0, &truth);
                (z, v_c) = (s.z, s.v_c);
            }
            u = 0.5 + if (k / 100) % 2 == 0 { 1.0 } else { -1.0 } + tone(0.05, t) + tone(0.2, t);
            let v = model.voltage(z, v_c, u, truth.r_s).0 + 1e-3 * rng.standard_normal();
            let m = Measurement {
                t,
                i_cell: u,
                v_cell: v,
            };
            monitor.update(&mut est, &m).unwrap();
        }
        (est, monitor)
    }

    #[test]
    fn a_steady_cell_raises_no_flag() {
        let seed = crate::test_seed::test_seed("a_steady_cell_raises_no_flag", 0x57ea);
        let (est, monitor) = run(seed, 6000.0, |_| 0.1);
        assert!(monitor.trust().episodes.is_empty(), "{:?}", monitor.trust());
        assert!(est.reidentifications().is_empty());
        assert!((est.estimates().r_s_hat - 0.1).abs() < 1e-3);
    }

    /// With a period, step 3 is left for a re-identification every `reidentify_period_s`, and
    /// comes back (a steady cell: no flag on the way).
    #[test]
    fn a_period_reidentifies_without_an_alarm() {
        let seed = crate::test_seed::test_seed("a_period_reidentifies_without_an_alarm", 0x9e51);
        let mut cfg = EstimatorConfig::default();
        cfg.sequencer.reidentify_period_s = 1500.0;
        let (est, monitor) = run_with(cfg, seed, 6000.0, |_| 0.1);
        let re = est.reidentifications();
        println!("{re:?}");
        // Step 3 from 2000 s: periods end at 3500 s, then 1500 s after each return.
        assert!(
            !re.is_empty() && (re[0].alarm_s - 3500.0).abs() < 1.5,
            "{re:?}"
        );
        assert!(re[0].step3_start_s.is_some(), "{re:?}");
        assert!(monitor.trust().episodes.is_empty(), "{:?}", monitor.trust());
    }

    /// `R_s` steps up by 20 % at 4000 s, in step 3 (the estimate frozen since 1000 s): flagged
    /// within 60 s (one window), re-identified, the estimate then within 1 % of the new value.
    #[test]
    fn a_step_in_r_s_is_flagged_and_reidentified() {
        let seed = crate::test_seed::test_seed("a_step_in_r_s_is_flagged_and_reidentified", 0x57e9);
        let (est, monitor) = run(seed, 7000.0, |t| if t < 4000.0 { 0.1 } else { 0.12 });
        let trust = monitor.trust();
        println!("{trust:?}\n{:?}", est.reidentifications());
        let first = trust.first_flag_s().expect("flagged");
        assert!((4000.0..=4060.0).contains(&first), "flagged at {first} s");
        let re = est.reidentifications();
        assert!(!re.is_empty() && re[0].alarm_s == first, "{re:?}");
        assert!(re[0].step3_start_s.is_some(), "back in step 3: {re:?}");
        let r_s = est.estimates().r_s_hat;
        assert!((r_s / 0.12 - 1.0).abs() < 0.01, "R_s {r_s}");
    }
}
