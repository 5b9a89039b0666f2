//! Flat-output trajectories for the position loop (issue #9): position with its derivatives up to
//! snap, yaw with its first two. Config: `[reference] kind = "circle" …` ([`TrajectoryRef`]);
//! built (validated, the spline solved) into a [`Trajectory`].
//!
//! Every trajectory is written with [`Jet`]s (a value and its first four time derivatives,
//! combined with Leibniz's rule and Faà di Bruno's formula), so the derivatives are exact closed
//! forms, never finite differences; the tests check them against finite differences of the
//! position.
//!
//! * `hover`: a point and a yaw.
//! * `step`: rest to rest along the 9th-degree polynomial `126x⁵ − 420x⁶ + 540x⁷ − 315x⁸ + 70x⁹`,
//!   the lowest degree with zero derivatives 1–4 at both ends (snap continuous); yaw likewise.
//! * `circle`, `lemniscate` (Gerono's figure-8 `x = A sin φ`, `y = (A/2) sin 2φ`): at phase
//!   `φ(t)` whose rate ramps from 0 to `2π/period` over `ramp_s` along the 7th-degree smoothstep
//!   (zero derivatives 1–3 at the ends), so the vehicle can start at rest and snap is continuous.
//! * `min-snap`: piecewise 7th-degree polynomials through waypoints with given segment times
//!   (Mellinger & Kumar 2011). The unconstrained optimum of `∫‖p⁗‖²` is the spline whose pieces
//!   meet with continuous derivatives 1–6 (the optimality conditions of the problem) and rest at
//!   both ends (derivatives 1–3 zero; or the natural free-end conditions, 4–6 zero): `8M` linear
//!   conditions on the `8M` coefficients of `M` segments, banded when ordered knot by knot and
//!   solved once at build in `O(M)`. Yaw is splined the same way.
//! * `csv`: a recorded `t,x,y,z,yaw` file through the same spline, its rows the knots.

use core::ops::{Add, Mul};

use nalgebra::Vector3;
use quadctl_core::position::FlatSample;
use serde::{Deserialize, Serialize};

use crate::error::ConfigError;

/// A value and its first four time derivatives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Jet(pub [f64; 5]);

impl Jet {
    /// A constant.
    pub fn constant(v: f64) -> Self {
        Jet([v, 0.0, 0.0, 0.0, 0.0])
    }
    /// `k · self`.
    pub fn scale(self, k: f64) -> Self {
        Jet(self.0.map(|d| d * k))
    }
}

impl core::ops::Add for Jet {
    type Output = Jet;
    /// `self + o`.
    fn add(self, o: Self) -> Self {
        Jet(core::array::from_fn(|i| self.0[i] + o.0[i]))
    }
}

impl core::ops::Mul for Jet {
    type Output = Jet;
    /// `self · o` (Leibniz).
    fn mul(self, o: Self) -> Self {
        const BINOM: [[f64; 5]; 5] = [
            [1.0, 0.0, 0.0, 0.0, 0.0],
            [1.0, 1.0, 0.0, 0.0, 0.0],
            [1.0, 2.0, 1.0, 0.0, 0.0],
            [1.0, 3.0, 3.0, 1.0, 0.0],
            [1.0, 4.0, 6.0, 4.0, 1.0],
        ];
        Jet(core::array::from_fn(|n| {
            (0..=n).map(|k| BINOM[n][k] * self.0[k] * o.0[n - k]).sum()
        }))
    }
}

impl Jet {
    /// `(sin u, cos u)` (Faà di Bruno to the fourth derivative).
    pub fn sin_cos(self) -> (Self, Self) {
        let [u0, u1, u2, u3, u4] = self.0;
        let (s, c) = u0.sin_cos();
        // For h = f(u) with f' = g, f'' = −f: h⁽ⁿ⁾ in f(u0) = a, g(u0) = b.
        let comp = |a: f64, b: f64| {
            Jet([
                a,
                b * u1,
                -a * u1 * u1 + b * u2,
                -b * u1 * u1 * u1 - 3.0 * a * u1 * u2 + b * u3,
                a * u1.powi(4) - 6.0 * b * u1 * u1 * u2 - 3.0 * a * u2 * u2 - 4.0 * a * u1 * u3
                    + b * u4,
            ])
        };
        (comp(s, c), comp(c, -s))
    }
}

/// The jet in t of `Σ a_k x^k` at `x = (t − t0)/T` (`inv_t = 1/T`).
pub fn poly_jet(a: &[f64], x: f64, inv_t: f64) -> Jet {
    let mut out = [0.0; 5];
    let mut scale = 1.0;
    for (n, o) in out.iter_mut().enumerate() {
        // n-th derivative in x: Σ_k a_k k!/(k−n)! x^(k−n), by Horner.
        let mut v = 0.0;
        for k in (n..a.len()).rev() {
            let falling: f64 = ((k - n + 1)..=k).map(|j| j as f64).product();
            v = v * x + a[k] * falling;
        }
        *o = v * scale;
        scale *= inv_t;
    }
    Jet(out)
}

/// `126x⁵ − 420x⁶ + 540x⁷ − 315x⁸ + 70x⁹`: 0 → 1 with derivatives 1–4 zero at both ends.
const REST_TO_REST: [f64; 10] = [0.0, 0.0, 0.0, 0.0, 0.0, 126.0, -420.0, 540.0, -315.0, 70.0];
/// `∫σ` of the 7th-degree smoothstep `σ = 35x⁴ − 84x⁵ + 70x⁶ − 20x⁷`: `7x⁵ − 14x⁶ + 10x⁷ − 2.5x⁸`.
const SMOOTHSTEP_INTEGRAL: [f64; 9] = [0.0, 0.0, 0.0, 0.0, 0.0, 7.0, -14.0, 10.0, -2.5];

/// `0 → 1` over `[t0, t0 + T]` along [`REST_TO_REST`] (constant outside).
fn rest_to_rest(t: f64, t0: f64, dur: f64) -> Jet {
    if t <= t0 {
        Jet::constant(0.0)
    } else if t >= t0 + dur {
        Jet::constant(1.0)
    } else {
        poly_jet(&REST_TO_REST, (t - t0) / dur, 1.0 / dur)
    }
}

/// The phase `φ(t)` whose rate ramps from 0 to `w` over `ramp` (smoothstep), then stays.
fn ramped_phase(t: f64, w: f64, ramp: f64) -> Jet {
    if ramp == 0.0 {
        // No ramp: at full rate from t = 0 (and before).
        Jet([w * t, w, 0.0, 0.0, 0.0])
    } else if t <= 0.0 {
        Jet::constant(0.0)
    } else if t < ramp {
        poly_jet(&SMOOTHSTEP_INTEGRAL, t / ramp, 1.0 / ramp).scale(w * ramp)
    } else {
        Jet([w * (t - 0.5 * ramp), w, 0.0, 0.0, 0.0])
    }
}

/// A waypoint of a `min-snap` trajectory.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Waypoint {
    /// Position (m).
    pub position_m: [f64; 3],
    /// Yaw (rad); default 0.
    #[serde(default)]
    pub yaw_rad: f64,
}

/// The end conditions of a spline.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SplineEnds {
    /// At rest at both ends: velocity, acceleration and jerk zero.
    #[default]
    Rest,
    /// The natural conditions of minimum snap with free ends: derivatives 4–6 zero (for a path
    /// that starts or ends in motion).
    Natural,
}

/// The trajectories quadctl ships (`[reference] kind = …`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum TrajectoryRef {
    /// Hold a point with a yaw.
    Hover {
        /// Position (m).
        position_m: [f64; 3],
        /// Yaw (rad).
        #[serde(default)]
        yaw_rad: f64,
    },
    /// Rest to rest from `from_m` to `to_m` over `duration_s`, starting at `start_s`.
    Step {
        /// Start position (m).
        from_m: [f64; 3],
        /// End position (m).
        to_m: [f64; 3],
        /// When the step starts (s).
        start_s: f64,
        /// How long it takes (s), positive.
        duration_s: f64,
        /// Yaw at the start (rad).
        #[serde(default)]
        from_yaw_rad: f64,
        /// Yaw at the end (rad), reached along the same profile.
        #[serde(default)]
        to_yaw_rad: f64,
    },
    /// A horizontal circle `c + r(cos φ − 1, sin φ, 0)` (starting at `c`, heading +y).
    Circle {
        /// Start point (m).
        start_m: [f64; 3],
        /// Radius (m), positive.
        radius_m: f64,
        /// Period of one lap at full speed (s), positive.
        period_s: f64,
        /// Time over which the angular rate ramps up from 0 (s), non-negative.
        #[serde(default)]
        ramp_s: f64,
        /// Yaw (rad), constant.
        #[serde(default)]
        yaw_rad: f64,
    },
    /// Gerono's lemniscate, a figure-8 in the horizontal plane: `c + (A sin φ, (A/2) sin 2φ, 0)`.
    Lemniscate {
        /// Centre, where it starts (m).
        center_m: [f64; 3],
        /// Half-width `A` along x (m), positive.
        amplitude_m: f64,
        /// Period of one figure-8 at full speed (s), positive.
        period_s: f64,
        /// Time over which the phase rate ramps up from 0 (s), non-negative.
        #[serde(default)]
        ramp_s: f64,
        /// Yaw (rad), constant.
        #[serde(default)]
        yaw_rad: f64,
    },
    /// Minimum snap through waypoints with given segment times (module docs).
    MinSnap {
        /// The waypoints (at least 2).
        waypoints: Vec<Waypoint>,
        /// Duration of each segment (s, one fewer than the waypoints, each positive).
        segment_times_s: Vec<f64>,
        /// When the first segment starts (s).
        #[serde(default)]
        start_s: f64,
        /// End conditions (default rest).
        #[serde(default)]
        ends: SplineEnds,
    },
    /// A recorded path: a CSV file with the header `t,x,y,z,yaw` (s, m, m, m, rad; the yaw
    /// unwrapped across ±π) and strictly increasing `t`, interpolated by the minimum-snap spline through its rows (C⁶: snap is
    /// continuous), held at the first and last rows outside their span. Read when the scenario
    /// is built; a relative path is relative to the working directory.
    Csv {
        /// The file.
        path: String,
        /// End conditions (default rest).
        #[serde(default)]
        ends: SplineEnds,
    },
}

fn invalid(field: String, value: impl core::fmt::Debug, reason: &str) -> ConfigError {
    ConfigError::Invalid {
        field,
        value: format!("{value:?}"),
        reason: reason.into(),
    }
}

fn finite3(at: &str, name: &str, v: &[f64; 3]) -> Result<(), ConfigError> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(invalid(format!("{at}.{name}[{i}]"), v[i], "must be finite")),
        None => Ok(()),
    }
}

fn finite(at: &str, name: &str, v: f64) -> Result<(), ConfigError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(invalid(format!("{at}.{name}"), v, "must be finite"))
    }
}

fn positive(at: &str, name: &str, v: f64) -> Result<(), ConfigError> {
    if v > 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(invalid(
            format!("{at}.{name}"),
            v,
            "must be positive and finite",
        ))
    }
}

fn non_negative(at: &str, name: &str, v: f64) -> Result<(), ConfigError> {
    if v >= 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(invalid(
            format!("{at}.{name}"),
            v,
            "must be non-negative and finite",
        ))
    }
}

/// Most segments a `min-snap` trajectory may have (≈ 2 KB each while building).
pub const MAX_SEGMENTS: usize = 10_000;

impl TrajectoryRef {
    /// Validates every field (errors name the key path below `at`, e.g. `reference`) and builds
    /// the trajectory.
    pub fn build(&self, at: &str) -> Result<Trajectory, ConfigError> {
        match self {
            TrajectoryRef::Hover {
                position_m,
                yaw_rad,
            } => {
                finite3(at, "position_m", position_m)?;
                finite(at, "yaw_rad", *yaw_rad)?;
            }
            TrajectoryRef::Step {
                from_m,
                to_m,
                start_s,
                duration_s,
                from_yaw_rad,
                to_yaw_rad,
            } => {
                finite3(at, "from_m", from_m)?;
                finite3(at, "to_m", to_m)?;
                non_negative(at, "start_s", *start_s)?;
                positive(at, "duration_s", *duration_s)?;
                finite(at, "from_yaw_rad", *from_yaw_rad)?;
                finite(at, "to_yaw_rad", *to_yaw_rad)?;
            }
            TrajectoryRef::Circle {
                start_m,
                radius_m,
                period_s,
                ramp_s,
                yaw_rad,
            } => {
                finite3(at, "start_m", start_m)?;
                positive(at, "radius_m", *radius_m)?;
                positive(at, "period_s", *period_s)?;
                non_negative(at, "ramp_s", *ramp_s)?;
                finite(at, "yaw_rad", *yaw_rad)?;
            }
            TrajectoryRef::Lemniscate {
                center_m,
                amplitude_m,
                period_s,
                ramp_s,
                yaw_rad,
            } => {
                finite3(at, "center_m", center_m)?;
                positive(at, "amplitude_m", *amplitude_m)?;
                positive(at, "period_s", *period_s)?;
                non_negative(at, "ramp_s", *ramp_s)?;
                finite(at, "yaw_rad", *yaw_rad)?;
            }
            TrajectoryRef::MinSnap {
                waypoints,
                segment_times_s,
                start_s,
                ends,
            } => {
                non_negative(at, "start_s", *start_s)?;
                if waypoints.len() < 2 {
                    return Err(invalid(
                        format!("{at}.waypoints"),
                        waypoints.len(),
                        "needs at least 2 waypoints",
                    ));
                }
                if waypoints.len() > MAX_SEGMENTS + 1 {
                    return Err(invalid(
                        format!("{at}.waypoints"),
                        waypoints.len(),
                        "at most 10001 waypoints (10000 segments)",
                    ));
                }
                for (k, w) in waypoints.iter().enumerate() {
                    finite3(&format!("{at}.waypoints[{k}]"), "position_m", &w.position_m)?;
                    finite(&format!("{at}.waypoints[{k}]"), "yaw_rad", w.yaw_rad)?;
                }
                if segment_times_s.len() + 1 != waypoints.len() {
                    return Err(invalid(
                        format!("{at}.segment_times_s"),
                        segment_times_s.len(),
                        "must have one entry fewer than `waypoints`",
                    ));
                }
                for (k, &d) in segment_times_s.iter().enumerate() {
                    positive(at, &format!("segment_times_s[{k}]"), d)?;
                }
                let knots: Vec<[f64; 4]> = waypoints
                    .iter()
                    .map(|w| {
                        let p = w.position_m;
                        [p[0], p[1], p[2], w.yaw_rad]
                    })
                    .collect();
                let spline = SnapSpline::through(&knots, segment_times_s, *start_s, *ends)
                    .ok_or_else(|| {
                        invalid(
                            format!("{at}.segment_times_s"),
                            segment_times_s,
                            "the minimum-snap system is singular for these times",
                        )
                    })?;
                return Ok(Trajectory {
                    spec: self.clone(),
                    spline: Some(spline),
                });
            }
            TrajectoryRef::Csv { path, ends } => {
                let text = std::fs::read_to_string(path).map_err(|e| {
                    invalid(format!("{at}.path"), path, &format!("cannot read: {e}"))
                })?;
                let spline = csv_spline(&text, &format!("{at}.path"), *ends)?;
                return Ok(Trajectory {
                    spec: self.clone(),
                    spline: Some(spline),
                });
            }
        }
        Ok(Trajectory {
            spec: self.clone(),
            spline: None,
        })
    }
}

/// Most rows a CSV trajectory may have: building the spline takes ≈ 2 KB a row (its band), so
/// the limit bounds it near 200 MB (100 s at 1 kHz).
pub const MAX_CSV_ROWS: usize = 100_000;

/// The spline through the rows of a `t,x,y,z,yaw` CSV text; errors name `at` and the line.
pub fn csv_spline(text: &str, at: &str, ends: SplineEnds) -> Result<SnapSpline, ConfigError> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let header: Vec<String> = match lines.next() {
        Some((_, h)) => h
            .split(',')
            .map(|c| c.trim().to_ascii_lowercase())
            .collect(),
        None => {
            return Err(invalid(
                at.into(),
                "",
                "the file is empty (expected the header `t,x,y,z,yaw`)",
            ));
        }
    };
    if header != ["t", "x", "y", "z", "yaw"] {
        return Err(invalid(
            at.into(),
            header.join(","),
            "the header must be `t,x,y,z,yaw`",
        ));
    }
    let mut times = Vec::new();
    let mut knots = Vec::new();
    for (i, line) in lines {
        let no = i + 1;
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        if cells.len() != 5 {
            return Err(invalid(
                format!("{at} line {no}"),
                line,
                "expected 5 values `t,x,y,z,yaw`",
            ));
        }
        let mut v = [0.0; 5];
        for (k, c) in cells.iter().enumerate() {
            v[k] = c
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| invalid(format!("{at} line {no}"), c, "not a finite number"))?;
        }
        if times.last().is_some_and(|&last| v[0] <= last) {
            return Err(invalid(
                format!("{at} line {no}"),
                v[0],
                "`t` must increase strictly",
            ));
        }
        if times.len() == MAX_CSV_ROWS {
            return Err(invalid(
                at.into(),
                MAX_CSV_ROWS + 1,
                "too many rows (at most 100000)",
            ));
        }
        // Yaw unwrapped: a logged yaw that wraps at ±π continues across the wrap.
        let mut yaw = v[4];
        if let Some(prev) = knots.last().map(|k: &[f64; 4]| k[3]) {
            yaw -= core::f64::consts::TAU * ((yaw - prev) / core::f64::consts::TAU).round();
        }
        times.push(v[0]);
        knots.push([v[1], v[2], v[3], yaw]);
    }
    if times.len() < 2 {
        return Err(invalid(at.into(), times.len(), "needs at least 2 rows"));
    }
    let dur: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
    SnapSpline::through(&knots, &dur, times[0], ends).ok_or_else(|| {
        invalid(
            at.into(),
            "",
            "the spline system is singular for these times",
        )
    })
}

/// A built trajectory: [`Trajectory::at`] gives the flat sample at any time.
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory {
    spec: TrajectoryRef,
    spline: Option<SnapSpline>,
}

fn flat_from_jets(p: [Jet; 3], yaw: Jet) -> FlatSample<f64> {
    let d = |k: usize| Vector3::new(p[0].0[k], p[1].0[k], p[2].0[k]);
    FlatSample {
        p_m: d(0),
        v_m_s: d(1),
        a_m_s2: d(2),
        j_m_s3: d(3),
        s_m_s4: d(4),
        yaw_rad: yaw.0[0],
        yaw_rate_rad_s: yaw.0[1],
        yaw_acc_rad_s2: yaw.0[2],
    }
}

impl Trajectory {
    /// The configuration it was built from.
    pub fn spec(&self) -> &TrajectoryRef {
        &self.spec
    }

    /// The flat sample at `t` (s).
    pub fn at(&self, t: f64) -> FlatSample<f64> {
        let k = Jet::constant;
        match &self.spec {
            TrajectoryRef::Hover {
                position_m,
                yaw_rad,
            } => FlatSample::hover(Vector3::from(*position_m), *yaw_rad),
            TrajectoryRef::Step {
                from_m,
                to_m,
                start_s,
                duration_s,
                from_yaw_rad,
                to_yaw_rad,
            } => {
                let s = rest_to_rest(t, *start_s, *duration_s);
                let p = core::array::from_fn(|i| k(from_m[i]).add(s.scale(to_m[i] - from_m[i])));
                flat_from_jets(p, k(*from_yaw_rad).add(s.scale(to_yaw_rad - from_yaw_rad)))
            }
            TrajectoryRef::Circle {
                start_m,
                radius_m: r,
                period_s,
                ramp_s,
                yaw_rad,
            } => {
                let phi = ramped_phase(t, core::f64::consts::TAU / period_s, *ramp_s);
                let (s, c) = phi.sin_cos();
                let p = [
                    k(start_m[0]).add(c.add(k(-1.0)).scale(*r)),
                    k(start_m[1]).add(s.scale(*r)),
                    k(start_m[2]),
                ];
                flat_from_jets(p, k(*yaw_rad))
            }
            TrajectoryRef::Lemniscate {
                center_m,
                amplitude_m: a,
                period_s,
                ramp_s,
                yaw_rad,
            } => {
                let phi = ramped_phase(t, core::f64::consts::TAU / period_s, *ramp_s);
                let (s, c) = phi.sin_cos();
                // sin 2φ = 2 sin φ cos φ
                let p = [
                    k(center_m[0]).add(s.scale(*a)),
                    k(center_m[1]).add(s.mul(c).scale(*a)),
                    k(center_m[2]),
                ];
                flat_from_jets(p, k(*yaw_rad))
            }
            TrajectoryRef::MinSnap { .. } | TrajectoryRef::Csv { .. } => {
                let sp = self.spline.as_ref().expect("built with its spline");
                let j = sp.at(t);
                flat_from_jets([j[0], j[1], j[2]], j[3])
            }
        }
    }

    /// The peak speed over `[0, t_end]` (sampled every 1 ms), for reports.
    pub fn peak_speed_m_s(&self, t_end: f64) -> f64 {
        let n = (t_end / 1e-3).ceil() as usize;
        (0..=n)
            .map(|i| self.at(i as f64 * 1e-3).v_m_s.norm())
            .fold(0.0, f64::max)
    }
}

/// Piecewise 7th-degree polynomials in 4 channels (x, y, z, yaw) through knots, C⁶ at interior
/// knots, at rest at both ends: the minimum-snap spline (module docs). Each segment's polynomial
/// is in the normalised time `x = (t − t_k)/T_k ∈ [0, 1]`.
#[derive(Clone, Debug, PartialEq)]
pub struct SnapSpline {
    start_s: f64,
    /// Segment start times (s), absolute.
    t0: Vec<f64>,
    /// Segment durations (s).
    dur: Vec<f64>,
    /// Coefficients `[segment][channel][power]`.
    coef: Vec<[[f64; 8]; 4]>,
}

/// `d^n/dx^n x^k` at `x`.
fn dpow(k: usize, n: usize, x: f64) -> f64 {
    if n > k {
        return 0.0;
    }
    let falling: f64 = ((k - n + 1)..=k).map(|j| j as f64).product();
    falling * x.powi((k - n) as i32)
}

impl SnapSpline {
    /// The spline through `knots` (one per segment boundary) with segment durations `dur`,
    /// starting at `start_s`; `None` when the shapes disagree (`knots.len() != dur.len() + 1`,
    /// no segment), a duration is not positive and finite, or the system is singular. The `8M`
    /// conditions are ordered knot by knot, so the system is banded (bandwidth 10) and solved in
    /// `O(M)` time and memory (≈ 2 KB a segment while building) by Gaussian elimination with
    /// partial pivoting. A continuity row is written in the normalised time of the segment
    /// before its knot and divided by `max(1, (T_(k−1)/T_k)^d)`, so its largest entry is O(1).
    pub fn through(
        knots: &[[f64; 4]],
        dur: &[f64],
        start_s: f64,
        ends: SplineEnds,
    ) -> Option<Self> {
        let m = dur.len();
        if m == 0 || knots.len() != m + 1 || dur.iter().any(|d| !(*d > 0.0 && d.is_finite())) {
            return None;
        }
        let n = 8 * m;
        // Two passes over the conditions: the bandwidth, then the entries.
        let (mut kl, mut ku) = (0, 0);
        conditions(knots, dur, ends, |i, terms, _| {
            for &(seg, ..) in terms {
                kl = kl.max(i.saturating_sub(8 * seg));
                ku = ku.max((8 * seg + 7).saturating_sub(i));
            }
        });
        let mut a = Band::new(n, kl, ku);
        let mut b = vec![0.0; 4 * n];
        conditions(knots, dur, ends, |i, terms, rhs| {
            for &(seg, d, x, scale) in terms {
                for k in 0..8 {
                    *a.at(i, 8 * seg + k) += scale * dpow(k, d, x);
                }
            }
            b[4 * i..4 * i + 4].copy_from_slice(&rhs);
        });
        a.solve(&mut b, 4)?;
        let mut t0 = Vec::with_capacity(m);
        let mut t = start_s;
        for d in dur {
            t0.push(t);
            t += d;
        }
        let coef = (0..m)
            .map(|s| core::array::from_fn(|ch| core::array::from_fn(|k| b[(8 * s + k) * 4 + ch])))
            .collect();
        Some(Self {
            start_s,
            t0,
            dur: dur.to_vec(),
            coef,
        })
    }

    /// The jets of the 4 channels at `t`: the polynomials on `[start, end]` (end points
    /// included), the end knots' values held outside (constant, derivatives zero — a jump in
    /// the derivatives there unless the ends are at rest).
    pub fn at(&self, t: f64) -> [Jet; 4] {
        let m = self.dur.len();
        let (seg, x) = if t <= self.start_s {
            (0, 0.0)
        } else {
            let s = self
                .t0
                .partition_point(|&t0| t0 <= t)
                .saturating_sub(1)
                .min(m - 1);
            let x = (t - self.t0[s]) / self.dur[s];
            (s, x.min(1.0))
        };
        let outside = t < self.start_s || t > self.t0[m - 1] + self.dur[m - 1] || t.is_nan();
        core::array::from_fn(|ch| {
            let j = poly_jet(&self.coef[seg][ch], x, 1.0 / self.dur[seg]);
            if outside { Jet::constant(j.0[0]) } else { j }
        })
    }
}

/// The spline's conditions in row order, each as `f(row, terms, rhs)` with terms
/// `(segment, derivative in x, x, scale)`: position and the end conditions at the start; at each
/// interior knot the position at the end of the segment before, continuity of derivatives 1–6,
/// the position at the start of the segment after; position and the end conditions at the end.
fn conditions(
    knots: &[[f64; 4]],
    dur: &[f64],
    ends: SplineEnds,
    mut f: impl FnMut(usize, &[(usize, usize, f64, f64)], [f64; 4]),
) {
    let m = dur.len();
    let end_derivs = match ends {
        SplineEnds::Rest => 1..=3,
        SplineEnds::Natural => 4..=6,
    };
    let mut row = 0;
    let mut cond = |terms: &[(usize, usize, f64, f64)], rhs: [f64; 4]| {
        f(row, terms, rhs);
        row += 1;
    };
    cond(&[(0, 0, 0.0, 1.0)], knots[0]);
    for d in end_derivs.clone() {
        cond(&[(0, d, 0.0, 1.0)], [0.0; 4]);
    }
    for k in 1..m {
        cond(&[(k - 1, 0, 1.0, 1.0)], knots[k]);
        for d in 1..=6 {
            // d/dt^d = T^-d d/dx^d; times T_(k−1)^d: p_(k−1)^(d)(1) − (T_(k−1)/T_k)^d p_k^(d)(0),
            // then divided by max(1, ratio) to keep the row O(1).
            let ratio = (dur[k - 1] / dur[k]).powi(d as i32);
            let s = 1.0 / ratio.max(1.0);
            cond(&[(k - 1, d, 1.0, s), (k, d, 0.0, -ratio * s)], [0.0; 4]);
        }
        cond(&[(k, 0, 0.0, 1.0)], knots[k]);
    }
    cond(&[(m - 1, 0, 1.0, 1.0)], knots[m]);
    for d in end_derivs {
        cond(&[(m - 1, d, 1.0, 1.0)], [0.0; 4]);
    }
}

/// A banded matrix in LAPACK's `gbtrf` layout: entry `(i, j)` at `ab[i][j + kl − i]`, room for
/// the fill-in of partial pivoting (up to `kl + ku` above the diagonal).
struct Band {
    n: usize,
    kl: usize,
    ku: usize,
    ab: Vec<f64>,
}

impl Band {
    fn new(n: usize, kl: usize, ku: usize) -> Self {
        Self {
            n,
            kl,
            ku,
            ab: vec![0.0; n * (2 * kl + ku + 1)],
        }
    }
    fn w(&self) -> usize {
        2 * self.kl + self.ku + 1
    }
    fn at(&mut self, i: usize, j: usize) -> &mut f64 {
        debug_assert!(j + self.kl >= i && j <= i + self.kl + self.ku);
        let w = self.w();
        &mut self.ab[i * w + j + self.kl - i]
    }
    fn get(&self, i: usize, j: usize) -> f64 {
        if j + self.kl < i || j > i + self.kl + self.ku {
            return 0.0;
        }
        self.ab[i * self.w() + j + self.kl - i]
    }

    /// Solves `A X = B` in place (`b` row-major, `m` columns) by Gaussian elimination with
    /// partial pivoting; `None` when a pivot is zero or a result not finite.
    fn solve(mut self, b: &mut [f64], m: usize) -> Option<()> {
        let (n, kl, ku) = (self.n, self.kl, self.ku);
        for k in 0..n {
            let last = (k + kl).min(n - 1);
            let p = (k..=last)
                .max_by(|&a, &c| self.get(a, k).abs().total_cmp(&self.get(c, k).abs()))?;
            if self.get(p, k) == 0.0 {
                return None;
            }
            let jmax = (k + kl + ku).min(n - 1);
            if p != k {
                for j in k..=jmax {
                    let (a, c) = (self.get(k, j), self.get(p, j));
                    *self.at(k, j) = c;
                    *self.at(p, j) = a;
                }
                for c in 0..m {
                    b.swap(k * m + c, p * m + c);
                }
            }
            let piv = self.get(k, k);
            for i in k + 1..=last {
                let f = self.get(i, k) / piv;
                if f == 0.0 {
                    continue;
                }
                for j in k..=jmax {
                    let v = self.get(k, j);
                    *self.at(i, j) -= f * v;
                }
                for c in 0..m {
                    b[i * m + c] -= f * b[k * m + c];
                }
            }
        }
        for i in (0..n).rev() {
            let jmax = (i + kl + ku).min(n - 1);
            for c in 0..m {
                let mut s = b[i * m + c];
                for j in i + 1..=jmax {
                    s -= self.get(i, j) * b[j * m + c];
                }
                b[i * m + c] = s / self.get(i, i);
            }
        }
        b.iter().all(|v| v.is_finite()).then_some(())
    }
}
