//! `documentation/index.html` of the FMU, from the variable table.

use super::variables::{Access, VARIABLES};

pub fn documentation_html() -> String {
    let mut rows = String::new();
    for v in VARIABLES.iter() {
        let (causality, kind, range) = match &v.access {
            Access::RealInput(_) => ("input", "Real", String::new()),
            Access::RealOutput(_) => ("output", "Real", String::new()),
            Access::IntegerOutput(_) => ("output", "Integer", String::new()),
            Access::RealParameter { min, max, .. } => (
                "parameter",
                "Real",
                if min.is_finite() {
                    format!("[{min:?}, {max:?}]")
                } else {
                    "finite".into()
                },
            ),
            Access::IntegerParameter { min, max, .. } => {
                ("parameter", "Integer", format!("[{min}, {max}]"))
            }
            Access::BooleanParameter(_) => ("parameter", "Boolean", String::new()),
            Access::EnumParameter(e) => (
                "parameter",
                "Integer (code)",
                e.items()
                    .iter()
                    .enumerate()
                    .map(|(i, (n, _))| format!("{} = {n}", i + 1))
                    .collect::<Vec<_>>()
                    .join(", "),
            ),
        };
        rows.push_str(&format!(
            "<tr><td><code>{}</code></td><td>{}</td><td>{causality}</td><td>{kind}</td><td>{}</td><td>{range}</td><td>{}</td></tr>\n",
            v.name, v.vr, v.unit, v.description
        ));
    }
    format!(
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>HessController</title></head><body>\n\
         <h1>HessController: SIC controller of a battery/supercapacitor HESS (FMI 2.0 Co-Simulation)</h1>\n\
         <p>The paper's controller: MPC+ (MPC with an injected current line) and MPC&minus; solved as conic\n\
         programs, the sequential estimator (or the multi-scale EKF baseline), the SIC supervisor that picks\n\
         the MPC from the estimator's step, and the terminal power-tracking layer (switchable). The code is\n\
         the orchestrator's (<code>orchestrator::runner::digital</code>), the same that <code>hess run\n\
         --timing fmu</code> runs.</p>\n\
         <p><b>Timing.</b> The controller samples at its own sample times (0.2 s for MPC+ 0.5 Hz, 1 s\n\
         otherwise; the grid t<sub>k</sub> = t<sub>0</sub> + n T<sub>s</sub> restarts where T<sub>s</sub>\n\
         changes). A fmi2DoStep that starts at a sample instant t<sub>k</sub> takes the inputs as the\n\
         measurements of t<sub>k</sub> and decides a command; the step that ends at t<sub>k+1</sub> makes it\n\
         the output, held until t<sub>k+2</sub>. So <b>the measurements of sample k decide the command over\n\
         [t<sub>k+1</sub>, t<sub>k+2</sub>)</b>: a one-sample delay, as for a digital controller that needs\n\
         the sample time to compute. Every communication step that divides the sample times gives the same\n\
         result; a step that would cross a sample instant is refused with fmi2Error. Every output (command,\n\
         estimates, diagnostics) refers to the same decision. With the demand from a built-in drive cycle\n\
         (the default, <code>demand_source = manhattan</code>), the cycle is sampled at t<sub>k</sub>.</p>\n\
         <p><b>Invalid inputs.</b> Until the inputs are valid (finite, SoC in (0, 1], voltages &gt; 0; a\n\
         master may start every connector at 0) the controller commands zero current, reports\n\
         <code>inputs_valid = 0</code> and logs why (fmi2Warning the first time, logEvents after); the\n\
         estimator is not updated.</p>\n\
         <p><b>Parameters.</b> <code>arm</code>, <code>demand_source</code>, <code>power_tracking</code> and\n\
         every numeric or Boolean key of the <code>hess run</code> configuration's controller, estimator\n\
         and vehicle sections (defaults: the paper preset's SIC arm as <code>hess reproduce</code> scores it,\n\
         its estimator as tuned (<code>[sequential_tuned]</code>), except\n\
         <code>estimator.model.current_held_before = true</code>: the inputs at t<sub>k</sub> were produced by the\n\
         current of the interval that ends there, and the estimators propagate with it). Each has a declared range that fmi2SetReal /\n\
         fmi2SetInteger enforce (fmi2Error naming the key); the whole configuration is checked again at\n\
         fmi2ExitInitializationMode (cross-key rules, e.g. i_ex_min &le; i_ex_max).</p>\n\
         <table border=\"1\" cellspacing=\"0\" cellpadding=\"3\">\n\
         <tr><th>name</th><th>value reference</th><th>causality</th><th>type</th><th>unit</th><th>range</th><th>description</th></tr>\n\
         {rows}</table>\n</body></html>\n"
    )
}
