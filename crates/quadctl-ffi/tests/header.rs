//! `include/quadctl.h` is what cbindgen generates from the sources (CI runs this test): a
//! changed signature without a regenerated header fails here. `QUADCTL_BLESS=1` rewrites it.

use std::path::Path;

#[test]
fn the_committed_header_is_generated_from_the_sources() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(dir.join("cbindgen.toml")).expect("cbindgen.toml");
    let mut generated = Vec::new();
    cbindgen::Builder::new()
        .with_crate(dir)
        .with_config(config)
        .generate()
        .expect("cbindgen generates the header")
        .write(&mut generated);
    let generated = String::from_utf8(generated).unwrap();
    let path = dir.join("include/quadctl.h");
    if std::env::var_os("QUADCTL_BLESS").is_some() {
        std::fs::write(&path, &generated).unwrap();
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        committed == generated,
        "include/quadctl.h is out of date: run `QUADCTL_BLESS=1 cargo test -p quadctl-ffi --test \
         header` and commit it"
    );
    for f in [
        "quadctl_init_xian2015_f32",
        "quadctl_step_f64",
        "quadctl_error_message_f32",
        "quadctl_status_name",
        "quadctl_output_f32",
        "QUADCTL_CONTROLLER_F64_WORDS",
    ] {
        assert!(generated.contains(f), "{f} missing from the header");
    }
}
