//! `quadctl check` (issue #5): the paper's condition (82) on the printed gains, against the
//! bounds the errata analysis derived (≈ 27.8 N; ≈ 8.4 N with the m̂g feed-forward).

use crate::common;
use quadctl_sim::check::check;

#[test]
fn condition_82_on_the_presets() {
    let lit = check(&common::scenario("xian2015-literal", &[])).unwrap();
    let c82 = &lit[0];
    assert!(c82.name.starts_with("(82)"));
    assert!((c82.bound - 27.8).abs() < 0.1, "bound {}", c82.bound);
    assert!(!c82.holds && c82.gain == 3.0);
    assert!(c82.suggested > c82.bound && c82.suggested < 28.5);

    let cor = check(&common::scenario("xian2015-corrected", &[])).unwrap();
    assert!(
        cor[0].holds,
        "k1z = 28 N satisfies (82): margin {}",
        cor[0].margin
    );

    let ff = check(&common::scenario("xian2015", &[])).unwrap();
    assert!(
        (ff[0].bound - 8.4).abs() < 0.1,
        "bound with feed-forward {}",
        ff[0].bound
    );
    assert!(ff[0].holds);
}

#[test]
fn condition_46_desired_trajectory_part() {
    // R17: n_d = ½B_vd⁻ᵀN(ω_d) − ½Jω̇_d − ½S(ω_d)Jω_d. With ω_d = 0.3 cos t and τ_d = 0.2 sin t,
    // −½Jω̇_d = 0.15 J sin t and ½τ_d = 0.1 sin t add: ‖τ̄_di‖∞ ≈ ½(0.3 J_ii + 0.2), and the
    // bound (sup + sup of the rate, both ∝ sin t) ≈ [0.60, 0.60, 0.95] N·m (errata R17).
    let c = check(&common::scenario("xian2015", &[])).unwrap();
    assert!(
        (c[1].sup - 0.5 * (1.25 * 0.3 + 0.2)).abs() < 0.01,
        "{}",
        c[1].sup
    );
    assert!(
        (c[3].sup - 0.5 * (2.5 * 0.3 + 0.2)).abs() < 0.01,
        "{}",
        c[3].sup
    );
    for (i, want) in [(1, 0.60), (2, 0.60), (3, 0.95)] {
        assert!((c[i].bound - want).abs() < 0.01, "axis {i}: {}", c[i].bound);
    }
    // Both the printed K1 = 5 and the best-match preset's K1 = 1 satisfy it (axis 3 narrowly).
    assert!(
        check(&common::scenario("xian2015-literal", &[])).unwrap()[1..]
            .iter()
            .all(|c| c.holds)
    );
    assert!(c[1..].iter().all(|c| c.holds), "{c:?}");
    assert!(c[3].margin < 0.1);
    // No disturbance, no reference motion: nothing to dominate.
    let still = check(&common::scenario(
        "xian2015",
        &[
            "disturbance.torque_nm=[{kind=\"zero\"},{kind=\"zero\"},{kind=\"zero\"}]",
            "reference.attitude={kind=\"hold\",q_d=[1,0,0,0]}",
        ],
    ))
    .unwrap();
    assert!(still[1..].iter().all(|c| c.bound < 1e-12), "{still:?}");
}

/// Without damping and disturbances, τ̄_d of (42) at e_q = 1 is −½(Jω̇_d + S(ω_d)Jω_d) = −½τ*,
/// half the inverse dynamics of (1) along the reference — computed independently (cross product
/// of the plant equation, not (34)). The printed sign of (34) (+Jω̇_d + ½S(ω_d)Jω_d) fails this.
#[test]
fn condition_46_is_half_the_inverse_dynamics() {
    let sc = common::scenario(
        "xian2015",
        &[
            "disturbance.torque_nm=[{kind=\"zero\"},{kind=\"zero\"},{kind=\"zero\"}]",
            "plant.damping_g=[0,0,0,0,0,0]",
            "reference.attitude.amplitude_rad_s=[0.3,0.5,0.7]",
        ],
    );
    let c = check(&sc).unwrap();
    let d = quadctl_sim::check::demand(&sc, 0.0, sc.sim.t_final_s).unwrap();
    for i in 0..3 {
        let half = 0.5 * d.torque_max_abs_nm[i];
        assert!(
            (c[i + 1].sup - half).abs() < 1e-6 * half.max(1.0),
            "axis {}: (46) sup {} vs ½ max|τ*| {half}",
            i + 1,
            c[i + 1].sup
        );
    }
}

#[test]
fn check_needs_the_paper_controller() {
    let base = common::scenario("xian2015", &[]);
    let pd = quadctl_sim::compare::with_controller(&base, "pd-fullstate").unwrap();
    assert!(
        check(&pd)
            .unwrap_err()
            .to_string()
            .contains("controller.kind")
    );
}
