//! The identification comparison over noise seeds: the arms that identify the cell (`sic`,
//! `sic-convergence`, `baseline`, `baseline-tuned`) rerun with the plant's seed `seed, seed + 1,
//! …`, each number as mean ± 95 % interval over the seeds (Student t), and the SIC-vs-baseline
//! reductions taken per seed (a paired comparison: both arms see the same noise realisation).

use serde::Serialize;

use super::stats::{MeanCi, pm};
use crate::runner::ArmResult;
use crate::runner::config::RunConfig;
use crate::runner::experiment::{arm_specs, run_arms};

use super::identification::{SeedRecordings, recordings_of};
use super::metrics;
use super::scores::{IDENTIFYING_ARMS, Identification, identifications};

/// One arm over the seeds. Relative errors in %, SoC in % of charge.
#[derive(Debug, Clone, Serialize)]
pub struct ArmOverSeeds {
    pub name: String,
    pub rs_rms_mohm: MeanCi,
    pub rs_final_error_mohm: MeanCi,
    pub rt_final_error_percent: MeanCi,
    pub tau_final_error_percent: MeanCi,
    pub soc_rms_percent: MeanCi,
    pub soc_final_error_percent: MeanCi,
    pub q_final_error_ah: MeanCi,
    pub rs_convergence_s: MeanCi,
    pub internal_energy_kj: MeanCi,
    pub loss_kj: MeanCi,
    /// Seeds whose final estimates the consistency monitor flags (an episode open at the end).
    pub flagged_seeds: usize,
}

#[derive(Debug, Clone, Serialize)]
pub struct SeedStudy {
    pub seeds: Vec<i32>,
    pub arms: Vec<ArmOverSeeds>,
    /// `100 (1 − SIC / baseline)` of the R_s RMS error, per seed: against the tuned baseline
    /// (the fair comparison) when the configuration has one, and against the one as described.
    pub rs_rms_reduction_vs_tuned_percent: Option<MeanCi>,
    pub rs_rms_reduction_vs_described_percent: MeanCi,
    /// Runs that stopped early (`seed arm: error`); their numbers are left out of the means.
    pub stopped_early: Vec<String>,
    /// Each seed's `sic` and `baseline` recordings, for the identification study.
    #[serde(skip)]
    pub recordings: Vec<SeedRecordings>,
}

impl SeedStudy {
    pub fn arm(&self, name: &str) -> Option<&ArmOverSeeds> {
        self.arms.iter().find(|a| a.name == name)
    }
}

/// An arm of one seed's run that finished, scored.
struct Scored {
    name: String,
    id: Identification,
    energy: metrics::EnergySummary,
    flagged: bool,
}

/// The seeds of a study of `count` runs starting at the configuration's own seed.
pub fn seeds_from(cfg: &RunConfig, count: usize) -> Vec<i32> {
    (0..count as i32).map(|k| cfg.plant.seed + k).collect()
}

/// Run the identifying arms of `cfg` once per seed (all runs in parallel, each on its own FMU
/// instance, so the numbers do not depend on the thread count).
pub fn study(cfg: &RunConfig, seeds: &[i32]) -> Result<SeedStudy, String> {
    let mut specs = Vec::new();
    for &seed in seeds {
        let mut c = cfg.clone();
        c.plant.seed = seed;
        let (_, all) = arm_specs(&c)?;
        specs.push(
            all.into_iter()
                .filter(|s| IDENTIFYING_ARMS.contains(&s.name.as_str()))
                .collect::<Vec<_>>(),
        );
    }
    let flat: Vec<_> = specs.iter().flatten().cloned().collect();
    let mut results = run_arms(&flat, true).into_iter();
    let mut stopped_early = Vec::new();
    // Per seed, the arms that finished: a run that stopped early leaves no number.
    let mut per_seed: Vec<Vec<Scored>> = Vec::new();
    let mut recordings = Vec::new();
    for (seed, s) in seeds.iter().zip(&specs) {
        let r: Vec<ArmResult> = results.by_ref().take(s.len()).collect();
        recordings.extend(recordings_of(*seed, s, &r));
        let mut finished = Vec::new();
        for (name, id) in identifications(s, &r) {
            let k = s
                .iter()
                .position(|spec| spec.name == name)
                .expect("arm run");
            match &r[k].error {
                Some(e) => stopped_early.push(format!("seed {seed} {name}: {e}")),
                None => finished.push(Scored {
                    name,
                    id,
                    energy: metrics::energy(&r[k]),
                    flagged: r[k]
                        .trust
                        .as_ref()
                        .is_some_and(|t| !t.flagged_now().is_empty()),
                }),
            }
        }
        per_seed.push(finished);
    }
    let value = |k: usize, arm: &str, f: &dyn Fn(&Scored) -> Option<f64>| {
        per_seed[k]
            .iter()
            .find(|s| s.name == arm)
            .and_then(f)
            .unwrap_or(f64::NAN)
    };
    let over = |arm: &str, f: &dyn Fn(&Scored) -> Option<f64>| {
        MeanCi::of((0..seeds.len()).map(|k| value(k, arm, f)))
    };
    let names: Vec<&str> = IDENTIFYING_ARMS
        .into_iter()
        .filter(|n| specs.iter().flatten().any(|s| s.name == *n))
        .collect();
    let arms = names
        .iter()
        .map(|&name| ArmOverSeeds {
            name: name.into(),
            rs_rms_mohm: over(name, &|s| s.id.rs_rms_mohm),
            rs_final_error_mohm: over(name, &|s| s.id.rs_final_error_mohm),
            rt_final_error_percent: over(name, &|s| s.id.rt_final_error_percent),
            tau_final_error_percent: over(name, &|s| s.id.tau_final_error_percent),
            soc_rms_percent: over(name, &|s| s.id.soc_rms.map(|x| 100.0 * x)),
            soc_final_error_percent: over(name, &|s| s.id.soc_final_error.map(|x| 100.0 * x)),
            q_final_error_ah: over(name, &|s| s.id.q_final_error_ah),
            rs_convergence_s: over(name, &|s| s.id.rs_convergence_s),
            internal_energy_kj: over(name, &|s| Some(s.energy.internal_kj)),
            loss_kj: over(name, &|s| Some(s.energy.loss_kj)),
            flagged_seeds: per_seed
                .iter()
                .filter(|seed| seed.iter().any(|s| s.name == name && s.flagged))
                .count(),
        })
        .collect();
    let reduction = |against: &str| {
        let rms = |s: &Scored| s.id.rs_rms_mohm;
        MeanCi::of(
            (0..seeds.len())
                .map(|k| 100.0 * (1.0 - value(k, "sic", &rms) / value(k, against, &rms))),
        )
    };
    Ok(SeedStudy {
        seeds: seeds.to_vec(),
        rs_rms_reduction_vs_tuned_percent: names
            .contains(&"baseline-tuned")
            .then(|| reduction("baseline-tuned")),
        rs_rms_reduction_vs_described_percent: reduction("baseline"),
        arms,
        stopped_early,
        recordings,
    })
}

/// The report's section: one row per number, one column per arm.
pub fn section(m: &mut String, st: &SeedStudy) {
    use std::fmt::Write as _;
    let seeds = match (st.seeds.first(), st.seeds.last()) {
        (Some(a), Some(b)) => format!("{a}–{b}"),
        _ => "none".into(),
    };
    let _ = writeln!(
        m,
        "\n## Identification over {} noise seeds\n\n\
         The identifying arms rerun with the plant's seeds {seeds} (the sensor-noise realisation; \
         everything else as above). Mean ± 95 % interval over the seeds (Student t). R_s over the \
         step-1 window, R_t and τ at the end of step 2, SoC and Q over step 3 (each arm's own \
         windows for `sic-convergence`). The reduction is taken per seed (both arms see the same \
         noise) and then averaged.\n",
        st.seeds.len()
    );
    let _ = writeln!(
        m,
        "| | {} |\n|---|{}",
        st.arms
            .iter()
            .map(|a| format!("`{}`", a.name))
            .collect::<Vec<_>>()
            .join(" | "),
        "---|".repeat(st.arms.len())
    );
    type Field = fn(&ArmOverSeeds) -> &MeanCi;
    for (what, field, digits) in [
        (
            "R_s RMS error (mΩ)",
            (|a: &ArmOverSeeds| &a.rs_rms_mohm) as Field,
            2,
        ),
        ("R_s final error (mΩ)", |a| &a.rs_final_error_mohm, 3),
        (
            "R_s convergence, ±5 % for good (s)",
            |a| &a.rs_convergence_s,
            1,
        ),
        (
            "R_t error, end of step 2 (%)",
            |a| &a.rt_final_error_percent,
            2,
        ),
        (
            "τ error, end of step 2 (%)",
            |a| &a.tau_final_error_percent,
            2,
        ),
        ("SoC RMS error (%)", |a| &a.soc_rms_percent, 3),
        ("SoC final error (%)", |a| &a.soc_final_error_percent, 3),
        ("Q final error (Ah)", |a| &a.q_final_error_ah, 3),
        ("internal energy (kJ)", |a| &a.internal_energy_kj, 1),
        ("losses (kJ)", |a| &a.loss_kj, 1),
    ] {
        let cells: Vec<String> = st.arms.iter().map(|a| pm(field(a), digits)).collect();
        let _ = writeln!(m, "| {what} | {} |", cells.join(" | "));
    }
    let flagged: Vec<String> = st
        .arms
        .iter()
        .map(|a| format!("{}/{}", a.flagged_seeds, st.seeds.len()))
        .collect();
    let _ = writeln!(
        m,
        "| flagged at the end (seeds; section \"Trust of the estimates\") | {} |",
        flagged.join(" | ")
    );
    if let Some(r) = &st.rs_rms_reduction_vs_tuned_percent {
        let _ = writeln!(
            m,
            "\nR_s RMS error reduction, SIC vs the tuned baseline: {} % (paper 47.4 % against its \
             baseline).",
            pm(r, 1)
        );
    }
    let _ = writeln!(
        m,
        "R_s RMS error reduction, SIC vs the baseline as described: {} %.",
        pm(&st.rs_rms_reduction_vs_described_percent, 1)
    );
    if !st.stopped_early.is_empty() {
        let _ = writeln!(
            m,
            "\nRuns that stopped early (left out of the means):\n\n- {}",
            st.stopped_early.join("\n- ")
        );
    }
}
