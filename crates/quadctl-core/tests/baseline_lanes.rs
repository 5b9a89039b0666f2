//! The baseline laws (PD, SO(3), RISE) in lock step: each lane of `batch::tick_lanes` at
//! `F64x4` and `F32x8`, with per-lane gains and inputs, equals its own scalar `Sampled` tick of
//! the same precision bit for bit (command, diagnostics, held terms, state, error), a lane that
//! fails a guard gets the scalar error while the other lanes proceed, and a tick allocates
//! nothing.

use std::fmt::Debug;

use nalgebra::Vector3;
use quadctl_core::baseline::geometric::{GeometricParams, GeometricSo3};
use quadctl_core::baseline::pd::{PdFullState, PdParams};
use quadctl_core::baseline::rise::{RiseFullState, RiseGains, RiseParams};
use quadctl_core::baseline::{AltitudePd, FullReference, FullStateInput, FullStateMeasurement};
use quadctl_core::batch::{MAX_LANES, tick_lanes};
use quadctl_core::controller::{Controller, LaneLaw, PerLane};
use quadctl_core::ode::Stateless;
use quadctl_core::scalar::{F32x8, F64x4, Lane, c};
use quadctl_core::{AttitudeSingularity, ControlError, Quat, Real, Sampled, Term};

mod common;
use common::allocs;

type E<S> = <S as nalgebra::SimdValue>::Element;
const N: usize = MAX_LANES;
const TICKS: usize = 200;
const H: f64 = 2e-3;

/// The guard a lane's input is pushed past at a tick (with faults on).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Fault {
    None,
    /// Roll 1.5 rad: `cos θ cos φ ≈ 0.07`, below every law's tilt guard of 0.1.
    Tilt,
    /// Attitude error of 180° about z (tilt unchanged): RISE's `|e0|` guard, nothing else.
    Flip,
    NanMeasurement,
    NanReference,
}

fn fault(l: usize, k: usize) -> Fault {
    match (l, k) {
        (1, 60..=79) => Fault::Tilt,
        (2, 120..=139) => Fault::Flip,
        (3, 150) => Fault::NanMeasurement,
        (0, 151) => Fault::NanReference,
        _ => Fault::None,
    }
}

/// Lane `l`'s input at tick `k` (every lane different; computed in `f64`, rounded to `T`).
fn input<T: Real>(l: usize, k: usize, faults: bool) -> FullStateInput<T> {
    let (t, lf) = (k as f64 * H, l as f64);
    let z = Vector3::z();
    let yaw = 0.3 * t + 0.05 * lf;
    let q_d = Quat::from_axis_angle(&z, yaw);
    let axis = Vector3::new(1.0, 0.5 - 0.1 * lf, 0.2 + 0.05 * lf).normalize();
    let f = if faults { fault(l, k) } else { Fault::None };
    let q = match f {
        Fault::Tilt => q_d * Quat::from_axis_angle(&Vector3::x(), 1.5),
        Fault::Flip => q_d * Quat::from_axis_angle(&z, core::f64::consts::PI),
        _ => q_d * Quat::from_axis_angle(&axis, 0.4 * (1.0 + 2.0 * t).cos() + 0.02 * lf),
    };
    let mut i = FullStateInput {
        meas: FullStateMeasurement {
            q,
            omega_rad_s: Vector3::new(0.2 * (3.0 * t).sin(), -0.1 + 0.01 * lf, 0.3 * t.cos()),
            z_m: 0.5 + 0.05 * lf + 0.2 * t,
            zdot_m_s: 0.2 - 0.01 * lf,
        },
        reference: FullReference {
            q_d,
            omega_d_rad_s: Vector3::new(0.0, 0.0, 0.3),
            omega_d_dot_rad_s2: Vector3::new(0.01 * lf, 0.0, 0.0),
            z_d_m: 1.0 + 0.1 * lf,
            zdot_d_m_s: 0.05 * t.cos(),
            zddot_d_m_s2: -0.05 * t.sin(),
        },
    };
    match f {
        Fault::NanMeasurement => i.meas.omega_rad_s.y = f64::NAN,
        Fault::NanReference => i.reference.zdot_d_m_s = f64::INFINITY,
        _ => {}
    }
    i.map(|x| c::<T>(x))
}

fn altitude<T: Real>(l: usize) -> AltitudePd<T> {
    let lf = l as f64;
    AltitudePd {
        kp_n_per_m: c(8.0 + lf),
        kd_n_s_per_m: c(4.0 + 0.5 * lf),
        mass_estimate_kg: c(1.8 + 0.05 * lf),
        gravity_m_s2: c(9.81),
    }
}

fn pd<T: Real>(l: usize) -> PdFullState<T> {
    let lf = l as f64;
    PdFullState::new(PdParams {
        kp_nm: Vector3::new(c(1.0 + 0.3 * lf), c(1.2 + 0.1 * lf), c(0.8)),
        kd_nm_s: Vector3::new(c(0.3), c(0.25 + 0.02 * lf), c(0.2 + 0.01 * lf)),
        inertia_estimate_kg_m2: Vector3::new(c(0.0142), c(0.0142 + 0.001 * lf), c(0.0284)),
        altitude: altitude(l),
        guard_tilt_min: c(0.1),
    })
    .unwrap()
}

fn geometric<T: Real>(l: usize) -> GeometricSo3<T> {
    let lf = l as f64;
    GeometricSo3::new(GeometricParams {
        k_r_nm: Vector3::new(c(0.9 + 0.2 * lf), c(1.1), c(0.7 + 0.05 * lf)),
        k_omega_nm_s: Vector3::new(c(0.3 + 0.01 * lf), c(0.28), c(0.2)),
        inertia_estimate_kg_m2: Vector3::new(c(0.0142 + 0.002 * lf), c(0.0142), c(0.0284)),
        altitude: altitude(l),
        guard_tilt_min: c(0.1),
    })
    .unwrap()
}

fn rise<T: Real>(l: usize) -> RiseFullState<T> {
    let lf = l as f64;
    let g = |ks: f64, b: f64| RiseGains {
        ks: c(ks),
        alpha1: c(5.0 + 0.2 * lf),
        alpha2: c(4.0 - 0.1 * lf),
        beta: c(b),
    };
    RiseFullState::new(RiseParams {
        attitude: g(2.0 + 0.5 * lf, 0.5 + 0.05 * lf),
        altitude: g(6.0 + lf, 1.0),
        mass_estimate_kg: c(1.8 + 0.05 * lf),
        gravity_m_s2: c(9.81),
        guard_e0_min: c(1e-2),
        guard_tilt_min: c(0.1),
        // Per-lane similarity scales: the gathered lanes must carry them as the scalar laws do.
        torque_scale: Vector3::new(c(1.0 + 0.1 * lf), c(0.9), c(1.2 - 0.05 * lf)),
        force_scale: c(1.0 - 0.05 * lf),
    })
    .unwrap()
}

/// `a` and `b` are the same bits: `==` and the same `Debug` text (which tells −0 from +0 and
/// prints the shortest decimal that reads back to the same float).
fn same<T: PartialEq + Debug>(a: &T, b: &T, what: &str) {
    assert_eq!(a, b, "{what}");
    assert_eq!(format!("{a:?}"), format!("{b:?}"), "{what}");
}

/// Runs `law` (the gathered lane parameters of `scalar`) over [`TICKS`] lock-step ticks and each
/// lane's scalar `Sampled` controller over the same inputs; checks every lane against its
/// scalar tick and returns the errors `[tick][lane]`.
fn lanes<S, L, C>(
    law: &L,
    scalar: &[C],
    init: impl Fn(&L::Prepared) -> L::State,
    faults: bool,
) -> Vec<[Option<ControlError>; N]>
where
    S: Lane,
    L: LaneLaw<S, Input = FullStateInput<S>>,
    C: Controller<
            E<S>,
            Input = FullStateInput<E<S>>,
            State = <L::State as PerLane<S>>::Scalar,
            Diag = <L::Diag as PerLane<S>>::Scalar,
            Hold = <L::Hold as PerLane<S>>::Scalar,
        > + Copy,
    C::State: PartialEq + Debug,
    C::Diag: PartialEq + Debug,
    C::Hold: PartialEq + Debug,
{
    let n = S::LANES;
    assert_eq!(scalar.len(), n);
    let inputs = |k: usize| -> FullStateInput<S> {
        let p: [FullStateInput<E<S>>; N] = core::array::from_fn(|l| input(l, k, faults));
        FullStateInput::gather(&p[..n])
    };
    let mut ctl: Vec<Sampled<E<S>, C>> = scalar.iter().map(|c| Sampled::new(*c)).collect();
    let (pre0, ok0) = law.prepare(&inputs(0));
    assert!(quadctl_core::scalar::all(ok0), "tick 0 passes its guards");
    let mut x = init(&pre0);
    for (l, c) in scalar.iter().enumerate() {
        let want = c.initial_state(&input(l, 0, faults)).unwrap();
        same(&x.lane(l), &want, &format!("initial state, lane {l}"));
    }
    let (h, dead) = (S::splat(c(H)), [false; N]);
    let mut allocated = 0;
    let mut errors = Vec::new();
    for k in 0..TICKS {
        let before = allocs();
        let input = inputs(k);
        let (pre, ok) = law.prepare(&input);
        let tick = tick_lanes(law, &mut x, &pre, ok, h, &dead);
        allocated += allocs() - before;
        for (l, s) in ctl.iter_mut().enumerate() {
            let at = format!("tick {k}, lane {l}");
            match s.step(&input.lane(l), c(H)) {
                Ok(want) => {
                    assert_eq!(tick.error[l], None, "{at}");
                    let (cmd, diag, hold) = tick.lane(l);
                    same(&cmd, &want.command, &at);
                    same(&diag, &want.diag, &at);
                    same(&hold, &want.hold, &at);
                }
                Err(e) => assert_eq!(tick.error[l], Some(e), "{at}"),
            }
            same(&x.lane(l), s.state().unwrap(), &format!("state after {at}"));
        }
        errors.push(tick.error);
    }
    assert_eq!(allocated, 0, "the lock-step tick allocated");
    errors
}

/// With faults: lane 1 past the tilt guard over ticks 60–79, lane 2 at an attitude error of 180°
/// over ticks 120–139 (an error for RISE only), a NaN measurement in lane 3 at tick 150 and an
/// infinite reference in lane 0 at tick 151. Every other lane-tick proceeds.
fn check_faults(errors: &[[Option<ControlError>; N]], rise: bool, n: usize) {
    for (k, e) in errors.iter().enumerate() {
        for (l, e) in e.iter().enumerate() {
            let want_kind = match fault(l, k) {
                Fault::None => None,
                Fault::Tilt => Some("tilt"),
                Fault::Flip if rise => Some("e0"),
                Fault::Flip => None,
                Fault::NanMeasurement => Some("meas"),
                Fault::NanReference => Some("ref"),
            };
            let got = e.map(|e| match e {
                ControlError::TiltSingular { .. } => "tilt",
                ControlError::AttitudeBarrier {
                    at: AttitudeSingularity::Jacobian,
                    ..
                } => "e0",
                ControlError::NonFinite {
                    term: Term::Measurement,
                } => "meas",
                ControlError::NonFinite {
                    term: Term::Reference,
                } => "ref",
                other => panic!("unexpected {other:?} at tick {k}, lane {l}"),
            });
            // Lanes past the lane count (F64x4) report nothing.
            let want_kind = if l < n { want_kind } else { None };
            assert_eq!(got, want_kind, "tick {k}, lane {l}");
        }
    }
}

fn stateless_laws<S: Lane>() {
    let n = S::LANES;
    for faults in [false, true] {
        let p: Vec<PdFullState<E<S>>> = (0..n).map(pd).collect();
        let params: Vec<_> = p.iter().map(|c| *c.params()).collect();
        let e = lanes(&PdParams::<S>::gather(&params), &p, |_| Stateless, faults);
        let g: Vec<GeometricSo3<E<S>>> = (0..n).map(geometric).collect();
        let params: Vec<_> = g.iter().map(|c| *c.params()).collect();
        let e2 = lanes(
            &GeometricParams::<S>::gather(&params),
            &g,
            |_| Stateless,
            faults,
        );
        if faults {
            check_faults(&e, false, n);
            check_faults(&e2, false, n);
        } else {
            assert!(e.iter().chain(&e2).flatten().all(Option::is_none));
        }
    }
}

fn rise_law<S: Lane>() {
    let n = S::LANES;
    for faults in [false, true] {
        let r: Vec<RiseFullState<E<S>>> = (0..n).map(rise).collect();
        let params: Vec<_> = r.iter().map(|c| *c.params()).collect();
        let law = RiseParams::<S>::gather(&params);
        let e = lanes(&law, &r, |pre| law.initial_state(pre), faults);
        if faults {
            check_faults(&e, true, n);
        } else {
            assert!(e.iter().flatten().all(Option::is_none));
        }
    }
}

#[test]
fn pd_and_so3_lanes_match_their_scalar_ticks_f64x4() {
    stateless_laws::<F64x4>();
}

#[test]
fn pd_and_so3_lanes_match_their_scalar_ticks_f32x8() {
    stateless_laws::<F32x8>();
}

#[test]
fn rise_lanes_match_their_scalar_ticks_f64x4() {
    rise_law::<F64x4>();
}

#[test]
fn rise_lanes_match_their_scalar_ticks_f32x8() {
    rise_law::<F32x8>();
}

/// `cast` rounds every parameter, and a width-1 gather is the parameters themselves.
#[test]
fn cast_and_gather_round_trip() {
    let p = *rise::<f64>(3).params();
    assert_eq!(p.cast::<f32>().cast::<f64>().cast::<f32>(), p.cast::<f32>());
    assert_eq!(RiseParams::<f64>::gather(&[p]), p);
    let q = *pd::<f64>(2).params();
    assert_eq!(PdParams::<f64>::gather(&[q]), q);
    assert_eq!(q.cast::<f64>(), q);
    let g = *geometric::<f64>(5).params();
    assert_eq!(GeometricParams::<f64>::gather(&[g]), g);
    assert_eq!(g.cast::<f64>(), g);
}
