//! The claims of the paper's Section 5, measured on a run, with a verdict and, where a claim
//! fails, a short reason drawn from the errata analysis (`docs/paper-notes.md`).

use quadctl_sim::analysis::Metrics;
use quadctl_sim::config::{FilterInitConfig, LawConfig, Scenario};

/// A claim of Section 5 and how quadctl measures it.
#[derive(Clone, Copy, Debug)]
pub struct Claim {
    pub id: &'static str,
    /// The paper's words.
    pub paper: &'static str,
    /// What is measured and the threshold used.
    pub measure: &'static str,
}

pub const CLAIMS: &[Claim] = &[
    Claim {
        id: "e0",
        paper: "e0 → 1 in < 1 s (R16: printed \"→ 0\")",
        measure: "first time after which e0 ≥ 0.99 for good < 1 s",
    },
    Claim {
        id: "ev",
        paper: "e_v → 0 in < 10 s",
        measure: "first time after which ‖e_v‖∞ < 1e-2 for good < 10 s",
    },
    Claim {
        id: "ez",
        paper: "e_z → 0 in < 1 s",
        measure: "first time after which |e_z| < 5 cm for good < 1 s",
    },
    Claim {
        id: "omega",
        paper: "max |ω| ≈ 18°/s",
        measure: "max_i,t |ω_i| within ±25 % of 18°/s (all t)",
    },
    Claim {
        id: "tau",
        paper: "τ settles < 1 N·m",
        measure: "max |τ_i| equivalent (5 Hz low-pass of the full-rate signal), t ≥ 5 s, < 1 N·m (raw shown)",
    },
    Claim {
        id: "u",
        paper: "u settles < 26 N",
        measure: "max u equivalent (5 Hz low-pass of the full-rate signal), t ≥ 5 s, < 26 N (raw shown)",
    },
    Claim {
        id: "f",
        paper: "f_i < 11 N",
        measure: "max f_i equivalent, all t (raw before the first switch), < 11 N (raw shown)",
    },
    Claim {
        id: "nn",
        paper: "NN outputs bounded (always stable)",
        measure: "run completes, max |n̂_i| ≤ Σ T_i/ε1 (the bound (38) implies), and no growth: max over the steady window ≤ max before it",
    },
];

/// One measured claim.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Verdict {
    pub id: &'static str,
    pub value: String,
    pub holds: bool,
    pub why: Option<String>,
}

fn t(v: Option<f64>) -> String {
    v.map_or("never".to_string(), |x| format!("{x:.2} s"))
}

fn max3(a: [f64; 3]) -> f64 {
    a.into_iter().fold(f64::NAN, f64::max)
}

/// The bound on |n̂_i| that (38) implies with Ŵ(0) = 0 (R8): `σ_k ∈ (0, 1)` and `|sat| ≤ 1` give
/// `d|Ŵ_kj|/dt ≤ −ε1|Ŵ_kj| + T_k`, so `|Ŵ_kj(t)| < T_k/ε1` and `|n̂_j| = |Σ_k Ŵ_kj σ_k| < Σ_k T_k/ε1`.
pub fn nn_bound(c: &quadctl_sim::config::Xian2015Config) -> f64 {
    if c.nn_enabled {
        c.nn_update_gain.iter().sum::<f64>() / c.eps1
    } else {
        0.0
    }
}

/// Measures every claim on one run.
pub fn evaluate(m: &Metrics, sc: &Scenario) -> Vec<Verdict> {
    // The reasons quote the paper's controller; other laws get its paper gains as a neutral default
    // (their runs are compared with `quadctl compare`, not against these claims).
    let paper_default;
    let c = match &sc.controller.law {
        LawConfig::Xian2015Ofb(c) => c,
        _ => {
            paper_default = quadctl_sim::presets::load("xian2015", &[])
                .ok()
                .and_then(|s| match s.controller.law {
                    LawConfig::Xian2015Ofb(c) => Some(c),
                    _ => None,
                });
            match &paper_default {
                Some(c) => c,
                None => return Vec::new(),
            }
        }
    };
    let p_zero = c.attitude_filter_init == FilterInitConfig::PZero;
    let mg = sc.plant.mass_kg * sc.plant.gravity_m_s2;
    let ff = c.mass_estimate_kg * quadctl_sim::scenario::NOMINAL_G_M_S2;
    let k2z = c.k2z;
    let offset = (mg - ff - c.k1z_n) / (1.0 + k2z * (k2z + 1.0) / (k2z + 3.0));
    let incomplete = |v: &mut Verdict| {
        if !m.completed {
            v.holds = false;
            v.why = Some(format!(
                "the run stopped early ({})",
                m.failure.clone().unwrap_or_default()
            ));
        }
    };
    let mut out = Vec::new();

    let mut v = Verdict {
        id: "e0",
        value: t(m.t_settle_e0_0p99_s),
        holds: m.t_settle_e0_0p99_s.is_some_and(|x| x < 1.0),
        why: None,
    };
    if !v.holds {
        v.why = Some(format!(
            "e0 ≥ 0.999 only after {}; with K1 = {:?} and k2 = {} the attitude error decays over seconds, not within 1 s",
            t(m.t_settle_e0_0p999_s),
            c.k1,
            c.k2
        ));
    }
    incomplete(&mut v);
    out.push(v);

    let mut v = Verdict {
        id: "ev",
        value: t(m.t_settle_ev_inf_1em2_s),
        holds: m.t_settle_ev_inf_1em2_s.is_some_and(|x| x < 10.0),
        why: None,
    };
    if !v.holds {
        v.why = Some("e_v does not settle below 1e-2 within 10 s".to_string());
    }
    incomplete(&mut v);
    out.push(v);

    let mut v = Verdict {
        id: "ez",
        value: format!(
            "{} (mean e_z over the window {:.3} m)",
            t(m.t_settle_ez_5cm_s),
            m.ez_mean_window_m
        ),
        holds: m.t_settle_ez_5cm_s.is_some_and(|x| x < 1.0),
        why: None,
    };
    if !v.holds {
        v.why = Some(if c.k1z_n + ff < mg && offset > 0.05 {
            format!(
                "no integral action and k1z + m̂g = {:.1} N < mg = {mg:.2} N: hover offset e_z* = (mg − m̂g − k1z)/(1 + k2z(k2z+1)/(k2z+3)) = {offset:.3} m (measured mean {:.3} m); condition (82) is violated",
                c.k1z_n + ff,
                m.ez_mean_window_m
            )
        } else {
            "on the sliding surface e_z + e_fz = 0 the error obeys ë + 2ė + 3e = 0 (the filter's unit coefficients): ≈ 3 s from e_z(0) = −0.6 m to 5 cm whatever the gains".to_string()
        });
    }
    incomplete(&mut v);
    out.push(v);

    let wmax = max3(m.omega_max_abs_deg_s);
    let wafter = max3(m.omega_max_abs_after_deg_s);
    let mut v = Verdict {
        id: "omega",
        value: format!("{wmax:.1}°/s (t ≥ {} s: {wafter:.1}°/s)", m.omega_after_s),
        holds: (wmax - 18.0).abs() <= 0.25 * 18.0,
        why: None,
    };
    if !v.holds {
        v.why = Some(if p_zero {
            format!(
                "p(0) = 0 gives r_f(0) = −(k2+1)e_v(0) and an initial torque kick of ≈ −2(k2+1)² e_v(0) per axis; after it, max |ω| is {wafter:.1}°/s as in the paper"
            )
        } else {
            "the rate is set by the reference (‖ω_d‖ = 0.3√3 rad/s = 29.8°/s peak) and the initial error".to_string()
        });
    }
    incomplete(&mut v);
    out.push(v);

    // The inverse dynamics of the reference over the settled part of the run: what any
    // controller that tracks must deliver on average (the reasons are derived from it).
    let demand = quadctl_sim::check::demand(sc, m.settle_after_s, m.lp_valid_s[1]).ok();
    let tau_lp = max3(m.tau_lp_max_abs_settled_nm);
    let tau_raw = max3(m.tau_max_abs_settled_nm);
    let mut v = Verdict {
        id: "tau",
        value: format!("{tau_lp:.2} N·m low-passed (raw {tau_raw:.2})"),
        holds: tau_lp < 1.0,
        why: None,
    };
    let tau_star = demand.map(|d| {
        format!(
            "the reference's inverse dynamics τ* = Jω̇_d − (Jω_d)×ω_d − N(ω_d) − τ_d peak at [{:.2}, {:.2}, {:.2}] N·m",
            d.torque_max_abs_nm[0], d.torque_max_abs_nm[1], d.torque_max_abs_nm[2]
        )
    });
    if !v.holds {
        v.why = Some(match &tau_star {
            Some(s) if demand.is_some_and(|d| max3(d.torque_max_abs_nm) >= 1.0) => {
                format!("{s}: any controller that tracks this reference needs ≥ 1 N·m")
            }
            Some(s) => format!(
                "{s}, below 1 N·m: the rest is switching ripple the 5 Hz low-pass leaves (K1 = {:?})",
                c.k1
            ),
            None => "the equivalent torque exceeds 1 N·m".to_string(),
        });
    } else if tau_raw >= 1.0 {
        v.why = Some(format!(
            "holds for the equivalent (low-passed) torque only ({}): raw τ chatters with amplitude ≈ 2K1 = {:.0} N·m at any step size",
            tau_star.unwrap_or_default(),
            2.0 * max3(c.k1)
        ));
    }
    incomplete(&mut v);
    out.push(v);

    let u_lp = m.u_lp_range_settled_n[1];
    let mut v = Verdict {
        id: "u",
        value: format!(
            "{u_lp:.2} N low-passed (raw {:.2} … {:.2})",
            m.u_range_settled_n[0], m.u_range_settled_n[1]
        ),
        holds: u_lp < 26.0,
        why: None,
    };
    let u_star = demand.map(|d| {
        let tilt_deg = d.tilt_min.clamp(-1.0, 1.0).acos().to_degrees();
        format!(
            "u = u_eq/(cosθcosφ): the reference tilts the vehicle by up to {tilt_deg:.0}° (cosθ_d cosφ_d ≥ {:.2}) while |d_z| ≤ {:.1} N must be rejected; the inverse dynamics u* = (mg + m z̈_d + k_z ż_d − d_z)/(cosθ_d cosφ_d) peak at {:.2} N (t = {:.2} s, cosθ_d cosφ_d = {:.2}, d_z = {:.2} N)",
            d.tilt_min,
            d.force_z_max_abs_n,
            d.thrust_max_n,
            d.thrust_max_t_s,
            d.tilt_at_thrust_max,
            d.force_z_at_thrust_max_n
        )
    });
    let marginal = demand.is_some_and(|d| (d.thrust_max_n - 26.0).abs() < 0.05 * 26.0);
    if !v.holds {
        let offset = if m.t_settle_ez_5cm_s.is_none() {
            format!(
                "; the altitude does not track (mean e_z over the window {:.3} m), so u is not u*",
                m.ez_mean_window_m
            )
        } else {
            String::new()
        };
        v.why = Some(match &u_star {
            Some(s) => format!(
                "{s}{}{offset}",
                if marginal {
                    " — 26 N is marginal for any controller that tracks"
                } else {
                    ""
                }
            ),
            None => "the equivalent thrust exceeds 26 N".to_string(),
        });
    } else if marginal {
        v.why = Some(format!(
            "holds narrowly: {}; raw u chatters with ≈ 2k1z/(cosθcosφ)",
            u_star.unwrap_or_default()
        ));
    } else if m.u_range_settled_n[1] - m.u_range_settled_n[0] > 2.0 {
        v.why = Some(format!(
            "holds for the low-passed thrust only: raw u chatters with ≈ 2k1z/(cosθcosφ) ≈ {:.0} N",
            2.0 * c.k1z_n
        ));
    }
    incomplete(&mut v);
    out.push(v);

    let mut v = Verdict {
        id: "f",
        value: format!(
            "{:.2} N equivalent (raw {:.1} … {:.1})",
            m.rotor_lp_range_n[1], m.rotor_range_n[0], m.rotor_range_n[1]
        ),
        holds: m.rotor_lp_range_n[1] < 11.0,
        why: None,
    };
    let before_switch = m.first_switch_s.is_none_or(|ts| m.rotor_lp_peak_t_s < ts);
    if !v.holds {
        v.why = Some(if p_zero {
            format!(
                "the initial torque kick of p(0) = 0 asks the rotors for {:.0} … {:.0} N; after t ≥ {} s the low-passed range is {:.1} … {:.1} N",
                m.rotor_range_n[0],
                m.rotor_range_n[1],
                m.settle_after_s,
                m.rotor_lp_range_settled_n[0],
                m.rotor_lp_range_settled_n[1]
            )
        } else if before_switch {
            format!(
                "the initial transient: at t = {:.2} s, before the law first switches ({}), one rotor is asked for {:.1} N (a smooth raw thrust, its own equivalent); after t ≥ {} s the low-passed range is {:.1} … {:.1} N",
                m.rotor_lp_peak_t_s,
                t(m.first_switch_s),
                m.rotor_lp_range_n[1],
                m.settle_after_s,
                m.rotor_lp_range_settled_n[0],
                m.rotor_lp_range_settled_n[1]
            )
        } else {
            format!(
                "the equivalent thrust and torques combine to {:.1} N on one rotor at t = {:.2} s",
                m.rotor_lp_range_n[1], m.rotor_lp_peak_t_s
            )
        });
    } else if m.rotor_range_n[0] < 0.0 {
        v.why = Some(format!(
            "holds for the equivalent thrusts; raw thrusts chatter below zero for {:.2} s (infeasible for real rotors)",
            m.time_negative_thrust_s
        ));
    }
    incomplete(&mut v);
    out.push(v);

    let nmax = max3(m.nhat_max_abs);
    let nwin = max3(m.nhat_max_abs_window);
    let nbefore = max3(m.nhat_max_abs_before_window);
    let bound = nn_bound(c);
    let within = nmax.is_finite() && nmax <= bound;
    // NaN (a window that is not inside the run) fails the comparison: no verdict on growth.
    let no_growth = nwin <= nbefore || (nwin == 0.0 && nbefore == 0.0);
    let mut v = Verdict {
        id: "nn",
        value: format!(
            "max |n̂_i| = {nmax:.3} ≤ {bound:.1} of (38); window {nwin:.2e} vs {nbefore:.2e} before it"
        ),
        holds: m.completed && within && no_growth,
        why: None,
    };
    if !within {
        v.why = Some(format!(
            "|n̂| = {nmax:.3} exceeds Σ T_i/ε1 = {bound:.1}, the bound the update law (38) implies: the NN diverged"
        ));
    } else if !no_growth {
        v.why = Some(if nwin.is_nan() || nbefore.is_nan() {
            "the steady window is not inside the run: growth not measured".to_string()
        } else {
            format!("|n̂| grows: {nwin:.3e} over the steady window against {nbefore:.3e} before it")
        });
    }
    incomplete(&mut v);
    out.push(v);
    out
}
