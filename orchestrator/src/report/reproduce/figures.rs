//! The report's figures (the paper's Figs. 3–7 and 9–11) as PNG.

use std::path::Path;

use crate::runner::config::RunConfig;
use crate::runner::{ArmResult, ArmSpec, Sample};
use crate::scenario::DemandProfile;

use super::super::plot::{Panel, Series, figure};
use super::super::scores::arm;
use super::super::spectrum::amplitude_spectrum;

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

pub(super) fn pts(samples: &[Sample], f: impl Fn(&Sample) -> f64) -> Vec<(f64, f64)> {
    samples
        .iter()
        .map(|s| (s.t, f(s)))
        .filter(|p| p.1.is_finite())
        .collect()
}

pub(super) fn power_split(path: &Path, title: &str, r: &ArmResult) -> Result<(), String> {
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

pub(super) fn identification_figure(path: &Path, title: &str, r: &ArmResult) -> Result<(), String> {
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

/// Every figure of [`FIGURES`] into the folder `figs`.
pub(super) fn write_figures(
    figs: &Path,
    cfg: &RunConfig,
    demand: &DemandProfile,
    specs: &[ArmSpec],
    results: &[ArmResult],
) -> Result<(), String> {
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
            cfg.scenario_label(),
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
    Ok(())
}
