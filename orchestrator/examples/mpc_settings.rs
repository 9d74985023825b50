//! Interleaved timing of Clarabel's iterative refinement on the same MPC+ instances: prints the
//! median / p99 solve times with it on and off, their ratio, and the largest difference of the
//! applied currents. A measurement to rerun when settings change, not a test.

use orchestrator::control::{Controller, ControllerInput, Mpc, MpcParams};

fn mpc(iterative_refinement: bool) -> Mpc {
    let mut p = MpcParams::mpc_plus_0p5hz();
    p.solver.iterative_refinement = iterative_refinement;
    Mpc::new(p).expect("valid preset")
}

fn main() {
    let (mut on, mut off) = (mpc(true), mpc(false));
    let (mut t_on, mut t_off, mut max_diff, mut fallbacks) = (Vec::new(), Vec::new(), 0.0f64, 0);
    let mut state = 12345u64;
    let mut uniform = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let n = 3000;
    for k in 0..n {
        let input = ControllerInput {
            t: k as f64 * 0.2,
            p_demand_kw: -100.0 + 250.0 * uniform(),
            soc_b: 0.3 + 0.5 * uniform(),
            v_sc: 330.0 + 280.0 * uniform(),
            r_s_hat: 0.064,
        };
        // Alternate which runs first so that cache and load effects fall on both alike.
        let (a, b) = if k % 2 == 0 {
            let a = on.step(&input).expect("valid input");
            (a, off.step(&input).expect("valid input"))
        } else {
            let b = off.step(&input).expect("valid input");
            (on.step(&input).expect("valid input"), b)
        };
        fallbacks +=
            a.diagnostics.fallback.is_some() as usize + b.diagnostics.fallback.is_some() as usize;
        t_on.push(a.diagnostics.solve_time_us);
        t_off.push(b.diagnostics.solve_time_us);
        max_diff = max_diff
            .max((a.command.i_b_applied - b.command.i_b_applied).abs())
            .max((a.command.i_sc - b.command.i_sc).abs());
        on.reset();
        off.reset();
    }
    t_on.sort_by(f64::total_cmp);
    t_off.sort_by(f64::total_cmp);
    let (median, p99) = (n / 2, n * 99 / 100);
    println!(
        "refinement on: median {:.0} µs, p99 {:.0} µs; off: median {:.0} µs, p99 {:.0} µs; ratio {:.2}; max current difference {:.1e} A; fallbacks {fallbacks}",
        t_on[median],
        t_on[p99],
        t_off[median],
        t_off[p99],
        t_off[median] / t_on[median],
        max_diff
    );
}
