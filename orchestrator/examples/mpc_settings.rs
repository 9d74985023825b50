//! Interleaved comparison of solver settings on the same cold MPC+ instances (every solve is a
//! Clarabel solve: `reset` before each): median / p99 solve time, mean iterations, how often the
//! polish certified, rejection reasons, and the largest applied-current difference from a
//! reference (tolerances 1e-9, polish on). A measurement to rerun when settings change, not a
//! test: `cargo run --release -p orchestrator --example mpc_settings [preset] [horizon] [count]`.

use std::collections::BTreeMap;

use orchestrator::control::{Controller, ControllerInput, Mpc, MpcParams, Polish};

fn mpc(preset: &str, horizon: usize, tol: f64, refinement: bool, polish: bool) -> Mpc {
    let mut p = MpcParams::preset(preset).expect("preset name");
    p.horizon = horizon;
    p.solver.tol_gap_abs = tol;
    p.solver.tol_gap_rel = tol;
    p.solver.tol_feas = tol;
    p.solver.max_iter = 200;
    p.solver.iterative_refinement = refinement;
    p.solver.polish = polish;
    Mpc::new(p).expect("valid preset")
}

#[derive(Default)]
struct Stats {
    times: Vec<f64>,
    iterations: u64,
    certified: usize,
    rejected: BTreeMap<String, usize>,
    fallbacks: usize,
    max_diff: f64,
}

fn main() {
    let preset = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "mpc-plus-0.5hz".into());
    let horizon: usize = std::env::args()
        .nth(2)
        .map_or(10, |a| a.parse().expect("horizon"));
    let n: usize = std::env::args()
        .nth(3)
        .map_or(2000, |a| a.parse().expect("count"));
    let mut reference = mpc(&preset, horizon, 1e-9, false, true);
    let mut candidates: Vec<(String, Mpc, Stats)> = [
        (1e-8, true, false),
        (1e-8, false, false),
        (1e-8, false, true),
        (1e-7, false, true),
        (1e-6, false, true),
        (1e-5, false, true),
    ]
    .into_iter()
    .map(|(tol, refine, polish)| {
        (
            format!("tol {tol:.0e} refine {refine} polish {polish}"),
            mpc(&preset, horizon, tol, refine, polish),
            Stats::default(),
        )
    })
    .collect();
    let mut state = 12345u64;
    let mut uniform = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    for k in 0..n {
        let input = ControllerInput {
            t: 2000.0 * uniform(),
            p_demand_kw: -100.0 + 250.0 * uniform(),
            soc_b: 0.22 + 0.66 * uniform(),
            v_sc: 330.0 + 280.0 * uniform(),
            r_s_hat: 0.02 + 0.08 * uniform(),
        };
        reference.reset();
        let want = reference.step(&input).expect("valid input");
        // Rotate the order so that cache and load effects fall on all alike.
        let m = candidates.len();
        for j in 0..m {
            let (_, ctl, st) = &mut candidates[(j + k) % m];
            ctl.reset();
            let got = ctl.step(&input).expect("valid input");
            st.times.push(got.diagnostics.solve_time_us);
            st.iterations += u64::from(got.diagnostics.iterations);
            st.fallbacks += usize::from(got.diagnostics.fallback.is_some());
            match got.diagnostics.polish {
                Polish::Certified { .. } => st.certified += 1,
                Polish::Rejected { reason } => {
                    *st.rejected.entry(format!("{reason:?}")).or_default() += 1
                }
                Polish::NotRun => {}
            }
            st.max_diff = st
                .max_diff
                .max((got.command.i_b_applied - want.command.i_b_applied).abs())
                .max((got.command.i_sc - want.command.i_sc).abs());
        }
    }
    println!("{preset}, N = {horizon}, {n} cold instances; reference: tol 1e-9, polish on");
    println!(
        "{:<36} {:>9} {:>8} {:>6} {:>9} {:>10}  rejected",
        "settings", "median µs", "p99 µs", "iters", "certified", "max ΔA"
    );
    for (name, _, st) in &mut candidates {
        st.times.sort_by(f64::total_cmp);
        println!(
            "{name:<36} {:>9.0} {:>8.0} {:>6.1} {:>9} {:>10.1e}  {:?}{}",
            st.times[n / 2],
            st.times[n * 99 / 100],
            st.iterations as f64 / n as f64,
            st.certified,
            st.max_diff,
            st.rejected,
            if st.fallbacks > 0 {
                format!(" fallbacks {}", st.fallbacks)
            } else {
                String::new()
            }
        );
    }
}
