//! Prints what `cargo xtask` packages from the controller's variable table (a separate binary so
//! that no executable links the plant's and the controller's `fmi2*` exports together):
//! `hess-controller-describe model-description | fmi3-model-description | documentation`.

use std::process::ExitCode;

fn main() -> ExitCode {
    match std::env::args().nth(1).as_deref() {
        Some("model-description") => {
            print!(
                "{}",
                hess_controller::fmi::model_description::model_description_xml()
            );
            ExitCode::SUCCESS
        }
        Some("fmi3-model-description") => {
            print!(
                "{}",
                hess_controller::fmi::model_description::fmi3_model_description_xml()
            );
            ExitCode::SUCCESS
        }
        Some("documentation") => {
            print!(
                "{}",
                hess_controller::fmi::documentation::documentation_html()
            );
            ExitCode::SUCCESS
        }
        _ => {
            eprintln!(
                "usage: hess-controller-describe model-description | fmi3-model-description | documentation"
            );
            ExitCode::FAILURE
        }
    }
}
