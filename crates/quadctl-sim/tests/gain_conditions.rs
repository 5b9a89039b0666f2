//! `quadctl check` (issue #5): the paper's condition (82) on the printed gains, against the
//! bounds the errata analysis derived (≈ 27.8 N; ≈ 8.4 N with the m̂g feed-forward).

mod common;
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
    // n_d = Jω̇_d + … and ½τ_d are both ≈ sin t: per axis ‖τ̄_d‖∞ ≈ |J_ii·0.3 − 0.1|.
    let c = check(&common::scenario("xian2015", &[])).unwrap();
    assert!((c[1].sup - (1.25 * 0.3 - 0.1)).abs() < 0.01, "{}", c[1].sup);
    assert!((c[3].sup - (2.5 * 0.3 - 0.1)).abs() < 0.01, "{}", c[3].sup);
    // The printed K1 = 5 covers it; the best-match preset's K1 = 1 does not on axis 3.
    assert!(
        check(&common::scenario("xian2015-literal", &[])).unwrap()[1..]
            .iter()
            .all(|c| c.holds)
    );
    assert!(c[1].holds && !c[3].holds);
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
