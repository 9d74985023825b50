//! Long run: 100 Manhattan cycles (about 30 simulated hours) of the closed loop over the packaged
//! plant FMU with MPC− and the multi-scale EKF (the `baseline` arm). Checks: no NaN anywhere,
//! currents within their limits, SoCs within [0, 1] and within the controller's bands, and the
//! FMU's energy meters against path-independent closed forms computed here from the plant's
//! parameters:
//! - SC internal energy `½ C (v_sc,0² − v_sc,end²)`;
//! - battery internal energy `n_series · (3600 Q / η) · ∫_{z_end}^{z_0} v_OC(z) dz`, with the
//!   integral from the antiderivative of the OCV curve (written out here, independent of the
//!   plant's `integral_over_drop`).
//!
//! Choice: the Table I pack (300 Ah, ~115 kWh) would be emptied by 100 cycles of ~9.9 MJ each
//! (~275 kWh), so the battery would sit at its 20 % bound for most of the run. The pack capacity
//! is set to 3000 Ah in both the plant (`q_b_pack`) and the controller (`limits.q_b_ah`): the SoC
//! then drifts from 0.80 to about 0.56 and every bound stays inside its band without the
//! controller having to refuse demand for it. The monitored cell (driven by 0.08 × the pack
//! current) gets 0.08 × 3000 = 240 Ah, or it would be empty after four cycles.

#[path = "fixtures/support.rs"]
mod support;

use hess_plant::physics::{OcvCurve, PlantParams};
use orchestrator::runner::config::{PAPER_PRESET, RunConfig};
use orchestrator::runner::experiment::arm_specs;
use orchestrator::runner::run_arm;

const CYCLES: usize = 100;
const Q_PACK_AH: f64 = 3000.0;

/// Antiderivative of the corrected OCV `K0 − K1/z − K2 z − K3 ln z + K4 ln(1 − z)`.
fn ocv_antiderivative(o: &OcvCurve, z: f64) -> f64 {
    let y = 1.0 - z;
    o.k0 * z - o.k1 * z.ln() - 0.5 * o.k2 * z * z - o.k3 * (z * z.ln() - z)
        + o.k4 * (-(y * y.ln()) + y)
}

#[test]
fn a_hundred_cycles_without_nan_bound_violations_or_energy_drift() {
    let mut cfg = RunConfig::from_toml("paper.toml", PAPER_PRESET).unwrap();
    cfg.plant.fmu = support::plant_fmu();
    cfg.scenario.cycles = CYCLES;
    cfg.plant.parameters.insert("q_b_pack".into(), Q_PACK_AH);
    // The monitored cell carries 0.08 × the pack current: with the Table II 2.44 Ah it would be
    // empty after four cycles (the plant then refuses the step). Its capacity is scaled with the
    // pack's so that its SoC follows the pack's.
    let scale = cfg.plant.parameters["cell_current_scale"];
    cfg.plant
        .parameters
        .insert("q_cell".into(), scale * Q_PACK_AH);
    cfg.controller.limits.q_b_ah = Q_PACK_AH;
    cfg.controller.mpc_minus.limits.q_b_ah = Q_PACK_AH;
    cfg.controller.mpc_plus_0p5hz.limits.q_b_ah = Q_PACK_AH;
    cfg.controller.mpc_plus_0p05hz.limits.q_b_ah = Q_PACK_AH;
    cfg.validate().unwrap();
    let (demand, specs) = arm_specs(&cfg).unwrap();
    let spec = specs.into_iter().find(|s| s.name == "baseline").unwrap();
    assert!((spec.duration_s - CYCLES as f64 * demand.cycle_duration()).abs() < 1e-6);

    let started = std::time::Instant::now();
    let r = run_arm(&spec, |_| {});
    let wall = started.elapsed().as_secs_f64();
    assert!(r.error.is_none(), "{:?}", r.error);
    let hours = r.samples.last().unwrap().t / 3600.0;
    println!(
        "{CYCLES} cycles, {hours:.2} simulated hours, {} samples, {wall:.1} s wall time",
        r.samples.len()
    );
    assert!(hours > 29.0, "{hours} h");

    // No NaN, currents within limits, SoCs within [0, 1] and the bands.
    let l = &cfg.controller.mpc_minus.limits;
    let tol = 1e-6;
    let (mut soc_b, mut soc_sc) = ((1.0f64, 0.0f64), (1.0f64, 0.0f64));
    let (mut i_b_max, mut i_sc_max) = (0.0f64, 0.0f64);
    for s in &r.samples {
        for (name, x) in [
            ("p_demand_kw", s.p_demand_kw),
            ("i_b", s.i_b),
            ("i_sc", s.i_sc),
            ("p_b_kw", s.p_b_kw),
            ("p_sc_kw", s.p_sc_kw),
            ("p_delivered_kw", s.p_delivered_kw),
            ("unmet_kw", s.unmet_kw),
            ("soc_b", s.soc_b),
            ("soc_sc", s.soc_sc),
            ("v_sc", s.v_sc),
            ("v_b", s.v_b),
            ("v_cell", s.v_cell),
            ("soc_cell", s.soc_cell),
            ("r_s_hat", s.r_s_hat),
            ("soc_hat", s.soc_hat),
            ("q_hat_ah", s.q_hat_ah),
        ] {
            assert!(x.is_finite(), "{name} = {x} at t = {}", s.t);
        }
        assert!(
            s.i_b >= l.i_b_min - tol && s.i_b <= l.i_b_max + tol,
            "i_b = {} at t = {}",
            s.i_b,
            s.t
        );
        assert!(
            s.i_sc >= l.i_sc_min - tol && s.i_sc <= l.i_sc_max + tol,
            "i_sc = {} at t = {}",
            s.i_sc,
            s.t
        );
        soc_b = (soc_b.0.min(s.soc_b), soc_b.1.max(s.soc_b));
        soc_sc = (soc_sc.0.min(s.soc_sc), soc_sc.1.max(s.soc_sc));
        i_b_max = i_b_max.max(s.i_b.abs());
        i_sc_max = i_sc_max.max(s.i_sc.abs());
    }
    println!(
        "SoC_b in [{:.4}, {:.4}], SoC_SC in [{:.4}, {:.4}], max |i_b| {i_b_max:.2} A, max |i_sc| {i_sc_max:.2} A",
        soc_b.0, soc_b.1, soc_sc.0, soc_sc.1
    );
    assert!(
        soc_b.0 >= l.soc_b_min && soc_b.1 <= l.soc_b_max,
        "{soc_b:?}"
    );
    assert!(
        soc_sc.0 >= l.soc_sc_min - 1e-3 && soc_sc.1 <= l.soc_sc_max + 1e-3,
        "{soc_sc:?}"
    );
    assert!(soc_sc.0 >= 0.0 && soc_sc.1 <= 1.0);

    // Energy meters against the closed forms, with the plant's parameters.
    let defaults = PlantParams::default();
    let param =
        |name: &str, default: f64| cfg.plant.parameters.get(name).copied().unwrap_or(default);
    let n_series = param("n_series", defaults.pack.n_series);
    let q = param("q_b_pack", defaults.pack.q_ah);
    let eta = param("eta_pack", defaults.pack.eta);
    let c_sc = param("c_sc", defaults.sc.c);
    assert_eq!(param("capacity_fade_per_hour", 0.0), 0.0);
    let (m0, m1) = (&r.initial_measurement, &r.final_measurement);
    let ocv = defaults.ocv;
    let battery_kj = n_series
        * (3600.0 * q / eta)
        * (ocv_antiderivative(&ocv, m0.soc_b) - ocv_antiderivative(&ocv, m1.soc_b))
        / 1000.0;
    let sc_kj = 0.5 * c_sc * (m0.v_sc * m0.v_sc - m1.v_sc * m1.v_sc) / 1000.0;
    let battery_err = (m1.e_b_internal - battery_kj).abs() / battery_kj.abs();
    let sc_abs = (m1.e_sc_internal - sc_kj).abs();
    let sc_scale = 0.5 * c_sc * m0.v_sc * m0.v_sc / 1000.0;
    let balance = (m1.e_b_internal + m1.e_sc_internal - m1.e_delivered - m1.e_loss).abs()
        / (m1.e_b_internal + m1.e_sc_internal).abs();
    println!(
        "battery internal: meter {:.6} kJ, closed form {battery_kj:.6} kJ, relative error {battery_err:.2e}",
        m1.e_b_internal
    );
    println!(
        "SC internal: meter {:.6} kJ, closed form {sc_kj:.6} kJ, |error| {sc_abs:.2e} kJ = {:.2e} of the net, {:.2e} of the SC's initial energy {sc_scale:.1} kJ",
        m1.e_sc_internal,
        sc_abs / sc_kj.abs().max(f64::MIN_POSITIVE),
        sc_abs / sc_scale
    );
    println!("internal − delivered − losses: {balance:.2e} of the internal energy");
    assert!(m0.e_b_internal == 0.0 && m0.e_sc_internal == 0.0);
    assert!(battery_err < 1e-9, "battery energy drift {battery_err:e}");
    // The SC ends near where it started (λ1 pulls it to 90 %), so its net energy is small: the
    // error is measured against the net and, where the net is tiny, against its stored energy.
    assert!(
        sc_abs < 1e-9 * sc_kj.abs().max(sc_scale),
        "SC energy drift {sc_abs:e} kJ"
    );
    assert!(balance < 1e-9, "meter identity {balance:e}");
}
