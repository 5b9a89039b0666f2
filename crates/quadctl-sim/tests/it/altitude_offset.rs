//! The literal preset has no integral action and k1z = 3 N < mg: its hover equilibrium of
//! (66), (70), (79) has e_z* = (mg − k1z)/(1 + k2z(k2z+1)/(k2z+3)) (errata analysis).

use crate::common;

/// Hover at a constant 2 m with no altitude disturbance, long enough to settle.
const HOVER: &[&str] = &[
    "disturbance.force_z_n={kind=\"zero\"}",
    "reference.altitude={kind=\"constant\",z_m=2.0}",
    "sim.t_final_s=15",
];

#[test]
fn literal_offset_matches_equilibrium() {
    let sc = common::scenario("xian2015-literal", HOVER);
    let (ts, _, out) = common::run(&sc);
    assert!(out.error.is_none());
    let (mg, k1z, k2z): (f64, f64, f64) = (2.0 * 9.81, 3.0, 15.0);
    let expect = (mg - k1z) / (1.0 + k2z * (k2z + 1.0) / (k2z + 3.0));
    assert!((expect - 1.1595).abs() < 1e-3);
    let t = ts.get("t");
    let ez = ts.get("e_z");
    let tail: Vec<f64> = (0..t.len())
        .filter(|&i| t[i] >= 12.0)
        .map(|i| ez[i])
        .collect();
    let mean = tail.iter().sum::<f64>() / tail.len() as f64;
    let spread = tail.iter().fold(0.0f64, |m, v| m.max((v - mean).abs()));
    assert!(
        (mean - expect).abs() < 2e-3 * expect,
        "mean e_z = {mean}, e_z* = {expect}"
    );
    assert!(spread < 1e-3, "e_z not settled: spread {spread}");
}

#[test]
fn gravity_feed_forward_removes_the_offset() {
    let sc = common::scenario("xian2015", HOVER);
    let (_, m, _) = common::run(&sc);
    assert!(
        m.ez_mean_window_m.abs() < 1e-3,
        "mean e_z = {}",
        m.ez_mean_window_m
    );
}
