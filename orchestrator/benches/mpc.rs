//! Solve time of MPC− and MPC+ at N = 10, 20, 50, 100: the active-set path (previous step's set,
//! else the structural guess, Clarabel + polish only when neither certifies) against the old path
//! (Clarabel + polish on every step, `warm_active_set = false`), interleaved on the same problems
//! in the same run, and the ratio against IPOPT (tools/mpc_nlp_check.py) on the same problems
//! (100 of each table's at N ≤ 20, 30 at N ≥ 50).
//!
//! `cargo bench -p orchestrator --bench mpc` (set `HESS_PYTHON` for the IPOPT ratio;
//! `-- --test` runs the criterion part once). Two percentile tables (median / p99 / max of the
//! solve time per step, as the controller reports it in its diagnostics): in the loop (a drive
//! cycle, the state moved by the commands) and cold (random instances, memory reset before each
//! solve), then the criterion benchmarks of a whole `step` (data update + solve).

use std::hint::black_box;
use std::path::PathBuf;

use criterion::Criterion;
use orchestrator::control::{Controller, ControllerInput, Decision, Mpc, MpcParams, SolvePath};
use orchestrator::scenario::{DemandProfile, DriveCycle, Vehicle};

#[path = "common/cold_inputs.rs"]
mod cold_inputs;
use cold_inputs::cold_inputs;

/// Presets × horizons; `HESS_BENCH_N="10 100"` restricts the horizons (quick looks).
fn configs() -> Vec<(String, MpcParams)> {
    let horizons: Vec<usize> = std::env::var("HESS_BENCH_N")
        .ok()
        .map(|s| {
            s.split_whitespace()
                .filter_map(|n| n.parse().ok())
                .collect()
        })
        .unwrap_or_else(|| vec![10, 20, 50, 100]);
    let mut v = Vec::new();
    for n in horizons {
        for (name, mut p) in [
            ("MPC-", MpcParams::mpc_minus()),
            ("MPC+0.5Hz", MpcParams::mpc_plus_0p5hz()),
            ("MPC+0.05Hz", MpcParams::mpc_plus_0p05hz()),
        ] {
            p.horizon = n;
            v.push((format!("{name}/N={n}"), p));
        }
    }
    v
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

/// Solve times (µs) of both paths on the same problems, and what the new path did (below each
/// table row: the new path's steps by how they were solved, with median / p99 / max of the time,
/// of the KKT solves on active sets and of the interior-point iterations).
#[derive(Default)]
struct Pair {
    new: Vec<f64>,
    old: Vec<f64>,
    fallbacks: usize,
    max_diff: f64,
    /// Per step of the new path: how it was solved, time (µs), KKT solves, IPM iterations.
    by_path: Vec<(SolvePath, f64, u32, u32)>,
}

impl Pair {
    /// Solve `inp` with both controllers, the order alternating (so neither always runs on a warm
    /// cache), and record the times and the largest difference of the commands.
    fn step(&mut self, k: usize, new: &mut Mpc, old: &mut Mpc, inp: &ControllerInput) -> Decision {
        let (a, b) = if k.is_multiple_of(2) {
            let a = new.step(inp).expect("valid input");
            (a, old.step(inp).expect("valid input"))
        } else {
            let b = old.step(inp).expect("valid input");
            (new.step(inp).expect("valid input"), b)
        };
        self.fallbacks += usize::from(a.diagnostics.fallback.is_some());
        self.new.push(a.diagnostics.solve_time_us);
        let g = &a.diagnostics;
        self.by_path
            .push((g.path, g.solve_time_us, g.kkt_solves, g.iterations));
        self.old.push(b.diagnostics.solve_time_us);
        self.max_diff = self
            .max_diff
            .max((a.command.i_b_applied - b.command.i_b_applied).abs())
            .max((a.command.i_sc - b.command.i_sc).abs());
        a
    }

    fn header(title: &str) {
        println!("\n{title}");
        println!(
            "{:<18} {:>6} | {:>8} {:>8} {:>8} | {:>8} {:>8} {:>8} | {:>6} {:>6} {:>6} | {:>9} {:>7} {:>4} {:>8}",
            "config",
            "steps",
            "new med",
            "p99",
            "max",
            "old med",
            "p99",
            "max",
            "×med",
            "×p99",
            "×max",
            "Clarabel",
            "own IPM",
            "fb",
            "max ΔA"
        );
    }

    /// Share of the new path's steps solved by `path` (%).
    fn share(&self, path: SolvePath) -> f64 {
        let k = self.by_path.iter().filter(|p| p.0 == path).count();
        100.0 * k as f64 / self.by_path.len().max(1) as f64
    }

    /// One table row; returns the new path's median (µs).
    fn row(&mut self, name: &str) -> f64 {
        self.new.sort_by(f64::total_cmp);
        self.old.sort_by(f64::total_cmp);
        let (n, o) = (&self.new, &self.old);
        let q = |v: &[f64], x| percentile(v, x);
        println!(
            "{name:<18} {:>6} | {:>8.1} {:>8.1} {:>8.1} | {:>8.1} {:>8.1} {:>8.1} | {:>6.1} {:>6.1} {:>6.1} | {:>8.1}% {:>6.1}% {:>4} {:>8.1e}",
            n.len(),
            q(n, 0.5),
            q(n, 0.99),
            q(n, 1.0),
            q(o, 0.5),
            q(o, 0.99),
            q(o, 1.0),
            q(o, 0.5) / q(n, 0.5),
            q(o, 0.99) / q(n, 0.99),
            q(o, 1.0) / q(n, 1.0),
            self.share(SolvePath::Clarabel),
            self.share(SolvePath::InteriorPoint),
            self.fallbacks,
            self.max_diff
        );
        // The new path by how each step was solved: share, time, and the work (deterministic).
        for path in [
            SolvePath::WarmActiveSet,
            SolvePath::ColdActiveSet,
            SolvePath::InteriorPoint,
            SolvePath::Clarabel,
        ] {
            let pick = |f: fn(&(SolvePath, f64, u32, u32)) -> f64| {
                let mut v: Vec<f64> = self.by_path.iter().filter(|p| p.0 == path).map(f).collect();
                v.sort_by(f64::total_cmp);
                v
            };
            let (t, k, it) = (pick(|p| p.1), pick(|p| p.2 as f64), pick(|p| p.3 as f64));
            if t.is_empty() {
                continue;
            }
            let dist = |v: &[f64]| {
                format!(
                    "{:.0} / {:.0} / {:.0}",
                    percentile(v, 0.5),
                    percentile(v, 0.99),
                    percentile(v, 1.0)
                )
            };
            let iterations = if path == SolvePath::Clarabel || path == SolvePath::InteriorPoint {
                format!(", iterations {}", dist(&it))
            } else {
                String::new()
            };
            println!(
                "    {:<16} {:>5.1} % of steps | µs {:>19} | KKT solves {:>10}{iterations}",
                path.name(),
                self.share(path),
                dist(&t),
                dist(&k),
            );
        }
        q(n, 0.5)
    }
}

/// The same parameters with the active-set path off: Clarabel + polish on every step.
fn old_path(p: &MpcParams) -> Mpc {
    let mut old = p.clone();
    old.solver.warm_active_set = false;
    old.solver.interior_point = false;
    Mpc::new(old).expect("preset")
}

/// Runs of the new path per cold instance for its best-of time.
const BEST_OF: usize = 3;

/// Cold solves (memory reset before each): new path vs old path; the IPOPT ratio.
fn percentile_report() {
    Pair::header(
        "Cold solves (random instances, a quarter outside the bands; memory reset before each): \
         new path vs old path (Clarabel + polish), µs; ×: old / new",
    );
    let cases = cold_inputs(400);
    for (name, p) in configs() {
        let count = if p.horizon >= 50 { 100 } else { 400 };
        let (mut new, mut old) = (Mpc::new(p.clone()).expect("preset"), old_path(&p));
        let mut pair = Pair::default();
        // Each instance's smallest time over BEST_OF runs of the new path: its cost without the
        // machine's interruptions (one run, as in the row, is what a shared VM adds to it).
        let mut best = Vec::with_capacity(count);
        for (k, inp) in cases.iter().take(count).enumerate() {
            new.reset();
            old.reset();
            let first = pair
                .step(k, &mut new, &mut old, inp)
                .diagnostics
                .solve_time_us;
            let again = (1..BEST_OF).map(|_| {
                new.reset();
                new.step(inp)
                    .expect("valid input")
                    .diagnostics
                    .solve_time_us
            });
            best.push(again.fold(first, f64::min));
        }
        let median = pair.row(&name);
        best.sort_by(f64::total_cmp);
        println!(
            "    {:<16} best of {BEST_OF} runs per instance | µs {:.0} / {:.0} / {:.0}",
            "new path",
            percentile(&best, 0.5),
            percentile(&best, 0.99),
            percentile(&best, 1.0)
        );
        ipopt_ratio(
            &name,
            &p,
            &cases[..ipopt_problems(&p)],
            "the new path",
            median,
        );
    }
    println!();
}

/// How many of a table's problems IPOPT solves for its ratio: fewer at long horizons, where
/// building and solving one costs IPOPT (CasADi) tens of milliseconds.
fn ipopt_problems(p: &MpcParams) -> usize {
    if p.horizon >= 50 { 30 } else { 100 }
}

/// Run the NLP check on the same problems and print IPOPT's median time and the ratio.
fn ipopt_ratio(
    name: &str,
    p: &MpcParams,
    cases: &[ControllerInput],
    ours: &str,
    ours_median_us: f64,
) {
    let Some(py) = std::env::var_os("HESS_PYTHON") else {
        println!("    (IPOPT ratio not measured: HESS_PYTHON is not set)");
        return;
    };
    let dir = match tempfile::tempdir() {
        Ok(d) => d,
        Err(e) => return println!("    (no temp dir: {e})"),
    };
    let cases_path = dir.path().join("cases.json");
    let out_path = dir.path().join("out.json");
    let body: Vec<_> = cases
        .iter()
        .map(|c| serde_json::json!({ "params": p, "input": c }))
        .collect();
    if std::fs::write(
        &cases_path,
        serde_json::json!({ "cases": body }).to_string(),
    )
    .is_err()
    {
        return println!("    (cannot write cases)");
    }
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tools/mpc_nlp_check.py");
    let status = std::process::Command::new(py)
        .arg(script)
        .arg(&cases_path)
        .arg(&out_path)
        .output();
    let Ok(out) = status else {
        return println!("    (cannot run HESS_PYTHON)");
    };
    if !out.status.success() {
        return println!(
            "    (mpc_nlp_check.py failed: {})",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let parsed: Option<Vec<f64>> = std::fs::read_to_string(&out_path)
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| {
            v["results"].as_array().map(|r| {
                r.iter()
                    .filter_map(|x| x["ipopt_time_s"].as_f64())
                    .collect()
            })
        });
    let Some(mut t) = parsed.filter(|t| !t.is_empty()) else {
        return println!("    (no IPOPT times)");
    };
    t.sort_by(f64::total_cmp);
    let med_us = percentile(&t, 0.5) * 1e6;
    println!(
        "    {name}: IPOPT median {med_us:.0} µs, p99 {:.0} µs on {} of these problems → {ours} is {:.1}× faster (median)",
        percentile(&t, 0.99) * 1e6,
        cases.len(),
        med_us / ours_median_us
    );
}

/// Inputs of a closed-loop-like run: the Manhattan bus cycle's demand, the state moved by the
/// commands of `lead` with the MPC's own model (no plant, no estimator: this isolates the solver).
struct Sequence {
    soc_b: f64,
    e_sc_kj: f64,
}

impl Sequence {
    fn input(&self, t: f64, demand: &DemandProfile, c_sc: f64) -> ControllerInput {
        ControllerInput {
            t,
            p_demand_kw: demand.at(t),
            soc_b: self.soc_b,
            v_sc: (2000.0 * self.e_sc_kj / c_sc).sqrt(),
            r_s_hat: 0.064,
        }
    }
    fn apply(&mut self, p: &MpcParams, inp: &ControllerInput, d: &Decision) {
        self.soc_b -= p.ts * d.command.i_b_applied / (3600.0 * p.limits.q_b_ah);
        self.e_sc_kj -= p.ts * inp.v_sc * d.command.i_sc / 1000.0;
    }
}

/// Per-step solve time over a drive cycle (the state moved by the new path's commands), new path
/// vs old path interleaved on the same inputs.
fn sequence_report() {
    let cycle = DriveCycle::load("manhattan").expect("built-in cycle");
    let demand = DemandProfile::new(&Vehicle::default(), &cycle, 1);
    Pair::header(&format!(
        "In the loop: Manhattan cycle ({:.0} s; N > 10: first 300 s), per-step solve time, new \
         path vs old path (Clarabel + polish) on the same inputs, µs; ×: old / new",
        demand.duration()
    ));
    for (name, p) in configs() {
        let (mut new, mut old) = (Mpc::new(p.clone()).expect("preset"), old_path(&p));
        let mut state = Sequence {
            soc_b: 0.6,
            e_sc_kj: p.limits.c_sc * (0.9 * p.limits.v_sc_max).powi(2) / 2000.0,
        };
        // long horizons: the first 300 s only (the table is about the per-step cost)
        let span = if p.horizon > 10 {
            300.0
        } else {
            demand.duration()
        };
        let steps = (span / p.ts) as usize;
        let mut pair = Pair::default();
        let mut seen = Vec::with_capacity(steps);
        for k in 0..steps {
            let inp = state.input(k as f64 * p.ts, &demand, p.limits.c_sc);
            seen.push(inp);
            let a = pair.step(k, &mut new, &mut old, &inp);
            state.apply(&p, &inp, &a);
        }
        let median = pair.row(&name);
        let every = (steps / ipopt_problems(&p)).max(1);
        let sample: Vec<ControllerInput> = seen.iter().step_by(every).copied().collect();
        ipopt_ratio(&name, &p, &sample, "the new path", median);
    }
    println!();
}

fn criterion_benches(c: &mut Criterion) {
    let cases = cold_inputs(64);
    for (name, p) in configs() {
        let Ok(mut mpc) = Mpc::new(p) else { continue };
        let mut i = 0;
        c.bench_function(&format!("step/{name}"), |b| {
            b.iter(|| {
                i = (i + 1) % cases.len();
                black_box(mpc.step(black_box(&cases[i])).ok())
            })
        });
    }
}

/// The machine's own interruptions in this run: a busy loop reading the clock for one second,
/// the gaps between consecutive reads counted by size. On this project's shared 2-core VMs there
/// are 50–100 gaps > 100 µs per second (steal time), the worst 200–600 µs: a one-run maximum over
/// hundreds of solves of ≈ 100 µs nearly always includes one, which is why the cold table also
/// gives each instance's best of 3 runs.
fn machine_noise() {
    let start = std::time::Instant::now();
    let mut last = start;
    let (mut over, mut worst) = ([0usize; 3], 0.0f64);
    while start.elapsed().as_secs_f64() < 1.0 {
        let now = std::time::Instant::now();
        let gap = (now - last).as_secs_f64() * 1e6;
        last = now;
        worst = worst.max(gap);
        for (count, limit) in over.iter_mut().zip([50.0, 100.0, 200.0]) {
            *count += usize::from(gap > limit);
        }
    }
    println!(
        "\nThis machine, now: a 1 s busy loop saw {} / {} / {} gaps > 50 / 100 / 200 µs between \
         clock reads, the worst {worst:.0} µs (interruptions a solve's time includes)",
        over[0], over[1], over[2]
    );
}

fn main() {
    machine_noise();
    sequence_report();
    machine_noise();
    percentile_report();
    let mut c = Criterion::default().configure_from_args();
    criterion_benches(&mut c);
    c.final_summary();
}
