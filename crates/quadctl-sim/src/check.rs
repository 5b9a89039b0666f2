//! The paper's sufficient gain conditions, evaluated along the reference trajectory of a
//! scenario on its nominal plant and disturbance model (issue #5, `quadctl check`).
//!
//! * (82): `k1z > ‖N_zd‖∞ + ‖Ṅ_zd‖∞`, with `N_zd = k_z ż_d + m g + m z̈_d − d_z` of (75) on the
//!   desired trajectory. With the gravity feed-forward `m̂g` added to (79), the sgn term only has
//!   to dominate `N_zd − m̂g`.
//! * The desired-trajectory part of (46): `K1i > ‖τ̄_di‖∞ + ‖dτ̄_di/dt‖∞`, with
//!   `τ̄_d = ñ + ½B_vd⁻ᵀτ_d` of (42) and the NN's contribution taken at its worst, `n̂ = 0`, so
//!   `ñ = n_d` of (34): `n_d = ½B_vd⁻ᵀN(ω_d) + Jω̇_d + ½S(ω_d)Jω_d`.
//!
//! The suprema are taken on a 1 ms grid over the horizon; derivatives are analytic for the
//! altitude part and central differences (on smooth signals) for the attitude part. The jump of
//! z̈_d at T_r (R9 makes z_d only C¹) is a Dirac in Ṅ_zd that the condition cannot cover; it is
//! left out and reported.

use nalgebra::Vector3;
use quadctl_core::quat::{Quat, b_v, skew};

use crate::config::{LawConfig, Scenario};
use crate::error::ConfigError;
use crate::plant::DampingSign;
use crate::reference::{AltitudeReference, AttitudeReference};
use crate::scenario::NOMINAL_G_M_S2;

/// One condition: the bound's two parts, the gain and the verdict.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Condition {
    /// Which condition and axis, e.g. `(82) k1z` or `(46) K1[3]`.
    pub name: String,
    /// `‖·‖∞` of the term (N or N·m).
    pub sup: f64,
    /// `‖d/dt ·‖∞`.
    pub sup_rate: f64,
    /// `sup + sup_rate`.
    pub bound: f64,
    pub gain: f64,
    /// `gain − bound`.
    pub margin: f64,
    pub holds: bool,
    /// The smallest gain that satisfies the strict inequality with a 1 % margin, rounded up.
    pub suggested: f64,
}

fn condition(name: String, sup: f64, sup_rate: f64, gain: f64) -> Condition {
    let bound = sup + sup_rate;
    let suggested = (bound * 1.01 * 10.0).ceil() / 10.0;
    Condition {
        name,
        sup,
        sup_rate,
        bound,
        gain,
        margin: gain - bound,
        holds: gain > bound,
        suggested,
    }
}

/// Evaluates (82) and the desired-trajectory part of (46) for a scenario flying the paper's law.
pub fn check(sc: &Scenario) -> Result<Vec<Condition>, ConfigError> {
    sc.validate()?;
    let LawConfig::Xian2015Ofb(c) = &sc.controller.law else {
        return Err(ConfigError::invalid(
            "controller.kind",
            sc.controller.law.kind(),
            "`quadctl check` evaluates the conditions (82) and (46) of the paper's controller: needs kind = \"xian2015-ofb\"",
        ));
    };
    let sim = sc.build()?;
    let p = &sim.plant.params;
    let (m, kz) = (p.mass_kg, p.kz_n_s_per_m);
    let ff = c.mass_estimate_kg * NOMINAL_G_M_S2;
    let dt = 1e-3;
    let n = (sc.sim.t_final_s / dt).round() as usize;

    // (82): altitude.
    let (mut sup_n, mut sup_dn) = (0.0f64, 0.0f64);
    for i in 0..=n {
        let t = i as f64 * dt;
        let a = sim.altitude_ref.at(t);
        let d = sim.disturbances.force_z_n;
        let n_zd = kz * a.zdot_m_s + m * p.gravity_m_s2 + m * a.zddot_m_s2 - d.value(t) - ff;
        let dn_zd = kz * a.zddot_m_s2 + m * a.zdddot_m_s3 - d.rate(t);
        sup_n = sup_n.max(n_zd.abs());
        sup_dn = sup_dn.max(dn_zd.abs());
    }
    let mut out = vec![condition(
        if ff > 0.0 {
            "(82) k1z (with m̂g feed-forward)".into()
        } else {
            "(82) k1z".into()
        },
        sup_n,
        sup_dn,
        c.k1z_n,
    )];

    // (46): attitude, along the desired trajectory with q_d from (7) (RK4 at dt).
    let j = p.inertia_kg_m2;
    let g = p.damping_g;
    let sign = match p.damping_sign {
        DampingSign::Paper => 1.0,
        DampingSign::Dissipative => -1.0,
    };
    let n_of = |w: &Vector3<f64>| {
        Vector3::from_fn(|i, _| sign * (g[2 * i] + g[2 * i + 1] * w[i].abs()) * w[i])
    };
    let tau_bar = |t: f64, q_d: &Quat<f64>| -> Vector3<f64> {
        let (wd, wdd) = sim.attitude_ref.rates(t);
        let b_inv_t = b_v(q_d)
            .try_inverse()
            .map(|b| b.transpose())
            .unwrap_or_else(nalgebra::Matrix3::zeros);
        let td = sim.disturbances.at(t).torque_nm;
        let n_d = b_inv_t * n_of(&wd) * 0.5
            + j.component_mul(&wdd)
            + skew(&wd) * j.component_mul(&wd) * 0.5; // (34)
        n_d + b_inv_t * td * 0.5 // (42) with ñ = n_d
    };
    let mut q_d = sim.attitude_ref.q_d0();
    let mut prev: Option<Vector3<f64>> = None;
    let (mut sup, mut sup_rate) = (Vector3::<f64>::zeros(), Vector3::<f64>::zeros());
    for i in 0..=n {
        let t = i as f64 * dt;
        let v = tau_bar(t, &q_d);
        sup = sup.zip_map(&v, |a, b| a.max(b.abs()));
        if let Some(pv) = prev {
            sup_rate = sup_rate.zip_map(&((v - pv) / dt), |a, b| a.max(b.abs()));
        }
        prev = Some(v);
        // RK4 of (7).
        let f = |tt: f64, q: &Quat<f64>| q.kinematics(&sim.attitude_ref.omega_d(tt));
        let k1 = f(t, &q_d);
        let k2 = f(t + 0.5 * dt, &q_d.add_scaled(0.5 * dt, &k1));
        let k3 = f(t + 0.5 * dt, &q_d.add_scaled(0.5 * dt, &k2));
        let k4 = f(t + dt, &q_d.add_scaled(dt, &k3));
        q_d = q_d
            .add_scaled(dt / 6.0, &k1)
            .add_scaled(dt / 3.0, &k2)
            .add_scaled(dt / 3.0, &k3)
            .add_scaled(dt / 6.0, &k4);
        q_d = q_d.normalized().unwrap_or(q_d);
    }
    for i in 0..3 {
        out.push(condition(
            format!("(46) K1[{}] (n̂ = 0)", i + 1),
            sup[i],
            sup_rate[i],
            c.k1[i],
        ));
    }
    Ok(out)
}

/// The time at which z̈_d jumps (R9: z_d is C¹ at T_r), if the reference has one.
pub fn zddot_jump_s(sc: &Scenario) -> Option<f64> {
    match sc.reference.altitude {
        crate::reference::AltitudeRef::Xian2015 { rise_time_s, .. }
            if rise_time_s < sc.sim.t_final_s =>
        {
            Some(rise_time_s)
        }
        _ => None,
    }
}
