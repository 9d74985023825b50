//! The committed `modelDescription/modelDescription.xml` is exactly what the variable table
//! generates (no drift), and the table itself is consistent.

use std::collections::HashSet;

use hess_plant::fmi::model_description::model_description_xml;
use hess_plant::fmi::variables::{Access, VARIABLES, guid};

#[test]
fn committed_model_description_matches_the_variable_table() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../modelDescription/modelDescription.xml"
    );
    let committed = std::fs::read_to_string(path).expect("modelDescription.xml");
    assert!(
        committed == model_description_xml(),
        "modelDescription.xml is stale: run `cargo xtask model-description`"
    );
    assert!(committed.contains(guid()));
}

#[test]
fn names_and_value_references_are_unique_and_every_output_is_listed_once() {
    let names: HashSet<_> = VARIABLES.iter().map(|v| v.name).collect();
    assert_eq!(names.len(), VARIABLES.len());
    let vrs: HashSet<_> = VARIABLES.iter().map(|v| v.vr).collect();
    assert_eq!(vrs.len(), VARIABLES.len());
    let outputs = VARIABLES
        .iter()
        .filter(|v| matches!(v.access, Access::RealOutput { .. }))
        .count();
    let xml = model_description_xml();
    let outputs_section = xml
        .split("<Outputs>")
        .nth(1)
        .and_then(|s| s.split("</Outputs>").next())
        .unwrap();
    assert_eq!(outputs_section.matches("<Unknown").count(), outputs);
}
