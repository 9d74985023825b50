//! The sweep's files: `sweep.csv` (every run), `sweep_summary.csv` (mean and 95 % interval per
//! noise level and point), `sweep.json`, the figures and `sweep.md`, also put into `report.md`
//! of the same folder when there is one. Everything is a function of the merged rows alone.

use std::fmt::Write as _;
use std::path::Path;

use serde::Serialize;

use super::figures;
use super::grid::RunKind;
use super::partial::{Merged, rows_to_csv};
use super::summary::{PointSummary, SweepSummary, summarize};
use crate::report::stats::{MeanCi, pm};

/// Marks the sweep's section in `report.md`, so that a new sweep replaces it.
const BEGIN: &str = "<!-- hess sweep: begin -->";
const END: &str = "<!-- hess sweep: end -->";

fn write_file(path: &Path, text: &str) -> Result<(), String> {
    std::fs::write(path, text).map_err(|e| format!("{}: {e}", path.display()))
}

#[derive(Serialize)]
struct SummaryRow {
    noise_level: f64,
    kind: RunKind,
    i_ex_a: f64,
    runs: usize,
    failed: usize,
    r_s_rms_mohm_mean: f64,
    r_s_rms_mohm_ci95: f64,
    r_s_rms_second_half_mohm_mean: f64,
    r_s_rms_second_half_mohm_ci95: f64,
    r_s_final_error_mohm_mean: f64,
    r_s_final_error_mohm_std: f64,
    r_s_bound_mohm_mean: f64,
    r_s_bound_alone_mohm_mean: f64,
    loss_kj_mean: f64,
    loss_kj_ci95: f64,
    internal_kj_mean: f64,
    internal_kj_ci95: f64,
    unmet_kj_mean: f64,
    unmet_kj_ci95: f64,
    line_0p5hz_a_mean: f64,
    r_t_rms_mohm_mean: f64,
    tau_rms_s_mean: f64,
}

fn summary_csv(s: &SweepSummary) -> Result<String, String> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for p in &s.points {
        w.serialize(SummaryRow {
            noise_level: p.noise_level,
            kind: p.kind,
            i_ex_a: p.i_ex_a,
            runs: p.runs,
            failed: p.failed,
            r_s_rms_mohm_mean: p.r_s_rms_mohm.mean,
            r_s_rms_mohm_ci95: p.r_s_rms_mohm.ci95,
            r_s_rms_second_half_mohm_mean: p.r_s_rms_second_half_mohm.mean,
            r_s_rms_second_half_mohm_ci95: p.r_s_rms_second_half_mohm.ci95,
            r_s_final_error_mohm_mean: p.r_s_final_error_mohm.mean,
            r_s_final_error_mohm_std: p.r_s_final_error_mohm.std,
            r_s_bound_mohm_mean: p.r_s_bound_mohm.mean,
            r_s_bound_alone_mohm_mean: p.r_s_bound_alone_mohm.mean,
            loss_kj_mean: p.loss_kj.mean,
            loss_kj_ci95: p.loss_kj.ci95,
            internal_kj_mean: p.internal_kj.mean,
            internal_kj_ci95: p.internal_kj.ci95,
            unmet_kj_mean: p.unmet_kj.mean,
            unmet_kj_ci95: p.unmet_kj.ci95,
            line_0p5hz_a_mean: p.line_0p5hz_a.mean,
            r_t_rms_mohm_mean: p.r_t_rms_mohm.mean,
            tau_rms_s_mean: p.tau_rms_s.mean,
        })
        .map_err(|e| e.to_string())?;
    }
    String::from_utf8(w.into_inner().map_err(|e| e.to_string())?).map_err(|e| e.to_string())
}

fn point_line(p: &PointSummary) -> String {
    let what = match p.kind {
        RunKind::MpcMinus => "MPC− (multi-scale EKF)".to_string(),
        RunKind::MpcPlus if p.i_ex_a == 0.0 => {
            "MPC+ I_ex = 0 A (no injection: the energy reference)".to_string()
        }
        RunKind::MpcPlus => format!("MPC+ I_ex = {} A", p.i_ex_a),
    };
    format!(
        "| {what} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
        pm(&p.r_s_rms_mohm, 2),
        pm(&p.r_s_rms_second_half_mohm, 2),
        pm(&p.r_s_final_error_mohm, 3),
        std_text(&p.r_s_final_error_mohm, 3),
        bound_text(p),
        pm(&p.loss_kj, 2),
        pm(&p.internal_kj, 1),
        pm(&p.unmet_kj, 2),
        line_text(p),
        if p.failed > 0 {
            format!("{} ({} failed)", p.runs, p.failed)
        } else {
            p.runs.to_string()
        }
    )
}

/// The injection's extra losses along the curve against I_ex = 0 at the same T_s and λ1 (the
/// MPC− point differs from MPC+ in both), when the grid has that point.
fn equal_terms(s: &SweepSummary, noise: f64) -> Option<String> {
    let curve: Vec<&PointSummary> = s
        .points
        .iter()
        .filter(|p| p.noise_level == noise && p.kind == RunKind::MpcPlus)
        .collect();
    let reference = curve.iter().find(|p| p.i_ex_a == 0.0)?;
    let extra: Vec<String> = curve
        .iter()
        .filter(|p| p.i_ex_a > 0.0)
        .map(|p| {
            format!(
                "{} A {:+.2} kJ",
                p.i_ex_a,
                p.loss_kj.mean - reference.loss_kj.mean
            )
        })
        .collect();
    Some(format!(
        "Energy on equal terms (the injection alone: extra losses over I_ex = 0, same T_s and λ1; \
         the MPC− point differs in both): {}.",
        extra.join(", ")
    ))
}

/// The Cramér–Rao bound on R_s and the spread across seeds as a multiple of it.
fn bound_text(p: &PointSummary) -> String {
    let (b, alone) = (p.r_s_bound_mohm.mean, p.r_s_bound_alone_mohm.mean);
    let spread = p.r_s_final_error_mohm.std;
    match (b.is_finite(), spread.is_finite()) {
        (true, true) => format!(
            "{b:.4} / {alone:.4} (spread {:.1}× / {:.1}×)",
            spread / b,
            spread / alone
        ),
        (true, false) => format!("{b:.4} / {alone:.4}"),
        _ => "— (singular: the run has no data on R_s)".into(),
    }
}

/// The seeds' standard deviation: the noise-limited spread of the estimate.
fn std_text(m: &MeanCi, digits: usize) -> String {
    if m.std.is_finite() {
        format!("{:.d$}", m.std, d = digits)
    } else {
        format!("n = {}, no spread", m.n)
    }
}

/// MPC− samples at 1 s, where 0.5 Hz is the Nyquist frequency: no line is measured there.
fn line_text(p: &PointSummary) -> String {
    match p.kind {
        RunKind::MpcMinus => "— (0.5 Hz is Nyquist at T_s = 1 s)".into(),
        RunKind::MpcPlus if p.line_0p5hz_a.mean.is_finite() => {
            format!("{:.2}", p.line_0p5hz_a.mean)
        }
        RunKind::MpcPlus => "no data".into(),
    }
}

fn knee_text(k: Option<f64>) -> String {
    k.map_or("none".into(), |v| format!("{v} A"))
}

pub fn markdown(s: &SweepSummary, figure_names: &[String]) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "## Trade-off: identification accuracy against energy\n");
    let _ = writeln!(
        md,
        "`hess sweep` ({}, config {}): MPC+ 0.5 Hz with I_ex fixed at {:?} A and the sequential \
         estimator held in step 1 (R_s from the 0.1 Hz high-passed signals; `[sequential_tuned]` \
         over `[estimator]` where the base has it), against MPC− with the multi-scale EKF \
         (`[baseline_tuned]` likewise: the tuned baseline); {} s per run from the same initial state; sensor noise {:?} × {} mV on \
         plant and estimator alike; seeds {:?} (the same noise realisation for every point of a \
         seed); R̂_s fed back to MPC+: {}. {} runs{}.\n",
        s.name,
        s.config_hash,
        s.i_ex_a,
        s.duration_s,
        s.noise_levels,
        s.nominal_noise_std_mv,
        s.seeds,
        if s.feed_back_r_s {
            "yes"
        } else {
            "no (nominal R_s: the energy differences come from the injection)"
        },
        s.runs,
        if s.failed_runs > 0 {
            format!(", {} stopped early (left out of the means)", s.failed_runs)
        } else {
            String::new()
        }
    );
    let _ = writeln!(
        md,
        "Mean ± 95 % interval over seeds (Student t, n − 1 degrees of freedom). R_s RMS error of \
         the monitored cell over the whole run (from the initial guess, as the paper's figures) \
         and over its second half; the final error and its standard deviation across seeds (the \
         spread the sensor noise leaves in the estimate) beside the Cramér–Rao bound (the \
         standard deviation of any unbiased R_s estimate from the run's cell current and \
         σ, every cell parameter and initial state unknown, and with the rest of the cell known; \
         `estimation/fisher.rs`), and that spread as a multiple of each; energy loss and internal energy from the FMU's meters; the \
         0.5 Hz line is the measured amplitude in the battery current.\n"
    );
    for &noise in &s.noise_levels {
        let _ = writeln!(md, "### {:.0} % noise\n", 100.0 * noise);
        let _ = writeln!(
            md,
            "| point | R_s RMS (mΩ) | R_s RMS 2nd half (mΩ) | R_s final error (mΩ) | its std across seeds (mΩ) | Cramér–Rao bound on R_s, all unknown / the rest known (mΩ) | loss (kJ) | internal (kJ) | unmet (kJ) | 0.5 Hz line (A) | runs |"
        );
        let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|");
        for p in s.points.iter().filter(|p| p.noise_level == noise) {
            let _ = writeln!(md, "{}", point_line(p));
        }
        let _ = writeln!(md);
        if let Some(line) = equal_terms(s, noise) {
            let _ = writeln!(md, "{line}\n");
        }
    }
    let _ = writeln!(md, "### Knee\n");
    let _ = writeln!(md, "Method: {}.\n", s.knee_method);
    let _ = writeln!(
        md,
        "| noise | knee (loss vs R_s RMS) | knee (I_ex vs R_s RMS) | knee (loss vs R_s RMS, 2nd half) | knee (loss vs the Cramér–Rao bound) | seeds whose own curve has the first knee |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|");
    for k in &s.knees {
        let _ = writeln!(
            md,
            "| {:.0} % | {} | {} | {} | {} | {:.0} % |",
            100.0 * k.noise_level,
            knee_text(k.knee_i_ex_a),
            knee_text(k.knee_vs_i_ex_a),
            knee_text(k.knee_second_half_i_ex_a),
            k.knee_bound_i_ex_a
                .map_or("none (flat: the bound hardly moves)".into(), |v| format!(
                    "{v} A"
                )),
            100.0 * k.seed_agreement
        );
    }
    let knees: Vec<String> = s.knees.iter().map(|k| knee_text(k.knee_i_ex_a)).collect();
    let _ = writeln!(
        md,
        "\nThe knee is {} across noise levels ({}); the paper finds 6 A at every level.\n",
        if s.knee_stable {
            "stable"
        } else {
            "not stable"
        },
        knees.join(", ")
    );
    let _ = writeln!(
        md,
        "Reading the curves: the whole-run RMS is dominated by the first seconds, while the \
         estimate still holds its initial guess, and the excitation gate \
         (`estimator.gating.min_current_rms_a` over `gating.window_s`) opens sooner the larger \
         I_ex is, in whole samples: hence its steps. The second half's RMS is the \
         noise-limited error; on a drive cycle the cycle's own current above \
         `step1.cutoff_hz` excites R_s as well, so it falls with I_ex only where the \
         injection dominates that current (a standstill demand shows the σ/I_ex law alone).\n"
    );
    for f in figure_names {
        let _ = writeln!(md, "![{f}]({f})");
    }
    md
}

/// Put the section into `report.md` if the folder has one, replacing an earlier sweep section.
fn update_report(out: &Path, md: &str) -> Result<(), String> {
    let path = out.join("report.md");
    if !path.is_file() {
        return Ok(());
    }
    let old = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let kept = match (old.find(BEGIN), old.find(END)) {
        (Some(b), Some(e)) if e > b => format!("{}{}", &old[..b], &old[e + END.len()..]),
        _ => old,
    };
    let text = format!("{}\n\n{BEGIN}\n{md}{END}\n", kept.trim_end());
    write_file(&path, &text)
}

/// Write every output of the merged sweep into `out`.
pub fn write_all(out: &Path, m: &Merged) -> Result<SweepSummary, String> {
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let s = summarize(m);
    write_file(&out.join("sweep.csv"), &rows_to_csv(&m.rows)?)?;
    write_file(&out.join("sweep_summary.csv"), &summary_csv(&s)?)?;
    let json = serde_json::json!({
        "summary": &s,
        "base_config_toml": &m.base_config_toml,
    });
    write_file(
        &out.join("sweep.json"),
        &serde_json::to_string_pretty(&json).map_err(|e| e.to_string())?,
    )?;
    let names = figures::write(out, &s)?;
    let md = markdown(&s, &names);
    write_file(&out.join("sweep.md"), &md)?;
    update_report(out, &md)?;
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_seed_says_it_has_no_interval() {
        assert_eq!(pm(&MeanCi::of([1.234]), 2), "1.23 (n = 1, no interval)");
        assert!(pm(&MeanCi::of([1.0, 2.0, 3.0]), 2).starts_with("2.00 ± "));
        assert!(!pm(&MeanCi::of([f64::NAN]), 2).contains("NaN"));
    }
}
