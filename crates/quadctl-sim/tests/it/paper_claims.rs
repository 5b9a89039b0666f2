//! The claims of Section 5 that the errata analysis says hold, per preset, as closed-loop
//! assertions, and the ones it says fail, failing for the stated reason.

use crate::common;
use common::max3;
use quadctl_sim::TimeSeries;
use quadctl_sim::config::Scenario;

/// Over 8–19 s (attitude converged, away from the low-pass end effects), the equivalent
/// (low-passed) torque of a run against the inverse dynamics of the reference,
/// `τ* = Jω̇_d − (Jω_d)×ω_d − N(ω_d) − τ_d` (computed by `check::demand_series` from the scenario,
/// not from the run), to 0.02 N·m per axis; returns the peaks of τ_lp, the deviations, and the
/// deviation of u_lp from `u* = (mg + m z̈_d + k_z ż_d − d_z)/(cosθ_d cosφ_d)`.
fn equivalent_vs_inverse_dynamics(ts: &TimeSeries, sc: &Scenario) -> ([f64; 3], [f64; 3], f64) {
    let demand = quadctl_sim::check::demand_series(sc, 1e-3).unwrap();
    let t = ts.get("t");
    let (mut peak, mut dev, mut dev_u) = ([0.0f64; 3], [0.0f64; 3], 0.0f64);
    for (i, &ti) in t.iter().enumerate() {
        if !(8.0..=19.0).contains(&ti) {
            continue;
        }
        let d = &demand[i];
        assert!((d.t_s - ti).abs() < 1e-9, "grids differ");
        for k in 0..3 {
            let lp = ts.get(&format!("tau{}_lp", k + 1))[i];
            dev[k] = dev[k].max((lp - d.torque_nm[k]).abs());
            peak[k] = peak[k].max(lp.abs());
        }
        dev_u = dev_u.max((ts.get("u_lp")[i] - d.thrust_n).abs());
    }
    eprintln!(
        "{}: equivalent torque peak {peak:?}, max |τ_lp − τ*| {dev:?}, max |u_lp − u*| {dev_u}",
        sc.name
    );
    assert!(
        dev.iter().all(|d| *d < 0.02),
        "{}: τ_lp departs from the inverse dynamics τ*: {dev:?}",
        sc.name
    );
    (peak, dev, dev_u)
}

#[test]
fn literal_preset() {
    let (ts, m, out) = common::run(&common::scenario("xian2015-literal", &[]));
    assert!(out.error.is_none(), "{:?}", out.error);
    // Attitude claims hold.
    assert!(m.t_settle_e0_0p99_s.unwrap() < 1.0);
    assert!(m.t_settle_ev_inf_1em2_s.unwrap() < 10.0);
    // After the p(0) = 0 kick the rate is the paper's ≈ 18°/s.
    let after = max3(m.omega_max_abs_after_deg_s);
    assert!((after - 18.0).abs() < 0.25 * 18.0, "{after}");
    // The kick itself: rotor thrusts of hundreds of newtons (errata: −30 … +570 N asked).
    assert!(
        m.rotor_range_n[1] > 400.0 && m.rotor_range_n[0] < -100.0,
        "{:?}",
        m.rotor_range_n
    );
    // k1z = 3 N < mg: an altitude offset near e_z* = 1.16 m, e_z never converges.
    assert!(m.t_settle_ez_5cm_s.is_none());
    assert!(
        (m.ez_mean_window_m - 1.16).abs() < 0.1,
        "{}",
        m.ez_mean_window_m
    );
    // NN bounded by what (38) implies (Σ T_i/ε1 = 62) and not growing.
    assert!(max3(m.nhat_max_abs) < 62.0);
    assert!(max3(m.nhat_max_abs_window) < max3(m.nhat_max_abs_before_window));
    equivalent_vs_inverse_dynamics(&ts, &common::scenario("xian2015-literal", &[]));
}

#[test]
fn corrected_preset() {
    let (ts, m, out) = common::run(&common::scenario("xian2015-corrected", &[]));
    assert!(out.error.is_none());
    equivalent_vs_inverse_dynamics(&ts, &common::scenario("xian2015-corrected", &[]));
    // With (82) satisfied, e_z → 0; the window residual is O(h).
    assert!(m.t_settle_ez_5cm_s.unwrap() < 8.0);
    assert!(m.ez_rms_window_m < 2e-3, "{}", m.ez_rms_window_m);
    assert!(m.t_settle_ev_inf_1em2_s.unwrap() < 10.0);
}

#[test]
fn best_match_preset() {
    let (ts, m, out) = common::run(&common::scenario("xian2015", &[]));
    assert!(out.error.is_none());
    assert!(m.t_settle_e0_0p99_s.unwrap() < 1.0);
    assert!(m.t_settle_ev_inf_1em2_s.unwrap() < 10.0);
    let wmax = max3(m.omega_max_abs_deg_s);
    assert!((wmax - 18.0).abs() < 0.25 * 18.0, "max |ω| = {wmax}°/s");
    // e_z → 0, but not in < 1 s: on e_z + e_fz = 0, ë + 2ė + 3e = 0 fixes a ≈ 1 s time constant.
    let tz = m.t_settle_ez_5cm_s.unwrap();
    assert!(tz > 2.0 && tz < 8.0, "{tz}");
    assert!(m.ez_rms_window_m < 1e-3);
    // Raw τ chatters with amplitude ≈ 2K1 = 2 N·m. The equivalent (low-passed) torque, once the
    // attitude has converged (t ≥ 8 s), is the inverse dynamics of the reference,
    // τ* = J ω̇_d − (J ω_d) × ω_d − N(ω_d) − τ_d: 0.58 N·m on axes 1, 2 and 0.95 N·m on axis 3
    // (J33 = 2.5), so "τ < 1 N·m" is narrow for any controller that tracks this reference. Low-
    // passed from the full-rate signal the ripple left is ≤ 0.01 N·m (0.2 N·m when the 1 kHz
    // samples were low-passed: aliasing).
    assert!(max3(m.tau_max_abs_settled_nm) > 1.8);
    let (peak, _, dev_u) = equivalent_vs_inverse_dynamics(&ts, &common::scenario("xian2015", &[]));
    assert!(peak[0] < 1.0 && peak[1] < 1.0 && peak[2] < 1.0, "{peak:?}");
    assert!(dev_u < 0.1, "u_lp departs from u*: {dev_u}");
    // Rotor thrusts: low-passed within 0 … 15 N once settled.
    assert!(
        m.rotor_lp_range_settled_n[0] > 0.0 && m.rotor_lp_range_settled_n[1] < 15.0,
        "{:?}",
        m.rotor_lp_range_settled_n
    );
    // Chattering: the held sgn switches at hundreds of Hz in steady state.
    assert!(
        m.switch_rate_hz_window.iter().all(|r| *r > 50.0),
        "{:?}",
        m.switch_rate_hz_window
    );
    assert!(max3(m.nhat_max_abs) < 5.0);
}
