//! Post-processing of a run: the metrics of `summary.json` (the low-pass of the equivalent
//! control in [`lowpass`], a run in [`simulate`]).

use crate::text::{num, num_prec};
use serde::Serialize;

use crate::config::MetricsConfig;
use crate::record::{FullRateStats, TimeSeries};
use crate::runner::RunOutcome;

pub mod lowpass;
mod simulate;

pub use lowpass::*;
pub use simulate::*;

/// The metrics of one run (`summary.json`). Times in s, angles in deg where the name says so.
/// A settling time is "the first time after which the condition holds for good"; `null` when it
/// never does by the end of the run.
#[derive(Clone, Debug, Default, Serialize, PartialEq, schemars::JsonSchema)]
pub struct Metrics {
    /// The run reached the horizon (no guard stopped it).
    pub completed: bool,
    /// Time the run reached (s): the horizon, or when a guard stopped it.
    pub t_end_s: f64,
    /// The error that stopped the run, as text; `null` when it completed.
    pub failure: Option<String>,
    /// The stopping guard's short name ([`crate::SimError::guard_name`]); `null` when it completed.
    pub failure_guard: Option<String>,
    /// RK4 steps taken.
    pub steps: u64,
    /// Wall-clock time of the integration (s).
    pub integrate_seconds: f64,
    /// Settling time of `|e0| ≥ 0.99` (s; attitude error angle below ≈ 16°, at e0 = +1 or −1:
    /// q and −q are one attitude); `null` for a run that did not complete.
    pub t_settle_e0_0p99_s: Option<f64>,
    /// Settling time of `|e0| ≥ 0.999` (s; below ≈ 5°, either sign).
    pub t_settle_e0_0p999_s: Option<f64>,
    /// Settling time of `max_i |e_v,i| < 1e-2` (s).
    pub t_settle_ev_inf_1em2_s: Option<f64>,
    /// Settling time of `max_i |e_v,i| < 1e-3` (s).
    pub t_settle_ev_inf_1em3_s: Option<f64>,
    /// Settling time of `|e_z| < 5 cm` (s).
    pub t_settle_ez_5cm_s: Option<f64>,
    /// Settling time of `|e_z| < 1 cm` (s).
    pub t_settle_ez_1cm_s: Option<f64>,
    /// `[start, end]` (s): the steady window `metrics.steady_window_s` of the `_window` metrics.
    pub window_s: [f64; 2],
    /// RMS of `‖e_v‖` over the recorded samples in the window.
    pub ev_norm_rms_window: f64,
    /// Largest `‖e_v‖` in the window.
    pub ev_norm_max_window: f64,
    /// RMS of `e_z` in the window (m).
    pub ez_rms_window_m: f64,
    /// Largest `|e_z|` in the window (m).
    pub ez_max_abs_window_m: f64,
    /// Mean of `e_z = z_d − z` in the window (m): a steady offset.
    pub ez_mean_window_m: f64,
    /// Largest `|ω_i|` over the run, per body axis (deg/s).
    pub omega_max_abs_deg_s: [f64; 3],
    /// Largest `|ω_i|` from `omega_after_s` on, per axis (deg/s); null (not computed) when the
    /// run ends before `omega_after_s`.
    pub omega_max_abs_after_deg_s: [f64; 3],
    /// `metrics.omega_after_s` (s): where `omega_max_abs_after_deg_s` starts.
    pub omega_after_s: f64,
    /// `metrics.settle_after_s` (s): where the `_settled` metrics start.
    pub settle_after_s: f64,
    /// Largest raw `|τ_i|` from `settle_after_s` on, per axis (N·m).
    pub tau_max_abs_settled_nm: [f64; 3],
    /// Largest equivalent (low-passed) `|τ_i|` from `settle_after_s` on, per axis (N·m; samples as in [`LpSupport`]).
    pub tau_lp_max_abs_settled_nm: [f64; 3],
    /// `[min, max]` of the raw thrust `u` from `settle_after_s` on (N).
    pub u_range_settled_n: [f64; 2],
    /// `[min, max]` of the equivalent thrust from `settle_after_s` on (N).
    pub u_lp_range_settled_n: [f64; 2],
    /// `[min, max]` of the four raw rotor thrusts over the run (N).
    pub rotor_range_n: [f64; 2],
    /// `[min, max]` of the four equivalent rotor thrusts over the run (N).
    pub rotor_lp_range_n: [f64; 2],
    /// `[min, max]` of the raw rotor thrusts from `settle_after_s` on (N).
    pub rotor_range_settled_n: [f64; 2],
    /// `[min, max]` of the equivalent rotor thrusts from `settle_after_s` on (N).
    pub rotor_lp_range_settled_n: [f64; 2],
    /// When the largest value of `rotor_lp_range_n` occurs (s).
    pub rotor_lp_peak_t_s: f64,
    /// Time with some rotor thrust below zero (s; physically infeasible, counted, not an error).
    pub time_negative_thrust_s: f64,
    /// Time with `z < 0` (s; the plant of (1) has no ground).
    pub time_below_ground_s: f64,
    /// Time the actuator model spent saturated (s).
    pub time_saturated_s: f64,
    /// Largest `|n̂_i|` of (37) over the run, per axis (0 for the baselines).
    pub nhat_max_abs: [f64; 3],
    /// Largest `|n̂_i|` in the steady window, per axis.
    pub nhat_max_abs_window: [f64; 3],
    /// Largest `|n̂_i|` before the steady window (t < window start), per axis: the NN has not
    /// grown when the window's maximum stays below it.
    pub nhat_max_abs_before_window: [f64; 3],
    /// First time a held `sgn` term changed value (s); `null` for a law that never switched.
    pub first_switch_s: Option<f64>,
    /// `[start, end]` (s): the interval in which low-passed samples enter the `_lp` extrema
    /// (see [`LpSupport`]); raw samples enter them before `first_switch_s`.
    pub lp_valid_s: [f64; 2],
    /// Metrics that could not be computed, with the reason (e.g. a steady window outside the
    /// run). Their values are `null`/NaN. Left out of `summary.json` when empty.
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub not_computed: std::collections::BTreeMap<String, String>,
    /// Total variation of `τ_i` per second in the window, from every step (N·m/s): chattering.
    pub tv_tau_per_s_window: [f64; 3],
    /// Total variation of `u` per second in the window, from every step (N/s).
    pub tv_u_per_s_window: f64,
    /// Sign changes per second of `sgn(e_v + e_f)` (axes 1–3) and `sgn(e_z + e_fz)` in the window.
    pub switch_rate_hz_window: [f64; 4],
    /// High-frequency power of τ_i in the window: mean square of `τ_i − τ_i,lp`, i.e. of what the
    /// zero-phase low-pass at `sim.lowpass_hz` removes ((N·m)²).
    pub tau_hf_power_window_nm2: [f64; 3],
    /// The same for u (N²).
    pub u_hf_power_window_n2: f64,
    /// Largest horizontal distance from the start (m); 0 for the altitude-only plant.
    pub xy_drift_max_m: f64,
    /// Control effort over the whole run: ∫‖τ‖² dt ((N·m)²·s) and ∫u² dt (N²·s), from the record.
    pub tau_energy_nm2_s: f64,
    /// ∫u² dt over the run (N²·s).
    pub u_energy_n2_s: f64,
    /// RMS of the position error `‖p_d − p‖` over the recorded samples in the window (m);
    /// `null` without a position trajectory.
    pub pos_err_rms_window_m: Option<f64>,
    /// Largest `‖p_d − p‖` in the window (m).
    pub pos_err_max_window_m: Option<f64>,
    /// Largest `‖p_d − p‖` over the run (m).
    pub pos_err_max_m: Option<f64>,
    /// Settling time of `‖p_d − p‖ < 5 cm` (s): from then on the run stays within 5 cm (after
    /// a step: the step's settling); `null` if it never settles or without a trajectory.
    pub t_settle_pos_5cm_s: Option<f64>,
}

fn settle_time(t: &[f64], ok: impl Fn(usize) -> bool) -> Option<f64> {
    let n = t.len();
    if n == 0 || !ok(n - 1) {
        return None;
    }
    match (0..n).rev().find(|&i| !ok(i)) {
        None => Some(t[0]),
        Some(i) => Some(t[i + 1]),
    }
}

/// The position metrics of a run that flies a position trajectory (`x_d` recorded).
fn position_metrics(m: &mut Metrics, ts: &TimeSeries, cfg: &MetricsConfig) {
    let (Some(xd), Some(yd)) = (ts.col("x_d"), ts.col("y_d")) else {
        return;
    };
    let (t, x, y, z, zd) = (
        ts.get("t"),
        ts.get("x"),
        ts.get("y"),
        ts.get("z"),
        ts.get("z_d"),
    );
    if t.is_empty() || !xd[0].is_finite() {
        return;
    }
    let e = |i: usize| {
        let (a, b, c) = (xd[i] - x[i], yd[i] - y[i], zd[i] - z[i]);
        (a * a + b * b + c * c).sqrt()
    };
    let [w0, w1] = cfg.steady_window_s;
    let inside: Vec<usize> = (0..t.len()).filter(|&i| t[i] >= w0 && t[i] <= w1).collect();
    if !inside.is_empty() {
        let ms = inside.iter().map(|&i| e(i) * e(i)).sum::<f64>() / inside.len() as f64;
        m.pos_err_rms_window_m = Some(ms.sqrt());
        m.pos_err_max_window_m = Some(inside.iter().map(|&i| e(i)).fold(0.0, f64::max));
    }
    m.pos_err_max_m = Some((0..t.len()).map(e).fold(0.0, f64::max));
    m.t_settle_pos_5cm_s = settle_time(t, |i| e(i) < 0.05);
}

/// `∫ f dt` by the trapezoid rule over the recorded samples.
fn effort(t: &[f64], f: &dyn Fn(usize) -> f64) -> f64 {
    (1..t.len())
        .map(|i| 0.5 * (f(i) + f(i - 1)) * (t[i] - t[i - 1]))
        .sum()
}

fn range(it: impl Iterator<Item = f64>) -> [f64; 2] {
    it.fold([f64::INFINITY, f64::NEG_INFINITY], |[lo, hi], v| {
        [lo.min(v), hi.max(v)]
    })
}

fn max_abs(it: impl Iterator<Item = f64>) -> f64 {
    it.fold(0.0, |m: f64, v| m.max(v.abs()))
}

/// `sqrt(mean(f(i)²))` over the samples `idx`; NaN when there are none.
fn rms_over(idx: &[usize], f: &dyn Fn(usize) -> f64) -> f64 {
    if idx.is_empty() {
        f64::NAN
    } else {
        (idx.iter().map(|&i| f(i).powi(2)).sum::<f64>() / idx.len() as f64).sqrt()
    }
}

/// `v`, or NaN when the samples it was taken over are `empty`.
fn nan_if_empty(empty: bool, v: f64) -> f64 {
    if empty { f64::NAN } else { v }
}

/// The recorded columns the metrics read, and the sample sets they are taken over.
struct Samples<'a> {
    t: &'a [f64],
    e0: &'a [f64],
    ez: &'a [f64],
    ev: [&'a [f64]; 3],
    w: [&'a [f64]; 3],
    tau: [&'a [f64]; 3],
    tau_lp: [&'a [f64]; 3],
    nhat: [&'a [f64]; 3],
    u: &'a [f64],
    u_lp: &'a [f64],
    f: [&'a [f64]; 4],
    f_lp: [&'a [f64]; 4],
    /// Where low-passed extrema can be trusted.
    sup: LpSupport,
    /// The steady window, the same within the low-pass support, the settled part
    /// (`t ≥ settle_after_s`) and the part before the window.
    win: Vec<usize>,
    win_lp: Vec<usize>,
    settled: Vec<usize>,
    before_window: Vec<usize>,
}

impl<'a> Samples<'a> {
    fn new(
        ts: &'a TimeSeries,
        stats: &FullRateStats,
        cfg: &MetricsConfig,
        lowpass_hz: f64,
    ) -> Self {
        let t = ts.get("t");
        let n = t.len();
        let col3 = |p: &str| {
            [
                ts.get(&format!("{p}1")),
                ts.get(&format!("{p}2")),
                ts.get(&format!("{p}3")),
            ]
        };
        let [w0, w1] = cfg.steady_window_s;
        let win: Vec<usize> = (0..n).filter(|&i| t[i] >= w0 && t[i] <= w1).collect();
        // Extrema of low-passed signals: no padding artefacts, raw values before the first switch.
        let sup = LpSupport::new(
            t.first().copied().unwrap_or(0.0),
            t.last().copied().unwrap_or(0.0),
            lowpass_hz,
            stats.first_switch_s,
        );
        Samples {
            t,
            e0: ts.get("e0"),
            ez: ts.get("e_z"),
            ev: [ts.get("ev1"), ts.get("ev2"), ts.get("ev3")],
            w: col3("w"),
            tau: col3("tau"),
            tau_lp: [ts.get("tau1_lp"), ts.get("tau2_lp"), ts.get("tau3_lp")],
            nhat: col3("nhat"),
            u: ts.get("u"),
            u_lp: ts.get("u_lp"),
            f: [ts.get("f1"), ts.get("f2"), ts.get("f3"), ts.get("f4")],
            f_lp: [
                ts.get("f1_lp"),
                ts.get("f2_lp"),
                ts.get("f3_lp"),
                ts.get("f4_lp"),
            ],
            sup,
            win_lp: win.iter().copied().filter(|&i| sup.lp_ok(t[i])).collect(),
            win,
            settled: (0..n).filter(|&i| t[i] >= cfg.settle_after_s).collect(),
            before_window: (0..n).filter(|&i| t[i] < w0).collect(),
        }
    }

    fn ev_inf(&self, i: usize) -> f64 {
        self.ev.iter().map(|c| c[i].abs()).fold(0.0, f64::max)
    }

    fn ev_norm(&self, i: usize) -> f64 {
        self.ev.iter().map(|c| c[i] * c[i]).sum::<f64>().sqrt()
    }

    /// The values of sample `i` of a raw column and its `_lp` twin that may enter an extremum.
    fn lp_vals(&self, raw: &[f64], lp: &[f64], i: usize) -> impl Iterator<Item = f64> + use<> {
        self.sup.values(self.t[i], raw[i], lp[i])
    }

    /// The range of the four rotor thrusts over the samples `idx`.
    fn rotors(&self, idx: &mut dyn Iterator<Item = usize>) -> [f64; 2] {
        range(idx.flat_map(|i| self.f.iter().map(move |c| c[i])))
    }

    /// The range of the four equivalent (low-passed) rotor thrusts over the samples `idx`.
    fn rotors_lp(&self, idx: &mut dyn Iterator<Item = usize>) -> [f64; 2] {
        range(idx.flat_map(|i| (0..4).flat_map(move |c| self.lp_vals(self.f[c], self.f_lp[c], i))))
    }

    /// When the largest equivalent rotor thrust occurs.
    fn rotor_lp_peak_t_s(&self) -> f64 {
        (0..self.t.len())
            .map(|i| {
                let v = (0..4)
                    .flat_map(|c| self.lp_vals(self.f[c], self.f_lp[c], i))
                    .fold(f64::NEG_INFINITY, f64::max);
                (v, self.t[i])
            })
            .fold(
                (f64::NEG_INFINITY, f64::NAN),
                |a, b| if b.0 > a.0 { b } else { a },
            )
            .1
    }

    /// The metrics that cannot be computed on these samples, with the reason.
    fn not_computed(
        &self,
        cfg: &MetricsConfig,
        t_end: f64,
    ) -> std::collections::BTreeMap<String, String> {
        let [w0, w1] = cfg.steady_window_s;
        let sup = self.sup;
        let mut not_computed = std::collections::BTreeMap::new();
        let mut mark = |empty: bool, keys: &[&str], why: &dyn Fn() -> String| {
            if empty {
                let why = why();
                for k in keys {
                    not_computed.insert(k.to_string(), why.clone());
                }
            }
        };
        mark(
            self.win.is_empty(),
            &[
                "ev_norm_rms_window",
                "ev_norm_max_window",
                "ez_rms_window_m",
                "ez_max_abs_window_m",
                "ez_mean_window_m",
                "nhat_max_abs_window",
                "tv_tau_per_s_window",
                "tv_u_per_s_window",
                "switch_rate_hz_window",
            ],
            &|| {
                format!(
                    "steady window [{}, {}] s is outside the run (0 … {} s)",
                    num(w0),
                    num(w1),
                    crate::text::approx(t_end)
                )
            },
        );
        mark(
            self.win_lp.is_empty(),
            &["tau_hf_power_window_nm2", "u_hf_power_window_n2"],
            &|| {
                let [a, b] = sup.lp_valid_s;
                if a >= b {
                    // The end effects of both ends overlap: no valid interval to print.
                    format!(
                        "the low-pass end effects ({} s from each end) cover the whole run (0 … {} s)",
                        num_prec(a, 3),
                        crate::text::approx(t_end)
                    )
                } else {
                    format!(
                        "no sample of the steady window [{}, {}] s lies outside the low-pass end effects (valid {} … {} s)",
                        num(w0),
                        num(w1),
                        num_prec(a, 3),
                        num_prec(b, 3)
                    )
                }
            },
        );
        mark(
            self.settled.is_empty(),
            &[
                "tau_max_abs_settled_nm",
                "tau_lp_max_abs_settled_nm",
                "u_range_settled_n",
                "u_lp_range_settled_n",
                "rotor_range_settled_n",
                "rotor_lp_range_settled_n",
            ],
            &|| {
                format!(
                    "metrics.settle_after_s = {} s is after the end of the run ({} s)",
                    num(cfg.settle_after_s),
                    num(t_end)
                )
            },
        );
        mark(
            !self.t.iter().any(|&t| t >= cfg.omega_after_s),
            &["omega_max_abs_after_deg_s"],
            &|| {
                format!(
                    "metrics.omega_after_s = {} s is after the end of the run ({} s)",
                    num(cfg.omega_after_s),
                    num(t_end)
                )
            },
        );
        mark(
            self.before_window.is_empty(),
            &["nhat_max_abs_before_window"],
            &|| {
                format!(
                    "the steady window starts at {} s, the run at 0 s: nothing before it",
                    num(w0)
                )
            },
        );
        not_computed
    }

    /// The settling times; none for a run that did not complete.
    fn settling(&self, m: &mut Metrics, completed: bool) {
        let (t, e0, ez) = (self.t, self.e0, self.ez);
        let settle = |ok: &dyn Fn(usize) -> bool| settle_time(t, ok).filter(|_| completed);
        // |e0|: q and −q are one attitude, and a run may settle at e0 = −1.
        m.t_settle_e0_0p99_s = settle(&|i| e0[i].abs() >= 0.99);
        m.t_settle_e0_0p999_s = settle(&|i| e0[i].abs() >= 0.999);
        m.t_settle_ev_inf_1em2_s = settle(&|i| self.ev_inf(i) < 1e-2);
        m.t_settle_ev_inf_1em3_s = settle(&|i| self.ev_inf(i) < 1e-3);
        m.t_settle_ez_5cm_s = settle(&|i| ez[i].abs() < 0.05);
        m.t_settle_ez_1cm_s = settle(&|i| ez[i].abs() < 0.01);
    }

    /// The errors, NN output and chattering over the steady window.
    fn window(&self, m: &mut Metrics, stats: &FullRateStats) {
        let (win, ez, nhat) = (&self.win, self.ez, &self.nhat);
        m.ev_norm_rms_window = rms_over(win, &|i| self.ev_norm(i));
        m.ev_norm_max_window = win
            .iter()
            .map(|&i| self.ev_norm(i))
            .fold(f64::NAN, f64::max);
        m.ez_rms_window_m = rms_over(win, &|i| ez[i]);
        m.ez_max_abs_window_m = nan_if_empty(win.is_empty(), max_abs(win.iter().map(|&i| ez[i])));
        m.ez_mean_window_m = nan_if_empty(
            win.is_empty(),
            win.iter().map(|&i| ez[i]).sum::<f64>() / win.len().max(1) as f64,
        );
        m.nhat_max_abs_window = core::array::from_fn(|k| {
            nan_if_empty(win.is_empty(), max_abs(win.iter().map(|&i| nhat[k][i])))
        });
        let before = &self.before_window;
        m.nhat_max_abs_before_window = core::array::from_fn(|k| {
            nan_if_empty(
                before.is_empty(),
                max_abs(before.iter().map(|&i| nhat[k][i])),
            )
        });
        let win_len = stats.window_steps as f64 * stats.step_s;
        let per_s = |x: f64| if win_len > 0.0 { x / win_len } else { f64::NAN };
        m.tv_tau_per_s_window = core::array::from_fn(|k| per_s(stats.tv_tau[k]));
        m.tv_u_per_s_window = per_s(stats.tv_u);
        m.switch_rate_hz_window = core::array::from_fn(|k| per_s(stats.switches[k] as f64));
        let (tau, tau_lp, u, u_lp) = (&self.tau, &self.tau_lp, self.u, self.u_lp);
        let rms_lp = |f: &dyn Fn(usize) -> f64| rms_over(&self.win_lp, f);
        m.tau_hf_power_window_nm2 =
            core::array::from_fn(|k| rms_lp(&|i| tau[k][i] - tau_lp[k][i]).powi(2));
        m.u_hf_power_window_n2 = rms_lp(&|i| u[i] - u_lp[i]).powi(2);
    }

    /// The controls after `settle_after_s`, raw and equivalent.
    fn settled(&self, m: &mut Metrics) {
        let (settled, tau, tau_lp, u, u_lp) =
            (&self.settled, &self.tau, &self.tau_lp, self.u, self.u_lp);
        m.tau_max_abs_settled_nm =
            core::array::from_fn(|k| max_abs(settled.iter().map(|&i| tau[k][i])));
        m.tau_lp_max_abs_settled_nm = core::array::from_fn(|k| {
            nan_if_empty(
                settled.is_empty(),
                max_abs(
                    settled
                        .iter()
                        .flat_map(|&i| self.lp_vals(tau[k], tau_lp[k], i)),
                ),
            )
        });
        m.u_range_settled_n = range(settled.iter().map(|&i| u[i]));
        m.u_lp_range_settled_n = range(settled.iter().flat_map(|&i| self.lp_vals(u, u_lp, i)));
        m.rotor_range_settled_n = self.rotors(&mut settled.iter().copied());
        m.rotor_lp_range_settled_n = self.rotors_lp(&mut settled.iter().copied());
    }
}

/// Computes [`Metrics`] from a recorded series that already carries the `_lp` columns, low-passed
/// at `lowpass_hz`.
pub fn metrics(
    ts: &TimeSeries,
    stats: &FullRateStats,
    out: &RunOutcome,
    cfg: &MetricsConfig,
    lowpass_hz: f64,
) -> Metrics {
    let s = Samples::new(ts, stats, cfg, lowpass_hz);
    let (t, n) = (s.t, s.t.len());
    let deg = 180.0 / core::f64::consts::PI;
    let (w, tau, u, nhat) = (&s.w, &s.tau, s.u, &s.nhat);
    let mut m = Metrics {
        completed: out.error.is_none(),
        t_end_s: out.t_end_s,
        failure: out.error.map(|e| e.to_string()),
        failure_guard: out.error.map(|e| e.guard_name().to_string()),
        steps: out.steps,
        integrate_seconds: out.integrate_seconds,
        window_s: cfg.steady_window_s,
        omega_max_abs_deg_s: core::array::from_fn(|k| deg * max_abs(w[k].iter().copied())),
        // Over nothing when the run ends first: not computed (it read 0).
        omega_max_abs_after_deg_s: core::array::from_fn(|k| {
            nan_if_empty(
                !t.iter().any(|&t| t >= cfg.omega_after_s),
                deg * max_abs(
                    (0..n)
                        .filter(|&i| t[i] >= cfg.omega_after_s)
                        .map(|i| w[k][i]),
                ),
            )
        }),
        omega_after_s: cfg.omega_after_s,
        settle_after_s: cfg.settle_after_s,
        rotor_range_n: s.rotors(&mut (0..n)),
        rotor_lp_range_n: s.rotors_lp(&mut (0..n)),
        rotor_lp_peak_t_s: s.rotor_lp_peak_t_s(),
        time_negative_thrust_s: stats.steps_negative_thrust as f64 * stats.step_s,
        time_below_ground_s: stats.steps_below_ground as f64 * stats.step_s,
        time_saturated_s: stats.steps_saturated as f64 * stats.step_s,
        nhat_max_abs: core::array::from_fn(|k| max_abs(nhat[k].iter().copied())),
        first_switch_s: stats.first_switch_s,
        lp_valid_s: s.sup.lp_valid_s,
        not_computed: s.not_computed(cfg, out.t_end_s),
        tau_energy_nm2_s: effort(t, &|i| {
            tau[0][i].powi(2) + tau[1][i].powi(2) + tau[2][i].powi(2)
        }),
        u_energy_n2_s: effort(t, &|i| u[i] * u[i]),
        xy_drift_max_m: {
            let (x, y) = (ts.get("x"), ts.get("y"));
            (0..n)
                .map(|i| (x[i] - x[0]).hypot(y[i] - y[0]))
                .fold(0.0, f64::max)
        },
        ..Default::default()
    };
    position_metrics(&mut m, ts, cfg);
    s.settling(&mut m, out.error.is_none());
    s.window(&mut m, stats);
    s.settled(&mut m);
    m
}
