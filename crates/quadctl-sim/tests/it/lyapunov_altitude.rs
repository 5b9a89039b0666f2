//! Lyapunov structure of the altitude loop (Appendix, proof of Theorem 2). Along a simulated
//! trajectory, W = ½mη_z² + ½e_fz² + ½e_z² + ½r_fz² (V2 of (100) without Q_z) must satisfy
//! Ẇ = V̇2 + L2 with V̇2 of (103): −e_fz² − e_z² − r_fz² − k2z m η_z² + η_z Ñ_z, Ñ_z of (77), and
//! L2 = η_z (N_zd − k1z sgn(e_z + e_fz)) of (81) (Q̇_z = −L2 by (99)). Checked in integral form,
//! W(t) − W(0) = ∫ (V̇2 + L2) dt, with the sgn held per step as the runner integrates it.

use quadctl_sim::runner::{Observer, StepView};

use crate::common;

struct Sample {
    e_z: f64,
    e_fz: f64,
    r_fz: f64,
    zdot: f64,
    zdot_d: f64,
    zddot_d: f64,
    d_z: f64,
    sgn: f64,
}

#[derive(Default)]
struct Collect(Vec<Sample>);
impl Observer for Collect {
    fn on_step(&mut self, v: &StepView<'_>) {
        self.0.push(Sample {
            e_z: v.diag.e_z_m,
            e_fz: v.diag.e_fz,
            r_fz: v.diag.r_fz,
            zdot: v.state.plant.zdot_m_s,
            zdot_d: v.altitude_ref.zdot_m_s,
            zddot_d: v.altitude_ref.zddot_m_s2,
            d_z: v.disturbance.force_z_n,
            sgn: v.hold[3],
        });
    }
}

/// Largest |W(t) − W(0) − ∫(V̇2 + L2)| over 0–6 s, and ∫|V̇2 + L2| (the scale).
fn residual(step: &str) -> (f64, f64) {
    let sc = common::scenario(
        "xian2015-corrected",
        &[
            "sim.t_final_s=6",
            &format!("sim.step_s={step}"),
            "sim.record_rate_hz=500",
        ],
    );
    let sim = sc.build().unwrap();
    let mut c = Collect::default();
    let out = sim.run(&mut c);
    assert!(out.error.is_none());
    let (m, g, kz, k1z, k2z, h) = (2.0, 9.81, 0.01, 28.0, 15.0, sc.sim.step_s);
    let eta = |s: &Sample| (s.zdot_d - s.zdot) + s.e_z + s.r_fz; // (71)
    let w = |s: &Sample| {
        0.5 * m * eta(s).powi(2) + 0.5 * (s.e_fz.powi(2) + s.e_z.powi(2) + s.r_fz.powi(2))
    };
    // V̇2 + L2 at sample s with the sign term `sgn`.
    let rhs = |s: &Sample, sgn: f64| {
        let e = eta(s);
        let n_z = kz * s.zdot + m * g + m * s.zddot_d - s.d_z; // (75)
        let n_zd = kz * s.zdot_d + m * g + m * s.zddot_d - s.d_z;
        let n_tilde = n_z - n_zd - m * (2.0 * s.r_fz + s.e_fz); // (77)
        let vdot2 =
            -s.e_fz.powi(2) - s.e_z.powi(2) - s.r_fz.powi(2) - k2z * m * e * e + e * n_tilde; // (103)
        vdot2 + e * (n_zd - k1z * sgn) // + L2 (81)
    };
    let s = &c.0;
    let (mut integral, mut scale, mut worst) = (0.0, 0.0, 0.0f64);
    for k in 0..s.len() - 1 {
        let (a, b) = (rhs(&s[k], s[k].sgn), rhs(&s[k + 1], s[k].sgn)); // sgn held over step k
        integral += 0.5 * h * (a + b);
        scale += 0.5 * h * (a.abs() + b.abs());
        worst = worst.max((w(&s[k + 1]) - w(&s[0]) - integral).abs());
    }
    (worst, scale)
}

#[test]
fn vdot2_matches_103_along_a_trajectory() {
    let (w1, scale) = residual("1e-4");
    let (w2, _) = residual("5e-5");
    assert!(
        scale > 1.0,
        "trajectory too quiet to test anything: ∫|rhs| = {scale}"
    );
    assert!(
        w2 < 1e-6 * scale,
        "W(t) − W(0) departs from ∫(V̇2 + L2) by {w2:e} (scale {scale:e})"
    );
    // What is left is the O(h²) trapezoid error of the check itself, not a missing term.
    assert!(
        (3.0..5.5).contains(&(w1 / w2)),
        "residual {w1:e} → {w2:e} does not shrink as h²"
    );
}
