//! Identities of the quaternion algebra in the paper's conventions, and of the mixer.

use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;
use quadctl_core::quat::{angular_velocity_error, attitude_error, b_v, rotation_error, skew};
use quadctl_core::{Command, QuadMixer, Quat, RotorLimits, SaturationPolicy};

fn unit_quat() -> impl Strategy<Value = Quat<f64>> {
    // Uniform on S³ via normalised Gaussians (approximated by 4 bounded uniforms, rejected near 0).
    (-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64)
        .prop_filter("non-degenerate", |(a, b, c, d)| {
            a * a + b * b + c * c + d * d > 1e-3
        })
        .prop_map(|(a, b, c, d)| Quat::new(a, b, c, d).normalized().unwrap())
}

fn vec3(r: f64) -> impl Strategy<Value = Vector3<f64>> {
    (-r..r, -r..r, -r..r).prop_map(|(a, b, c)| Vector3::new(a, b, c))
}

fn close(a: &Matrix3<f64>, b: &Matrix3<f64>, tol: f64) -> bool {
    (a - b).abs().max() < tol
}

proptest! {
    /// (9): the error quaternion is a unit quaternion, and it equals q_d* ⊗ q.
    #[test]
    fn error_is_unit_and_a_product(q in unit_quat(), qd in unit_quat()) {
        let e = attitude_error(&q, &qd);
        prop_assert!((e.norm_squared() - 1.0).abs() < 1e-12);
        let p = qd.conj() * q;
        prop_assert!((p.w - e.w).abs() < 1e-12 && (p.v - e.v).norm() < 1e-12);
    }

    /// (10): R(q) R(q_d)ᵀ = R(e_q).
    #[test]
    fn rotation_error_identity(q in unit_quat(), qd in unit_quat()) {
        let e = attitude_error(&q, &qd);
        prop_assert!(close(&(q.rotation_matrix() * qd.rotation_matrix().transpose()), &rotation_error(&e), 1e-12));
    }

    /// R(q) of (3) is a rotation (orthogonal, det 1) and maps inertial to body: R(a ⊗ b) = R(b) R(a).
    #[test]
    fn rotation_matrix_is_inertial_to_body(a in unit_quat(), b in unit_quat()) {
        let r = a.rotation_matrix();
        prop_assert!(close(&(r * r.transpose()), &Matrix3::identity(), 1e-12));
        prop_assert!((r.determinant() - 1.0).abs() < 1e-12);
        prop_assert!(close(&(a * b).rotation_matrix(), &(b.rotation_matrix() * a.rotation_matrix()), 1e-12));
    }

    /// (24): det(B_ev) = e0 for a unit error quaternion.
    #[test]
    fn det_bev_is_e0(q in unit_quat(), qd in unit_quat()) {
        let e = attitude_error(&q, &qd);
        prop_assert!((b_v(&e).determinant() - e.w).abs() < 1e-12);
    }

    /// (23) without inverse: τ = 2 B_evᵀ τ_eq = 2(e0 τ_eq − e_v × τ_eq), and τ_eq = ½ B_ev⁻ᵀ τ.
    #[test]
    fn torque_map(q in unit_quat(), qd in unit_quat(), teq in vec3(10.0)) {
        let e = attitude_error(&q, &qd);
        prop_assume!(e.w.abs() > 1e-3);
        let bev = b_v(&e);
        let explicit = bev.transpose() * teq * 2.0;
        let formula = (teq * e.w - e.v.cross(&teq)) * 2.0;
        prop_assert!((explicit - formula).norm() < 1e-10);
        let back = bev.transpose().try_inverse().unwrap() * formula * 0.5;
        prop_assert!((back - teq).norm() < 1e-8 * (1.0 + teq.norm()) / e.w.abs());
    }

    /// (4)/(5): q̇ = ½B(q)ω is the Hamilton product ½ q ⊗ [0, ω], and Ṙ = −S(ω) R.
    #[test]
    fn kinematics(q in unit_quat(), w in vec3(5.0)) {
        let qdot = q.kinematics(&w);
        let prod = (q * Quat { w: 0.0, v: w }).scale(0.5);
        prop_assert!((qdot.w - prod.w).abs() < 1e-12 && (qdot.v - prod.v).norm() < 1e-12);
        let b = q.b_matrix() * w * 0.5;
        prop_assert!((b[0] - qdot.w).abs() < 1e-12 && (Vector3::new(b[1], b[2], b[3]) - qdot.v).norm() < 1e-12);
        let h = 1e-6;
        let rdot = (q.add_scaled(h, &qdot).rotation_matrix() - q.add_scaled(-h, &qdot).rotation_matrix()) / (2.0 * h);
        prop_assert!(close(&rdot, &(-skew(&w) * q.rotation_matrix()), 1e-6));
    }

    /// (14): ė_v = ½ B_ev ω̃ with ω̃ of (12), checked by finite differences.
    #[test]
    fn error_kinematics(q in unit_quat(), qd in unit_quat(), w in vec3(2.0), wd in vec3(2.0)) {
        let h = 1e-6;
        let e = |s: f64| attitude_error(&q.add_scaled(s, &q.kinematics(&w)), &qd.add_scaled(s, &qd.kinematics(&wd)));
        let de = (e(h).v - e(-h).v) / (2.0 * h);
        let e0 = e(0.0);
        let wt = angular_velocity_error(&w, &e0, &wd);
        prop_assert!((de - b_v(&e0) * wt * 0.5).norm() < 1e-6);
    }

    /// Tilt factor: cosθ cosφ of the Euler angles (68) equals 1 − 2(q1² + q2²), and it is the
    /// inertial-z component of the body z axis.
    #[test]
    fn tilt_factor(q in unit_quat()) {
        let e = q.euler();
        prop_assert!((e.pitch_rad.cos() * e.roll_rad.cos() - q.tilt_factor()).abs() < 1e-9);
        prop_assert!((q.rotation_matrix()[(2, 2)] - q.tilt_factor()).abs() < 1e-12);
    }

    /// (94)/R11: f → (u, τ) → f round trip, and (u, τ) → f → (u, τ).
    #[test]
    fn mixer_round_trip(f in (0.0..20.0f64, 0.0..20.0f64, 0.0..20.0f64, 0.0..20.0f64), u in 0.0..50.0f64, t in vec3(3.0)) {
        let m = QuadMixer::new(0.2, 0.25).unwrap();
        let f = [f.0, f.1, f.2, f.3];
        let back = m.allocate(&m.wrench(&f));
        for i in 0..4 { prop_assert!((back[i] - f[i]).abs() < 1e-12); }
        let cmd = Command { thrust_n: u, torque_nm: t };
        let w = m.wrench(&m.allocate(&cmd));
        prop_assert!((w.thrust_n - u).abs() < 1e-12 && (w.torque_nm - t).norm() < 1e-12);
    }
}

proptest! {
    /// A limited allocation never leaves the limits, and when the unconstrained allocation fits
    /// it reproduces (u, τ) exactly. The thrust-first policy keeps u whenever 4·f_min ≤ u ≤ 4·f_max.
    #[test]
    fn limited_mixer(u in -10.0..80.0f64, t in vec3(6.0), lo in 0.0..2.0f64, span in 1.0..20.0f64, clip in proptest::bool::ANY) {
        let m = QuadMixer::new(0.2, 0.25).unwrap();
        let l = RotorLimits::new(lo, lo + span).unwrap();
        let policy = if clip { SaturationPolicy::Clip } else { SaturationPolicy::PreserveThrustRollPitch };
        let cmd = Command { thrust_n: u, torque_nm: t };
        let a = m.allocate_limited(&cmd, &l, policy);
        for f in a.rotor_n { prop_assert!(f >= l.f_min_n - 1e-12 && f <= l.f_max_n + 1e-12, "{f} outside [{}, {}]", l.f_min_n, l.f_max_n); }
        let free = m.allocate(&cmd);
        let fits = free.iter().all(|f| *f >= l.f_min_n && *f <= l.f_max_n);
        prop_assert_eq!(a.saturated, !fits);
        let w = m.wrench(&a.rotor_n);
        if fits {
            prop_assert!((w.thrust_n - u).abs() < 1e-12 && (w.torque_nm - t).norm() < 1e-12);
        } else if !clip && u >= 4.0 * l.f_min_n && u <= 4.0 * l.f_max_n {
            prop_assert!((w.thrust_n - u).abs() < 1e-9, "collective thrust not kept: {} vs {u}", w.thrust_n);
            // Roll/pitch keep their direction (one common scale factor).
            let (a_rp, b_rp) = (w.torque_nm.xy(), t.xy());
            prop_assert!((a_rp.x * b_rp.y - a_rp.y * b_rp.x).abs() < 1e-9 * (1.0 + b_rp.norm_squared()));
        }
    }
}

#[test]
fn mixer_rows_match_94() {
    let m = QuadMixer::new(0.2, 0.25).unwrap();
    // f1 alone: u = f1, τ1 = −l f1, τ2 = −l f1, τ3 = −c f1.
    let w = m.wrench(&[1.0, 0.0, 0.0, 0.0]);
    assert_eq!(
        (w.thrust_n, w.torque_nm.x, w.torque_nm.y, w.torque_nm.z),
        (1.0, -0.2, -0.2, -0.25)
    );
    // f3 alone: τ3 = −c f3 (R11), τ1 = τ2 = +l f3.
    let w = m.wrench(&[0.0, 0.0, 1.0, 0.0]);
    assert_eq!(
        (w.torque_nm.x, w.torque_nm.y, w.torque_nm.z),
        (0.2, 0.2, -0.25)
    );
    assert!(QuadMixer::new(0.0, 0.25).is_err());
}

#[test]
fn euler_of_known_rotations() {
    let roll = Quat::<f64>::from_axis_angle(&Vector3::x(), 0.3).euler();
    assert!(
        (roll.roll_rad - 0.3).abs() < 1e-12
            && roll.pitch_rad.abs() < 1e-12
            && roll.yaw_rad.abs() < 1e-12
    );
    let yaw = Quat::<f64>::from_axis_angle(&Vector3::z(), -1.0).euler();
    assert!((yaw.yaw_rad + 1.0).abs() < 1e-12);
    // atan2 keeps the roll beyond 90°, where arctan of (68) would fold it.
    let big = Quat::<f64>::from_axis_angle(&Vector3::x(), 2.5).euler();
    assert!((big.roll_rad - 2.5).abs() < 1e-12);
}
