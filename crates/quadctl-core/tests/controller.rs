//! The controller's guards and structure.

use nalgebra::{SMatrix, Vector3};
use quadctl_core::ofb::{
    AttitudeFilterInit, OfbInput, OutputMeasurement, TrackingReference, Xian2015Ofb, Xian2015Params,
};
use quadctl_core::{ControlError, Controller, Quat, Sampled};

fn params() -> Xian2015Params<f64> {
    Xian2015Params::paper(SMatrix::from_fn(|i, j| {
        ((i + 2 * j) % 5) as f64 / 2.5 - 1.0
    }))
}

fn input(q: Quat<f64>) -> OfbInput<f64> {
    OfbInput {
        meas: OutputMeasurement { q, z_m: 0.0 },
        reference: TrackingReference {
            q_d: Quat::identity(),
            omega_d_rad_s: Vector3::zeros(),
            omega_d_dot_rad_s2: Vector3::zeros(),
            z_d_m: 1.0,
        },
    }
}

#[test]
fn invalid_parameters_name_the_field() {
    let mut p = params();
    p.k2 = -1.0;
    let e = Xian2015Ofb::new(p).unwrap_err();
    assert_eq!(e.field, "k2");
    let mut p = params();
    p.eps2 = f64::NAN;
    assert_eq!(Xian2015Ofb::new(p).unwrap_err().field, "eps2");
}

#[test]
fn attitude_error_of_180_degrees_is_a_typed_error() {
    let ctl = Xian2015Ofb::new(params()).unwrap();
    let e = ctl
        .initial_state(&input(Quat::new(0.0, 1.0, 0.0, 0.0)))
        .unwrap_err();
    assert!(
        matches!(e, ControlError::AttitudeBarrier { e0, .. } if e0 == 0.0),
        "{e:?}"
    );
}

#[test]
fn tilt_past_the_guard_is_a_typed_error() {
    let ctl = Xian2015Ofb::new(params()).unwrap();
    // 85° roll: cosθcosφ ≈ 0.087 < 0.1, attitude error still far from 180°.
    let q = Quat::from_axis_angle(&Vector3::x(), 85f64.to_radians());
    let inp = input(q);
    let x = ctl.initial_state(&inp).unwrap();
    let _ = x;
    let e = ctl.prepare(&inp).unwrap_err();
    assert!(matches!(e, ControlError::TiltSingular { .. }), "{e:?}");
}

#[test]
fn nan_measurement_is_an_error_not_a_nan_command() {
    let mut s = Sampled::new(Xian2015Ofb::new(params()).unwrap());
    s.step(&input(Quat::identity()), 1e-3).unwrap();
    let mut bad = input(Quat::identity());
    bad.meas.z_m = f64::NAN;
    assert!(matches!(
        s.step(&bad, 1e-3),
        Err(ControlError::NonFinite { .. })
    ));
}

#[test]
fn filter_initialisation() {
    let q = Quat::new(0.9486, 0.1826, 0.1826, 0.1826)
        .normalized()
        .unwrap();
    let mut p = params();
    let ctl = Xian2015Ofb::new(p).unwrap();
    let inp = input(q);
    let x = ctl.initial_state(&inp).unwrap();
    let d = ctl
        .eval(&x, &inp, &ctl.hold(&x, &ctl.prepare(&inp).unwrap()))
        .unwrap()
        .diag;
    // p(0) = 0 ⇒ r_f(0) = −(k2+1) e_v(0); ξ2(0) = e_v(0); r_fz(0) = 0.
    assert!((d.r_f + d.e_q.v * 21.0).norm() < 1e-12);
    assert_eq!(x.xi2, d.e_q.v);
    assert!(d.r_fz.abs() < 1e-12);
    p.attitude_filter_init = AttitudeFilterInit::RfZero;
    let ctl = Xian2015Ofb::new(p).unwrap();
    let x = ctl.initial_state(&inp).unwrap();
    let d = ctl
        .eval(&x, &inp, &ctl.hold(&x, &ctl.prepare(&inp).unwrap()))
        .unwrap()
        .diag;
    assert!(d.r_f.norm() < 1e-12);
}

#[test]
fn no_nn_ablation_has_zero_nn_output() {
    let mut p = params();
    p.nn_enabled = false;
    let ctl = Xian2015Ofb::new(p).unwrap();
    let inp = input(Quat::new(0.99, 0.1, 0.0, 0.0).normalized().unwrap());
    let x = ctl.initial_state(&inp).unwrap();
    let e = ctl
        .eval(&x, &inp, &ctl.hold(&x, &ctl.prepare(&inp).unwrap()))
        .unwrap();
    assert_eq!(e.diag.n_hat, Vector3::zeros());
    assert_eq!(e.derivative.w_hat, SMatrix::<f64, 10, 3>::zeros());
}

/// Issue 9 item 5: each law declares the runner-level guards its math needs, and its e0 guard
/// cites its own singular term: the paper's barrier (29)/(39), RISE's B_ev of (14).
#[test]
fn each_law_declares_and_cites_its_own_attitude_singularity() {
    use quadctl_core::AttitudeSingularity;
    use quadctl_core::baseline::rise::{RiseFullState, RiseGains, RiseParams};
    use quadctl_core::baseline::{FullReference, FullStateInput, FullStateMeasurement};
    let ofb = Xian2015Ofb::new(params()).unwrap();
    assert_eq!(
        ofb.runner_guards().e0_sign_flip,
        Some(AttitudeSingularity::Barrier)
    );
    let e = ofb
        .prepare(&input(Quat::new(0.0, 1.0, 0.0, 0.0)))
        .unwrap_err()
        .to_string();
    assert!(e.contains("(29)/(39)"), "{e}");
    let g = RiseGains {
        ks: 24.0,
        alpha1: 5.0,
        alpha2: 5.0,
        beta: 0.5,
    };
    let rise = RiseFullState::new(RiseParams {
        attitude: g,
        altitude: g,
        mass_estimate_kg: 2.0,
        gravity_m_s2: 9.81,
        guard_e0_min: 1e-2,
        guard_tilt_min: 0.1,
        torque_scale: Vector3::repeat(1.0),
        force_scale: 1.0,
    })
    .unwrap();
    assert_eq!(
        rise.runner_guards().e0_sign_flip,
        Some(AttitudeSingularity::Jacobian)
    );
    let inp = FullStateInput {
        meas: FullStateMeasurement {
            q: Quat::new(0.0, 0.0, 0.0, 1.0),
            omega_rad_s: Vector3::zeros(),
            z_m: 0.0,
            zdot_m_s: 0.0,
        },
        reference: FullReference {
            q_d: Quat::identity(),
            omega_d_rad_s: Vector3::zeros(),
            omega_d_dot_rad_s2: Vector3::zeros(),
            z_d_m: 0.0,
            zdot_d_m_s: 0.0,
            zddot_d_m_s2: 0.0,
        },
    };
    let e = rise.prepare(&inp).unwrap_err().to_string();
    assert!(
        e.contains("RISE") && e.contains("(14)") && !e.contains("(29)"),
        "{e}"
    );
}

/// The sampled tick's closed form of the NN weights ([`quadctl_core::ofb::nn::TickWeights`])
/// against the RK4 step of the matrix form it replaces (`stage` under `rk4_step_in_place`,
/// the default `held_tick`): the same command and diagnostics bit for bit, the same state to
/// rounding, with `sat` of (38) active on some axes and not on others.
#[test]
fn tick_in_closed_form_is_the_matrix_rk4_step() {
    use core::convert::Infallible;
    use quadctl_core::controller::LaneLaw;
    use quadctl_core::ode::rk4_step_in_place;
    use quadctl_core::ofb::OfbState;

    let mut seed = 0x2545_f491_4f6c_dd1d_u64;
    let mut u = move |lo: f64, hi: f64| {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        lo + (hi - lo) * ((seed >> 11) as f64 / (1u64 << 53) as f64)
    };
    let law = params();
    let (mut worst, mut saturated, mut linear) = (0.0_f64, 0, 0);
    for case in 0..400 {
        let h = [1e-3, 1e-2, 5e-2][case % 3];
        let axis = Vector3::new(u(-1.0, 1.0), u(-1.0, 1.0), u(-1.0, 1.0)).normalize();
        let mut inp = input(Quat::from_axis_angle(&axis, u(-1.0, 1.0)));
        inp.meas.z_m = u(-1.0, 2.0);
        inp.reference.q_d = Quat::from_axis_angle(&Vector3::z(), u(-0.5, 0.5));
        inp.reference.omega_d_rad_s = Vector3::new(u(-1.0, 1.0), u(-1.0, 1.0), u(-1.0, 1.0));
        inp.reference.omega_d_dot_rad_s2 = Vector3::new(u(-2.0, 2.0), 0.0, u(-2.0, 2.0));
        let v =
            |u: &mut dyn FnMut(f64, f64) -> f64, s: f64| Vector3::new(u(-s, s), u(-s, s), u(-s, s));
        let x = OfbState {
            e_f: v(&mut u, 0.3),
            p: v(&mut u, 3.0),
            xi2: v(&mut u, 0.4),
            w_hat: SMatrix::from_fn(|_, _| u(-2.0, 2.0)),
            e_fz: u(-0.2, 0.2),
            p_z: u(-5.0, 5.0),
        };
        let (pre, ok) = law.prepare(&inp);
        assert!(ok);
        let hold = law.hold(&x, &pre);
        let e_v = pre.e_q().v;
        for j in 0..3 {
            match (e_v[j] + (e_v[j] - x.xi2[j]) * law.eps2).abs() > 1.0 {
                true => saturated += 1,
                false => linear += 1,
            }
        }

        let (mut d, mut xs, mut next) = (x, x, x);
        let mut stages = 0;
        let e1 = law.held_tick(&x, &pre, &hold, h, &mut d, &mut xs, &mut next, |st| {
            assert!(st.ok());
            stages += 1;
        });
        assert_eq!(stages, 4);

        let (mut d2, mut xs2, mut want) = (x, x, x);
        let m1 = law.stage(&x, &pre, &hold, &mut d2);
        let Ok(()) = rk4_step_in_place(&x, h, &mut d2, &mut xs2, &mut want, |_, xs, d| {
            law.stage(xs, &pre, &hold, d);
            Ok::<(), Infallible>(())
        });

        assert_eq!(e1.command, m1.command);
        assert_eq!(e1.diag, m1.diag);
        let (a, b) = (next.lane(0), want.lane(0));
        let pairs = a.zip_map(&b, |a, b| (a - b).abs() / (1.0 + b.abs()));
        let diff = |m: &[f64]| m.iter().fold(0.0_f64, |w, d| w.max(*d));
        worst = worst
            .max(diff(pairs.w_hat.as_slice()))
            .max(diff(pairs.e_f.as_slice()))
            .max(diff(pairs.p.as_slice()))
            .max(diff(pairs.xi2.as_slice()))
            .max(pairs.e_fz.max(pairs.p_z));
        // The weights moved: the comparison is not of two copies of the start.
        let moved = (next.w_hat - x.w_hat).abs().max();
        assert!(
            moved > 1e-4 * h,
            "case {case}: the weights did not move ({moved:e})"
        );
    }
    assert!(saturated > 100 && linear > 100, "{saturated} {linear}");
    assert!(worst < 2e-15, "largest relative difference {worst:e}");
}

/// The similarity scales of issue #10 act on the output in the body frame: with
/// `torque_scale = S` (anisotropic) the torque is `S ∘ τ` of the unscaled law, bit for bit, over
/// several ticks (the law's states do not see the scale), and with `force_scale = r` and the
/// feed-forward `m̂g` the thrust is `(r·(u − m̂g/tilt)·tilt + m̂g)/tilt`. A scale applied to `τ_eq`
/// before the rotation `2B_eᵀ`, or to the feed-forward, fails this.
#[test]
fn output_scales_act_on_the_body_torque_and_the_feedback_thrust() {
    let mut base = params();
    base.gravity_ff_n = 19.62;
    let mut scaled = base;
    scaled.torque_scale = Vector3::new(2.0, 3.0, 5.0);
    scaled.force_scale = 0.25;
    let (mut a, mut b) = (
        Sampled::new(Xian2015Ofb::new(base).unwrap()),
        Sampled::new(Xian2015Ofb::new(scaled).unwrap()),
    );
    let q = Quat::from_axis_angle(&Vector3::new(1.0, 2.0, -0.5).normalize(), 0.7);
    for k in 0..5 {
        let inp = input(q);
        let (ca, cb) = (
            a.step(&inp, 2e-3).unwrap().command,
            b.step(&inp, 2e-3).unwrap().command,
        );
        let want = ca.torque_nm.component_mul(&scaled.torque_scale);
        assert_eq!(cb.torque_nm, want, "tick {k}");
        let tilt = q.tilt_factor();
        let u_fb = ca.thrust_n * tilt - 19.62;
        let want_u = (u_fb * 0.25 + 19.62) / tilt;
        assert!(
            (cb.thrust_n - want_u).abs() <= 1e-13 * want_u.abs(),
            "tick {k}: {} vs {want_u}",
            cb.thrust_n
        );
        assert!(ca.torque_nm.x.abs() > 1e-3 && (cb.thrust_n - ca.thrust_n).abs() > 1.0);
    }
}
