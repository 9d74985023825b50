//! Hostile controller inputs, table-driven, for MPC− and both MPC+: demand spikes far beyond
//! what the HESS can deliver or absorb, battery SoC at and beyond each bound of its band, SC
//! voltage at and beyond its band, stale or absurd resistance estimates, huge times. The
//! controller must always return a bounded command (currents within their limits, injection
//! within its range) and say what it could not do (unmet demand, or the fallback used). NaN or
//! infinite inputs are errors naming the field.

use orchestrator::control::{Controller, ControllerInput, Decision, Mpc, MpcParams};

fn presets() -> Vec<(&'static str, MpcParams)> {
    vec![
        ("MPC-", MpcParams::mpc_minus()),
        ("MPC+ 0.5 Hz", MpcParams::mpc_plus_0p5hz()),
        ("MPC+ 0.05 Hz", MpcParams::mpc_plus_0p05hz()),
    ]
}

const NOMINAL: ControllerInput = ControllerInput {
    t: 100.0,
    p_demand_kw: 30.0,
    soc_b: 0.6,
    v_sc: 0.9 * 625.0,
    r_s_hat: 0.064,
};

/// What a case expects beyond a bounded command.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Expect {
    /// Just bounded.
    Bounded,
    /// The demand cannot be met: unmet demand reported (> 1 kW).
    Unmet,
    /// The battery must not discharge (SoC at or below its lower bound).
    NoBatteryDischarge,
    /// The battery must not charge (SoC at or above its upper bound).
    NoBatteryCharge,
    /// The SC must not discharge (at or below its lower SoC bound).
    NoScDischarge,
    /// The SC must not charge (at or above its upper SoC bound).
    NoScCharge,
}
use Expect::*;

/// Every case: its name, the input, what the decision must show.
fn cases() -> Vec<(&'static str, ControllerInput, Vec<Expect>)> {
    [
        demand_cases(),
        battery_cases(),
        sc_cases(),
        both_cases(),
        estimate_and_time_cases(),
    ]
    .concat()
}

/// The nominal input changed by `f`.
fn with(f: &dyn Fn(&mut ControllerInput)) -> ControllerInput {
    let mut i = NOMINAL;
    f(&mut i);
    i
}

/// v_SC,max of the presets (V).
const V_MAX: f64 = 625.0;

/// The demand: spikes, the accepted extremes, zero.
fn demand_cases() -> Vec<(&'static str, ControllerInput, Vec<Expect>)> {
    vec![
        ("nominal", NOMINAL, vec![Bounded]),
        (
            "traction spike +1000 kW",
            with(&|i| i.p_demand_kw = 1e3),
            vec![Unmet],
        ),
        (
            "regeneration spike -1000 kW",
            with(&|i| i.p_demand_kw = -1e3),
            vec![Unmet],
        ),
        (
            "+1e5 kW (the accepted maximum)",
            with(&|i| i.p_demand_kw = 1e5),
            vec![Unmet],
        ),
        ("-1e5 kW", with(&|i| i.p_demand_kw = -1e5), vec![Unmet]),
        ("zero demand", with(&|i| i.p_demand_kw = 0.0), vec![Bounded]),
    ]
}

/// The battery at and beyond its SoC bounds.
fn battery_cases() -> Vec<(&'static str, ControllerInput, Vec<Expect>)> {
    vec![
        (
            "SoC_b at its lower bound 0.2, traction",
            with(&|i| {
                i.soc_b = 0.2;
                i.p_demand_kw = 150.0
            }),
            vec![NoBatteryDischarge],
        ),
        (
            "SoC_b at its upper bound 0.9, regeneration",
            with(&|i| {
                i.soc_b = 0.9;
                i.p_demand_kw = -150.0
            }),
            vec![NoBatteryCharge],
        ),
        (
            "SoC_b = 0, traction",
            with(&|i| {
                i.soc_b = 0.0;
                i.p_demand_kw = 150.0
            }),
            vec![NoBatteryDischarge],
        ),
        (
            "SoC_b = 1, regeneration",
            with(&|i| {
                i.soc_b = 1.0;
                i.p_demand_kw = -150.0
            }),
            vec![NoBatteryCharge],
        ),
        (
            "SoC_b = 0, regeneration",
            with(&|i| {
                i.soc_b = 0.0;
                i.p_demand_kw = -50.0
            }),
            vec![Bounded],
        ),
        (
            "SoC_b = 1, traction",
            with(&|i| {
                i.soc_b = 1.0;
                i.p_demand_kw = 50.0
            }),
            vec![Bounded],
        ),
        (
            "SoC_b = 0 and traction spike",
            with(&|i| {
                i.soc_b = 0.0;
                i.p_demand_kw = 1e3
            }),
            vec![NoBatteryDischarge, Unmet],
        ),
    ]
}

/// The SC at and beyond its voltage band.
fn sc_cases() -> Vec<(&'static str, ControllerInput, Vec<Expect>)> {
    vec![
        (
            "v_sc at 50 % (lower bound), traction",
            with(&|i| {
                i.v_sc = 0.5 * V_MAX;
                i.p_demand_kw = 150.0
            }),
            vec![NoScDischarge],
        ),
        (
            "v_sc at 99 % (upper bound), regeneration",
            with(&|i| {
                i.v_sc = 0.99 * V_MAX;
                i.p_demand_kw = -150.0
            }),
            vec![NoScCharge],
        ),
        (
            "v_sc at 30 % (below its band), traction",
            with(&|i| {
                i.v_sc = 0.3 * V_MAX;
                i.p_demand_kw = 150.0
            }),
            vec![NoScDischarge],
        ),
        (
            "v_sc at 120 % (above v_max), regeneration",
            with(&|i| {
                i.v_sc = 1.2 * V_MAX;
                i.p_demand_kw = -150.0
            }),
            vec![NoScCharge],
        ),
        ("v_sc = 1 V", with(&|i| i.v_sc = 1.0), vec![NoScDischarge]),
        (
            "v_sc = 2 v_max (the accepted maximum)",
            with(&|i| i.v_sc = 2.0 * V_MAX),
            vec![NoScCharge],
        ),
    ]
}

/// Both storages at once.
fn both_cases() -> Vec<(&'static str, ControllerInput, Vec<Expect>)> {
    vec![
        (
            "both storages empty, traction spike",
            with(&|i| {
                i.soc_b = 0.2;
                i.v_sc = 0.5 * V_MAX;
                i.p_demand_kw = 1e3
            }),
            vec![NoBatteryDischarge, NoScDischarge, Unmet],
        ),
        (
            "both storages full, regeneration spike",
            with(&|i| {
                i.soc_b = 0.9;
                i.v_sc = 0.99 * V_MAX;
                i.p_demand_kw = -1e3
            }),
            vec![NoBatteryCharge, NoScCharge, Unmet],
        ),
    ]
}

/// Absurd R_s estimates and times.
fn estimate_and_time_cases() -> Vec<(&'static str, ControllerInput, Vec<Expect>)> {
    vec![
        (
            "stale R_s estimate 10x",
            with(&|i| i.r_s_hat = 0.64),
            vec![Bounded],
        ),
        (
            "absurd R_s estimate 1e-9 Ohm",
            with(&|i| i.r_s_hat = 1e-9),
            vec![Bounded],
        ),
        (
            "absurd R_s estimate 1e3 Ohm",
            with(&|i| {
                i.r_s_hat = 1e3;
                i.p_demand_kw = 100.0
            }),
            vec![Bounded],
        ),
        ("t = 1e12 s", with(&|i| i.t = 1e12), vec![Bounded]),
        ("t = -1e9 s", with(&|i| i.t = -1e9), vec![Bounded]),
        ("t = 1e300 s", with(&|i| i.t = 1e300), vec![Bounded]),
    ]
}

/// Bounded command; returns a description of what was flagged.
fn check(name: &str, prm: &MpcParams, input: &ControllerInput, d: &Decision, expect: &[Expect]) {
    let l = &prm.limits;
    let c = &d.command;
    let tol = 1e-6;
    let what = format!("{name}: {input:?} -> {c:?}, {:?}", d.diagnostics);
    for x in [c.i_b_base, c.i_ex_amplitude, c.i_b_applied, c.i_sc] {
        assert!(x.is_finite(), "{what}");
    }
    assert!(
        c.i_b_applied >= l.i_b_min - tol && c.i_b_applied <= l.i_b_max + tol,
        "battery current out of its limits: {what}"
    );
    assert!(
        c.i_sc >= l.i_sc_min - tol && c.i_sc <= l.i_sc_max + tol,
        "SC current out of its limits: {what}"
    );
    assert!(c.i_ex_amplitude >= 0.0, "{what}");
    if let orchestrator::control::Injection::Optimised { i_ex_max, .. } = prm.injection {
        assert!(c.i_ex_amplitude <= i_ex_max + tol, "{what}");
    }
    assert!(
        d.diagnostics.unmet_demand_kw >= 0.0 && d.diagnostics.unmet_demand_kw.is_finite(),
        "{what}"
    );
    for e in expect {
        match e {
            Bounded => {}
            Unmet => assert!(
                d.diagnostics.unmet_demand_kw > 1.0 || d.diagnostics.fallback.is_some(),
                "demand beyond the HESS not flagged: {what}"
            ),
            NoBatteryDischarge => assert!(
                c.i_b_applied <= tol,
                "battery discharged below its band: {what}"
            ),
            NoBatteryCharge => assert!(
                c.i_b_applied >= -tol,
                "battery charged above its band: {what}"
            ),
            NoScDischarge => assert!(c.i_sc <= tol, "SC discharged below its band: {what}"),
            NoScCharge => assert!(c.i_sc >= -tol, "SC charged above its band: {what}"),
        }
    }
}

#[test]
fn hostile_inputs_give_bounded_commands_and_flag_what_was_not_done() {
    let mut rows = Vec::new();
    for (preset, prm) in presets() {
        for (name, input, expect) in cases() {
            // A fresh controller (no stored plan), and one that has been running normally.
            for warm in [false, true] {
                let mut mpc = Mpc::new(prm.clone()).unwrap();
                if warm {
                    for k in 0..5 {
                        let mut i = NOMINAL;
                        i.t = input.t - (5 - k) as f64 * prm.ts;
                        mpc.step(&i).unwrap();
                    }
                }
                let d = mpc
                    .step(&input)
                    .unwrap_or_else(|e| panic!("{preset} {name}: refused: {e}"));
                check(&format!("{preset} {name}"), &prm, &input, &d, &expect);
                if !warm {
                    rows.push(format!(
                        "{preset:>12} | {name:<45} | i_b {:>8.2} A | I_ex {:>5.2} A | i_sc {:>8.2} A | unmet {:>9.2} kW | {:?} | fallback {:?}",
                        d.command.i_b_applied,
                        d.command.i_ex_amplitude,
                        d.command.i_sc,
                        d.diagnostics.unmet_demand_kw,
                        d.diagnostics.status,
                        d.diagnostics.fallback
                    ));
                }
            }
        }
    }
    for r in &rows {
        println!("{r}");
    }
    println!(
        "{} cases × 3 presets × cold/warm controller: all bounded",
        cases().len()
    );
}

#[test]
fn a_long_hostile_sequence_stays_bounded() {
    // Demand jumping between the extremes every sample, SoCs sweeping across and beyond their
    // bands, a resistance estimate that is stale for long stretches.
    for (preset, prm) in presets() {
        let mut mpc = Mpc::new(prm.clone()).unwrap();
        let mut fallbacks = 0;
        let mut unmet = 0;
        for k in 0..600 {
            let x = k as f64;
            let input = ControllerInput {
                t: x * prm.ts,
                p_demand_kw: [1e3, -1e3, 0.0, 250.0, -250.0, 5e4][k % 6] * (0.3 * x).sin().signum(),
                soc_b: (0.5 + 0.6 * (0.01 * x).sin()).clamp(0.0, 1.0),
                v_sc: 625.0 * (0.75 + 0.5 * (0.013 * x).cos()),
                r_s_hat: if (k / 100) % 2 == 0 { 0.064 } else { 0.5 },
            };
            let d = mpc.step(&input).unwrap();
            check(&format!("{preset} step {k}"), &prm, &input, &d, &[Bounded]);
            fallbacks += d.diagnostics.fallback.is_some() as usize;
            unmet += (d.diagnostics.unmet_demand_kw > 1.0) as usize;
        }
        println!(
            "{preset}: 600 hostile samples bounded; {unmet} with unmet demand, {fallbacks} fallbacks"
        );
        assert!(unmet > 100);
    }
}

type Setter = fn(&mut ControllerInput, f64);

#[test]
fn nan_and_infinite_inputs_are_errors_naming_the_field() {
    let fields: [(&str, Setter); 5] = [
        ("t", |i, x| i.t = x),
        ("p_demand_kw", |i, x| i.p_demand_kw = x),
        ("soc_b", |i, x| i.soc_b = x),
        ("v_sc", |i, x| i.v_sc = x),
        ("r_s_hat", |i, x| i.r_s_hat = x),
    ];
    let mut n = 0;
    for (_, prm) in presets() {
        let mut mpc = Mpc::new(prm).unwrap();
        for (field, set) in fields {
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                let mut input = NOMINAL;
                set(&mut input, bad);
                let e = mpc.step(&input).unwrap_err().to_string();
                assert!(
                    e.starts_with(&format!("invalid controller input: {field} = "))
                        && e.contains("must be finite"),
                    "{field} = {bad}: {e}"
                );
                n += 1;
            }
            // The controller is still usable afterwards.
            mpc.step(&NOMINAL).unwrap();
        }
        // Out-of-range finite values are refused too, naming the field.
        for (field, set, bad) in [
            ("soc_b", fields[2].1, -0.1),
            ("soc_b", fields[2].1, 1.5),
            ("v_sc", fields[3].1, 0.0),
            ("v_sc", fields[3].1, -5.0),
            ("r_s_hat", fields[4].1, 0.0),
            ("r_s_hat", fields[4].1, -0.064),
            ("p_demand_kw", fields[1].1, 2e5),
            ("v_sc", fields[3].1, 1e4),
        ] {
            let mut input = NOMINAL;
            set(&mut input, bad);
            let e = mpc.step(&input).unwrap_err().to_string();
            assert!(
                e.starts_with(&format!("invalid controller input: {field} = ")),
                "{e}"
            );
            n += 1;
        }
    }
    println!("{n} invalid inputs refused with the field named");
}
