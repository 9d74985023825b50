//! Hostile FMI 3.0 files and call sequences, as `fmi_hostile.rs` / `fmi_errors.rs` for FMI 2.0:
//! every broken description, archive or binary is refused with an error naming the file and
//! the rule; every call the instance's state makes illegal is refused before it reaches the
//! FMU; a randomized call sequence (fixed, printed seed) never panics.

#[path = "fixtures/support.rs"]
mod support;

#[path = "fixtures/fmi3_fixture.rs"]
mod fmi3_fixture;

use std::path::Path;

use fmi3_fixture::{Variant, build, model_description};
use orchestrator::fmi::model_description::{FmiVersion, ValueType, parse};
use orchestrator::fmi::{Fmu, InstanceError};

fn assert_contains(text: &str, expected: &str) {
    assert!(text.contains(expected), "expected {expected:?} in:\n{text}");
}

fn parse_error(xml: &str) -> String {
    let e = parse(xml)
        .expect_err("the description must be refused")
        .to_string();
    assert!(e.starts_with("modelDescription.xml"), "{e}");
    e
}

/// The fixture's description with `from` replaced by `to` (which must occur).
fn edited(from: &str, to: &str) -> String {
    let xml = model_description();
    assert!(xml.contains(from), "{from:?} not in cosim3.xml");
    xml.replacen(from, to, 1)
}

#[test]
fn the_fixture_description_reads_as_fmi3() {
    let md = parse(&model_description()).unwrap();
    assert_eq!(md.fmi, FmiVersion::Fmi3);
    assert_eq!(md.guid, fmi3_fixture::TOKEN);
    assert_eq!(md.variables.len(), 11);
    let arr = md.variable("arr").unwrap();
    assert_eq!(arr.dimensions, vec![1]);
    assert_eq!(md.variable("total").unwrap().value_type, ValueType::Int64);
    assert_eq!(
        md.variable("label").unwrap().start.as_deref(),
        Some("fixture")
    );
    // ModelStructure/Output valueReference="10" is resolved to the 1-based index of "arr".
    assert_eq!(md.model_structure.outputs.last().unwrap().index, 11);
    assert!(md.co_simulation.can_get_and_set_fmu_state);
}

fn check_cases(cases: &[(String, &str)]) {
    for (xml, expected) in cases {
        let e = parse_error(xml);
        assert_contains(&e, expected);
    }
    println!("{} broken FMI 3.0 descriptions refused", cases.len());
}

#[test]
fn broken_fmi3_descriptions_are_refused_naming_the_rule() {
    let cases: Vec<(String, &str)> = vec![
        (
            edited("fmiVersion=\"3.0\"", "fmiVersion=\"3.1\""),
            "fmiVersion=\"3.1\" is FMI 3.0; this importer supports FMI 2.0 and FMI 3.0",
        ),
        (
            edited("fmiVersion=\"3.0\"", "fmiVersion=\"3.0-beta.2\""),
            "is FMI 3.0; this importer supports",
        ),
        (
            edited("fmiVersion=\"3.0\"", "fmiVersion=\"\""),
            "this importer supports FMI 2.0 and FMI 3.0",
        ),
        (
            edited("instantiationToken=", "guid="),
            "<fmiModelDescription> lacks the required attribute instantiationToken",
        ),
        (
            edited("valueReference=\"4\"", "valueReference=\"3\""),
            "duplicate value reference 3",
        ),
        (
            edited("<Dimension start=\"1\"/>", "<Dimension start=\"3\"/>"),
            "variable \"arr\" is an array of shape [3]",
        ),
        (
            edited(
                "<Dimension start=\"1\"/>",
                "<Dimension start=\"1\"/><Dimension start=\"2\"/>",
            ),
            "array of shape [1, 2]",
        ),
        (
            edited("<Dimension start=\"1\"/>", "<Dimension start=\"0\"/>"),
            "array of shape [0]",
        ),
        (
            edited(
                "<Dimension start=\"1\"/>",
                "<Dimension valueReference=\"6\"/>",
            ),
            "sized by a structural parameter",
        ),
        (
            edited("causality=\"independent\"", "causality=\"local\""),
            "must define exactly one (FMI 3.0 §2.4.7.4)",
        ),
        (
            edited(
                "name=\"x\" valueReference=\"4\" causality=\"output\"",
                "name=\"x\" valueReference=\"4\" causality=\"independent\"",
            ),
            "a second independent variable \"x\"",
        ),
        (
            edited(
                "modelIdentifier=\"cosim3\"",
                "modelIdentifier=\"../../tmp/x\"",
            ),
            "is not a C identifier (FMI 3.0 §2.4.1)",
        ),
        (
            edited(
                "<Output valueReference=\"10\"/>",
                "<Output valueReference=\"99\"/>",
            ),
            "ModelStructure/Output names value reference 99, which no variable has",
        ),
        (
            edited(
                "<Output valueReference=\"10\"/>",
                "<Output valueReference=\"10\"/><Output valueReference=\"2\"/>",
            ),
            "which is not an output (FMI 3.0 §2.4.8)",
        ),
        (
            edited("<Output valueReference=\"10\"/>", ""),
            "output \"arr\" (index 11) is missing from ModelStructure/Outputs (FMI 3.0 §2.4.8)",
        ),
        (
            edited("<Output valueReference=\"10\"/>", "<Output/>"),
            "<Output> lacks the required attribute valueReference",
        ),
    ];
    check_cases(&cases);
}

#[test]
fn broken_fmi3_variables_are_refused_naming_the_rule() {
    let cases: Vec<(String, &str)> = vec![
        (
            edited(
                "name=\"n\" valueReference=\"5\" causality=\"output\" variability=\"discrete\"",
                "name=\"n\" valueReference=\"5\" causality=\"output\" variability=\"continuous\"",
            ),
            "only floating-point variables may be continuous (FMI 3.0 §2.4.7)",
        ),
        (
            edited(
                "name=\"big\" valueReference=\"6\" causality=\"parameter\" variability=\"tunable\" start=\"1\"",
                "name=\"big\" valueReference=\"6\" causality=\"parameter\" variability=\"tunable\"",
            ),
            "variable \"big\" (causality=\"parameter\", initial=\"exact\") must have a start value",
        ),
        (
            edited(
                "causality=\"input\" start=\"0\"",
                "causality=\"input\" start=\"0\" initial=\"calculated\"",
            ),
            "initial=\"calculated\" is not allowed",
        ),
        (
            edited("causality=\"input\"", "causality=\"sideways\""),
            "causality=\"sideways\" is not one of parameter, structuralParameter",
        ),
        (
            edited(
                "<Start value=\"fixture\"/>",
                "<Start value=\"a\"/><Start value=\"b\"/>",
            ),
            "more than one <Start> value",
        ),
        (
            edited(
                "<Start value=\"fixture\"/>",
                "<Start value=\"fixture\"/><Alias name=\"l2\"/>",
            ),
            "FMI 3.0 aliases are not supported",
        ),
        (
            edited("declaredType=\"Voltage\"", "declaredType=\"Current\""),
            "declaredType=\"Current\", which TypeDefinitions does not define",
        ),
        (
            edited(
                "<Float64Type name=\"Voltage\" unit=\"V\"/>",
                "<Float64Type name=\"Voltage\" unit=\"kV\"/>",
            ),
            "which UnitDefinitions does not define (FMI 3.0 §2.4.3)",
        ),
        (
            edited("valueReference=\"7\"", "valueReference=\"-7\""),
            "is not an unsigned 32-bit integer",
        ),
        (
            edited(
                "<CoSimulation modelIdentifier=\"cosim3\"",
                "<ModelExchange modelIdentifier=\"cosim3\"",
            ),
            "no <CoSimulation> element",
        ),
    ];
    check_cases(&cases);
    // structuralParameter is FMI 3.0 only.
    let fmi2 = "<fmiModelDescription fmiVersion=\"2.0\" modelName=\"m\" guid=\"g\"><CoSimulation modelIdentifier=\"m\"/><ModelVariables><ScalarVariable name=\"p\" valueReference=\"0\" causality=\"structuralParameter\" variability=\"fixed\"><Integer start=\"1\"/></ScalarVariable></ModelVariables></fmiModelDescription>";
    assert_contains(
        &parse_error(fmi2),
        "causality=\"structuralParameter\" is not one of",
    );
}

/// A small deterministic generator (xorshift64*), so the run can be repeated from its seed.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

#[test]
fn mutated_fmi3_descriptions_never_panic() {
    const SEED: u64 = 0x0F31_3A11;
    println!("seed {SEED:#x}");
    let mut rng = Rng(SEED);
    let base = model_description().into_bytes();
    let pieces: [&[u8]; 8] = [
        b"<",
        b">",
        b"\"",
        b"<Dimension start=\"1\"/>",
        b"valueReference=\"3\"",
        b"</Float64>",
        b"&amp;",
        b"\xff",
    ];
    let (mut accepted, mut refused) = (0, 0);
    for _ in 0..2000 {
        let mut xml = base.clone();
        for _ in 0..1 + rng.below(4) {
            let at = rng.below(xml.len());
            match rng.below(3) {
                0 => {
                    let end = (at + 1 + rng.below(40)).min(xml.len());
                    xml.drain(at..end);
                }
                1 => {
                    let piece = pieces[rng.below(pieces.len())];
                    xml.splice(at..at, piece.iter().copied());
                }
                _ => {
                    let end = (at + 1 + rng.below(60)).min(xml.len());
                    let copy = xml[at..end].to_vec();
                    xml.splice(at..at, copy);
                }
            }
        }
        let text = String::from_utf8_lossy(&xml);
        match parse(&text) {
            Ok(_) => accepted += 1,
            Err(e) => {
                let e = e.to_string();
                assert!(e.starts_with("modelDescription.xml"), "{e}");
                refused += 1;
            }
        }
    }
    println!(
        "2000 mutations: {accepted} parsed, {refused} refused with an error naming modelDescription.xml"
    );
    assert!(refused > 1000);
}

fn open_error(path: &Path) -> String {
    Fmu::open(path)
        .expect_err("the FMU must be refused")
        .to_string()
}

#[test]
fn broken_fmi3_archives_and_binaries_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let no_binary = Variant {
        without_binary: true,
        ..Variant::default()
    };
    let e = open_error(&build(d, "nobinary", &no_binary));
    assert_contains(&e, "the FMU has no binary for this platform");
    assert_contains(&e, "binaries/x86_64-linux/cosim3.so is missing");
    // An FMI 3.0 binary in the FMI 2.0 folder is not looked for.
    let fmi2_folder = Variant {
        platform_folder: Some("linux64".into()),
        ..Variant::default()
    };
    assert_contains(
        &open_error(&build(d, "linux64", &fmi2_folder)),
        "binaries/x86_64-linux/cosim3.so is missing",
    );
    let no_step = Variant {
        defines: vec!["OMIT_DO_STEP".into()],
        ..Variant::default()
    };
    assert_contains(
        &open_error(&build(d, "nostep", &no_step)),
        "does not export the FMI 3.0 function fmi3DoStep",
    );
    let e = parse_error(&edited("fmiVersion=\"3.0\"", "fmiVersion=\"2.0\""));
    assert_contains(&e, "lacks the required attribute guid");
    // A token the binary does not know: instantiation fails with the FMU's own message.
    let other = Variant {
        binary_token: Some("{another}".into()),
        ..Variant::default()
    };
    let fmu = Fmu::open(build(d, "token", &other)).unwrap();
    let e = fmu.instantiate("x").unwrap_err().to_string();
    assert_contains(
        &e,
        "fmi3InstantiateCoSimulation returned NULL for instance \"x\" (instantiationToken {fmi3-fixture-5c1d}",
    );
    assert_contains(&e, "instantiationToken does not match the binary");
}

fn fixture() -> (tempfile::TempDir, Fmu) {
    let dir = tempfile::tempdir().unwrap();
    let fmu = Fmu::open(build(dir.path(), "cosim3", &Variant::default())).unwrap();
    (dir, fmu)
}

fn illegal(result: Result<impl std::fmt::Debug, InstanceError>, function: &str) {
    match result {
        Err(e @ InstanceError::IllegalCall { .. }) => assert_contains(&e.to_string(), function),
        other => panic!("expected {function} to be refused as illegal, got {other:?}"),
    }
}

#[test]
fn calls_the_state_forbids_are_refused_before_the_fmu_sees_them() {
    let (_dir, fmu) = fixture();
    let mut inst = fmu.instantiate("cosim3").unwrap();
    let y = inst.value_reference("y", ValueType::Real).unwrap();
    let mut out = [0.0];
    illegal(inst.get_real(&[y], &mut out), "GetFloat64");
    illegal(inst.do_step(0.0, 0.1), "DoStep");
    illegal(inst.exit_initialization_mode(), "ExitInitializationMode");
    illegal(inst.terminate(), "Terminate");
    inst.set_real_by_name(&["gain"], &[3.0]).unwrap();
    inst.set_string_by_name(&["label"], &["hostile"]).unwrap();
    inst.set_int64_by_name(&["big"], &[-5_000_000_000]).unwrap();
    inst.setup_experiment(None, 0.0, Some(1.0)).unwrap();
    inst.enter_initialization_mode().unwrap();
    illegal(inst.enter_initialization_mode(), "EnterInitializationMode");
    illegal(inst.setup_experiment(None, 0.0, None), "setup_experiment");
    illegal(inst.do_step(0.0, 0.1), "DoStep");
    inst.set_real_by_name(&["u"], &[2.0]).unwrap();
    inst.exit_initialization_mode().unwrap();
    inst.do_step(0.0, 0.5).unwrap();
    assert_eq!(
        inst.get_real_by_name(&["y", "x", "arr"]).unwrap(),
        vec![7.0, 1.0, 14.0]
    );
    assert_eq!(
        inst.get_int64_by_name(&["total"]).unwrap(),
        vec![-5_000_000_000]
    );
    assert_eq!(
        inst.get_string_by_name(&["label"]).unwrap(),
        vec!["hostile".to_owned()]
    );
    assert_eq!(inst.get_boolean_by_name(&["pos"]).unwrap(), vec![true]);
    // FMI 2.0-only calls, wrong types and lengths.
    for e in [
        inst.get_real_status(orchestrator::fmi::StatusKind::LastSuccessfulTime)
            .map(|_| ())
            .unwrap_err(),
        inst.cancel_step().map(|_| ()).unwrap_err(),
        inst.get_integer_by_name(&["total"])
            .map(|_| ())
            .unwrap_err(),
        inst.get_real(&[y, y], &mut out).map(|_| ()).unwrap_err(),
        inst.set_string_by_name(&["label"], &["a\0b"])
            .map(|_| ())
            .unwrap_err(),
    ] {
        println!("refused: {e}");
    }
    assert_contains(
        &inst.cancel_step().unwrap_err().to_string(),
        "fmi2CancelStep does not exist in FMI 3.0",
    );
    assert_contains(
        &inst
            .get_integer_by_name(&["total"])
            .unwrap_err()
            .to_string(),
        "is Int64, not Integer",
    );
    inst.terminate().unwrap();
    illegal(inst.do_step(0.5, 0.5), "DoStep");
    illegal(inst.set_real_by_name(&["u"], &[1.0]), "SetFloat64");
    illegal(inst.terminate(), "Terminate");
    assert_eq!(inst.get_real_by_name(&["x"]).unwrap(), vec![1.0]);
    inst.reset().unwrap();
    inst.enter_initialization_mode().unwrap();
    inst.exit_initialization_mode().unwrap();
    assert_eq!(
        inst.get_real_by_name(&["x", "gain"]).unwrap(),
        vec![0.0, 2.0]
    );
}

#[test]
fn an_fmi3_error_leaves_only_getters_and_reset() {
    let dir = tempfile::tempdir().unwrap();
    let failing = Variant {
        defines: vec!["FAIL_AT=0.25".into()],
        ..Variant::default()
    };
    let fmu = Fmu::open(build(dir.path(), "fail", &failing)).unwrap();
    let mut inst = fmu.instantiate("cosim3").unwrap();
    inst.enter_initialization_mode().unwrap();
    inst.exit_initialization_mode().unwrap();
    inst.do_step(0.0, 0.25).unwrap();
    let e = inst.do_step(0.25, 0.25).unwrap_err().to_string();
    assert_contains(
        &e,
        "fmi3DoStep returned fmi3Error (FMU log: [fmi3Error logStatusError] failing on purpose (FAIL_AT))",
    );
    illegal(inst.do_step(0.25, 0.25), "DoStep");
    illegal(inst.terminate(), "Terminate");
    assert_eq!(inst.get_int64_by_name(&["total"]).unwrap(), vec![1]);
    inst.reset().unwrap();
    // `hess simulate` keeps what was recorded and names the time.
    let result = orchestrator::fmi::simulate::simulate(&fmu, &Default::default()).unwrap();
    let error = result.error.expect("the run fails at t = 0.3").to_string();
    assert_contains(
        &error,
        "the simulation stopped at t = 0.30000000000000004: fmi3DoStep returned fmi3Error",
    );
    assert_eq!(result.samples.len(), 4);
}

#[test]
fn fmi3_fmu_state_round_trip() {
    let (_dir, fmu) = fixture();
    let mut inst = fmu.instantiate("cosim3").unwrap();
    inst.enter_initialization_mode().unwrap();
    inst.set_real_by_name(&["u"], &[1.0]).unwrap();
    inst.exit_initialization_mode().unwrap();
    inst.do_step(0.0, 1.0).unwrap();
    let state = inst.get_fmu_state().unwrap();
    let bytes = inst.serialize_fmu_state(&state).unwrap();
    inst.do_step(1.0, 1.0).unwrap();
    assert_eq!(inst.get_real_by_name(&["x"]).unwrap(), vec![2.0]);
    inst.set_fmu_state(&state).unwrap();
    assert_eq!(inst.get_real_by_name(&["x"]).unwrap(), vec![1.0]);
    let copy = inst.deserialize_fmu_state(&bytes).unwrap();
    inst.free_fmu_state(state).unwrap();
    inst.do_step(1.0, 1.0).unwrap();
    inst.set_fmu_state(&copy).unwrap();
    assert_eq!(inst.get_real_by_name(&["x"]).unwrap(), vec![1.0]);
    // `copy` is left for Drop to free.
}

#[test]
fn random_fmi3_call_sequences_never_panic() {
    const SEED: u64 = 0x005E_EDF3;
    println!("seed {SEED:#x}");
    let (_dir, fmu) = fixture();
    let mut rng = Rng(SEED);
    let (mut ok, mut refused) = (0usize, 0usize);
    for _ in 0..200 {
        let mut inst = fmu.instantiate("cosim3").unwrap();
        let mut t = 0.0;
        for _ in 0..rng.below(30) {
            let vr = rng.below(12) as u32;
            let mut f = [0.0];
            let mut i = [0i64];
            let result = match rng.below(12) {
                0 => inst.enter_initialization_mode().map(|_| ()),
                1 => inst.exit_initialization_mode().map(|_| ()),
                2 => inst.do_step(t, 0.1).map(|_| t += 0.1),
                3 => inst.terminate().map(|_| ()),
                4 => inst.reset().map(|_| ()),
                5 => inst.get_real(&[vr], &mut f).map(|_| ()),
                6 => inst.set_real(&[vr], &[1.5]).map(|_| ()),
                7 => inst.get_int64(&[vr], &mut i).map(|_| ()),
                8 => inst.get_string(&[vr]).map(|_| ()),
                9 => inst.set_boolean(&[vr], &[true]).map(|_| ()),
                10 => inst.get_fmu_state().map(|_| ()),
                _ => inst.setup_experiment(Some(1e-6), 0.0, None).map(|_| ()),
            };
            match result {
                Ok(()) => ok += 1,
                Err(e) => {
                    assert!(!e.to_string().is_empty());
                    refused += 1;
                }
            }
        }
        // Dropped in whatever state the sequence left it.
    }
    println!("200 random sequences: {ok} calls succeeded, {refused} refused with an error");
    assert!(ok > 0 && refused > 0);
}
