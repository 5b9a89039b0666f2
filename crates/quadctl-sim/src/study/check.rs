//! The paper's sufficient gain conditions, evaluated along the reference trajectory of a
//! scenario on its nominal plant and disturbance model (`quadctl check`).
//!
//! * (82): `k1z > ‖N_zd‖∞ + ‖Ṅ_zd‖∞`, with `N_zd = k_z ż_d + m g + m z̈_d − d_z` of (75) on the
//!   desired trajectory. With the gravity feed-forward `m̂g` added to (79), the sgn term only has
//!   to dominate `N_zd − m̂g`.
//! * The desired-trajectory part of (46): `K1i > ‖τ̄_di‖∞ + ‖dτ̄_di/dt‖∞`, with
//!   `τ̄_d = n_d + ½B_vd⁻ᵀτ_d` of (42) on the desired trajectory (`ñ = n_d`, the NN's output
//!   left out: the condition is the paper's, not a worst case over n̂), and `n_d` of (34) as
//!   erratum R17 corrects it to agree with (20)/(22):
//!   `n_d = ½B_vd⁻ᵀN(ω_d) − ½Jω̇_d − ½S(ω_d)Jω_d`.
//!
//! [`demand`] is the inverse dynamics of the reference: the torque and thrust that any
//! controller must deliver on average once it tracks (`τ* = Jω̇_d − (Jω_d)×ω_d − N(ω_d) − τ_d`,
//! `u* = (m g + m z̈_d + k_z ż_d − d_z)/(cosθ_d cosφ_d)`), against which the equivalent
//! (low-passed) control of a run is checked.
//!
//! The suprema are taken on a 1 ms grid over the horizon; derivatives are analytic for the
//! altitude part and central differences (on smooth signals) for the attitude part. The jump of
//! z̈_d at T_r (R9 makes z_d only C¹) is a Dirac in Ṅ_zd that the condition cannot cover; it is
//! left out and reported.

use core::convert::Infallible;

use nalgebra::Vector3;
use quadctl_core::ode::rk4_step;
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
    /// The gain the scenario sets (`k1z` in N, or `K1[i]` in N·m).
    pub gain: f64,
    /// `gain − bound`.
    pub margin: f64,
    /// `gain > bound`: the condition of the paper holds.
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

/// The most samples of the reference [`check`] takes (10⁴ s at 1 ms; a few seconds of work).
pub const MAX_CHECK_SAMPLES: u64 = 10_000_000;

/// Evaluates (82) and the desired-trajectory part of (46) for a scenario flying the paper's law.
///
/// ```
/// let sc = quadctl_sim::presets::load("xian2015-literal", &[])?;
/// let c = quadctl_sim::check::check(&sc)?;
/// assert!(c[0].name.starts_with("(82)") && !c[0].holds); // k1z = 3 N < 27.8 N
/// assert!(c[1..].iter().all(|c| c.holds)); // (46) with K1 = 5
/// # Ok::<(), quadctl_sim::ConfigError>(())
/// ```
pub fn check(sc: &Scenario) -> Result<Vec<Condition>, ConfigError> {
    // Building validates the scenario.
    if let Some(t) = &sc.reference.trajectory {
        // The attitude and altitude the law tracks on a trajectory come from the position loop
        // as it flies: there is no reference to evaluate (82) and (46) along beforehand.
        let kind = toml::Value::try_from(t)
            .ok()
            .and_then(|v| v.get("kind").and_then(|k| k.as_str()).map(str::to_owned))
            .unwrap_or_default();
        return Err(ConfigError::invalid(
            "reference.kind",
            kind,
            "`quadctl check` evaluates (82) and (46) along the paper's attitude and altitude references ([reference.attitude], [reference.altitude]); on a position trajectory the position loop makes them in flight: fly it (`quadctl run`) and read its metrics",
        ));
    }
    let sim = sc.build()?;
    let LawConfig::Xian2015Ofb(c) = &sc.controller.law else {
        return Err(ConfigError::invalid(
            "controller.kind",
            sc.controller.law.kind(),
            "`quadctl check` evaluates the conditions (82) and (46) of the paper's controller: needs kind = \"xian2015-ofb\"",
        ));
    };
    let p = &sim.plant().params;
    let (m, kz) = (p.mass_kg, p.kz_n_s_per_m);
    let ff = c.mass_estimate_kg * NOMINAL_G_M_S2;
    // The similarity scales (docs/vehicles.md): the law's torque is S·τ(23), its thrust
    // feedback r·u(79); the conditions hold for the law's own τ_eq and u_eq, so every physical
    // term is divided by S (per axis) or r. 1 on the paper's vehicle (x/1 = x: the same bits).
    let (s_t, r) = (Vector3::from(c.torque_scale), c.force_scale);
    let dt = 1e-3;
    // The work is bounded: every 1 ms of the horizon, at most MAX_CHECK_SAMPLES samples.
    if sc.sim.t_final_s / dt > MAX_CHECK_SAMPLES as f64 {
        return Err(ConfigError::invalid(
            "sim.t_final_s",
            sc.sim.t_final_s,
            format!(
                "`quadctl check` samples the reference every 1 ms, at most {MAX_CHECK_SAMPLES} samples ({} s); the paper's references repeat within seconds: check a shorter horizon",
                MAX_CHECK_SAMPLES as f64 * dt
            ),
        ));
    }
    let n = (sc.sim.t_final_s / dt).round() as usize;

    // (82): altitude.
    let (mut sup_n, mut sup_dn) = (0.0f64, 0.0f64);
    for i in 0..=n {
        let t = i as f64 * dt;
        let a = sim.altitude_ref().at(t);
        let d = sim.disturbances().force_z_n;
        // In the law's units: its feedback is scaled by r = force_scale (the similarity rule).
        let n_zd = (kz * a.zdot_m_s + m * p.gravity_m_s2 + m * a.zddot_m_s2 - d.value(t) - ff) / r;
        let dn_zd = (kz * a.zddot_m_s2 + m * a.zdddot_m_s3 - d.rate(t)) / r;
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
        let (wd, wdd) = sim.attitude_ref().rates(t);
        let b_inv_t = b_v(q_d)
            .try_inverse()
            .map(|b| b.transpose())
            .unwrap_or_else(nalgebra::Matrix3::zeros);
        let td = sim.disturbances().at(t).torque_nm;
        let n_d = b_inv_t * n_of(&wd).component_div(&s_t) * 0.5
            - j.component_mul(&wdd).component_div(&s_t) * 0.5
            - (skew(&wd) * j.component_mul(&wd)).component_div(&s_t) * 0.5; // (34) with R17
        n_d + b_inv_t * td.component_div(&s_t) * 0.5 // (42) with ñ = n_d
    };
    let mut prev: Option<Vector3<f64>> = None;
    let (mut sup, mut sup_rate) = (Vector3::<f64>::zeros(), Vector3::<f64>::zeros());
    for (t, q_d) in desired_attitude(&sim, dt, n) {
        let v = tau_bar(t, &q_d);
        sup = sup.zip_map(&v, |a, b| a.max(b.abs()));
        if let Some(pv) = prev {
            sup_rate = sup_rate.zip_map(&((v - pv) / dt), |a, b| a.max(b.abs()));
        }
        prev = Some(v);
    }
    for i in 0..3 {
        out.push(condition(
            format!("(46) K1[{}] (desired trajectory)", i + 1),
            sup[i],
            sup_rate[i],
            c.k1[i],
        ));
    }
    Ok(out)
}

/// `(t_i, q_d(t_i))` for `t_i = i·dt`, `i = 0 … n`: (7) integrated by RK4 at `dt` from
/// `q_d(0)`, renormalised after each step.
pub fn desired_attitude(
    sim: &crate::Simulation,
    dt: f64,
    n: usize,
) -> impl Iterator<Item = (f64, Quat<f64>)> + '_ {
    let f = move |tt: f64, q: &Quat<f64>| q.kinematics(&sim.attitude_ref().omega_d(tt));
    let mut q_d = sim.attitude_ref().q_d0();
    (0..=n).map(move |i| {
        let t = i as f64 * dt;
        let out = (t, q_d);
        let Ok(next) = rk4_step(&q_d, dt, None, |s, q| {
            Ok::<_, Infallible>(f(s.time(t, dt), q))
        });
        q_d = next.normalized().unwrap_or(next);
        out
    })
}

/// The inverse dynamics of the reference at one instant: what a controller that tracks
/// exactly must deliver.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct DemandSample {
    /// Time of the sample (s).
    pub t_s: f64,
    /// `τ* = Jω̇_d − (Jω_d)×ω_d − N(ω_d) − τ_d` (N·m), from (1) with ω = ω_d.
    pub torque_nm: [f64; 3],
    /// `u* = (m g + m z̈_d + k_z ż_d − d_z)/(cosθ_d cosφ_d)` (N), from (1) with z = z_d, q = q_d.
    pub thrust_n: f64,
    /// `cosθ_d cosφ_d` of q_d.
    pub tilt: f64,
    /// `d_z(t)` (N).
    pub force_z_n: f64,
}

/// Peaks of the reference's inverse dynamics over `[t_from, t_to]`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Demand {
    /// The window `[t_from, t_to]` (s).
    pub window_s: [f64; 2],
    /// max |τ*_i| and when.
    pub torque_max_abs_nm: [f64; 3],
    /// When each `max |τ*_i|` occurs (s).
    pub torque_max_t_s: [f64; 3],
    /// max u* and the tilt factor and d_z at that instant.
    pub thrust_max_n: f64,
    /// When `max u*` occurs (s).
    pub thrust_max_t_s: f64,
    /// `cosθ_d cosφ_d` at that instant.
    pub tilt_at_thrust_max: f64,
    /// `d_z` at that instant (N).
    pub force_z_at_thrust_max_n: f64,
    /// Smallest cosθ_d cosφ_d in the window, and max |d_z|.
    pub tilt_min: f64,
    /// Largest `|d_z|` in the window (N).
    pub force_z_max_abs_n: f64,
}

/// [`DemandSample`]s of a scenario's reference on its nominal plant, every `dt` over the horizon.
pub fn demand_series(sc: &Scenario, dt: f64) -> Result<Vec<DemandSample>, ConfigError> {
    let sim = sc.build()?;
    Ok(demand_samples(&sim, dt).collect())
}

/// [`demand_series`] of a scenario already built.
pub fn demand_samples(sim: &crate::Simulation, dt: f64) -> impl Iterator<Item = DemandSample> + '_ {
    let p = &sim.plant().params;
    let j = p.inertia_kg_m2;
    let n = (sim.step().t_final_s / dt).round() as usize;
    desired_attitude(sim, dt, n).map(move |(t, q_d)| {
        let (wd, wdd) = sim.attitude_ref().rates(t);
        let dist = sim.disturbances().at(t);
        let jw = j.component_mul(&wd);
        let tau = j.component_mul(&wdd)
            - jw.cross(&wd)
            - sim.plant().damping_moment(&wd)
            - dist.torque_nm;
        let a = sim.altitude_ref().at(t);
        let tilt = q_d.tilt_factor();
        let u = (p.mass_kg * (p.gravity_m_s2 + a.zddot_m_s2) + p.kz_n_s_per_m * a.zdot_m_s
            - dist.force_z_n)
            / tilt;
        DemandSample {
            t_s: t,
            torque_nm: [tau.x, tau.y, tau.z],
            thrust_n: u,
            tilt,
            force_z_n: dist.force_z_n,
        }
    })
}

/// The peaks of [`demand_series`] (1 ms grid) over `[t_from, t_to]`.
pub fn demand(sc: &Scenario, t_from: f64, t_to: f64) -> Result<Demand, ConfigError> {
    Ok(demand_of(&sc.build()?, t_from, t_to))
}

/// [`demand`] of a scenario already built.
pub fn demand_of(sim: &crate::Simulation, t_from: f64, t_to: f64) -> Demand {
    let mut d = Demand {
        window_s: [t_from, t_to],
        torque_max_abs_nm: [0.0; 3],
        torque_max_t_s: [f64::NAN; 3],
        thrust_max_n: f64::NEG_INFINITY,
        thrust_max_t_s: f64::NAN,
        tilt_at_thrust_max: f64::NAN,
        force_z_at_thrust_max_n: f64::NAN,
        tilt_min: f64::INFINITY,
        force_z_max_abs_n: 0.0,
    };
    for s in demand_samples(sim, 1e-3) {
        if s.t_s < t_from || s.t_s > t_to {
            continue;
        }
        for i in 0..3 {
            if s.torque_nm[i].abs() > d.torque_max_abs_nm[i] {
                d.torque_max_abs_nm[i] = s.torque_nm[i].abs();
                d.torque_max_t_s[i] = s.t_s;
            }
        }
        if s.thrust_n > d.thrust_max_n {
            d.thrust_max_n = s.thrust_n;
            d.thrust_max_t_s = s.t_s;
            d.tilt_at_thrust_max = s.tilt;
            d.force_z_at_thrust_max_n = s.force_z_n;
        }
        d.tilt_min = d.tilt_min.min(s.tilt);
        d.force_z_max_abs_n = d.force_z_max_abs_n.max(s.force_z_n.abs());
    }
    d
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
