//! The active-set path (previous step's set, else the structural guesses, then our interior
//! point + polish, Clarabel only when none certifies) returns the same optimum as Clarabel +
//! polish on every step (`warm_active_set = false`, `interior_point = false`), and so does our
//! interior point alone: on random instances in and out of the bands, cold (memory reset) and along
//! a drive cycle, for every preset and N = 10 and 20 (the cold guesses run up to N = 20), cold also
//! at N = 50 and 100 (our interior point alone). Both answers are certified by the KKT check, so
//! they are the same point up to the certificate's tolerances; 1e-6 A is asserted. Never a time.

#[path = "../../tests/src/seed.rs"]
mod seed;

use orchestrator::control::{
    Controller, ControllerInput, Decision, HessLimits, Mpc, MpcParams, Polish, SolvePath,
};
use orchestrator::scenario::{DemandProfile, DriveCycle, Vehicle};

/// Agreement required between the two paths (A), on i_b applied and i_SC.
const CURRENT_TOL_A: f64 = 1e-6;

use seed::Rng;

fn presets(n: usize) -> Vec<(String, MpcParams)> {
    [
        ("MPC-", MpcParams::mpc_minus()),
        ("MPC+ 0.5 Hz", MpcParams::mpc_plus_0p5hz()),
        ("MPC+ 0.05 Hz", MpcParams::mpc_plus_0p05hz()),
        (
            "MPC+ fixed I_ex = 3 A",
            MpcParams::mpc_plus_0p5hz().with_fixed_injection(3.0),
        ),
    ]
    .into_iter()
    .map(|(name, mut p)| {
        p.horizon = n;
        (format!("{name} N={n}"), p)
    })
    .collect()
}

/// A random state and demand; every other one with SoC_b and/or v_SC outside its band.
fn draw(rng: &mut Rng, l: &HessLimits, i: usize) -> ControllerInput {
    let mut c = ControllerInput {
        t: rng.uniform(0.0, 2000.0),
        p_demand_kw: rng.uniform(-120.0, 160.0),
        soc_b: rng.uniform(0.21, 0.89),
        v_sc: rng.uniform(0.51, 0.98) * l.v_sc_max,
        r_s_hat: rng.uniform(0.02, 0.1),
    };
    match i % 8 {
        1 => c.soc_b = rng.uniform(0.1, l.soc_b_min),
        3 => c.soc_b = rng.uniform(l.soc_b_max, 0.97),
        5 => c.v_sc = rng.uniform(0.3, l.soc_sc_min) * l.v_sc_max,
        7 => {
            c.v_sc = rng.uniform(l.soc_sc_max, 1.0) * l.v_sc_max;
            c.soc_b = rng.uniform(0.1, l.soc_b_min);
        }
        _ => {}
    }
    c
}

/// Clarabel + polish on every step: the reference.
fn old_path(p: &MpcParams) -> Mpc {
    let mut p = p.clone();
    p.solver.warm_active_set = false;
    p.solver.interior_point = false;
    Mpc::new(p).expect("preset")
}

/// Our interior-point method (+ polish) on every step, Clarabel only where it fails.
fn interior_point_only(p: &MpcParams) -> Mpc {
    let mut p = p.clone();
    p.solver.warm_active_set = false;
    Mpc::new(p).expect("preset")
}

fn assert_same(name: &str, inp: &ControllerInput, new: &Decision, old: &Decision) {
    for (what, d) in [("new", new), ("old", old)] {
        assert!(
            matches!(d.diagnostics.polish, Polish::Certified { .. }),
            "{name}: {what} path not certified ({:?}) on {inp:?}",
            d.diagnostics.polish
        );
    }
    let d_ib = (new.command.i_b_applied - old.command.i_b_applied).abs();
    let d_isc = (new.command.i_sc - old.command.i_sc).abs();
    assert!(
        d_ib <= CURRENT_TOL_A && d_isc <= CURRENT_TOL_A,
        "{name}: Δi_b {d_ib:.3e} A, Δi_SC {d_isc:.3e} A on {inp:?} (new {:?}, old {:?})",
        new.command,
        old.command
    );
}

#[test]
fn cold_solves_match_clarabel_and_polish() {
    let seed = seed::test_seed("cold_solves_match_clarabel_and_polish", 21);
    let mut rng = Rng(seed);
    let (mut instances, mut handed_over) = (0, 0);
    for n in [10, 20, 50, 100] {
        for (name, p) in presets(n) {
            let (mut new, mut old) = (Mpc::new(p.clone()).expect("preset"), old_path(&p));
            let mut ipm = interior_point_only(&p);
            // above N = 20 every cold instance goes to the interior point (no cold guesses)
            let count = match n {
                10 => 200,
                20 => 60,
                50 => 20,
                _ => 10,
            };
            let (mut clarabel, mut new_ipm, mut ipm_fell_back) = (0, 0, 0);
            for i in 0..count {
                let inp = draw(&mut rng, &p.limits, i);
                new.reset();
                old.reset();
                ipm.reset();
                let a = new.step(&inp).expect("valid input");
                let b = old.step(&inp).expect("valid input");
                let c = ipm.step(&inp).expect("valid input");
                assert_eq!(b.diagnostics.path, SolvePath::Clarabel);
                clarabel += usize::from(a.diagnostics.path == SolvePath::Clarabel);
                new_ipm += usize::from(a.diagnostics.path == SolvePath::InteriorPoint);
                ipm_fell_back += usize::from(c.diagnostics.path != SolvePath::InteriorPoint);
                assert_same(&name, &inp, &a, &b);
                assert_same(&format!("{name}, interior point"), &inp, &c, &b);
            }
            println!(
                "{name}: {count} cold instances, {clarabel} needed Clarabel, {new_ipm} our \
                 interior point; alone, the interior point handed {ipm_fell_back} to Clarabel"
            );
            instances += count;
            handed_over += ipm_fell_back;
        }
    }
    // Our interior point is what runs when no active-set guess certifies: it must carry nearly
    // all of them. Measured on the bench's 1200 cold instances per horizon: none handed over at
    // N = 10, 20, 50 and 100 (once 1 at N = 10, 11 at N = 20 and 2 % at N = 100, before its
    // stalled dual residuals were accepted: the bound is on the total).
    println!("the interior point alone handed {handed_over} of {instances} to Clarabel");
    assert!(
        handed_over * 50 <= instances,
        "the interior point handed {handed_over} of {instances} to Clarabel"
    );
}

#[test]
fn drive_cycle_steps_match_clarabel_and_polish() {
    let seed = seed::test_seed("drive_cycle_steps_match_clarabel_and_polish", 22);
    let mut rng = Rng(seed);
    let cycle = DriveCycle::load("manhattan").expect("built-in cycle");
    let demand = DemandProfile::new(&Vehicle::default(), &cycle, 1);
    for n in [10, 20] {
        for (name, p) in presets(n) {
            let (mut new, mut old) = (Mpc::new(p.clone()).expect("preset"), old_path(&p));
            // a random start and r_s_hat, the state then moved by the commands (the MPC's model)
            let mut soc_b = rng.uniform(0.22, 0.88);
            let mut e_sc =
                p.limits.c_sc * (rng.uniform(0.55, 0.97) * p.limits.v_sc_max).powi(2) / 2000.0;
            let r_s_hat = rng.uniform(0.03, 0.09);
            let t0 = rng.uniform(0.0, demand.duration() - 200.0);
            let steps = if n == 10 { 600 } else { 200 };
            let mut clarabel = 0;
            for k in 0..steps {
                let t = t0 + k as f64 * p.ts;
                let inp = ControllerInput {
                    t,
                    p_demand_kw: demand.at(t),
                    soc_b,
                    v_sc: (2000.0 * e_sc / p.limits.c_sc).sqrt(),
                    r_s_hat,
                };
                let a = new.step(&inp).expect("valid input");
                let b = old.step(&inp).expect("valid input");
                clarabel += usize::from(a.diagnostics.path == SolvePath::Clarabel);
                assert_same(&name, &inp, &a, &b);
                soc_b -= p.ts * a.command.i_b_applied / (3600.0 * p.limits.q_b_ah);
                e_sc -= p.ts * inp.v_sc * a.command.i_sc / 1000.0;
            }
            println!("{name}: {steps} steps from t = {t0:.0} s, {clarabel} needed Clarabel");
        }
    }
}
