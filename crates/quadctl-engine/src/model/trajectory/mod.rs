//! Flat-output trajectories for the position loop: position with its derivatives up to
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
use std::path::Path;

use nalgebra::Vector3;
use quadctl_core::position::FlatSample;
use serde::{Deserialize, Serialize};

use crate::error::ConfigError;

mod jet;
mod spline;

pub use jet::*;
pub use spline::*;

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

fn invalid(field: String, value: impl core::fmt::Debug, reason: impl Into<String>) -> ConfigError {
    ConfigError::Invalid {
        field,
        value: format!("{value:?}"),
        reason: reason.into(),
    }
}

/// A position of the trajectory: finite and inside the divergence bound at which the engine
/// stops a run (a path out there could not be flown, and its spline overflows).
fn finite3(at: &str, name: &str, v: &[f64; 3]) -> Result<(), ConfigError> {
    use crate::runner::DIVERGENCE_POSITION_M as BOUND;
    match v.iter().position(|x| x.is_nan() || x.abs() >= BOUND) {
        Some(i) if v[i].is_finite() => Err(invalid(
            format!("{at}.{name}[{i}]"),
            v[i],
            format!("beyond {BOUND:.0e} m, the divergence bound at which the engine stops a run"),
        )),
        Some(i) => Err(invalid(format!("{at}.{name}[{i}]"), v[i], "must be finite")),
        None => Ok(()),
    }
}

/// The largest yaw (rad) a trajectory may reach: beyond it an `f64` angle keeps less than
/// 1e-10 rad of its heading (its spacing at 1e6 is 1.2e-10), so the heading flown is rounding.
pub const YAW_BOUND_RAD: f64 = 1e6;

/// The least time between two rows of a CSV trajectory (s).
pub const MIN_CSV_DT_S: f64 = 1e-6;

/// Natural ends (`p⁽⁴⁾ = p⁽⁵⁾ = p⁽⁶⁾ = 0` at both ends) need three segments: on one the six end
/// conditions force the septic to a cubic that two knots cannot fix, and on two they are
/// dependent too (the system is singular).
const NATURAL_MIN_KNOTS: usize = 4;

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
                if *ends == SplineEnds::Natural && waypoints.len() < NATURAL_MIN_KNOTS {
                    return Err(invalid(
                        format!("{at}.ends"),
                        "natural",
                        format!(
                            "natural ends need at least {NATURAL_MIN_KNOTS} waypoints (3 segments), these are {}: use ends = \"rest\" or add waypoints",
                            waypoints.len()
                        ),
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
                let text =
                    crate::text::read_bounded(Path::new(path), MAX_CSV_BYTES).map_err(|e| {
                        invalid(format!("{at}.path"), path, format!("cannot read: {e}"))
                    })?;
                // Its errors name the file with the key: `reference.path (traj.csv) line 3`.
                let spline = csv_spline(&text, &format!("{at}.path ({path})"), *ends)?;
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

/// Most bytes a CSV trajectory file may have, checked before it is read: 100,000 rows of five
/// numbers at full precision with spaces (≈ 130 bytes a row) and comments fit.
pub const MAX_CSV_BYTES: u64 = 32_000_000;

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
            crate::text::quoted(&header.join(",")),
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
                crate::text::quoted(line),
                "expected 5 values `t,x,y,z,yaw`",
            ));
        }
        let mut v = [0.0; 5];
        for (k, c) in cells.iter().enumerate() {
            v[k] = c
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| {
                    invalid(
                        format!("{at} line {no}"),
                        crate::text::quoted(c),
                        "not a finite number",
                    )
                })?;
        }
        if let Some(k) = (1..4).find(|&k| v[k].abs() >= crate::runner::DIVERGENCE_POSITION_M) {
            return Err(invalid(
                format!("{at} line {no}"),
                v[k],
                format!(
                    "`{}` is beyond 1e6 m, the divergence bound at which the engine stops a run",
                    ["t", "x", "y", "z"][k]
                ),
            ));
        }
        if v[4].abs() >= YAW_BOUND_RAD {
            return Err(invalid(
                format!("{at} line {no}"),
                v[4],
                "`yaw` is beyond 1e6 rad, where an angle keeps less than 1e-10 rad of its heading",
            ));
        }
        if times.last().is_some_and(|&last| v[0] <= last) {
            return Err(invalid(
                format!("{at} line {no}"),
                v[0],
                "`t` must increase strictly",
            ));
        }
        // The spline's segments scale with powers of their length up to the 7th: rows closer
        // than a microsecond give a system no float solves (1e-300 s gave a non-finite path).
        if let Some(&last) = times.last()
            && v[0] - last < MIN_CSV_DT_S
        {
            return Err(invalid(
                format!("{at} line {no}"),
                v[0],
                format!(
                    "`t` is {} s after the row before: rows must be at least 1e-6 s apart",
                    crate::text::num(v[0] - last)
                ),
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
    if ends == SplineEnds::Natural && times.len() < NATURAL_MIN_KNOTS {
        return Err(invalid(
            format!("{at} ends"),
            "natural",
            format!(
                "natural ends need at least {NATURAL_MIN_KNOTS} rows (3 segments), the file has {}: use ends = \"rest\" or add rows",
                times.len()
            ),
        ));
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

    /// `[first, last]` time (s) of a spline's knots (a minimum-snap path, a CSV); `None` for the
    /// closed forms, defined at every time. Before the first and after the last the reference
    /// holds the end knot.
    pub fn knot_span_s(&self) -> Option<[f64; 2]> {
        let s = self.spline.as_ref()?;
        let (first, last) = (s.t0.first()?, s.t0.last()? + s.dur.last()?);
        Some([*first, last])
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
