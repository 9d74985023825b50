//! Solve time of MPC− and MPC+ (Clarabel) at N = 10, 20, 50, 100, and the ratio against IPOPT
//! (tools/mpc_nlp_check.py) on the same N = 10 problems, measured in the same run.
//!
//! `cargo bench -p orchestrator --bench mpc` (set `HESS_PYTHON` for the IPOPT ratio). First a
//! percentile table (median / p99 of the Clarabel solve time per step, as reported in the
//! diagnostics), then the criterion benchmarks of a whole `step` (data update + solve).

use std::hint::black_box;
use std::path::PathBuf;

use criterion::Criterion;
use orchestrator::control::{Controller, ControllerInput, Decision, Mpc, MpcParams, SolvePath};
use orchestrator::scenario::{DemandProfile, DriveCycle, Vehicle};

/// Fixed-seed random states and demands.
fn inputs(count: usize) -> Vec<ControllerInput> {
    let mut s = 0x5EED_u64;
    let mut u = |lo: f64, hi: f64| {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        lo + (hi - lo) * ((s >> 11) as f64 / (1u64 << 53) as f64)
    };
    (0..count)
        .map(|_| ControllerInput {
            t: u(0.0, 2000.0),
            p_demand_kw: u(-120.0, 150.0),
            soc_b: u(0.25, 0.85),
            v_sc: u(330.0, 612.0),
            r_s_hat: u(0.03, 0.09),
        })
        .collect()
}

fn configs() -> Vec<(String, MpcParams)> {
    let mut v = Vec::new();
    for n in [10, 20, 50, 100] {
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

/// Median / p99 of the solve time per configuration; IPOPT ratio at N = 10.
fn percentile_report() {
    println!(
        "\n{:<18} {:>7} {:>11} {:>11} {:>9} {:>9}",
        "config", "solves", "median µs", "p99 µs", "iters", "fallbacks"
    );
    let cases = inputs(400);
    for (name, p) in configs() {
        let count = if p.horizon >= 50 { 100 } else { 400 };
        let mut mpc = match Mpc::new(p.clone()) {
            Ok(m) => m,
            Err(e) => {
                println!("{name}: {e}");
                continue;
            }
        };
        let (mut times, mut iters, mut fallbacks) = (Vec::new(), 0u64, 0);
        for inp in cases.iter().take(count) {
            mpc.reset();
            if let Ok(d) = mpc.step(inp) {
                times.push(d.diagnostics.solve_time_us);
                iters += u64::from(d.diagnostics.iterations);
                fallbacks += usize::from(d.diagnostics.fallback.is_some());
            }
        }
        times.sort_by(f64::total_cmp);
        println!(
            "{name:<18} {:>7} {:>11.1} {:>11.1} {:>9.1} {:>9}",
            times.len(),
            percentile(&times, 0.5),
            percentile(&times, 0.99),
            iters as f64 / times.len() as f64,
            fallbacks
        );
        if p.horizon == 10 {
            ipopt_ratio(
                &name,
                &p,
                &cases[..100],
                "Clarabel + polish",
                percentile(&times, 0.5),
            );
        }
    }
    println!();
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

/// Per-step solve time over a drive cycle, warm path on vs off, interleaved on the same inputs.
fn sequence_report() {
    let cycle = DriveCycle::load("manhattan").expect("built-in cycle");
    let demand = DemandProfile::new(&Vehicle::default(), &cycle, 1);
    println!(
        "\nManhattan cycle ({:.0} s; N > 10: first 300 s), per-step solve time, warm active set on vs off (same inputs)",
        demand.duration()
    );
    println!(
        "{:<16} {:>6} {:>9} {:>11} {:>9} {:>11} {:>9} {:>8} {:>10}",
        "config",
        "steps",
        "warm hit",
        "median µs",
        "p99 µs",
        "cold med µs",
        "cold p99",
        "ratio",
        "max ΔA"
    );
    let long = |n: usize| {
        let mut p = MpcParams::mpc_plus_0p5hz();
        p.horizon = n;
        p
    };
    for (name, p) in [
        ("MPC-", MpcParams::mpc_minus()),
        ("MPC+0.5Hz", MpcParams::mpc_plus_0p5hz()),
        ("MPC+0.05Hz", MpcParams::mpc_plus_0p05hz()),
        ("MPC+0.5Hz/N=20", long(20)),
        ("MPC+0.5Hz/N=50", long(50)),
        ("MPC+0.5Hz/N=100", long(100)),
    ] {
        let mut warm = Mpc::new(p.clone()).expect("preset");
        let mut cold_p = p.clone();
        cold_p.solver.warm_active_set = false;
        let mut cold = Mpc::new(cold_p).expect("preset");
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
        let (mut tw, mut tc, mut hits, mut max_diff) = (Vec::new(), Vec::new(), 0, 0.0f64);
        let mut seen = Vec::with_capacity(steps);
        for k in 0..steps {
            let inp = state.input(k as f64 * p.ts, &demand, p.limits.c_sc);
            seen.push(inp);
            let (a, b) = if k % 2 == 0 {
                let a = warm.step(&inp).expect("valid input");
                (a, cold.step(&inp).expect("valid input"))
            } else {
                let b = cold.step(&inp).expect("valid input");
                (warm.step(&inp).expect("valid input"), b)
            };
            hits += usize::from(a.diagnostics.path == SolvePath::WarmActiveSet);
            tw.push(a.diagnostics.solve_time_us);
            tc.push(b.diagnostics.solve_time_us);
            max_diff = max_diff
                .max((a.command.i_b_applied - b.command.i_b_applied).abs())
                .max((a.command.i_sc - b.command.i_sc).abs());
            state.apply(&p, &inp, &a);
        }
        tw.sort_by(f64::total_cmp);
        tc.sort_by(f64::total_cmp);
        println!(
            "{name:<16} {steps:>6} {:>8.1}% {:>11.1} {:>9.1} {:>11.1} {:>9.1} {:>8.2} {:>10.1e}",
            100.0 * hits as f64 / steps as f64,
            percentile(&tw, 0.5),
            percentile(&tw, 0.99),
            percentile(&tc, 0.5),
            percentile(&tc, 0.99),
            percentile(&tw, 0.5) / percentile(&tc, 0.5),
            max_diff
        );
        if p.horizon == 10 {
            let sample: Vec<ControllerInput> = seen.iter().step_by(steps / 100).copied().collect();
            ipopt_ratio(name, &p, &sample, "the warm path", percentile(&tw, 0.5));
        }
    }
    println!();
}

fn criterion_benches(c: &mut Criterion) {
    let cases = inputs(64);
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

fn main() {
    sequence_report();
    percentile_report();
    let mut c = Criterion::default().configure_from_args();
    criterion_benches(&mut c);
    c.final_summary();
}
