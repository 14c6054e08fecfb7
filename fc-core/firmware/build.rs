//! Puts `memory.x` where cortex-m-rt's linker script finds it, and names the tables the firmware
//! embeds (`FC_TABLES`, the `tables.bin` of `gen design`).
use std::path::PathBuf;

fn main() {
    let out = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    std::fs::copy("memory.x", out.join("memory.x")).expect("memory.x is beside build.rs");
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory.x");
    println!("cargo:rerun-if-env-changed=FC_TABLES");
    match std::env::var("FC_TABLES") {
        Ok(path) => println!("cargo:rerun-if-changed={path}"),
        Err(_) => panic!("set FC_TABLES to the tables.bin to embed (tests/cross.sh does)"),
    }
}
