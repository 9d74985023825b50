//! The importer against hostile input: a property test of the model-description parser (arbitrary
//! text, and mutations of the plant's real `modelDescription.xml`), and a corpus of broken `.fmu`
//! files made here, each refused with its own error text. (`fmi_errors.rs` holds the first cases:
//! not a zip, no model description, malformed XML, FMI 1.0/3.0, missing binary or symbol, GUID
//! mismatch, `../` and absolute entry names, symbolic links, the size cap.)

#[path = "../../tests/src/seed.rs"]
mod seed;
#[path = "fixtures/support.rs"]
mod support;

use std::path::{Path, PathBuf};

use orchestrator::fmi::Fmu;
use orchestrator::fmi::archive::extract_with_limit;
use orchestrator::fmi::model_description::parse;
use proptest::prelude::*;
use support::*;

fn plant_xml() -> String {
    std::fs::read_to_string(workspace_root().join("modelDescription/modelDescription.xml")).unwrap()
}

// ---------------------------------------------------------------------------------------------
// The parser

/// Never panics; an error names modelDescription.xml and, if it has one, a line of the input.
fn check_parse(xml: &str) -> Result<bool, TestCaseError> {
    match parse(xml) {
        Ok(md) => {
            // What parsed must be internally consistent (the rules ran).
            let n = md.variables.len();
            for u in &md.model_structure.outputs {
                prop_assert!(u.index >= 1 && u.index <= n);
            }
            Ok(true)
        }
        Err(e) => {
            let text = e.to_string();
            prop_assert!(
                text.starts_with("modelDescription.xml ")
                    || text.starts_with("cannot read modelDescription.xml"),
                "unclear error: {}",
                text
            );
            if let Some(rest) = text.strip_prefix("modelDescription.xml line ") {
                let line: usize = rest
                    .split(':')
                    .next()
                    .and_then(|l| l.parse().ok())
                    .unwrap_or(0);
                prop_assert!(
                    line >= 1 && line <= xml.lines().count().max(1) + 1,
                    "{}",
                    text
                );
            }
            prop_assert!(
                text.len() < 2000 + xml.len(),
                "error text out of proportion"
            );
            Ok(false)
        }
    }
}

use proptest::test_runner::TestCaseError;

#[derive(Clone, Debug)]
enum Edit {
    Delete(usize, usize),
    Duplicate(usize, usize),
    Insert(usize, String),
    Truncate(usize),
    /// Replace the n-th number in the text with another token.
    Number(usize, String),
    /// Replace the n-th attribute value.
    Attribute(usize, String),
    /// Swap two lines.
    SwapLines(usize, usize),
}

fn token() -> impl Strategy<Value = String> {
    prop_oneof![
        Just(String::new()),
        Just("-1".to_string()),
        Just("0".to_string()),
        Just("4294967296".to_string()),
        Just("99999999999999999999999".to_string()),
        Just("1e999".to_string()),
        Just("NaN".to_string()),
        Just("true".to_string()),
        Just("&amp;".to_string()),
        Just("&bogus;".to_string()),
        Just("\"".to_string()),
        Just("<".to_string()),
        Just("../../x".to_string()),
        "[ -~]{0,12}",
        "\\PC{0,8}",
    ]
}

fn edit(len: usize) -> impl Strategy<Value = Edit> {
    prop_oneof![
        (0..len, 1..200usize).prop_map(|(a, n)| Edit::Delete(a, n)),
        (0..len, 1..400usize).prop_map(|(a, n)| Edit::Duplicate(a, n)),
        (0..len, token()).prop_map(|(a, t)| Edit::Insert(a, t)),
        (0..len).prop_map(Edit::Truncate),
        (0..400usize, token()).prop_map(|(i, t)| Edit::Number(i, t)),
        (0..500usize, token()).prop_map(|(i, t)| Edit::Attribute(i, t)),
        (0..400usize, 0..400usize).prop_map(|(a, b)| Edit::SwapLines(a, b)),
    ]
}

fn floor_char(s: &str, mut i: usize) -> usize {
    i = i.min(s.len());
    while !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

fn apply(xml: &mut String, e: &Edit) {
    match e {
        Edit::Delete(a, n) => {
            let a = floor_char(xml, *a);
            let b = floor_char(xml, a + n);
            xml.replace_range(a..b, "");
        }
        Edit::Duplicate(a, n) => {
            let a = floor_char(xml, *a);
            let b = floor_char(xml, a + n);
            let piece = xml[a..b].to_string();
            xml.insert_str(b, &piece);
        }
        Edit::Insert(a, t) => {
            let a = floor_char(xml, *a);
            xml.insert_str(a, t);
        }
        Edit::Truncate(a) => {
            let a = floor_char(xml, *a);
            xml.truncate(a);
        }
        Edit::Number(i, t) => {
            let spans: Vec<(usize, usize)> = {
                let b = xml.as_bytes();
                let mut v = Vec::new();
                let mut k = 0;
                while k < b.len() {
                    if b[k].is_ascii_digit() {
                        let s = k;
                        while k < b.len() && (b[k].is_ascii_digit() || b[k] == b'.') {
                            k += 1;
                        }
                        v.push((s, k));
                    } else {
                        k += 1;
                    }
                }
                v
            };
            if !spans.is_empty() {
                let (a, b) = spans[i % spans.len()];
                xml.replace_range(a..b, t);
            }
        }
        Edit::Attribute(i, t) => {
            let spans: Vec<(usize, usize)> = xml
                .match_indices("=\"")
                .filter_map(|(a, _)| {
                    let start = a + 2;
                    xml[start..].find('"').map(|n| (start, start + n))
                })
                .collect();
            if !spans.is_empty() {
                let (a, b) = spans[i % spans.len()];
                xml.replace_range(a..b, t);
            }
        }
        Edit::SwapLines(a, b) => {
            let mut lines: Vec<&str> = xml.lines().collect();
            let n = lines.len();
            if n > 1 {
                lines.swap(a % n, b % n);
                *xml = lines.join("\n");
            }
        }
    }
}

#[test]
fn the_parser_survives_arbitrary_and_mutated_text() {
    let original = plant_xml();
    assert!(
        check_parse(&original).unwrap(),
        "the real model description parses"
    );
    let len = original.len();
    let mut runner = seed::seeded_runner("model_description_parser_fuzz", 0x0000_0A11, 3000);
    let mut accepted = 0usize;
    let mut refused = 0usize;
    let counts = std::cell::Cell::new((0usize, 0usize));
    let strategy = prop_oneof![
        1 => any::<String>().prop_map(|s| (s, Vec::new())),
        1 => "(<[a-zA-Z]{1,12}( [a-zA-Z]{1,8}=\"[ -~]{0,6}\")*/?>|</[a-zA-Z]{1,12}>|[ -~]{0,6}){0,30}"
            .prop_map(|s| (s, Vec::new())),
        8 => prop::collection::vec(edit(len), 1..6).prop_map(|e| (String::new(), e)),
    ];
    let result = runner.run(&strategy, |(text, edits)| {
        let xml = if edits.is_empty() {
            text
        } else {
            let mut x = original.clone();
            for e in &edits {
                apply(&mut x, e);
            }
            x
        };
        let ok = check_parse(&xml)?;
        let (a, r) = counts.get();
        counts.set(if ok { (a + 1, r) } else { (a, r + 1) });
        Ok(())
    });
    if let Err(e) = result {
        panic!("{e}");
    }
    (accepted, refused) = (accepted + counts.get().0, refused + counts.get().1);
    println!(
        "3000 inputs: {accepted} parsed, {refused} refused with an error naming modelDescription.xml"
    );
    assert!(refused > 1000, "the mutations should mostly break the file");
}

#[test]
fn deep_nesting_huge_attributes_and_entity_tricks_are_handled() {
    // 200 000 nested elements: no recursion, so no stack overflow.
    let deep = format!(
        "<fmiModelDescription fmiVersion=\"2.0\" modelName=\"m\" guid=\"g\">{}{}</fmiModelDescription>",
        "<a>".repeat(200_000),
        "</a>".repeat(200_000)
    );
    let started = std::time::Instant::now();
    let e = parse(&deep).unwrap_err().to_string();
    let took = started.elapsed().as_secs_f64();
    println!("200 000 nested elements parsed in {took:.2} s");
    assert!(e.contains("no <CoSimulation> element"), "{e}");
    // Linear: well under a second here (it took ~40 s when the parser was quadratic in depth).
    assert!(took < 10.0, "{took} s for 200 000 nested elements");
    // A 20 MB attribute value.
    let huge = format!(
        "<fmiModelDescription fmiVersion=\"2.0\" modelName=\"{}\" guid=\"g\"/>",
        "x".repeat(20 << 20)
    );
    assert!(parse(&huge).is_err());
    // "Billion laughs": entities are not expanded.
    let laughs = "<?xml version=\"1.0\"?>\n<!DOCTYPE lolz [<!ENTITY lol \"lol\"><!ENTITY lol1 \"&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;\"><!ENTITY lol2 \"&lol1;&lol1;&lol1;&lol1;&lol1;&lol1;&lol1;&lol1;&lol1;&lol1;\">]>\n<fmiModelDescription fmiVersion=\"2.0\" modelName=\"&lol2;\" guid=\"g\"><CoSimulation modelIdentifier=\"m\"/></fmiModelDescription>";
    let e = parse(laughs).unwrap_err().to_string();
    println!("billion laughs: {e}");
    assert!(e.starts_with("modelDescription.xml"), "{e}");
}

// ---------------------------------------------------------------------------------------------
// Broken .fmu files

fn open_error(path: &Path) -> String {
    Fmu::open(path)
        .expect_err("the FMU must be refused")
        .to_string()
}

fn assert_contains(text: &str, expected: &str) {
    assert!(text.contains(expected), "expected {expected:?} in:\n{text}");
}

fn md_entry(xml: &str) -> (String, Vec<u8>) {
    ("modelDescription.xml".into(), xml.as_bytes().to_vec())
}

/// Rewrite the uncompressed size of entry `name` in both its local and central headers.
fn patch_declared_size(zip: &mut [u8], name: &str, size: u32) {
    let mut patched = 0;
    let mut k = 0;
    while k + 46 <= zip.len() {
        let sig = &zip[k..k + 4];
        let (name_len_at, name_at, size_at) = if sig == b"PK\x03\x04" {
            (k + 26, k + 30, k + 22)
        } else if sig == b"PK\x01\x02" {
            (k + 28, k + 46, k + 24)
        } else {
            k += 1;
            continue;
        };
        let n = u16::from_le_bytes([zip[name_len_at], zip[name_len_at + 1]]) as usize;
        if zip.get(name_at..name_at + n) == Some(name.as_bytes()) {
            zip[size_at..size_at + 4].copy_from_slice(&size.to_le_bytes());
            patched += 1;
        }
        k += 4;
    }
    assert_eq!(patched, 2, "local and central header of {name}");
}

struct Corpus {
    dir: tempfile::TempDir,
    refused: Vec<(String, String)>,
}

impl Corpus {
    fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }
    fn refuse(&mut self, name: &str, error: String, expected: &str) {
        assert_contains(&error, expected);
        println!("{name}: {error}");
        self.refused.push((name.into(), error));
    }
}

#[test]
fn a_corpus_of_broken_fmus_is_refused_with_clear_errors() {
    let mut c = Corpus {
        dir: tempfile::tempdir().unwrap(),
        refused: Vec::new(),
    };
    let good_md = fixture_model_description(true);

    refuse_broken_archives(&mut c, &good_md);
    refuse_hostile_archives(&mut c, &good_md);
    refuse_broken_model_descriptions(&mut c, &good_md);
    refuse_broken_binaries(&mut c, &good_md);

    // Each refusal has its own text.
    let mut texts: Vec<&str> = c.refused.iter().map(|(_, e)| e.as_str()).collect();
    texts.sort();
    texts.dedup();
    println!(
        "{} broken FMUs refused, {} distinct error texts",
        c.refused.len(),
        texts.len()
    );
    assert!(c.refused.len() >= 10);
    assert!(!c.dir.path().parent().unwrap().join("evil.txt").exists());
}

/// Cases 1–4: archives that are not, or not shaped as, an FMU.
fn refuse_broken_archives(c: &mut Corpus, good_md: &str) {
    // 1. Empty file.
    let p = c.path("empty.fmu");
    std::fs::write(&p, b"").unwrap();
    c.refuse(
        "empty file",
        open_error(&p),
        "is not an FMU: not a valid zip archive",
    );

    // 2. A real FMU cut in half.
    let whole = build_fixture_fmu(c.dir.path(), "whole", &Variant::default());
    let bytes = std::fs::read(&whole).unwrap();
    let p = c.path("truncated.fmu");
    std::fs::write(&p, &bytes[..bytes.len() / 2]).unwrap();
    c.refuse(
        "truncated archive",
        open_error(&p),
        "is not an FMU: not a valid zip archive",
    );

    // 3. Wrong structure: the model description in a subfolder.
    let p = c.path("nested.fmu");
    write_zip(
        &p,
        &[(
            "MyModel/modelDescription.xml".into(),
            good_md.to_string().into_bytes(),
        )],
    );
    c.refuse(
        "model description not at the root",
        open_error(&p),
        "the archive has no modelDescription.xml at its root",
    );

    // 4. Wrong structure: modelDescription.xml is a folder.
    let p = c.path("mddir.fmu");
    {
        let mut zip = zip::ZipWriter::new(std::fs::File::create(&p).unwrap());
        zip.add_directory(
            "modelDescription.xml",
            zip::write::SimpleFileOptions::default(),
        )
        .unwrap();
        zip.finish().unwrap();
    }
    c.refuse(
        "modelDescription.xml is a folder",
        open_error(&p),
        "cannot read modelDescription.xml",
    );
}

/// Cases 5–8: hostile contents: not UTF-8, a huge declared size, a zip bomb, path traversal.
fn refuse_hostile_archives(c: &mut Corpus, good_md: &str) {
    // 5. Model description that is not UTF-8.
    let p = c.path("latin1.fmu");
    let mut latin1 = good_md.to_string().into_bytes();
    latin1.extend_from_slice(b"<!-- caf\xe9 -->");
    write_zip(&p, &[("modelDescription.xml".into(), latin1)]);
    c.refuse(
        "model description not UTF-8",
        open_error(&p),
        "cannot read modelDescription.xml: stream did not contain valid UTF-8",
    );

    // 6. Huge declared size (the central directory claims 4 GiB for a 10-byte entry).
    let p = c.path("declared.fmu");
    write_zip(
        &p,
        &[
            md_entry(good_md),
            ("resources/big.bin".into(), vec![7u8; 10]),
        ],
    );
    let mut z = std::fs::read(&p).unwrap();
    patch_declared_size(&mut z, "resources/big.bin", 0xFFFF_FFF0);
    std::fs::write(&p, &z).unwrap();
    c.refuse(
        "huge declared size",
        open_error(&p),
        "FMU would extract to more than 2147483648 bytes (entry \"resources/big.bin\" declares or inflates to more); refusing",
    );

    // 7. Zip bomb: 64 MiB of zeros (64 KiB compressed) declared as 100 bytes; the inflated size is
    //    capped while extracting, whatever the headers claim (cap lowered to 1 MiB here).
    let p = c.path("bomb.fmu");
    write_zip(
        &p,
        &[
            md_entry(good_md),
            ("resources/bomb.bin".into(), vec![0u8; 64 << 20]),
        ],
    );
    let mut z = std::fs::read(&p).unwrap();
    println!("zip bomb: {} bytes inflating to 64 MiB", z.len());
    assert!(z.len() < 1 << 20);
    patch_declared_size(&mut z, "resources/bomb.bin", 100);
    std::fs::write(&p, &z).unwrap();
    c.refuse(
        "zip bomb (declared size lies)",
        open_error(&p),
        "resources/bomb.bin: File is larger than its declared uncompressed size",
    );
    // 7b. The same bomb declaring its size honestly, against a 1 MiB cap.
    let p = c.path("bomb-honest.fmu");
    write_zip(
        &p,
        &[
            md_entry(good_md),
            ("resources/bomb.bin".into(), vec![0u8; 64 << 20]),
        ],
    );
    let e = extract_with_limit(&p, 1 << 20).unwrap_err().to_string();
    c.refuse(
        "zip bomb (cap)",
        e,
        "FMU would extract to more than 1048576 bytes (entry \"resources/bomb.bin\" declares or inflates to more); refusing",
    );

    // 8. Path traversal with Windows separators and a drive letter.
    for (i, name) in [
        "..\\..\\evil.txt",
        "C:/evil.txt",
        "resources/..\\..\\evil.txt",
    ]
    .into_iter()
    .enumerate()
    {
        let p = c.path(&format!("traversal{i}.fmu"));
        write_zip(&p, &[md_entry(good_md), (name.into(), b"owned".to_vec())]);
        c.refuse(
            &format!("path traversal {name:?}"),
            open_error(&p),
            "escapes the extraction folder (absolute path or `..`); refusing to extract",
        );
    }
}

/// Cases 9–13: model descriptions the rules refuse.
fn refuse_broken_model_descriptions(c: &mut Corpus, good_md: &str) {
    // 9. modelIdentifier with a path: would load a library outside the FMU.
    let p = c.path("identifier.fmu");
    let evil = good_md.replace(
        "modelIdentifier=\"cosim\"",
        "modelIdentifier=\"../../../../../tmp/evil\"",
    );
    assert_ne!(evil, good_md);
    write_zip(&p, &[md_entry(&evil)]);
    c.refuse(
        "modelIdentifier with a path",
        open_error(&p),
        "CoSimulation modelIdentifier=\"../../../../../tmp/evil\" is not a C identifier (FMI 2.0 §2.2.1)",
    );

    // 10. Duplicate value references: two inputs sharing valueReference 0.
    let p = c.path("duplicate-vr.fmu");
    let dup = good_md.replace(
        "<ScalarVariable name=\"mode\" valueReference=\"7\" causality=\"input\" variability=\"discrete\">\n      <Integer start=\"0\"/>",
        "<ScalarVariable name=\"mode\" valueReference=\"7\" causality=\"input\" variability=\"discrete\">\n      <Integer start=\"0\"/>\n    </ScalarVariable>\n    <ScalarVariable name=\"u2\" valueReference=\"0\" causality=\"input\" variability=\"continuous\">\n      <Real start=\"1\"/>",
    );
    assert_ne!(dup, good_md);
    write_zip(&p, &[md_entry(&dup)]);
    c.refuse(
        "duplicate value reference",
        open_error(&p),
        "duplicate value reference 0: \"u2\" (input) and \"u\" on line 26 (input) are both Real and settable; an alias set may hold at most one input or parameter (FMI 2.0 §2.2.7)",
    );

    // 11. Duplicate variable names.
    let p = c.path("duplicate-name.fmu");
    let dup = good_md.replace("name=\"y\"", "name=\"x\"");
    write_zip(&p, &[md_entry(&dup)]);
    c.refuse(
        "duplicate variable name",
        open_error(&p),
        "duplicate variable name \"x\" (first defined on line 29); names must be unique (FMI 2.0 §2.2.7)",
    );

    // 12. ModelStructure index out of range.
    let p = c.path("index.fmu");
    let bad = good_md.replace(
        "<Unknown index=\"9\"/>\n    </Outputs>",
        "<Unknown index=\"999\"/>\n    </Outputs>",
    );
    assert_ne!(bad, good_md);
    write_zip(&p, &[md_entry(&bad)]);
    c.refuse(
        "Outputs index out of range",
        open_error(&p),
        "ModelStructure/Outputs: index 999 is out of range; indices are 1-based into the 9 ScalarVariables (FMI 2.0 §2.2.8)",
    );

    // 13. Model Exchange only.
    let p = c.path("me.fmu");
    let me = good_md.replace(
        "<CoSimulation modelIdentifier=\"cosim\"",
        "<ModelExchange modelIdentifier=\"cosim\"",
    );
    write_zip(&p, &[md_entry(&me)]);
    c.refuse(
        "Model Exchange only",
        open_error(&p),
        "no <CoSimulation> element: this FMU offers no Co-Simulation interface",
    );
}

/// Cases 14–15: binaries that are not FMI libraries.
fn refuse_broken_binaries(c: &mut Corpus, good_md: &str) {
    // 14. The binary is not a shared library.
    let p = c.path("garbage-binary.fmu");
    write_zip(
        &p,
        &[
            md_entry(good_md),
            (
                "binaries/linux64/cosim.so".into(),
                b"\x7fELF but not really".to_vec(),
            ),
        ],
    );
    c.refuse(
        "binary is garbage",
        open_error(&p),
        "cannot load the FMU binary",
    );

    // 15. The binary is a shared library without any FMI function.
    let p = c.path("no-fmi.fmu");
    let so = c.path("empty.so");
    let src = c.path("empty.c");
    std::fs::write(&src, "int not_fmi(void) { return 1; }\n").unwrap();
    let st = std::process::Command::new("gcc")
        .args(["-shared", "-fPIC", "-o"])
        .arg(&so)
        .arg(&src)
        .status()
        .expect("gcc must be installed");
    assert!(st.success());
    write_zip(
        &p,
        &[
            md_entry(good_md),
            (
                "binaries/linux64/cosim.so".into(),
                std::fs::read(&so).unwrap(),
            ),
        ],
    );
    c.refuse(
        "binary without FMI functions",
        open_error(&p),
        "does not export the FMI 2.0 function fmi2GetTypesPlatform",
    );
}
