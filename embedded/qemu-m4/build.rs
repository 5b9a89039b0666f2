//! Turns the recorded inputs (`data/inputs.csv`, 16 values a tick, each the shortest decimal of
//! an f32) into a little-endian `f32` table in OUT_DIR, the same bytes for the firmware and the
//! host build. For the MCU it also puts `memory.x` on the linker's path.
use std::{env, fs, path::PathBuf};

fn f32_table(text: &str, what: &str) -> (Vec<u8>, usize) {
    let mut bytes = Vec::new();
    let mut rows = 0;
    for (i, line) in text.lines().enumerate() {
        if i == 0 || line.trim().is_empty() {
            continue;
        }
        rows += 1;
        for cell in line.split(',') {
            // Parsed as f32 directly (correctly rounded: the shortest decimal gives its f32 back).
            let v: f32 = cell
                .trim()
                .parse()
                .unwrap_or_else(|e| panic!("{what}: line {}: {cell:?}: {e}", i + 1));
            bytes.extend_from_slice(&v.to_le_bytes());
        }
    }
    (bytes, rows)
}

fn main() {
    let out = PathBuf::from(env::var_os("OUT_DIR").unwrap());
    let inputs = "data/inputs.csv";
    for f in [inputs, "memory.x", "build.rs"] {
        println!("cargo:rerun-if-changed={f}");
    }
    let (bytes, rows) = f32_table(&fs::read_to_string(inputs).unwrap(), inputs);
    assert_eq!(bytes.len(), rows * 16 * 4, "{inputs}: 16 columns a row");
    fs::write(out.join("inputs.bin"), bytes).unwrap();
    if env::var("CARGO_CFG_TARGET_OS").as_deref() == Ok("none") {
        fs::copy("memory.x", out.join("memory.x")).unwrap();
        println!("cargo:rustc-link-search={}", out.display());
    }
}
