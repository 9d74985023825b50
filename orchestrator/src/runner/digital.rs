//! The controller as a sampled digital unit: the SIC supervisor (which MPC runs follows the
//! sequential estimator's step), the MPCs, the estimator and the power-tracking layer behind one
//! interface with an explicit sample-and-hold timing. `HessController.fmu` wraps exactly this
//! (`fmu-controller/`), and `hess run --timing fmu` drives the plant with it, so the two agree
//! sample for sample.
//!
//! **Timing (one-sample delay).** Samples fall at `t_k = t_0 + n T_s` (multiplied, not
//! accumulated; the grid restarts at the sample where `T_s` changes, as in `closed_loop.rs`).
//! [`DigitalController::decide`] at `t_k` takes the measurements of `t_k` (the plant's outputs at
//! the end of the interval that ends at `t_k`, i.e. with the current of that interval applied)
//! and computes the command `u_k`; [`DigitalController::publish`] at `t_{k+1}` makes it the
//! output. So the measurements of sample `k` decide the command held over `[t_{k+1}, t_{k+2})`:
//! the result does not depend on the communication step of a master that exchanges values
//! after each step (fmpy's SSP master), as long as the step divides `T_s`.
//!
//! Until its inputs are valid (finite, SoCs in (0, 1], voltages > 0; a master starts every
//! connector at 0) the unit commands zero current and says why.

use serde::{Deserialize, Serialize};

use crate::control::{
    Controller, ControllerInput, Fallback, Mpc, MpcMemory, MpcParams, Polish, SolveStatus,
};
use crate::estimation::{
    Estimates, Estimator, EstimatorConfig, EstimatorStep, Measurement, Monitor, MultiScaleEkf,
    SequentialEstimator,
};
use crate::scenario::{DemandProfile, DriveCycle, Vehicle};

use super::config::{ControllerConfig, PAPER_PRESET, RunConfig};
use super::tracking::{TrackingInput, track};

/// The arms the controller can run (the closed loop's arms of the same names).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Arm {
    /// MPC+ 0.5 Hz → MPC+ 0.05 Hz → MPC− following the sequential estimator, R̂_s fed back.
    Sic = 1,
    /// MPC− with the multi-scale EKF.
    Baseline = 2,
    /// MPC− alone (nominal R_s).
    MpcMinus = 3,
    /// MPC+ 0.5 Hz alone (nominal R_s).
    #[serde(rename = "mpc-plus-0.5hz")]
    MpcPlus0p5Hz = 4,
    /// MPC+ 0.05 Hz alone (nominal R_s).
    #[serde(rename = "mpc-plus-0.05hz")]
    MpcPlus0p05Hz = 5,
}

impl Arm {
    pub const ALL: [Arm; 5] = [
        Arm::Sic,
        Arm::Baseline,
        Arm::MpcMinus,
        Arm::MpcPlus0p5Hz,
        Arm::MpcPlus0p05Hz,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Arm::Sic => "sic",
            Arm::Baseline => "baseline",
            Arm::MpcMinus => "mpc-minus",
            Arm::MpcPlus0p5Hz => "mpc-plus-0.5hz",
            Arm::MpcPlus0p05Hz => "mpc-plus-0.05hz",
        }
    }

    pub fn from_code(code: i32) -> Option<Arm> {
        Arm::ALL.into_iter().find(|a| *a as i32 == code)
    }
}

/// Where the demand comes from: the `p_demand` input, or a built-in drive cycle played through
/// the vehicle model (repeated), sampled at each sample instant.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DemandSource {
    Input = 1,
    Manhattan = 2,
    Nybus = 3,
    Cbdbus = 4,
}

impl DemandSource {
    pub const ALL: [DemandSource; 4] = [
        DemandSource::Input,
        DemandSource::Manhattan,
        DemandSource::Nybus,
        DemandSource::Cbdbus,
    ];

    pub fn name(self) -> &'static str {
        match self {
            DemandSource::Input => "input",
            DemandSource::Manhattan => "manhattan",
            DemandSource::Nybus => "nybus",
            DemandSource::Cbdbus => "cbdbus",
        }
    }

    pub fn from_code(code: i32) -> Option<DemandSource> {
        DemandSource::ALL.into_iter().find(|a| *a as i32 == code)
    }
}

/// Everything the unit is configured with: by default the paper preset's SIC arm as `hess
/// reproduce` scores it (its estimator as tuned, `[sequential_tuned]` over `[estimator]`), with
/// the estimators told that each measurement's current is the one held over the interval that
/// ends at it (`estimator.model.current_held_before`, the unit's timing).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DigitalConfig {
    pub arm: Arm,
    pub demand_source: DemandSource,
    pub power_tracking: bool,
    pub vehicle: Vehicle,
    pub controller: ControllerConfig,
    pub estimator: EstimatorConfig,
}

impl Default for DigitalConfig {
    fn default() -> Self {
        let paper = RunConfig::from_toml("paper.toml", PAPER_PRESET)
            .expect("the built-in paper preset is valid");
        let mut cfg = Self::from_run_config(&paper, Arm::Sic)
            .expect("the built-in paper preset's SIC arm is valid");
        // The unit's measurements are taken before its command changes (module docs).
        cfg.estimator.model.current_held_before = true;
        cfg
    }
}

impl DigitalConfig {
    /// The controller and estimator of a `hess run` configuration, for one arm (the SIC arm's
    /// estimator with its tuned section, as `hess run` runs it), with the demand from the
    /// configuration's cycle if it is a built-in one.
    pub fn from_run_config(cfg: &RunConfig, arm: Arm) -> Result<Self, String> {
        let demand_source = DemandSource::ALL
            .into_iter()
            .find(|d| d.name() == cfg.scenario.cycle)
            .unwrap_or(DemandSource::Input);
        let estimator = match arm {
            Arm::Sic => cfg.sic_estimator()?,
            _ => cfg.estimator.clone(),
        };
        Ok(Self {
            arm,
            demand_source,
            power_tracking: cfg.plant.power_tracking,
            vehicle: cfg.vehicle,
            controller: cfg.controller.clone(),
            estimator,
        })
    }

    /// Check every value (messages name the key, e.g. `controller.mpc_minus: …`).
    pub fn validate(&self) -> Result<(), String> {
        let run = RunConfig {
            vehicle: self.vehicle,
            controller: self.controller.clone(),
            estimator: self.estimator.clone(),
            ..RunConfig::default()
        };
        run.validate()?;
        for (name, p) in self.mpc_params_named() {
            Mpc::new(p).map_err(|e| format!("{name}: {e}"))?;
        }
        Ok(())
    }

    /// The MPCs of the arm, in the order the supervisor picks them, with the pack limits copied in.
    fn mpc_params_named(&self) -> Vec<(&'static str, MpcParams)> {
        let c = &self.controller;
        let with_limits = |p: &MpcParams| MpcParams {
            limits: c.limits.clone(),
            ..p.clone()
        };
        match self.arm {
            Arm::Sic => vec![
                ("controller.mpc_plus_0p5hz", with_limits(&c.mpc_plus_0p5hz)),
                (
                    "controller.mpc_plus_0p05hz",
                    with_limits(&c.mpc_plus_0p05hz),
                ),
                ("controller.mpc_minus", with_limits(&c.mpc_minus)),
            ],
            Arm::Baseline | Arm::MpcMinus => {
                vec![("controller.mpc_minus", with_limits(&c.mpc_minus))]
            }
            Arm::MpcPlus0p5Hz => {
                vec![("controller.mpc_plus_0p5hz", with_limits(&c.mpc_plus_0p5hz))]
            }
            Arm::MpcPlus0p05Hz => {
                vec![(
                    "controller.mpc_plus_0p05hz",
                    with_limits(&c.mpc_plus_0p05hz),
                )]
            }
        }
    }
}

/// The measurements at one sample.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct DigitalInputs {
    /// Demand (kW), used when `demand_source = input`.
    pub p_demand_kw: f64,
    /// Battery pack SoC (0..1).
    pub soc_b: f64,
    /// SC open-circuit voltage (V).
    pub v_sc: f64,
    /// Monitored-cell current (A) and measured terminal voltage (V).
    pub i_cell: f64,
    pub v_cell: f64,
    /// Battery pack terminal voltage (V), for the power-tracking layer.
    pub v_b: f64,
}

impl DigitalInputs {
    /// Why these inputs cannot be used yet (`None` when they can).
    pub fn invalid_reason(&self, demand_from_input: bool) -> Option<String> {
        let fields = [
            ("p_demand", self.p_demand_kw),
            ("soc_b", self.soc_b),
            ("v_sc", self.v_sc),
            ("i_cell", self.i_cell),
            ("v_cell", self.v_cell),
            ("v_b", self.v_b),
        ];
        if let Some((name, v)) = fields.iter().find(|(_, v)| !v.is_finite()) {
            return Some(format!("{name} = {v} is not finite"));
        }
        if !(self.soc_b > 0.0 && self.soc_b <= 1.0) {
            return Some(format!("soc_b = {} is not in (0, 1]", self.soc_b));
        }
        for (name, v) in [
            ("v_sc", self.v_sc),
            ("v_cell", self.v_cell),
            ("v_b", self.v_b),
        ] {
            if v <= 0.0 {
                return Some(format!("{name} = {v} is not > 0"));
            }
        }
        if demand_from_input && self.p_demand_kw.abs() > 1e5 {
            return Some(format!(
                "p_demand = {} kW is beyond ±1e5 kW",
                self.p_demand_kw
            ));
        }
        None
    }
}

/// Codes of the Integer outputs (documented in the FMU's modelDescription).
pub mod codes {
    /// `controller`: 0 none (zero command), 1 MPC−, 2 MPC+ 0.5 Hz, 3 MPC+ 0.05 Hz, 4 other MPC+.
    pub const CONTROLLER_NONE: i32 = 0;
    /// `solve_path`: 0 none, 1 warm active set, 2 Clarabel, 3 cold active set (a structural guess).
    pub const PATH_NONE: i32 = 0;
}

/// One decision as the unit publishes it.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct DigitalOutput {
    /// Time of the sample whose measurements decided it (s); the start time before any.
    pub t_sample: f64,
    /// Sample time of the controller that decided it (s).
    pub sample_time: f64,
    /// Whether the inputs were valid (otherwise the command is zero).
    pub valid: bool,
    pub i_b: f64,
    pub i_sc: f64,
    pub i_b_base: f64,
    pub i_ex: f64,
    pub i_sc_planned: f64,
    pub p_demand_kw: f64,
    /// R̂_s,pack given to the MPC (Ω).
    pub r_s_pack: f64,
    pub controller: i32,
    /// 0 none, 1–3 sequential steps, 4 multi-scale EKF.
    pub estimator_step: i32,
    pub r_s_hat: f64,
    pub r_t_hat: f64,
    pub tau_hat: f64,
    pub soc_hat: f64,
    pub q_hat_ah: f64,
    pub voltage_error_v: f64,
    /// 0 none, then the [`SolveStatus`] variants in order from 1.
    pub solver_status: i32,
    pub solve_path: i32,
    /// 0 not run, 1 certified, 2 rejected.
    pub polish: i32,
    pub iterations: i32,
    /// 0 none, 1 previous plan shifted, 2 rule-based split.
    pub fallback: i32,
    /// Wall time of the solve (µs): a diagnostic, the one output that is not reproducible.
    pub solve_time_us: f64,
}

/// The estimator the arm runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum EstimatorState {
    None,
    Sequential(Box<SequentialEstimator>),
    MultiScale(Box<MultiScaleEkf>),
}

impl EstimatorState {
    fn as_dyn(&mut self) -> Option<&mut dyn Estimator> {
        match self {
            EstimatorState::None => None,
            EstimatorState::Sequential(e) => Some(e.as_mut()),
            EstimatorState::MultiScale(e) => Some(e.as_mut()),
        }
    }

    fn estimates(&self) -> Option<Estimates> {
        match self {
            EstimatorState::None => None,
            EstimatorState::Sequential(e) => Some(e.estimates()),
            EstimatorState::MultiScale(e) => Some(e.estimates()),
        }
    }
}

/// Everything that changes from sample to sample (an FMU state holds this and the config).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DigitalState {
    pub estimator: EstimatorState,
    /// The estimator's consistency monitor (the SIC arm re-identifies when it fires).
    pub monitor: Monitor,
    /// The start time (s): the first sample, and the drive cycle's time origin.
    pub start_time: f64,
    /// The MPCs' warm-start memory, in the order of the arm's MPCs.
    pub mpc: Vec<MpcMemory>,
    /// Sample grid: `t_k = segment_t0 + segment_n · segment_ts`.
    pub segment_t0: f64,
    pub segment_n: u64,
    pub segment_ts: f64,
    /// The next sample instant (s).
    pub next_sample: f64,
    /// Decided at the last sample, published at the next one.
    pub pending: DigitalOutput,
    /// The output now.
    pub published: DigitalOutput,
    /// Battery current of the command published before `published` (A): the one the plant drew
    /// while the measurements of the next sample were taken (the tracking layer's `i_b_old`).
    pub i_b_before: f64,
}

/// The sampled controller.
pub struct DigitalController {
    cfg: DigitalConfig,
    demand: Option<DemandProfile>,
    mpcs: Vec<(&'static str, Mpc)>,
    state: DigitalState,
}

fn controller_code(p: &MpcParams) -> i32 {
    let f = p.injection.f_hz();
    if f == 0.0 {
        1
    } else if (f - 0.5).abs() < 1e-9 {
        2
    } else if (f - 0.05).abs() < 1e-9 {
        3
    } else {
        4
    }
}

fn step_code(step: EstimatorStep) -> i32 {
    match step {
        EstimatorStep::Step1Resistance => 1,
        EstimatorStep::Step2RcPair => 2,
        EstimatorStep::Step3SocCapacity => 3,
        EstimatorStep::MultiScale => 4,
        EstimatorStep::Joint => 5,
    }
}

fn status_code(s: SolveStatus) -> i32 {
    match s {
        SolveStatus::Solved => 1,
        SolveStatus::AlmostSolved => 2,
        SolveStatus::MaxIterations => 3,
        SolveStatus::MaxTime => 4,
        SolveStatus::Infeasible => 5,
        SolveStatus::NumericalError => 6,
        SolveStatus::InsufficientProgress => 7,
        SolveStatus::Other => 8,
    }
}

impl DigitalController {
    /// Build the unit for a start time `t0` (the first sample).
    pub fn new(cfg: DigitalConfig, t0: f64) -> Result<Self, String> {
        cfg.validate()?;
        let mpcs = cfg
            .mpc_params_named()
            .into_iter()
            .map(|(name, p)| Ok((name, Mpc::new(p).map_err(|e| format!("{name}: {e}"))?)))
            .collect::<Result<Vec<_>, String>>()?;
        let estimator = match cfg.arm {
            Arm::Sic => EstimatorState::Sequential(Box::new(
                SequentialEstimator::new(cfg.estimator.clone())
                    .map_err(|e| format!("estimator: {e}"))?,
            )),
            Arm::Baseline => EstimatorState::MultiScale(Box::new(
                MultiScaleEkf::new(&cfg.estimator).map_err(|e| format!("estimator: {e}"))?,
            )),
            _ => EstimatorState::None,
        };
        let demand = match cfg.demand_source {
            DemandSource::Input => None,
            d => {
                let cycle = DriveCycle::load(d.name()).map_err(|e| e.to_string())?;
                Some(DemandProfile::new(&cfg.vehicle, &cycle, 1))
            }
        };
        let published = DigitalOutput {
            t_sample: t0,
            ..DigitalOutput::default()
        };
        let mut unit = Self {
            state: DigitalState {
                estimator,
                monitor: Monitor::new(cfg.estimator.monitor),
                start_time: t0,
                mpc: mpcs.iter().map(|(_, m)| m.memory()).collect(),
                segment_t0: t0,
                segment_n: 0,
                segment_ts: f64::NAN,
                next_sample: t0,
                pending: published,
                published,
                i_b_before: 0.0,
            },
            cfg,
            demand,
            mpcs,
        };
        unit.fill_estimates_into_published();
        Ok(unit)
    }

    /// Before the first decision the outputs show the estimator's initial guesses.
    fn fill_estimates_into_published(&mut self) {
        let mut out = self.state.published;
        self.write_estimates(&mut out);
        self.state.published = out;
        self.state.pending = out;
    }

    fn write_estimates(&self, out: &mut DigitalOutput) {
        if let Some(e) = self.state.estimator.estimates() {
            out.estimator_step = step_code(e.step);
            out.r_s_hat = e.r_s_hat;
            out.r_t_hat = e.r_t_hat;
            out.tau_hat = e.tau_hat;
            out.soc_hat = e.soc_hat;
            out.q_hat_ah = e.q_hat_ah;
            out.voltage_error_v = if e.voltage_error_v.is_finite() {
                e.voltage_error_v
            } else {
                0.0
            };
        }
    }

    pub fn config(&self) -> &DigitalConfig {
        &self.cfg
    }

    /// The sample-to-sample state (with the MPCs' memory brought up to date).
    pub fn state(&self) -> DigitalState {
        let mut s = self.state.clone();
        s.mpc = self.mpcs.iter().map(|(_, m)| m.memory()).collect();
        s
    }

    /// Restore a state taken from a unit with the same configuration; refused (nothing changes)
    /// when it does not fit.
    pub fn restore(&mut self, s: &DigitalState) -> Result<(), String> {
        if s.mpc.len() != self.mpcs.len() {
            return Err(format!(
                "state holds {} MPC memories, the arm has {} MPCs",
                s.mpc.len(),
                self.mpcs.len()
            ));
        }
        let kind_ok = matches!(
            (&s.estimator, self.cfg.arm),
            (EstimatorState::Sequential(_), Arm::Sic)
                | (EstimatorState::MultiScale(_), Arm::Baseline)
                | (
                    EstimatorState::None,
                    Arm::MpcMinus | Arm::MpcPlus0p5Hz | Arm::MpcPlus0p05Hz
                )
        );
        if !kind_ok {
            return Err("state's estimator does not match the arm".into());
        }
        let times = [s.start_time, s.segment_t0, s.next_sample, s.i_b_before];
        if times.iter().any(|x| !x.is_finite()) {
            return Err("state's sample grid is not finite".into());
        }
        let previous: Vec<MpcMemory> = self.mpcs.iter().map(|(_, m)| m.memory()).collect();
        for (k, ((_, mpc), m)) in self.mpcs.iter_mut().zip(&s.mpc).enumerate() {
            if let Err(e) = mpc.restore_memory(m) {
                for ((_, mpc), old) in self.mpcs.iter_mut().zip(&previous).take(k) {
                    let _ = mpc.restore_memory(old);
                }
                return Err(e.to_string());
            }
        }
        self.state = s.clone();
        Ok(())
    }

    /// The output now (the command to hold, the estimates, the diagnostics).
    pub fn output(&self) -> &DigitalOutput {
        &self.state.published
    }

    /// The estimator's estimates now (after the last decided sample); `None` without estimator.
    pub fn estimates(&self) -> Option<Estimates> {
        self.state.estimator.estimates()
    }

    /// When each sequential step started and converged (SIC arm only).
    pub fn step_times(&self) -> Option<crate::estimation::sequencer::StepTimes> {
        match &self.state.estimator {
            EstimatorState::Sequential(e) => Some(e.step_times()),
            _ => None,
        }
    }

    /// The command decided at the last sample, published at the next.
    pub fn pending(&self) -> &DigitalOutput {
        &self.state.pending
    }

    /// The next sample instant (s).
    pub fn next_sample(&self) -> f64 {
        self.state.next_sample
    }

    /// Which of the arm's MPCs runs now (the supervisor: the estimator's step picks it).
    fn pick(&self) -> usize {
        let step = self.state.estimator.estimates().map(|e| e.step);
        match (self.mpcs.len(), step) {
            (1, _) => 0,
            (_, Some(EstimatorStep::Step2RcPair)) => 1,
            (_, Some(EstimatorStep::Step3SocCapacity)) => 2,
            _ => 0,
        }
    }

    /// Take the measurements of the sample at [`Self::next_sample`] and decide the command that
    /// [`Self::publish`] makes the output at the sample after. Returns a message when the inputs
    /// could not be used (the command is then zero and the estimator untouched).
    pub fn decide(&mut self, y: &DigitalInputs) -> Option<String> {
        let t = self.state.next_sample;
        let k = self.pick();
        let ts = self.mpcs[k].1.sample_time();
        if ts != self.state.segment_ts {
            (
                self.state.segment_t0,
                self.state.segment_n,
                self.state.segment_ts,
            ) = (t, 0, ts);
        }
        let t_next = self.state.segment_t0 + (self.state.segment_n + 1) as f64 * ts;
        let h = t_next - t;
        let mut out = DigitalOutput {
            t_sample: t,
            sample_time: ts,
            ..DigitalOutput::default()
        };
        let from_input = self.cfg.demand_source == DemandSource::Input;
        let mut message = y
            .invalid_reason(from_input)
            .map(|why| format!("sample at t = {t} s: input {why}; commanding zero current"));
        if message.is_none() {
            match self.decide_valid(t, h, k, y, &mut out) {
                Ok(()) => out.valid = true,
                Err(e) => {
                    message = Some(format!("sample at t = {t} s: {e}; commanding zero current"));
                    out = DigitalOutput {
                        t_sample: t,
                        sample_time: ts,
                        ..DigitalOutput::default()
                    };
                }
            }
        }
        self.write_estimates(&mut out);
        self.state.pending = out;
        self.state.segment_n += 1;
        self.state.next_sample = t_next;
        message
    }

    fn decide_valid(
        &mut self,
        t: f64,
        h: f64,
        k: usize,
        y: &DigitalInputs,
        out: &mut DigitalOutput,
    ) -> Result<(), String> {
        let estimates = self.state.estimator.estimates();
        let limits = self.cfg.controller.limits.clone();
        let r_s_pack = match estimates {
            Some(e) if self.cfg.arm == Arm::Sic && e.t.is_finite() => {
                self.cfg.controller.r_s_cell_to_pack * e.r_s_hat
            }
            _ => limits.r_s,
        };
        let p_demand_kw = match &self.demand {
            None => y.p_demand_kw,
            Some(d) => d.at(t - self.state.start_time),
        };
        let (_, mpc) = &mut self.mpcs[k];
        let decision = mpc
            .step(&ControllerInput {
                t,
                p_demand_kw,
                soc_b: y.soc_b,
                v_sc: y.v_sc,
                r_s_hat: r_s_pack,
            })
            .map_err(|e| format!("controller: {e}"))?;
        let code = controller_code(mpc.params());
        let c = decision.command;
        let i_sc = if self.cfg.power_tracking {
            track(&TrackingInput {
                p_demand_kw,
                i_b_new: c.i_b_applied,
                i_b_old: self.state.i_b_before,
                v_b_measured: y.v_b,
                r_s_pack,
                v_sc: y.v_sc,
                h,
                ..TrackingInput::for_limits(&limits)
            })
        } else {
            c.i_sc
        };
        if let Some(est) = self.state.estimator.as_dyn() {
            let m = Measurement {
                t,
                i_cell: y.i_cell,
                v_cell: y.v_cell,
            };
            self.state
                .monitor
                .update(est, &m)
                .map_err(|e| format!("estimator: {e}"))?;
        }
        let d = &decision.diagnostics;
        *out = DigitalOutput {
            i_b: c.i_b_applied,
            i_sc,
            i_b_base: c.i_b_base,
            i_ex: c.i_ex_amplitude,
            i_sc_planned: c.i_sc,
            p_demand_kw,
            r_s_pack,
            controller: code,
            solver_status: status_code(d.status),
            solve_path: d.path.code(),
            polish: match d.polish {
                Polish::NotRun => 0,
                Polish::Certified { .. } => 1,
                Polish::Rejected { .. } => 2,
            },
            iterations: d.iterations as i32,
            fallback: match d.fallback {
                None => 0,
                Some(Fallback::PreviousPlanShifted { .. }) => 1,
                Some(Fallback::RuleBasedSplit) => 2,
            },
            solve_time_us: d.solve_time_us,
            ..*out
        };
        Ok(())
    }

    /// At the sample instant after a [`Self::decide`]: the decided command becomes the output.
    pub fn publish(&mut self) {
        self.state.i_b_before = self.state.published.i_b;
        self.state.published = self.state.pending;
    }
}
