//! Behaviour of the Clarabel MPC: constraints at the solution, the injected line in a closed
//! loop, infeasible demand, SC at its SoC limits, rejected input, determinism, fallbacks, CLI.

#[path = "../../tests/src/seed.rs"]
mod seed;

use orchestrator::control::{
    ControlError, Controller, ControllerInput, Decision, Fallback, Mpc, MpcParams, Polish,
    SolvePath, SolveStatus,
};
use orchestrator::scenario::{DemandProfile, DriveCycle, Vehicle};

fn input(t: f64, p_demand_kw: f64, soc_b: f64, v_sc: f64) -> ControllerInput {
    ControllerInput {
        t,
        p_demand_kw,
        soc_b,
        v_sc,
        r_s_hat: 0.064,
    }
}

fn presets() -> Vec<(&'static str, MpcParams)> {
    vec![
        ("MPC-", MpcParams::mpc_minus()),
        ("MPC+ 0.5 Hz", MpcParams::mpc_plus_0p5hz()),
        ("MPC+ 0.05 Hz", MpcParams::mpc_plus_0p05hz()),
    ]
}

#[test]
fn constraints_hold_at_the_solution() {
    let mut seed = seed::test_seed("constraints_hold_at_the_solution", 12345);
    let mut uniform = |lo: f64, hi: f64| {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        lo + (hi - lo) * ((seed >> 11) as f64 / (1u64 << 53) as f64)
    };
    for (name, prm) in presets() {
        let mut mpc = Mpc::new(prm.clone()).expect("controller");
        let mut feasible = 0;
        for _ in 0..200 {
            let inp = input(
                uniform(0.0, 1000.0),
                uniform(-150.0, 200.0),
                uniform(0.2, 0.9),
                uniform(312.5, 618.75),
            );
            let (dec, plan) = mpc.solve(&inp).expect("valid input");
            let plan = plan.unwrap_or_else(|| panic!("{name}: fallback on {inp:?}: {dec:?}"));
            let c = plan.check(&prm);
            let tol = 1e-5;
            assert!(c.battery_current_a <= tol, "{name} {inp:?}: {c:?}");
            assert!(c.sc_current_a <= tol, "{name} {inp:?}: {c:?}");
            assert!(c.sc_voltage_v <= tol, "{name} {inp:?}: {c:?}");
            assert!(c.soc_b <= 1e-9, "{name} {inp:?}: {c:?}");
            assert!(c.i_ex_a <= tol, "{name} {inp:?}: {c:?}");
            // the command itself is within the hard bounds
            let l = &prm.limits;
            assert!((l.i_b_min..=l.i_b_max).contains(&dec.command.i_b_applied));
            assert!((l.i_sc_min..=l.i_sc_max).contains(&dec.command.i_sc));
            if dec.diagnostics.slack_kw < 1e-6 {
                feasible += 1;
                assert!(c.balance_kw <= 1e-6, "{name} {inp:?}: balance {c:?}");
            }
        }
        assert!(
            feasible >= 100,
            "{name}: only {feasible} feasible instances"
        );
    }
}

/// Amplitude of `x` at frequency `f` (Hz), samples every `ts` s (single-bin DFT / lock-in).
fn amplitude_at(x: &[f64], t: &[f64], f: f64) -> f64 {
    let (mut re, mut im) = (0.0, 0.0);
    for (xi, ti) in x.iter().zip(t) {
        let ph = 2.0 * std::f64::consts::PI * f * ti;
        re += xi * ph.cos();
        im += xi * ph.sin();
    }
    2.0 * (re * re + im * im).sqrt() / x.len() as f64
}

#[test]
fn injected_line_is_in_the_battery_current() {
    for (name, prm, periods) in [
        ("MPC+ 0.5 Hz", MpcParams::mpc_plus_0p5hz(), 40.0),
        ("MPC+ 0.05 Hz", MpcParams::mpc_plus_0p05hz(), 10.0),
    ] {
        let f = prm.injection.f_hz();
        let ts = prm.ts;
        let steps = (periods / f / ts).round() as usize;
        let l = prm.limits.clone();
        let mut mpc = Mpc::new(prm).expect("controller");
        let (mut soc_b, mut v_sc) = (0.6, 0.9 * l.v_sc_max);
        let (mut i_b, mut t_s, mut i_ex) = (Vec::new(), Vec::new(), Vec::new());
        for k in 0..steps {
            let t = k as f64 * ts;
            let dec = mpc.step(&input(t, 20.0, soc_b, v_sc)).expect("step");
            assert!(
                dec.diagnostics.fallback.is_none(),
                "{name}: fallback at {t}"
            );
            let c = dec.command;
            i_b.push(c.i_b_applied);
            t_s.push(t);
            i_ex.push(c.i_ex_amplitude);
            // exact constant-current updates over the step
            soc_b -= ts * c.i_b_applied / (3600.0 * l.q_b_ah);
            v_sc -= ts * c.i_sc / l.c_sc;
        }
        let mean_i_ex = i_ex.iter().sum::<f64>() / i_ex.len() as f64;
        let amp = amplitude_at(&i_b, &t_s, f);
        println!("{name}: amplitude at {f} Hz = {amp:.3} A, mean I_ex = {mean_i_ex:.3} A");
        assert!(mean_i_ex >= 5.0 - 1e-6, "{name}: I_ex below its minimum");
        assert!(
            amp >= 0.9 * mean_i_ex,
            "{name}: amplitude {amp} < 0.9 × {mean_i_ex}"
        );
    }
}

#[test]
fn infeasible_demand_is_served_as_far_as_the_bounds_allow() {
    for (name, prm) in presets() {
        let l = prm.limits.clone();
        let mut mpc = Mpc::new(prm).expect("controller");
        let (dec, plan) = mpc
            .solve(&input(3.0, 400.0, 0.6, 0.8 * l.v_sc_max))
            .expect("step");
        let plan = plan.expect("solved");
        let d = &dec.diagnostics;
        assert!(d.fallback.is_none(), "{name}: {d:?}");
        assert!(
            d.unmet_demand_kw > 100.0,
            "{name}: unmet {}",
            d.unmet_demand_kw
        );
        assert!(d.slack_kw > 100.0, "{name}: slack {}", d.slack_kw);
        // with injection the drawn current touches the bound at the cosine's peak
        let peak = plan.i_b_applied.iter().fold(f64::MIN, |a, &b| a.max(b));
        assert!(
            (peak - l.i_b_max).abs() < 1e-3,
            "{name}: battery not at its bound: {plan:?}"
        );
        // the SC discharges too (at its current limit: v_SC = 500 V, nothing limits it earlier)
        assert!(
            dec.command.i_sc > 0.99 * l.i_sc_max,
            "{name}: {:?}",
            dec.command
        );
        let delivered =
            l.v_b * dec.command.i_b_applied / 1000.0 + 0.8 * l.v_sc_max * dec.command.i_sc / 1000.0;
        assert!(
            (400.0 - delivered - d.unmet_demand_kw).abs() < 1e-6,
            "{name}: unmet inconsistent"
        );
    }
}

#[test]
fn sc_at_its_soc_limits_is_not_pushed_beyond() {
    for (name, prm) in presets() {
        let l = prm.limits.clone();
        let mut mpc = Mpc::new(prm.clone()).expect("controller");
        // 50 %: discharge demand beyond the battery
        let v_min = l.soc_sc_min * l.v_sc_max;
        let (dec, plan) = mpc.solve(&input(1.0, 150.0, 0.6, v_min)).expect("step");
        let plan = plan.expect("solved");
        assert!(
            dec.command.i_sc <= 1e-6,
            "{name}: SC discharged at 50 %: {:?}",
            dec.command
        );
        assert!(
            plan.v_sc.iter().all(|&v| v >= v_min - 1e-6),
            "{name}: {:?}",
            plan.v_sc
        );
        assert!(
            dec.diagnostics.unmet_demand_kw > 0.0,
            "{name}: {:?}",
            dec.diagnostics
        );
        // 99 %: regeneration beyond the battery
        let v_max = l.soc_sc_max * l.v_sc_max;
        let (dec, plan) = mpc.solve(&input(1.0, -150.0, 0.6, v_max)).expect("step");
        let plan = plan.expect("solved");
        assert!(
            dec.command.i_sc >= -1e-6,
            "{name}: SC charged at 99 %: {:?}",
            dec.command
        );
        assert!(
            plan.v_sc.iter().all(|&v| v <= v_max + 1e-6),
            "{name}: {:?}",
            plan.v_sc
        );
        // already below the band: it may not discharge further
        let (dec, _) = mpc
            .solve(&input(1.0, 150.0, 0.6, v_min - 10.0))
            .expect("step");
        assert!(
            dec.command.i_sc <= 1e-6,
            "{name}: below the band: {:?}",
            dec.command
        );
    }
}

#[test]
fn invalid_input_is_rejected_with_the_field_name() {
    let mut mpc = Mpc::new(MpcParams::mpc_plus_0p5hz()).expect("controller");
    let ok = input(0.0, 10.0, 0.5, 500.0);
    let cases: [(&str, ControllerInput); 7] = [
        (
            "p_demand_kw",
            ControllerInput {
                p_demand_kw: f64::NAN,
                ..ok
            },
        ),
        (
            "t",
            ControllerInput {
                t: f64::INFINITY,
                ..ok
            },
        ),
        (
            "soc_b",
            ControllerInput {
                soc_b: f64::NAN,
                ..ok
            },
        ),
        ("soc_b", ControllerInput { soc_b: 1.5, ..ok }),
        ("v_sc", ControllerInput { v_sc: 0.0, ..ok }),
        (
            "v_sc",
            ControllerInput {
                v_sc: f64::NEG_INFINITY,
                ..ok
            },
        ),
        (
            "r_s_hat",
            ControllerInput {
                r_s_hat: -0.01,
                ..ok
            },
        ),
    ];
    for (field, inp) in cases {
        match mpc.step(&inp) {
            Err(e @ ControlError::InvalidInput { field: f, .. }) => {
                assert_eq!(f, field);
                assert!(e.to_string().contains(field), "{e}");
            }
            other => panic!("{field}: expected rejection, got {other:?}"),
        }
    }
    assert!(mpc.step(&ok).is_ok());
}

fn without_time(mut d: Decision) -> Decision {
    d.diagnostics.solve_time_us = 0.0;
    d
}

#[test]
fn same_input_gives_a_bit_identical_decision() {
    for (name, prm) in presets() {
        let inp = input(12.3, 35.0, 0.55, 480.0);
        let mut a = Mpc::new(prm.clone()).expect("controller");
        let mut b = Mpc::new(prm).expect("controller");
        let empty = a.memory();
        let first = without_time(a.step(&inp).expect("step"));
        // The memory (plan, active sets) is all a solve depends on besides its input: restored
        // after another step, the same input gives the same decision.
        let _ = a.step(&input(99.0, -60.0, 0.3, 600.0)).expect("step");
        a.restore_memory(&empty).expect("same parameters");
        let again = without_time(a.step(&inp).expect("step"));
        let fresh = without_time(b.step(&inp).expect("step"));
        assert_eq!(first, again, "{name}: same controller");
        assert_eq!(first, fresh, "{name}: fresh controller");
        let bits = |d: &Decision| {
            [
                d.command.i_b_base,
                d.command.i_ex_amplitude,
                d.command.i_b_applied,
                d.command.i_sc,
            ]
            .map(f64::to_bits)
        };
        assert_eq!(bits(&first), bits(&again));
    }
}

#[test]
fn solver_failure_falls_back_to_a_bounded_command() {
    let mut prm = MpcParams::mpc_plus_0p5hz();
    // Clarabel's failure is what is tested: the active-set path or our interior point would
    // answer without it.
    prm.solver.warm_active_set = false;
    prm.solver.interior_point = false;
    let l = prm.limits.clone();
    let mut mpc = Mpc::new(prm.clone()).expect("controller");
    // no previous plan: rule-based split
    mpc.set_max_iter(1).expect("settings");
    let dec = mpc.step(&input(0.0, 100.0, 0.6, 500.0)).expect("step");
    assert_eq!(dec.diagnostics.status, SolveStatus::MaxIterations);
    assert_eq!(dec.diagnostics.fallback, Some(Fallback::RuleBasedSplit));
    let c = dec.command;
    assert!(
        (l.i_b_min..=l.i_b_max).contains(&c.i_b_applied)
            && (l.i_sc_min..=l.i_sc_max).contains(&c.i_sc)
    );
    assert!(
        (c.i_b_applied - (c.i_b_base + c.i_ex_amplitude)).abs() < 1e-9,
        "cos(0) = 1"
    );
    // after a good solve, the next failure uses the previous plan shifted by one step
    mpc.set_max_iter(100).expect("settings");
    let good = mpc.step(&input(1.0, 30.0, 0.6, 500.0)).expect("step");
    assert!(good.diagnostics.fallback.is_none());
    mpc.set_max_iter(1).expect("settings");
    let dec = mpc
        .step(&input(1.0 + prm.ts, 30.0, 0.6, 500.0))
        .expect("step");
    assert_eq!(
        dec.diagnostics.fallback,
        Some(Fallback::PreviousPlanShifted { steps: 1 })
    );
    assert_eq!(dec.command.i_b_base, good.command.i_b_base);
    // with a state where the old plan no longer fits (SC at 50 % and the plan discharging)
    let dec = mpc
        .step(&input(1.0 + 2.0 * prm.ts, 150.0, 0.6, 312.5))
        .expect("step");
    if dec.diagnostics.fallback == Some(Fallback::RuleBasedSplit) {
        assert!(dec.command.i_sc <= 1e-9);
    }
    assert!((l.i_sc_min..=l.i_sc_max).contains(&dec.command.i_sc));
}

/// Steps on the warm path, steps in all, and warm steps certified on a degenerate active set
/// (dependent active rows dropped), over a run checked by [`warm_matches_cold`].
struct WarmRun {
    warm_steps: usize,
    steps: usize,
    degenerate_warm_steps: usize,
}

/// Run a warm and a cold controller side by side over 300 s of the Manhattan cycle from
/// `soc_b` and v_SC = 0.9 v_max, the state moved by the warm commands; assert that every step
/// gives the same decision and that the cold polish certifies.
fn warm_matches_cold(prm: &MpcParams, soc_b0: f64) -> WarmRun {
    let cycle = DriveCycle::load("manhattan").expect("built-in cycle");
    let demand = DemandProfile::new(&Vehicle::default(), &cycle, 1);
    let mut warm = Mpc::new(prm.clone()).expect("controller");
    let mut cold_prm = prm.clone();
    cold_prm.solver.warm_active_set = false;
    cold_prm.solver.interior_point = false;
    let mut cold = Mpc::new(cold_prm).expect("controller");
    let l = &prm.limits;
    let (mut soc_b, mut e_sc) = (soc_b0, l.c_sc * (0.9 * l.v_sc_max).powi(2) / 2000.0);
    let steps = (300.0 / prm.ts) as usize;
    let (mut warm_steps, mut degenerate_warm_steps, mut worst) = (0, 0, 0.0f64);
    for k in 0..steps {
        let t = k as f64 * prm.ts;
        let inp = ControllerInput {
            t,
            p_demand_kw: demand.at(t),
            soc_b,
            v_sc: (2000.0 * e_sc / l.c_sc).sqrt(),
            r_s_hat: 0.05,
        };
        let a = warm.step(&inp).expect("step");
        let b = cold.step(&inp).expect("step");
        assert_eq!(b.diagnostics.path, SolvePath::Clarabel);
        assert!(
            matches!(b.diagnostics.polish, Polish::Certified { .. }),
            "t = {t}: cold polish {:?}",
            b.diagnostics.polish
        );
        if a.diagnostics.path == SolvePath::WarmActiveSet {
            warm_steps += 1;
            if let Polish::Certified { dependent_rows, .. } = a.diagnostics.polish {
                degenerate_warm_steps += usize::from(dependent_rows > 0);
            }
        }
        let d = (a.command.i_b_applied - b.command.i_b_applied)
            .abs()
            .max((a.command.i_sc - b.command.i_sc).abs());
        worst = worst.max(d);
        assert!(
            d <= 1e-6,
            "t = {t}: warm and cold commands differ by {d:.2e} A"
        );
        let (ja, jb) = (a.diagnostics.objective, b.diagnostics.objective);
        let (ja, jb) = (ja.expect("objective"), jb.expect("objective"));
        assert!(
            (ja - jb).abs() <= 1e-9 * jb.abs().max(1.0),
            "t = {t}: J {ja} vs {jb}"
        );
        soc_b -= prm.ts * a.command.i_b_applied / (3600.0 * l.q_b_ah);
        e_sc -= prm.ts * inp.v_sc * a.command.i_sc / 1000.0;
    }
    println!(
        "{:?} from SoC_b {soc_b0}: {warm_steps}/{steps} steps on the warm path \
         ({degenerate_warm_steps} on a degenerate active set), worst difference {worst:.1e} A",
        prm.injection
    );
    WarmRun {
        warm_steps,
        steps,
        degenerate_warm_steps,
    }
}

/// The warm path (previous step's active set, certified by the KKT conditions) returns the same
/// decision as a cold Clarabel solve + polish, over a stretch of the Manhattan cycle with the
/// state moved by the commands; and it is the path actually taken on most steps.
#[test]
fn warm_path_gives_the_cold_solution() {
    for prm in [MpcParams::mpc_minus(), MpcParams::mpc_plus_0p5hz()] {
        let run = warm_matches_cold(&prm, 0.6);
        // Measured 97–99 % over the whole cycle; a broken warm path or repair shows up here.
        assert!(
            run.warm_steps * 10 >= run.steps * 8,
            "warm path used on only {}/{} steps",
            run.warm_steps,
            run.steps
        );
    }
}

/// The same with the battery below and above its SoC band: MPC− then keeps i_b = 0 on many
/// steps with all N SoC_b rows active on i_b (linearly dependent), and the warm path must
/// certify those degenerate active sets too.
#[test]
fn warm_path_gives_the_cold_solution_outside_the_soc_band() {
    for soc_b in [0.15, 0.95] {
        let run = warm_matches_cold(&MpcParams::mpc_minus(), soc_b);
        assert!(
            run.warm_steps * 10 >= run.steps * 8,
            "SoC_b {soc_b}: warm path used on only {}/{} steps",
            run.warm_steps,
            run.steps
        );
        assert!(
            run.degenerate_warm_steps > 0,
            "SoC_b {soc_b}: no degenerate active set on the warm path"
        );
    }
}

#[test]
fn cli_solve_json_round_trip() {
    let text = r#"{"controller": {"preset": "mpc-plus-0.05hz", "overrides": {"lambda1": 2.0,
        "injection": {"mode": "fixed", "f_hz": 0.05, "i_ex": 3.0}}},
        "input": {"t": 5.0, "p_demand_kw": 30.0, "soc_b": 0.5, "v_sc": 520.0, "r_s_hat": 0.07}}"#;
    let out = orchestrator::cli::mpc::solve_json(text).expect("solve");
    let v: serde_json::Value = serde_json::from_str(&out).expect("json");
    assert_eq!(v["diagnostics"]["status"], "solved");
    assert_eq!(v["command"]["i_ex_amplitude"], 3.0);
    assert_eq!(v["params"]["lambda1"], 2.0);
    let bad = r#"{"controller": {"preset": "mpc-minus"}, "input": {"t": 0, "p_demand_kw": 1,
        "soc_b": 0.5, "v_sc": 500, "r_s_hat": 0.06, "extra": 1}}"#;
    assert!(
        orchestrator::cli::mpc::solve_json(bad)
            .unwrap_err()
            .contains("extra")
    );
    let nan = r#"{"controller": {"preset": "mpc-minus"}, "input": {"t": 0, "p_demand_kw": 1,
        "soc_b": 2.0, "v_sc": 500, "r_s_hat": 0.06}}"#;
    assert!(
        orchestrator::cli::mpc::solve_json(nan)
            .unwrap_err()
            .contains("soc_b")
    );
}
