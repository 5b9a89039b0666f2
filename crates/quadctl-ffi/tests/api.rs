//! The C API called as C calls it: results equal to quadctl-core's own `Sampled` bit for bit,
//! every status with its message, the state untouched by a refused tick, reset, no allocation,
//! and the recorded replay equal to the commands the Cortex-M4F computed under QEMU.

use std::alloc::{GlobalAlloc, Layout, System};
use std::ffi::CStr;
use std::mem::MaybeUninit;
use std::sync::atomic::{AtomicUsize, Ordering};

use quadctl_core::nalgebra::{SMatrix, Vector3};
use quadctl_core::ofb::{
    AttitudeFilterInit, OfbInput, OutputMeasurement, TrackingReference, XIAN2015_VBAR_F32,
    Xian2015Ofb, Xian2015Params,
};
use quadctl_core::{Quat, Sampled, Switching};
use quadctl_ffi::*;

/// Counts allocations on this thread's calls (the test harness allocates on others).
struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);
thread_local!(static COUNT: std::cell::Cell<bool> = const { std::cell::Cell::new(false) });
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if COUNT.with(|c| c.get()) {
            ALLOCS.fetch_add(1, Ordering::SeqCst);
        }
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
}
#[global_allocator]
static A: Counting = Counting;

fn block32() -> Box<quadctl_controller_f32> {
    // A block as C would declare it (its bytes unspecified; here zero).
    Box::new(quadctl_controller_f32 {
        opaque: [0; QUADCTL_CONTROLLER_F32_WORDS],
    })
}

fn block64() -> Box<quadctl_controller_f64> {
    Box::new(quadctl_controller_f64 {
        opaque: [0; QUADCTL_CONTROLLER_F64_WORDS],
    })
}

fn msg32(c: &quadctl_controller_f32) -> String {
    let mut buf = [0 as std::ffi::c_char; 256];
    let n = unsafe { quadctl_error_message_f32(c, buf.as_mut_ptr(), buf.len()) };
    let s = unsafe { CStr::from_ptr(buf.as_ptr()) }
        .to_str()
        .unwrap()
        .to_owned();
    assert_eq!(n, s.len(), "length returned = length written when it fits");
    s
}

fn msg64(c: &quadctl_controller_f64) -> String {
    let mut buf = [0 as std::ffi::c_char; 256];
    unsafe { quadctl_error_message_f64(c, buf.as_mut_ptr(), buf.len()) };
    unsafe { CStr::from_ptr(buf.as_ptr()) }
        .to_str()
        .unwrap()
        .to_owned()
}

fn paper32() -> quadctl_xian2015_params<f32> {
    let mut p = MaybeUninit::uninit();
    assert_eq!(
        unsafe { quadctl_xian2015_params_paper_f32(p.as_mut_ptr()) },
        quadctl_status::QUADCTL_OK
    );
    unsafe { p.assume_init() }
}

fn level<T: Copy + From<f32>>() -> (quadctl_output<T>, quadctl_reference<T>) {
    let (z, o) = (T::from(0.0), T::from(1.0));
    (
        quadctl_output {
            q: [o, z, z, z],
            z_m: T::from(0.5),
        },
        quadctl_reference {
            q_d: [o, z, z, z],
            omega_d_rad_s: [z; 3],
            omega_d_dot_rad_s2: [z; 3],
            z_d_m: o,
            zdot_d_m_s: z,
            zddot_d_m_s2: z,
        },
    )
}

type Output = quadctl_output<f32>;
type Reference = quadctl_reference<f32>;

fn step32(
    c: &mut quadctl_controller_f32,
    y: &Output,
    w: Option<&quadctl_rates<f32>>,
    r: &Reference,
    dt: f32,
) -> (quadctl_status, quadctl_command<f32>) {
    let mut out = quadctl_command {
        thrust_n: -7.0,
        torque_nm: [-7.0; 3],
    };
    let w = w.map_or(std::ptr::null(), |w| w as *const _);
    let s = unsafe { quadctl_step_f32(c, y, w, r, dt, &mut out) };
    (s, out)
}

#[test]
fn the_paper_params_are_the_cores_and_round_trip() {
    let p = paper32();
    let core = Xian2015Params::<f32>::paper(SMatrix::from_fn(|i, k| XIAN2015_VBAR_F32[i][k]));
    assert_eq!(p.k1, [5.0; 3]);
    assert_eq!(p.vbar, XIAN2015_VBAR_F32, "row i = NN input i");
    assert_eq!(p.vbar[3][7], core.vbar[(3, 7)]);
    assert_eq!(p.attitude_switch.kind, QUADCTL_SWITCH_SIGN);
    assert_eq!(p.nn_enabled, 1);
    assert_eq!(p.guard_e0_min, core.guards.e0_min);
    let mut p64 = MaybeUninit::uninit();
    unsafe { quadctl_xian2015_params_paper_f64(p64.as_mut_ptr()) };
    let p64 = unsafe { p64.assume_init() };
    assert_eq!(p64.vbar[10][9], quadctl_core::ofb::XIAN2015_VBAR[10][9]);
}

/// The API's tick is `Sampled::step` of the same law: same bits, over a flight's worth of
/// varied inputs, in both precisions.
#[test]
fn steps_equal_the_cores_sampled_law_bit_for_bit() {
    let mut p = paper32();
    p.k1 = [1.0; 3];
    p.attitude_switch = quadctl_switching {
        kind: QUADCTL_SWITCH_TANH,
        phi: 0.01,
    };
    p.attitude_filter_init = QUADCTL_FILTER_INIT_RF_ZERO;
    let mut c = block32();
    assert_eq!(
        unsafe { quadctl_init_xian2015_f32(&mut *c, &p) },
        quadctl_status::QUADCTL_OK
    );
    let mut core = Xian2015Params::<f32>::paper(SMatrix::from_fn(|i, k| XIAN2015_VBAR_F32[i][k]));
    core.k1 = Vector3::repeat(1.0);
    core.attitude_switch = Switching::Tanh { phi: 0.01 };
    core.attitude_filter_init = AttitudeFilterInit::RfZero;
    let mut s = Sampled::new(Xian2015Ofb::new(core).unwrap());
    for k in 0..400 {
        let t = k as f32 * 2e-3;
        let (a, b) = ((0.3 * t).cos(), (0.3 * t).sin());
        let n = (a * a + b * b + 0.01f32).sqrt();
        let y = Output {
            q: [a / n, b / n, 0.1 / n, 0.0],
            z_m: 0.2 * t,
        };
        let (_, mut r) = level::<f32>();
        r.omega_d_rad_s = [0.1, -0.2, 0.3];
        r.z_d_m = 1.0;
        let (st, cmd) = step32(&mut c, &y, None, &r, 2e-3);
        assert_eq!(st, quadctl_status::QUADCTL_OK, "{}", msg32(&c));
        let want = s
            .step(
                &OfbInput {
                    meas: OutputMeasurement {
                        q: Quat::new(y.q[0], y.q[1], y.q[2], y.q[3]),
                        z_m: y.z_m,
                    },
                    reference: TrackingReference {
                        q_d: Quat::identity(),
                        omega_d_rad_s: Vector3::new(0.1, -0.2, 0.3),
                        omega_d_dot_rad_s2: Vector3::zeros(),
                        z_d_m: 1.0,
                    },
                },
                2e-3,
            )
            .unwrap()
            .command;
        assert_eq!(cmd.thrust_n.to_bits(), want.thrust_n.to_bits(), "tick {k}");
        for i in 0..3 {
            assert_eq!(
                cmd.torque_nm[i].to_bits(),
                want.torque_nm[i].to_bits(),
                "tick {k}"
            );
        }
    }
}

#[test]
fn every_refusal_has_its_status_and_names_its_cause_and_leaves_out_alone() {
    use quadctl_status::*;
    let mut c = block32();
    let (y, r) = level::<f32>();
    let w = quadctl_rates {
        omega_rad_s: [0.0; 3],
        zdot_m_s: 0.0,
    };

    // Not initialised (a zeroed block), NULL block.
    assert_eq!(
        step32(&mut c, &y, None, &r, 2e-3).0,
        QUADCTL_ERR_NOT_INITIALISED
    );
    assert!(msg32(&c).contains("not initialised"));
    let null = unsafe {
        quadctl_step_f32(
            std::ptr::null_mut(),
            &y,
            std::ptr::null(),
            &r,
            2e-3,
            std::ptr::null_mut(),
        )
    };
    assert_eq!(null, QUADCTL_ERR_NULL);

    // A bad parameter: named, and the block refuses to step.
    let mut p = paper32();
    p.k2 = -1.0;
    assert_eq!(
        unsafe { quadctl_init_xian2015_f32(&mut *c, &p) },
        QUADCTL_ERR_PARAM
    );
    assert!(msg32(&c).contains("k2 = -1"), "{}", msg32(&c));
    assert_eq!(
        step32(&mut c, &y, None, &r, 2e-3).0,
        QUADCTL_ERR_NOT_INITIALISED
    );
    assert!(
        msg32(&c).contains("k2 = -1"),
        "the init's reason stays: {}",
        msg32(&c)
    );
    let mut p = paper32();
    p.altitude_switch.kind = 9;
    assert_eq!(
        unsafe { quadctl_init_xian2015_f32(&mut *c, &p) },
        QUADCTL_ERR_PARAM
    );
    assert!(msg32(&c).contains("altitude_switch.kind names no option"));

    let p = paper32();
    assert_eq!(
        unsafe { quadctl_init_xian2015_f32(&mut *c, &p) },
        QUADCTL_OK
    );
    assert_eq!(msg32(&c), "no error");
    #[allow(clippy::type_complexity)]
    let cases: Vec<(
        &str,
        Output,
        Option<&quadctl_rates<f32>>,
        Reference,
        f32,
        quadctl_status,
        &str,
    )> = vec![
        (
            "rates to the OFB",
            y,
            Some(&w),
            r,
            2e-3,
            QUADCTL_ERR_RATES_GIVEN,
            "measures no velocity",
        ),
        ("dt = 0", y, None, r, 0.0, QUADCTL_ERR_DT, "dt_s = 0"),
        (
            "dt NaN",
            y,
            None,
            r,
            f32::NAN,
            QUADCTL_ERR_DT,
            "positive and finite",
        ),
        (
            "q not unit",
            Output {
                q: [1.0, 0.1, 0.0, 0.0],
                ..y
            },
            None,
            r,
            2e-3,
            QUADCTL_ERR_NOT_UNIT,
            "q is not a unit quaternion (|q|^2 = 1.0100000)",
        ),
        (
            "q_d not unit",
            y,
            None,
            Reference {
                q_d: [0.5, 0.0, 0.0, 0.0],
                ..r
            },
            2e-3,
            QUADCTL_ERR_NOT_UNIT,
            "q_d is not",
        ),
        (
            "z NaN",
            Output { z_m: f32::NAN, ..y },
            None,
            r,
            2e-3,
            QUADCTL_ERR_INPUT_NON_FINITE,
            "non-finite value in measurement",
        ),
        (
            "q NaN",
            Output {
                q: [f32::NAN, 0.0, 0.0, 0.0],
                ..y
            },
            None,
            r,
            2e-3,
            QUADCTL_ERR_INPUT_NON_FINITE,
            "measurement",
        ),
        (
            "z_d inf",
            y,
            None,
            Reference {
                z_d_m: f32::INFINITY,
                ..r
            },
            2e-3,
            QUADCTL_ERR_INPUT_NON_FINITE,
            "reference",
        ),
        // 180° from q_d: e0 = 0, the barrier of (29)/(39).
        (
            "e0 = 0",
            Output {
                q: [0.0, 0.0, 0.0, 1.0],
                ..y
            },
            None,
            r,
            2e-3,
            QUADCTL_ERR_ATTITUDE_BARRIER,
            "singular: e0 = 0",
        ),
    ];
    for (what, y, w, r, dt, want, text) in cases {
        let (st, out) = step32(&mut c, &y, w, &r, dt);
        assert_eq!(st, want, "{what}");
        assert!(msg32(&c).contains(text), "{what}: {}", msg32(&c));
        assert_eq!(out.thrust_n, -7.0, "{what}: out written");
        let name = unsafe { CStr::from_ptr(quadctl_status_name(st as u32)) };
        assert_eq!(name.to_str().unwrap(), format!("{st:?}"));
    }

    // An |q|² that overflows is still a non-unit quaternion, not a non-finite input.
    let huge = Output {
        q: [1e20, 0.0, 0.0, 0.0],
        ..y
    };
    assert_eq!(
        step32(&mut c, &huge, None, &r, 2e-3).0,
        QUADCTL_ERR_NOT_UNIT
    );
    // NULL inputs and output, each named.
    let mut out = quadctl_command {
        thrust_n: -7.0,
        torque_nm: [0.0; 3],
    };
    let nul = std::ptr::null();
    let st = unsafe { quadctl_step_f32(&mut *c, nul, nul.cast(), &r, 2e-3, &mut out) };
    assert_eq!((st, msg32(&c).as_str()), (QUADCTL_ERR_NULL, "y is NULL"));
    let st = unsafe { quadctl_step_f32(&mut *c, &y, nul.cast(), nul.cast(), 2e-3, &mut out) };
    assert_eq!(
        (st, msg32(&c).as_str()),
        (QUADCTL_ERR_NULL, "reference is NULL")
    );
    let st = unsafe { quadctl_step_f32(&mut *c, &y, nul.cast(), &r, 2e-3, std::ptr::null_mut()) };
    assert_eq!((st, msg32(&c).as_str()), (QUADCTL_ERR_NULL, "out is NULL"));
    assert_eq!(out.thrust_n, -7.0);
    let unknown = unsafe { CStr::from_ptr(quadctl_status_name(99)) };
    assert_eq!(unknown.to_str().unwrap(), "QUADCTL_UNKNOWN");

    // The tilt guard (PD, upside down by 100° of roll), and rates missing.
    let mut j = [1.25f32, 1.25, 2.5];
    let mut pd = MaybeUninit::uninit();
    assert_eq!(
        unsafe { quadctl_pd_params_placed_f32(2.0, j.as_mut_ptr(), pd.as_mut_ptr()) },
        QUADCTL_OK
    );
    assert_eq!(
        unsafe { quadctl_init_pd_f32(&mut *c, pd.as_ptr()) },
        QUADCTL_OK
    );
    assert_eq!(
        step32(&mut c, &y, None, &r, 2e-3).0,
        QUADCTL_ERR_RATES_MISSING
    );
    let (s, h) = (50f32.to_radians().sin(), 50f32.to_radians().cos());
    let tilted = Output {
        q: [h, s, 0.0, 0.0],
        ..y
    };
    assert_eq!(
        step32(&mut c, &tilted, Some(&w), &r, 2e-3).0,
        QUADCTL_ERR_TILT
    );
    assert!(msg32(&c).contains("tilt factor"), "{}", msg32(&c));

    // Truncation: snprintf's contract.
    let mut small = [1 as std::ffi::c_char; 8];
    let n = unsafe { quadctl_error_message_f32(&*c, small.as_mut_ptr(), small.len()) };
    assert!(n > 8);
    assert_eq!(small[7], 0);
    assert_eq!(
        unsafe { CStr::from_ptr(small.as_ptr()) }.to_bytes(),
        &msg32(&c).as_bytes()[..7]
    );
    assert_eq!(
        unsafe { quadctl_error_message_f32(&*c, std::ptr::null_mut(), 0) },
        msg32(&c).len()
    );
    // The boundaries: a buffer of exactly the length (one byte short for the NUL) and one more.
    let full = msg32(&c);
    for (len, kept) in [
        (full.len(), full.len() - 1),
        (full.len() + 1, full.len()),
        (1, 0),
    ] {
        let mut buf = vec![1 as std::ffi::c_char; len];
        let n = unsafe { quadctl_error_message_f32(&*c, buf.as_mut_ptr(), len) };
        assert_eq!(n, full.len());
        assert_eq!(buf[kept], 0, "len {len}");
        let got = unsafe { CStr::from_ptr(buf.as_ptr()) }.to_bytes();
        assert_eq!(got, &full.as_bytes()[..kept], "len {len}");
    }

    // f64 refuses as f32 does; a reset of a block whose init failed keeps the reason.
    let mut c64 = block64();
    let mut p64 = MaybeUninit::uninit();
    assert_eq!(
        unsafe { quadctl_xian2015_params_paper_f64(p64.as_mut_ptr()) },
        QUADCTL_OK
    );
    let mut p64 = unsafe { p64.assume_init() };
    p64.eps1 = f64::NAN;
    assert_eq!(
        unsafe { quadctl_init_xian2015_f64(&mut *c64, &p64) },
        QUADCTL_ERR_PARAM
    );
    assert_eq!(
        unsafe { quadctl_reset_f64(&mut *c64) },
        QUADCTL_ERR_NOT_INITIALISED
    );
    assert!(msg64(&c64).contains("eps1"), "{}", msg64(&c64));
    p64.eps1 = 10.0;
    assert_eq!(
        unsafe { quadctl_init_xian2015_f64(&mut *c64, &p64) },
        QUADCTL_OK
    );
    let (y64, r64) = level::<f64>();
    let mut out64 = quadctl_command {
        thrust_n: -7.0,
        torque_nm: [0.0; 3],
    };
    let w64 = quadctl_rates {
        omega_rad_s: [0.0; 3],
        zdot_m_s: 0.0,
    };
    let st = unsafe { quadctl_step_f64(&mut *c64, &y64, &w64, &r64, 2e-3, &mut out64) };
    assert_eq!(st, QUADCTL_ERR_RATES_GIVEN);
    let st = unsafe { quadctl_step_f64(&mut *c64, &y64, std::ptr::null(), &r64, -1.0, &mut out64) };
    assert_eq!(st, QUADCTL_ERR_DT);
    assert!(msg64(&c64).contains("dt_s = -1"), "{}", msg64(&c64));
    assert_eq!(out64.thrust_n, -7.0);
}

/// A refused tick leaves the state as it was, and reset starts the law again: the flight
/// with refusals and a reset equals the same flight without them.
#[test]
fn refusals_keep_the_state_and_reset_starts_again() {
    let p = paper32();
    let (mut a, mut b) = (block32(), block32());
    unsafe {
        quadctl_init_xian2015_f32(&mut *a, &p);
        quadctl_init_xian2015_f32(&mut *b, &p);
    }
    let (_, r) = level::<f32>();
    let y = |k: usize| Output {
        q: [1.0, 0.0, 0.0, 0.0],
        z_m: 0.5 + 0.001 * k as f32,
    };
    let mut first = None;
    for k in 0..50 {
        let (sa, ca) = step32(&mut a, &y(k), None, &r, 2e-3);
        if k % 7 == 3 {
            let bad = Output {
                z_m: f32::NAN,
                ..y(k)
            };
            assert_ne!(
                step32(&mut b, &bad, None, &r, 2e-3).0,
                quadctl_status::QUADCTL_OK
            );
        }
        let (sb, cb) = step32(&mut b, &y(k), None, &r, 2e-3);
        assert_eq!(
            (sa, sb),
            (quadctl_status::QUADCTL_OK, quadctl_status::QUADCTL_OK)
        );
        assert_eq!(ca, cb, "tick {k}");
        first.get_or_insert(ca);
    }
    assert_eq!(
        unsafe { quadctl_reset_f32(&mut *b) },
        quadctl_status::QUADCTL_OK
    );
    let (_, again) = step32(&mut b, &y(0), None, &r, 2e-3);
    assert_eq!(Some(again), first);
    let (_, later) = step32(&mut a, &y(0), None, &r, 2e-3);
    assert_ne!(later, again, "without the reset the state differs");
}

#[test]
fn a_tick_allocates_nothing_in_either_precision() {
    let p32 = paper32();
    let mut p64 = MaybeUninit::uninit();
    unsafe { quadctl_xian2015_params_paper_f64(p64.as_mut_ptr()) };
    let p64 = unsafe { p64.assume_init() };
    let (mut a, mut b) = (block32(), block64());
    let (y32, r32) = level::<f32>();
    let (y64, r64) = level::<f64>();
    let mut out64 = quadctl_command {
        thrust_n: 0.0,
        torque_nm: [0.0; 3],
    };
    ALLOCS.store(0, Ordering::SeqCst);
    COUNT.with(|c| c.set(true));
    unsafe {
        quadctl_init_xian2015_f32(&mut *a, &p32);
        quadctl_init_xian2015_f64(&mut *b, &p64);
    }
    for _ in 0..100 {
        assert_eq!(
            step32(&mut a, &y32, None, &r32, 2e-3).0,
            quadctl_status::QUADCTL_OK
        );
        let s =
            unsafe { quadctl_step_f64(&mut *b, &y64, std::ptr::null(), &r64, 2e-3, &mut out64) };
        assert_eq!(s, quadctl_status::QUADCTL_OK);
    }
    // Errors and their messages too.
    let bad = Output {
        z_m: f32::NAN,
        ..y32
    };
    step32(&mut a, &bad, None, &r32, 2e-3);
    let mut buf = [0 as std::ffi::c_char; 64];
    unsafe { quadctl_error_message_f32(&*a, buf.as_mut_ptr(), buf.len()) };
    COUNT.with(|c| c.set(false));
    assert_eq!(ALLOCS.load(Ordering::SeqCst), 0);
    assert!(msg64(&b) == "no error");
}

/// The recorded replay of `embedded/qemu-m4` through this API on the host gives the commands
/// the Cortex-M4F computed under QEMU (`embedded/qemu-m4/data/expected.txt`, which CI also
/// compares with a fresh QEMU run).
#[test]
fn the_recorded_replay_equals_the_mcus_commands() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../embedded/qemu-m4/data");
    let inputs = std::fs::read_to_string(format!("{dir}/inputs.csv")).unwrap();
    let expected = std::fs::read_to_string(format!("{dir}/expected.txt")).unwrap();
    // The `xian2015-realistic` preset's [controller] (embedded/qemu-m4/src/lib.rs).
    let mut p = paper32();
    p.k1 = [1.0; 3];
    p.k1z_n = 9.0;
    p.gravity_ff_n = (2.0f64 * 9.81) as f32;
    p.attitude_filter_init = QUADCTL_FILTER_INIT_RF_ZERO;
    p.attitude_switch = quadctl_switching {
        kind: QUADCTL_SWITCH_TANH,
        phi: 0.01,
    };
    p.altitude_switch = quadctl_switching {
        kind: QUADCTL_SWITCH_TANH,
        phi: 0.05,
    };
    let mut c = block32();
    assert_eq!(
        unsafe { quadctl_init_xian2015_f32(&mut *c, &p) },
        quadctl_status::QUADCTL_OK
    );
    let mut got = String::new();
    for (k, line) in inputs.lines().skip(1).enumerate() {
        let v: Vec<f32> = line.split(',').map(|s| s.parse().unwrap()).collect();
        let y = Output {
            q: [v[0], v[1], v[2], v[3]],
            z_m: v[4],
        };
        let r = Reference {
            q_d: [v[5], v[6], v[7], v[8]],
            omega_d_rad_s: [v[9], v[10], v[11]],
            omega_d_dot_rad_s2: [v[12], v[13], v[14]],
            z_d_m: v[15],
            zdot_d_m_s: 0.0,
            zddot_d_m_s2: 0.0,
        };
        let (st, cmd) = step32(&mut c, &y, None, &r, 2e-3);
        assert_eq!(st, quadctl_status::QUADCTL_OK, "tick {k}: {}", msg32(&c));
        let b = [
            cmd.thrust_n,
            cmd.torque_nm[0],
            cmd.torque_nm[1],
            cmd.torque_nm[2],
        ]
        .map(f32::to_bits);
        got.push_str(&format!(
            "{k} {:08x} {:08x} {:08x} {:08x}\n",
            b[0], b[1], b[2], b[3]
        ));
    }
    assert_eq!(got.lines().count(), 1001);
    for (g, e) in got.lines().zip(expected.lines()) {
        assert_eq!(g, e, "host (C API) vs Cortex-M4F: first differing tick");
    }
    assert_eq!(got, expected);
}
