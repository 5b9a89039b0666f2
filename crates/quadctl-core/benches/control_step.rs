//! Criterion bench of one control evaluation (from the input, and from its prepared input-only
//! terms) and one sampled-data tick (4 evaluations), and of
//! the lock-step tick of 4 `f64` / 8 `f32` controllers (`quadctl_core::batch`, baseline ISA:
//! SSE2 on x86-64; the simulator dispatches it to AVX2 at run time).

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{SMatrix, Vector3};
use quadctl_core::ofb::{
    OfbInput, OutputMeasurement, TrackingReference, Xian2015Ofb, Xian2015Params,
};
use quadctl_core::{Controller, Quat, Sampled};
use std::hint::black_box;

fn bench<T: quadctl_core::Real>(c: &mut Criterion, name: &str) {
    let k = |x: f64| -> T { nalgebra::convert(x) };
    let ctl = Xian2015Ofb::new(Xian2015Params::<T>::paper(SMatrix::from_fn(|i, j| {
        k(((i * 7 + j * 3) % 11) as f64 / 5.5 - 1.0)
    })))
    .unwrap();
    let input = OfbInput {
        meas: OutputMeasurement {
            q: Quat::new(k(0.9486), k(0.1826), k(0.1826), k(0.1826))
                .normalized()
                .unwrap(),
            z_m: k(0.6),
        },
        reference: TrackingReference {
            q_d: Quat::identity(),
            omega_d_rad_s: Vector3::repeat(k(0.3)),
            omega_d_dot_rad_s2: Vector3::zeros(),
            z_d_m: k(1.0),
        },
    };
    let x = ctl.initial_state(&input).unwrap();
    let hold = ctl.hold(&x, &ctl.prepare(&input).unwrap());
    c.bench_function(&format!("ofb_eval_{name}"), |b| {
        b.iter(|| {
            ctl.eval(black_box(&x), black_box(&input), &hold)
                .unwrap()
                .command
        })
    });
    // The evaluation with its input-only terms prepared (the stages 2–4 of a sampled tick).
    let pre = ctl.prepare(&input).unwrap();
    c.bench_function(&format!("ofb_eval_prepared_{name}"), |b| {
        b.iter(|| {
            ctl.eval_prepared(black_box(&x), black_box(&pre), &hold)
                .unwrap()
                .command
        })
    });
    let mut s = Sampled::new(ctl);
    c.bench_function(&format!("ofb_sampled_tick_{name}"), |b| {
        b.iter(|| s.step(black_box(&input), k(1e-3)).unwrap().command)
    });
    // The same law inside the output-feedback position loop (issue #9), on a figure-8 sample.
    use quadctl_core::position::{FlatSample, OfbPositionParams, PositionInput, PositionLoop};
    let pos = PositionLoop::new(OfbPositionParams::paper_like(k(2.0)), ctl).unwrap();
    let mut reference = FlatSample::hover(Vector3::new(k(0.3), k(-0.2), k(1.0)), k(0.1));
    reference.v_m_s = Vector3::new(k(0.9), k(0.4), k(0.0));
    reference.a_m_s2 = Vector3::new(k(-0.2), k(0.5), k(0.0));
    reference.j_m_s3 = Vector3::new(k(-0.3), k(-0.1), k(0.0));
    reference.s_m_s4 = Vector3::new(k(0.1), k(-0.4), k(0.0));
    let pin = PositionInput {
        p_m: Vector3::new(k(0.31), k(-0.19), k(0.99)),
        sensed: input.meas,
        reference,
    };
    let mut s = Sampled::new(pos);
    c.bench_function(&format!("position_loop_sampled_tick_{name}"), |b| {
        b.iter(|| s.step(black_box(&pin), k(1e-3)).unwrap().command)
    });
}

/// The lock-step tick of `S::LANES` controllers (4 × f64, 8 × f32).
fn bench_batch<S: quadctl_core::scalar::Lane>(c: &mut Criterion, name: &str) {
    use quadctl_core::batch::OfbBatch;
    use quadctl_core::ofb::OfbState;
    let k = |x: f64| -> S::Element { nalgebra::convert(x) };
    let vbar = SMatrix::from_fn(|i, j| k(((i * 7 + j * 3) % 11) as f64 / 5.5 - 1.0));
    let ctl = Xian2015Ofb::new(Xian2015Params::paper(vbar)).unwrap();
    let q = Quat::new(k(0.9486), k(0.1826), k(0.1826), k(0.1826))
        .normalized()
        .unwrap();
    let reference = TrackingReference {
        q_d: Quat::identity(),
        omega_d_rad_s: Vector3::repeat(k(0.3)),
        omega_d_dot_rad_s2: Vector3::zeros(),
        z_d_m: k(1.0),
    };
    let input = OfbInput {
        meas: OutputMeasurement { q, z_m: k(0.6) },
        reference,
    };
    let x0 = ctl.initial_state(&input).unwrap();
    let batch = OfbBatch::<S>::new(&[ctl]).unwrap();
    let mut x: OfbState<S> = x0.map(S::splat);
    let m = OutputMeasurement {
        q: q.map(S::splat),
        z_m: S::splat(k(0.6)),
    };
    c.bench_function(&format!("ofb_batch_tick_{name}"), |b| {
        b.iter(|| {
            batch
                .tick(
                    &mut x,
                    black_box(&m),
                    black_box(&reference),
                    k(1e-3),
                    &[false; 8],
                )
                .command
                .thrust_n
        })
    });
}

fn benches(c: &mut Criterion) {
    bench::<f64>(c, "f64");
    bench::<f32>(c, "f32");
    bench_batch::<quadctl_core::scalar::F64x4>(c, "4_lanes_f64");
    bench_batch::<quadctl_core::scalar::F32x8>(c, "8_lanes_f32");
}

criterion_group!(g, benches);
criterion_main!(g);
