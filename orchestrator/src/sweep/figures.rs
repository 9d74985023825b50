//! The trade-off figures (paper Figs. 12–13): energy loss against R_s RMS error, seed means with
//! 95 % intervals on both axes, one curve per noise level, the MPC− point of each level marked;
//! and R_s RMS error and energy loss against I_ex.

use std::path::Path;

use crate::report::plot::{LegendCorner, Panel, Series, figure};

use super::grid::RunKind;
use super::summary::{PointSummary, SweepSummary};

fn percent(level: f64) -> String {
    format!("{:.0} % noise", 100.0 * level)
}

fn curve(s: &SweepSummary, noise: f64) -> Vec<&PointSummary> {
    s.points
        .iter()
        .filter(|p| p.noise_level == noise && p.kind == RunKind::MpcPlus)
        .collect()
}

fn mpc_minus(s: &SweepSummary, noise: f64) -> Option<&PointSummary> {
    s.points
        .iter()
        .find(|p| p.noise_level == noise && p.kind == RunKind::MpcMinus)
}

/// Loss against R_s RMS error for the given noise levels (labels of I_ex on the first curve).
fn tradeoff_series(s: &SweepSummary, levels: &[(usize, f64)], label_points: bool) -> Vec<Series> {
    let mut series = Vec::new();
    for &(color, noise) in levels {
        let c = curve(s, noise);
        let pts = c
            .iter()
            .map(|p| (p.r_s_rms_mohm.mean, p.loss_kj.mean))
            .collect();
        let bars = c
            .iter()
            .map(|p| (p.r_s_rms_mohm.ci95, p.loss_kj.ci95))
            .collect();
        let mut line = Series::line(format!("MPC+ {}", percent(noise)), pts)
            .with_markers()
            .with_error_bars(bars)
            .with_color(color);
        if label_points {
            line = line.with_point_labels(c.iter().map(|p| format!("{} A", p.i_ex_a)).collect());
        }
        series.push(line);
        if let Some(m) = mpc_minus(s, noise) {
            series.push(
                Series::scatter(
                    format!("MPC− {}", percent(noise)),
                    vec![(m.r_s_rms_mohm.mean, m.loss_kj.mean)],
                )
                .with_error_bars(vec![(m.r_s_rms_mohm.ci95, m.loss_kj.ci95)])
                .with_color(color),
            );
        }
    }
    series
}

/// Write the figures into `out`; returns their file names.
pub fn write(out: &Path, s: &SweepSummary) -> Result<Vec<String>, String> {
    let mut names = Vec::new();
    let levels: Vec<(usize, f64)> = s.noise_levels.iter().copied().enumerate().collect();
    let seeds = format!("{} seeds, mean ± 95 %", s.seeds.len());
    let x_rs = "R_s RMS error (mΩ)";

    // Fig. 12: all noise levels on one set of axes.
    let name = "sweep_tradeoff.png".to_string();
    figure(
        &out.join(&name),
        &format!("Identification accuracy against energy loss ({seeds})"),
        x_rs,
        &[Panel::new(
            "energy loss against R_s RMS error, one curve per noise level",
            "energy loss (kJ)",
            tradeoff_series(s, &levels, levels.len() == 1),
        )
        // The curve lies low left, the MPC− points high right.
        .with_legend(LegendCorner::LowerRight)],
    )?;
    names.push(name);

    // Fig. 13: one panel per noise level, I_ex labelled; the MPC− point leaves the MPC+ curve
    // squeezed into a corner of the axes, so it gets its own figure (Fig. 12 shows it).
    let panels: Vec<Panel> = levels
        .iter()
        .map(|&(color, noise)| {
            let mut series = tradeoff_series(s, &[(color, noise)], true);
            series.truncate(1);
            Panel::new(
                format!("MPC+ 0.5 Hz, I_ex fixed, {}", percent(noise)),
                "energy loss (kJ)",
                series,
            )
        })
        .collect();
    let name = "sweep_tradeoff_by_noise.png".to_string();
    figure(
        &out.join(&name),
        &format!("Trade-off per noise level ({seeds})"),
        x_rs,
        &panels,
    )?;
    names.push(name);

    // Both numbers against I_ex.
    let against_i_ex = |f: fn(&PointSummary) -> (f64, f64)| -> Vec<Series> {
        levels
            .iter()
            .map(|&(color, noise)| {
                let c = curve(s, noise);
                Series::line(
                    format!("MPC+ {}", percent(noise)),
                    c.iter().map(|p| (p.i_ex_a, f(p).0)).collect(),
                )
                .with_markers()
                .with_error_bars(c.iter().map(|p| (0.0, f(p).1)).collect())
                .with_color(color)
            })
            .collect()
    };
    let name = "sweep_vs_i_ex.png".to_string();
    figure(
        &out.join(&name),
        &format!("R_s RMS error and energy loss against I_ex ({seeds})"),
        "I_ex (A)",
        &[
            Panel::new(
                "R_s RMS error over the run",
                "R_s RMS (mΩ)",
                against_i_ex(|p| (p.r_s_rms_mohm.mean, p.r_s_rms_mohm.ci95)),
            ),
            Panel::new(
                "energy loss over the run",
                "loss (kJ)",
                against_i_ex(|p| (p.loss_kj.mean, p.loss_kj.ci95)),
            )
            .with_legend(LegendCorner::UpperLeft),
        ],
    )?;
    names.push(name);
    Ok(names)
}
