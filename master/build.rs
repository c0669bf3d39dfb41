//! Compiles the C side of the logger callback: FMI 2.0's `fmi2CallbackLogger` is variadic
//! (printf-style), which stable Rust cannot define, so a C function takes the arguments,
//! formats them with `vsnprintf` and hands the text to Rust.

fn main() {
    println!("cargo:rerun-if-changed=src/logger.c");
    cc::Build::new()
        .file("src/logger.c")
        .warnings(true)
        .compile("gearphase_master_logger");
}
