//! The report's sections after the headline table: pre-flight, energy per arm,
//! identification, fixed vs convergence-switched SIC, and the estimator settings.

use std::fmt::Write as _;

use crate::report::metrics::Window;
use crate::runner::config::RunConfig;

use super::{Identification, Summary, fixed};

/// `[estimator]` (the `baseline` arm's, and everyone's base) and the tuned sections over it.
pub(super) fn tuning_section(m: &mut String, cfg: &RunConfig) {
    let _ = writeln!(
        m,
        "\n## Estimator settings\n\n`[estimator]`: the `baseline` arm as described reads it as it is; \
         the SIC arms read `[sequential_tuned]` over it and `baseline-tuned` reads \
         `[baseline_tuned]` over it, where the configuration has them (`hess tune`, the same \
         procedure and budget for both).\n\n```toml\n{}```",
        toml::to_string(&cfg.estimator).unwrap_or_default()
    );
    for (name, patch) in [
        ("sequential_tuned", &cfg.sequential_tuned),
        ("baseline_tuned", &cfg.baseline_tuned),
    ] {
        if let Some(p) = patch {
            let mut t = toml::Table::new();
            t.insert(name.into(), toml::Value::Table(p.clone()));
            let _ = writeln!(
                m,
                "\n```toml\n{}```",
                toml::to_string(&t).unwrap_or_default()
            );
        }
    }
}

/// The SIC sequence with fixed step durations beside the one switched on convergence.
pub(super) fn convergence_switched_section(m: &mut String, s: &Summary) {
    let (Some(conv), Some(fixed_arm), Some(conv_arm)) = (
        s.sic_convergence.as_ref(),
        s.arms.iter().find(|a| a.name == "sic"),
        s.arms.iter().find(|a| a.name == "sic-convergence"),
    ) else {
        return;
    };
    let _ = writeln!(
        m,
        "\n## SIC with fixed step durations and switched on convergence\n\n\
         The paper notes that steps 1 and 2 could end once their parameters have converged, to \
         save the injection's energy. `sic-convergence` switches each step when the sequencer's \
         convergence test passes (`[estimator.sequencer]`), over the same drive and noise; each \
         arm is scored over its own step windows.\n"
    );
    let _ = writeln!(
        m,
        "| | fixed durations (`sic`) | switched on convergence (`sic-convergence`) |\n|---|---|---|"
    );
    let steps = |t: Option<crate::estimation::sequencer::StepTimes>| {
        let f = |x: Option<f64>| x.map_or("—".into(), |v| format!("{v:.0}"));
        t.map_or("—".into(), |t| {
            format!(
                "step 2 from {} s, step 3 from {} s",
                f(t.step2_start),
                f(t.step3_start)
            )
        })
    };
    let mut row = |what: &str, a: String, b: String| {
        let _ = writeln!(m, "| {what} | {a} | {b} |");
    };
    row(
        "steps",
        steps(s.step_times),
        steps(s.sic_convergence_step_times),
    );
    row(
        "internal energy / losses (kJ)",
        format!(
            "{:.1} / {:.1}",
            fixed_arm.energy.internal_kj, fixed_arm.energy.loss_kj
        ),
        format!(
            "{:.1} / {:.1}",
            conv_arm.energy.internal_kj, conv_arm.energy.loss_kj
        ),
    );
    type Field = fn(&Identification) -> Option<f64>;
    for (what, key, field, scale, unit) in [
        (
            "R_s RMS error",
            "rs_rms_mohm",
            (|i: &Identification| i.rs_rms_mohm) as Field,
            1.0,
            "mΩ",
        ),
        (
            "R_s final error",
            "rs_final_error_mohm",
            |i| i.rs_final_error_mohm,
            1.0,
            "mΩ",
        ),
        (
            "R_t final error",
            "rt_final_error_percent",
            |i| i.rt_final_error_percent,
            1.0,
            "%",
        ),
        (
            "τ final error",
            "tau_final_error_percent",
            |i| i.tau_final_error_percent,
            1.0,
            "%",
        ),
        ("SoC RMS error", "soc_rms", |i| i.soc_rms, 100.0, "%"),
        (
            "SoC final error",
            "soc_final_error",
            |i| i.soc_final_error,
            100.0,
            "%",
        ),
        (
            "Q final error",
            "q_final_error_ah",
            |i| i.q_final_error_ah,
            1.0,
            "Ah",
        ),
    ] {
        let v = |arm: &str, id: &Identification| {
            s.show(&format!("{arm}.{key}"), field(id), |x| {
                format!("{:.3} {unit}", scale * x)
            })
        };
        row(what, v("sic", &s.sic), v("sic_convergence", conv));
    }
}

/// What the pre-flight check predicted beside what the longest arms drew.
pub(super) fn preflight_section(m: &mut String, s: &Summary) {
    let p = &s.preflight;
    let c = &p.check;
    let _ = writeln!(m, "## Pre-flight check\n");
    let _ = writeln!(
        m,
        "Charge the pack must give over the {:.0} s of the longest arm (SC held at its reference; only the least ohmic loss counted): {:.2} Ah needed, {:.2} Ah certain (SC emptied to soc_sc_min). The monitored cell carries {:.3} Ah of it and can give {:.3} Ah (predicted lowest SoC {:.3}).\n",
        c.run_s,
        c.pack.needed_ah,
        c.pack.certain_ah,
        c.cell.needed_ah,
        c.cell.holds_ah(),
        c.cell.soc_min_needed
    );
    let _ = writeln!(
        m,
        "| arm | pack charge drawn (Ah) | needed / drawn | cell charge drawn (Ah) | lowest cell SoC |\n|---|---|---|---|---|"
    );
    for d in &p.drawn {
        let ratio = if d.pack_ah > 0.0 {
            format!("{:.3}", c.pack.needed_ah / d.pack_ah)
        } else {
            "—".into()
        };
        let _ = writeln!(
            m,
            "| {} | {:.2} | {ratio} | {:.3} | {:.3} |",
            d.arm, d.pack_ah, d.cell_ah, d.soc_cell_min
        );
    }
    for w in &c.warnings {
        let _ = writeln!(m, "\nWarning: {w}");
    }
    if let Some(r) = &c.refusal {
        let _ = writeln!(m, "\nRun with `--no-preflight` although: {r}");
    }
    let _ = writeln!(m);
}

pub(super) fn energy_section(m: &mut String, s: &Summary) {
    let _ = writeln!(m, "\n## Energy per arm\n");
    let _ = writeln!(
        m,
        "| arm | duration (s) | internal (kJ) | battery (kJ) | SC (kJ) | delivered (kJ) | losses (kJ) | unmet (kJ) | SoC_SC start → end | median / p99 solve (µs) | steps by active set / our IPM / Clarabel (%) | polish rejected | fallbacks | wall (s) | error |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for x in &s.arms {
        let en = &x.energy;
        let solve = match (x.solver.median_solve_us, x.solver.p99_solve_us) {
            (Some(a), Some(b)) => format!("{a:.0} / {b:.0}"),
            _ => "no solves".into(),
        };
        let share = |k: usize| 100.0 * k as f64 / x.solver.solves.max(1) as f64;
        let paths = format!(
            "{:.1} / {:.2} / {:.2}",
            share(x.solver.active_set_steps),
            share(x.solver.interior_point_steps),
            share(x.solver.clarabel_steps)
        );
        let _ = writeln!(
            m,
            "| {} | {:.0} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.3} → {:.3} | {solve} | {paths} | {} | {} | {:.1} | {} |",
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
            x.solver.polish_rejected,
            x.solver.fallbacks,
            x.wall_time_s,
            x.error.clone().unwrap_or_default()
        );
    }
}

pub(super) fn identification_section(m: &mut String, cfg: &RunConfig, s: &Summary) {
    let _ = writeln!(m, "\n## Identification (monitored cell)\n");
    let window = |key: &str, w: Option<Window>| match w {
        Some(w) => format!("[{:.0}, {:.0}) s", w.from_s, w.to_s),
        None => s.show(&format!("sic.{key}"), None, fixed(0)),
    };
    let _ = writeln!(
        m,
        "Windows (from the steps the SIC sequence went through; the baseline is scored over the same): R_s over {}, R_t and τ over {}, SoC and Q over {}. RMS errors include the convergence from the initial guess.\n",
        window("window_rs", s.sic.window_rs),
        window("window_rc", s.sic.window_rc),
        window("window_soc", s.sic.window_soc)
    );
    let tuned = s.baseline_tuned.as_ref();
    let _ = writeln!(
        m,
        "| estimate | SIC (MPC+ / sequential{}) | baseline (MPC− / multi-scale EKF) as described |{}\n|---|---|---|{}",
        if cfg.sequential_tuned.is_some() {
            ", as tuned: `[sequential_tuned]`"
        } else {
            ""
        },
        if tuned.is_some() {
            " baseline as tuned (`hess tune`, `[baseline_tuned]`) |"
        } else {
            ""
        },
        if tuned.is_some() { "---|" } else { "" }
    );
    type Field = fn(&Identification) -> Option<f64>;
    let rows: [(&str, &str, f64, &str, Field); 11] = [
        ("R_s RMS error", "rs_rms_mohm", 1.0, "mΩ", |i| {
            i.rs_rms_mohm
        }),
        (
            "R_s RMS error, second half of the window",
            "rs_rms_second_half_mohm",
            1.0,
            "mΩ",
            |i| i.rs_rms_second_half_mohm,
        ),
        ("R_s final error", "rs_final_error_mohm", 1.0, "mΩ", |i| {
            i.rs_final_error_mohm
        }),
        ("R_t RMS error", "rt_rms_mohm", 1.0, "mΩ", |i| {
            i.rt_rms_mohm
        }),
        ("R_t final error", "rt_final_error_mohm", 1.0, "mΩ", |i| {
            i.rt_final_error_mohm
        }),
        ("τ RMS error", "tau_rms_s", 1.0, "s", |i| i.tau_rms_s),
        ("τ final error", "tau_final_error_s", 1.0, "s", |i| {
            i.tau_final_error_s
        }),
        ("SoC RMS error", "soc_rms", 100.0, "%", |i| i.soc_rms),
        ("SoC final error", "soc_final_error", 100.0, "%", |i| {
            i.soc_final_error
        }),
        ("Q final error", "q_final_error_ah", 1.0, "Ah", |i| {
            i.q_final_error_ah
        }),
        (
            "terminal-voltage error RMS (step 3 window)",
            "voltage_error_rms_mv",
            1.0,
            "mV",
            |i| i.voltage_error_rms_mv,
        ),
    ];
    for (what, key, scale, unit, field) in rows {
        let cell = |arm: &str, id: &Identification| {
            s.show(&format!("{arm}.{key}"), field(id), |x| {
                format!("{:.3} {unit}", scale * x)
            })
        };
        let _ = writeln!(
            m,
            "| {what} | {} | {} |{}",
            cell("sic", &s.sic),
            cell("baseline", &s.baseline),
            tuned.map_or(String::new(), |t| format!(
                " {} |",
                cell("baseline_tuned", t)
            ))
        );
    }
}
