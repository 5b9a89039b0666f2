//! The control step never touches the heap: a counting global allocator over 10,000 steps.

use nalgebra::{SMatrix, Vector3};
use quadctl_core::Sampled;
use quadctl_core::ofb::{
    AttitudeFilterInit, OfbInput, OfbState, OutputMeasurement, TrackingReference, Xian2015Ofb,
    Xian2015Params,
};
use quadctl_core::quat::Quat;

mod common;
use common::allocs;

fn run<T: quadctl_core::Real>(steps: usize) -> usize {
    let c = |x: f64| -> T { nalgebra::convert(x) };
    let mut p = Xian2015Params::<T>::paper(SMatrix::from_fn(|i, j| {
        c(((i * 7 + j * 3) % 11) as f64 / 5.5 - 1.0)
    }));
    p.attitude_filter_init = AttitudeFilterInit::RfZero;
    let mut ctl = Sampled::new(Xian2015Ofb::new(p).unwrap());
    let q = Quat::new(c(0.9486), c(0.1826), c(0.1826), c(0.1826))
        .normalized()
        .unwrap();
    let before = allocs();
    let mut sum = T::zero();
    for k in 0..steps {
        let t = c(k as f64 * 1e-3);
        let input = OfbInput {
            meas: OutputMeasurement { q, z_m: c(0.6) },
            reference: TrackingReference {
                q_d: Quat::identity(),
                omega_d_rad_s: Vector3::repeat(c(0.3) * t.cos()),
                omega_d_dot_rad_s2: Vector3::repeat(-c(0.3) * t.sin()),
                z_d_m: c(1.0),
            },
        };
        let cmd = ctl.step(&input, c(1e-3)).unwrap().command;
        sum += cmd.thrust_n;
    }
    assert!(sum.is_finite());
    allocs() - before
}

#[test]
fn zero_heap_allocations_over_10k_steps() {
    // The counter sees this thread's allocations (else the zeros below would prove nothing)...
    let before = allocs();
    let v = std::hint::black_box(vec![1u8; 64]);
    assert!(allocs() > before, "the counting allocator counts");
    drop(v);
    // ...and not another thread's.
    let before = allocs();
    std::thread::spawn(|| std::hint::black_box(vec![0u64; 1000]).len())
        .join()
        .unwrap();
    let spawn_cost = allocs() - before;
    let before = allocs();
    std::thread::spawn(|| {
        for _ in 0..100 {
            std::hint::black_box(vec![0u64; 1000]);
        }
    })
    .join()
    .unwrap();
    assert_eq!(
        allocs() - before,
        spawn_cost,
        "another thread's allocations count here"
    );
    assert_eq!(run::<f64>(10_000), 0, "f64 control step allocated");
    assert_eq!(run::<f32>(10_000), 0, "f32 control step allocated");
    batch_tick_allocates_nothing_and_matches_the_scalar_ticks();
}

/// The lock-step tick of `S::LANES` controllers (four `f64`, eight `f32`), with each lane
/// checked against its own scalar `Sampled` tick of the same precision (bit for bit), and no
/// allocation.
fn batch_tick_allocates_nothing_and_matches_the_scalar_ticks() {
    batch_tick::<quadctl_core::scalar::F64x4>();
    batch_tick::<quadctl_core::scalar::F32x8>();
}

fn batch_tick<S: quadctl_core::scalar::Lane>() {
    use quadctl_core::batch::OfbBatch;
    use quadctl_core::controller::Controller;
    use quadctl_core::scalar::{c, gather};
    type E<S> = <S as quadctl_core::nalgebra::SimdValue>::Element;
    const N: usize = quadctl_core::batch::MAX_LANES;
    let n = S::LANES;
    let vbar = SMatrix::from_fn(|i, j| c(((i * 7 + j * 3) % 11) as f64 / 5.5 - 1.0));
    let laws: [Xian2015Ofb<E<S>>; N] = core::array::from_fn(|l| {
        let mut p = Xian2015Params::paper(vbar);
        p.attitude_filter_init = AttitudeFilterInit::RfZero;
        p.k2 = c(20.0 + 3.0 * l as f64);
        p.k1 = Vector3::repeat(c(1.0 + l as f64));
        Xian2015Ofb::new(p).unwrap()
    });
    let q: [Quat<E<S>>; N] = core::array::from_fn(|l| {
        Quat::new(
            c(0.9),
            c(0.1 * (l % 4) as f64),
            c(0.2),
            c(-0.1 - 0.02 * l as f64),
        )
        .normalized()
        .unwrap()
    });
    let input = |l: usize, t: f64| OfbInput {
        meas: OutputMeasurement {
            q: q[l],
            z_m: c(0.6 + 0.1 * l as f64),
        },
        reference: TrackingReference {
            q_d: Quat::identity(),
            omega_d_rad_s: Vector3::repeat(c(0.3 * t.cos())),
            omega_d_dot_rad_s2: Vector3::repeat(c(-0.3 * t.sin())),
            z_d_m: c(1.0),
        },
    };
    let mut scalar: [Sampled<E<S>, Xian2015Ofb<E<S>>>; N] =
        core::array::from_fn(|l| Sampled::new(laws[l]));
    let init: [OfbState<E<S>>; N] =
        core::array::from_fn(|l| laws[l].initial_state(&input(l, 0.0)).unwrap());
    let batch = OfbBatch::<S>::new(&laws[..n]).unwrap();
    let gather_state = || {
        let mut x = OfbState::<S>::zeros();
        x.e_f = Vector3::from_fn(|i, _| gather(|l| init[l].e_f[i]));
        x.p = Vector3::from_fn(|i, _| gather(|l| init[l].p[i]));
        x.xi2 = Vector3::from_fn(|i, _| gather(|l| init[l].xi2[i]));
        x.p_z = gather(|l| init[l].p_z);
        x
    };
    let mut x = gather_state();
    let m = OutputMeasurement {
        q: Quat {
            w: gather(|l| q[l].w),
            v: Vector3::from_fn(|i, _| gather(|l| q[l].v[i])),
        },
        z_m: gather(|l| input(l, 0.0).meas.z_m),
    };
    let (h, dead) = (c::<E<S>>(1e-3), [false; N]);
    let before = allocs();
    let mut ticks = [None; 200];
    for (k, slot) in ticks.iter_mut().enumerate() {
        let t = k as f64 * 1e-3;
        *slot = Some(batch.tick(&mut x, &m, &input(0, t).reference, h, &dead));
    }
    assert_eq!(allocs() - before, 0, "batch tick allocated");
    let mut x_check = gather_state();
    for (k, tick) in ticks.iter().enumerate() {
        let tick = tick.expect("ran");
        let t = k as f64 * 1e-3;
        for (l, s) in scalar.iter_mut().enumerate().take(n) {
            let want = s.step(&input(l, t), h).unwrap();
            let (cmd, diag, hold) = tick.lane(l);
            assert_eq!(tick.error[l], None);
            assert_eq!(cmd, want.command, "tick {k}, lane {l}");
            assert_eq!(diag, want.diag, "tick {k}, lane {l}");
            assert_eq!(hold, want.hold, "tick {k}, lane {l}");
        }
        let _ = batch.tick(&mut x_check, &m, &input(0, t).reference, h, &dead);
        for (l, s) in scalar.iter().enumerate().take(n) {
            assert_eq!(
                &x_check.lane(l),
                s.state().unwrap(),
                "state after tick {k}, lane {l}"
            );
        }
    }
}
