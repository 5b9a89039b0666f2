//! `crates/quadctl-ffi/include/quadctl.h` is what cbindgen generates from the sources (the README's
//! test command runs this): a changed signature without a regenerated header fails here.
//!
//! ```text
//! cargo run --manifest-path tools/header-check/Cargo.toml             # check (exit 1 if stale)
//! QUADCTL_BLESS=1 cargo run --manifest-path tools/header-check/Cargo.toml   # rewrite it
//! ```

use std::path::Path;
use std::process::ExitCode;

fn main() -> ExitCode {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../crates/quadctl-ffi");
    let config = cbindgen::Config::from_file(dir.join("cbindgen.toml")).expect("cbindgen.toml");
    let mut generated = Vec::new();
    cbindgen::Builder::new()
        .with_crate(&dir)
        .with_config(config)
        .generate()
        .expect("cbindgen generates the header")
        .write(&mut generated);
    let generated = String::from_utf8(generated).expect("the header is UTF-8");
    let path = dir.join("include/quadctl.h");
    if std::env::var_os("QUADCTL_BLESS").is_some() {
        std::fs::write(&path, &generated).expect("include/quadctl.h written");
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    if committed != generated {
        eprintln!(
            "crates/quadctl-ffi/include/quadctl.h is out of date: run `QUADCTL_BLESS=1 cargo run \
             --manifest-path tools/header-check/Cargo.toml` and commit it"
        );
        return ExitCode::FAILURE;
    }
    let missing: Vec<&str> = [
        "quadctl_init_xian2015_f32",
        "quadctl_step_f64",
        "quadctl_error_message_f32",
        "quadctl_status_name",
        "quadctl_output_f32",
        "QUADCTL_CONTROLLER_F64_WORDS",
    ]
    .into_iter()
    .filter(|f| !generated.contains(f))
    .collect();
    if !missing.is_empty() {
        eprintln!("missing from the header: {missing:?}");
        return ExitCode::FAILURE;
    }
    println!("include/quadctl.h is what cbindgen generates from crates/quadctl-ffi");
    ExitCode::SUCCESS
}
