//! From the arms of an experiment to the paper's tables and figures: `summary.json` (its numbers
//! computed in `summary.rs`), the PNG figures (Figs. 3–7 and 9–11) and `report.md`, which puts
//! the paper's numbers beside ours. `markdown` reads as the report's table of contents; the
//! headline table is in `headline.rs`, the other sections in `sections.rs` (and the one over seeds
//! in `../seeds.rs`), the figures in `figures.rs`.

use std::fmt::Write as _;
use std::path::Path;

mod figures;
mod headline;
mod sections;
mod study;
mod trust;

use crate::runner::config::RunConfig;
use crate::runner::preflight::Preflight;
use crate::runner::{ArmResult, ArmSpec};
use crate::scenario::DemandProfile;

pub use super::scores::Identification;
use super::seeds::SeedStudy;
pub use super::summary::{ArmSummary, Drawn, PreflightVsRun, Summary, summarize};
pub use figures::FIGURES;
use figures::write_figures;
use headline::headline_section;
use sections::{
    convergence_switched_section, energy_section, identification_section, preflight_section,
    tuning_section,
};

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
    headline_section(&mut m, cfg, s);
    energy_section(&mut m, s);
    identification_section(&mut m, cfg, s);
    convergence_switched_section(&mut m, s);
    trust::trust_section(&mut m, s);
    if let Some(st) = &s.across_seeds {
        super::seeds::section(&mut m, st);
    }
    if let Some(st) = &s.study {
        study::study_section(&mut m, st);
    }
    let _ = writeln!(m, "\n## Figures\n");
    for (f, what) in FIGURES {
        let _ = writeln!(m, "- `figures/{f}`: {what}");
    }
    tuning_section(&mut m, cfg);
    m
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
    let recordings = match &across_seeds {
        Some(st) => st.recordings.clone(),
        None => super::identification::recordings_of(cfg.plant.seed, specs, results)
            .into_iter()
            .collect(),
    };
    let study = super::identification::study(cfg, &recordings)?;
    if study.best_mpc_minus.is_none() {
        summary.reasons.insert(
            "identification_headline".into(),
            super::identification::NO_RECORDING.into(),
        );
    }
    summary.study = Some(study);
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
    write_figures(&figs, cfg, demand, specs, results)?;
    let path = out.join("report.md");
    std::fs::write(&path, markdown(cfg, &summary)).map_err(|e| io(&path, e))?;
    Ok(summary)
}
