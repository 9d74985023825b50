//! `hess drift`: the identifying arms on a drifting cell, at several rates, the estimators told
//! of the rate or not, over noise seeds (`report::drift`); writes `drift.md` and `drift.json`.

use std::path::PathBuf;
use std::time::Instant;

use clap::Args as ClapArgs;

use crate::report::drift::{self, Rate};
use crate::report::seeds::seeds_from;
use crate::runner::config::{PAPER_PRESET, RunConfig};

#[derive(ClapArgs, Debug)]
pub struct Args {
    /// Base experiment (TOML of `hess run`; default the built-in paper preset).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Plant FMU (overrides `plant.fmu`).
    #[arg(long)]
    pub fmu: Option<PathBuf>,
    /// Drift rates as `growth/fade` per hour (R_s and R_t growth, capacity fade), comma-separated.
    #[arg(long, default_value = "0/0,0.05/0.01,0.3/0.05")]
    pub rates: String,
    /// Noise seeds (from `plant.seed` on).
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u16).range(1..))]
    pub seeds: u16,
    /// Output folder.
    #[arg(long, default_value = "out/drift")]
    pub out: PathBuf,
}

pub fn run(args: &Args) -> Result<(), String> {
    let started = Instant::now();
    let mut cfg = match &args.config {
        Some(p) => RunConfig::from_file(p)?,
        None => RunConfig::from_toml("presets/paper.toml (built in)", PAPER_PRESET)?,
    };
    if let Some(fmu) = &args.fmu {
        cfg.plant.fmu = fmu.clone();
    }
    let rates = args
        .rates
        .split(',')
        .map(Rate::parse)
        .collect::<Result<Vec<_>, _>>()?;
    let seeds = seeds_from(&cfg, args.seeds as usize);
    let st = drift::study(&cfg, &rates, &seeds)?;
    std::fs::create_dir_all(&args.out)
        .map_err(|e| format!("cannot create {}: {e}", args.out.display()))?;
    let mut md = format!("# hess-sic: identification under drift (`{}`)\n", cfg.name);
    drift::section(&mut md, &st);
    let json = serde_json::to_string_pretty(&st).map_err(|e| e.to_string())?;
    for (name, text) in [("drift.md", md.as_str()), ("drift.json", json.as_str())] {
        let path = args.out.join(name);
        std::fs::write(&path, text).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    print!("{md}");
    println!(
        "\n({} rows in {:.1} s wall) wrote {}",
        st.entries.len(),
        started.elapsed().as_secs_f64(),
        args.out.join("drift.md").display()
    );
    Ok(())
}
