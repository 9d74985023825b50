//! The cold instances of `benches/mpc.rs` (shared with `examples/mpc_profile.rs`).

use orchestrator::control::ControllerInput;

/// Fixed-seed random states and demands; every fourth one with a state outside its band.
pub fn cold_inputs(count: usize) -> Vec<ControllerInput> {
    let mut s = 0x5EED_u64;
    let mut u = |lo: f64, hi: f64| {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        lo + (hi - lo) * ((s >> 11) as f64 / (1u64 << 53) as f64)
    };
    (0..count)
        .map(|i| {
            let mut c = ControllerInput {
                t: u(0.0, 2000.0),
                p_demand_kw: u(-120.0, 150.0),
                soc_b: u(0.25, 0.85),
                v_sc: u(330.0, 612.0),
                r_s_hat: u(0.03, 0.09),
            };
            match i % 16 {
                3 => c.soc_b = u(0.1, 0.2),
                7 => c.soc_b = u(0.9, 0.97),
                11 => c.v_sc = u(200.0, 312.0),
                15 => c.v_sc = u(619.0, 625.0),
                _ => {}
            }
            c
        })
        .collect()
}
