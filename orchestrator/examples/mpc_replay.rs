//! An arm's recorded controller inputs (the `samples.csv` of `hess reproduce` or `hess run`)
//! replayed through the MPC alone, to see which steps of a real closed loop leave the warm path
//! and what they cost: per step the solve path, KKT solves and interior-point iterations; the
//! steps beyond the warm path or over `--kkt K` KKT solves (default 4) are listed, then a
//! histogram of KKT solves per step. The MPC is deterministic, so the replay is exact when the
//! arm's controller is the preset named with its own R_s (no R̂_s feedback, no switching between
//! presets): the commands are checked against the recorded `i_b_base`, and a replay that differs
//! says so and fails.
//!
//!     cargo run --release -p orchestrator --example mpc_replay -- \
//!         out/reproduce/mpc-plus-0.05hz/samples.csv mpc-plus-0.05hz [--kkt K]

use std::collections::BTreeMap;
use std::process::ExitCode;

use orchestrator::control::{Controller, ControllerInput, Mpc, MpcParams, SolvePath};

/// Largest difference (A) from the recorded base current still counted as the same command.
const SAME_COMMAND_A: f64 = 1e-9;

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("mpc_replay: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [csv, preset, rest @ ..] = args.as_slice() else {
        return Err("usage: mpc_replay SAMPLES.csv PRESET [--kkt K]".into());
    };
    let kkt_limit: u32 = match rest {
        [] => 4,
        [flag, k] if flag == "--kkt" => k.parse().map_err(|e| format!("--kkt {k}: {e}"))?,
        _ => return Err(format!("unexpected arguments {rest:?}")),
    };
    let params = MpcParams::preset(preset).map_err(|e| e.to_string())?;
    let r_s = params.limits.r_s;
    let mut mpc = Mpc::new(params).map_err(|e| e.to_string())?;

    let text = std::fs::read_to_string(csv).map_err(|e| format!("{csv}: {e}"))?;
    let mut lines = text.lines();
    let head: Vec<&str> = lines
        .next()
        .ok_or(format!("{csv}: empty"))?
        .split(',')
        .collect();
    let column = |name: &str| {
        head.iter()
            .position(|h| *h == name)
            .ok_or(format!("{csv}: no column {name}"))
    };
    let cols = [
        column("t")?,
        column("p_demand_kw")?,
        column("soc_b")?,
        column("v_sc")?,
        column("i_b_base")?,
    ];

    let (mut worst, mut listed) = (0.0f64, 0);
    let mut histogram: BTreeMap<u32, usize> = BTreeMap::new();
    for (line, text) in lines.enumerate() {
        let fields: Vec<&str> = text.split(',').collect();
        let value = |c: usize| -> Result<f64, String> {
            let field = fields.get(c).ok_or(format!("line {}: short", line + 2))?;
            field
                .parse()
                .map_err(|e| format!("line {}: {field}: {e}", line + 2))
        };
        let [t, p_demand_kw, soc_b, v_sc, i_b_base] = cols.map(value);
        let input = ControllerInput {
            t: t?,
            p_demand_kw: p_demand_kw?,
            soc_b: soc_b?,
            v_sc: v_sc?,
            r_s_hat: r_s,
        };
        let decision = mpc
            .step(&input)
            .map_err(|e| format!("t = {}: {e}", input.t))?;
        worst = worst.max((decision.command.i_b_base - i_b_base?).abs());
        let d = &decision.diagnostics;
        *histogram.entry(d.kkt_solves).or_default() += 1;
        if d.path != SolvePath::WarmActiveSet || d.kkt_solves > kkt_limit {
            listed += 1;
            println!(
                "t = {:7.1} s  P_d = {:8.2} kW  {:<16} KKT solves {:>2}  iterations {:>2}  {:.0} µs",
                input.t,
                input.p_demand_kw,
                format!("{:?}", d.path),
                d.kkt_solves,
                d.iterations,
                d.solve_time_us
            );
        }
    }
    println!("{listed} steps listed; KKT solves per step (solves: steps) {histogram:?}");
    if worst > SAME_COMMAND_A {
        return Err(format!(
            "not an exact replay: i_b_base differs from the recording by up to {worst:.3e} A (an \
             arm with R̂_s feedback, another configuration than the preset, or several presets)"
        ));
    }
    println!("exact replay: i_b_base as recorded (largest difference {worst:.1e} A)");
    Ok(())
}
