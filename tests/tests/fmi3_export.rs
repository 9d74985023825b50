//! The FMI 3.0 archives of both FMUs against their FMI 2.0 twins in fmpy (`tools/fmi3_checks.py`):
//! fmpy's FMI 3.0 validation, the plant stepped alone with held pseudo-random inputs (a printed
//! seed) and an FMU state serialized and restored, fmpy's `simulate_fmu` with an input table, and
//! both FMUs in a closed loop with the controller's arm set as an FMI 3.0 Enumeration — each
//! bit-identical to FMI 2.0 (the archives carry the same binaries). And the archives themselves:
//! each binary is byte for byte the FMI 2.0 archive's, under FMI 3.0's platform tuples (each
//! macOS tuple: its slice of the universal binary).

use std::ffi::OsStr;
use std::io::Read;
use std::path::Path;

fn check(args: &[&OsStr], expect: &str) {
    let stdout = e2e::run_tool("fmi3_checks.py", args);
    assert!(
        stdout.contains(expect),
        "fmi3_checks.py {args:?} did not report {expect:?}:\n{stdout}"
    );
}

#[test]
fn fmpy_validates_both_fmi3_archives() {
    let (plant, controller) = (e2e::plant_fmu3(), e2e::controller_fmu3());
    check(
        &[
            OsStr::new("validate"),
            plant.as_os_str(),
            controller.as_os_str(),
        ],
        "fmpy validate: no problems",
    );
}

#[test]
fn the_fmi3_plant_steps_as_the_fmi2_plant_and_restores_serialized_states() {
    let seed = e2e::seed::test_seed(
        "the_fmi3_plant_steps_as_the_fmi2_plant_and_restores_serialized_states",
        20261224,
    );
    let (two, three) = (e2e::plant_fmu(), e2e::plant_fmu3());
    let seed = seed.to_string();
    check(
        &[
            OsStr::new("plant"),
            two.as_os_str(),
            three.as_os_str(),
            OsStr::new("--seed"),
            OsStr::new(&seed),
        ],
        "bit-identical in FMI 2.0 and FMI 3.0",
    );
}

#[test]
fn fmpy_simulates_the_fmi3_plant_as_the_fmi2_plant() {
    let (two, three) = (e2e::plant_fmu(), e2e::plant_fmu3());
    check(
        &[OsStr::new("simulate"), two.as_os_str(), three.as_os_str()],
        "bit-identical in FMI 2.0 and FMI 3.0",
    );
}

fn closed_loop(extra: &[&str]) {
    let files = [
        e2e::plant_fmu(),
        e2e::controller_fmu(),
        e2e::plant_fmu3(),
        e2e::controller_fmu3(),
    ];
    let mut args = vec![OsStr::new("system")];
    args.extend(files.iter().map(|f| f.as_os_str()));
    args.extend(extra.iter().map(OsStr::new));
    check(&args, "bit-identical in FMI 2.0 and FMI 3.0");
}

#[test]
fn the_fmi3_pair_runs_the_closed_loop_as_the_fmi2_pair() {
    // 1200 s at 0.2 s with the default arm (sic): across its switch at 1089 s.
    closed_loop(&["--steps", "6000"]);
}

#[test]
fn the_arm_is_an_fmi3_enumeration_set_and_read_back() {
    // 3 = mpc-minus: FMI 2.0 Integer code, FMI 3.0 Enumeration (fmi3SetInt64/fmi3GetInt64).
    closed_loop(&["--steps", "1000", "--arm", "3"]);
}

fn entries(fmu: &Path) -> Vec<(String, Vec<u8>)> {
    let file = std::fs::File::open(fmu).unwrap_or_else(|e| panic!("{}: {e}", fmu.display()));
    let mut zip = zip::ZipArchive::new(file).unwrap_or_else(|e| panic!("{}: {e}", fmu.display()));
    (0..zip.len())
        .map(|i| {
            let mut entry = zip.by_index(i).expect("entry");
            let name = entry.name().expect("name").to_string();
            let mut bytes = Vec::new();
            entry.read_to_end(&mut bytes).expect("read");
            (name, bytes)
        })
        .collect()
}

#[test]
fn each_fmi3_archive_carries_the_fmi2_binaries_under_fmi3_platform_tuples() {
    for (two, three) in [
        (e2e::plant_fmu(), e2e::plant_fmu3()),
        (e2e::controller_fmu(), e2e::controller_fmu3()),
    ] {
        let (two, three) = (entries(&two), entries(&three));
        let binaries = |entries: &[(String, Vec<u8>)]| -> Vec<(String, Vec<u8>)> {
            entries
                .iter()
                .filter(|(n, _)| n.starts_with("binaries/"))
                .cloned()
                .collect()
        };
        let (b2, b3) = (binaries(&two), binaries(&three));
        assert!(!b2.is_empty(), "no binaries in the FMI 2.0 archive");
        let find = |want: &str| b3.iter().find(|(n, _)| n == want).map(|(_, b)| b);
        for (name, bytes) in &b2 {
            let (folder, file) = name["binaries/".len()..].split_once('/').expect("folder");
            // (FMI 3.0 path, the bytes it must hold)
            let expected: Vec<(String, &[u8])> = match folder {
                "linux64" => vec![(format!("binaries/x86_64-linux/{file}"), bytes)],
                "win64" => vec![(format!("binaries/x86_64-windows/{file}"), bytes)],
                "darwin64" => e2e::macho::fat_slices(bytes)
                    .expect("a universal binary")
                    .into_iter()
                    .map(|s| {
                        let tuple = match s.cpu_type {
                            e2e::macho::CPU_X86_64 => "x86_64-darwin",
                            e2e::macho::CPU_ARM64 => "aarch64-darwin",
                            other => panic!("{name}: unexpected CPU type {other:#x}"),
                        };
                        (
                            format!("binaries/{tuple}/{file}"),
                            &bytes[s.offset..s.offset + s.size],
                        )
                    })
                    .collect(),
                other => panic!("unknown FMI 2.0 platform folder {other}"),
            };
            for (want, bytes) in expected {
                assert!(
                    find(&want).is_some_and(|b| b == bytes),
                    "{want} is missing or differs from {name}"
                );
            }
        }
        assert!(
            !b3.iter().any(|(n, _)| ["linux64", "win64", "darwin64"]
                .iter()
                .any(|f| n.starts_with(&format!("binaries/{f}/")))),
            "an FMI 2.0 platform folder in the FMI 3.0 archive"
        );
        let xml = |entries: &[(String, Vec<u8>)]| {
            let (_, bytes) = entries
                .iter()
                .find(|(n, _)| n == "modelDescription.xml")
                .expect("modelDescription.xml");
            String::from_utf8(bytes.clone()).expect("UTF-8")
        };
        assert!(xml(&two).contains("fmiVersion=\"2.0\""));
        assert!(xml(&three).contains("fmiVersion=\"3.0\""));
    }
}
