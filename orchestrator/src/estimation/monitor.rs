//! Consistency monitoring of any estimator: is the model the filter runs still the cell's?
//!
//! Two tests, on nothing but what every estimator reports ([`Estimates`]):
//! - **consistency**: the normalised innovation squared `e² / S` (the voltage prediction error
//!   over the variance the filter predicted for it) summed over a sliding window is `χ²(n)` for
//!   `n` samples while the filter's model holds. The window fails when its sum exceeds the `χ²(n)`
//!   quantile `nis_z` standard deviates up (Wilson–Hilferty): a cell whose `R_s` grew under a
//!   filter that froze it, a fading capacity read as a SoC error. A filter is not tested for
//!   `settle_s` after it starts (its guesses' transient), and the window restarts whenever the
//!   filter in charge changes (the innovations' domain changes with it).
//! - **plausibility**: each parameter estimate inside a physical range for the cell
//!   ([`PlausibleRanges`]); the filters' own clamps ([`super::ParameterBounds`]) are far wider.
//!
//! Each failure opens an [`Episode`] naming the estimates it concerns, from when, and why; it
//! closes when the test passes again (a whole window in the same filter, or the estimate back in
//! range). [`Trust`] is the record: an estimate with an open episode at the end is not a result
//! without its flag. The SIC supervisor reacts to a raised inconsistency by re-identifying
//! (`Estimator::on_alarm`, see [`super::sequencer`]); the other estimators only carry the flag.

use std::collections::VecDeque;

use serde::{Deserialize, Serialize};

use super::{Estimates, EstimationError, Estimator, EstimatorStep, Measurement};

/// The monitor's settings (`[estimator.monitor]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MonitorConfig {
    /// Length of the sliding window of the innovation test (s).
    pub window_s: f64,
    /// The window fails above the `χ²(n)` quantile this many standard deviates up (6 ≈ a false
    /// alarm probability of 1e-9 per window of white innovations; the sequential steps'
    /// innovations are not white — step 2's are high-passed at 0.008 Hz — which is why it is set
    /// this high: over 10 seeds of the paper preset without drift the largest window mean was
    /// 1.3 in step 1, 1.5 in step 3 and 2.0 in step 2 after its settling, against a limit of 2.5
    /// for a 60-sample window).
    pub nis_z: f64,
    /// A filter is not tested for this long after it starts (s): its estimates are converging
    /// from their guesses, and its innovations exceed what it predicts (step 2's window mean is
    /// 5–27 over its first 300 s on the paper's cell). The default covers step 2, the slowest.
    pub settle_s: f64,
    pub plausible: PlausibleRanges,
}

impl Default for MonitorConfig {
    fn default() -> Self {
        Self {
            window_s: 60.0,
            nis_z: 6.0,
            settle_s: 600.0,
            plausible: PlausibleRanges::default(),
        }
    }
}

/// Physical ranges of the cell's parameters: an estimate outside is flagged. Defaults: any
/// 18650-class lithium-ion cell, fresh or aged.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlausibleRanges {
    pub r_s_min_ohm: f64,
    pub r_s_max_ohm: f64,
    pub r_t_min_ohm: f64,
    pub r_t_max_ohm: f64,
    pub tau_min_s: f64,
    pub tau_max_s: f64,
    pub q_min_ah: f64,
    pub q_max_ah: f64,
}

impl Default for PlausibleRanges {
    fn default() -> Self {
        Self {
            r_s_min_ohm: 0.005,
            r_s_max_ohm: 0.5,
            r_t_min_ohm: 0.001,
            r_t_max_ohm: 0.3,
            tau_min_s: 1.0,
            tau_max_s: 300.0,
            q_min_ah: 1.0,
            q_max_ah: 4.0,
        }
    }
}

impl PlausibleRanges {
    fn of(&self, q: Quantity) -> [f64; 2] {
        match q {
            Quantity::RS => [self.r_s_min_ohm, self.r_s_max_ohm],
            Quantity::RT => [self.r_t_min_ohm, self.r_t_max_ohm],
            Quantity::Tau => [self.tau_min_s, self.tau_max_s],
            Quantity::Q => [self.q_min_ah, self.q_max_ah],
            Quantity::Soc => [0.0, 1.0],
        }
    }
}

impl MonitorConfig {
    /// Values that must be finite and positive, by their configuration names.
    pub(super) fn positive_values(&self) -> Vec<(&'static str, f64)> {
        let p = &self.plausible;
        vec![
            ("monitor.window_s", self.window_s),
            ("monitor.nis_z", self.nis_z),
            ("monitor.plausible.r_s_min_ohm", p.r_s_min_ohm),
            ("monitor.plausible.r_t_min_ohm", p.r_t_min_ohm),
            ("monitor.plausible.tau_min_s", p.tau_min_s),
            ("monitor.plausible.q_min_ah", p.q_min_ah),
        ]
    }

    pub(super) fn validate(&self) -> Result<(), EstimationError> {
        if !(self.settle_s.is_finite() && self.settle_s >= 0.0) {
            return Err(EstimationError::Config {
                name: "monitor.settle_s",
                value: self.settle_s,
                rule: "finite and >= 0",
            });
        }
        let p = &self.plausible;
        for (name, q) in [
            ("monitor.plausible.r_s_max_ohm", Quantity::RS),
            ("monitor.plausible.r_t_max_ohm", Quantity::RT),
            ("monitor.plausible.tau_max_s", Quantity::Tau),
            ("monitor.plausible.q_max_ah", Quantity::Q),
        ] {
            let [lo, hi] = p.of(q);
            if !(hi.is_finite() && hi > lo) {
                return Err(EstimationError::Config {
                    name,
                    value: hi,
                    rule: "finite and above the range's low end",
                });
            }
        }
        Ok(())
    }
}

/// An estimate the monitor speaks of, by its `summary.json` name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Quantity {
    RS,
    RT,
    Tau,
    Soc,
    Q,
}

impl Quantity {
    pub fn name(self) -> &'static str {
        match self {
            Quantity::RS => "r_s",
            Quantity::RT => "r_t",
            Quantity::Tau => "tau",
            Quantity::Soc => "soc",
            Quantity::Q => "q",
        }
    }

    /// The estimates a filter's innovations vouch for: its own, and those it runs on.
    fn of_filter(step: EstimatorStep) -> &'static [Quantity] {
        use Quantity::*;
        match step {
            EstimatorStep::Step1Resistance => &[RS],
            EstimatorStep::Step2RcPair => &[RS, RT, Tau],
            _ => &[RS, RT, Tau, Soc, Q],
        }
    }
}

/// Why an episode opened.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Reason {
    /// The innovation test failed: the filter's model no longer explains the voltage.
    Inconsistent,
    /// The estimate left its plausible range.
    Implausible,
}

/// One failure: which estimates, from when, why, until when (`None`: still open).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Episode {
    pub from_s: f64,
    pub until_s: Option<f64>,
    pub reason: Reason,
    pub estimates: Vec<Quantity>,
    /// The filter in charge when it opened.
    pub filter: EstimatorStep,
    /// The test's value when it opened: the window's mean NIS, or the estimate (SI units).
    pub value: f64,
    /// The limit it broke: the window's NIS mean limit, or the range's end.
    pub limit: f64,
}

/// What the monitor saw over a run.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Trust {
    pub episodes: Vec<Episode>,
}

impl Trust {
    /// The estimates with an episode still open, in order, each once.
    pub fn flagged_now(&self) -> Vec<Quantity> {
        let mut q: Vec<Quantity> = self
            .episodes
            .iter()
            .filter(|e| e.until_s.is_none())
            .flat_map(|e| e.estimates.iter().copied())
            .collect();
        q.sort();
        q.dedup();
        q
    }

    /// Start of the first episode.
    pub fn first_flag_s(&self) -> Option<f64> {
        self.episodes.first().map(|e| e.from_s)
    }

    /// One line for a screen or a table: "ok", or what is flagged and why.
    pub fn describe(&self) -> String {
        if self.episodes.is_empty() {
            return "ok (no flag)".into();
        }
        let open = self.flagged_now();
        let first = &self.episodes[0];
        let names = |q: &[Quantity]| q.iter().map(|q| q.name()).collect::<Vec<_>>().join(", ");
        let head = if open.is_empty() {
            "cleared".to_string()
        } else {
            format!("FLAGGED: {}", names(&open))
        };
        format!(
            "{head} ({} episode(s), first at {:.0} s: {} {})",
            self.episodes.len(),
            first.from_s,
            names(&first.estimates),
            match first.reason {
                Reason::Inconsistent => "inconsistent with the voltage",
                Reason::Implausible => "outside its plausible range",
            }
        )
    }
}

/// What one observation changed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Verdict {
    /// An inconsistency episode opened at this sample.
    pub inconsistency_raised: bool,
}

/// The fewest samples a window is tested on.
const MIN_SAMPLES: usize = 10;

/// The monitor itself: feed it every [`Estimates`] of a run, in order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Monitor {
    cfg: MonitorConfig,
    filter: Option<EstimatorStep>,
    filter_start: f64,
    window: VecDeque<(f64, f64)>,
    nis_sum: f64,
    open_inconsistency: Option<usize>,
    open_implausible: [Option<usize>; 4],
    trust: Trust,
}

impl Monitor {
    pub fn new(cfg: MonitorConfig) -> Self {
        Self {
            cfg,
            filter: None,
            filter_start: f64::NAN,
            window: VecDeque::new(),
            nis_sum: 0.0,
            open_inconsistency: None,
            open_implausible: [None; 4],
            trust: Trust::default(),
        }
    }

    pub fn trust(&self) -> &Trust {
        &self.trust
    }

    /// The state of the estimates now, for each sample's record: `flagged` (an episode open),
    /// `settling` (the filter in charge not yet tested), `ok`.
    pub fn status(&self, t: f64) -> &'static str {
        if !self.trust.flagged_now().is_empty() {
            "flagged"
        } else if self.filter.is_none() || t - self.filter_start < self.cfg.settle_s {
            "settling"
        } else {
            "ok"
        }
    }

    /// The limit of a window's mean NIS over `n` samples: the `χ²(n)` quantile `z` deviates up,
    /// by Wilson and Hilferty's cube-root approximation, over `n`.
    pub fn nis_mean_limit(n: usize, z: f64) -> f64 {
        let a = 2.0 / (9.0 * n as f64);
        (1.0 - a + z * a.sqrt()).powi(3)
    }

    /// Drive `estimator` with `m` under the monitor: its update, the monitor's look at its
    /// estimates, and the estimator told when an inconsistency is raised (what every run and
    /// replay does at each sample).
    pub fn update(
        &mut self,
        estimator: &mut dyn Estimator,
        m: &Measurement,
    ) -> Result<Estimates, EstimationError> {
        estimator.update(m)?;
        let e = estimator.estimates();
        if self.observe(&e).inconsistency_raised {
            estimator.on_alarm(e.t);
        }
        Ok(e)
    }

    /// Observe the estimates after one update.
    pub fn observe(&mut self, e: &Estimates) -> Verdict {
        let t = e.t;
        if !t.is_finite() {
            return Verdict::default();
        }
        if self.filter != Some(e.step) {
            self.filter = Some(e.step);
            self.filter_start = t;
            self.window.clear();
            self.nis_sum = 0.0;
        }
        if t - self.filter_start < self.cfg.settle_s {
            return Verdict::default();
        }
        self.check_plausible(e);
        self.check_consistent(e)
    }

    fn check_consistent(&mut self, e: &Estimates) -> Verdict {
        let (t, s) = (e.t, e.voltage_error_var_v2);
        if !(s.is_finite() && s > 0.0) {
            return Verdict::default();
        }
        let nis = e.voltage_error_v * e.voltage_error_v / s;
        self.window.push_back((t, nis));
        self.nis_sum += nis;
        while self
            .window
            .front()
            .is_some_and(|(t0, _)| *t0 <= t - self.cfg.window_s + 1e-9)
        {
            let (_, old) = self.window.pop_front().expect("non-empty");
            self.nis_sum -= old;
        }
        // From MIN_SAMPLES on: the limit is the χ²(n) quantile for the n the window holds, so a
        // window filling up after the settling is tested at its own size.
        if self.window.len() < MIN_SAMPLES {
            return Verdict::default();
        }
        // Re-summed now and then against the running sum's rounding.
        if self.window.len().is_multiple_of(64) {
            self.nis_sum = self.window.iter().map(|(_, v)| v).sum();
        }
        let n = self.window.len();
        let mean = self.nis_sum / n as f64;
        let limit = Self::nis_mean_limit(n, self.cfg.nis_z);
        let step = e.step;
        let open = self.open_inconsistency;
        if mean > limit {
            // A new episode unless this filter's is open already (one raised in another filter
            // is superseded: its estimates are this filter's inputs or its own).
            if open.is_some_and(|k| self.trust.episodes[k].filter == step) {
                return Verdict::default();
            }
            let mut estimates = Quantity::of_filter(step).to_vec();
            if let Some(k) = open {
                let old = &mut self.trust.episodes[k];
                old.until_s = Some(t);
                estimates.extend(old.estimates.iter().copied());
                estimates.sort();
                estimates.dedup();
            }
            self.open_inconsistency = Some(self.trust.episodes.len());
            self.trust.episodes.push(Episode {
                from_s: t,
                until_s: None,
                reason: Reason::Inconsistent,
                estimates,
                filter: step,
                value: mean,
                limit,
            });
            return Verdict {
                inconsistency_raised: true,
            };
        }
        // Cleared by a whole passing window of a filter that vouches for every estimate the
        // episode names (after a re-identification: step 3 again).
        if let Some(k) = open {
            let covered = Quantity::of_filter(step);
            if self.trust.episodes[k]
                .estimates
                .iter()
                .all(|q| covered.contains(q))
            {
                self.trust.episodes[k].until_s = Some(t);
                self.open_inconsistency = None;
            }
        }
        Verdict::default()
    }

    fn check_plausible(&mut self, e: &Estimates) {
        let p = &self.cfg.plausible;
        let checks = [
            (Quantity::RS, e.r_s_hat),
            (Quantity::RT, e.r_t_hat),
            (Quantity::Tau, e.tau_hat),
            (Quantity::Q, e.q_hat_ah),
        ];
        let owned = Quantity::of_filter(e.step);
        for (slot, (q, value)) in checks.into_iter().enumerate() {
            let [lo, hi] = p.of(q);
            // An estimate no filter has touched yet is its guess, not a result.
            if !owned.contains(&q) {
                continue;
            }
            let outside = !(lo..=hi).contains(&value);
            match (outside, self.open_implausible[slot]) {
                (true, None) => {
                    self.open_implausible[slot] = Some(self.trust.episodes.len());
                    self.trust.episodes.push(Episode {
                        from_s: e.t,
                        until_s: None,
                        reason: Reason::Implausible,
                        estimates: vec![q],
                        filter: e.step,
                        value,
                        limit: if value < lo { lo } else { hi },
                    });
                }
                (false, Some(k)) => {
                    self.trust.episodes[k].until_s = Some(e.t);
                    self.open_implausible[slot] = None;
                }
                _ => {}
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn estimates(t: f64, error_v: f64) -> Estimates {
        Estimates {
            t,
            step: EstimatorStep::Joint,
            r_s_hat: 0.1,
            r_t_hat: 0.03,
            tau_hat: 17.0,
            soc_hat: 0.8,
            q_hat_ah: 2.4,
            v_c_hat: 0.0,
            var_r_s: 1e-8,
            var_r_t: 1e-8,
            var_tau: 1e-2,
            var_soc: 1e-6,
            var_q_ah: 1e-4,
            var_v_c: 1e-8,
            voltage_error_v: error_v,
            voltage_error_var_v2: 1e-6,
            excited: true,
        }
    }

    #[test]
    fn the_limit_is_the_chi_square_quantile() {
        // χ²(100) at 0.99 is 135.807 (tables); z = 2.3263.
        let limit = Monitor::nis_mean_limit(100, 2.326_348);
        assert!((limit * 100.0 - 135.807).abs() < 0.1, "{limit}");
    }

    #[test]
    fn white_innovations_raise_nothing_and_a_bias_is_caught() {
        let seed = crate::test_seed::test_seed("monitor::white_innovations", 0x6d6f_6e69);
        let mut rng = crate::test_seed::Rng(seed);
        // Standard normal by Box–Muller.
        let mut normal = move || {
            let (u, v) = (rng.uniform(1e-12, 1.0), rng.uniform(0.0, 1.0));
            (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
        };
        let mut m = Monitor::new(MonitorConfig::default());
        // 1 mV white noise against a predicted 1 mV: 2000 s at 1 s, no flag.
        for k in 0..2000 {
            m.observe(&estimates(k as f64, 1e-3 * normal()));
        }
        assert!(m.trust().episodes.is_empty(), "{:?}", m.trust());
        // A 3 mV model error appears at 2000 s: raised within one window.
        let mut raised = None;
        for k in 2000..2200 {
            let v = m.observe(&estimates(k as f64, 3e-3 + 1e-3 * normal()));
            if v.inconsistency_raised && raised.is_none() {
                raised = Some(k);
            }
        }
        let at = raised.expect("raised");
        assert!((2000..2060).contains(&at), "raised at {at} s");
        assert_eq!(m.trust().flagged_now().len(), 5);
        // Gone again: cleared after a whole passing window.
        for k in 2200..2400 {
            m.observe(&estimates(k as f64, 1e-3 * normal()));
        }
        assert!(m.trust().flagged_now().is_empty(), "{:?}", m.trust());
        assert_eq!(m.trust().episodes.len(), 1);
    }

    #[test]
    fn an_implausible_capacity_is_flagged_at_once() {
        let mut m = Monitor::new(MonitorConfig {
            settle_s: 0.0,
            ..MonitorConfig::default()
        });
        let mut e = estimates(0.0, 0.0);
        m.observe(&e);
        e.t = 1.0;
        e.q_hat_ah = 16.0;
        m.observe(&e);
        let ep = &m.trust().episodes[0];
        assert_eq!(
            (ep.reason, ep.from_s, ep.limit),
            (Reason::Implausible, 1.0, 4.0)
        );
        assert_eq!(m.trust().flagged_now(), vec![Quantity::Q]);
    }
}
