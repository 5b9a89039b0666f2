//! The claims of Section 5 that the errata analysis says hold, per preset, as closed-loop
//! assertions, and the ones it says fail, failing for the stated reason.

mod common;
use common::max3;

#[test]
fn literal_preset() {
    let (_, m, out) = common::run(&common::scenario("xian2015-literal", &[]));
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
    // NN bounded.
    assert!(max3(m.nhat_max_abs).is_finite() && max3(m.nhat_max_abs_window) < max3(m.nhat_max_abs));
}

#[test]
fn corrected_preset() {
    let (_, m, out) = common::run(&common::scenario("xian2015-corrected", &[]));
    assert!(out.error.is_none());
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
    // τ* = J ω̇_d − (J ω_d) × ω_d − N(ω_d) − τ_d: ≈ 0.6 N·m on axes 1, 2 but ≈ 1.0 N·m on axis 3
    // (J33 = 2.5), so "τ < 1 N·m" is marginal for any controller that tracks this reference. The
    // low-pass keeps a ripple of the irregular switching (measured ≤ 0.21 N·m).
    assert!(max3(m.tau_max_abs_settled_nm) > 1.8);
    let sc = common::scenario("xian2015", &[]);
    let sim = sc.build().unwrap();
    use quadctl_sim::reference::AttitudeReference;
    let t = ts.get("t");
    let j = [1.25, 1.25, 2.5];
    let (mut peak, mut dev) = ([0.0f64; 3], [0.0f64; 3]);
    for i in (0..t.len()).filter(|&i| t[i] >= 8.0 && t[i] <= 19.0) {
        let wd = sim.attitude_ref.omega_d(t[i]);
        let wdd = sim.attitude_ref.omega_d_dot(t[i]);
        let jw = nalgebra::Vector3::new(j[0] * wd.x, j[1] * wd.y, j[2] * wd.z);
        let gyro = jw.cross(&wd);
        let n = sim.plant.damping_moment(&wd);
        for k in 0..3 {
            let star = j[k] * wdd[k] - gyro[k] - n[k] - ts.get(&format!("taud{}", k + 1))[i];
            let lp = ts.get(&format!("tau{}_lp", k + 1))[i];
            dev[k] = dev[k].max((lp - star).abs());
            peak[k] = peak[k].max(lp.abs());
        }
    }
    eprintln!("equivalent torque: peak {peak:?}, max deviation from τ* {dev:?}");
    assert!(
        dev.iter().all(|d| *d < 0.02),
        "τ_lp departs from the inverse dynamics τ*: {dev:?}"
    );
    assert!(peak[0] < 1.0 && peak[1] < 1.0 && peak[2] < 1.1, "{peak:?}");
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
