//! Residual steady errors are O(h): halving the RK4 step about halves them (errata).

mod common;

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
