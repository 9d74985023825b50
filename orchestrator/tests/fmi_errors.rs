//! Bad FMUs: each is refused with a message that says what is wrong.

#[path = "fixtures/support.rs"]
mod support;

use std::process::Command;

use orchestrator::fmi::Fmu;
use orchestrator::fmi::archive::extract_with_limit;
use support::*;

fn open_error(path: &std::path::Path) -> String {
    Fmu::open(path)
        .expect_err("the FMU must be refused")
        .to_string()
}

fn assert_contains(text: &str, expected: &str) {
    assert!(text.contains(expected), "expected {expected:?} in:\n{text}");
}

#[test]
fn not_a_zip() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("text.fmu");
    std::fs::write(&path, "this is not a zip archive").unwrap();
    assert_contains(&open_error(&path), "is not an FMU: not a valid zip archive");
}

#[test]
fn zip_without_model_description() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("empty.fmu");
    write_zip(&path, &[("binaries/linux64/x.so".into(), b"x".to_vec())]);
    assert_contains(
        &open_error(&path),
        "is not an FMU: the archive has no modelDescription.xml at its root",
    );
}

fn fmu_with_description(dir: &std::path::Path, xml: &str) -> std::path::PathBuf {
    let path = dir.join("md.fmu");
    write_zip(
        &path,
        &[("modelDescription.xml".into(), xml.as_bytes().to_vec())],
    );
    path
}

#[test]
fn malformed_xml() {
    let dir = tempfile::tempdir().unwrap();
    let xml = "<?xml version=\"1.0\"?>\n<fmiModelDescription fmiVersion=\"2.0\" modelName=\"m\" guid=\"g\">\n  <CoSimulation modelIdentifier=\"m\">\n</fmiModelDescription>\n";
    let error = open_error(&fmu_with_description(dir.path(), xml));
    assert_contains(
        &error,
        "modelDescription.xml is not well-formed XML (line 4)",
    );
}

#[test]
fn fmi_1_0_description() {
    let dir = tempfile::tempdir().unwrap();
    let xml = "<?xml version=\"1.0\"?>\n<fmiModelDescription fmiVersion=\"1.0\" modelName=\"m\" modelIdentifier=\"m\" guid=\"g\"/>";
    assert_contains(
        &open_error(&fmu_with_description(dir.path(), xml)),
        "modelDescription.xml line 2: fmiVersion=\"1.0\" is FMI 1.0; this importer supports FMI 2.0 and FMI 3.0",
    );
}

#[test]
fn fmi_3_0_description() {
    let dir = tempfile::tempdir().unwrap();
    // FMI 3.0 is read (tests/fmi3_*.rs); this one lacks the independent variable it must have.
    let xml = "<fmiModelDescription fmiVersion=\"3.0\" modelName=\"m\" instantiationToken=\"g\"><CoSimulation modelIdentifier=\"m\"/></fmiModelDescription>";
    assert_contains(
        &open_error(&fmu_with_description(dir.path(), xml)),
        "an FMI 3.0 model description must define exactly one (FMI 3.0 §2.4.7.4)",
    );
    let xml = "<fmiModelDescription fmiVersion=\"4.0\" modelName=\"m\" instantiationToken=\"g\"/>";
    assert_contains(
        &open_error(&fmu_with_description(dir.path(), xml)),
        "fmiVersion=\"4.0\" is FMI 4.0; this importer supports FMI 2.0 and FMI 3.0",
    );
}

#[test]
fn missing_binary() {
    let dir = tempfile::tempdir().unwrap();
    let variant = Variant {
        without_binary: true,
        ..Variant::default()
    };
    let fmu = build_fixture_fmu(dir.path(), "nobinary", &variant);
    let error = open_error(&fmu);
    assert_contains(&error, "the FMU has no binary for this platform");
    assert_contains(&error, "binaries/linux64/cosim.so is missing");
}

#[test]
fn missing_symbol() {
    let dir = tempfile::tempdir().unwrap();
    let variant = Variant {
        defines: vec!["OMIT_CANCEL_STEP".into()],
        ..Variant::default()
    };
    let fmu = build_fixture_fmu(dir.path(), "nocancel", &variant);
    assert_contains(
        &open_error(&fmu),
        "does not export the FMI 2.0 function fmi2CancelStep",
    );
}

#[test]
fn guid_mismatch_is_reported_with_the_fmu_log() {
    let dir = tempfile::tempdir().unwrap();
    let variant = Variant {
        binary_guid: "{00000000-0000-0000-0000-000000000000}".into(),
        ..Variant::default()
    };
    let fmu = Fmu::open(build_fixture_fmu(dir.path(), "guid", &variant)).unwrap();
    let error = fmu.instantiate("guid").unwrap_err().to_string();
    assert_contains(
        &error,
        "fmi2Instantiate returned NULL for instance \"guid\"",
    );
    // The FMU's printf-style message went through the C logger bridge (vsnprintf: %s, %d, %%).
    assert_contains(
        &error,
        "GUID mismatch: expected {00000000-0000-0000-0000-000000000000}, got {8c4e810f-3df3-4a00-8276-176fa3c9f000} (value 100%)",
    );
}

#[test]
fn zip_entry_escaping_the_folder() {
    let dir = tempfile::tempdir().unwrap();
    for (index, name) in ["../evil.txt", "/tmp/evil.txt", "resources/../../evil.txt"]
        .into_iter()
        .enumerate()
    {
        let path = dir.path().join(format!("escape{index}.fmu"));
        write_zip(
            &path,
            &[
                (
                    "modelDescription.xml".into(),
                    fixture_model_description(true).into_bytes(),
                ),
                (name.into(), b"owned".to_vec()),
            ],
        );
        assert_contains(&open_error(&path), "escapes the extraction folder");
    }
    assert!(!dir.path().parent().unwrap().join("evil.txt").exists());
}

#[test]
fn zip_symlink_entry() {
    use std::io::Write;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("link.fmu");
    let mut zip = zip::ZipWriter::new(std::fs::File::create(&path).unwrap());
    let options = zip::write::SimpleFileOptions::default();
    zip.start_file("modelDescription.xml", options).unwrap();
    zip.write_all(fixture_model_description(true).as_bytes())
        .unwrap();
    zip.add_symlink("resources/passwd", "/etc/passwd", options)
        .unwrap();
    zip.finish().unwrap();
    assert_contains(
        &open_error(&path),
        "is a symbolic link; FMUs must not contain links",
    );
}

#[test]
fn extraction_size_is_capped() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("big.fmu");
    write_zip(
        &path,
        &[
            (
                "modelDescription.xml".into(),
                fixture_model_description(true).into_bytes(),
            ),
            ("resources/zeros.bin".into(), vec![0u8; 1 << 20]),
        ],
    );
    let error = extract_with_limit(&path, 64 * 1024)
        .unwrap_err()
        .to_string();
    assert_contains(&error, "FMU would extract to more than 65536 bytes");
    assert!(extract_with_limit(&path, 4 << 20).is_ok());
}

#[test]
fn failing_do_step_stops_the_run_and_keeps_the_partial_table() {
    let dir = tempfile::tempdir().unwrap();
    let variant = Variant {
        defines: vec!["FAIL_AT=2.5".into()],
        ..Variant::default()
    };
    let fmu = build_fixture_fmu(dir.path(), "failing", &variant);
    let out = dir.path().join("out.csv");
    let run = Command::new(hess())
        .args(["simulate"])
        .arg(&fmu)
        .arg("--output")
        .arg(&out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "stderr: {stderr}");
    assert_contains(
        &stderr,
        "the simulation stopped at t = 2.5: fmi2DoStep returned fmi2Error",
    );
    assert_contains(&stderr, "model failure at t=2.5");
    assert_contains(&stderr, "26 samples written to");
    assert!(!stderr.contains("panicked"), "{stderr}");
    let table = std::fs::read_to_string(&out).unwrap();
    let lines: Vec<&str> = table.lines().collect();
    assert_eq!(lines[0], "\"time\",\"x\",\"y\",\"t\",\"steps\",\"pos\"");
    assert_eq!(lines.len(), 27);
    assert!(lines[26].starts_with("2.5,"), "{}", lines[26]);
}

#[test]
fn illegal_call_after_initialization_names_the_function() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = Fmu::open(build_fixture_fmu(dir.path(), "fixed", &Variant::default())).unwrap();
    let mut instance = fmu.instantiate("fixed").unwrap();
    instance.setup_experiment(None, 0.0, None).unwrap();
    instance.enter_initialization_mode().unwrap();
    instance.exit_initialization_mode().unwrap();
    let error = instance
        .set_real_by_name(&["gain"], &[3.0])
        .unwrap_err()
        .to_string();
    assert_eq!(
        error,
        "fmi2SetReal returned fmi2Error (FMU log: [fmi2Error logStatusError] gain is fixed)"
    );
}
