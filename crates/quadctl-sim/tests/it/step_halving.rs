//! Residual steady errors are O(h): halving the RK4 step about halves them (errata).

use crate::common;

fn residuals(h: &str) -> (f64, f64) {
    let sc = common::scenario(
        "xian2015",
        &[&format!("sim.step_s={h}"), "sim.record_rate_hz=500"],
    );
    let (_, m, out) = common::run(&sc);
    assert!(out.error.is_none());
    (m.ev_norm_rms_window, m.ez_rms_window_m)
}

#[test]
fn residuals_halve_with_the_step() {
    let (ev1, ez1) = residuals("2e-4");
    let (ev2, ez2) = residuals("1e-4");
    let (rv, rz) = (ev1 / ev2, ez1 / ez2);
    assert!(
        (1.5..2.7).contains(&rv),
        "e_v RMS ratio {rv} ({ev1:e} → {ev2:e})"
    );
    assert!(
        (1.5..2.7).contains(&rz),
        "e_z RMS ratio {rz} ({ez1:e} → {ez2:e})"
    );
}

/// The equivalent control converges in h like the states: halving the step moves τ_lp and u_lp
/// by little (the old decimated low-pass moved by ≈ 1.2 N·m while the states moved by 1e-3).
#[test]
fn equivalent_control_converges_with_the_step() {
    let run = |h: &str| {
        let sc = common::scenario("xian2015", &[&format!("sim.step_s={h}")]);
        common::run(&sc).0
    };
    let (a, b) = (run("1e-4"), run("5e-5"));
    let t = a.get("t");
    assert_eq!(t.len(), b.get("t").len());
    let mut dev = [0.0f64; 4];
    for (i, &ti) in t.iter().enumerate() {
        if !(0.4..=19.6).contains(&ti) {
            continue;
        }
        for (k, c) in ["tau1_lp", "tau2_lp", "tau3_lp", "u_lp"].iter().enumerate() {
            dev[k] = dev[k].max((a.get(c)[i] - b.get(c)[i]).abs());
        }
    }
    eprintln!(
        "h = 1e-4 vs 5e-5: max |Δτ_lp| {:?} N·m, |Δu_lp| {} N",
        &dev[..3],
        dev[3]
    );
    assert!(dev[..3].iter().all(|d| *d < 0.01), "{dev:?}");
    assert!(dev[3] < 0.03, "{dev:?}");
}
