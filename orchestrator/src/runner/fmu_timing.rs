//! `hess run --timing fmu`: an arm run with the controller FMU's timing convention
//! (`digital.rs`), so that it agrees sample for sample with `HessSystem.ssp` under fmpy's SSP
//! master (or `hess simulate`).
//!
//! Differences from the default loop (`closed_loop.rs`, `--timing loop`):
//!
//! - **one-sample delay**: the measurements of sample k decide the command held over
//!   `[t_{k+1}, t_{k+2})` (the default loop applies it over `[t_k, t_{k+1})`);
//! - **measurements before the switch**: the controller sees the plant's outputs at `t_k` with the
//!   current of the interval that ends there (the master exchanges values after the steps), so
//!   the estimator pairs the cell voltage with the current that produced it, not with the next;
//! - **the first sample sees the master's initial connector values** (0, as fmpy's master), so
//!   the command is zero until `2 T_s`;
//! - the plant is stepped with a fixed communication step (`COMM_STEP`, 0.2 s: it divides both
//!   sample times), as in the system run, so its noise draws are the same.
//!
//! Each recorded [`Sample`] is one controller sample interval `[t_k, t_{k+1})`: the command
//! applied over it (decided at `t_{k-1}`), the demand over it, the mean powers over it, the state
//! at `t_k`, and the estimates and diagnostics of the decision applied.

use crate::control::{MpcParams, SolvePath};
use crate::estimation::EstimatorStep;

use super::closed_loop::{ArmResult, ArmSpec, ControllerPlan, EstimatorKind, Sample};
use super::config::ControllerConfig;
use super::digital::{Arm, DemandSource, DigitalConfig, DigitalController, DigitalInputs};
use super::plant::FmuPlant;

/// Communication step of the plant under this timing (s).
pub const COMM_STEP: f64 = 0.2;

/// The controller configuration of an arm (demand fed from the arm's profile).
pub fn digital_config(spec: &ArmSpec) -> Result<DigitalConfig, String> {
    let mut cfg = DigitalConfig::default();
    let set = |c: &mut ControllerConfig, p: &MpcParams| c.limits = p.limits.clone();
    cfg.arm = match (&spec.controllers, spec.estimator) {
        (ControllerPlan::BySequentialStep(p), EstimatorKind::Sequential) => {
            cfg.controller.mpc_plus_0p5hz = p[0].clone();
            cfg.controller.mpc_plus_0p05hz = p[1].clone();
            cfg.controller.mpc_minus = p[2].clone();
            set(&mut cfg.controller, &p[0]);
            Arm::Sic
        }
        (ControllerPlan::Fixed(p), EstimatorKind::MultiScale) => {
            cfg.controller.mpc_minus = (**p).clone();
            set(&mut cfg.controller, p);
            Arm::Baseline
        }
        (ControllerPlan::Fixed(p), EstimatorKind::None) => {
            set(&mut cfg.controller, p);
            let f = p.injection.f_hz();
            if f == 0.0 {
                cfg.controller.mpc_minus = (**p).clone();
                Arm::MpcMinus
            } else if (f - 0.5).abs() < 1e-9 {
                cfg.controller.mpc_plus_0p5hz = (**p).clone();
                Arm::MpcPlus0p5Hz
            } else if (f - 0.05).abs() < 1e-9 {
                cfg.controller.mpc_plus_0p05hz = (**p).clone();
                Arm::MpcPlus0p05Hz
            } else {
                return Err(format!(
                    "arm {}: an injection at {f} Hz has no controller-FMU arm",
                    spec.name
                ));
            }
        }
        _ => {
            return Err(format!(
                "arm {}: this controller/estimator pairing has no controller-FMU arm",
                spec.name
            ));
        }
    };
    cfg.demand_source = DemandSource::Input;
    cfg.power_tracking = spec.power_tracking;
    cfg.controller.r_s_cell_to_pack = spec.r_s_cell_to_pack;
    cfg.estimator = spec.estimator_config.clone();
    // The measurements are taken before the command changes (as in the system).
    cfg.estimator.model.current_held_before = true;
    Ok(cfg)
}

fn controller_name(code: i32) -> &'static str {
    match code {
        1 => "MPC-",
        2 => "MPC+ 0.5 Hz",
        3 => "MPC+ 0.05 Hz",
        4 => "MPC+",
        _ => "none",
    }
}

fn step_of(code: i32) -> Option<EstimatorStep> {
    match code {
        1 => Some(EstimatorStep::Step1Resistance),
        2 => Some(EstimatorStep::Step2RcPair),
        3 => Some(EstimatorStep::Step3SocCapacity),
        4 => Some(EstimatorStep::MultiScale),
        5 => Some(EstimatorStep::Joint),
        _ => None,
    }
}

/// Run one arm with the controller FMU's timing.
pub fn run_arm(spec: &ArmSpec, progress: impl FnMut(f64)) -> ArmResult {
    super::closed_loop::run_arm_with(spec, progress, run_loop)
}

fn run_loop(
    spec: &ArmSpec,
    plant: &mut FmuPlant,
    result: &mut ArmResult,
    progress: &mut impl FnMut(f64),
) -> Result<(), String> {
    let mut unit = DigitalController::new(digital_config(spec)?, 0.0)?;
    let r_s_cell_0 = plant.real("r_s_cell").map_err(|e| e.to_string())?;
    let r_t_cell_0 = plant.real("r_t_cell").map_err(|e| e.to_string())?;
    let tau_cell = plant.real("tau_cell").map_err(|e| e.to_string())?;
    let r_sc_plant = plant.real("r_sc").map_err(|e| e.to_string())?;
    let mut y = plant.measure().map_err(|e| e.to_string())?;
    result.initial_measurement = y;
    let mut first = true;
    let mut last_progress = 0.0;
    while plant.time() < spec.duration_s - 1e-9 {
        let t = unit.next_sample();
        // The measurements of this sample: the master's initial values (0) at the first.
        let m = if first {
            DigitalInputs::default()
        } else {
            DigitalInputs {
                p_demand_kw: 0.0,
                soc_b: y.soc_b,
                v_sc: y.v_sc,
                i_cell: y.i_cell,
                v_cell: y.v_cell,
                v_b: y.v_b,
            }
        };
        first = false;
        // The demand for this sample (the unit reads its input as the demand it plans for).
        let m = DigitalInputs {
            p_demand_kw: spec.demand.at(t),
            ..m
        };
        // The command out now (decided at the previous sample) is held over this interval.
        let applied = *unit.output();
        let _ = unit.decide(&m);
        let t_next = unit.next_sample().min(spec.duration_s);
        plant
            .set_inputs(applied.i_b, applied.i_sc)
            .map_err(|e| e.to_string())?;
        let before = plant.measure().map_err(|e| e.to_string())?;
        while plant.time() < t_next - 1e-7 {
            plant.do_step(COMM_STEP).map_err(|e| e.to_string())?;
        }
        unit.publish();
        y = plant.measure().map_err(|e| e.to_string())?;
        let h = plant.time() - t;
        let p_demand_kw = spec.demand.at(t);
        let p_delivered_kw = (y.e_delivered - before.e_delivered) / h;
        let p_sc_kw = (y.e_sc_internal - before.e_sc_internal) / h
            - r_sc_plant * applied.i_sc * applied.i_sc / 1000.0;
        let p_b_kw = p_delivered_kw - p_sc_kw;
        let unmet_kw = if p_demand_kw >= 0.0 {
            (p_demand_kw - p_delivered_kw).max(0.0)
        } else {
            (p_delivered_kw - p_demand_kw).max(0.0)
        };
        let growth = before.r_s_cell_actual / r_s_cell_0;
        let has_estimator = spec.estimator != EstimatorKind::None;
        let est = |x: f64| if has_estimator { x } else { f64::NAN };
        result.samples.push(Sample {
            t,
            h,
            controller: controller_name(applied.controller),
            p_demand_kw,
            i_b_base: applied.i_b_base,
            i_ex: applied.i_ex,
            i_b: applied.i_b,
            i_sc_planned: applied.i_sc_planned,
            i_sc: applied.i_sc,
            p_b_kw,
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
            r_t_cell: r_t_cell_0 * growth,
            tau_cell,
            q_cell_ah: before.q_cell_actual,
            estimator_step: step_of(applied.estimator_step),
            r_s_hat: est(applied.r_s_hat),
            r_t_hat: est(applied.r_t_hat),
            tau_hat: est(applied.tau_hat),
            soc_hat: est(applied.soc_hat),
            q_hat_ah: est(applied.q_hat_ah),
            voltage_error_v: est(applied.voltage_error_v),
            solver_status: format!("{}", applied.solver_status),
            solve_path: SolvePath::from_code(applied.solve_path)
                .map_or("none", SolvePath::name)
                .into(),
            polish: match applied.polish {
                1 => "certified".into(),
                2 => "rejected".into(),
                _ => "not_run".into(),
            },
            iterations: applied.iterations as u32,
            solve_time_us: applied.solve_time_us,
            fallback: match applied.fallback {
                1 => "previous_plan_shifted".into(),
                2 => "rule_based_split".into(),
                _ => String::new(),
            },
            e_loss_kj: before.e_loss,
            // The unit's outputs carry no innovation variance.
            voltage_error_var_v2: f64::NAN,
            trust: "",
        });
        result.final_measurement = y;
        if t - last_progress >= 10.0 {
            progress(t);
            last_progress = t;
        }
    }
    progress(plant.time());
    result.estimates = unit.estimates();
    result.step_times = unit.step_times();
    Ok(())
}
