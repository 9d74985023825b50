//! The binaries inside the packaged FMUs, checked from their headers:
//! - linux64 (the plant, `HESS_FMU`): loads on every Linux x86_64 with glibc 2.17 or newer and is
//!   small: no versioned glibc symbol above 2.17 (what the dynamic loader checks against the
//!   system's glibc), no shared library outside the base system, no debug sections (they stay in
//!   `target/fmu/HessPlant.so.debug`), at most 1 MiB;
//! - win64 (both FMUs, a PE32+ DLL): x86_64, every FMI 2.0 and FMI 3.0 CS function exported, only system DLLs
//!   of Windows 7 imported (not `bcryptprimitives.dll`, Windows 10's), no debug sections;
//! - darwin64 (both FMUs): one universal binary with exactly an x86_64 and an arm64 slice, each
//!   exporting every FMI 2.0 and FMI 3.0 CS function, linking only libSystem (and libiconv, libcharset: in
//!   every macOS), for macOS 11 or older, with no
//!   debug sections and a valid ad-hoc code signature (arm64 macOS loads no code without one;
//!   every page hash is recomputed).
//!
//! The plant FMU with all three must stay under 2 MB.

use std::io::Read;

use std::path::Path;

use hess_plant::fmi::model_description::MODEL_IDENTIFIER;
use object::read::elf::{Dyn as _, ElfFile64};
use object::read::macho::MachOFile64;
use object::read::pe::PeFile64;
use object::{Architecture, Endianness, Object, ObjectSection, elf};
use orchestrator::fmi::library::{fmi2, fmi3};
use sha2::{Digest, Sha256};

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
    entry(
        &e2e::plant_fmu(),
        &format!("binaries/linux64/{MODEL_IDENTIFIER}.so"),
    )
}

/// One file of an FMU archive; panics naming what is missing.
fn entry(fmu: &Path, name: &str) -> Vec<u8> {
    let file = std::fs::File::open(fmu).unwrap_or_else(|e| panic!("{}: {e}", fmu.display()));
    let mut zip = zip::ZipArchive::new(file).unwrap_or_else(|e| panic!("{}: {e}", fmu.display()));
    let mut entry = zip.by_name(name).unwrap_or_else(|e| {
        panic!(
            "{}: no {name} ({e}): package it with `cargo xtask package-fmu` / \
             `package-controller-fmu` (all platforms)",
            fmu.display()
        )
    });
    let mut bytes = Vec::new();
    entry.read_to_end(&mut bytes).expect("read the binary");
    bytes
}

/// Both FMUs with their model identifiers.
fn fmus() -> [(std::path::PathBuf, &'static str); 2] {
    [
        (e2e::plant_fmu(), MODEL_IDENTIFIER),
        (e2e::controller_fmu(), "HessController"),
    ]
}

/// What the win64 and darwin64 checks look at.
#[derive(Debug, Default, Clone)]
struct CrossFacts {
    /// The architecture of each binary (one for PE, each slice of a universal Mach-O).
    arches: Vec<Architecture>,
    /// Per slice: the exported function names (without Mach-O's leading `_`).
    exports: Vec<Vec<String>>,
    /// Per slice: the libraries it loads.
    libraries: Vec<Vec<String>>,
    debug_sections: Vec<String>,
    /// Per Mach-O slice: the oldest macOS it declares (LC_BUILD_VERSION), as [major, minor].
    min_os: Vec<[u32; 2]>,
    /// Per Mach-O slice: whether it is signed, or what is wrong with its signature.
    signature: Vec<Result<bool, String>>,
}

/// DLLs every Windows since 7 has (what the std of `x86_64-win7-windows-gnu` and mingw-w64's
/// C runtime use); compared without case.
const ALLOWED_DLLS: &[&str] = &[
    "kernel32.dll",
    "advapi32.dll",
    "ntdll.dll",
    "msvcrt.dll",
    "userenv.dll",
    "ws2_32.dll",
    "bcrypt.dll",
];
const LIB_SYSTEM: &str = "/usr/lib/libSystem.B.dylib";
/// Libraries of every macOS besides libSystem: Rust's std links libiconv for Apple targets (the
/// controller uses it, with libcharset), both in /usr/lib (the dyld shared cache) since 10.x.
const MACOS_LIBRARIES: &[&str] = &[
    LIB_SYSTEM,
    "/usr/lib/libiconv.2.dylib",
    "/usr/lib/libcharset.1.dylib",
];
/// The oldest macOS the darwin64 binaries must load on (Big Sur, the first for Apple silicon).
const MACOS_BASELINE: [u32; 2] = [11, 0];
/// The plant FMU with binaries for three platforms.
const MAX_PLANT_FMU: u64 = 2_000_000;

fn debug_sections<'a>(file: &impl Object<'a>) -> Vec<String> {
    file.sections()
        .filter_map(|s| s.name().ok().map(str::to_string))
        .filter(|n| n.starts_with(".debug") || n.starts_with("__debug") || n.starts_with(".zdebug"))
        .collect()
}

fn exported<'a>(file: &impl Object<'a>, strip_underscore: bool) -> Result<Vec<String>, String> {
    let mut out = Vec::new();
    for e in file.exports().map_err(|e| e.to_string())? {
        let e = e.map_err(|e| e.to_string())?;
        if let Some(name) = e.name().into_name() {
            let name = String::from_utf8_lossy(name);
            let name = if strip_underscore {
                name.strip_prefix('_').unwrap_or(&name).to_string()
            } else {
                name.into_owned()
            };
            out.push(name);
        }
    }
    Ok(out)
}

fn read_pe_facts(data: &[u8]) -> Result<CrossFacts, String> {
    let file = PeFile64::parse(data).map_err(|e| format!("not a PE32+ file: {e}"))?;
    let mut libraries = Vec::new();
    for lib in file.import_libraries().map_err(|e| e.to_string())? {
        let lib = lib.map_err(|e| e.to_string())?;
        libraries.push(String::from_utf8_lossy(lib.name()).into_owned());
    }
    Ok(CrossFacts {
        arches: vec![file.architecture()],
        exports: vec![exported(&file, false)?],
        libraries: vec![libraries],
        debug_sections: debug_sections(&file),
        ..CrossFacts::default()
    })
}

fn be32(d: &[u8], at: usize) -> Result<u32, String> {
    d.get(at..at + 4)
        .map(|b| u32::from_be_bytes(b.try_into().unwrap()))
        .ok_or_else(|| format!("truncated at {at}"))
}

fn le32(d: &[u8], at: usize) -> Result<u32, String> {
    d.get(at..at + 4)
        .map(|b| u32::from_le_bytes(b.try_into().unwrap()))
        .ok_or_else(|| format!("truncated at {at}"))
}

/// The (offset, size) of each slice of a universal (fat) Mach-O file.
fn fat_slices(data: &[u8]) -> Result<Vec<(usize, usize)>, String> {
    Ok(e2e::macho::fat_slices(data)?
        .into_iter()
        .map(|s| (s.offset, s.size))
        .collect())
}

/// Load commands of a 64-bit little-endian Mach-O slice: (cmd, offset of the command).
fn load_commands(slice: &[u8]) -> Result<Vec<(u32, usize)>, String> {
    if le32(slice, 0)? != 0xfeed_facf {
        return Err("not a 64-bit little-endian Mach-O slice".into());
    }
    let mut at = 32;
    let mut out = Vec::new();
    for _ in 0..le32(slice, 16)? {
        out.push((le32(slice, at)?, at));
        at += le32(slice, at + 4)? as usize;
    }
    Ok(out)
}

/// The ad-hoc signature of a slice, if it has one (`Ok(false)`: none): its code directory's
/// SHA-256 page hashes match the pages.
fn check_signature(slice: &[u8]) -> Result<bool, String> {
    const LC_CODE_SIGNATURE: u32 = 0x1d;
    let Some((_, at)) = load_commands(slice)?
        .into_iter()
        .find(|&(cmd, _)| cmd == LC_CODE_SIGNATURE)
    else {
        return Ok(false);
    };
    let (off, size) = (
        le32(slice, at + 8)? as usize,
        le32(slice, at + 12)? as usize,
    );
    let blob = slice
        .get(off..off + size)
        .ok_or("signature out of the file")?;
    if be32(blob, 0)? != 0xfade_0cc0 {
        return Err("signature is not an embedded-signature super blob".into());
    }
    for k in 0..be32(blob, 8)? as usize {
        let cd = be32(blob, 12 + 8 * k + 4)? as usize;
        if be32(blob, cd)? != 0xfade_0c02 {
            continue;
        }
        let hash_offset = be32(blob, cd + 16)? as usize;
        let code_slots = be32(blob, cd + 28)? as usize;
        let code_limit = be32(blob, cd + 32)? as usize;
        let (hash_size, hash_type, page_shift) = (
            *blob.get(cd + 36).ok_or("truncated")? as usize,
            blob[cd + 37],
            blob[cd + 39],
        );
        if hash_type != 2 || hash_size != 32 {
            return Err(format!(
                "hash type {hash_type} (size {hash_size}), not SHA-256"
            ));
        }
        if code_limit != off {
            return Err(format!(
                "the signature covers {code_limit} bytes, not the {off} before it"
            ));
        }
        let page = 1usize << page_shift;
        if code_slots != code_limit.div_ceil(page) {
            return Err(format!("{code_slots} page hashes for {code_limit} bytes"));
        }
        for i in 0..code_slots {
            let data = &slice[i * page..((i + 1) * page).min(code_limit)];
            let want = blob
                .get(cd + hash_offset + 32 * i..cd + hash_offset + 32 * (i + 1))
                .ok_or("hash slots out of the blob")?;
            if Sha256::digest(data).as_slice() != want {
                return Err(format!(
                    "page {i} does not match its hash (changed after signing)"
                ));
            }
        }
        return Ok(true);
    }
    Err("no code directory in the signature".into())
}

/// [major, minor] of LC_BUILD_VERSION's minos (or LC_VERSION_MIN_MACOSX's version).
fn min_macos(slice: &[u8]) -> Result<[u32; 2], String> {
    const LC_VERSION_MIN_MACOSX: u32 = 0x24;
    const LC_BUILD_VERSION: u32 = 0x32;
    for (cmd, at) in load_commands(slice)? {
        let version = match cmd {
            LC_BUILD_VERSION => le32(slice, at + 12)?,
            LC_VERSION_MIN_MACOSX => le32(slice, at + 8)?,
            _ => continue,
        };
        return Ok([version >> 16, (version >> 8) & 0xff]);
    }
    Err("no LC_BUILD_VERSION or LC_VERSION_MIN_MACOSX".into())
}

fn read_macho_facts(data: &[u8]) -> Result<CrossFacts, String> {
    let mut facts = CrossFacts::default();
    for (off, size) in fat_slices(data)? {
        let slice = data.get(off..off + size).ok_or("slice out of the file")?;
        let file = MachOFile64::<Endianness>::parse(slice)
            .map_err(|e| format!("slice at {off}: not a 64-bit Mach-O: {e}"))?;
        facts.arches.push(file.architecture());
        facts.exports.push(exported(&file, true)?);
        let mut libraries = Vec::new();
        for lib in file.import_libraries().map_err(|e| e.to_string())? {
            let lib = lib.map_err(|e| e.to_string())?;
            libraries.push(String::from_utf8_lossy(lib.name()).into_owned());
        }
        facts.libraries.push(libraries);
        facts.debug_sections.extend(debug_sections(&file));
        facts.min_os.push(min_macos(slice)?);
        facts.signature.push(check_signature(slice));
    }
    Ok(facts)
}

/// The FMI 2.0 and FMI 3.0 functions an importer resolves (each binary serves both archives).
fn required_symbols() -> impl Iterator<Item = &'static str> {
    fmi2::REQUIRED_SYMBOLS
        .iter()
        .chain(fmi3::REQUIRED_SYMBOLS)
        .copied()
}

fn missing_exports(exports: &[String]) -> Vec<&'static str> {
    required_symbols()
        .filter(|s| !exports.iter().any(|e| e == s))
        .collect()
}

fn pe_problems(f: &CrossFacts) -> Vec<String> {
    let mut out = Vec::new();
    if f.arches != [Architecture::X86_64] {
        out.push(format!(
            "architecture {:?}, not x86_64 (binaries/win64)",
            f.arches
        ));
    }
    for exports in &f.exports {
        let missing = missing_exports(exports);
        if !missing.is_empty() {
            out.push(format!("does not export {missing:?}"));
        }
    }
    for lib in f.libraries.iter().flatten() {
        if lib.eq_ignore_ascii_case("bcryptprimitives.dll") {
            out.push(format!(
                "imports {lib}: Windows 10 and later only, and missing in Wine 8.0 (built for \
                 x86_64-pc-windows-gnu instead of x86_64-win7-windows-gnu?)"
            ));
        } else if !ALLOWED_DLLS.iter().any(|a| a.eq_ignore_ascii_case(lib)) {
            out.push(format!(
                "imports {lib}, not a system DLL of every Windows since 7"
            ));
        }
    }
    if !f.debug_sections.is_empty() {
        out.push(format!(
            "has debug sections {:?} (not stripped)",
            f.debug_sections
        ));
    }
    out
}

fn macho_problems(f: &CrossFacts) -> Vec<String> {
    let mut out = Vec::new();
    let mut arches = f.arches.clone();
    arches.sort_by_key(|a| format!("{a:?}"));
    if arches != [Architecture::Aarch64, Architecture::X86_64] {
        out.push(format!(
            "slices {:?}: a universal binary needs exactly x86_64 and arm64",
            f.arches
        ));
    }
    for (k, arch) in f.arches.iter().enumerate() {
        let missing = missing_exports(&f.exports[k]);
        if !missing.is_empty() {
            out.push(format!("{arch:?} slice does not export {missing:?}"));
        }
        for lib in &f.libraries[k] {
            if !MACOS_LIBRARIES.contains(&lib.as_str()) {
                out.push(format!(
                    "{arch:?} slice loads {lib}, not a library of every macOS {MACOS_LIBRARIES:?}"
                ));
            }
        }
        if !f.libraries[k].iter().any(|l| l == LIB_SYSTEM) {
            out.push(format!(
                "{arch:?} slice does not load {LIB_SYSTEM}: the reader is broken"
            ));
        }
        if f.min_os[k] > MACOS_BASELINE {
            out.push(format!(
                "{arch:?} slice needs macOS {}.{}, newer than {}.{}",
                f.min_os[k][0], f.min_os[k][1], MACOS_BASELINE[0], MACOS_BASELINE[1]
            ));
        }
        match &f.signature[k] {
            Err(e) => out.push(format!("{arch:?} slice: code signature: {e}")),
            // x86_64 macOS loads unsigned code; arm64 macOS does not.
            Ok(false) if *arch == Architecture::Aarch64 => out
                .push("the arm64 slice has no code signature: arm64 macOS will not load it".into()),
            Ok(_) => {}
        }
    }
    if !f.debug_sections.is_empty() {
        out.push(format!(
            "has debug sections {:?} (not stripped)",
            f.debug_sections
        ));
    }
    out
}

#[test]
fn win64_binaries_are_x86_64_dlls_with_the_fmi_exports_and_only_windows_7_system_imports() {
    for (fmu, id) in fmus() {
        let bytes = entry(&fmu, &format!("binaries/win64/{id}.dll"));
        let facts = read_pe_facts(&bytes).expect("parse the DLL");
        println!(
            "{}: binaries/win64/{id}.dll {} bytes, {:?}, {} exports, imports {:?}",
            fmu.display(),
            bytes.len(),
            facts.arches,
            facts.exports[0].len(),
            facts.libraries[0]
        );
        assert!(
            !facts.libraries[0].is_empty() && !facts.exports[0].is_empty(),
            "no imports or exports read: the reader is broken"
        );
        let problems = pe_problems(&facts);
        assert!(
            problems.is_empty(),
            "binaries/win64/{id}.dll in {}:\n  {}",
            fmu.display(),
            problems.join("\n  ")
        );
    }
}

#[test]
fn darwin64_binaries_are_signed_universal_dylibs_with_the_fmi_exports_linking_only_system_libraries()
 {
    for (fmu, id) in fmus() {
        let bytes = entry(&fmu, &format!("binaries/darwin64/{id}.dylib"));
        let facts = read_macho_facts(&bytes).expect("parse the universal binary");
        println!(
            "{}: binaries/darwin64/{id}.dylib {} bytes, slices {:?}, {:?} exports, libraries \
             {:?}, macOS {:?}, signatures {:?}",
            fmu.display(),
            bytes.len(),
            facts.arches,
            facts.exports.iter().map(Vec::len).collect::<Vec<_>>(),
            facts.libraries,
            facts.min_os,
            facts.signature
        );
        let problems = macho_problems(&facts);
        assert!(
            problems.is_empty(),
            "binaries/darwin64/{id}.dylib in {}:\n  {}",
            fmu.display(),
            problems.join("\n  ")
        );
    }
}

#[test]
fn plant_fmu_with_three_platforms_is_under_2_mb() {
    let fmu = e2e::plant_fmu();
    let size = std::fs::metadata(&fmu).expect("stat the FMU").len();
    println!("{}: {size} bytes", fmu.display());
    for folder in ["linux64", "win64", "darwin64"] {
        let ext = match folder {
            "linux64" => "so",
            "win64" => "dll",
            _ => "dylib",
        };
        entry(&fmu, &format!("binaries/{folder}/{MODEL_IDENTIFIER}.{ext}"));
    }
    assert!(
        size < MAX_PLANT_FMU,
        "{}: {size} bytes, not under {MAX_PLANT_FMU}",
        fmu.display()
    );
}

#[test]
fn each_cross_check_rejects_what_it_should() {
    let all: Vec<String> = required_symbols().map(str::to_string).collect();
    let pe = CrossFacts {
        arches: vec![Architecture::X86_64],
        exports: vec![all.clone()],
        libraries: vec![vec!["KERNEL32.dll".into(), "msvcrt.dll".into()]],
        ..CrossFacts::default()
    };
    assert_eq!(pe_problems(&pe), Vec::<String>::new());
    let mut f = pe.clone();
    f.arches = vec![Architecture::Aarch64];
    assert!(pe_problems(&f)[0].contains("x86_64"));
    let mut f = pe.clone();
    f.exports[0].retain(|e| e != "fmi2DoStep");
    assert!(pe_problems(&f)[0].contains("fmi2DoStep"));
    let mut f = pe.clone();
    f.libraries[0].push("bcryptprimitives.dll".into());
    assert!(pe_problems(&f)[0].contains("Windows 10"));
    let mut f = pe.clone();
    f.libraries[0].push("libgcc_s_seh-1.dll".into());
    assert!(pe_problems(&f)[0].contains("libgcc_s_seh-1.dll"));
    let mut f = pe.clone();
    f.debug_sections.push(".debug_info".into());
    assert!(pe_problems(&f)[0].contains(".debug_info"));

    let macho = CrossFacts {
        arches: vec![Architecture::X86_64, Architecture::Aarch64],
        exports: vec![all.clone(), all],
        libraries: vec![vec![LIB_SYSTEM.into()], vec![LIB_SYSTEM.into()]],
        min_os: vec![[10, 12], [11, 0]],
        signature: vec![Ok(false), Ok(true)],
        ..CrossFacts::default()
    };
    assert_eq!(macho_problems(&macho), Vec::<String>::new());
    let mut f = macho.clone();
    f.arches.pop();
    f.exports.pop();
    assert!(macho_problems(&f)[0].contains("x86_64 and arm64"));
    let mut f = macho.clone();
    f.exports[1].retain(|e| e != "fmi2Instantiate");
    assert!(macho_problems(&f)[0].contains("fmi2Instantiate"));
    let mut f = macho.clone();
    f.libraries[0].push("/usr/lib/libc++.1.dylib".into());
    assert!(macho_problems(&f)[0].contains("libc++"));
    let mut f = macho.clone();
    f.libraries[1].push("/usr/lib/libiconv.2.dylib".into());
    assert_eq!(macho_problems(&f), Vec::<String>::new());
    let mut f = macho.clone();
    f.min_os[1] = [13, 0];
    assert!(macho_problems(&f)[0].contains("macOS 13.0"));
    let mut f = macho.clone();
    f.signature[1] = Err("page 3 does not match".into());
    assert!(macho_problems(&f)[0].contains("page 3"));
    let mut f = macho.clone();
    f.signature[1] = Ok(false);
    assert!(macho_problems(&f)[0].contains("no code signature"));
}

/// The signature check itself: a signed slice passes, one changed byte after signing fails.
#[test]
fn code_signature_check_sees_a_changed_page() {
    let fmu = e2e::plant_fmu();
    let bytes = entry(&fmu, &format!("binaries/darwin64/{MODEL_IDENTIFIER}.dylib"));
    let facts = read_macho_facts(&bytes).expect("parse the universal binary");
    let arm = facts
        .arches
        .iter()
        .position(|a| *a == Architecture::Aarch64)
        .expect("an arm64 slice");
    let (off, size) = fat_slices(&bytes).expect("universal binary")[arm];
    let mut slice = bytes[off..off + size].to_vec();
    assert_eq!(
        check_signature(&slice),
        Ok(true),
        "the arm64 slice is signed"
    );
    // A byte in the middle of the code (well before the signature).
    slice[size / 3] ^= 1;
    let err = check_signature(&slice).unwrap_err();
    assert!(err.contains("does not match"), "{err}");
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
