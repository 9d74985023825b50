//! The closed loop over the plant FMU. At each controller sample:
//!
//! ```text
//! u  = controller.step(t, P_d, SoC_b, v_SC, R̂_s,pack)   // states measured at t
//! plant.set_inputs(u); y = plant.measure()             // fmi2SetReal, fmi2GetReal at t
//! x̂  = estimator.update(t, i_cell, v_cell)             // R̂_s, R̂_t, τ̂, SoC, Q̂ of the cell
//! plant.do_step(T_s)                                   // fmi2DoStep
//! ```
//!
//! The cell is sampled right after the new current is set, so each measurement pairs the current
//! held over the coming step with the voltage it produces (the estimators' convention); the
//! controller uses the estimates of the previous sample.
//!
//! Which controller runs follows the estimator (the SIC supervisor): sequential step 1 → MPC+
//! 0.5 Hz, step 2 → MPC+ 0.05 Hz, step 3 → MPC−. A failure mid-run stops the loop and returns
//! what was computed with the error, so nothing is lost.

use std::path::PathBuf;

use serde::Serialize;

use crate::control::{Controller, Decision, Fallback, Mpc, MpcParams, Polish};
use crate::estimation::sequencer::Reidentification;
use crate::estimation::{
    Estimates, Estimator, EstimatorConfig, EstimatorStep, Measurement, Monitor, MultiScaleEkf,
    SequentialEstimator, Trust,
};
use crate::scenario::DemandProfile;

use super::plant::{AppliedInput, FmuPlant, PlantMeasurement};
use super::tracking::{TrackingInput, track};

/// Which estimator runs alongside.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EstimatorKind {
    /// None: the controller is given the nominal `R_s` (energy comparisons).
    None,
    /// The sequential algorithm; the controller follows its step.
    Sequential,
    /// The multi-scale EKF baseline.
    MultiScale,
}

/// Controllers of an arm.
#[derive(Debug, Clone)]
pub enum ControllerPlan {
    Fixed(Box<MpcParams>),
    /// The SIC sequence: one controller per sequential step.
    BySequentialStep(Box<[MpcParams; 3]>),
}

/// One closed-loop run.
#[derive(Debug, Clone)]
pub struct ArmSpec {
    pub name: String,
    pub fmu: PathBuf,
    pub plant_start_values: Vec<(String, f64)>,
    pub seed: i32,
    pub demand: DemandProfile,
    pub duration_s: f64,
    pub controllers: ControllerPlan,
    pub estimator: EstimatorKind,
    pub estimator_config: EstimatorConfig,
    /// Feed the estimated cell `R̂_s` back to the MPC as `r_s_cell_to_pack × R̂_s`.
    pub feed_back_r_s: bool,
    pub r_s_cell_to_pack: f64,
    /// Apply the terminal power-tracking layer (`tracking.rs`).
    pub power_tracking: bool,
}

/// One recorded sample: the state at `t`, the estimates after the measurement at `t`, the
/// decision for `[t, t + h)` and the exact mean powers over that interval.
#[derive(Debug, Clone, Serialize)]
pub struct Sample {
    pub t: f64,
    pub h: f64,
    pub controller: &'static str,
    pub p_demand_kw: f64,
    pub i_b_base: f64,
    pub i_ex: f64,
    pub i_b: f64,
    pub i_sc_planned: f64,
    pub i_sc: f64,
    /// Mean terminal powers over the interval (kW), from the FMU's energy meters.
    pub p_b_kw: f64,
    pub p_sc_kw: f64,
    pub p_delivered_kw: f64,
    /// Demand not followed over the interval (kW, ≥ 0): traction not delivered or regeneration
    /// not absorbed.
    pub unmet_kw: f64,
    pub soc_b: f64,
    pub soc_sc: f64,
    pub v_sc: f64,
    pub v_b: f64,
    pub i_cell: f64,
    pub v_cell: f64,
    pub soc_cell: f64,
    pub r_s_cell: f64,
    pub r_t_cell: f64,
    pub tau_cell: f64,
    pub q_cell_ah: f64,
    pub estimator_step: Option<EstimatorStep>,
    pub r_s_hat: f64,
    pub r_t_hat: f64,
    pub tau_hat: f64,
    pub soc_hat: f64,
    pub q_hat_ah: f64,
    pub voltage_error_v: f64,
    pub solver_status: String,
    /// `warm_active_set` (previous step's active set, certified), `cold_active_set` (a structural
    /// guess, certified), `interior_point` (ours, polished and certified) or `clarabel`.
    pub solve_path: String,
    /// KKT polish after Clarabel / the warm solve: `certified`, `rejected_<reason>`, `not_run`.
    pub polish: String,
    pub iterations: u32,
    pub solve_time_us: f64,
    pub fallback: String,
    /// The HESS's losses since the start (kJ, the FMU's meter) at `t`.
    pub e_loss_kj: f64,
    /// The variance the estimator predicted for `voltage_error_v` (V²): `voltage_error_v² /
    /// voltage_error_var_v2` is what the consistency monitor tests.
    pub voltage_error_var_v2: f64,
    /// The consistency monitor on the estimates at `t`: `ok`, `settling` (their filter not yet
    /// tested), `flagged` (see `summary.json` `arms[].trust`); empty without an estimator.
    pub trust: &'static str,
}

/// Result of a run: the samples, the applied inputs, the final measurement, and the error that
/// stopped it early, if any.
pub struct ArmResult {
    pub spec_name: String,
    pub samples: Vec<Sample>,
    pub applied: Vec<AppliedInput>,
    pub final_measurement: PlantMeasurement,
    pub initial_measurement: PlantMeasurement,
    pub estimates: Option<Estimates>,
    pub step_times: Option<crate::estimation::sequencer::StepTimes>,
    /// What the consistency monitor saw (`None` without an estimator).
    pub trust: Option<Trust>,
    /// The SIC supervisor's re-identifications (empty for the other estimators).
    pub reidentifications: Vec<Reidentification>,
    pub error: Option<String>,
    pub wall_time_s: f64,
}

impl ArmResult {
    /// The run as a recording: the monitored cell's measurements and the plant's truth, for a
    /// replay of any estimator (`seed`: the plant's; `switching`: the step durations it ran).
    pub fn trace(
        &self,
        seed: i32,
        switching: crate::estimation::Switching,
    ) -> crate::estimation::Trace {
        let samples = self
            .samples
            .iter()
            .map(|s| crate::estimation::TraceSample {
                m: crate::estimation::Measurement {
                    t: s.t,
                    i_cell: s.i_cell,
                    v_cell: s.v_cell,
                },
                r_s: s.r_s_cell,
                r_t: s.r_t_cell,
                tau: s.tau_cell,
                q_ah: s.q_cell_ah,
                soc: s.soc_cell,
            })
            .collect();
        crate::estimation::Trace {
            seed,
            switching,
            samples,
        }
    }
}

struct Controllers {
    mpcs: Vec<(&'static str, Mpc)>,
}

impl Controllers {
    fn new(plan: &ControllerPlan) -> Result<Self, String> {
        let mk = |p: &MpcParams| Mpc::new(p.clone()).map_err(|e| e.to_string());
        Ok(Self {
            mpcs: match plan {
                ControllerPlan::Fixed(p) => vec![(label(p), mk(p)?)],
                ControllerPlan::BySequentialStep(steps) => steps
                    .iter()
                    .map(|p| Ok((label(p), mk(p)?)))
                    .collect::<Result<_, String>>()?,
            },
        })
    }

    fn pick(&mut self, step: Option<EstimatorStep>) -> &mut (&'static str, Mpc) {
        let k = match (self.mpcs.len(), step) {
            (1, _) => 0,
            (_, Some(EstimatorStep::Step2RcPair)) => 1,
            (_, Some(EstimatorStep::Step3SocCapacity)) => 2,
            _ => 0,
        };
        &mut self.mpcs[k]
    }
}

fn label(p: &MpcParams) -> &'static str {
    let f = p.injection.f_hz();
    if f == 0.0 {
        "MPC-"
    } else if (f - 0.5).abs() < 1e-9 {
        "MPC+ 0.5 Hz"
    } else if (f - 0.05).abs() < 1e-9 {
        "MPC+ 0.05 Hz"
    } else {
        "MPC+"
    }
}

fn fallback_name(d: &Decision) -> String {
    match d.diagnostics.fallback {
        None => String::new(),
        Some(Fallback::PreviousPlanShifted { steps }) => format!("previous_plan_shifted_{steps}"),
        Some(Fallback::RuleBasedSplit) => "rule_based_split".into(),
    }
}

fn polish_name(d: &Decision) -> String {
    match d.diagnostics.polish {
        Polish::NotRun => "not_run".into(),
        Polish::Certified { .. } => "certified".into(),
        Polish::Rejected { reason } => format!("rejected_{reason:?}").to_lowercase(),
    }
}

/// Run one arm to its end (or to the first error, keeping everything before it).
pub fn run_arm(spec: &ArmSpec, progress: impl FnMut(f64)) -> ArmResult {
    run_arm_with(spec, progress, run_loop)
}

/// Open the plant, run `run_loop` over it, keep what it recorded up to an error, time it: the
/// frame of every loop (this one, and the controller FMU's timing in [`super::fmu_timing`]).
pub(crate) fn run_arm_with<P: FnMut(f64)>(
    spec: &ArmSpec,
    mut progress: P,
    run_loop: impl FnOnce(&ArmSpec, &mut FmuPlant, &mut ArmResult, &mut P) -> Result<(), String>,
) -> ArmResult {
    let started = std::time::Instant::now();
    let mut result = ArmResult {
        spec_name: spec.name.clone(),
        samples: Vec::new(),
        applied: Vec::new(),
        final_measurement: PlantMeasurement::default(),
        initial_measurement: PlantMeasurement::default(),
        estimates: None,
        step_times: None,
        trust: None,
        reidentifications: Vec::new(),
        error: None,
        wall_time_s: 0.0,
    };
    let mut plant = match FmuPlant::open(&spec.fmu, &spec.plant_start_values, spec.seed, 0.0) {
        Ok(p) => p,
        Err(e) => {
            result.error = Some(e.to_string());
            return result;
        }
    };
    if let Err(e) = run_loop(spec, &mut plant, &mut result, &mut progress) {
        result.error = Some(e);
    }
    result.applied = std::mem::take(&mut plant.applied);
    result.wall_time_s = started.elapsed().as_secs_f64();
    result
}

enum AnyEstimator {
    None,
    Sequential(Box<SequentialEstimator>),
    MultiScale(Box<MultiScaleEkf>),
}

impl AnyEstimator {
    fn new(kind: EstimatorKind, cfg: &EstimatorConfig) -> Result<Self, String> {
        let e = |e: crate::estimation::EstimationError| e.to_string();
        Ok(match kind {
            EstimatorKind::None => AnyEstimator::None,
            EstimatorKind::Sequential => AnyEstimator::Sequential(Box::new(
                SequentialEstimator::new(cfg.clone()).map_err(e)?,
            )),
            EstimatorKind::MultiScale => {
                AnyEstimator::MultiScale(Box::new(MultiScaleEkf::new(cfg).map_err(e)?))
            }
        })
    }

    fn as_dyn(&mut self) -> Option<&mut dyn Estimator> {
        match self {
            AnyEstimator::None => None,
            AnyEstimator::Sequential(e) => Some(e.as_mut()),
            AnyEstimator::MultiScale(e) => Some(e.as_mut()),
        }
    }
}

/// Truth of the cell's RC pair and the SC's resistance (parameters, not FMU outputs).
struct Truth {
    r_s_cell_0: f64,
    r_t_cell_0: f64,
    tau_cell: f64,
    r_sc: f64,
}

impl Truth {
    fn read(plant: &mut FmuPlant) -> Result<Self, String> {
        let mut get = |name: &str| plant.real(name).map_err(|e| e.to_string());
        Ok(Self {
            r_s_cell_0: get("r_s_cell")?,
            r_t_cell_0: get("r_t_cell")?,
            tau_cell: get("tau_cell")?,
            r_sc: get("r_sc")?,
        })
    }
}

fn run_loop(
    spec: &ArmSpec,
    plant: &mut FmuPlant,
    result: &mut ArmResult,
    progress: &mut impl FnMut(f64),
) -> Result<(), String> {
    let mut controllers = Controllers::new(&spec.controllers)?;
    let mut estimator = AnyEstimator::new(spec.estimator, &spec.estimator_config)?;
    let mut monitor = Monitor::new(spec.estimator_config.monitor);
    let truth = Truth::read(plant)?;
    let outcome = simulate(
        spec,
        plant,
        &mut controllers,
        (&mut estimator, &mut monitor),
        &truth,
        result,
        progress,
    );
    // Kept when the loop stopped early too: a stopped arm is scored over the steps it reached.
    if let Some(est) = estimator.as_dyn() {
        result.estimates = Some(est.estimates());
        result.trust = Some(monitor.trust().clone());
    }
    if let AnyEstimator::Sequential(s) = &estimator {
        result.step_times = Some(s.step_times());
        result.reidentifications = s.reidentifications().to_vec();
    }
    outcome
}

/// The loop itself, from t = 0 to the arm's end or the first error.
fn simulate(
    spec: &ArmSpec,
    plant: &mut FmuPlant,
    controllers: &mut Controllers,
    (estimator, monitor): (&mut AnyEstimator, &mut Monitor),
    truth: &Truth,
    result: &mut ArmResult,
    progress: &mut impl FnMut(f64),
) -> Result<(), String> {
    let mut y = plant.measure().map_err(|e| e.to_string())?;
    result.initial_measurement = y;
    let mut estimates = estimator.as_dyn().map(|e| e.estimates());
    let mut i_b_old = 0.0;
    let mut trust = "";
    let mut t = 0.0;
    // Communication points t = t_segment + n·T_s (multiplied, not accumulated), restarted when
    // the sample time changes.
    let (mut segment_t0, mut segment_n, mut segment_ts) = (0.0, 0u64, f64::NAN);
    let mut last_progress = 0.0;
    while t < spec.duration_s - 1e-9 {
        // u = controller.step(y, x̂)
        let (name, mpc) = controllers.pick(estimates.map(|e| e.step));
        let ts = mpc.sample_time();
        if ts != segment_ts {
            (segment_t0, segment_n, segment_ts) = (t, 0, ts);
        }
        let t_next = (segment_t0 + (segment_n + 1) as f64 * ts).min(spec.duration_s);
        let h = t_next - t;
        let limits = mpc.params().limits.clone();
        let r_s_pack = match estimates {
            Some(e) if spec.feed_back_r_s && e.t.is_finite() => spec.r_s_cell_to_pack * e.r_s_hat,
            _ => limits.r_s,
        };
        let p_demand_kw = spec.demand.at(t);
        let input = crate::control::ControllerInput {
            t,
            p_demand_kw,
            soc_b: y.soc_b,
            v_sc: y.v_sc,
            r_s_hat: r_s_pack,
        };
        let decision = mpc
            .step(&input)
            .map_err(|e| format!("controller at t = {t} s: {e}"))?;
        let c = decision.command;
        let i_sc = if spec.power_tracking {
            track(&TrackingInput {
                p_demand_kw,
                i_b_new: c.i_b_applied,
                i_b_old,
                v_b_measured: y.v_b,
                r_s_pack,
                v_sc: y.v_sc,
                h,
                ..TrackingInput::for_limits(&limits)
            })
        } else {
            c.i_sc
        };
        plant
            .set_inputs(c.i_b_applied, i_sc)
            .map_err(|e| e.to_string())?;
        let before = plant.measure().map_err(|e| e.to_string())?;
        // x̂ = estimator.step(y)
        if let Some(est) = estimator.as_dyn() {
            let m = Measurement {
                t,
                i_cell: before.i_cell,
                v_cell: before.v_cell,
            };
            let e = monitor
                .update(est, &m)
                .map_err(|e| format!("estimator at t = {t} s: {e}"))?;
            estimates = Some(e);
            trust = monitor.status(t);
        }
        // y = plant.step(u)
        plant.do_step(h).map_err(|e| e.to_string())?;
        y = plant.measure().map_err(|e| e.to_string())?;
        i_b_old = c.i_b_applied;
        let interval = Interval {
            t,
            h,
            p_demand_kw,
            i_sc,
            before: &before,
            after: &y,
        };
        result.samples.push(sample(
            &interval,
            name,
            &decision,
            (estimates, trust),
            truth,
        ));
        result.final_measurement = y;
        segment_n += 1;
        t = t_next;
        if t - last_progress >= 10.0 {
            progress(t);
            last_progress = t;
        }
    }
    progress(t);
    Ok(())
}

/// One control interval `[t, t + h)`: the plant before and after it.
struct Interval<'a> {
    t: f64,
    h: f64,
    p_demand_kw: f64,
    i_sc: f64,
    before: &'a PlantMeasurement,
    after: &'a PlantMeasurement,
}

/// The recorded sample of an interval: mean powers from the FMU's energy meters (exact), the
/// truth of the cell's parameters (the RC pair scaled with the resistance drift), the estimates.
fn sample(
    iv: &Interval,
    controller: &'static str,
    decision: &Decision,
    (estimates, trust): (Option<Estimates>, &'static str),
    truth: &Truth,
) -> Sample {
    let (before, y, h, i_sc) = (iv.before, iv.after, iv.h, iv.i_sc);
    let p_delivered_kw = (y.e_delivered - before.e_delivered) / h;
    let p_sc_kw = (y.e_sc_internal - before.e_sc_internal) / h - truth.r_sc * i_sc * i_sc / 1000.0;
    let unmet_kw = if iv.p_demand_kw >= 0.0 {
        (iv.p_demand_kw - p_delivered_kw).max(0.0)
    } else {
        (p_delivered_kw - iv.p_demand_kw).max(0.0)
    };
    let growth = before.r_s_cell_actual / truth.r_s_cell_0;
    let c = decision.command;
    let e = estimates;
    Sample {
        t: iv.t,
        h,
        controller,
        p_demand_kw: iv.p_demand_kw,
        i_b_base: c.i_b_base,
        i_ex: c.i_ex_amplitude,
        i_b: c.i_b_applied,
        i_sc_planned: c.i_sc,
        i_sc,
        p_b_kw: p_delivered_kw - p_sc_kw,
        p_sc_kw,
        p_delivered_kw,
        unmet_kw,
        soc_b: before.soc_b,
        soc_sc: before.soc_sc,
        v_sc: before.v_sc,
        v_b: before.v_b,
        i_cell: before.i_cell,
        v_cell: before.v_cell,
        soc_cell: before.soc_cell,
        r_s_cell: before.r_s_cell_actual,
        r_t_cell: truth.r_t_cell_0 * growth,
        tau_cell: truth.tau_cell,
        q_cell_ah: before.q_cell_actual,
        estimator_step: e.map(|e| e.step),
        r_s_hat: e.map_or(f64::NAN, |e| e.r_s_hat),
        r_t_hat: e.map_or(f64::NAN, |e| e.r_t_hat),
        tau_hat: e.map_or(f64::NAN, |e| e.tau_hat),
        soc_hat: e.map_or(f64::NAN, |e| e.soc_hat),
        q_hat_ah: e.map_or(f64::NAN, |e| e.q_hat_ah),
        voltage_error_v: e.map_or(f64::NAN, |e| e.voltage_error_v),
        solver_status: format!("{:?}", decision.diagnostics.status),
        solve_path: decision.diagnostics.path.name().into(),
        polish: polish_name(decision),
        iterations: decision.diagnostics.iterations,
        solve_time_us: decision.diagnostics.solve_time_us,
        fallback: fallback_name(decision),
        e_loss_kj: before.e_loss,
        voltage_error_var_v2: e.map_or(f64::NAN, |e| e.voltage_error_var_v2),
        trust,
    }
}
