//! Compiles the C half of the FMI logger bridge (`src/fmi/logger.c`): the FMI 2.0 logger
//! callback is variadic, which stable Rust cannot define.

fn main() {
    println!("cargo:rerun-if-changed=src/fmi/logger.c");
    println!("cargo:rerun-if-changed=../fmi2-sys/include");
    cc::Build::new()
        .file("src/fmi/logger.c")
        .include("../fmi2-sys/include")
        .warnings(true)
        .compile("hess_fmi2_logger");
}
