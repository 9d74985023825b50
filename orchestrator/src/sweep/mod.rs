//! The trade-off study (paper Sec. IV-C, Figs. 12–13): identification accuracy against energy
//! over a grid of fixed injection amplitudes, sensor-noise levels and noise seeds, run in
//! parallel, shardable across machines, merged into one table.
//!
//! | file | what it is |
//! |---|---|
//! | `config.rs` | the sweep TOML: base experiment, grid axes, run length |
//! | `grid.rs` | the runs in index order, shards, the closed-loop spec of each run |
//! | `execute.rs` | a shard on a rayon pool with a progress bar |
//! | `row.rs` | one run's numbers (energies, R_s RMS errors) |
//! | `partial.rs` | partial result files and their merge |
//! | `knee.rs`, `summary.rs` | mean ± 95 % over seeds (`report::stats`), the knee per noise level |
//! | `output.rs`, `figures.rs` | CSV, JSON, Markdown and PNG outputs |
//!
//! A whole run and a sharded run take the same path: rows → partial (serialised) → merge →
//! outputs, so both give the same files byte for byte.

pub mod config;
pub mod execute;
pub mod figures;
pub mod grid;
pub mod knee;
pub mod output;
pub mod partial;
pub mod row;
pub mod summary;

use std::path::{Path, PathBuf};

pub use config::SweepConfig;
pub use execute::ExecOptions;
pub use grid::Shard;
pub use summary::SweepSummary;

use partial::{FORMAT, Partial, Plan};

/// What a sweep command produced.
pub enum Outcome {
    /// The whole grid: the outputs are written.
    Complete(Box<SweepSummary>),
    /// A shard: its partial result file.
    Partial(PathBuf),
}

/// The hash naming a configuration: the plan, the resolved base (FMU path left out) and the
/// FMU's bytes.
fn config_hash(plan: &Plan, cfg: &SweepConfig) -> Result<String, String> {
    let mut base = cfg.base.clone();
    base.plant.fmu = PathBuf::new();
    let text = serde_json::to_string(&(plan, &base)).map_err(|e| e.to_string())?;
    let fmu = std::fs::read(&cfg.base.plant.fmu)
        .map_err(|e| format!("plant FMU {}: {e}", cfg.base.plant.fmu.display()))?;
    Ok(format!(
        "fnv1a64:{:016x}",
        partial::fnv1a64(&[text.as_bytes(), &fmu])
    ))
}

/// Run the grid (or one shard of it) and write the outputs (or the partial file) into `out`.
pub fn run(cfg: &SweepConfig, opts: &ExecOptions, out: &Path) -> Result<Outcome, String> {
    if !cfg.base.plant.fmu.is_file() {
        return Err(format!(
            "plant FMU {} not found: build it with `cargo xtask package-fmu` (or pass --fmu)",
            cfg.base.plant.fmu.display()
        ));
    }
    let (demand, grid) = grid::build(cfg)?;
    let plan = Plan {
        name: cfg.base.name.clone(),
        grid: grid.clone(),
        i_ex_a: cfg.i_ex_a.clone(),
        noise_levels: cfg.noise_levels.clone(),
        seeds: cfg.seeds.clone(),
        nominal_noise_std_v: cfg.nominal_noise_std_v,
        baseline: cfg.baseline,
        feed_back_r_s: cfg.feed_back_r_s,
    };
    let config_hash = config_hash(&plan, cfg)?;
    let rows = execute::run_shard(cfg, &demand, &grid, opts)?;
    let part = Partial {
        format: FORMAT.into(),
        config_hash,
        shard: opts.shard,
        plan,
        base_config_toml: toml::to_string(&cfg.base).map_err(|e| e.to_string())?,
        rows_csv: partial::rows_to_csv(&rows)?,
    };
    let json = part.to_json()?;
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    // A whole run keeps its rows as a 1/1 partial too: `hess sweep merge` re-renders the
    // outputs from it without rerunning anything.
    let path = out.join(Partial::file_name(opts.shard));
    std::fs::write(&path, &json).map_err(|e| format!("{}: {e}", path.display()))?;
    if opts.shard != Shard::WHOLE {
        return Ok(Outcome::Partial(path));
    }
    // The same parse and merge as `hess sweep merge` (see `partial.rs`).
    let reparsed = Partial::from_json("(this run)", &json)?;
    let merged = partial::merge(&[(PathBuf::from("(this run)"), reparsed)])?;
    Ok(Outcome::Complete(Box::new(output::write_all(
        out, &merged,
    )?)))
}

/// Merge partial result files into the outputs in `out`.
pub fn merge_files(paths: &[PathBuf], out: &Path) -> Result<SweepSummary, String> {
    let parts = paths
        .iter()
        .map(|p| Ok((p.clone(), Partial::read(p)?)))
        .collect::<Result<Vec<_>, String>>()?;
    let merged = partial::merge(&parts)?;
    output::write_all(out, &merged)
}
