//! Any estimator on any recording: the interchangeable estimators ([`Method`]), a recorded cell
//! log with its truth ([`Trace`]), the windows it is scored over ([`StepWindows`]) and the replay
//! itself. `hess tune`, `hess identify` and the identification study of `hess reproduce` all drive
//! this one interface; only the closed loop feeds an estimate back (R̂_s into MPC+).

use serde::Serialize;

use super::{
    Estimates, EstimationError, Estimator, EstimatorConfig, JointEkf, Measurement, Monitor,
    MultiScaleEkf, SequentialEstimator, Switching, Trust,
};

/// Which estimator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// The paper's sequential algorithm (high-pass filters, then EKFs step by step).
    Sequential,
    /// The paper's baseline: multi-scale EKF.
    MultiScale,
    /// One EKF over states and parameters (the textbook joint filter).
    Joint,
}

impl Method {
    pub const ALL: [Method; 3] = [Method::Sequential, Method::MultiScale, Method::Joint];

    /// The name on the command line and in the configuration (`sequential`, `multi-scale`,
    /// `joint`).
    pub fn key(self) -> &'static str {
        match self {
            Method::Sequential => "sequential",
            Method::MultiScale => "multi-scale",
            Method::Joint => "joint",
        }
    }

    pub fn from_key(key: &str) -> Option<Method> {
        Method::ALL.into_iter().find(|m| m.key() == key)
    }

    /// The estimator, built on `cfg`.
    pub fn build(self, cfg: &EstimatorConfig) -> Result<Box<dyn Estimator>, EstimationError> {
        Ok(match self {
            Method::Sequential => Box::new(SequentialEstimator::new(cfg.clone())?),
            Method::MultiScale => Box::new(MultiScaleEkf::new(cfg)?),
            Method::Joint => Box::new(JointEkf::new(cfg)?),
        })
    }
}

/// One recorded sample: what the estimator sees and, where known, the truth behind it (NaN
/// where not: a cycler log has no truth).
#[derive(Debug, Clone, Copy)]
pub struct TraceSample {
    pub m: Measurement,
    /// `R_s` (Ω), `R_t` (Ω), `τ` (s), `Q` (Ah), SoC (fraction).
    pub r_s: f64,
    pub r_t: f64,
    pub tau: f64,
    pub q_ah: f64,
    pub soc: f64,
}

/// A recorded run.
#[derive(Debug, Clone)]
pub struct Trace {
    /// The plant's noise seed (0 for a log from elsewhere).
    pub seed: i32,
    /// The step durations of the recorded run, which a sequential replay keeps.
    pub switching: Switching,
    pub samples: Vec<TraceSample>,
}

/// Replay `method` on `cfg` over `trace` (the sequential estimator switching as the trace did);
/// the estimates after each sample.
pub fn replay(
    method: Method,
    cfg: &EstimatorConfig,
    trace: &Trace,
) -> Result<Vec<Estimates>, EstimationError> {
    replay_monitored(method, cfg, trace).map(|(est, _)| est)
}

/// [`replay`] under the consistency monitor: the estimates and what the monitor saw. A replay
/// never re-identifies (`sequencer.reidentify` off: the recording has no injection to offer).
pub fn replay_monitored(
    method: Method,
    cfg: &EstimatorConfig,
    trace: &Trace,
) -> Result<(Vec<Estimates>, Trust), EstimationError> {
    let mut cfg = cfg.clone();
    cfg.sequencer.switching = trace.switching;
    cfg.sequencer.reidentify = false;
    cfg.sequencer.reidentify_period_s = 0.0;
    let mut est = method.build(&cfg)?;
    let mut monitor = Monitor::new(cfg.monitor);
    let estimates = trace
        .samples
        .iter()
        .map(|s| monitor.update(est.as_mut(), &s.m))
        .collect::<Result<Vec<_>, _>>()?;
    Ok((estimates, monitor.trust().clone()))
}

/// A time window `[from_s, to_s)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Span {
    pub from_s: f64,
    pub to_s: f64,
}

impl Span {
    pub fn contains(&self, t: f64) -> bool {
        t >= self.from_s && t < self.to_s
    }
}

/// The windows each parameter is scored over: the SIC sequence's steps (step 1 for `R_s`, step 2
/// for `R_t` and `τ`, step 3 for SoC and `Q`), for every estimator and recording alike.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StepWindows {
    pub rs: Span,
    pub rc: Span,
    pub soc: Span,
}

impl StepWindows {
    /// From the step start times and the run's start and end.
    pub fn new(start_s: f64, step2_start_s: f64, step3_start_s: f64, end_s: f64) -> Self {
        Self {
            rs: Span {
                from_s: start_s,
                to_s: step2_start_s,
            },
            rc: Span {
                from_s: step2_start_s,
                to_s: step3_start_s,
            },
            soc: Span {
                from_s: step3_start_s,
                to_s: end_s,
            },
        }
    }

    /// From a trace's fixed step durations (`None` for switching on convergence, whose windows
    /// only a run knows).
    pub fn of_trace(trace: &Trace) -> Option<Self> {
        let end = trace.samples.last()?.m.t + 1e-9;
        let t0 = trace.samples.first()?.m.t;
        match trace.switching {
            Switching::Durations { step1_s, step2_s } => {
                Some(Self::new(t0, t0 + step1_s, t0 + step1_s + step2_s, end))
            }
            _ => None,
        }
    }
}

/// Errors of one replay against the truth, over its windows (NaN where a window has no sample
/// or the trace no truth).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct ReplayErrors {
    pub rs_rms_mohm: f64,
    pub rs_final_error_mohm: f64,
    pub rt_rms_mohm: f64,
    pub rt_final_error_percent: f64,
    pub tau_rms_s: f64,
    pub tau_final_error_percent: f64,
    pub soc_rms_percent: f64,
    pub soc_final_error_percent: f64,
    pub q_final_error_ah: f64,
    /// The final estimates (end of each one's window), for spreads across seeds.
    pub rs_final_ohm: f64,
    pub rt_final_ohm: f64,
    pub tau_final_s: f64,
    pub q_final_ah: f64,
    pub soc_final_error: f64,
    /// The consistency monitor had an episode open at the end (set by the caller from
    /// [`replay_monitored`]; `errors` leaves it `false`).
    pub flagged_at_end: bool,
}

/// RMS and last error of `f = (estimate, truth)` over the samples in `w`.
fn over(
    trace: &Trace,
    est: &[Estimates],
    w: Span,
    f: impl Fn(&Estimates, &TraceSample) -> (f64, f64),
) -> (f64, f64, (f64, f64)) {
    let (mut sum, mut n, mut last) = (0.0, 0usize, (f64::NAN, f64::NAN));
    for (e, s) in est.iter().zip(&trace.samples) {
        if !w.contains(s.m.t) {
            continue;
        }
        let (x, truth) = f(e, s);
        if x.is_finite() && truth.is_finite() {
            sum += (x - truth).powi(2);
            n += 1;
            last = (x, truth);
        }
    }
    let rms = if n == 0 {
        f64::NAN
    } else {
        (sum / n as f64).sqrt()
    };
    (rms, last.0 - last.1, last)
}

/// Score `est` (from [`replay`] on `trace`) over `w`.
pub fn errors(trace: &Trace, est: &[Estimates], w: &StepWindows) -> ReplayErrors {
    let (rs_rms, rs_fin, rs_last) = over(trace, est, w.rs, |e, s| (e.r_s_hat, s.r_s));
    let (rt_rms, _, rt_last) = over(trace, est, w.rc, |e, s| (e.r_t_hat, s.r_t));
    let (tau_rms, _, tau_last) = over(trace, est, w.rc, |e, s| (e.tau_hat, s.tau));
    let (soc_rms, soc_fin, _) = over(trace, est, w.soc, |e, s| (e.soc_hat, s.soc));
    let (_, q_fin, q_last) = over(trace, est, w.soc, |e, s| (e.q_hat_ah, s.q_ah));
    let rel = |(x, truth): (f64, f64)| 100.0 * (x - truth) / truth;
    ReplayErrors {
        rs_rms_mohm: 1e3 * rs_rms,
        rs_final_error_mohm: 1e3 * rs_fin,
        rt_rms_mohm: 1e3 * rt_rms,
        rt_final_error_percent: rel(rt_last),
        tau_rms_s: tau_rms,
        tau_final_error_percent: rel(tau_last),
        soc_rms_percent: 100.0 * soc_rms,
        soc_final_error_percent: 100.0 * soc_fin,
        q_final_error_ah: q_fin,
        rs_final_ohm: rs_last.0,
        rt_final_ohm: rt_last.0,
        tau_final_s: tau_last.0,
        q_final_ah: q_last.0,
        soc_final_error: soc_fin,
        flagged_at_end: false,
    }
}
