//! The MPC alone along the Manhattan cycle, for profiling: the state is moved by its own commands
//! with the MPC's model (as in the loop table of `benches/mpc.rs`), no plant, no estimator, no
//! Clarabel interleave. Prints the KKT solves, a checksum of the commands (a refactor that keeps
//! the arithmetic keeps it), the per-step solve time (median / p99 / max) and the slowest steps.
//! With `--repeat K`, step K is solved 2000 more times from the memory it had, and the run stops
//! there: one step's profile. Wall times on a shared machine are noisy; `valgrind
//! --tool=callgrind` instruction counts of this program are not.
//!
//!     cargo run --release -p orchestrator --example mpc_profile [preset] [horizon] [--repeat K]
//!     valgrind --tool=callgrind target/release/examples/mpc_profile mpc-plus-0.05hz 10 --repeat 246

use orchestrator::control::{Controller, ControllerInput, Mpc, MpcParams};
use orchestrator::scenario::{DemandProfile, DriveCycle, Vehicle};

const REPEATS: usize = 2000;

fn main() {
    let (mut positional, mut repeat) = (Vec::new(), None);
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        if a == "--repeat" {
            let k = args.next().and_then(|k| k.parse::<usize>().ok());
            repeat = Some(k.expect("--repeat takes a step index"));
        } else {
            positional.push(a);
        }
    }
    let preset = positional.first().map_or("mpc-plus-0.05hz", |s| s.as_str());
    let horizon: usize = positional
        .get(1)
        .map_or(10, |s| s.parse().expect("horizon"));
    let mut p = MpcParams::preset(preset).expect("preset name");
    p.horizon = horizon;

    let cycle = DriveCycle::load("manhattan").expect("built-in cycle");
    let demand = DemandProfile::new(&Vehicle::default(), &cycle, 1);
    let mut mpc = Mpc::new(p.clone()).expect("valid preset");
    let (mut soc_b, mut e_sc_kj) = (
        0.6,
        p.limits.c_sc * (0.9 * p.limits.v_sc_max).powi(2) / 2000.0,
    );
    let steps = (demand.duration() / p.ts) as usize;
    let (mut kkt_solves, mut checksum) = (0u64, 0u64);
    let mut per_step = Vec::with_capacity(steps);
    for k in 0..steps {
        let t = k as f64 * p.ts;
        let inp = ControllerInput {
            t,
            p_demand_kw: demand.at(t),
            soc_b,
            v_sc: (2000.0 * e_sc_kj / p.limits.c_sc).sqrt(),
            r_s_hat: 0.064,
        };
        if repeat == Some(k) {
            let memory = mpc.memory();
            let start = std::time::Instant::now();
            for _ in 0..REPEATS {
                mpc.restore_memory(&memory).expect("own memory");
                std::hint::black_box(mpc.step(&inp).expect("valid input"));
            }
            let us = start.elapsed().as_secs_f64() * 1e6 / REPEATS as f64;
            println!(
                "step {k}: {us:.1} µs per solve ({REPEATS} solves, memory restored before each)"
            );
            return;
        }
        let d = mpc.step(&inp).expect("valid input");
        let g = &d.diagnostics;
        kkt_solves += u64::from(g.kkt_solves);
        checksum = checksum.rotate_left(7)
            ^ d.command.i_b_applied.to_bits()
            ^ d.command.i_sc.to_bits().rotate_left(3);
        per_step.push((g.solve_time_us, k, g.kkt_solves, g.path.name()));
        soc_b -= p.ts * d.command.i_b_applied / (3600.0 * p.limits.q_b_ah);
        e_sc_kj -= p.ts * inp.v_sc * d.command.i_sc / 1000.0;
    }
    per_step.sort_by(|a, b| a.0.total_cmp(&b.0));
    let q = |x: f64| per_step[((per_step.len() - 1) as f64 * x).round() as usize].0;
    println!(
        "{preset} N = {horizon}: {steps} steps, {kkt_solves} KKT solves, checksum {checksum:016x}, \
         solve µs median {:.1} p99 {:.1} max {:.1}",
        q(0.5),
        q(0.99),
        q(1.0)
    );
    println!("slowest steps (µs, step, KKT solves, path):");
    for (us, k, kkt, path) in per_step.iter().rev().take(12) {
        println!("  {us:8.1}  {k:5}  {kkt:3}  {path}");
    }
}
