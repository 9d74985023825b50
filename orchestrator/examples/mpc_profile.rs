//! The MPC alone, for profiling. Two workloads:
//!
//! - the loop (default): along the Manhattan cycle, the state moved by its own commands with the
//!   MPC's model (as in the loop table of `benches/mpc.rs`), no plant, no estimator, no Clarabel
//!   interleave;
//! - `--cold`: the 400 cold instances of `benches/mpc.rs` (memory reset before each), each solved
//!   `--best-of B` times (default 5) for the smallest time.
//!
//! Prints the KKT solves, a checksum of the commands (a refactor that keeps the arithmetic keeps
//! it), the solve time (median / p99 / max), how the steps were solved and the slowest ones. With
//! `--repeat K`, step (or instance) K alone is solved `--reps R` times (default 2000) from the
//! memory it had: one step's profile. Wall times on a shared machine are noisy; `valgrind
//! --tool=callgrind` instruction counts of this program are not (`--dump-after='*Mpc::solve'`
//! gives one count per solve).
//!
//!     cargo run --release -p orchestrator --example mpc_profile [preset] [horizon] [--cold]
//!         [--best-of B] [--repeat K] [--reps R]
//!     valgrind --tool=callgrind target/release/examples/mpc_profile mpc-plus-0.05hz 10 --repeat 246

use std::collections::BTreeMap;

use orchestrator::control::{Controller, ControllerInput, Decision, Mpc, MpcParams};
use orchestrator::scenario::{DemandProfile, DriveCycle, Vehicle};

#[path = "../benches/common/cold_inputs.rs"]
mod cold_inputs;

struct Options {
    preset: String,
    horizon: usize,
    cold: bool,
    best_of: usize,
    repeat: Option<usize>,
    reps: usize,
}

fn options() -> Options {
    let mut o = Options {
        preset: "mpc-plus-0.05hz".into(),
        horizon: 10,
        cold: false,
        best_of: 5,
        repeat: None,
        reps: 2000,
    };
    let mut positional = 0;
    let mut args = std::env::args().skip(1);
    let number = |args: &mut std::iter::Skip<std::env::Args>, flag: &str| -> usize {
        let v = args.next().and_then(|v| v.parse().ok());
        v.unwrap_or_else(|| panic!("{flag} takes a number"))
    };
    while let Some(a) = args.next() {
        match a.as_str() {
            "--cold" => o.cold = true,
            "--best-of" => o.best_of = number(&mut args, "--best-of").max(1),
            "--repeat" => o.repeat = Some(number(&mut args, "--repeat")),
            "--reps" => o.reps = number(&mut args, "--reps"),
            _ if positional == 0 => {
                o.preset = a;
                positional += 1;
            }
            _ => o.horizon = a.parse().expect("horizon"),
        }
    }
    o
}

/// What is printed per step.
struct Step {
    us: f64,
    k: usize,
    kkt_solves: u32,
    iterations: u32,
    path: &'static str,
}

/// Checksum, KKT solves and the per-step records of a run.
#[derive(Default)]
struct Record {
    checksum: u64,
    kkt_solves: u64,
    steps: Vec<Step>,
}

impl Record {
    fn push(&mut self, k: usize, us: f64, d: &Decision) {
        let g = &d.diagnostics;
        self.kkt_solves += u64::from(g.kkt_solves);
        self.checksum = self.checksum.rotate_left(7)
            ^ d.command.i_b_applied.to_bits()
            ^ d.command.i_sc.to_bits().rotate_left(3);
        self.steps.push(Step {
            us,
            k,
            kkt_solves: g.kkt_solves,
            iterations: g.iterations,
            path: g.path.name(),
        });
    }

    fn print(mut self, title: &str) {
        self.steps.sort_by(|a, b| a.us.total_cmp(&b.us));
        let s = &self.steps;
        let q = |x: f64| s[((s.len() - 1) as f64 * x).round() as usize].us;
        println!(
            "{title}: {} steps, {} KKT solves, checksum {:016x}, solve µs median {:.1} p99 {:.1} max {:.1}",
            s.len(),
            self.kkt_solves,
            self.checksum,
            q(0.5),
            q(0.99),
            q(1.0)
        );
        let mut paths: BTreeMap<&str, (usize, u32, u32)> = BTreeMap::new();
        for p in s {
            let e = paths.entry(p.path).or_default();
            e.0 += 1;
            e.1 = e.1.max(p.iterations);
            e.2 += p.iterations;
        }
        for (path, (count, max_iter, sum)) in paths {
            println!("  {path}: {count} steps, solver iterations at most {max_iter}, {sum} in all");
        }
        println!("slowest steps (µs, step, KKT solves, solver iterations, path):");
        for p in s.iter().rev().take(12) {
            println!(
                "  {:8.1}  {:5}  {:3}  {:3}  {}",
                p.us, p.k, p.kkt_solves, p.iterations, p.path
            );
        }
    }
}

fn main() {
    let o = options();
    let mut p = MpcParams::preset(&o.preset).expect("preset name");
    p.horizon = o.horizon;
    let mut mpc = Mpc::new(p.clone()).expect("valid preset");
    let title = format!(
        "{} N = {}{}",
        o.preset,
        o.horizon,
        if o.cold { " cold" } else { "" }
    );
    if o.cold {
        cold(&mut mpc, &o, &title);
    } else {
        drive_cycle(&mut mpc, &p, &o, &title);
    }
}

/// `step` solved `reps` times from the memory `mpc` has now.
fn repeat(mpc: &mut Mpc, inp: &ControllerInput, reps: usize, what: &str) {
    let memory = mpc.memory();
    let start = std::time::Instant::now();
    for _ in 0..reps {
        mpc.restore_memory(&memory).expect("own memory");
        std::hint::black_box(mpc.step(inp).expect("valid input"));
    }
    let us = start.elapsed().as_secs_f64() * 1e6 / reps.max(1) as f64;
    println!("{what}: {us:.1} µs per solve ({reps} solves, memory restored before each)");
}

fn cold(mpc: &mut Mpc, o: &Options, title: &str) {
    let cases = cold_inputs::cold_inputs(400);
    if let Some(k) = o.repeat {
        mpc.reset();
        repeat(mpc, &cases[k], o.reps, &format!("instance {k}"));
        return;
    }
    let mut record = Record::default();
    for (k, inp) in cases.iter().enumerate() {
        let (mut best, mut last) = (f64::INFINITY, None);
        for _ in 0..o.best_of {
            mpc.reset();
            let d = mpc.step(inp).expect("valid input");
            best = best.min(d.diagnostics.solve_time_us);
            last = Some(d);
        }
        record.push(k, best, &last.expect("solved at least once"));
    }
    record.print(title);
}

fn drive_cycle(mpc: &mut Mpc, p: &MpcParams, o: &Options, title: &str) {
    let cycle = DriveCycle::load("manhattan").expect("built-in cycle");
    let demand = DemandProfile::new(&Vehicle::default(), &cycle, 1);
    let (mut soc_b, mut e_sc_kj) = (
        0.6,
        p.limits.c_sc * (0.9 * p.limits.v_sc_max).powi(2) / 2000.0,
    );
    let steps = (demand.duration() / p.ts) as usize;
    let mut record = Record::default();
    for k in 0..steps {
        let t = k as f64 * p.ts;
        let inp = ControllerInput {
            t,
            p_demand_kw: demand.at(t),
            soc_b,
            v_sc: (2000.0 * e_sc_kj / p.limits.c_sc).sqrt(),
            r_s_hat: 0.064,
        };
        if o.repeat == Some(k) {
            repeat(mpc, &inp, o.reps, &format!("step {k}"));
            return;
        }
        let d = mpc.step(&inp).expect("valid input");
        record.push(k, d.diagnostics.solve_time_us, &d);
        soc_b -= p.ts * d.command.i_b_applied / (3600.0 * p.limits.q_b_ah);
        e_sc_kj -= p.ts * inp.v_sc * d.command.i_sc / 1000.0;
    }
    record.print(title);
}
