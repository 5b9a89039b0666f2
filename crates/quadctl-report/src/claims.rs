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
        measure: "max |τ_i| low-passed, t ≥ 5 s, < 1 N·m (raw shown)",
    },
    Claim {
        id: "u",
        paper: "u settles < 26 N",
        measure: "max u low-passed, t ≥ 5 s, < 26 N (raw shown)",
    },
    Claim {
        id: "f",
        paper: "f_i < 11 N",
        measure: "max f_i low-passed, all t, < 11 N (raw shown)",
    },
    Claim {
        id: "nn",
        paper: "NN outputs bounded (always stable)",
        measure: "run completes, n̂ finite, max |n̂| over the steady window ≤ max over the run",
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

    let tau_lp = max3(m.tau_lp_max_abs_settled_nm);
    let tau_raw = max3(m.tau_max_abs_settled_nm);
    let mut v = Verdict {
        id: "tau",
        value: format!("{tau_lp:.2} N·m low-passed (raw {tau_raw:.2})"),
        holds: tau_lp < 1.0,
        why: None,
    };
    if !v.holds {
        v.why = Some(format!(
            "the equivalent torque itself exceeds 1 N·m: the switching term −K1 sgn(·) (K1 = {:?}) is not averaged to zero by the 5 Hz low-pass",
            c.k1
        ));
    } else if tau_raw >= 1.0 {
        v.why = Some(format!(
            "holds for the equivalent (low-passed) torque only: raw τ chatters with amplitude ≈ 2K1 = {:.0} N·m at any step size",
            2.0 * c.k1[0]
        ));
    }
    incomplete(&mut v);
    out.push(v);

    let mut v = Verdict {
        id: "u",
        value: format!(
            "{:.2} N low-passed (raw {:.2} … {:.2})",
            m.u_lp_range_settled_n[1], m.u_range_settled_n[0], m.u_range_settled_n[1]
        ),
        holds: m.u_lp_range_settled_n[1] < 26.0,
        why: None,
    };
    if !v.holds {
        v.why = Some(format!(
            "u = u_eq/(cosθcosφ): the reference tilts the vehicle by up to 30° (cosθcosφ ≥ 0.87) and the 4 N disturbance must be rejected, so the equivalent thrust peaks near (mg + 4)/0.91 ≈ {:.1} N; raw u chatters with ≈ 2k1z = {:.0} N",
            (mg + 4.0) / 0.91,
            2.0 * c.k1z_n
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
            "{:.2} N low-passed (raw {:.1} … {:.1})",
            m.rotor_lp_range_n[1], m.rotor_range_n[0], m.rotor_range_n[1]
        ),
        holds: m.rotor_lp_range_n[1] < 11.0,
        why: None,
    };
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
        } else {
            format!(
                "the equivalent thrust and torques combine to {:.1} N on one rotor",
                m.rotor_lp_range_n[1]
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
    let mut v = Verdict {
        id: "nn",
        value: format!("max |n̂_i| = {nmax:.3} (window {nwin:.2e})"),
        holds: m.completed && nmax.is_finite() && nwin <= nmax,
        why: None,
    };
    if !v.holds {
        v.why = Some("n̂ grows or is not finite".to_string());
    }
    incomplete(&mut v);
    out.push(v);
    out
}
