//! Optimality of the Clarabel MPC against an independent solve of the original nonlinear problem
//! (tools/mpc_nlp_check.py: CasADi + IPOPT in the natural variables i_b, I_ex, i_SC,k, v_k with
//! the bilinear SC power). Needs `HESS_PYTHON` (set by tools/test.sh) with casadi installed.

use std::collections::BTreeMap;
#[path = "../../tests/src/seed.rs"]
mod seed;

use std::path::PathBuf;
use std::process::Command as Process;

use orchestrator::control::{ControllerInput, HessLimits, Mpc, MpcParams, Plan, Polish};
use serde_json::{Value, json};

use seed::Rng;

fn python() -> PathBuf {
    match std::env::var_os("HESS_PYTHON") {
        Some(p) => PathBuf::from(p),
        None => panic!(
            "HESS_PYTHON is not set: run tools/setup.sh and export HESS_PYTHON=$PWD/.venv/bin/python \
             (tools/test.sh does both); this test never skips"
        ),
    }
}

fn script() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tools/mpc_nlp_check.py")
}

/// IPOPT's tolerance for the second look at a case that disagrees at the default 1e-10.
///
/// Why a second look (seed sweep, HESS_TEST_SEED = 7, 12, 14): on states outside the bands the
/// optimum can carry a slack of several hundred kW, so J ≈ 1e7 is almost all ρ·s, and the cost is
/// nearly flat along the remaining freedom (SC power moved between steps whose mismatches have the
/// same sign costs nothing in ρ·Σ|m_k|, only R_SC i² + λ1 (v − v_ref)², ≈ 0.1 W/A²; I_ex and i_b
/// similarly). IPOPT at tol 1e-10 (on J/1000) then stops up to 1e-3 A from the optimum, slightly
/// infeasible (its J *below* ours by 4e-3 at seed 7, which no feasible point can be). Re-solved
/// at 1e-13 it moves onto our certified point: seed 7 MPC+ 0.05 Hz i_SC 1.0e-3 → 2.6e-6 A,
/// seed 12 fixed I_ex i_SC 1.4e-4 → 7.5e-6 A, seed 14 MPC+ 0.05 Hz i_b 4.8e-4 → 4e-9 A. 1e-13
/// for all cases would cost ≈ 3× the IPOPT time, so only disagreeing cases get it.
const IPOPT_TIGHT_TOL: f64 = 1e-13;

/// Run the NLP check on `cases` (JSON objects with `params` and `input`), return its results.
fn run_nlp(cases: &[Value]) -> Vec<Value> {
    let dir = tempfile::tempdir().expect("temp dir");
    let cases_path = dir.path().join("cases.json");
    let out_path = dir.path().join("out.json");
    std::fs::write(&cases_path, json!({ "cases": cases }).to_string()).expect("write cases");
    let py = python();
    let out = Process::new(&py)
        .arg(script())
        .arg(&cases_path)
        .arg(&out_path)
        .output()
        .unwrap_or_else(|e| panic!("cannot run {}: {e} (run tools/setup.sh)", py.display()));
    assert!(
        out.status.success(),
        "mpc_nlp_check.py failed ({}): {}\n(if casadi is missing: run tools/setup.sh)",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&out_path).expect("read results");
    let v: Value = serde_json::from_str(&text).expect("results JSON");
    v["results"].as_array().expect("results array").clone()
}

/// Random states and demands, mostly inside what the HESS can serve over the horizon.
fn cases(rng: &mut Rng, count: usize) -> Vec<ControllerInput> {
    (0..count)
        .map(|i| {
            // a few cases near the SoC bounds and at large demand, the rest uniform
            let soc_b = match i % 10 {
                0 => rng.uniform(0.2001, 0.21),
                1 => rng.uniform(0.89, 0.8999),
                _ => rng.uniform(0.22, 0.88),
            };
            ControllerInput {
                t: rng.uniform(0.0, 2000.0),
                p_demand_kw: rng.uniform(-90.0, 130.0),
                soc_b,
                v_sc: rng.uniform(330.0, 612.0),
                r_s_hat: rng.uniform(0.02, 0.1),
            }
        })
        .collect()
}

/// States outside the bands, which the relaxed bands admit (FORMULATION.md, "Always feasible"):
/// SoC_b below 0.2 or above 0.9, v_SC below 0.5 or above 0.99 of v_max, one or both out. With
/// SoC_b out and i_b = 0 optimal, all N SoC_b rows are active on the one battery variable (MPC−):
/// a degenerate active set.
fn out_of_band_cases(rng: &mut Rng, l: &HessLimits, count: usize) -> Vec<ControllerInput> {
    (0..count)
        .map(|i| {
            let soc_low = rng.uniform(0.1, l.soc_b_min);
            let soc_high = rng.uniform(l.soc_b_max, 0.97);
            let soc_in = rng.uniform(0.22, 0.88);
            let v_low = rng.uniform(0.3, l.soc_sc_min) * l.v_sc_max;
            let v_high = rng.uniform(0.99, 1.0) * l.v_sc_max;
            let v_in = rng.uniform(330.0, 612.0);
            // cycle through: SoC_b low / high with v_SC inside, v_SC low / high with SoC_b
            // inside, then the four combinations of both outside
            let (soc_b, v_sc) = match i % 8 {
                0 => (soc_low, v_in),
                1 => (soc_high, v_in),
                2 => (soc_in, v_low),
                3 => (soc_in, v_high),
                4 => (soc_low, v_low),
                5 => (soc_low, v_high),
                6 => (soc_high, v_low),
                _ => (soc_high, v_high),
            };
            ControllerInput {
                t: rng.uniform(0.0, 2000.0),
                p_demand_kw: rng.uniform(-90.0, 130.0),
                soc_b,
                v_sc,
                r_s_hat: rng.uniform(0.02, 0.1),
            }
        })
        .collect()
}

/// Objective agreement required (relative).
const OBJECTIVE_REL_TOL: f64 = 1e-6;
/// Applied-current agreement required (A), as the issue asks. The interior-point solution alone
/// stops ~1e-4..1e-3 A from the optimum (the cost is flat in i_b: 1e-4 A ≈ 1e-11 relative); the
/// polish (KKT solve on Clarabel's active set, active_set.rs) is what makes this hold.
const CURRENT_TOL_A: f64 = 1e-4;

/// Which states to draw.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum States {
    /// Inside the bands, a few near the SoC_b bounds ([`cases`]).
    InBand,
    /// Outside the bands ([`out_of_band_cases`]).
    OutOfBand,
}

/// Relative objective difference and |Δ i_b applied|, |Δ i_SC| (A) against one IPOPT result.
fn differences(plan: &Plan, i_b_applied: f64, i_sc: f64, r: &Value) -> (f64, f64, f64) {
    let obj = r["objective"].as_f64().expect("objective");
    (
        (plan.objective - obj).abs() / obj.abs().max(1.0),
        (i_b_applied - r["i_b_applied"].as_f64().expect("i_b")).abs(),
        (i_sc - r["i_sc0"].as_f64().expect("i_sc0")).abs(),
    )
}

/// What is over tolerance against one IPOPT result, if anything.
fn disagreement(plan: &Plan, i_b_applied: f64, i_sc: f64, r: &Value) -> Option<String> {
    let (rel, d_ib, d_isc) = differences(plan, i_b_applied, i_sc, r);
    (rel > OBJECTIVE_REL_TOL || d_ib > CURRENT_TOL_A || d_isc > CURRENT_TOL_A).then(|| {
        format!(
            "J {} vs {} (rel {rel:.2e}), Δi_b {d_ib:.2e} A, Δi_SC {d_isc:.2e} A (IPOPT {})",
            plan.objective, r["objective"], r["status"]
        )
    })
}

fn compare(name: &str, params: MpcParams, seed: u64, states: States) {
    let seed = seed::test_seed(&format!("mpc_optimality {name} {states:?}"), seed);
    let mut mpc = Mpc::new(params.clone()).expect("controller");
    let mut rng = Rng(seed);
    let inputs = match states {
        States::InBand => cases(&mut rng, 240),
        States::OutOfBand => out_of_band_cases(&mut rng, &params.limits, 160),
    };
    let mut ours: Vec<(ControllerInput, Plan, f64, f64)> = Vec::new();
    let (mut certified, mut degenerate) = (0, 0);
    let mut rejected: BTreeMap<String, usize> = BTreeMap::new();
    for inp in &inputs {
        // cold: every case is a Clarabel solve + polish (the warm path has its own test)
        mpc.reset();
        let (dec, plan) = mpc.solve(inp).expect("valid input");
        match dec.diagnostics.polish {
            Polish::Certified { dependent_rows, .. } => {
                certified += 1;
                degenerate += usize::from(dependent_rows > 0);
            }
            Polish::Rejected { reason } => {
                println!("{name}: polish rejected ({reason:?}) for {inp:?}");
                *rejected.entry(format!("{reason:?}")).or_default() += 1;
            }
            Polish::NotRun => {}
        }
        let plan = plan.unwrap_or_else(|| {
            panic!(
                "{name}: no solution ({:?}) for {inp:?}",
                dec.diagnostics.status
            )
        });
        ours.push((*inp, plan, dec.command.i_b_applied, dec.command.i_sc));
    }
    let json_cases: Vec<Value> = ours
        .iter()
        .map(|(inp, ..)| json!({ "params": params, "input": inp }))
        .collect();
    let mut theirs = run_nlp(&json_cases);
    assert_eq!(theirs.len(), ours.len());
    // Cases that disagree at the default tolerance get a second, tighter IPOPT solve
    // (IPOPT_TIGHT_TOL); the comparison below uses it.
    let off: Vec<usize> = (0..ours.len())
        .filter(|&i| {
            let (_, plan, i_b_applied, i_sc) = &ours[i];
            disagreement(plan, *i_b_applied, *i_sc, &theirs[i]).is_some()
        })
        .collect();
    let tight_cases: Vec<Value> = off
        .iter()
        .map(|&i| {
            let mut c = json_cases[i].clone();
            c["ipopt_tol"] = json!(IPOPT_TIGHT_TOL);
            c
        })
        .collect();
    if !tight_cases.is_empty() {
        for (&i, r) in off.iter().zip(run_nlp(&tight_cases)) {
            theirs[i] = r;
        }
    }

    let (mut worst_rel, mut worst_ib, mut worst_isc, mut feasible) = (0.0f64, 0.0f64, 0.0f64, 0);
    let mut failures = Vec::new();
    for ((inp, plan, i_b_applied, i_sc), r) in ours.iter().zip(&theirs) {
        assert!(
            r["success"].as_bool() == Some(true),
            "{name}: IPOPT failed {r} on {inp:?}"
        );
        let (rel, d_ib, d_isc) = differences(plan, *i_b_applied, *i_sc, r);
        if plan.slack_kw < 1e-6 {
            feasible += 1;
        }
        worst_rel = worst_rel.max(rel);
        worst_ib = worst_ib.max(d_ib);
        worst_isc = worst_isc.max(d_isc);
        if let Some(what) = disagreement(plan, *i_b_applied, *i_sc, r) {
            failures.push(format!("{inp:?}: {what}, ipopt i_ex {}", r["i_ex"]));
        }
    }
    println!(
        "{name} ({states:?}, seed {seed}): {} cases ({feasible} feasible), worst objective rel \
         diff {worst_rel:.3e}, worst |Δ i_b applied| {worst_ib:.3e} A, worst |Δ i_SC| \
         {worst_isc:.3e} A, {} over tolerance ({} re-solved by IPOPT at tol {IPOPT_TIGHT_TOL:e}), \
         polish certified {certified} ({degenerate} with dependent active rows dropped), \
         rejected {rejected:?}",
        ours.len(),
        failures.len(),
        off.len()
    );
    // Outside the bands the HESS often cannot serve the demand (the battery may not move further
    // out), so only the in-band draw is required to be mostly feasible.
    if states == States::InBand {
        assert!(feasible >= 200, "{name}: only {feasible} feasible cases");
    }
    // The 1e-4 A agreement rests on the polish; an uncertified case would be Clarabel's own
    // answer, ~1e-4..1e-3 A off.
    assert_eq!(
        certified,
        ours.len(),
        "{name}: the polish certified only {certified} of {} cases",
        ours.len()
    );
    assert!(
        failures.is_empty(),
        "{name}: {} mismatches:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

#[test]
fn mpc_minus_matches_ipopt() {
    compare("MPC-", MpcParams::mpc_minus(), 1, States::InBand);
}

#[test]
fn mpc_plus_0p5hz_matches_ipopt() {
    compare(
        "MPC+ 0.5 Hz",
        MpcParams::mpc_plus_0p5hz(),
        2,
        States::InBand,
    );
}

#[test]
fn mpc_plus_0p05hz_matches_ipopt() {
    compare(
        "MPC+ 0.05 Hz",
        MpcParams::mpc_plus_0p05hz(),
        3,
        States::InBand,
    );
}

#[test]
fn mpc_plus_fixed_injection_matches_ipopt() {
    compare(
        "MPC+ fixed I_ex = 3 A",
        MpcParams::mpc_plus_0p5hz().with_fixed_injection(3.0),
        4,
        States::InBand,
    );
}

#[test]
fn mpc_minus_out_of_band_matches_ipopt() {
    compare("MPC-", MpcParams::mpc_minus(), 11, States::OutOfBand);
}

#[test]
fn mpc_plus_0p5hz_out_of_band_matches_ipopt() {
    compare(
        "MPC+ 0.5 Hz",
        MpcParams::mpc_plus_0p5hz(),
        12,
        States::OutOfBand,
    );
}

#[test]
fn mpc_plus_0p05hz_out_of_band_matches_ipopt() {
    compare(
        "MPC+ 0.05 Hz",
        MpcParams::mpc_plus_0p05hz(),
        13,
        States::OutOfBand,
    );
}

#[test]
fn mpc_plus_fixed_injection_out_of_band_matches_ipopt() {
    compare(
        "MPC+ fixed I_ex = 3 A",
        MpcParams::mpc_plus_0p5hz().with_fixed_injection(3.0),
        14,
        States::OutOfBand,
    );
}
