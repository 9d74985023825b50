// Compiles the C logger the tests hand to FMUs: FMI's logger is variadic, which stable Rust
// cannot define, so a few lines of C format the message and pass it on to Rust.
fn main() {
    println!("cargo:rerun-if-changed=support/capture_logger.c");
    cc::Build::new()
        .file("support/capture_logger.c")
        .include("../fmi2-sys/include")
        .compile("capture_logger");
}
