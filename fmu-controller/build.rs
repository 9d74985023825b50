// The controller links code with process-lifetime statics it cannot free (Clarabel's
// lazy_static tables, the variable table built on first use). An importer that dlcloses the
// library would lose that memory (valgrind: "definitely lost"); marked `nodelete`, the library
// stays mapped after dlclose and its statics stay reachable. `-z` is an ELF linker option:
// mingw-w64's ld (win64 DLL) and Apple's ld64 (darwin64 dylib) do not know it.
fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    let os = std::env::var("CARGO_CFG_TARGET_OS").unwrap_or_default();
    if !matches!(os.as_str(), "windows" | "macos") {
        println!("cargo:rustc-cdylib-link-arg=-Wl,-z,nodelete");
    }
}
