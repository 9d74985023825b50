//! From the arms of an experiment to the paper's tables and figures: `summary.json` (its numbers
//! computed in `summary.rs`), the PNG figures (Figs. 3–7 and 9–11) and `report.md`, which puts
//! the paper's numbers beside ours.

use std::fmt::Write as _;
use std::path::Path;

use crate::runner::config::RunConfig;
use crate::runner::preflight::Preflight;
use crate::runner::{ArmResult, ArmSpec, Sample};
use crate::scenario::DemandProfile;

use super::metrics::Window;
use super::plot::{Panel, Series, figure};
use super::seeds::SeedStudy;
use super::spectrum::amplitude_spectrum;
use super::summary::arm;
pub use super::summary::{ArmSummary, Drawn, Identification, PreflightVsRun, Summary, summarize};
use crate::sweep::output::pm;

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

fn pct(ours: f64, paper: f64) -> String {
    format!("{:+.1} %", 100.0 * (ours / paper - 1.0))
}

/// `x` with `d` decimals.
fn fixed(d: usize) -> impl Fn(f64) -> String {
    move |x| format!("{x:.d$}")
}

/// The Markdown report.
pub fn markdown(cfg: &RunConfig, s: &Summary) -> String {
    let mut m = String::new();
    let a = |name: &str| s.arms.iter().find(|x| x.name == name);
    let plant = &s.preflight.check.plant;
    let noise = plant
        .get("v_cell_noise_std")
        .map_or("unknown".to_string(), |v| format!("{v} V"));
    let _ = writeln!(m, "# hess-sic: the paper's results, regenerated\n");
    let _ = writeln!(
        m,
        "Configuration `{}`: {}, {} cycle(s) for the identification runs, seed {}, cell-voltage noise {noise} (the FMU's value as run).\n",
        cfg.name,
        cfg.scenario_label(),
        cfg.scenario.cycles,
        cfg.plant.seed,
    );
    preflight_section(&mut m, s);
    let _ = writeln!(m, "## Headline results\n");
    let _ = writeln!(
        m,
        "| result | paper | ours | difference |\n|---|---|---|---|"
    );
    let row = |m: &mut String, what: &str, paper: String, ours: String, diff: String| {
        let _ = writeln!(m, "| {what} | {paper} | {ours} | {diff} |");
    };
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
        row(&mut m, what, format!("{paper_kj:.2}"), ours, diff);
    }
    let points = |ours: Option<f64>, paper: f64| {
        ours.map_or(String::new(), |x| format!("{:+.2} points", x - paper))
    };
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
            &mut m,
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
            &mut m,
            what,
            "not reported".into(),
            s.show(key, v, |x| format!("{x:.3} %")),
            String::new(),
        );
    }
    let rel = |ours: Option<f64>, paper: f64| ours.map_or(String::new(), |x| pct(x, paper));
    row(
        &mut m,
        "R_s RMS error, MPC− + multi-scale EKF (mΩ)",
        format!("{:.2}", paper::RS_RMS_MPC_MINUS_MOHM),
        s.show("baseline.rs_rms_mohm", s.baseline.rs_rms_mohm, fixed(2)),
        rel(s.baseline.rs_rms_mohm, paper::RS_RMS_MPC_MINUS_MOHM),
    );
    row(
        &mut m,
        "R_s RMS error, MPC+ + sequential (mΩ)",
        format!("{:.2} (I_ex = 1 A)", paper::RS_RMS_MPC_PLUS_MOHM),
        s.show("sic.rs_rms_mohm", s.sic.rs_rms_mohm, |x| {
            format!("{x:.2} (I_ex optimised in [5, 10] A)")
        }),
        rel(s.sic.rs_rms_mohm, paper::RS_RMS_MPC_PLUS_MOHM),
    );
    if let Some(t) = &s.baseline_tuned {
        row(
            &mut m,
            "R_s RMS error, MPC− + multi-scale EKF as tuned (mΩ)",
            "—".into(),
            s.show("baseline_tuned.rs_rms_mohm", t.rs_rms_mohm, fixed(2)),
            String::new(),
        );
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
        &mut m,
        "R_s RMS error reduction, MPC+ vs MPC− (the tuned baseline where there is one)",
        "47.4 %".into(),
        over,
        points(reduction, 47.4),
    );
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
        &mut m,
        "SoC error, MPC− + multi-scale EKF",
        "0.9 % (static)".into(),
        soc("baseline", &s.baseline),
        String::new(),
    );
    if let Some(t) = &s.baseline_tuned {
        row(
            &mut m,
            "SoC error, MPC− + multi-scale EKF as tuned",
            "—".into(),
            soc("baseline_tuned", t),
            String::new(),
        );
    }
    row(
        &mut m,
        "SoC error, MPC+ + sequential",
        "< 0.5 %".into(),
        soc("sic", &s.sic),
        String::new(),
    );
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
            &mut m,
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
            &mut m,
            &format!("injected line in i_b at {f} Hz (A)"),
            format!("present (Fig. {fig})"),
            ours,
            String::new(),
        );
    }
    energy_section(&mut m, s);
    identification_section(&mut m, cfg, s);
    convergence_switched_section(&mut m, s);
    if let Some(st) = &s.across_seeds {
        super::seeds::section(&mut m, st);
    }
    let _ = writeln!(m, "\n## Figures\n");
    for (f, what) in FIGURES {
        let _ = writeln!(m, "- `figures/{f}`: {what}");
    }
    tuning_section(&mut m, cfg);
    m
}

/// `[estimator]` (the `baseline` arm's, and everyone's base) and the tuned sections over it.
fn tuning_section(m: &mut String, cfg: &RunConfig) {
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
fn convergence_switched_section(m: &mut String, s: &Summary) {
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
fn preflight_section(m: &mut String, s: &Summary) {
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

fn energy_section(m: &mut String, s: &Summary) {
    let _ = writeln!(m, "\n## Energy per arm\n");
    let _ = writeln!(
        m,
        "| arm | duration (s) | internal (kJ) | battery (kJ) | SC (kJ) | delivered (kJ) | losses (kJ) | unmet (kJ) | SoC_SC start → end | median / p99 solve (µs) | warm path (%) | polish rejected | fallbacks | wall (s) | error |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for x in &s.arms {
        let en = &x.energy;
        let solve = match (x.solver.median_solve_us, x.solver.p99_solve_us) {
            (Some(a), Some(b)) => format!("{a:.0} / {b:.0}"),
            _ => "no solves".into(),
        };
        let _ = writeln!(
            m,
            "| {} | {:.0} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.3} → {:.3} | {solve} | {:.1} | {} | {} | {:.1} | {} |",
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
            100.0 * x.solver.warm_path_steps as f64 / x.solver.solves.max(1) as f64,
            x.solver.polish_rejected,
            x.solver.fallbacks,
            x.wall_time_s,
            x.error.clone().unwrap_or_default()
        );
    }
}

fn identification_section(m: &mut String, cfg: &RunConfig, s: &Summary) {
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
    across_seeds: Option<SeedStudy>,
) -> Result<Summary, String> {
    let mut summary = summarize(cfg, specs, results, check);
    summary.across_seeds = across_seeds;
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
    let path = out.join("report.md");
    std::fs::write(&path, markdown(cfg, &summary)).map_err(|e| io(&path, e))?;
    Ok(summary)
}
