//! `examples/c/fly.c`, compiled with the system `cc` against `libquadctl_ffi.a`, prints what its
//! Rust twin below prints: the same plant flown by the same laws, the twin using quadctl-core's
//! own types (not the C API), so any difference in the API's marshalling (quaternion order,
//! V̄ layout, params, precision) or in the C plant shows as a differing line.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command as Process;

use quadctl_core::baseline::geometric::GeometricSo3;
use quadctl_core::baseline::pd::PdFullState;
use quadctl_core::baseline::placed;
use quadctl_core::baseline::rise::RiseFullState;
use quadctl_core::baseline::{FullReference, FullStateInput, FullStateMeasurement};
use quadctl_core::nalgebra::{SMatrix, Vector3};
use quadctl_core::ofb::{
    AttitudeFilterInit, OfbInput, OutputMeasurement, TrackingReference, XIAN2015_VBAR,
    XIAN2015_VBAR_F32, Xian2015Ofb, Xian2015Params,
};
use quadctl_core::{Command, ControlError, Quat, Real, Sampled};

const J: [f64; 3] = [1.25, 1.25, 2.5];
const MASS: f64 = 2.0;
const G: f64 = 9.81;
const TICK: f64 = 2e-3;
const SUB: usize = 20;
const TICKS: usize = 2500;

struct Plant {
    q: [f64; 4],
    w: [f64; 3],
    z: f64,
    zdot: f64,
}

/// fly.c's `plant_step`, operation for operation.
fn plant_step(p: &mut Plant, u: f64, tau: [f64; 3], h: f64) {
    let (q, w) = (p.q, p.w);
    let jw = [J[0] * w[0], J[1] * w[1], J[2] * w[2]];
    let c = [
        w[1] * jw[2] - w[2] * jw[1],
        w[2] * jw[0] - w[0] * jw[2],
        w[0] * jw[1] - w[1] * jw[0],
    ];
    let wdot = [
        (tau[0] - c[0]) / J[0],
        (tau[1] - c[1]) / J[1],
        (tau[2] - c[2]) / J[2],
    ];
    let qvxw = [
        q[2] * w[2] - q[3] * w[1],
        q[3] * w[0] - q[1] * w[2],
        q[1] * w[1] - q[2] * w[0],
    ];
    let qdot = [
        -0.5 * (q[1] * w[0] + q[2] * w[1] + q[3] * w[2]),
        0.5 * (q[0] * w[0] + qvxw[0]),
        0.5 * (q[0] * w[1] + qvxw[1]),
        0.5 * (q[0] * w[2] + qvxw[2]),
    ];
    let tilt = 1.0 - 2.0 * (q[1] * q[1] + q[2] * q[2]);
    let zddot = u * tilt / MASS - G;
    for i in 0..4 {
        p.q[i] = q[i] + h * qdot[i];
    }
    let n = (p.q[0] * p.q[0] + p.q[1] * p.q[1] + p.q[2] * p.q[2] + p.q[3] * p.q[3]).sqrt();
    for i in 0..4 {
        p.q[i] /= n;
    }
    for i in 0..3 {
        p.w[i] = w[i] + h * wdot[i];
    }
    p.z += h * p.zdot;
    p.zdot += h * zddot;
}

fn start() -> Plant {
    let q: [f64; 4] = [0.9, 0.3, 0.25, 0.1];
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    Plant {
        q: [q[0] / n, q[1] / n, q[2] / n, q[3] / n],
        w: [0.0; 3],
        z: 0.4,
        zdot: 0.0,
    }
}

fn reference(k: usize) -> ([f64; 4], f64) {
    let n = (0.99f64 * 0.99 + 0.1 * 0.1).sqrt();
    let mut q_d = [1.0, 0.0, 0.0, 0.0];
    if k >= 1500 {
        q_d[0] = 0.99 / n;
        q_d[2] = 0.1 / n;
    }
    (q_d, if k >= 1000 { 1.5 } else { 1.0 })
}

struct Fnv(u64);
impl Fnv {
    fn add(&mut self, x: f64) {
        for b in x.to_bits().to_le_bytes() {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x100000001b3);
        }
    }
}

/// What a law sees of the plant, in its precision `T`.
struct Seen<T> {
    q: Quat<T>,
    w: Vector3<T>,
    z: T,
    zdot: T,
    q_d: Quat<T>,
    z_d: T,
}

fn fly<T: Real>(
    out: &mut String,
    name: &str,
    to: impl Fn(f64) -> T,
    mut step: impl FnMut(&Seen<T>) -> Result<Command<T>, ControlError>,
) {
    let mut p = start();
    let mut h = Fnv(0xcbf29ce484222325);
    for k in 0..TICKS {
        let (q_d, z_d) = reference(k);
        let seen = Seen {
            q: Quat::new(to(p.q[0]), to(p.q[1]), to(p.q[2]), to(p.q[3])),
            w: Vector3::new(to(p.w[0]), to(p.w[1]), to(p.w[2])),
            z: to(p.z),
            zdot: to(p.zdot),
            q_d: Quat::new(to(q_d[0]), to(q_d[1]), to(q_d[2]), to(q_d[3])),
            z_d: to(z_d),
        };
        let cmd = step(&seen).unwrap_or_else(|e| panic!("{name} tick {k}: {e}"));
        let f = |x: T| quadctl_core::scalar::to_f64(x);
        let (u, tau) = (f(cmd.thrust_n), cmd.torque_nm.map(f));
        let tau = [tau.x, tau.y, tau.z];
        h.add(u);
        tau.iter().for_each(|t| h.add(*t));
        if k % 250 == 0 {
            let b = |x: f64| x.to_bits();
            writeln!(
                out,
                "{name} tick {k} u {:016x} tau {:016x} {:016x} {:016x}",
                b(u),
                b(tau[0]),
                b(tau[1]),
                b(tau[2])
            )
            .unwrap();
        }
        for _ in 0..SUB {
            plant_step(&mut p, u, tau, TICK / SUB as f64);
        }
        p.q.iter().for_each(|x| h.add(*x));
        h.add(p.z);
    }
    let b = |x: f64| x.to_bits();
    writeln!(
        out,
        "{name} end tick {TICKS} q {:016x} {:016x} {:016x} {:016x} z {:016x} hash {:016x}",
        b(p.q[0]),
        b(p.q[1]),
        b(p.q[2]),
        b(p.q[3]),
        b(p.z),
        h.0
    )
    .unwrap();
}

fn ofb_input<T: Real>(s: &Seen<T>) -> OfbInput<T> {
    OfbInput {
        meas: OutputMeasurement { q: s.q, z_m: s.z },
        reference: TrackingReference {
            q_d: s.q_d,
            omega_d_rad_s: Vector3::zeros(),
            omega_d_dot_rad_s2: Vector3::zeros(),
            z_d_m: s.z_d,
        },
    }
}

fn full_input<T: Real>(s: &Seen<T>) -> FullStateInput<T> {
    FullStateInput {
        meas: FullStateMeasurement {
            q: s.q,
            omega_rad_s: s.w,
            z_m: s.z,
            zdot_m_s: s.zdot,
        },
        reference: FullReference {
            q_d: s.q_d,
            omega_d_rad_s: Vector3::zeros(),
            omega_d_dot_rad_s2: Vector3::zeros(),
            z_d_m: s.z_d,
            zdot_d_m_s: T::zero(),
            zddot_d_m_s2: T::zero(),
        },
    }
}

/// fly.c's `main`, through quadctl-core.
fn twin() -> String {
    let mut out = String::new();
    let tick32 = TICK as f32;
    let (to32, to64) = (|x: f64| x as f32, |x: f64| x);
    let xian = |mut p: Xian2015Params<f64>| {
        p.k1 = Vector3::repeat(1.0);
        p.k1z_n = 9.0;
        p.gravity_ff_n = MASS * G;
        p.attitude_filter_init = AttitudeFilterInit::RfZero;
        p
    };
    let x64 = xian(Xian2015Params::paper(SMatrix::from_fn(|i, k| {
        XIAN2015_VBAR[i][k]
    })));
    let mut x32 = Xian2015Params::paper(SMatrix::from_fn(|i, k| XIAN2015_VBAR_F32[i][k]));
    x32.k1 = Vector3::repeat(1.0);
    x32.k1z_n = 9.0;
    x32.gravity_ff_n = (MASS * G) as f32;
    x32.attitude_filter_init = AttitudeFilterInit::RfZero;

    let mut s = Sampled::new(Xian2015Ofb::new(x32).unwrap());
    fly(&mut out, "xian2015-f32", to32, |v| {
        s.step(&ofb_input(v), tick32).map(|t| t.command)
    });
    let mut s = Sampled::new(Xian2015Ofb::new(x64).unwrap());
    fly(&mut out, "xian2015-f64", to64, |v| {
        s.step(&ofb_input(v), TICK).map(|t| t.command)
    });

    let (j32, m32) = (J.map(|j| j as f32), MASS as f32);
    let mut s = Sampled::new(PdFullState::new(placed::pd_for(m32, j32)).unwrap());
    fly(&mut out, "pd-f32", to32, |v| {
        s.step(&full_input(v), tick32).map(|t| t.command)
    });
    let mut s = Sampled::new(PdFullState::new(placed::pd_for(MASS, J)).unwrap());
    fly(&mut out, "pd-f64", to64, |v| {
        s.step(&full_input(v), TICK).map(|t| t.command)
    });
    let mut s = Sampled::new(GeometricSo3::new(placed::geometric_for(m32, j32)).unwrap());
    fly(&mut out, "so3-f32", to32, |v| {
        s.step(&full_input(v), tick32).map(|t| t.command)
    });
    let mut s = Sampled::new(GeometricSo3::new(placed::geometric_for(MASS, J)).unwrap());
    fly(&mut out, "so3-f64", to64, |v| {
        s.step(&full_input(v), TICK).map(|t| t.command)
    });
    let mut s = Sampled::new(RiseFullState::new(placed::rise_for(m32, j32)).unwrap());
    fly(&mut out, "rise-f32", to32, |v| {
        s.step(&full_input(v), tick32).map(|t| t.command)
    });
    let mut s = Sampled::new(RiseFullState::new(placed::rise_for(MASS, J)).unwrap());
    fly(&mut out, "rise-f64", to64, |v| {
        s.step(&full_input(v), TICK).map(|t| t.command)
    });
    out.push_str(
        "xian2015 given rates: QUADCTL_ERR_RATES_GIVEN: the output-feedback law measures no \
         velocity: pass NULL for the rates\n",
    );
    out
}

/// The directory cargo wrote this test and the libraries it built with it to
/// (target/<profile>/deps: the static library there is this build's, while the copy in
/// target/<profile> is only refreshed by `cargo build`).
fn deps_dir() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    exe.parent().unwrap().to_path_buf()
}

#[test]
fn the_c_example_flies_bit_for_bit_as_quadctl_core() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let lib = deps_dir().join("libquadctl_ffi.a");
    assert!(
        lib.is_file(),
        "{} missing (cargo builds it with this crate's tests)",
        lib.display()
    );
    let exe = Path::new(env!("CARGO_TARGET_TMPDIR")).join("fly");
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let built = Process::new(&cc)
        .args([
            "-std=c11",
            "-O2",
            "-ffp-contract=off",
            "-Wall",
            "-Wextra",
            "-Werror",
        ])
        .arg("-pedantic")
        .arg("-I")
        .arg(root.join("crates/quadctl-ffi/include"))
        .arg(root.join("examples/c/fly.c"))
        .arg(&lib)
        .args(["-lm", "-lpthread", "-ldl", "-o"])
        .arg(&exe)
        .output()
        .unwrap_or_else(|e| panic!("cannot run the C compiler `{cc}`: {e}"));
    assert!(
        built.status.success(),
        "cc failed:\n{}",
        String::from_utf8_lossy(&built.stderr)
    );
    let ran = Process::new(&exe).output().unwrap();
    let c_out = String::from_utf8(ran.stdout).unwrap();
    assert!(ran.status.success(), "fly failed:\n{c_out}");
    let rust_out = twin();
    for (n, (c, r)) in c_out.lines().zip(rust_out.lines()).enumerate() {
        assert_eq!(c, r, "line {} differs (C, then Rust)", n + 1);
    }
    assert_eq!(c_out.lines().count(), rust_out.lines().count());
    // Every law flew: 8 runs, 10 sampled ticks and an end line each.
    assert_eq!(c_out.matches(" end tick 2500 ").count(), 8, "{c_out}");
}
