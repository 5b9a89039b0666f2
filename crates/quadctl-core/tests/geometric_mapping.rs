//! Lee et al.'s SO(3) conventions mapped to this paper's (issue #4): the same physical rotation
//! both ways, `e_R = 2 e0 e_v`, `e_Ω = ω̃`.

use nalgebra::Vector3;
use proptest::prelude::*;
use quadctl_core::Quat;
use quadctl_core::baseline::geometric::lee_errors;
use quadctl_core::quat::{angular_velocity_error, attitude_error};

fn unit_quat() -> impl Strategy<Value = Quat<f64>> {
    (-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64)
        .prop_filter("non-degenerate", |(a, b, c, d)| {
            a * a + b * b + c * c + d * d > 1e-3
        })
        .prop_map(|(a, b, c, d)| Quat::new(a, b, c, d).normalized().unwrap())
}

fn vec3() -> impl Strategy<Value = Vector3<f64>> {
    (-3.0..3.0f64, -3.0..3.0f64, -3.0..3.0f64).prop_map(|(a, b, c)| Vector3::new(a, b, c))
}

proptest! {
    /// Lee's R (body → inertial) is R(q)ᵀ: it rotates a body vector by q ⊗ v ⊗ q*, and undoes R(q).
    #[test]
    fn same_physical_rotation(q in unit_quat(), v in vec3()) {
        let r_lee = q.rotation_matrix().transpose();
        let rotated = (q * Quat { w: 0.0, v } * q.conj()).v;
        prop_assert!((r_lee * v - rotated).norm() < 1e-12);
        prop_assert!((r_lee * q.rotation_matrix() * v - v).norm() < 1e-12);
    }

    #[test]
    fn lee_errors_are_the_paper_errors(q in unit_quat(), qd in unit_quat(), w in vec3(), wd in vec3()) {
        let (e_r, e_w) = lee_errors(&q, &qd, &w, &wd);
        let e = attitude_error(&q, &qd);
        prop_assert!((e_r - e.v * (2.0 * e.w)).norm() < 1e-12, "e_R = {e_r:?}, 2 e0 e_v = {:?}", e.v * (2.0 * e.w));
        prop_assert!((e_w - angular_velocity_error(&w, &e, &wd)).norm() < 1e-12);
    }
}

#[test]
fn small_rotation_error_is_the_angle() {
    // Body rolled by 0.01 rad relative to the desired frame: e_R ≈ (0.01, 0, 0), e_v ≈ (0.005, 0, 0).
    let qd = Quat::from_axis_angle(&Vector3::new(0.0, 0.0, 1.0), 0.7);
    let q = qd * Quat::from_axis_angle(&Vector3::x(), 0.01);
    let (e_r, _) = lee_errors(&q, &qd, &Vector3::zeros(), &Vector3::zeros());
    assert!(
        (e_r - Vector3::new(0.01, 0.0, 0.0)).norm() < 1e-6,
        "{e_r:?}"
    );
}
