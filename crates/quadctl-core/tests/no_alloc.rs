//! The control step never touches the heap: a counting global allocator over 10,000 steps.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use nalgebra::{SMatrix, Vector3};
use quadctl_core::Sampled;
use quadctl_core::ofb::{
    AttitudeFilterInit, OfbInput, OutputMeasurement, TrackingReference, Xian2015Ofb, Xian2015Params,
};
use quadctl_core::quat::Quat;

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
}

#[global_allocator]
static A: Counting = Counting;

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
    let before = ALLOCS.load(Ordering::SeqCst);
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
    ALLOCS.load(Ordering::SeqCst) - before
}

#[test]
fn zero_heap_allocations_over_10k_steps() {
    assert_eq!(run::<f64>(10_000), 0, "f64 control step allocated");
    assert_eq!(run::<f32>(10_000), 0, "f32 control step allocated");
}
