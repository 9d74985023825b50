// The controller links code with process-lifetime statics it cannot free (Clarabel's
// lazy_static tables, the variable table built on first use). An importer that dlcloses the
// library would lose that memory (valgrind: "definitely lost"); marked `nodelete`, the library
// stays mapped after dlclose and its statics stay reachable.
fn main() {
    println!("cargo:rustc-cdylib-link-arg=-Wl,-z,nodelete");
}
