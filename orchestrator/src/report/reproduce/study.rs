//! The report's identification-study section: what the estimator buys (per recording), what the
//! injection buys (per estimator), and the information bound beside both.

use std::fmt::Write as _;

use crate::estimation::Method;
use crate::estimation::fisher::Bound;
use crate::report::identification::{IdentificationStudy, StudyEntry};
use crate::report::stats::{MeanCi, pm};

fn label(e: &StudyEntry) -> String {
    let name = match e.estimator {
        "sequential" => "sequential",
        "multi-scale" => "multi-scale EKF",
        _ => "joint EKF",
    };
    match &e.section {
        Some(s) => format!("{name}, tuned (`[{s}]`)"),
        None => format!("{name}, as described"),
    }
}

fn recording(data: &str) -> &'static str {
    match data {
        "baseline" => "MPC− (`baseline`)",
        _ => "SIC (`sic`)",
    }
}

fn opt(x: Option<f64>, digits: usize) -> String {
    x.map_or("—".into(), |v| format!("{v:.digits$}"))
}

/// `a / b` of two means, as "×k".
fn ratio(a: &MeanCi, b: &MeanCi) -> String {
    let r = a.mean / b.mean;
    if r.is_finite() {
        format!("{r:.1}×")
    } else {
        "—".into()
    }
}

pub(super) fn study_section(m: &mut String, st: &IdentificationStudy) {
    let _ = writeln!(
        m,
        "\n## What the injection buys, and what the estimator buys\n\n\
         Every estimator replayed offline on each seed's recording of the monitored cell's current \
         and noisy voltage ({} seeds: {}), scored over that seed's SIC step windows (R_s over step 1, \
         R_t and τ over step 2, SoC and Q over step 3), mean ± 95 % over the seeds. *As described*: \
         `[estimator]` as configured; *tuned*: `hess tune` with one procedure for every estimator \
         (Nelder–Mead on log10 of 13 knobs, 1000 evaluations, the same objective over the same \
         windows, on the same recordings of the `nybus` and `cbdbus` cycles at seeds 101–103: never \
         Manhattan, never an evaluation seed). R̂_s is fed back into MPC+ only in the closed loop, \
         and there it is the arm's own sequential estimate: every other estimator on the SIC \
         recording is open loop (it sees the same currents, it did not choose them).\n",
        st.seeds.len(),
        seeds_text(&st.seeds),
    );
    if st.entries.is_empty() {
        let _ = writeln!(m, "{}.", crate::report::identification::NO_RECORDING);
        return;
    }
    estimator_table(m, st);
    injection_table(m, st);
    bound_tables(m, st);
}

fn seeds_text(seeds: &[i32]) -> String {
    match (seeds.first(), seeds.last()) {
        (Some(a), Some(b)) if a != b => format!("{a}–{b}"),
        (Some(a), _) => a.to_string(),
        _ => "none".into(),
    }
}

fn estimator_table(m: &mut String, st: &IdentificationStudy) {
    let _ = writeln!(
        m,
        "### What the estimator buys (per recording)\n\n\
         The last column: seeds whose final estimates the consistency monitor flags (an episode \
         still open at the end; section \"Trust of the estimates\").\n\n\
         | recording | estimator | R_s RMS (mΩ) | R_t RMS (mΩ) | τ RMS (s) | SoC RMS (%) | SoC final (%) | Q final (Ah) | flagged |\n\
         |---|---|---|---|---|---|---|---|---|"
    );
    for e in &st.entries {
        let _ = writeln!(
            m,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {}/{} |",
            recording(e.data),
            label(e),
            pm(&e.rs_rms_mohm, 2),
            pm(&e.rt_rms_mohm, 3),
            pm(&e.tau_rms_s, 3),
            pm(&e.soc_rms_percent, 3),
            pm(&e.soc_final_error_percent, 3),
            pm(&e.q_final_error_ah, 4),
            e.flagged_seeds,
            e.n_seeds,
        );
    }
    for e in st.entries.iter().filter(|e| !e.failed.is_empty()) {
        let _ = writeln!(
            m,
            "\n{} on {}: replay failed for {} (left out): {}",
            label(e),
            e.data,
            e.failed.len(),
            e.failed.join("; ")
        );
    }
    for f in st
        .rs_rms_floor
        .iter()
        .filter(|f| f.rs_rms_floor_mohm.mean > 0.0)
    {
        let _ = writeln!(
            m,
            "\nOn the {} recording the cell current first reaches the excitation gate's threshold \
             after {} s: until then every estimate of R_s is its initial guess, so no estimator's \
             R_s RMS error over step 1 can be below {} mΩ.",
            recording(f.data),
            pm(&f.standstill_s, 1),
            pm(&f.rs_rms_floor_mohm, 2)
        );
    }
    if let Some(b) = &st.best_mpc_minus {
        let best = st
            .entries
            .iter()
            .find(|e| e.data == "baseline" && e.estimator == b.estimator && e.tuned == b.tuned);
        let _ = writeln!(
            m,
            "\nThe strongest MPC− estimator by R_s RMS error is the {}; the SIC arm (the sequential \
             estimator as the closed loop ran it) reduces the R_s RMS error against it by {} % \
             (paired by seed).",
            best.map_or(b.estimator.to_string(), label),
            pm(&b.rs_rms_reduction_percent, 1)
        );
    }
    best_per_metric(m, st);
}

/// Which estimator is best on each metric, per recording: where the paper's sequential algorithm
/// stays behind, say so.
fn best_per_metric(m: &mut String, st: &IdentificationStudy) {
    type Field = fn(&StudyEntry) -> &MeanCi;
    let metrics: [(&str, Field); 4] = [
        ("R_s", |e| &e.rs_rms_mohm),
        ("R_t", |e| &e.rt_rms_mohm),
        ("τ", |e| &e.tau_rms_s),
        ("SoC", |e| &e.soc_rms_percent),
    ];
    for data in ["baseline", "sic"] {
        let rows: Vec<&StudyEntry> = st.entries.iter().filter(|e| e.data == data).collect();
        let mut parts = Vec::new();
        for (what, f) in metrics {
            let best = rows
                .iter()
                .filter(|e| f(e).mean.is_finite())
                .min_by(|a, b| f(a).mean.total_cmp(&f(b).mean));
            if let Some(b) = best {
                parts.push(format!("{what}: {}", label(b)));
            }
        }
        let _ = writeln!(
            m,
            "\nBest RMS error on the {} recording — {}.",
            recording(data),
            parts.join("; ")
        );
    }
}

fn injection_table(m: &mut String, st: &IdentificationStudy) {
    let _ = writeln!(
        m,
        "\n### What the injection buys (per estimator)\n\n\
         The same estimator and tuning on the MPC− recording and on the SIC one: the RMS error on \
         MPC− data over that on SIC data (above 1: the injected current helps).\n\n\
         | estimator | R_s | R_t | τ | SoC |\n|---|---|---|---|---|"
    );
    for method in Method::ALL {
        for tuned in [false, true] {
            let (Some(b), Some(s)) = (
                st.entry("baseline", method, tuned),
                st.entry("sic", method, tuned),
            ) else {
                continue;
            };
            let name = match tuned {
                false => label(b),
                true => format!(
                    "{}, tuned on each recording",
                    label(b).split(',').next().unwrap_or_default()
                ),
            };
            let _ = writeln!(
                m,
                "| {name} | {} | {} | {} | {} |",
                ratio(&b.rs_rms_mohm, &s.rs_rms_mohm),
                ratio(&b.rt_rms_mohm, &s.rt_rms_mohm),
                ratio(&b.tau_rms_s, &s.tau_rms_s),
                ratio(&b.soc_rms_percent, &s.soc_rms_percent),
            );
        }
    }
}

fn bound_row(b: &Bound) -> String {
    format!(
        "{} | {} | {} | {} | {}",
        opt(b.rs_mohm, 4),
        opt(b.rt_mohm, 4),
        opt(b.tau_s, 4),
        opt(b.q_ah, 5),
        opt(b.soc_end_percent, 4)
    )
}

fn bound_tables(m: &mut String, st: &IdentificationStudy) {
    let _ = writeln!(
        m,
        "\n### The information bound\n\n\
         The Cramér–Rao bound on the standard deviation of any unbiased estimate of θ = (R_s, R_t, \
         τ, Q, SoC₀, v_C,0), from the Fisher information of the recorded voltage samples (forward \
         sensitivities of the estimators' own cell model over each recording's actual cell current, \
         the configured sensor σ; mean over the seeds). *Window alone*: that window's samples, \
         every parameter unknown; *from the start*: every sample up to the window's end (what an \
         estimator's final error at that point is compared with); *R_s alone*: from the start, \
         the rest of the cell known. SoC: at the window's end.\n\n\
         | recording | window | data | R_s (mΩ) | R_t (mΩ) | τ (s) | Q (Ah) | SoC (%) |\n\
         |---|---|---|---|---|---|---|---|"
    );
    for b in &st.information_bound {
        for (what, bound) in [
            ("window alone", &b.window_alone),
            ("from the start", &b.from_start),
        ] {
            let _ = writeln!(
                m,
                "| {} | {} [{:.0}, {:.0}) s | {what} | {} |",
                recording(b.data),
                b.window,
                b.span.from_s.max(0.0),
                b.span.to_s,
                bound_row(bound)
            );
        }
        let _ = writeln!(
            m,
            "| {} | {} | R_s alone | {} | | | | |",
            recording(b.data),
            b.window,
            opt(b.rs_rest_known_mohm, 4)
        );
    }
    let _ = writeln!(
        m,
        "\nEach estimator's spread across the seeds of its final estimate (R_s at the end of step 1, \
         R_t and τ at the end of step 2, Q and SoC at the end of step 3) as a multiple of the bound \
         from the start to that point (1 = efficient; the bias, which the RMS errors above carry, \
         is not in a spread):\n\n\
         | recording | estimator | R_s | R_t | τ | Q | SoC |\n|---|---|---|---|---|---|---|"
    );
    for e in &st.entries {
        let r = &e.spread_over_bound;
        let _ = writeln!(
            m,
            "| {} | {} | {} | {} | {} | {} | {} |",
            recording(e.data),
            label(e),
            opt(r.rs_mohm, 1),
            opt(r.rt_mohm, 1),
            opt(r.tau_s, 1),
            opt(r.q_ah, 1),
            opt(r.soc_end_percent, 1)
        );
    }
}
