//! From the arms of an experiment to the paper's tables and figures: `summary.json`, the PNG
//! figures (Figs. 3–7 and 9–11) and `report.md`, which puts the paper's numbers beside ours.

use std::fmt::Write as _;
use std::path::Path;

use serde::Serialize;

use crate::runner::config::RunConfig;
use crate::runner::preflight::Preflight;
use crate::runner::{ArmResult, ArmSpec, Sample};
use crate::scenario::DemandProfile;

use super::metrics::{self, EnergySummary, SolverSummary, Window};
use super::plot::{Panel, Series, figure};
use super::spectrum::amplitude_spectrum;

/// The paper's headline numbers (Sec. IV).
pub mod paper {
    pub const ENERGY_MPC_MINUS_KJ: f64 = 9899.76;
    pub const ENERGY_MPC_PLUS_0P5_KJ: f64 = 9940.83;
    pub const ENERGY_MPC_PLUS_0P05_KJ: f64 = 9936.85;
    pub const RS_RMS_MPC_MINUS_MOHM: f64 = 12.5;
    pub const RS_RMS_MPC_PLUS_MOHM: f64 = 6.58;
    pub const SOC_ERROR_MPC_MINUS: f64 = 0.009;
    pub const SOC_ERROR_MPC_PLUS_BOUND: f64 = 0.005;
    pub const RS_CONVERGENCE_S: f64 = 200.0;
    pub const RC_CONVERGENCE_S: f64 = 50.0;
    pub const Q_CONVERGENCE_S: f64 = 150.0;
}

#[derive(Debug, Clone, Serialize)]
pub struct ArmSummary {
    pub name: String,
    pub duration_s: f64,
    pub wall_time_s: f64,
    pub error: Option<String>,
    pub energy: EnergySummary,
    pub solver: SolverSummary,
}

#[derive(Debug, Clone, Serialize)]
pub struct Identification {
    /// Windows: step 1 (R_s), step 2 (R_t, τ), step 3 (SoC, Q), from the SIC sequence; the
    /// baseline is scored over the same windows.
    pub window_rs: Window,
    pub window_rc: Window,
    pub window_soc: Window,
    pub rs_rms_mohm: f64,
    /// Over the second half of the R_s window (after the convergence from the initial guess).
    pub rs_rms_second_half_mohm: f64,
    pub rs_final_error_mohm: f64,
    pub rt_rms_mohm: f64,
    pub rt_final_error_mohm: f64,
    pub tau_rms_s: f64,
    pub tau_final_error_s: f64,
    pub soc_rms: f64,
    pub soc_final_error: f64,
    pub q_final_error_ah: f64,
    pub voltage_error_rms_mv: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub config_name: String,
    pub arms: Vec<ArmSummary>,
    pub energy_increase_0p5hz_percent: f64,
    pub energy_increase_0p05hz_percent: f64,
    /// What the injection alone costs, on equal delivered energy: the extra losses of MPC+ over
    /// MPC− with the same T_s and λ1, in % of that MPC−'s internal energy. (Internal energy
    /// alone would mislead: the injection takes battery headroom at the peaks, so MPC+ delivers
    /// a little less and draws a little less.)
    pub injection_cost_0p5hz_percent: f64,
    pub injection_cost_0p05hz_percent: f64,
    pub sic: Identification,
    pub baseline: Identification,
    pub step_times: Option<crate::estimation::sequencer::StepTimes>,
    /// Amplitude of the battery current at the injection frequencies in the SIC run's step
    /// windows (A), of the same in a reference arm without injection over the same window
    /// (`mpc-minus-0.2s` for 0.5 Hz, `baseline` for 0.05 Hz), the line the injection adds
    /// (modulus of the difference of complex amplitudes), and the mean commanded `I_ex`.
    pub injected_amplitude_0p5hz_a: f64,
    pub injected_amplitude_0p05hz_a: f64,
    pub reference_amplitude_0p5hz_a: f64,
    pub reference_amplitude_0p05hz_a: f64,
    pub line_added_0p5hz_a: f64,
    pub line_added_0p05hz_a: f64,
    pub mean_i_ex_0p5hz_a: f64,
    pub mean_i_ex_0p05hz_a: f64,
    /// The pre-flight check's bound and what the longest arms drew.
    pub preflight: PreflightVsRun,
}

/// The charge the pre-flight check said the run needs, beside what the `sic` and `baseline`
/// arms drew (pack: `q_b_pack (SoC_b,start − min SoC_b)`; cell the same with its own values).
#[derive(Debug, Clone, Serialize)]
pub struct PreflightVsRun {
    pub check: Preflight,
    pub drawn: Vec<Drawn>,
}

#[derive(Debug, Clone, Serialize)]
pub struct Drawn {
    pub arm: String,
    pub pack_ah: f64,
    pub cell_ah: f64,
    pub soc_cell_min: f64,
}

fn drawn(arm: &str, r: &ArmResult, check: &Preflight) -> Drawn {
    let end = &r.final_measurement;
    let states = r.samples.iter().map(|s| (s.soc_b, s.soc_cell));
    let (soc_b_min, soc_cell_min) = states
        .chain([(end.soc_b, end.soc_cell)])
        .fold((f64::INFINITY, f64::INFINITY), |(b, c), (x, y)| {
            (b.min(x), c.min(y))
        });
    Drawn {
        arm: arm.into(),
        pack_ah: check.pack.capacity_ah * (check.pack.soc_start - soc_b_min) / check.pack.eta,
        cell_ah: check.cell.capacity_ah * (check.cell.soc_start - soc_cell_min) / check.cell.eta,
        soc_cell_min,
    }
}

fn arm<'a>(
    specs: &'a [ArmSpec],
    results: &'a [ArmResult],
    name: &str,
) -> (&'a ArmSpec, &'a ArmResult) {
    let k = specs
        .iter()
        .position(|s| s.name == name)
        .expect("arm present");
    (&specs[k], &results[k])
}

fn identification(samples: &[Sample], w_rs: Window, w_rc: Window, w_soc: Window) -> Identification {
    let rs = |s: &Sample| (s.r_s_hat, s.r_s_cell);
    let rt = |s: &Sample| (s.r_t_hat, s.r_t_cell);
    let tau = |s: &Sample| (s.tau_hat, s.tau_cell);
    let soc = |s: &Sample| (s.soc_hat, s.soc_cell);
    let q = |s: &Sample| (s.q_hat_ah, s.q_cell_ah);
    let second_half = Window {
        from_s: 0.5 * (w_rs.from_s + w_rs.to_s),
        to_s: w_rs.to_s,
    };
    let v_err = metrics::rms_error(samples, w_soc, |s| (s.voltage_error_v, 0.0));
    Identification {
        window_rs: w_rs,
        window_rc: w_rc,
        window_soc: w_soc,
        rs_rms_mohm: 1e3 * metrics::rms_error(samples, w_rs, rs),
        rs_rms_second_half_mohm: 1e3 * metrics::rms_error(samples, second_half, rs),
        rs_final_error_mohm: 1e3 * metrics::final_error(samples, w_rs, rs),
        rt_rms_mohm: 1e3 * metrics::rms_error(samples, w_rc, rt),
        rt_final_error_mohm: 1e3 * metrics::final_error(samples, w_rc, rt),
        tau_rms_s: metrics::rms_error(samples, w_rc, tau),
        tau_final_error_s: metrics::final_error(samples, w_rc, tau),
        soc_rms: metrics::rms_error(samples, w_soc, soc),
        soc_final_error: metrics::final_error(samples, w_soc, soc),
        q_final_error_ah: metrics::final_error(samples, w_soc, q),
        voltage_error_rms_mv: 1e3 * v_err,
    }
}

pub fn summarize(
    cfg: &RunConfig,
    specs: &[ArmSpec],
    results: &[ArmResult],
    check: &Preflight,
) -> Summary {
    let arms: Vec<ArmSummary> = specs
        .iter()
        .zip(results)
        .map(|(s, r)| ArmSummary {
            name: s.name.clone(),
            duration_s: r.samples.last().map_or(0.0, |x| x.t + x.h),
            wall_time_s: r.wall_time_s,
            error: r.error.clone(),
            energy: metrics::energy(r),
            solver: metrics::solver(r),
        })
        .collect();
    let e = |name: &str| {
        arms.iter()
            .find(|a| a.name == name)
            .map_or(f64::NAN, |a| a.energy.internal_kj)
    };
    let loss = |name: &str| {
        arms.iter()
            .find(|a| a.name == name)
            .map_or(f64::NAN, |a| a.energy.loss_kj)
    };
    let base = e("mpc-minus");
    let (_, sic) = arm(specs, results, "sic");
    let (_, baseline) = arm(specs, results, "baseline");
    let (_, ref_0p5) = arm(specs, results, "mpc-minus-0.2s");
    let end = sic.samples.last().map_or(0.0, |s| s.t + s.h);
    let times = sic.step_times;
    let t2 = times.and_then(|t| t.step2_start).unwrap_or(end);
    let t3 = times.and_then(|t| t.step3_start).unwrap_or(end);
    let (w_rs, w_rc, w_soc) = (
        Window {
            from_s: 0.0,
            to_s: t2,
        },
        Window {
            from_s: t2,
            to_s: t3,
        },
        Window {
            from_s: t3,
            to_s: end,
        },
    );
    Summary {
        config_name: cfg.name.clone(),
        energy_increase_0p5hz_percent: 100.0 * (e("mpc-plus-0.5hz") / base - 1.0),
        energy_increase_0p05hz_percent: 100.0 * (e("mpc-plus-0.05hz") / base - 1.0),
        injection_cost_0p5hz_percent: 100.0 * (loss("mpc-plus-0.5hz") - loss("mpc-minus-0.2s"))
            / e("mpc-minus-0.2s"),
        injection_cost_0p05hz_percent: 100.0 * (loss("mpc-plus-0.05hz") - loss("mpc-minus")) / base,
        sic: identification(&sic.samples, w_rs, w_rc, w_soc),
        baseline: identification(&baseline.samples, w_rs, w_rc, w_soc),
        step_times: times,
        injected_amplitude_0p5hz_a: metrics::injected_amplitude(&sic.samples, w_rs, 0.5),
        injected_amplitude_0p05hz_a: metrics::injected_amplitude(&sic.samples, w_rc, 0.05),
        reference_amplitude_0p5hz_a: metrics::injected_amplitude(&ref_0p5.samples, w_rs, 0.5),
        reference_amplitude_0p05hz_a: metrics::injected_amplitude(&baseline.samples, w_rc, 0.05),
        line_added_0p5hz_a: metrics::line_added(&sic.samples, &ref_0p5.samples, w_rs, 0.5),
        line_added_0p05hz_a: metrics::line_added(&sic.samples, &baseline.samples, w_rc, 0.05),
        mean_i_ex_0p5hz_a: metrics::mean_i_ex(&sic.samples, w_rs),
        mean_i_ex_0p05hz_a: metrics::mean_i_ex(&sic.samples, w_rc),
        preflight: PreflightVsRun {
            check: check.clone(),
            drawn: vec![drawn("sic", sic, check), drawn("baseline", baseline, check)],
        },
        arms,
    }
}

fn pct(ours: f64, paper: f64) -> String {
    format!("{:+.1} %", 100.0 * (ours / paper - 1.0))
}

/// The Markdown report.
pub fn markdown(cfg: &RunConfig, s: &Summary) -> String {
    let mut m = String::new();
    let a = |name: &str| s.arms.iter().find(|x| x.name == name);
    let e = |name: &str| a(name).map_or(f64::NAN, |x| x.energy.internal_kj);
    let _ = writeln!(m, "# hess-sic: the paper's results, regenerated\n");
    let _ = writeln!(
        m,
        "Configuration `{}`: cycle `{}`, {} cycle(s) for the identification runs, seed {}, cell-voltage noise {} V.\n",
        cfg.name,
        cfg.scenario.cycle,
        cfg.scenario.cycles,
        cfg.plant.seed,
        cfg.plant
            .parameters
            .get("v_cell_noise_std")
            .copied()
            .unwrap_or(0.005)
    );
    let _ = writeln!(m, "## Headline results\n");
    let _ = writeln!(
        m,
        "| result | paper | ours | difference |\n|---|---|---|---|"
    );
    let row = |m: &mut String, what: &str, paper: String, ours: String, diff: String| {
        let _ = writeln!(m, "| {what} | {paper} | {ours} | {diff} |");
    };
    for (what, arm, paper_kj) in [
        (
            "HESS energy, MPC− (kJ, one cycle)",
            "mpc-minus",
            paper::ENERGY_MPC_MINUS_KJ,
        ),
        (
            "HESS energy, MPC+ 0.5 Hz (kJ)",
            "mpc-plus-0.5hz",
            paper::ENERGY_MPC_PLUS_0P5_KJ,
        ),
        (
            "HESS energy, MPC+ 0.05 Hz (kJ)",
            "mpc-plus-0.05hz",
            paper::ENERGY_MPC_PLUS_0P05_KJ,
        ),
    ] {
        row(
            &mut m,
            what,
            format!("{paper_kj:.2}"),
            format!("{:.2}", e(arm)),
            pct(e(arm), paper_kj),
        );
    }
    row(
        &mut m,
        "energy increase MPC+ 0.5 Hz vs MPC−",
        "0.41 %".into(),
        format!("{:.2} %", s.energy_increase_0p5hz_percent),
        format!("{:+.2} points", s.energy_increase_0p5hz_percent - 0.41),
    );
    row(
        &mut m,
        "energy increase MPC+ 0.05 Hz vs MPC−",
        "0.37 %".into(),
        format!("{:.2} %", s.energy_increase_0p05hz_percent),
        format!("{:+.2} points", s.energy_increase_0p05hz_percent - 0.37),
    );
    row(
        &mut m,
        "extra losses from the injection alone, 0.5 Hz (vs MPC− at T_s 0.2 s, λ1 20; % of energy)",
        "not reported".into(),
        format!("{:.3} %", s.injection_cost_0p5hz_percent),
        String::new(),
    );
    row(
        &mut m,
        "extra losses from the injection alone, 0.05 Hz (vs MPC−; % of energy)",
        "not reported".into(),
        format!("{:.3} %", s.injection_cost_0p05hz_percent),
        String::new(),
    );
    row(
        &mut m,
        "R_s RMS error, MPC− + multi-scale EKF (mΩ)",
        format!("{:.2}", paper::RS_RMS_MPC_MINUS_MOHM),
        format!("{:.2}", s.baseline.rs_rms_mohm),
        pct(s.baseline.rs_rms_mohm, paper::RS_RMS_MPC_MINUS_MOHM),
    );
    row(
        &mut m,
        "R_s RMS error, MPC+ + sequential (mΩ)",
        format!("{:.2} (I_ex = 1 A)", paper::RS_RMS_MPC_PLUS_MOHM),
        format!("{:.2} (I_ex optimised in [5, 10] A)", s.sic.rs_rms_mohm),
        pct(s.sic.rs_rms_mohm, paper::RS_RMS_MPC_PLUS_MOHM),
    );
    let red = 100.0 * (1.0 - s.sic.rs_rms_mohm / s.baseline.rs_rms_mohm);
    row(
        &mut m,
        "R_s RMS error reduction, MPC+ vs MPC−",
        "47.4 %".into(),
        format!("{red:.1} %"),
        format!("{:+.1} points", red - 47.4),
    );
    row(
        &mut m,
        "SoC error, MPC− + multi-scale EKF",
        "0.9 % (static)".into(),
        format!(
            "{:.2} % (final), {:.2} % RMS",
            100.0 * s.baseline.soc_final_error.abs(),
            100.0 * s.baseline.soc_rms
        ),
        String::new(),
    );
    row(
        &mut m,
        "SoC error, MPC+ + sequential",
        "< 0.5 %".into(),
        format!(
            "{:.2} % (final), {:.2} % RMS",
            100.0 * s.sic.soc_final_error.abs(),
            100.0 * s.sic.soc_rms
        ),
        String::new(),
    );
    let conv = |x: Option<f64>, start: Option<f64>| match (x, start) {
        (Some(c), Some(s0)) => format!("{:.0} s", c - s0),
        _ => "not converged".into(),
    };
    if let Some(t) = s.step_times {
        row(
            &mut m,
            "convergence of R_s (step 1)",
            format!("≈ {:.0} s", paper::RS_CONVERGENCE_S),
            conv(t.step1_converged, t.step1_start),
            String::new(),
        );
        row(
            &mut m,
            "convergence of R_t, τ (step 2)",
            format!("≈ {:.0} s", paper::RC_CONVERGENCE_S),
            conv(t.step2_converged, t.step2_start),
            String::new(),
        );
        row(
            &mut m,
            "convergence of Q (step 3)",
            format!("≈ {:.0} s", paper::Q_CONVERGENCE_S),
            conv(t.step3_converged, t.step3_start),
            String::new(),
        );
    }
    for name in [
        "mpc-minus",
        "mpc-plus-0.5hz",
        "mpc-plus-0.05hz",
        "sic",
        "baseline",
    ] {
        if let Some(x) = a(name) {
            row(
                &mut m,
                &format!("unmet demand, {name} (kJ)"),
                "≈ 0 (\"accurately followed\")".into(),
                format!(
                    "{:.1} of {:.0} kJ demand",
                    x.energy.unmet_kj, x.energy.demand_kj
                ),
                String::new(),
            );
        }
    }
    row(
        &mut m,
        "injected line in i_b at 0.5 Hz (A)",
        "present (Fig. 7b)".into(),
        format!(
            "{:.2} (without injection: {:.2}; line added {:.2} for a mean I_ex of {:.2})",
            s.injected_amplitude_0p5hz_a,
            s.reference_amplitude_0p5hz_a,
            s.line_added_0p5hz_a,
            s.mean_i_ex_0p5hz_a
        ),
        String::new(),
    );
    row(
        &mut m,
        "injected line in i_b at 0.05 Hz (A)",
        "present (Fig. 7c)".into(),
        format!(
            "{:.2} (without injection: {:.2}; line added {:.2} for a mean I_ex of {:.2})",
            s.injected_amplitude_0p05hz_a,
            s.reference_amplitude_0p05hz_a,
            s.line_added_0p05hz_a,
            s.mean_i_ex_0p05hz_a
        ),
        String::new(),
    );

    let _ = writeln!(m, "\n## Energy per arm\n");
    let _ = writeln!(
        m,
        "| arm | duration (s) | internal (kJ) | battery (kJ) | SC (kJ) | delivered (kJ) | losses (kJ) | unmet (kJ) | SoC_SC start → end | median / p99 solve (µs) | warm path (%) | polish rejected | fallbacks | wall (s) | error |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for x in &s.arms {
        let en = &x.energy;
        let _ = writeln!(
            m,
            "| {} | {:.0} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.3} → {:.3} | {:.0} / {:.0} | {:.1} | {} | {} | {:.1} | {} |",
            x.name,
            x.duration_s,
            en.internal_kj,
            en.battery_internal_kj,
            en.sc_internal_kj,
            en.delivered_kj,
            en.loss_kj,
            en.unmet_kj,
            en.soc_sc_start,
            en.soc_sc_end,
            x.solver.median_solve_us,
            x.solver.p99_solve_us,
            100.0 * x.solver.warm_path_steps as f64 / x.solver.solves.max(1) as f64,
            x.solver.polish_rejected,
            x.solver.fallbacks,
            x.wall_time_s,
            x.error.clone().unwrap_or_default()
        );
    }
    let _ = writeln!(m, "\n## Identification (monitored cell)\n");
    let _ = writeln!(
        m,
        "Windows (from the SIC sequence; the baseline is scored over the same): R_s over [{:.0}, {:.0}) s, R_t and τ over [{:.0}, {:.0}) s, SoC and Q over [{:.0}, {:.0}) s. RMS errors include the convergence from the initial guess.\n",
        s.sic.window_rs.from_s,
        s.sic.window_rs.to_s,
        s.sic.window_rc.from_s,
        s.sic.window_rc.to_s,
        s.sic.window_soc.from_s,
        s.sic.window_soc.to_s
    );
    let _ = writeln!(
        m,
        "| estimate | SIC (MPC+ / sequential) | baseline (MPC− / multi-scale EKF) |\n|---|---|---|"
    );
    let pair = |m: &mut String, what: &str, a: f64, b: f64, unit: &str| {
        let _ = writeln!(m, "| {what} | {a:.3} {unit} | {b:.3} {unit} |");
    };
    pair(
        &mut m,
        "R_s RMS error",
        s.sic.rs_rms_mohm,
        s.baseline.rs_rms_mohm,
        "mΩ",
    );
    pair(
        &mut m,
        "R_s RMS error, second half of the window",
        s.sic.rs_rms_second_half_mohm,
        s.baseline.rs_rms_second_half_mohm,
        "mΩ",
    );
    pair(
        &mut m,
        "R_s final error",
        s.sic.rs_final_error_mohm,
        s.baseline.rs_final_error_mohm,
        "mΩ",
    );
    pair(
        &mut m,
        "R_t RMS error",
        s.sic.rt_rms_mohm,
        s.baseline.rt_rms_mohm,
        "mΩ",
    );
    pair(
        &mut m,
        "R_t final error",
        s.sic.rt_final_error_mohm,
        s.baseline.rt_final_error_mohm,
        "mΩ",
    );
    pair(
        &mut m,
        "τ RMS error",
        s.sic.tau_rms_s,
        s.baseline.tau_rms_s,
        "s",
    );
    pair(
        &mut m,
        "τ final error",
        s.sic.tau_final_error_s,
        s.baseline.tau_final_error_s,
        "s",
    );
    pair(
        &mut m,
        "SoC RMS error",
        100.0 * s.sic.soc_rms,
        100.0 * s.baseline.soc_rms,
        "%",
    );
    pair(
        &mut m,
        "SoC final error",
        100.0 * s.sic.soc_final_error,
        100.0 * s.baseline.soc_final_error,
        "%",
    );
    pair(
        &mut m,
        "Q final error",
        s.sic.q_final_error_ah,
        s.baseline.q_final_error_ah,
        "Ah",
    );
    pair(
        &mut m,
        "terminal-voltage error RMS (step 3 window)",
        s.sic.voltage_error_rms_mv,
        s.baseline.voltage_error_rms_mv,
        "mV",
    );
    let _ = writeln!(m, "\n## Figures\n");
    for (f, what) in FIGURES {
        let _ = writeln!(m, "- `figures/{f}`: {what}");
    }
    let _ = writeln!(
        m,
        "\n## Estimator tuning (the same for both arms)\n\n```toml\n{}```",
        toml::to_string(&cfg.estimator).unwrap_or_default()
    );
    m
}

pub const FIGURES: [(&str, &str); 8] = [
    (
        "fig03_power_demand.png",
        "power demand of the bus cycle (paper Fig. 3)",
    ),
    (
        "fig04_power_split_mpc_minus.png",
        "power split and SoCs under MPC− (Fig. 4)",
    ),
    (
        "fig05_power_split_mpc_plus_0p5hz.png",
        "power split under MPC+ with 0.5 Hz injection (Fig. 5)",
    ),
    (
        "fig06_power_split_mpc_plus_0p05hz.png",
        "power split under MPC+ with 0.05 Hz injection (Fig. 6)",
    ),
    (
        "fig07_current_spectrum.png",
        "battery-current spectra: no injection, 0.5 Hz, 0.05 Hz (Fig. 7)",
    ),
    (
        "fig09_identification_sic.png",
        "estimates vs truth, MPC+ with the sequential algorithm (Fig. 9)",
    ),
    (
        "fig10_identification_baseline.png",
        "estimates vs truth, MPC− with the multi-scale EKF (Fig. 10)",
    ),
    (
        "fig11_voltage_error.png",
        "terminal-voltage prediction error, SIC vs baseline (Fig. 11)",
    ),
];

fn pts(samples: &[Sample], f: impl Fn(&Sample) -> f64) -> Vec<(f64, f64)> {
    samples
        .iter()
        .map(|s| (s.t, f(s)))
        .filter(|p| p.1.is_finite())
        .collect()
}

fn power_split(path: &Path, title: &str, r: &ArmResult) -> Result<(), String> {
    let s = &r.samples;
    figure(
        path,
        title,
        "time (s)",
        &[
            Panel::new(
                "power split",
                "power (kW)",
                vec![
                    Series::line("P_d", pts(s, |x| x.p_demand_kw)),
                    Series::line("P_b", pts(s, |x| x.p_b_kw)),
                    Series::line("P_SC", pts(s, |x| x.p_sc_kw)),
                ],
            ),
            Panel::new(
                "currents",
                "current (A)",
                vec![
                    Series::line("i_b", pts(s, |x| x.i_b)),
                    Series::line("i_SC", pts(s, |x| x.i_sc)),
                ],
            ),
            Panel::new(
                "states of charge",
                "SoC (%)",
                vec![
                    Series::line("SoC_b", pts(s, |x| 100.0 * x.soc_b)),
                    Series::line("SoC_SC", pts(s, |x| 100.0 * x.soc_sc)),
                ],
            ),
        ],
    )
}

fn identification_figure(path: &Path, title: &str, r: &ArmResult) -> Result<(), String> {
    let s = &r.samples;
    figure(
        path,
        title,
        "time (s)",
        &[
            Panel::new(
                "(a) ohmic resistance",
                "R_s (mΩ)",
                vec![
                    Series::line("estimate", pts(s, |x| 1e3 * x.r_s_hat)),
                    Series::reference("truth", pts(s, |x| 1e3 * x.r_s_cell)),
                ],
            ),
            Panel::new(
                "(b) RC pair",
                "R_t (mΩ), τ (s)",
                vec![
                    Series::line("R_t estimate", pts(s, |x| 1e3 * x.r_t_hat)),
                    Series::reference("R_t truth", pts(s, |x| 1e3 * x.r_t_cell)),
                    Series::line("τ estimate", pts(s, |x| x.tau_hat)),
                    Series::reference("τ truth", pts(s, |x| x.tau_cell)),
                ],
            ),
            Panel::new(
                "(c) state of charge",
                "SoC (%)",
                vec![
                    Series::line("estimate", pts(s, |x| 100.0 * x.soc_hat)),
                    Series::reference("truth", pts(s, |x| 100.0 * x.soc_cell)),
                ],
            ),
            // Clipped at twice the truth: the first step-3 updates can touch the 1/Q bound (Q = 20 Ah)
            // for a sample, which would otherwise flatten the whole panel.
            Panel::new(
                "(d) capacity",
                "Q (Ah)",
                vec![
                    Series::line("estimate", pts(s, |x| x.q_hat_ah.min(2.0 * x.q_cell_ah))),
                    Series::reference("truth", pts(s, |x| x.q_cell_ah)),
                ],
            ),
        ],
    )
}

/// Write summary.json, the figures and report.md into `out`.
pub fn write_report(
    out: &Path,
    cfg: &RunConfig,
    demand: &DemandProfile,
    specs: &[ArmSpec],
    results: &[ArmResult],
    check: &Preflight,
) -> Result<Summary, String> {
    let summary = summarize(cfg, specs, results, check);
    let io = |p: &Path, e: std::io::Error| format!("{}: {e}", p.display());
    let path = out.join("summary.json");
    std::fs::write(
        &path,
        serde_json::to_string_pretty(&summary).unwrap_or_default(),
    )
    .map_err(|e| io(&path, e))?;
    let figs = out.join("figures");
    std::fs::create_dir_all(&figs).map_err(|e| io(&figs, e))?;
    let d: Vec<(f64, f64)> = demand
        .p_kw
        .iter()
        .enumerate()
        .map(|(k, p)| (k as f64 * demand.dt, *p))
        .collect();
    figure(
        &figs.join(FIGURES[0].0),
        "Power demand",
        "time (s)",
        &[Panel::new(
            format!("{} cycle", cfg.scenario.cycle),
            "P_d (kW)",
            vec![Series::line("P_d", d)],
        )],
    )?;
    power_split(
        &figs.join(FIGURES[1].0),
        "MPC− (no injection)",
        arm(specs, results, "mpc-minus").1,
    )?;
    power_split(
        &figs.join(FIGURES[2].0),
        "MPC+ with 0.5 Hz injection",
        arm(specs, results, "mpc-plus-0.5hz").1,
    )?;
    power_split(
        &figs.join(FIGURES[3].0),
        "MPC+ with 0.05 Hz injection",
        arm(specs, results, "mpc-plus-0.05hz").1,
    )?;
    let spectrum = |name: &str| {
        let r = arm(specs, results, name).1;
        let x: Vec<f64> = r.samples.iter().map(|s| s.i_b).collect();
        let dt = r.samples.first().map_or(1.0, |s| s.h);
        amplitude_spectrum(&x, dt, 0.6)
    };
    figure(
        &figs.join(FIGURES[4].0),
        "Battery current spectrum",
        "frequency (Hz)",
        &[
            Panel::new(
                "(a) MPC−, no excitation",
                "|I_b| (A)",
                vec![Series::line("MPC−", spectrum("mpc-minus"))],
            ),
            Panel::new(
                "(b) MPC+, 0.5 Hz excitation",
                "|I_b| (A)",
                vec![Series::line("MPC+ 0.5 Hz", spectrum("mpc-plus-0.5hz"))],
            ),
            Panel::new(
                "(c) MPC+, 0.05 Hz excitation",
                "|I_b| (A)",
                vec![Series::line("MPC+ 0.05 Hz", spectrum("mpc-plus-0.05hz"))],
            ),
        ],
    )?;
    identification_figure(
        &figs.join(FIGURES[5].0),
        "SIC: MPC+ with the sequential algorithm",
        arm(specs, results, "sic").1,
    )?;
    identification_figure(
        &figs.join(FIGURES[6].0),
        "Baseline: MPC− with the multi-scale EKF",
        arm(specs, results, "baseline").1,
    )?;
    let verr = |name: &str| {
        pts(&arm(specs, results, name).1.samples, |x| {
            1e3 * x.voltage_error_v
        })
    };
    figure(
        &figs.join(FIGURES[7].0),
        "Terminal-voltage prediction error",
        "time (s)",
        &[
            Panel::new(
                "(a) MPC+ with the sequential algorithm (steps 1-2 in the high-passed domain)",
                "error (mV)",
                vec![Series::line("SIC", verr("sic"))],
            ),
            Panel::new(
                "(b) MPC− with the multi-scale EKF",
                "error (mV)",
                vec![Series::line("baseline", verr("baseline"))],
            ),
        ],
    )?;
    let path = out.join("report.md");
    std::fs::write(&path, markdown(cfg, &summary)).map_err(|e| io(&path, e))?;
    Ok(summary)
}
