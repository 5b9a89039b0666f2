//! The flat map of the position loop (`position::flat`), checked against independent facts:
//! the rotation it builds (b3 ∥ F, heading in the plane of x_c), finite differences of `q_d` and
//! `ω_d`, the kinematics (7) integrated with `ω_d`, and its lane form.

use quadctl_core::nalgebra::Vector3;
use quadctl_core::ode::rk4_step;
use quadctl_core::position::{FlatGuards, ForceJet, attitude_from_force};
use quadctl_core::scalar::{F64x4, gather, lane};
use quadctl_core::{ControlError, Quat};

/// A smooth force path (N) with its exact derivatives, tilting up to ≈ 35° and turning.
fn force(t: f64) -> ForceJet<f64> {
    let (a, w) = (6.0, [1.3, 0.7, 2.1]);
    let f = |k: usize, d: usize| {
        // a sin(w t + k) and its d-th derivative
        let ph = w[k] * t + k as f64;
        a * w[k].powi(d as i32)
            * match d % 4 {
                0 => ph.sin(),
                1 => ph.cos(),
                2 => -ph.sin(),
                _ => -ph.cos(),
            }
    };
    let v = |d: usize| Vector3::new(f(0, d), f(1, d), 0.5 * f(2, d));
    ForceJet {
        f_n: v(0) + Vector3::new(0.0, 0.0, 19.62),
        f_dot: v(1),
        f_ddot: v(2),
    }
}

/// Yaw turning through ±π and beyond (a full turn every ≈ 6 s).
fn yaw(t: f64) -> [f64; 3] {
    [
        1.05 * t + 0.8 * (0.9 * t).sin(),
        1.05 + 0.72 * (0.9 * t).cos(),
        -0.648 * (0.9 * t).sin(),
    ]
}

fn map(t: f64, near: &Quat<f64>) -> quadctl_core::position::FlatMap<f64> {
    attitude_from_force(&force(t), yaw(t), near)
}

fn qdist(a: &Quat<f64>, b: &Quat<f64>) -> f64 {
    let d = |s: f64| ((a.w - s * b.w).powi(2) + (a.v - b.v * s).norm_squared()).sqrt();
    d(1.0).min(d(-1.0))
}

#[test]
fn body_axes_round_trip_every_branch_and_take_the_near_hemisphere() {
    // Rotations whose largest Shepperd term is each of tr R, R11, R22, R33.
    let cases = [
        (Vector3::new(0.3, -0.2, 0.9), 0.4),
        (Vector3::new(1.0, 0.1, 0.0), 3.0),
        (Vector3::new(0.05, 1.0, 0.2), 2.9),
        (Vector3::new(0.1, -0.2, 1.0), 3.1),
        (Vector3::new(1.0, 1.0, 1.0), core::f64::consts::PI),
    ];
    for (axis, angle) in cases {
        let q = Quat::from_axis_angle(&axis.normalize(), angle);
        let rt = q.rotation_matrix().transpose(); // body → inertial: columns b1, b2, b3
        let (b1, b2, b3) = (
            rt.column(0).into(),
            rt.column(1).into(),
            rt.column(2).into(),
        );
        let got = Quat::from_body_axes(&b1, &b2, &b3, &q);
        assert!(
            qdist(&got, &q) < 2e-15,
            "{axis:?} {angle}: {got:?} vs {q:?}"
        );
        assert!(got.dot(&q) > 0.0);
        let flipped = Quat::from_body_axes(&b1, &b2, &b3, &q.scale(-1.0));
        assert!(flipped.dot(&q) < 0.0, "the hemisphere of `near`");
    }
}

#[test]
fn the_target_points_b3_along_f_and_heads_along_yaw() {
    for k in 0..400 {
        let t = k as f64 * 0.05;
        let m = map(t, &Quat::identity());
        let r = m.target.q_d.rotation_matrix(); // inertial → body
        let f = force(t).f_n;
        // R(q_d) F = ‖F‖ e3: the desired body z axis is along F.
        assert!(
            (r * f - Vector3::z() * f.norm()).norm() < 1e-13 * f.norm(),
            "t = {t}"
        );
        // b2 ⟂ x_c = (cos ψ, sin ψ, 0), and b1 has a positive component along x_c.
        let psi = yaw(t)[0];
        let xc = Vector3::new(psi.cos(), psi.sin(), 0.0);
        let (b1, b2) = (r.row(0).transpose(), r.row(1).transpose());
        assert!(b2.dot(&xc).abs() < 1e-14 && b1.dot(&xc) > 0.5, "t = {t}");
        assert!((m.target.q_d.norm() - 1.0).abs() < 1e-15);
    }
}

#[test]
fn omega_d_and_its_rate_are_the_derivatives_of_q_d() {
    let h = 1e-5;
    let mut worst = [0.0f64; 2];
    for k in 1..200 {
        let t = k as f64 * 0.1;
        let m0 = map(t, &Quat::identity());
        let near = m0.target.q_d;
        let (mp, mm) = (map(t + h, &near), map(t - h, &near));
        // (7): q̇_d = ½ B(q_d) ω_d, against a central difference of q_d.
        let qdot = (mp.target.q_d.add_scaled(-1.0, &mm.target.q_d)).scale(0.5 / h);
        let want = m0.target.q_d.kinematics(&m0.target.omega_d_rad_s);
        let e1 = (qdot.w - want.w).abs().max((qdot.v - want.v).amax());
        let wdot = (mp.target.omega_d_rad_s - mm.target.omega_d_rad_s) / (2.0 * h);
        let e2 = (wdot - m0.target.omega_d_dot_rad_s2).amax();
        worst = [worst[0].max(e1), worst[1].max(e2)];
    }
    eprintln!(
        "finite differences: q̇_d {:.1e}, ω̇_d {:.1e}",
        worst[0], worst[1]
    );
    // Central differences at h = 1e-5 are good to ≈ 1e-9 here; a wrong term is O(0.1).
    assert!(worst[0] < 1e-8 && worst[1] < 1e-7, "{worst:?}");
}

#[test]
fn integrating_the_kinematics_with_omega_d_reproduces_q_d() {
    // (7) integrated by RK4 (h = 1 ms, 20 s) from q_d(0) with ω_d(t) stays on q_d(t).
    let h = 1e-3;
    let mut q = map(0.0, &Quat::identity()).target.q_d;
    let mut worst: f64 = 0.0;
    for k in 0..20_000 {
        let t = k as f64 * h;
        q = rk4_step(&q, h, None, |s, x: &Quat<f64>| {
            let tt = s.time(t, h);
            Ok::<_, ()>(x.kinematics(&map(tt, x).target.omega_d_rad_s))
        })
        .unwrap();
        let want = map(t + h, &q).target.q_d;
        worst = worst.max(qdist(&q, &want));
    }
    eprintln!("(7) integrated: worst |q − q_d| {worst:.1e}");
    assert!(worst < 1e-9, "worst |q − q_d| = {worst:e}");
}

#[test]
fn the_lane_form_computes_each_lanes_scalar_bits() {
    let ts = [0.3, 2.7, 5.1, 11.9];
    let jets: Vec<_> = ts.iter().map(|&t| force(t)).collect();
    let g = |f: &dyn Fn(&ForceJet<f64>) -> Vector3<f64>| -> Vector3<F64x4> {
        Vector3::from_fn(|i, _| gather(|l| f(&jets[l])[i]))
    };
    let jet = ForceJet {
        f_n: g(&|j| j.f_n),
        f_dot: g(&|j| j.f_dot),
        f_ddot: g(&|j| j.f_ddot),
    };
    let yaw_l: [F64x4; 3] = core::array::from_fn(|i| gather(|l| yaw(ts[l])[i]));
    let near = Quat::identity().map(|x: f64| gather::<F64x4>(|_| x));
    let lanes = attitude_from_force(&jet, yaw_l, &near);
    for (l, &t) in ts.iter().enumerate() {
        let one = map(t, &Quat::identity());
        let got = lanes.target.map(|x| lane(x, l));
        assert_eq!(
            got.q_d.to_array().map(f64::to_bits),
            one.target.q_d.to_array().map(f64::to_bits)
        );
        assert_eq!(
            got.omega_d_rad_s.map(f64::to_bits),
            one.target.omega_d_rad_s.map(f64::to_bits)
        );
        assert_eq!(
            got.omega_d_dot_rad_s2.map(f64::to_bits),
            one.target.omega_d_dot_rad_s2.map(f64::to_bits)
        );
    }
}

#[test]
fn guards_stop_a_vanishing_a_downward_and_an_overtilted_force() {
    let g = FlatGuards {
        force_min_n: 1.0,
        cos_tilt_min: 0.5, // 60°
    };
    let jet = |f: Vector3<f64>| ForceJet {
        f_n: f,
        f_dot: Vector3::zeros(),
        f_ddot: Vector3::zeros(),
    };
    let at = |f| attitude_from_force(&jet(f), [0.0; 3], &Quat::identity()).check(&g);
    assert!(at(Vector3::new(0.0, 0.0, 19.6)).is_ok());
    assert!(matches!(
        at(Vector3::zeros()),
        Err(ControlError::ThrustDirection { .. })
    ));
    assert!(matches!(
        at(Vector3::new(0.0, 0.0, 0.5)),
        Err(ControlError::ThrustDirection { .. })
    ));
    assert!(matches!(
        at(Vector3::new(0.1, 0.0, -10.0)),
        Err(ControlError::TiltLimit { .. })
    ));
    // 61° from the vertical
    let a = 61f64.to_radians();
    assert!(matches!(
        at(Vector3::new(a.sin(), 0.0, a.cos()) * 10.0),
        Err(ControlError::TiltLimit { .. })
    ));
    let a = 59f64.to_radians();
    assert!(at(Vector3::new(a.sin(), 0.0, a.cos()) * 10.0).is_ok());
    // A NaN force is reported, not passed on.
    assert!(at(Vector3::new(f64::NAN, 0.0, 10.0)).is_err());
}

#[test]
fn the_position_force_in_lanes_is_each_lanes_scalar_force() {
    use quadctl_core::position::{FlatSample, OfbPositionParams, OfbPositionState};
    // 0.8 kg: a force scale r = 0.4 that the lanes must carry as the scalar loop does.
    let p = OfbPositionParams::<f64>::paper_like(0.8);
    let pl = OfbPositionParams::<F64x4> {
        k1_n: p.k1_n.map(|x| gather(|_| x)),
        k2: p.k2.map(|x| gather(|_| x)),
        mass_estimate_kg: gather(|_| p.mass_estimate_kg),
        gravity_m_s2: gather(|_| p.gravity_m_s2),
        command_filter_rad_s: gather(|_| p.command_filter_rad_s),
        command_filter_damping: gather(|_| p.command_filter_damping),
        lateral_switch: p.lateral_switch.map_phi(|x| gather(|_| x)),
        vertical_switch: p.vertical_switch.map_phi(|x| gather(|_| x)),
        guard_force_min_n: gather(|_| p.guard_force_min_n),
        guard_tilt_max_deg: gather(|_| p.guard_tilt_max_deg),
        guard_body_tilt_margin_deg: gather(|_| p.guard_body_tilt_margin_deg),
        force_scale: gather(|_| p.force_scale),
    };
    let v = |l: usize, s: f64| Vector3::new(0.3 * s - l as f64 * 0.1, -0.2 * s, 0.05 * l as f64);
    let state = |l: usize| OfbPositionState {
        e_f: v(l, 0.1),
        p_f: v(l, -2.0),
        f_c: v(l, 3.0),
        f_c_dot: v(l, -1.5),
    };
    let reference = |l: usize| {
        let mut r = FlatSample::hover(v(l, 1.0), 0.2);
        r.a_m_s2 = v(l, 0.7);
        r.j_m_s3 = v(l, -0.4);
        r.s_m_s4 = v(l, 0.9);
        r
    };
    let g3 = |f: &dyn Fn(usize) -> Vector3<f64>| -> Vector3<F64x4> {
        Vector3::from_fn(|i, _| gather(|l| f(l)[i]))
    };
    let xl = OfbPositionState {
        e_f: g3(&|l| state(l).e_f),
        p_f: g3(&|l| state(l).p_f),
        f_c: g3(&|l| state(l).f_c),
        f_c_dot: g3(&|l| state(l).f_c_dot),
    };
    let rl = FlatSample {
        p_m: g3(&|l| reference(l).p_m),
        v_m_s: g3(&|l| reference(l).v_m_s),
        a_m_s2: g3(&|l| reference(l).a_m_s2),
        j_m_s3: g3(&|l| reference(l).j_m_s3),
        s_m_s4: g3(&|l| reference(l).s_m_s4),
        yaw_rad: gather(|_| 0.2),
        yaw_rate_rad_s: gather(|_| 0.0),
        yaw_acc_rad_s2: gather(|_| 0.0),
    };
    let e = |l: usize| v(l, 0.02) * (1.0 - 2.0 * (l % 2) as f64);
    let el = g3(&e);
    let hl = pl.hold(&xl, &el);
    let out = pl.force(&xl, &el, &rl, &hl);
    for l in 0..4 {
        let h = p.hold(&state(l), &e(l));
        let one = p.force(&state(l), &e(l), &reference(l), &h);
        let bits = |v: Vector3<f64>| v.map(f64::to_bits);
        let ln = |v: &Vector3<F64x4>| v.map(|x| lane(x, l));
        assert_eq!(bits(ln(&out.force_n)), bits(one.force_n), "lane {l}");
        assert_eq!(bits(ln(&out.jet.f_ddot)), bits(one.jet.f_ddot), "lane {l}");
        assert_eq!(
            bits(ln(&out.derivative.p_f)),
            bits(one.derivative.p_f),
            "lane {l}"
        );
    }
}

#[test]
fn the_px4_cascade_clamps_and_freezes_its_integral() {
    use quadctl_core::Controller;
    use quadctl_core::baseline::px4::{Px4Cascade, Px4Params};
    use quadctl_core::baseline::se3::{FullPoseMeasurement, Se3Input};
    use quadctl_core::position::FlatSample;
    let p = Px4Params::px4_defaults(2.0, Vector3::new(1.25, 1.25, 2.5));
    let law = Px4Cascade::new(p).unwrap();
    let mut reference = FlatSample::hover(Vector3::new(0.0, 0.0, 1.0), 0.0);
    reference.v_m_s.z = 0.5; // the vehicle lags: the z integral grows
    let input = Se3Input {
        meas: FullPoseMeasurement {
            q: Quat::identity(),
            omega_rad_s: Vector3::zeros(),
            p_m: Vector3::new(0.0, 0.0, 1.0),
            v_m_s: Vector3::zeros(),
        },
        reference,
    };
    let pre = law.prepare(&input).unwrap();
    // Below its clamp the z integral integrates K_i e_v = 2 × 0.5; x and y see no error.
    let x = Vector3::new(0.0, 0.0, 1.0);
    let e = law.eval_prepared(&x, &pre, &law.hold(&x, &pre)).unwrap();
    assert_eq!(e.derivative, Vector3::new(0.0, 0.0, 1.0));
    // Beyond it: frozen for the step, and the value used is the clamp (3 m/s²), not 5.
    let x = Vector3::new(0.0, 0.0, 5.0);
    let hold = law.hold(&x, &pre);
    let e = law.eval_prepared(&x, &pre, &hold).unwrap();
    assert_eq!(e.derivative, Vector3::zeros());
    let want: f64 = 2.0 * (4.0 * 0.5 + 3.0 + 9.81); // m (K_v e_v + clamp + g)
    assert!(
        (e.diag.force_n.z - want).abs() < 1e-12,
        "{}",
        e.diag.force_n.z
    );
    // Pulling back inwards is never frozen.
    reference.v_m_s.z = -0.5;
    let pre = law.prepare(&Se3Input { reference, ..input }).unwrap();
    let e = law.eval_prepared(&x, &pre, &law.hold(&x, &pre)).unwrap();
    assert_eq!(e.derivative.z, -1.0);
}
