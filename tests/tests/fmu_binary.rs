//! The binary inside the packaged plant FMU (`HESS_FMU`) loads on every Linux x86_64 with glibc
//! 2.17 or newer and is small: no versioned glibc symbol above 2.17 (what the dynamic loader
//! checks against the system's glibc), no shared library outside the base system, no debug
//! sections (they stay in `target/fmu/HessPlant.so.debug`), at most 1 MiB.

use std::io::Read;

use hess_plant::fmi::model_description::MODEL_IDENTIFIER;
use object::read::elf::{Dyn as _, ElfFile64};
use object::{Endianness, Object, ObjectSection, elf};

const GLIBC_BASELINE: [u32; 2] = [2, 17];
/// Libraries every glibc system has (librt and libgcc_s are allowed though not needed today).
const ALLOWED_NEEDED: &[&str] = &[
    "libc.so.6",
    "libm.so.6",
    "libdl.so.2",
    "libpthread.so.0",
    "librt.so.1",
    "ld-linux-x86-64.so.2",
    "libgcc_s.so.1",
];
const MAX_SIZE: usize = 1 << 20;

/// What the checks look at, read from the ELF headers.
#[derive(Debug, Default)]
struct Facts {
    x86_64: bool,
    /// Every version the binary needs from a library (`.gnu.version_r`): (library, version).
    versions: Vec<(String, String)>,
    needed: Vec<String>,
    debug_sections: Vec<String>,
    size: usize,
}

fn read_facts(data: &[u8]) -> Result<Facts, String> {
    let file = ElfFile64::<Endianness>::parse(data).map_err(|e| format!("not an ELF64: {e}"))?;
    let endian = file.endian();
    let sections = file.elf_section_table();
    let text = |b: &[u8]| String::from_utf8_lossy(b).into_owned();
    let mut facts = Facts {
        x86_64: file.elf_header().e_machine.get(endian) == elf::EM_X86_64,
        size: data.len(),
        ..Facts::default()
    };
    if let Some((dyns, link)) = sections.dynamic(endian, data).map_err(|e| e.to_string())? {
        let strings = sections
            .strings(endian, data, link)
            .map_err(|e| e.to_string())?;
        for d in dyns.iter().filter(|d| d.tag(endian) == elf::DT_NEEDED) {
            let name = d.string(endian, strings).map_err(|e| e.to_string())?;
            facts.needed.push(text(name));
        }
    }
    if let Some((needs, link)) = sections
        .gnu_verneed(endian, data)
        .map_err(|e| e.to_string())?
    {
        let strings = sections
            .strings(endian, data, link)
            .map_err(|e| e.to_string())?;
        for need in needs {
            let (need, auxes) = need.map_err(|e| e.to_string())?;
            let lib = text(need.file(endian, strings).map_err(|e| e.to_string())?);
            for aux in auxes {
                let aux = aux.map_err(|e| e.to_string())?;
                let version = aux.name(endian, strings).map_err(|e| e.to_string())?;
                facts.versions.push((lib.clone(), text(version)));
            }
        }
    }
    for s in file.sections() {
        let name = s.name().unwrap_or("");
        // DWARF (.debug_*), compressed DWARF (.zdebug_*) and stabs.
        if name.starts_with(".debug") || name.starts_with(".zdebug") || name.starts_with(".stab") {
            facts.debug_sections.push(name.to_string());
        }
    }
    Ok(facts)
}

/// `GLIBC_2.2.5` → `[2, 2, 5]`; `None` for a name that is not a numbered glibc version.
fn glibc_version(name: &str) -> Option<Vec<u32>> {
    let rest = name.strip_prefix("GLIBC_")?;
    rest.split('.').map(|p| p.parse().ok()).collect()
}

fn problems(f: &Facts) -> Vec<String> {
    let mut out = Vec::new();
    if !f.x86_64 {
        out.push("not an x86_64 binary (the FMU puts it in binaries/linux64)".into());
    }
    for (lib, v) in &f.versions {
        match glibc_version(v) {
            Some(n) if n.as_slice() > GLIBC_BASELINE.as_slice() => out.push(format!(
                "needs {v} from {lib}: above the glibc 2.17 baseline (built without cargo zigbuild?)"
            )),
            None if v.starts_with("GLIBC_") => {
                out.push(format!("needs {v} from {lib}: not a public glibc version"))
            }
            _ => {}
        }
    }
    for lib in &f.needed {
        if !ALLOWED_NEEDED.contains(&lib.as_str()) {
            out.push(format!(
                "needs the library {lib}, not part of every glibc system"
            ));
        }
    }
    if !f.debug_sections.is_empty() {
        out.push(format!(
            "has debug sections {:?} (not stripped)",
            f.debug_sections
        ));
    }
    if f.size > MAX_SIZE {
        out.push(format!(
            "{} bytes, over the {MAX_SIZE} bytes allowed",
            f.size
        ));
    }
    out
}

fn packaged_binary() -> Vec<u8> {
    let fmu = e2e::plant_fmu();
    let name = format!("binaries/linux64/{MODEL_IDENTIFIER}.so");
    let file = std::fs::File::open(&fmu).unwrap_or_else(|e| panic!("{}: {e}", fmu.display()));
    let mut zip = zip::ZipArchive::new(file).unwrap_or_else(|e| panic!("{}: {e}", fmu.display()));
    let mut entry = zip
        .by_name(&name)
        .unwrap_or_else(|e| panic!("{}: no {name}: {e}", fmu.display()));
    let mut bytes = Vec::new();
    entry.read_to_end(&mut bytes).expect("read the binary");
    bytes
}

#[test]
fn packaged_binary_loads_with_glibc_2_17_and_is_stripped() {
    let facts = read_facts(&packaged_binary()).expect("parse the packaged binary");
    let highest = facts
        .versions
        .iter()
        .filter_map(|(_, v)| glibc_version(v).map(|n| (n, v)))
        .max()
        .map(|(_, v)| v.as_str())
        .unwrap_or("none");
    println!(
        "{}: highest glibc version {highest}, NEEDED {:?}, {} bytes, debug sections {:?}",
        e2e::plant_fmu().display(),
        facts.needed,
        facts.size,
        facts.debug_sections
    );
    assert!(
        !facts.versions.is_empty() && !facts.needed.is_empty(),
        "no version needs or NEEDED entries read: the reader is broken"
    );
    let problems = problems(&facts);
    assert!(
        problems.is_empty(),
        "the binary in {} will not load everywhere or is too big:\n  {}",
        e2e::plant_fmu().display(),
        problems.join("\n  ")
    );
}

#[test]
fn each_check_rejects_what_it_should() {
    let good = || Facts {
        x86_64: true,
        versions: vec![
            ("libc.so.6".into(), "GLIBC_2.2.5".into()),
            ("libc.so.6".into(), "GLIBC_2.17".into()),
            ("libgcc_s.so.1".into(), "GCC_4.2.0".into()),
        ],
        needed: vec!["libc.so.6".into(), "ld-linux-x86-64.so.2".into()],
        debug_sections: vec![],
        size: MAX_SIZE,
    };
    assert_eq!(problems(&good()), Vec::<String>::new());
    let mut f = good();
    f.versions.push(("libc.so.6".into(), "GLIBC_2.34".into()));
    assert!(problems(&f)[0].contains("GLIBC_2.34"));
    let mut f = good();
    f.versions.push(("libc.so.6".into(), "GLIBC_2.18".into()));
    assert!(problems(&f)[0].contains("GLIBC_2.18"));
    let mut f = good();
    f.versions
        .push(("libc.so.6".into(), "GLIBC_PRIVATE".into()));
    assert!(problems(&f)[0].contains("GLIBC_PRIVATE"));
    let mut f = good();
    f.needed.push("libstdc++.so.6".into());
    assert!(problems(&f)[0].contains("libstdc++"));
    let mut f = good();
    f.debug_sections.push(".debug_info".into());
    assert!(problems(&f)[0].contains(".debug_info"));
    let mut f = good();
    f.size = MAX_SIZE + 1;
    assert!(problems(&f)[0].contains("bytes"));
    let mut f = good();
    f.x86_64 = false;
    assert!(problems(&f)[0].contains("x86_64"));
}
