//! The claims of the paper's Section 5, measured on a run, with a verdict and, where a claim
//! fails, a short reason derived from the scenario and the errata analysis
//! (`docs/paper-notes.md`). The claims are a table ([`CLAIMS`]): each row is the paper's words,
//! what is measured, and one function that judges a run.

use quadctl_sim::Simulation;
use quadctl_sim::analysis::Metrics;
use quadctl_sim::check::Demand;
use quadctl_sim::config::{FilterInitConfig, LawConfig, Scenario, Xian2015Config};

/// A claim of Section 5 and how quadctl measures it.
#[derive(Clone, Copy, Debug)]
pub struct Claim {
    /// Short identifier (`e0`, `nn`, ...), the key of the claims table.
    pub id: &'static str,
    /// The paper's words.
    pub paper: &'static str,
    /// What is measured and the threshold used.
    pub measure: &'static str,
    /// The measured value, the verdict, and why it fails (or holds only in part).
    judge: fn(&Ctx<'_>) -> Judged,
    /// The metrics the verdict reads that a short run may leave not computed: then it cannot
    /// hold (their placeholders, ±inf, would pass any bound).
    reads: &'static [&'static str],
}

/// What a claim's judge returns.
struct Judged {
    value: String,
    holds: bool,
    why: Option<String>,
}

/// The claims of Section 5, in the paper's order.
pub const CLAIMS: &[Claim] = &[
    Claim {
        id: "e0",
        paper: "e0 → 1 in < 1 s (R16: printed \"→ 0\")",
        measure: "first time after which |e0| ≥ 0.99 for good < 1 s",
        judge: e0,
        reads: &[],
    },
    Claim {
        id: "ev",
        paper: "e_v → 0 in < 10 s",
        measure: "first time after which ‖e_v‖∞ < 1e-2 for good < 10 s",
        judge: ev,
        reads: &[],
    },
    Claim {
        id: "ez",
        paper: "e_z → 0 in < 1 s",
        measure: "first time after which |e_z| < 5 cm for good < 1 s",
        judge: ez,
        reads: &[],
    },
    Claim {
        id: "omega",
        paper: "max |ω| ≈ 18°/s",
        measure: "max_i,t |ω_i| within ±25 % of 18°/s (all t)",
        judge: omega,
        // The verdict is on all t; the rate after `omega_after_s` only explains it.
        reads: &["omega_max_abs_deg_s"],
    },
    Claim {
        id: "tau",
        paper: "τ settles < 1 N·m",
        measure: "max |τ_i| equivalent (5 Hz low-pass of the full-rate signal), t ≥ 5 s, < 1 N·m (raw shown)",
        judge: tau,
        reads: &["tau_lp_max_abs_settled_nm", "tau_max_abs_settled_nm"],
    },
    Claim {
        id: "u",
        paper: "u settles < 26 N",
        measure: "max u equivalent (5 Hz low-pass of the full-rate signal), t ≥ 5 s, < 26 N (raw shown)",
        judge: u,
        reads: &["u_lp_range_settled_n", "u_range_settled_n"],
    },
    Claim {
        id: "f",
        paper: "f_i < 11 N",
        measure: "max f_i equivalent, all t (raw before the first switch), < 11 N (raw shown)",
        judge: rotors,
        reads: &["rotor_lp_range_n", "rotor_range_n"],
    },
    Claim {
        id: "nn",
        paper: "NN outputs bounded (always stable)",
        measure: "run completes, max |n̂_i| ≤ Σ T_i/ε1 (the bound (38) implies), and no growth: max over the steady window ≤ max before it",
        judge: nn,
        reads: &[
            "nhat_max_abs",
            "nhat_max_abs_window",
            "nhat_max_abs_before_window",
        ],
    },
];

/// One measured claim.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Verdict {
    /// The claim's [`Claim::id`].
    pub id: &'static str,
    /// The measured value, as the report shows it.
    pub value: String,
    /// Whether the run satisfies the claim.
    pub holds: bool,
    /// Why the claim fails (or holds only in part); `None` when it simply holds.
    pub why: Option<String>,
}

/// `v` with two decimals, or as many more (up to 12) as it takes for the printed number to be
/// on the same side of `bound` as `v` is: 25.9996 against 26 prints `25.9996`, not `26.00`.
fn beside(v: f64, bound: f64) -> String {
    for d in 2..=12 {
        let s = format!("{v:.d$}");
        if s.parse::<f64>()
            .is_ok_and(|p| p.total_cmp(&bound) == v.total_cmp(&bound))
        {
            return s;
        }
    }
    format!("{v:e}")
}

/// A settling time (the claims compare them with 1 s).
fn t(v: Option<f64>) -> String {
    v.map_or("never".to_string(), |x| format!("{} s", beside(x, 1.0)))
}

fn max3(a: [f64; 3]) -> f64 {
    a.into_iter().fold(f64::NAN, f64::max)
}

/// The bound on |n̂_i| that (38) implies with Ŵ(0) = 0 (R8): `σ_k ∈ (0, 1)` and `|sat| ≤ 1` give
/// `d|Ŵ_kj|/dt ≤ −ε1|Ŵ_kj| + T_k`, so `|Ŵ_kj(t)| < T_k/ε1` and `|n̂_j| = |Σ_k Ŵ_kj σ_k| < Σ_k T_k/ε1`.
pub fn nn_bound(c: &Xian2015Config) -> f64 {
    if c.nn_enabled {
        c.nn_update_gain.iter().sum::<f64>() / c.eps1
    } else {
        0.0
    }
}

/// Everything a judge may read: the run's metrics and what the scenario implies.
struct Ctx<'a> {
    m: &'a Metrics,
    c: &'a Xian2015Config,
    p_zero: bool,
    mg: f64,
    /// The gravity feed-forward m̂g (N).
    ff: f64,
    /// The hover offset (mg − m̂g − k1z)/(1 + k2z(k2z+1)/(k2z+3)) of (66), (70), (79) (m).
    offset: f64,
    /// e_z(0) = z_d(0) − z(0) (m).
    ez0: f64,
    /// The reference's peak ‖ω_d‖ and |ω_d,i| (rad/s).
    wd_norm: f64,
    wd_axis: f64,
    /// The inverse dynamics of the reference over the settled part of the run: what any
    /// controller that tracks must deliver on average.
    demand: Option<Demand>,
}

impl<'a> Ctx<'a> {
    /// `built` is `sc` built (none when it does not build).
    fn new(
        m: &'a Metrics,
        sc: &Scenario,
        built: Option<&Simulation>,
        c: &'a Xian2015Config,
    ) -> Self {
        let mg = sc.plant.mass_kg * sc.plant.gravity_m_s2;
        let ff = c.mass_estimate_kg * quadctl_sim::scenario::NOMINAL_G_M_S2;
        let k2z = c.k2z;
        let ez0 = built.map_or(f64::NAN, |b| {
            use quadctl_sim::reference::AltitudeReference;
            b.altitude_ref().at(0.0).z_m - sc.initial.z_m
        });
        let (wd_norm, wd_axis) = built.map_or((f64::NAN, f64::NAN), |b| {
            use quadctl_sim::reference::AttitudeReference;
            let n = (sc.sim.t_final_s / 1e-3).round() as usize;
            (0..=n).fold((0.0f64, 0.0f64), |(a, x), i| {
                let w = b.attitude_ref().omega_d(i as f64 * 1e-3);
                (a.max(w.norm()), x.max(w.amax()))
            })
        });
        Self {
            m,
            c,
            p_zero: c.attitude_filter_init == FilterInitConfig::PZero,
            mg,
            ff,
            offset: (mg - ff - c.k1z_n) / (1.0 + k2z * (k2z + 1.0) / (k2z + 3.0)),
            ez0,
            wd_norm,
            wd_axis,
            demand: built
                .map(|b| quadctl_sim::check::demand_of(b, m.settle_after_s, m.lp_valid_s[1])),
        }
    }
}

/// Measures every claim on one run.
pub fn evaluate(m: &Metrics, sc: &Scenario) -> Vec<Verdict> {
    evaluate_built(m, sc, sc.build().ok().as_ref())
}

/// [`evaluate`] of a run whose scenario is already built (`built` is `sc.build()`, none when it
/// does not build).
pub fn evaluate_built(m: &Metrics, sc: &Scenario, built: Option<&Simulation>) -> Vec<Verdict> {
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
    let ctx = Ctx::new(m, sc, built, c);
    CLAIMS
        .iter()
        .map(|claim| {
            let j = (claim.judge)(&ctx);
            let mut v = Verdict {
                id: claim.id,
                value: j.value,
                holds: j.holds,
                why: j.why,
            };
            if let Some((k, why)) = claim
                .reads
                .iter()
                .find_map(|k| m.not_computed.get(*k).map(|w| (k, w)))
            {
                v.holds = false;
                v.value = format!("not computed (`{k}`)");
                v.why = Some(format!("`{k}` was not computed: {why}"));
            }
            if !m.completed {
                v.holds = false;
                v.why = Some(format!(
                    "the run stopped early ({})",
                    m.failure.clone().unwrap_or_default()
                ));
            }
            v
        })
        .collect()
}

fn e0(x: &Ctx<'_>) -> Judged {
    let (m, c) = (x.m, x.c);
    let holds = m.t_settle_e0_0p99_s.is_some_and(|v| v < 1.0);
    Judged {
        value: t(m.t_settle_e0_0p99_s),
        holds,
        why: (!holds).then(|| {
            format!(
                "|e0| ≥ 0.999 only after {}; with K1 = {:?} and k2 = {} the attitude error decays over seconds, not within 1 s",
                t(m.t_settle_e0_0p999_s),
                c.k1,
                c.k2
            )
        }),
    }
}

fn ev(x: &Ctx<'_>) -> Judged {
    let holds = x.m.t_settle_ev_inf_1em2_s.is_some_and(|v| v < 10.0);
    Judged {
        value: t(x.m.t_settle_ev_inf_1em2_s),
        holds,
        why: (!holds).then(|| "e_v does not settle below 1e-2 within 10 s".to_string()),
    }
}

fn ez(x: &Ctx<'_>) -> Judged {
    let (m, c) = (x.m, x.c);
    let holds = m.t_settle_ez_5cm_s.is_some_and(|v| v < 1.0);
    let why = (!holds).then(|| {
        if c.k1z_n + x.ff < x.mg && x.offset > 0.05 {
            format!(
                "no integral action and k1z + m̂g = {:.1} N < mg = {:.2} N: hover offset e_z* = (mg − m̂g − k1z)/(1 + k2z(k2z+1)/(k2z+3)) = {:.3} m (measured mean {:.3} m); condition (82) is violated",
                c.k1z_n + x.ff,
                x.mg,
                x.offset,
                m.ez_mean_window_m
            )
        } else {
            format!(
                "on the sliding surface e_z + e_fz = 0 the error obeys ë + 2ė + 3e = 0 (the filter's unit coefficients, whatever the gains): its envelope √1.5·|e_z(0)|·e^(−t) from e_z(0) = {:.2} m is below 5 cm only after ≈ {:.1} s",
                x.ez0,
                ((1.5f64).sqrt() * x.ez0.abs() / 0.05).ln().max(0.0)
            )
        }
    });
    Judged {
        value: format!(
            "{} (mean e_z over the window {:.3} m)",
            t(m.t_settle_ez_5cm_s),
            m.ez_mean_window_m
        ),
        holds,
        why,
    }
}

fn omega(x: &Ctx<'_>) -> Judged {
    let m = x.m;
    let wmax = max3(m.omega_max_abs_deg_s);
    let wafter = max3(m.omega_max_abs_after_deg_s);
    let holds = (wmax - 18.0).abs() <= 0.25 * 18.0;
    // A run that ends before `omega_after_s` has no rate after it (NaN, not computed).
    let after = if wafter.is_nan() {
        "not computed: the run ends first".to_string()
    } else {
        format!("{wafter:.1}°/s")
    };
    let why = (!holds).then(|| {
        if x.p_zero && wafter.is_nan() {
            format!(
                "p(0) = 0 gives r_f(0) = −(k2+1)e_v(0) and an initial torque kick of ≈ −2(k2+1)² e_v(0) per axis; the run ends before t = {} s, so the rate after the kick is not measured",
                m.omega_after_s
            )
        } else if x.p_zero {
            format!(
                "p(0) = 0 gives r_f(0) = −(k2+1)e_v(0) and an initial torque kick of ≈ −2(k2+1)² e_v(0) per axis; after it, max |ω| is {wafter:.1}°/s as in the paper"
            )
        } else {
            format!(
                "the rate is set by the reference (peak ‖ω_d‖ = {:.1}°/s, |ω_d,i| ≤ {:.1}°/s) and the initial error",
                x.wd_norm.to_degrees(),
                x.wd_axis.to_degrees()
            )
        }
    });
    Judged {
        value: format!("{wmax:.1}°/s (t ≥ {} s: {after})", m.omega_after_s),
        holds,
        why,
    }
}

fn tau(x: &Ctx<'_>) -> Judged {
    let (m, c) = (x.m, x.c);
    let tau_lp = max3(m.tau_lp_max_abs_settled_nm);
    let tau_raw = max3(m.tau_max_abs_settled_nm);
    let holds = tau_lp < 1.0;
    let tau_star = x.demand.map(|d| {
        format!(
            "the reference's inverse dynamics τ* = Jω̇_d − (Jω_d)×ω_d − N(ω_d) − τ_d peak at [{:.2}, {:.2}, {:.2}] N·m",
            d.torque_max_abs_nm[0], d.torque_max_abs_nm[1], d.torque_max_abs_nm[2]
        )
    });
    let why = if !holds {
        Some(match &tau_star {
            Some(s) if x.demand.is_some_and(|d| max3(d.torque_max_abs_nm) >= 1.0) => {
                format!("{s}: any controller that tracks this reference needs ≥ 1 N·m")
            }
            Some(s) => format!(
                "{s}, below 1 N·m: the rest is switching ripple the 5 Hz low-pass leaves (K1 = {:?})",
                c.k1
            ),
            None => "the equivalent torque exceeds 1 N·m".to_string(),
        })
    } else if tau_raw >= 1.0 {
        Some(format!(
            "holds for the equivalent (low-passed) torque only ({}): raw τ chatters with amplitude ≈ 2K1 = {:.0} N·m at any step size",
            tau_star.unwrap_or_default(),
            2.0 * max3(c.k1)
        ))
    } else {
        None
    };
    Judged {
        value: format!(
            "{} N·m low-passed (raw {})",
            beside(tau_lp, 1.0),
            beside(tau_raw, 1.0)
        ),
        holds,
        why,
    }
}

fn u(x: &Ctx<'_>) -> Judged {
    let (m, c) = (x.m, x.c);
    let u_lp = m.u_lp_range_settled_n[1];
    let holds = u_lp < 26.0;
    let u_star = x.demand.map(|d| {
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
    let marginal = x
        .demand
        .is_some_and(|d| (d.thrust_max_n - 26.0).abs() < 0.05 * 26.0);
    let why = if !holds {
        let offset = if m.t_settle_ez_5cm_s.is_none() {
            format!(
                "; the altitude does not track (mean e_z over the window {:.3} m), so u is not u*",
                m.ez_mean_window_m
            )
        } else {
            String::new()
        };
        Some(match &u_star {
            Some(s) => format!(
                "{s}{}{offset}",
                if marginal {
                    " — 26 N is marginal for any controller that tracks"
                } else {
                    ""
                }
            ),
            None => "the equivalent thrust exceeds 26 N".to_string(),
        })
    } else if marginal {
        Some(format!(
            "holds narrowly: {}; raw u chatters with ≈ 2k1z/(cosθcosφ)",
            u_star.unwrap_or_default()
        ))
    } else if m.u_range_settled_n[1] - m.u_range_settled_n[0] > 2.0 {
        Some(format!(
            "holds for the low-passed thrust only: raw u chatters with ≈ 2k1z/(cosθcosφ) ≈ {:.0} N",
            2.0 * c.k1z_n
        ))
    } else {
        None
    };
    Judged {
        value: format!(
            "{} N low-passed (raw {:.2} … {})",
            beside(u_lp, 26.0),
            m.u_range_settled_n[0],
            beside(m.u_range_settled_n[1], 26.0)
        ),
        holds,
        why,
    }
}

fn rotors(x: &Ctx<'_>) -> Judged {
    let m = x.m;
    let holds = m.rotor_lp_range_n[1] < 11.0;
    let before_switch = m.first_switch_s.is_none_or(|ts| m.rotor_lp_peak_t_s < ts);
    let settled = if m.rotor_lp_range_settled_n.iter().all(|v| v.is_finite()) {
        format!(
            "after t ≥ {} s the low-passed range is {:.1} … {:.1} N",
            m.settle_after_s, m.rotor_lp_range_settled_n[0], m.rotor_lp_range_settled_n[1]
        )
    } else {
        format!("the range after t ≥ {} s is not computed", m.settle_after_s)
    };
    let why = if !holds {
        Some(if x.p_zero {
            format!(
                "the initial torque kick of p(0) = 0 asks the rotors for {:.0} … {:.0} N; {settled}",
                m.rotor_range_n[0], m.rotor_range_n[1]
            )
        } else if before_switch {
            format!(
                "the initial transient: at t = {:.2} s, before the law first switches ({}), one rotor is asked for {:.1} N (a smooth raw thrust, its own equivalent); {settled}",
                m.rotor_lp_peak_t_s,
                t(m.first_switch_s),
                m.rotor_lp_range_n[1]
            )
        } else {
            format!(
                "the equivalent thrust and torques combine to {:.1} N on one rotor at t = {:.2} s",
                m.rotor_lp_range_n[1], m.rotor_lp_peak_t_s
            )
        })
    } else if m.rotor_range_n[0] < 0.0 {
        Some(format!(
            "holds for the equivalent thrusts; raw thrusts chatter below zero for {:.2} s (infeasible for real rotors)",
            m.time_negative_thrust_s
        ))
    } else {
        None
    };
    Judged {
        value: format!(
            "{:.2} N equivalent (raw {:.1} … {:.1})",
            m.rotor_lp_range_n[1], m.rotor_range_n[0], m.rotor_range_n[1]
        ),
        holds,
        why,
    }
}

fn nn(x: &Ctx<'_>) -> Judged {
    let m = x.m;
    let nmax = max3(m.nhat_max_abs);
    let nwin = max3(m.nhat_max_abs_window);
    let nbefore = max3(m.nhat_max_abs_before_window);
    let bound = nn_bound(x.c);
    let within = nmax.is_finite() && nmax <= bound;
    // NaN (a window that is not inside the run) fails the comparison: no verdict on growth.
    let no_growth = nwin <= nbefore;
    let why = if !within {
        Some(format!(
            "|n̂| = {nmax:.3} exceeds Σ T_i/ε1 = {bound:.1}, the bound the update law (38) implies: the NN diverged"
        ))
    } else if !no_growth {
        Some(if nwin.is_nan() || nbefore.is_nan() {
            "the steady window is not inside the run: growth not measured".to_string()
        } else {
            format!("|n̂| grows: {nwin:.3e} over the steady window against {nbefore:.3e} before it")
        })
    } else {
        None
    };
    Judged {
        value: format!(
            "max |n̂_i| = {nmax:.3} ≤ {bound:.1} of (38); window {nwin:.2e} vs {nbefore:.2e} before it"
        ),
        holds: m.completed && within && no_growth,
        why,
    }
}

#[cfg(test)]
mod tests {
    use super::beside;

    #[test]
    fn a_value_is_printed_on_its_side_of_the_bound() {
        assert_eq!(beside(25.9996, 26.0), "25.9996");
        assert_eq!(beside(26.0004, 26.0), "26.0004");
        assert_eq!(beside(26.0, 26.0), "26.00");
        assert_eq!(beside(17.456, 26.0), "17.46");
        assert_eq!(beside(0.99999999, 1.0), "0.99999999");
        for v in [25.99999, 25.999999999, 26.000001, 1e-300, -3.0, 1e300] {
            let p: f64 = beside(v, 26.0).parse().unwrap();
            assert_eq!(p < 26.0, v < 26.0, "{v}");
        }
    }
}
