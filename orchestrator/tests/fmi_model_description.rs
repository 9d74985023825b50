//! modelDescription.xml: what is read, what is tolerated, what the standard forbids.

#[path = "fixtures/support.rs"]
mod support;

use orchestrator::fmi::model_description::{Causality, Initial, ValueType, Variability, parse};

/// A minimal FMI 2.0 CS description with `variables` and `structure` spliced in.
fn md(variables: &str, structure: &str) -> String {
    format!(
        "<?xml version=\"1.0\"?>\n<fmiModelDescription fmiVersion=\"2.0\" modelName=\"m\" guid=\"g\">\n<CoSimulation modelIdentifier=\"m\"/>\n<ModelVariables>\n{variables}\n</ModelVariables>\n<ModelStructure>{structure}</ModelStructure>\n</fmiModelDescription>\n"
    )
}

fn error(xml: &str) -> String {
    parse(xml).expect_err("must be rejected").to_string()
}

#[test]
fn fixture_description_is_read_completely() {
    let m = parse(&support::fixture_model_description(true)).unwrap();
    assert_eq!(m.model_name, "CosimFixture");
    assert_eq!(m.guid, support::GUID);
    assert_eq!(m.co_simulation.model_identifier, "cosim");
    assert!(m.co_simulation.can_handle_variable_communication_step_size);
    assert!(m.co_simulation.can_serialize_fmu_state);
    assert_eq!(m.variables.len(), 9);
    let u = m.variable("u").unwrap();
    assert_eq!(
        (u.causality, u.variability, u.value_type, u.value_reference),
        (
            Causality::Input,
            Variability::Continuous,
            ValueType::Real,
            0
        )
    );
    assert_eq!(u.declared_type.as_deref(), Some("Current"));
    assert_eq!(m.simple_type("Current").unwrap().unit.as_deref(), Some("A"));
    assert_eq!(m.variable("x").unwrap().initial, Some(Initial::Exact));
    assert_eq!(m.variable("y").unwrap().initial, Some(Initial::Calculated));
    assert_eq!(m.variable("gain").unwrap().start.as_deref(), Some("2"));
    assert_eq!(m.variable("steps").unwrap().value_type, ValueType::Integer);
    assert_eq!(m.unit_definitions.len(), 3);
    assert_eq!(m.unit_definitions[2].display_units[0].factor, 3600.0);
    assert_eq!(m.log_categories.len(), 2);
    let ex = m.default_experiment.as_ref().unwrap();
    assert_eq!(
        (ex.start_time, ex.stop_time, ex.step_size),
        (Some(0.0), Some(4.0), Some(0.1))
    );
    assert_eq!(m.model_structure.outputs.len(), 5);
    assert_eq!(
        m.model_structure.outputs[1].dependencies,
        Some(vec![1, 4, 7, 8])
    );
    assert_eq!(m.model_structure.outputs[2].dependencies, Some(vec![]));
    assert_eq!(m.model_structure.initial_unknowns.len(), 4);
}

#[test]
fn missing_co_simulation_element() {
    let xml = "<fmiModelDescription fmiVersion=\"2.0\" modelName=\"m\" guid=\"g\"><ModelExchange modelIdentifier=\"m\"/></fmiModelDescription>";
    assert!(error(xml).contains("no <CoSimulation> element"));
}

#[test]
fn duplicate_variable_names() {
    let v = "<ScalarVariable name=\"a\" valueReference=\"0\"><Real/></ScalarVariable>\n<ScalarVariable name=\"a\" valueReference=\"1\"><Real/></ScalarVariable>";
    assert_eq!(
        error(&md(v, "")),
        "modelDescription.xml line 6: duplicate variable name \"a\" (first defined on line 5); names must be unique (FMI 2.0 §2.2.7)"
    );
}

#[test]
fn illegal_causality_variability_combination() {
    let v = "<ScalarVariable name=\"p\" valueReference=\"0\" causality=\"parameter\" variability=\"continuous\"><Real start=\"1\"/></ScalarVariable>";
    assert_eq!(
        error(&md(v, "")),
        "modelDescription.xml line 5: variable \"p\": causality=\"parameter\" with variability=\"continuous\" is not an allowed combination (FMI 2.0 §2.2.7)"
    );
}

#[test]
fn illegal_initial() {
    let v = "<ScalarVariable name=\"p\" valueReference=\"0\" causality=\"parameter\" variability=\"fixed\" initial=\"calculated\"><Real/></ScalarVariable>";
    assert!(
        error(&md(v, ""))
            .contains("initial=\"calculated\" is not allowed with causality=\"parameter\"")
    );
    let v = "<ScalarVariable name=\"u\" valueReference=\"0\" causality=\"input\" initial=\"exact\"><Real start=\"0\"/></ScalarVariable>";
    assert!(
        error(&md(v, "")).contains("initial=\"exact\" is not allowed with causality=\"input\"")
    );
}

#[test]
fn input_without_start() {
    let v = "<ScalarVariable name=\"u\" valueReference=\"0\" causality=\"input\"><Real/></ScalarVariable>";
    assert_eq!(
        error(&md(v, "")),
        "modelDescription.xml line 5: variable \"u\" (causality=\"input\", initial=\"exact\") must have a start value (FMI 2.0 §2.2.7)"
    );
}

#[test]
fn calculated_with_start() {
    let v = "<ScalarVariable name=\"y\" valueReference=\"0\" causality=\"output\"><Real start=\"1\"/></ScalarVariable>";
    let e = error(&md(v, "<Outputs><Unknown index=\"1\"/></Outputs>"));
    assert!(e.contains("must not have a start value"), "{e}");
}

#[test]
fn non_real_continuous() {
    let v = "<ScalarVariable name=\"n\" valueReference=\"0\" variability=\"continuous\"><Integer/></ScalarVariable>";
    assert!(error(&md(v, "")).contains("only Real variables may be continuous"));
}

#[test]
fn model_structure_index_out_of_range() {
    let v = "<ScalarVariable name=\"y\" valueReference=\"0\" causality=\"output\"><Real/></ScalarVariable>";
    assert_eq!(
        error(&md(
            v,
            "<Outputs><Unknown index=\"1\"/><Unknown index=\"2\"/></Outputs>"
        )),
        "modelDescription.xml line 7: ModelStructure/Outputs: index 2 is out of range; indices are 1-based into the 1 ScalarVariables (FMI 2.0 §2.2.8)"
    );
    let e = error(&md(
        v,
        "<Outputs><Unknown index=\"1\" dependencies=\"0\"/></Outputs>",
    ));
    assert!(e.contains("dependencies 0 is out of range"), "{e}");
}

#[test]
fn outputs_must_be_listed() {
    let v = "<ScalarVariable name=\"y\" valueReference=\"0\" causality=\"output\"><Real/></ScalarVariable>";
    assert!(
        error(&md(v, "")).contains("output \"y\" (index 1) is missing from ModelStructure/Outputs")
    );
}

#[test]
fn unknown_elements_and_attributes_are_tolerated() {
    let v = "<ScalarVariable name=\"y\" valueReference=\"0\" causality=\"output\" vendor:x=\"1\" xmlns:vendor=\"urn:v\"><Real/><Annotations><Tool name=\"t\"><deep/></Tool></Annotations></ScalarVariable>";
    let xml = md(v, "<Outputs><Unknown index=\"1\"/></Outputs><SomethingNew/>")
        .replace("<ModelVariables>", "<VendorAnnotations><Tool name=\"z\"/></VendorAnnotations><FutureElement a=\"b\"/><ModelVariables>");
    let m = parse(&xml).unwrap();
    assert_eq!(m.variables[0].name, "y");
}

#[test]
fn bad_numbers_are_named() {
    let v = "<ScalarVariable name=\"y\" valueReference=\"x1\"><Real/></ScalarVariable>";
    assert_eq!(
        error(&md(v, "")),
        "modelDescription.xml line 5: <ScalarVariable> attribute valueReference=\"x1\" is not an unsigned 32-bit integer"
    );
}
