//! q_d propagated with (7) inside the closed loop against the closed form of R3 over 0–20 s.

use crate::common;
use quadctl_sim::reference::xian2015_qd_closed_form;

#[test]
fn propagated_qd_matches_closed_form() {
    let sc = common::scenario("xian2015", &[]);
    let (ts, _, out) = common::run(&sc);
    assert!(out.error.is_none());
    let t = ts.get("t");
    assert!((t[t.len() - 1] - 20.0).abs() < 1e-9);
    let mut worst: f64 = 0.0;
    for (i, &ti) in t.iter().enumerate() {
        let c = xian2015_qd_closed_form(ti);
        for (k, name) in ["qd0", "qd1", "qd2", "qd3"].iter().enumerate() {
            worst = worst.max((ts.get(name)[i] - c.to_array()[k]).abs());
        }
    }
    assert!(worst < 1e-10, "max |q_d − closed form| = {worst:e}");
}

#[test]
fn altitude_reference_is_c1_and_matches_r9_r10() {
    use quadctl_sim::reference::{AltitudeRef, AltitudeReference};
    let r = AltitudeRef::Xian2015 {
        a1_m: 2.0,
        a2_m: 0.5,
        rise_time_s: 8.0,
        omega_r_s: 3.0 * std::f64::consts::PI,
    };
    assert_eq!(r.at(0.0).z_m, 0.0); // R9: starts at 0, not −2 m
    let (a, b) = (r.at(8.0 - 1e-9), r.at(8.0));
    assert!((a.z_m - b.z_m).abs() < 1e-8 && (a.zdot_m_s - b.zdot_m_s).abs() < 1e-8);
    // R10: angular frequency 2π/ω_r = 2/3 rad/s after T_r: period 3π s.
    let p = 3.0 * std::f64::consts::PI;
    assert!(
        (r.at(8.0 + p).z_m - 2.0).abs() < 1e-12 && (r.at(8.0 + p / 2.0).z_m - 1.5).abs() < 1e-12
    );
}
