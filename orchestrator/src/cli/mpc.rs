//! `hess mpc solve`: one MPC decision from a JSON problem instance on stdin, printed as JSON.
//!
//! Input (stdin):
//! ```json
//! { "controller": { "preset": "mpc-plus-0.5hz", "overrides": { "lambda1": 10 } },
//!   "input": { "t": 0.0, "p_demand_kw": 40.0, "soc_b": 0.6, "v_sc": 550.0, "r_s_hat": 0.064 } }
//! ```
//! `controller` is either `{ "preset", "overrides"? }` (overrides are deep-merged into the preset;
//! an `injection` override containing `mode` replaces the preset's injection) or
//! `{ "params": <full MpcParams> }`. Output (stdout): `{ "command", "diagnostics", "plan",
//! "params" }`, `plan` being null when a fallback produced the command.

use std::io::Read;

use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::control::{ControllerInput, Decision, Mpc, MpcParams, Plan};

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(subcommand)]
    action: Action,
}

#[derive(clap::Subcommand, Debug)]
enum Action {
    /// Read one problem instance (JSON) on stdin, print the decision (JSON) on stdout.
    Solve,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Instance {
    /// Resolved by [`resolve_params`] (untagged specs give poor serde messages otherwise).
    controller: Value,
    input: ControllerInput,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, untagged)]
enum ControllerSpec {
    Params {
        params: MpcParams,
    },
    Preset {
        preset: String,
        #[serde(default)]
        overrides: Option<Value>,
    },
}

#[derive(Serialize)]
struct Output<'a> {
    #[serde(flatten)]
    decision: &'a Decision,
    plan: Option<&'a Plan>,
    params: &'a MpcParams,
}

/// Deep-merge `over` into `base`; an object with a `mode` key (a tagged enum) replaces instead.
fn merge(base: &mut Value, over: Value) {
    match (base, over) {
        (Value::Object(b), Value::Object(o)) => {
            for (k, v) in o {
                match b.get_mut(&k) {
                    Some(slot) if !(v.is_object() && v.get("mode").is_some()) => merge(slot, v),
                    _ => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (slot, v) => *slot = v,
    }
}

/// Resolve the controller specification to parameters.
pub fn resolve_params(spec: Value) -> Result<MpcParams, String> {
    let spec: ControllerSpec =
        serde_json::from_value(spec).map_err(|e| format!("controller: {e}"))?;
    match spec {
        ControllerSpec::Params { params } => Ok(params),
        ControllerSpec::Preset { preset, overrides } => {
            let base = MpcParams::preset(&preset).map_err(|e| e.to_string())?;
            let Some(over) = overrides else {
                return Ok(base);
            };
            let mut v = serde_json::to_value(&base).map_err(|e| e.to_string())?;
            merge(&mut v, over);
            serde_json::from_value(v).map_err(|e| format!("controller.overrides: {e}"))
        }
    }
}

/// Solve one instance given as JSON text; returns the output JSON text.
pub fn solve_json(text: &str) -> Result<String, String> {
    let inst: Instance = serde_json::from_str(text).map_err(|e| format!("input JSON: {e}"))?;
    let params = resolve_params(inst.controller)?;
    let mut mpc = Mpc::new(params).map_err(|e| e.to_string())?;
    let (decision, plan) = mpc.solve(&inst.input).map_err(|e| e.to_string())?;
    let out = Output {
        decision: &decision,
        plan: plan.as_ref(),
        params: mpc.params(),
    };
    serde_json::to_string_pretty(&out).map_err(|e| e.to_string())
}

/// Entry point of `hess mpc …`.
pub fn run(args: Args) -> Result<(), String> {
    match args.action {
        Action::Solve => {
            let mut text = String::new();
            std::io::stdin()
                .read_to_string(&mut text)
                .map_err(|e| format!("stdin: {e}"))?;
            println!("{}", solve_json(&text)?);
            Ok(())
        }
    }
}
