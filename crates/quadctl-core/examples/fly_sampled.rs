//! The paper's output-feedback law as a 500 Hz discrete-time controller, in `f32` as on a flight
//! computer, flying a toy rigid body written here in a few lines: attitude (1) without damping or
//! disturbance, altitude `m z̈ = u cosθcosφ − m g`. The controller is given q and z only.
//!
//! `cargo run --release -p quadctl-core --example fly_sampled`

use quadctl_core::nalgebra::{SMatrix, Vector3};
use quadctl_core::ofb::{
    AttitudeFilterInit, OfbInput, OutputMeasurement, TrackingReference, Xian2015Ofb, Xian2015Params,
};
use quadctl_core::{Quat, Sampled};

fn main() {
    let (m, g) = (2.0f32, 9.81f32);
    let j = Vector3::new(1.25f32, 1.25, 2.5);
    // A fixed first layer V̄ (the paper's comes with quadctl-sim's presets; any fixed one works).
    let vbar = SMatrix::from_fn(|i, k| ((i * 7 + k * 3) % 11) as f32 / 5.5 - 1.0);
    let mut p = Xian2015Params::<f32>::paper(vbar);
    p.k1 = Vector3::repeat(1.0);
    p.k1z_n = 9.0;
    p.gravity_ff_n = m * g; // m̂g feed-forward
    p.attitude_filter_init = AttitudeFilterInit::RfZero;
    let mut ctl = Sampled::new(Xian2015Ofb::new(p).expect("valid gains"));

    // 40° about a tilted axis, 0.6 m below the 1 m set point, at rest.
    let mut q = Quat::from_axis_angle(&Vector3::new(1.0, 1.0, 0.3).normalize(), 40f32.to_radians());
    let (mut w, mut z, mut zdot) = (Vector3::<f32>::zeros(), 0.4f32, 0.0f32);
    let reference = TrackingReference {
        q_d: Quat::identity(),
        omega_d_rad_s: Vector3::zeros(),
        omega_d_dot_rad_s2: Vector3::zeros(),
        z_d_m: 1.0,
    };
    let (tick, sub) = (2e-3f32, 20); // 500 Hz controller, plant at 10 kHz (explicit Euler)
    for k in 0..7500 {
        let input = OfbInput {
            meas: OutputMeasurement { q, z_m: z },
            reference,
        };
        let cmd = match ctl.step(&input, tick) {
            Ok(t) => t.command,
            Err(e) => {
                eprintln!("t = {:.3} s: {e}", k as f32 * tick);
                std::process::exit(2);
            }
        };
        let h = tick / sub as f32;
        for _ in 0..sub {
            let jw = j.component_mul(&w);
            let wdot = (cmd.torque_nm - w.cross(&jw)).component_div(&j);
            q = q
                .add_scaled(h, &q.kinematics(&w))
                .normalized()
                .expect("unit");
            w += wdot * h;
            let zddot = cmd.thrust_n * q.tilt_factor() / m - g;
            z += zdot * h;
            zdot += zddot * h;
        }
        if k % 500 == 0 {
            println!(
                "t = {:4.1} s  attitude error {:6.2}°  z = {:.3} m  u = {:6.2} N",
                k as f32 * tick,
                2.0 * q.w.clamp(-1.0, 1.0).acos().to_degrees(),
                z,
                cmd.thrust_n
            );
        }
    }
    let err_deg = 2.0 * q.w.clamp(-1.0, 1.0).acos().to_degrees();
    println!(
        "after 15 s: attitude error {err_deg:.3}°, altitude error {:.4} m",
        1.0 - z
    );
    assert!(err_deg < 1.0 && (1.0 - z).abs() < 0.05, "did not converge");
}
