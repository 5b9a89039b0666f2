//! Did-you-mean suggestions and the explained serde messages (`config::diagnose`).

use quadctl_sim::config::diagnose::{explain, suggest};

#[test]
fn suggestions() {
    let keys = ["k1", "k2", "k1z_n", "k2z", "nn_update_gain"];
    assert_eq!(suggest("k1z", keys), Some("k1z_n"));
    assert_eq!(suggest("simx", ["sim", "seed", "name"]), Some("sim"));
    assert_eq!(suggest("xian201", ["xian2015", "step"]), Some("xian2015"));
    assert_eq!(suggest("nn_updte_gain", keys), Some("nn_update_gain"));
    assert_eq!(suggest("zzzz", keys), None);
    assert_eq!(suggest("", keys), None);
}

#[test]
fn explanations() {
    let e = explain(
        "controller.k1z",
        "unknown field `k1z`, expected one of `k1`, `k2`, `k1z_n`",
        None,
    );
    assert_eq!(
        e,
        "at `controller.k1z`: unknown field `k1z`, expected one of `k1`, `k2`, `k1z_n`; did you mean `k1z_n`?"
    );
    let v: toml::Value = toml::from_str(
        "[reference.attitude]\nkind = \"x\"\namplitude_rad_s = [0.3, 0.3]\nphase_rad = [0.0, 0.0, 0.0]",
    )
    .unwrap();
    let e = explain(
        "reference",
        "at `attitude`: invalid length 2, expected an array of length 3",
        Some(&v),
    );
    assert_eq!(
        e,
        "at `reference.attitude.amplitude_rad_s`: invalid length 2, expected an array of length 3"
    );
    let e = explain(
        "controller.vbar[0]",
        "invalid type: sequence, expected variant identifier",
        None,
    );
    assert!(
        e.starts_with("at `controller.vbar`: expected a table naming its `kind`"),
        "{e}"
    );
    assert!(e.ends_with("found an array"), "{e}");
}
