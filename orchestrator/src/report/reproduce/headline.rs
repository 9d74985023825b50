//! The report's "Headline results" table: the paper's numbers beside ours.

use std::fmt::Write as _;

use crate::report::stats::pm;
use crate::runner::config::RunConfig;

use super::{Identification, Summary, fixed, paper, pct};
use crate::estimation::Method;
use crate::report::identification::{IdentificationStudy, StudyEntry};

fn row(m: &mut String, what: &str, paper: String, ours: String, diff: String) {
    let _ = writeln!(m, "| {what} | {paper} | {ours} | {diff} |");
}

fn points(ours: Option<f64>, paper: f64) -> String {
    ours.map_or(String::new(), |x| format!("{:+.2} points", x - paper))
}

/// The headline table.
pub(super) fn headline_section(m: &mut String, cfg: &RunConfig, s: &Summary) {
    let _ = writeln!(m, "## Headline results\n");
    let _ = writeln!(
        m,
        "| result | paper | ours | difference |\n|---|---|---|---|"
    );
    energy_rows(m, s);
    identification_rows(m, cfg, s);
    convergence_rows(m, s);
    unmet_and_injection_rows(m, s);
    if let Some(st) = &s.study {
        study_note(m, st);
    }
}

/// Energies per controller, their increase, and what the injection alone costs.
fn energy_rows(m: &mut String, s: &Summary) {
    let a = |name: &str| s.arms.iter().find(|x| x.name == name);
    for (what, name, paper_kj) in [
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
        let (ours, diff) = match a(name) {
            Some(x) if x.error.is_none() => (
                format!("{:.2}", x.energy.internal_kj),
                pct(x.energy.internal_kj, paper_kj),
            ),
            Some(x) => (
                format!(
                    "{:.2} over the {:.0} s it ran",
                    x.energy.internal_kj, x.duration_s
                ),
                String::new(),
            ),
            None => ("not run".into(), String::new()),
        };
        row(m, what, format!("{paper_kj:.2}"), ours, diff);
    }
    for (what, key, v, paper) in [
        (
            "energy increase MPC+ 0.5 Hz vs MPC−",
            "energy_increase_0p5hz_percent",
            s.energy_increase_0p5hz_percent,
            0.41,
        ),
        (
            "energy increase MPC+ 0.05 Hz vs MPC−",
            "energy_increase_0p05hz_percent",
            s.energy_increase_0p05hz_percent,
            0.37,
        ),
    ] {
        row(
            m,
            what,
            format!("{paper:.2} %"),
            s.show(key, v, |x| format!("{x:.2} %")),
            points(v, paper),
        );
    }
    for (what, key, v) in [
        (
            "extra losses from the injection alone, 0.5 Hz (vs MPC− at T_s 0.2 s, λ1 20; % of energy)",
            "injection_cost_0p5hz_percent",
            s.injection_cost_0p5hz_percent,
        ),
        (
            "extra losses from the injection alone, 0.05 Hz (vs MPC−; % of energy)",
            "injection_cost_0p05hz_percent",
            s.injection_cost_0p05hz_percent,
        ),
    ] {
        row(
            m,
            what,
            "not reported".into(),
            s.show(key, v, |x| format!("{x:.3} %")),
            String::new(),
        );
    }
}

/// R_s and SoC errors of the closed-loop arms, and the headline reduction.
fn identification_rows(m: &mut String, cfg: &RunConfig, s: &Summary) {
    let rel = |ours: Option<f64>, paper: f64| ours.map_or(String::new(), |x| pct(x, paper));
    row(
        m,
        "R_s RMS error, MPC− + multi-scale EKF (mΩ)",
        format!("{:.2}", paper::RS_RMS_MPC_MINUS_MOHM),
        s.show("baseline.rs_rms_mohm", s.baseline.rs_rms_mohm, fixed(2)),
        rel(s.baseline.rs_rms_mohm, paper::RS_RMS_MPC_MINUS_MOHM),
    );
    row(
        m,
        "R_s RMS error, MPC+ + sequential (mΩ)",
        format!("{:.2} (I_ex = 1 A)", paper::RS_RMS_MPC_PLUS_MOHM),
        s.show("sic.rs_rms_mohm", s.sic.rs_rms_mohm, |x| {
            format!("{x:.2} (I_ex optimised in [5, 10] A)")
        }),
        rel(s.sic.rs_rms_mohm, paper::RS_RMS_MPC_PLUS_MOHM),
    );
    if let Some(t) = &s.baseline_tuned {
        row(
            m,
            "R_s RMS error, MPC− + multi-scale EKF as tuned (mΩ)",
            "—".into(),
            s.show("baseline_tuned.rs_rms_mohm", t.rs_rms_mohm, fixed(2)),
            String::new(),
        );
    }
    reduction_row(m, cfg, s);
    soc_rows(m, s);
}

/// The R_s RMS error reduction against the strongest MPC− estimator of the identification study
/// (named), else against the best closed-loop baseline.
fn reduction_row(m: &mut String, cfg: &RunConfig, s: &Summary) {
    if let Some(b) = s.study.as_ref().and_then(|st| st.best_mpc_minus.as_ref()) {
        let n = b.rs_rms_reduction_percent.n;
        row(
            m,
            &format!(
                "R_s RMS error reduction, MPC+ + sequential vs the strongest MPC− estimator ({}{})",
                b.estimator,
                if b.tuned { ", tuned" } else { ", as described" }
            ),
            "47.4 % (vs the multi-scale EKF)".into(),
            format!("{} % ({n} seeds)", pm(&b.rs_rms_reduction_percent, 1)),
            points(Some(b.rs_rms_reduction_percent.mean), 47.4),
        );
        return;
    }
    // Against the best baseline we have (the tuned one where the configuration has it), over
    // seeds where the run has them.
    let (reduction, over) = match s.across_seeds.as_ref() {
        Some(st) => {
            let r = st
                .rs_rms_reduction_vs_tuned_percent
                .unwrap_or(st.rs_rms_reduction_vs_described_percent);
            (
                Some(r.mean),
                format!("{} % ({} seeds)", pm(&r, 1), st.seeds.len()),
            )
        }
        None => {
            let best = s.baseline_tuned.as_ref().and_then(|t| t.rs_rms_mohm);
            let r = s
                .sic
                .rs_rms_mohm
                .zip(
                    best.into_iter()
                        .chain(s.baseline.rs_rms_mohm)
                        .reduce(f64::min),
                )
                .map(|(x, y)| 100.0 * (1.0 - x / y));
            let text = r.map_or("not reached (an R_s error above is missing)".into(), |r| {
                format!("{r:.1} % (seed {})", cfg.plant.seed)
            });
            (r, text)
        }
    };
    row(
        m,
        "R_s RMS error reduction, MPC+ vs MPC− (the tuned baseline where there is one)",
        "47.4 %".into(),
        over,
        points(reduction, 47.4),
    );
}

fn soc_rows(m: &mut String, s: &Summary) {
    let soc = |arm: &str, id: &Identification| {
        let fin = s.show(&format!("{arm}.soc_final_error"), id.soc_final_error, |x| {
            format!("{:.2} % (final)", 100.0 * x.abs())
        });
        let rms = s.show(&format!("{arm}.soc_rms"), id.soc_rms, |x| {
            format!("{:.2} % RMS", 100.0 * x)
        });
        if id.soc_final_error.is_none() && id.soc_rms.is_none() {
            fin
        } else {
            format!("{fin}, {rms}")
        }
    };
    row(
        m,
        "SoC error, MPC− + multi-scale EKF",
        "0.9 % (static)".into(),
        soc("baseline", &s.baseline),
        String::new(),
    );
    if let Some(t) = &s.baseline_tuned {
        row(
            m,
            "SoC error, MPC− + multi-scale EKF as tuned",
            "—".into(),
            soc("baseline_tuned", t),
            String::new(),
        );
    }
    row(
        m,
        "SoC error, MPC+ + sequential",
        "< 0.5 %".into(),
        soc("sic", &s.sic),
        String::new(),
    );
}

fn convergence_rows(m: &mut String, s: &Summary) {
    // Convergence, one definition for every arm: within ±5 % of the truth for good, from the
    // start of the parameter's window (the sequencer's own test, which decides the switch in
    // `convergence` mode, is in the step-times section).
    let tuned = s.baseline_tuned.as_ref();
    for (what, paper_s, key, field) in [
        (
            "convergence of R_s (step-1 window)",
            paper::RS_CONVERGENCE_S,
            "rs_convergence_s",
            (|i: &Identification| i.rs_convergence_s) as fn(&Identification) -> Option<f64>,
        ),
        (
            "convergence of R_t (step-2 window)",
            paper::RC_CONVERGENCE_S,
            "rt_convergence_s",
            |i| i.rt_convergence_s,
        ),
        (
            "convergence of τ (step-2 window)",
            paper::RC_CONVERGENCE_S,
            "tau_convergence_s",
            |i| i.tau_convergence_s,
        ),
        (
            "convergence of Q (step-3 window)",
            paper::Q_CONVERGENCE_S,
            "q_convergence_s",
            |i| i.q_convergence_s,
        ),
    ] {
        let secs = |arm: &str, id: &Identification| {
            s.show(&format!("{arm}.{key}"), field(id), |x| format!("{x:.1} s"))
        };
        row(
            m,
            &format!(
                "{what}, within ±5 % for good: SIC / baseline{}",
                if tuned.is_some() {
                    " / tuned baseline"
                } else {
                    ""
                }
            ),
            format!("≈ {paper_s:.0} s (SIC)"),
            format!(
                "{} / {}{}",
                secs("sic", &s.sic),
                secs("baseline", &s.baseline),
                tuned.map_or(String::new(), |t| format!(
                    " / {}",
                    secs("baseline_tuned", t)
                ))
            ),
            String::new(),
        );
    }
}

fn unmet_and_injection_rows(m: &mut String, s: &Summary) {
    let a = |name: &str| s.arms.iter().find(|x| x.name == name);
    for name in [
        "mpc-minus",
        "mpc-plus-0.5hz",
        "mpc-plus-0.05hz",
        "sic",
        "baseline",
    ] {
        if let Some(x) = a(name) {
            row(
                m,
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
    for (f, fig, injected, reference, added, mean) in [
        (
            "0.5",
            "7b",
            ("injected_amplitude_0p5hz_a", s.injected_amplitude_0p5hz_a),
            ("reference_amplitude_0p5hz_a", s.reference_amplitude_0p5hz_a),
            ("line_added_0p5hz_a", s.line_added_0p5hz_a),
            ("mean_i_ex_0p5hz_a", s.mean_i_ex_0p5hz_a),
        ),
        (
            "0.05",
            "7c",
            ("injected_amplitude_0p05hz_a", s.injected_amplitude_0p05hz_a),
            (
                "reference_amplitude_0p05hz_a",
                s.reference_amplitude_0p05hz_a,
            ),
            ("line_added_0p05hz_a", s.line_added_0p05hz_a),
            ("mean_i_ex_0p05hz_a", s.mean_i_ex_0p05hz_a),
        ),
    ] {
        let ours = match injected.1 {
            None => s.show(injected.0, None, fixed(2)),
            Some(x) => format!(
                "{x:.2} (without injection: {}; line added {} for a mean I_ex of {})",
                s.show(reference.0, reference.1, fixed(2)),
                s.show(added.0, added.1, fixed(2)),
                s.show(mean.0, mean.1, fixed(2)),
            ),
        };
        row(
            m,
            &format!("injected line in i_b at {f} Hz (A)"),
            format!("present (Fig. {fig})"),
            ours,
            String::new(),
        );
    }
}

/// Below the table: what the identification study says of the headline, in words.
fn study_note(m: &mut String, st: &IdentificationStudy) {
    let mean = |data: &str, method: Method, f: fn(&StudyEntry) -> f64| {
        [false, true]
            .into_iter()
            .filter_map(|tuned| st.entry(data, method, tuned).map(f))
            .filter(|x| x.is_finite())
            .reduce(f64::min)
    };
    let rt = |e: &StudyEntry| e.rt_rms_mohm.mean;
    let tau = |e: &StudyEntry| e.tau_rms_s.mean;
    let soc = |e: &StudyEntry| e.soc_rms_percent.mean;
    let rs = |e: &StudyEntry| e.rs_rms_mohm.mean;
    let mut behind = Vec::new();
    for (what, f, unit) in [
        ("R_s", rs as fn(&StudyEntry) -> f64, "mΩ"),
        ("R_t", rt, "mΩ"),
        ("τ", tau, "s"),
        ("SoC", soc, "%"),
    ] {
        if let (Some(seq), Some(joint)) = (
            mean("sic", Method::Sequential, f),
            mean("sic", Method::Joint, f),
        ) && joint < seq
        {
            behind.push(format!("{what} {seq:.3} vs {joint:.3} {unit}"));
        }
    }
    let _ = writeln!(
        m,
        "\nThe reduction above mixes two things, which the section \"What the injection buys, and \
         what the estimator buys\" separates: the injected current (MPC+ data) and the estimator. \
         It is taken against the strongest estimator on the MPC− recording, not the paper's \
         multi-scale EKF."
    );
    if !behind.is_empty() {
        let _ = writeln!(
            m,
            "On the same SIC recording the paper's sequential algorithm stays behind a joint EKF \
             (best tuning of each, RMS errors over their windows): {}.",
            behind.join(", ")
        );
    }
}
