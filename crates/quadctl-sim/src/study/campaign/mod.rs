//! Seeded Monte-Carlo campaigns. A campaign names a base scenario and distributions over
//! any config key; run `i` draws from its own ChaCha8 stream (campaign seed, stream `i`), so the
//! results are identical for any thread count and any sharding.

use std::sync::atomic::{AtomicBool, Ordering};

use nalgebra::Vector3;
use quadctl_core::Quat;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::analysis::{Engine, Metrics, simulate_built};
use crate::config::Scenario;
use crate::error::ConfigError;
use crate::keypath::{KeyPath, Override};
use crate::presets;
use crate::reference::AttitudeReference;
use crate::scenario::parse_table;

mod execution;
mod sampling;

pub use execution::*;
pub use sampling::*;

/// A distribution of one draw.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Dist {
    /// Uniform on `[low, high)`.
    Uniform {
        /// Lower bound (finite).
        low: f64,
        /// Upper bound (finite, above `low`).
        high: f64,
    },
    /// Gaussian.
    Normal {
        /// Mean (finite).
        mean: f64,
        /// Standard deviation (finite, ≥ 0).
        std: f64,
    },
    /// `exp(U[ln low, ln high])`.
    LogUniform {
        /// Lower bound (positive).
        low: f64,
        /// Upper bound (above `low`).
        high: f64,
    },
    /// One of the values, equally likely (any TOML values).
    Choice {
        /// The values (at least one).
        values: Vec<toml::Value>,
    },
}

/// One sampled key.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParamSpec {
    /// A scenario key, e.g. `plant.mass_kg`, `disturbance.torque_nm[0].amplitude`.
    pub key: String,
    /// The distribution drawn from.
    pub dist: Dist,
    /// Multiply the base value by the draw instead of replacing it. On an array, every element
    /// is scaled (by one draw, or by one per element with `per_element`).
    #[serde(default)]
    pub relative: bool,
    #[serde(default)]
    /// On an array, one draw per element instead of one for the whole array.
    pub per_element: bool,
}

/// Sampling of the initial attitude, relative to `q_d(0)`; both quaternion hemispheres.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum AttitudeSampling {
    /// Uniform on SO(3) (uniform unit quaternion).
    #[serde(deserialize_with = "crate::config::no_fields")]
    UniformSo3,
    /// Uniform on SO(3) restricted to rotation angles ≤ `max_angle_deg` (by rejection).
    WithinAngle {
        /// Largest rotation angle (deg), in (0, 180].
        max_angle_deg: f64,
    },
    /// Angle uniform in [0, `max_angle_deg`] about a uniform axis: even coverage of a
    /// region-of-attraction map over the angle.
    AngleSweep {
        /// Largest rotation angle (deg), in (0, 180].
        max_angle_deg: f64,
    },
}

/// When a completed run counts as tracked, and when its thrust is infeasible.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OutcomeConfig {
    /// RMS ‖e_v‖ over the steady window below this. Default 1e-2.
    pub ev_rms_max: f64,
    /// RMS e_z (m) over the steady window below this. Default 0.05.
    pub ez_rms_max_m: f64,
    /// Rotor thrust after `metrics.settle_after_s` outside [0, this], both as recorded and
    /// low-passed (the equivalent control), is infeasible. Default 30 N.
    pub rotor_max_n: f64,
    /// A position trajectory: RMS `‖p_d − p‖` (m) over the steady window below this. Default
    /// 0.05.
    pub pos_rms_max_m: f64,
}
impl Default for OutcomeConfig {
    fn default() -> Self {
        Self {
            ev_rms_max: 1e-2,
            ez_rms_max_m: 0.05,
            rotor_max_n: 30.0,
            pos_rms_max_m: 0.05,
        }
    }
}

/// A campaign file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CampaignConfig {
    /// Short name (presets: their file name).
    pub name: String,
    #[serde(default)]
    /// What the campaign studies.
    pub description: String,
    /// Campaign seed: run `i` draws from ChaCha8 (this seed, stream `i`).
    pub seed: u64,
    /// Number of runs (≥ 1), indexed `0 … runs − 1`.
    pub runs: u64,
    /// A preset name or a scenario file path.
    pub base: String,
    /// Overrides applied to the base before sampling.
    #[serde(default)]
    pub set: Vec<String>,
    /// A built-in vehicle the base is moved onto after `set` (the similarity rule of
    /// `docs/vehicles.md`, as `--vehicle`); the draws then perturb that vehicle. The vehicle
    /// replaces what `set` gives its keys (`plant.mass_kg`, …); `[outcome]` thresholds in N
    /// (`rotor_max_n`) are as written.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vehicle: Option<String>,
    #[serde(default, rename = "param")]
    /// The sampled keys (`[[param]]` tables).
    pub params: Vec<ParamSpec>,
    #[serde(default)]
    /// Sampling of the initial attitude `initial.q` about `q_d(0)` (`[attitude]`); absent: the base's.
    pub attitude: Option<AttitudeSampling>,
    #[serde(default)]
    /// When a run counts as tracked or infeasible (`[outcome]`).
    pub outcome: OutcomeConfig,
}

/// The class of a run.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Completed, with feasible thrust and RMS errors below the [`OutcomeConfig`] bounds.
    Tracked,
    /// Completed with feasible thrust, but an RMS error at or above its bound.
    NotTracked,
    /// Completed, but the settled rotor thrust left `[0, rotor_max_n]`, as recorded and as
    /// low-passed: a recorded thrust inside it is feasible whatever its low-pass (which rings
    /// below a thrust clipped at 0).
    InfeasibleThrust,
    /// A guard stopped the run (its name, as in `summary.json`), or rejected its initial state.
    Guard(String),
}

impl Outcome {
    /// The name in `runs.csv` (`tracked`, `not_tracked`, `infeasible_thrust`, or the guard's).
    pub fn name(&self) -> String {
        match self {
            Outcome::Tracked => "tracked".into(),
            Outcome::NotTracked => "not_tracked".into(),
            Outcome::InfeasibleThrust => "infeasible_thrust".into(),
            Outcome::Guard(g) => g.clone(),
        }
    }
}

/// One run of a campaign.
#[derive(Clone, Debug)]
pub struct RunRow {
    /// The run's index in the campaign.
    pub index: u64,
    /// `(column, value)` of each sampled parameter (arrays: one column per element).
    pub params: Vec<(String, f64)>,
    /// Initial attitude error angle (deg), when sampled.
    pub attitude_angle_deg: Option<f64>,
    /// The run's class.
    pub outcome: Outcome,
    /// The error that stopped or rejected the run, as text (`None` when it completed).
    pub failure: Option<String>,
    /// Metrics of a run that started (absent when the initial state was rejected).
    pub metrics: Option<Metrics>,
    /// RK4 steps taken (0 for a run rejected before t = 0).
    pub steps: u64,
}

impl CampaignConfig {
    /// Parses and validates a campaign file.
    pub fn from_toml(text: &str) -> Result<Self, ConfigError> {
        let c: CampaignConfig =
            serde_path_to_error::deserialize(toml::Deserializer::parse(text).map_err(|e| {
                ConfigError::ParseOf {
                    what: "campaign",
                    message: e.to_string(),
                }
            })?)
            .map_err(|e| ConfigError::ParseOf {
                what: "campaign",
                message: format!(
                    "{}{}",
                    // The file itself (a missing field) has the path `.`.
                    match e.path().to_string() {
                        p if p == "." => String::new(),
                        p => format!("at `{p}`: "),
                    },
                    crate::config::diagnose::short_floats(e.inner().message().trim().to_string())
                ),
            })?;
        c.validate()?;
        Ok(c)
    }

    /// Checks `runs`, each distribution's parameters and the attitude sampling (the error names the key).
    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.runs == 0 {
            return Err(ConfigError::invalid(
                "runs",
                self.runs,
                "must be at least 1",
            ));
        }
        // The same key twice in `set`: the later would replace the earlier without a word.
        let key = |a: &str| a.split_once('=').map_or(a, |(k, _)| k).trim().to_string();
        for (i, a) in self.set.iter().enumerate() {
            if let Some(j) = self.set[..i].iter().position(|b| key(b) == key(a)) {
                return Err(ConfigError::invalid(
                    format!("set[{i}]"),
                    a,
                    format!(
                        "set[{j}] sets `{}` already: give each key once (the later would replace the earlier)",
                        key(a)
                    ),
                ));
            }
        }
        for (name, v) in [
            ("outcome.ev_rms_max", self.outcome.ev_rms_max),
            ("outcome.ez_rms_max_m", self.outcome.ez_rms_max_m),
            ("outcome.rotor_max_n", self.outcome.rotor_max_n),
            ("outcome.pos_rms_max_m", self.outcome.pos_rms_max_m),
        ] {
            // A bound no run can meet (≤ 0, NaN) would classify every run as failed.
            if !(v > 0.0 && v.is_finite()) {
                return Err(ConfigError::invalid(name, v, "must be positive and finite"));
            }
        }
        for (i, p) in self.params.iter().enumerate() {
            // `[attitude]` writes initial.q after the draws: a draw of it would be recorded
            // and never flown.
            if self.attitude.is_some() && p.key.trim().starts_with("initial.q") {
                return Err(ConfigError::invalid(
                    format!("param[{i}].key"),
                    &p.key,
                    "`[attitude]` sets initial.q: draw the attitude there, or remove [attitude] to draw initial.q here",
                ));
            }
            if let Some(j) = self.params[..i].iter().position(|q| q.key == p.key) {
                return Err(ConfigError::invalid(
                    format!("param[{i}].key"),
                    &p.key,
                    format!(
                        "param[{j}] draws the same key (the later draw would replace it): give each key once"
                    ),
                ));
            }
            if let Some(j) = self.params[..i]
                .iter()
                .position(|q| KeyPath::overlap(&q.key, &p.key))
            {
                return Err(ConfigError::invalid(
                    format!("param[{i}].key"),
                    &p.key,
                    format!(
                        "param[{j}] draws `{}`, which holds this key or lies in it (the later draw would replace part of the earlier): draw each value once",
                        self.params[j].key
                    ),
                ));
            }
            // An absolute draw replaces what `set` gave the key (a relative one scales it).
            if !p.relative
                && let Some(o) = self.set.iter().find(|o| {
                    let k = o.split_once('=').map_or(o.as_str(), |(k, _)| k).trim();
                    k.strip_prefix(p.key.trim())
                        .is_some_and(|r| r.is_empty() || r.starts_with('[') || r.starts_with('.'))
                })
            {
                return Err(ConfigError::invalid(
                    format!("param[{i}].key"),
                    &p.key,
                    format!(
                        "the campaign's set `{}` is replaced by this draw in every run: leave it out of `set` (or draw it with relative = true, which scales it)",
                        crate::text::quoted(o)
                    ),
                ));
            }
            let f = |s: &str| format!("param[{i}].dist.{s}");
            match &p.dist {
                // Each bound named by itself: the one that is not finite, else the pair.
                Dist::Uniform { low, .. } | Dist::LogUniform { low, .. } if !low.is_finite() => {
                    return Err(ConfigError::invalid(f("low"), low, "must be finite"));
                }
                Dist::Uniform { high, .. } | Dist::LogUniform { high, .. } if !high.is_finite() => {
                    return Err(ConfigError::invalid(f("high"), high, "must be finite"));
                }
                Dist::Uniform { low, high } if low >= high => {
                    return Err(ConfigError::invalid(
                        f("high"),
                        high,
                        format!("must exceed low = {}", crate::text::num(*low)),
                    ));
                }
                // A draw is low + u (high − low): the width must be a number too.
                Dist::Uniform { low, high } if !(high - low).is_finite() => {
                    return Err(ConfigError::invalid(
                        format!("param[{i}].dist"),
                        format!("uniform on [{low:e}, {high:e})"),
                        "its width high − low overflows (above 1.8e308): narrow the bounds",
                    ));
                }
                Dist::Normal { mean, .. } if !mean.is_finite() => {
                    return Err(ConfigError::invalid(f("mean"), mean, "must be finite"));
                }
                // As a uniform with low = high: a draw that never varies is a `set`.
                Dist::Normal { std, .. } if !(*std > 0.0 && std.is_finite()) => {
                    return Err(ConfigError::invalid(
                        f("std"),
                        std,
                        "must be finite and > 0 (a std of 0 draws the mean every time: give it in `set`)",
                    ));
                }
                // The Box–Muller draw reaches |z| ≤ 8.6 (u ≥ 2⁻⁵³): mean ± 9 std must be finite.
                Dist::Normal { mean, std } if !(mean.abs() + 9.0 * std).is_finite() => {
                    return Err(ConfigError::invalid(
                        format!("param[{i}].dist"),
                        format!("normal with mean {mean:e}, std {std:e}"),
                        "its draws overflow (|mean| + 9 std above 1.8e308): narrow it",
                    ));
                }
                Dist::LogUniform { low, .. } if *low <= 0.0 => {
                    return Err(ConfigError::invalid(
                        f("low"),
                        low,
                        "must be positive (log-uniform)",
                    ));
                }
                Dist::LogUniform { low, high } if low >= high => {
                    return Err(ConfigError::invalid(
                        f("high"),
                        high,
                        format!("must exceed low = {}", crate::text::num(*low)),
                    ));
                }
                Dist::Choice { values } if values.is_empty() => {
                    return Err(ConfigError::invalid(
                        f("values"),
                        "[]",
                        "need at least one value",
                    ));
                }
                _ => {}
            }
            if p.relative && matches!(p.dist, Dist::Choice { .. }) {
                return Err(ConfigError::invalid(
                    format!("param[{i}].relative"),
                    true,
                    "a choice cannot be relative",
                ));
            }
        }
        match &self.attitude {
            Some(
                AttitudeSampling::WithinAngle { max_angle_deg }
                | AttitudeSampling::AngleSweep { max_angle_deg },
            ) if !(*max_angle_deg > 0.0 && *max_angle_deg <= 180.0) => Err(ConfigError::invalid(
                "attitude.max_angle_deg",
                max_angle_deg,
                "must lie in (0, 180]",
            )),
            _ => Ok(()),
        }
    }

    /// The base scenario text (preset or file) with the campaign's own overrides applied, a
    /// relative file path read from `dir` (the campaign file's directory).
    ///
    /// A CSV trajectory's relative path is read from the base file's directory (from `dir` when
    /// the campaign's `set` gives the reference), and written absolute.
    pub fn base_text_near(&self, dir: &std::path::Path) -> Result<String, ConfigError> {
        let base_dir = match presets::text(&self.base) {
            Some(_) => dir.to_path_buf(),
            None => {
                let p = std::path::Path::new(&self.base);
                let p = if p.is_absolute() {
                    p.to_path_buf()
                } else {
                    dir.join(p)
                };
                p.parent()
                    .map(std::path::Path::to_path_buf)
                    .unwrap_or_default()
            }
        };
        let anchor_dir = if crate::front::sets_csv_path(&self.set) {
            dir.to_path_buf()
        } else {
            base_dir
        };
        self.base_text_anchored(Some(&anchor_dir), |p| {
            let path = if std::path::Path::new(p).is_absolute() {
                std::path::PathBuf::from(p)
            } else {
                dir.join(p)
            };
            // Bounded as every input is (a base of `/dev/zero` filled memory).
            quadctl_engine::text::read_bounded(&path, crate::front::MAX_CONFIG_BYTES).map_err(|e| {
                ConfigError::ParseOf {
                    what: "campaign",
                    message: format!(
                        "at `base`: cannot read base scenario `{}`: {e}",
                        path.display()
                    ),
                }
            })
        })
    }

    /// The base scenario's text, a base file read by `read_file` (see [`Self::base_text_near`]).
    pub fn base_text(
        &self,
        read_file: impl Fn(&str) -> Result<String, ConfigError>,
    ) -> Result<String, ConfigError> {
        self.base_text_anchored(None, read_file)
    }

    /// [`Self::base_text`], a relative CSV path read from `anchor` (when given) and made absolute.
    fn base_text_anchored(
        &self,
        anchor: Option<&std::path::Path>,
        read_file: impl Fn(&str) -> Result<String, ConfigError>,
    ) -> Result<String, ConfigError> {
        let text = match presets::text(&self.base) {
            Some(t) => t.to_string(),
            // A campaign preset's name is not a file; say what a base is instead.
            None if presets::campaign_text(&self.base).is_some() => {
                return Err(not_a_scenario(&self.base, "a campaign preset"));
            }
            None => read_file(&self.base)?,
        };
        // A campaign file as the base ("base = another campaign") is not a scenario either.
        if let Ok(doc) = text.parse::<toml::Table>()
            && ["base", "runs", "param"]
                .iter()
                .all(|k| doc.contains_key(*k))
        {
            return Err(not_a_scenario(&self.base, "a campaign file"));
        }
        // Named by the base it came from (a file's message named no file).
        let mut sc = Scenario::from_toml_with(&text, &self.set).map_err(|e| {
            ConfigError::invalid(
                "base",
                &self.base,
                format!("the base scenario does not load: {e}"),
            )
        })?;
        if let Some(dir) = anchor {
            crate::front::anchor_csv(&mut sc, dir, &[]);
        }
        if let Some(v) = &self.vehicle {
            let vehicle = crate::vehicle::builtin(v).map_err(|_| {
                let names: Vec<&str> = crate::vehicle::VEHICLES.iter().map(|(n, _)| *n).collect();
                ConfigError::invalid(
                    "vehicle",
                    v,
                    format!(
                        "no such built-in vehicle ({}): a campaign's `vehicle` names one; a vehicle file goes in the base scenario's [vehicle] table",
                        names.join(", ")
                    ),
                )
            })?;
            crate::front::check_set_survives(&self.set, &vehicle).map_err(|e| match e {
                ConfigError::Flag { value, reason, .. } => {
                    ConfigError::invalid("set", value, format!("with vehicle = {v:?}: {reason}"))
                }
                e => e,
            })?;
            sc = sc.on_vehicle(&vehicle, crate::transfer::VehicleScaling::Similar)?;
        }
        sc.validate()?;
        Ok(sc.to_toml())
    }
}

/// `base` names `what` (a campaign preset or file), which a campaign cannot fly from.
fn not_a_scenario(base: &str, what: &str) -> ConfigError {
    let scenarios: Vec<&str> = presets::PRESETS.iter().map(|p| p.0).collect();
    ConfigError::invalid(
        "base",
        base,
        format!(
            "is {what}, not a scenario: a campaign's base is a scenario preset ({}) or a scenario file",
            scenarios.join(", ")
        ),
    )
}

/// Wilson score interval (95 %) of a proportion.
pub fn wilson(k: u64, n: u64) -> (f64, f64, f64) {
    if n == 0 {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    let (z, nf) = (1.959964, n as f64);
    let p = k as f64 / nf;
    let den = 1.0 + z * z / nf;
    let centre = (p + z * z / (2.0 * nf)) / den;
    let half = z * (p * (1.0 - p) / nf + z * z / (4.0 * nf * nf)).sqrt() / den;
    (p, (centre - half).max(0.0), (centre + half).min(1.0))
}

/// `k/N` → the contiguous slice of run indices of shard k (1-based).
pub fn shard(spec: &str, runs: u64) -> Result<std::ops::Range<u64>, ConfigError> {
    let bad = || ConfigError::Flag {
        flag: "--shard",
        value: spec.to_string(),
        reason: "expected k/N with 1 ≤ k ≤ N".into(),
    };
    let (k, n) = spec.split_once('/').ok_or_else(bad)?;
    let (k, n): (u64, u64) = (
        k.trim().parse().map_err(|_| bad())?,
        n.trim().parse().map_err(|_| bad())?,
    );
    if n == 0 || k == 0 || k > n {
        return Err(bad());
    }
    // In u128: `k * runs` overflows u64 for large campaigns.
    let at = |k: u64| ((k as u128 * runs as u128) / n as u128) as u64;
    Ok(at(k - 1)..at(k))
}
