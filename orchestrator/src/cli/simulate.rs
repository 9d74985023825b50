//! `hess simulate FMU`: run an FMU with fmpy's co-simulation semantics and write the result
//! table (fmpy's CSV format). See [`crate::fmi::simulate`] for the exact rules.

use std::path::PathBuf;

use crate::fmi::input::InputTable;
use crate::fmi::simulate::{SimulationOptions, simulate_file};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// The FMU file (.fmu), or an SSP system (.ssp: run with fmpy's SSP master semantics)
    pub fmu: PathBuf,
    /// CSV input table: first column time, then one column per input variable
    #[arg(long)]
    pub input: Option<PathBuf>,
    /// Start time (default: DefaultExperiment, else 0)
    #[arg(long, allow_negative_numbers = true)]
    pub start_time: Option<f64>,
    /// Stop time (default: DefaultExperiment, else start + 1)
    #[arg(long, allow_negative_numbers = true)]
    pub stop_time: Option<f64>,
    /// Communication/output interval (default: DefaultExperiment stepSize, else fmpy's rule)
    #[arg(long)]
    pub output_interval: Option<f64>,
    /// Communication step of an .ssp system (default: stop time / 100, as fmpy's simulate_ssp)
    #[arg(long)]
    pub step_size: Option<f64>,
    /// Start value NAME=VALUE (repeatable)
    #[arg(long = "start", value_name = "NAME=VALUE")]
    pub start: Vec<String>,
    /// Output CSV file (default: <model name>_out.csv, as fmpy)
    #[arg(long)]
    pub output: Option<PathBuf>,
}

pub fn run(args: &Args) -> Result<(), String> {
    if crate::fmi::ssp::is_ssp(&args.fmu) {
        return run_ssp(args);
    }
    let start_values = args
        .start
        .iter()
        .map(|pair| {
            pair.split_once('=')
                .map(|(n, v)| (n.trim().to_owned(), v.to_owned()))
                .ok_or_else(|| format!("--start {pair:?}: expected NAME=VALUE"))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let input = match &args.input {
        Some(path) => Some(InputTable::read_csv(path).map_err(|e| e.to_string())?),
        None => None,
    };
    let options = SimulationOptions {
        start_time: args.start_time,
        stop_time: args.stop_time,
        output_interval: args.output_interval,
        start_values,
        input,
        output_names: None,
    };
    let result = simulate_file(&args.fmu, &options).map_err(|e| e.to_string())?;
    let output = match &args.output {
        Some(path) => path.clone(),
        None => {
            let stem = args
                .fmu
                .file_stem()
                .map_or("result".into(), |s| s.to_string_lossy().into_owned());
            PathBuf::from(format!("{stem}_out.csv"))
        }
    };
    // The partial table is written even when a step failed: it shows where the run stopped.
    result.write_csv_file(&output).map_err(|e| e.to_string())?;
    match result.error {
        Some(e) => Err(format!(
            "{e} ({} samples written to {})",
            result.samples.len(),
            output.display()
        )),
        None => Ok(()),
    }
}

/// `hess simulate SYSTEM.ssp --stop-time T --step-size H [--output out.csv]`.
fn run_ssp(args: &Args) -> Result<(), String> {
    use crate::fmi::ssp;
    if args.input.is_some() || !args.start.is_empty() || args.output_interval.is_some() {
        return Err(
            "an .ssp system takes --start-time, --stop-time, --step-size and --output only".into(),
        );
    }
    let (start, stop, step) = ssp::defaults(args.start_time, args.stop_time, args.step_size);
    let result = ssp::simulate_ssp(&args.fmu, start, stop, step).map_err(|e| e.to_string())?;
    let output = args
        .output
        .clone()
        .unwrap_or_else(|| ssp::default_output(&args.fmu));
    result
        .write_csv(&output)
        .map_err(|e| format!("{}: {e}", output.display()))?;
    Ok(())
}
