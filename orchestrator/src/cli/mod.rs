//! The `hess` command line. Each subcommand lives in its own file here and is one variant of
//! [`Command`]; `main` only parses and dispatches.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod drift;
mod identify;
mod info;
pub mod mpc;
pub mod run;
mod simulate;
mod sweep;
mod tune;

#[derive(Parser, Debug)]
#[command(
    name = "hess",
    version,
    about = "Simultaneous identification and control of a battery/supercapacitor HESS"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Print model info, capabilities and variables of an FMU (what `fmpy info` prints)
    Info(info::Args),
    /// Simulate an FMI 2.0 Co-Simulation FMU with fmpy's semantics
    Simulate(simulate::Args),
    /// One MPC decision from a JSON problem instance on stdin (`hess mpc solve`)
    Mpc(mpc::Args),
    /// Run an experiment (SIC sequence, baseline, energy arms) from a TOML configuration
    Run(run::RunArgs),
    /// Regenerate the paper's results with the built-in `paper` preset and compare them
    Reproduce(run::ReproduceArgs),
    /// The trade-off study over I_ex, noise and seeds (`hess sweep merge` joins shards)
    Sweep(sweep::Args),
    /// Tune an estimator (sequential, multi-scale EKF, joint EKF) on tuning runs by one stated procedure
    Tune(tune::Args),
    /// Replay estimators on a recorded cell log (an arm's samples.csv or a cycler CSV)
    Identify(identify::Args),
    /// The identifying arms on a drifting cell at several rates, over seeds: tracking, flags, re-identification
    Drift(drift::Args),
}

/// Parse the command line, run the subcommand, map its error to a message and exit code 1.
pub fn main() -> ExitCode {
    init_tracing();
    let cli = Cli::parse();
    let result: Result<(), String> = match cli.command {
        Command::Info(args) => info::run(&args),
        Command::Simulate(args) => simulate::run(&args),
        Command::Mpc(args) => mpc::run(args),
        Command::Run(args) => run::run(&args),
        Command::Reproduce(args) => run::reproduce(&args),
        Command::Sweep(args) => sweep::run(&args),
        Command::Tune(args) => tune::run(&args),
        Command::Identify(args) => identify::run(&args),
        Command::Drift(args) => drift::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// Log to stderr; `RUST_LOG` selects the level (default: warnings).
fn init_tracing() {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn"));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .try_init();
}
