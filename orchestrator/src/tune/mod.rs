//! `hess tune`: the same tuning procedure for each estimator, so that a comparison gives the
//! method we beat the effort we give our own.
//!
//! **Data.** The arm of the estimator (`baseline`: MPC− with the multi-scale EKF; `sic`: the SIC
//! sequence with the sequential estimator) is run closed loop over the plant FMU on a *tuning*
//! scenario: another built-in cycle than the evaluation's and other noise seeds. Its measurements
//! `(t, i_cell, v_cell)` and the plant's truth are recorded once; every candidate tuning is then
//! replayed on them. For the multi-scale EKF the replay is exact (MPC− does not see its
//! estimates). For the sequential estimator it is exact up to the R̂_s fed back to MPC+, which
//! changes the currents by a fraction of a percent; the switch times are the configured durations.
//!
//! **Objective** (smaller is better): the sum over the parameters of the RMS error relative to
//! the truth, each over its window, averaged over the tuning seeds:
//! `J = Σ_θ RMS(clip((θ̂ − θ)/θ, ±1))` for θ ∈ {R_s, R_t, τ, Q, SoC} (the clip keeps an estimate
//! sitting at a bound from outweighing every other term). The windows are the report's for every
//! estimator and recording: step 1 of the recorded run for R_s, step 2 for R_t and τ, step 3 for
//! SoC and Q. A replay that fails numerically scores +∞.
//!
//! **Search.** Nelder–Mead on the base-10 logarithms of the knobs (every knob is a positive
//! scale: initial standard deviations, random-walk intensities, the trust region), from the
//! configured values (`[estimator]`: a tuned section already in the file is ignored and written
//! anew), initial simplex ±0.5 decade, standard coefficients (1, 2, 0.5, 0.5). It is
//! deterministic: the same data and budget give the same result bit for bit. The **budget** is a
//! number of objective evaluations, the same for both estimators by default.

use std::fmt::Write as _;

use serde::Serialize;

use crate::estimation::replay::{Span, StepWindows};
use crate::estimation::{EstimationError, EstimatorConfig, Method, Trace, replay};
use crate::runner::config::RunConfig;
use crate::runner::experiment::arm_specs;
use crate::runner::run_arm;

mod nelder_mead;
pub use nelder_mead::{Minimum, nelder_mead};

/// Whose data an estimator is tuned (and evaluated) on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Recording {
    /// Arm `baseline`: MPC−, no injection.
    Baseline,
    /// Arm `sic`: MPC+ 0.5 Hz → MPC+ 0.05 Hz → MPC−, the injected current.
    Sic,
}

impl Recording {
    pub const ALL: [Recording; 2] = [Recording::Baseline, Recording::Sic];

    /// The arm whose run is recorded.
    pub fn arm(self) -> &'static str {
        match self {
            Recording::Baseline => "baseline",
            Recording::Sic => "sic",
        }
    }
}

/// What is tuned: an estimator on one recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub struct Target {
    pub method: Method,
    pub recording: Recording,
}

impl Target {
    /// The multi-scale EKF on MPC− data: the closed-loop arm `baseline-tuned`.
    pub const MULTI_SCALE: Target = Target {
        method: Method::MultiScale,
        recording: Recording::Baseline,
    };
    /// The sequential estimator on the SIC data: the closed-loop SIC arms.
    pub const SEQUENTIAL: Target = Target {
        method: Method::Sequential,
        recording: Recording::Sic,
    };

    /// The six of the identification study.
    pub fn all() -> Vec<Target> {
        Recording::ALL
            .into_iter()
            .flat_map(|recording| {
                Method::ALL
                    .into_iter()
                    .map(move |method| Target { method, recording })
            })
            .collect()
    }

    pub fn arm(self) -> &'static str {
        self.recording.arm()
    }

    /// The configuration section the tuned values go to: `[baseline_tuned]` and
    /// `[sequential_tuned]` for the closed-loop arms, `[tuned.<method>_on_<recording>]` for the
    /// rest of the study.
    pub fn section(self) -> String {
        match self {
            Target::MULTI_SCALE => "baseline_tuned".into(),
            Target::SEQUENTIAL => "sequential_tuned".into(),
            t => format!("tuned.{}", t.study_key()),
        }
    }

    /// `<method>_on_<recording>` (`joint_on_sic`).
    pub fn study_key(self) -> String {
        format!(
            "{}_on_{}",
            self.method.key().replace('-', ""),
            self.recording.arm()
        )
    }
}

impl std::fmt::Display for Target {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} on `{}`", self.method.key(), self.arm())
    }
}

/// A tuning knob: a positive configuration value, by its key in the `[estimator]` table.
#[derive(Clone, Copy)]
pub struct Knob {
    pub key: &'static str,
    get: fn(&EstimatorConfig) -> f64,
    set: fn(&mut EstimatorConfig, f64),
}

macro_rules! knob {
    ($key:literal, $($field:ident).+) => {
        Knob {
            key: $key,
            get: |c| c.$($field).+,
            set: |c, v| c.$($field).+ = v,
        }
    };
}

/// The knobs of each estimator: its initial uncertainties and random-walk intensities (and the
/// multi-scale EKF's trust region), every one that shapes how fast and how noisily it converges.
pub fn knobs(method: Method) -> Vec<Knob> {
    match method {
        Method::MultiScale => vec![
            knob!("step1.r_s_std0_ohm", step1.r_s_std0_ohm),
            knob!("step2.r_t_std0_ohm", step2.r_t_std0_ohm),
            knob!("step2.tau_std0_s", step2.tau_std0_s),
            knob!("step3.inv_q_std0_per_ah", step3.inv_q_std0_per_ah),
            knob!("step3.soc_std0", step3.soc_std0),
            knob!("step1.r_s_rw_ohm", step1.r_s_rw_ohm),
            knob!("step2.r_t_rw_ohm", step2.r_t_rw_ohm),
            knob!("step2.tau_rw_s", step2.tau_rw_s),
            knob!("step3.inv_q_rw_per_ah", step3.inv_q_rw_per_ah),
            knob!("step3.soc_rw", step3.soc_rw),
            knob!("step3.v_c_rw_v", step3.v_c_rw_v),
            knob!("step3.inv_q_max_soc_std", step3.inv_q_max_soc_std),
            knob!("multiscale.max_rel_step", multiscale.max_rel_step),
        ],
        Method::Sequential => vec![
            knob!("step1.r_s_std0_ohm", step1.r_s_std0_ohm),
            knob!("step1.r_s_rw_ohm", step1.r_s_rw_ohm),
            knob!("step1.rc_std0_ohm", step1.rc_std0_ohm),
            knob!("step2.r_t_std0_ohm", step2.r_t_std0_ohm),
            knob!("step2.tau_std0_s", step2.tau_std0_s),
            knob!("step2.v_c_rw_v", step2.v_c_rw_v),
            knob!("step2.r_t_rw_ohm", step2.r_t_rw_ohm),
            knob!("step2.tau_rw_s", step2.tau_rw_s),
            knob!("step3.inv_q_std0_per_ah", step3.inv_q_std0_per_ah),
            knob!("step3.soc_std0", step3.soc_std0),
            knob!("step3.soc_rw", step3.soc_rw),
            knob!("step3.v_c_rw_v", step3.v_c_rw_v),
            knob!("step3.inv_q_max_soc_std", step3.inv_q_max_soc_std),
        ],
        // As many knobs as the others: the measurement variance and each state's initial
        // uncertainty and random walk.
        Method::Joint => vec![
            knob!("joint.r_scale", joint.r_scale),
            knob!("joint.soc_std0", joint.soc_std0),
            knob!("joint.r_s_std0_ohm", joint.r_s_std0_ohm),
            knob!("joint.r_t_std0_ohm", joint.r_t_std0_ohm),
            knob!("joint.tau_std0_s", joint.tau_std0_s),
            knob!("joint.inv_q_std0_per_ah", joint.inv_q_std0_per_ah),
            knob!("joint.v_c_std0_v", joint.v_c_std0_v),
            knob!("joint.soc_rw", joint.soc_rw),
            knob!("joint.v_c_rw_v", joint.v_c_rw_v),
            knob!("joint.r_s_rw_ohm", joint.r_s_rw_ohm),
            knob!("joint.r_t_rw_ohm", joint.r_t_rw_ohm),
            knob!("joint.tau_rw_s", joint.tau_rw_s),
            knob!("joint.inv_q_rw_per_ah", joint.inv_q_rw_per_ah),
        ],
    }
}

/// The objective's terms on one configuration, averaged over the traces.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct Score {
    /// RMS relative errors over each parameter's window.
    pub r_s: f64,
    pub r_t: f64,
    pub tau: f64,
    pub q: f64,
    pub soc: f64,
}

impl Score {
    pub fn total(&self) -> f64 {
        self.r_s + self.r_t + self.tau + self.q + self.soc
    }

    const INFINITE: Score = Score {
        r_s: f64::INFINITY,
        r_t: f64::INFINITY,
        tau: f64::INFINITY,
        q: f64::INFINITY,
        soc: f64::INFINITY,
    };
}

/// Running sum of squared relative errors.
#[derive(Default, Clone, Copy)]
struct Rms {
    sum: f64,
    n: usize,
}

impl Rms {
    fn push(&mut self, est: f64, truth: f64) {
        // Clipped at ±100 %: an estimate at a bound (1/Q at its floor is 8x the capacity) would
        // otherwise outweigh every other term and the search would trade them all for it.
        self.sum += ((est - truth) / truth).clamp(-1.0, 1.0).powi(2);
        self.n += 1;
    }
    fn value(&self) -> f64 {
        if self.n == 0 {
            f64::INFINITY
        } else {
            (self.sum / self.n as f64).sqrt()
        }
    }
}

fn replay_one(
    method: Method,
    cfg: &EstimatorConfig,
    trace: &Trace,
) -> Result<Score, EstimationError> {
    let est = replay(method, cfg, trace)?;
    let w = StepWindows::of_trace(trace).ok_or(EstimationError::Config {
        name: "sequencer.switching",
        value: f64::NAN,
        rule: "fixed durations in a tuning trace",
    })?;
    let mut rms = [Rms::default(); 5];
    for (e, s) in est.iter().zip(&trace.samples) {
        let t = s.m.t;
        let mut push = |k: usize, w: Span, x: f64, truth: f64| {
            if w.contains(t) {
                rms[k].push(x, truth);
            }
        };
        push(0, w.rs, e.r_s_hat, s.r_s);
        push(1, w.rc, e.r_t_hat, s.r_t);
        push(2, w.rc, e.tau_hat, s.tau);
        push(3, w.soc, e.q_hat_ah, s.q_ah);
        push(4, w.soc, e.soc_hat, s.soc);
    }
    let [r_s, r_t, tau, q, soc] = rms.map(|r| r.value());
    Ok(Score {
        r_s,
        r_t,
        tau,
        q,
        soc,
    })
}

/// The objective's terms for `cfg`, averaged over `traces`; +∞ if any replay fails.
pub fn score(target: Target, cfg: &EstimatorConfig, traces: &[Trace]) -> Score {
    let mut sum = Score::default();
    for trace in traces {
        let Ok(s) = replay_one(target.method, cfg, trace) else {
            return Score::INFINITE;
        };
        sum.r_s += s.r_s;
        sum.r_t += s.r_t;
        sum.tau += s.tau;
        sum.q += s.q;
        sum.soc += s.soc;
    }
    let n = traces.len() as f64;
    Score {
        r_s: sum.r_s / n,
        r_t: sum.r_t / n,
        tau: sum.tau / n,
        q: sum.q / n,
        soc: sum.soc / n,
    }
}

/// Record the arm of `recording` on `cfg` (the tuning scenario) for each seed.
pub fn record(cfg: &RunConfig, recording: Recording, seeds: &[i32]) -> Result<Vec<Trace>, String> {
    let mut traces = Vec::new();
    for &seed in seeds {
        let mut c = cfg.clone();
        c.plant.seed = seed;
        let (_, specs) = arm_specs(&c)?;
        let spec = specs
            .iter()
            .find(|s| s.name == recording.arm())
            .ok_or_else(|| format!("no arm `{}`", recording.arm()))?;
        let r = run_arm(spec, |_| {});
        if let Some(e) = &r.error {
            return Err(format!(
                "tuning run of arm `{}` (seed {seed}) stopped: {e}",
                spec.name
            ));
        }
        traces.push(r.trace(seed, spec.estimator_config.sequencer.switching));
    }
    Ok(traces)
}

/// What a tuning found.
#[derive(Debug, Clone, Serialize)]
pub struct Tuned {
    pub target: Target,
    pub budget: usize,
    pub evaluations: usize,
    pub seeds: Vec<i32>,
    pub before: Score,
    pub after: Score,
    /// `(key, configured value, tuned value)`.
    pub values: Vec<(String, f64, f64)>,
    #[serde(skip)]
    pub config: EstimatorConfig,
}

/// Tune `target`'s knobs on `traces`, starting from `start`, with `budget` objective evaluations.
pub fn tune(target: Target, start: &EstimatorConfig, traces: &[Trace], budget: usize) -> Tuned {
    let ks = knobs(target.method);
    let apply = |x: &[f64]| {
        let mut c = start.clone();
        for (k, v) in ks.iter().zip(x) {
            (k.set)(&mut c, 10f64.powf(*v));
        }
        c
    };
    let x0: Vec<f64> = ks.iter().map(|k| (k.get)(start).log10()).collect();
    let f = |x: &[f64]| {
        let c = apply(x);
        if c.validate().is_err() {
            return f64::INFINITY;
        }
        score(target, &c, traces).total()
    };
    let min = nelder_mead(f, &x0, 0.5, budget);
    // Written with 4 significant digits; the scores are those of the written values.
    let mut config = start.clone();
    for (k, v) in ks.iter().zip(&min.x) {
        (k.set)(&mut config, round_sig(10f64.powf(*v), 4));
    }
    Tuned {
        target,
        budget,
        evaluations: min.evaluations,
        seeds: {
            let mut s: Vec<i32> = traces.iter().map(|t| t.seed).collect();
            s.sort();
            s.dedup();
            s
        },
        before: score(target, start, traces),
        after: score(target, &config, traces),
        values: ks
            .iter()
            .map(|k| (k.key.to_string(), (k.get)(start), (k.get)(&config)))
            .collect(),
        config,
    }
}

fn round_sig(x: f64, digits: i32) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let scale = 10f64.powi(digits - 1 - x.abs().log10().floor() as i32);
    (x * scale).round() / scale
}

/// The tuned values as a TOML section over `[estimator]` ([`Target::section`]), with the
/// procedure and the scores as comments.
pub fn to_toml(t: &Tuned, tuning_cycle: &str) -> String {
    let mut s = String::new();
    let pct = |x: f64| 100.0 * x;
    let _ = writeln!(
        s,
        "# `hess tune --estimator {} --recording {}`: Nelder-Mead on log10 of {} knobs, {} of {} \
         evaluations,\n\
         # on the `{}` arm replayed over cycles {tuning_cycle} x seeds {:?}.\n\
         # Objective: sum of RMS relative errors (R_s, R_t, tau, Q, SoC) over their windows,\n\
         # {:.2} % before, {:.2} % after (R_s {:.2} -> {:.2}, R_t {:.2} -> {:.2}, tau {:.2} -> {:.2},\n\
         # Q {:.2} -> {:.2}, SoC {:.2} -> {:.2} %).",
        t.target.method.key(),
        t.target.arm(),
        t.values.len(),
        t.evaluations,
        t.budget,
        t.target.arm(),
        t.seeds,
        pct(t.before.total()),
        pct(t.after.total()),
        pct(t.before.r_s),
        pct(t.after.r_s),
        pct(t.before.r_t),
        pct(t.after.r_t),
        pct(t.before.tau),
        pct(t.after.tau),
        pct(t.before.q),
        pct(t.after.q),
        pct(t.before.soc),
        pct(t.after.soc),
    );
    let section = t.target.section();
    let mut tables: Vec<&str> = t
        .values
        .iter()
        .map(|(k, ..)| k.split_once('.').expect("knob keys are table.field").0)
        .collect();
    tables.sort();
    tables.dedup();
    for table in tables {
        let _ = writeln!(s, "\n[{section}.{table}]");
        for (key, before, after) in &t.values {
            if let Some(field) = key.strip_prefix(table).and_then(|k| k.strip_prefix('.')) {
                let _ = writeln!(s, "{field} = {after:e}   # configured: {before:e}");
            }
        }
    }
    s
}
