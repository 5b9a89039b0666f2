//! Seeded Monte-Carlo campaigns (issue #5). A campaign names a base scenario and distributions over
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
    /// Low-passed rotor thrust (after `metrics.settle_after_s`) outside [0, this] is infeasible. Default 30 N.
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
    /// Completed, but the settled low-passed rotor thrust left `[0, rotor_max_n]`.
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
        let c: CampaignConfig = serde_path_to_error::deserialize(
            toml::Deserializer::parse(text).map_err(|e| ConfigError::Parse(e.to_string()))?,
        )
        .map_err(|e| {
            ConfigError::Parse(format!("at `{}`: {}", e.path(), e.inner().message().trim()))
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
        for (i, p) in self.params.iter().enumerate() {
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
                        format!("must exceed low = {low}"),
                    ));
                }
                Dist::Normal { mean, std }
                    if !(mean.is_finite() && *std >= 0.0 && std.is_finite()) =>
                {
                    return Err(ConfigError::invalid(
                        f("std"),
                        std,
                        "need a finite mean and std ≥ 0",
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
                        format!("must exceed low = {low}"),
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
    pub fn base_text_near(&self, dir: &std::path::Path) -> Result<String, ConfigError> {
        self.base_text(|p| {
            let path = if std::path::Path::new(p).is_absolute() {
                std::path::PathBuf::from(p)
            } else {
                dir.join(p)
            };
            std::fs::read_to_string(&path).map_err(|e| {
                ConfigError::Parse(format!(
                    "cannot read base scenario `{}`: {e}",
                    path.display()
                ))
            })
        })
    }

    /// The base scenario's text, a base file read by `read_file` (see [`Self::base_text_near`]).
    pub fn base_text(
        &self,
        read_file: impl Fn(&str) -> Result<String, ConfigError>,
    ) -> Result<String, ConfigError> {
        let text = match presets::text(&self.base) {
            Some(t) => t.to_string(),
            None => read_file(&self.base)?,
        };
        let mut sc = Scenario::from_toml_with(&text, &self.set)?;
        if let Some(v) = &self.vehicle {
            sc = sc.on_vehicle(
                &crate::vehicle::builtin(v)?,
                crate::transfer::VehicleScaling::Similar,
            )?;
        }
        sc.validate()?;
        Ok(sc.to_toml())
    }
}

fn draw(rng: &mut ChaCha8Rng, d: &Dist) -> toml::Value {
    match d {
        Dist::Uniform { low, high } => toml::Value::Float(rng.random_range(*low..*high)),
        Dist::Normal { mean, std } => {
            let u1: f64 = 1.0 - rng.random::<f64>();
            let u2: f64 = rng.random::<f64>();
            toml::Value::Float(
                mean + std * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos(),
            )
        }
        Dist::LogUniform { low, high } => {
            toml::Value::Float(rng.random_range(low.ln()..high.ln()).exp())
        }
        Dist::Choice { values } => values[rng.random_range(0..values.len())].clone(),
    }
}

fn as_f64(v: &toml::Value) -> Option<f64> {
    v.as_float().or_else(|| v.as_integer().map(|i| i as f64))
}

fn unit_quat(rng: &mut ChaCha8Rng) -> Quat<f64> {
    loop {
        let q = Quat::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        let n = q.norm();
        if n > 1e-3 && n <= 1.0 {
            return q.scale(1.0 / n);
        }
    }
}

/// What run `index` draws.
#[derive(Clone, Debug, PartialEq)]
pub struct Draw {
    /// The overrides applied to the base scenario.
    pub set: Vec<Override>,
    /// `(column, value)` of each sampled parameter.
    pub params: Vec<(String, f64)>,
    /// Angle of the initial attitude error relative to `q_d(0)` (deg), when sampled.
    pub attitude_angle_deg: Option<f64>,
    /// Seed of the run's own random choices (sensor noise).
    pub run_seed: u64,
}

/// The base value a parameter draws against, read once.
enum Base {
    /// A relative draw on an array: the base elements and their column names.
    RelativeArray(Vec<f64>, Vec<String>),
    /// A relative draw on a number.
    Relative(f64),
    /// One draw per element of an array: the column names.
    PerElement(Vec<String>),
    /// One draw.
    One,
}

/// One `[[param]]`, its key parsed and its base value read once.
struct Plan<'a> {
    spec: &'a ParamSpec,
    key: KeyPath,
    base: Base,
}

impl<'a> Plan<'a> {
    fn new(spec: &'a ParamSpec, table: &toml::Table) -> Result<Self, ConfigError> {
        let key = KeyPath::parse(&spec.key).map_err(|r| ConfigError::invalid(&spec.key, "", r))?;
        let cur = key
            .get(table)
            .map_err(|_| ConfigError::invalid(&spec.key, "", "no such key in the base scenario"))?;
        let columns = |n: usize| (0..n).map(|i| key.element(i)).collect::<Vec<_>>();
        let base = match (cur, spec.relative) {
            (toml::Value::Array(a), true) => Base::RelativeArray(
                a.iter().map(|e| as_f64(e).unwrap_or(f64::NAN)).collect(),
                columns(a.len()),
            ),
            (_, true) => Base::Relative(as_f64(cur).ok_or_else(|| {
                ConfigError::invalid(
                    &spec.key,
                    cur.to_string(),
                    "a relative draw needs a numeric base value",
                )
            })?),
            (toml::Value::Array(a), false) if spec.per_element => {
                Base::PerElement(columns(a.len()))
            }
            _ => Base::One,
        };
        Ok(Self { spec, key, base })
    }

    /// Draws the parameter: its override, its recorded columns pushed on `rec`.
    fn draw(&self, rng: &mut ChaCha8Rng, rec: &mut Vec<(String, f64)>) -> Override {
        let (p, key) = (self.spec, &self.key);
        let num = |rng: &mut ChaCha8Rng| as_f64(&draw(rng, &p.dist)).unwrap_or(f64::NAN);
        let value = match &self.base {
            Base::RelativeArray(base, cols) => {
                let one = num(rng);
                let vals: Vec<f64> = base
                    .iter()
                    .map(|b| b * if p.per_element { num(rng) } else { one })
                    .collect();
                rec.extend(cols.iter().cloned().zip(vals.iter().copied()));
                toml::Value::Array(vals.into_iter().map(toml::Value::Float).collect())
            }
            Base::Relative(b) => {
                let v = b * num(rng);
                rec.push((p.key.clone(), v));
                toml::Value::Float(v)
            }
            Base::PerElement(cols) => {
                let vals: Vec<toml::Value> = cols.iter().map(|_| draw(rng, &p.dist)).collect();
                for (c, v) in cols.iter().zip(&vals) {
                    rec.push((c.clone(), as_f64(v).unwrap_or(f64::NAN)));
                }
                toml::Value::Array(vals)
            }
            Base::One => {
                let v = draw(rng, &p.dist);
                rec.push((p.key.clone(), as_f64(&v).unwrap_or(f64::NAN)));
                v
            }
        };
        Override::new(key.clone(), value)
    }
}

/// A campaign's sampling, prepared once against its base: keys parsed, base values read.
pub struct Sampler<'a> {
    campaign: &'a CampaignConfig,
    plans: Vec<Plan<'a>>,
    q_d0: Quat<f64>,
    seed_key: KeyPath,
    q_key: KeyPath,
}

impl<'a> Sampler<'a> {
    /// Prepares the sampling of `c` against the parsed base scenario `base` with initial reference `q_d0`.
    pub fn new(
        c: &'a CampaignConfig,
        base: &toml::Table,
        q_d0: &Quat<f64>,
    ) -> Result<Self, ConfigError> {
        let plans = c
            .params
            .iter()
            .map(|p| Plan::new(p, base))
            .collect::<Result<_, _>>()?;
        Ok(Self {
            campaign: c,
            plans,
            q_d0: *q_d0,
            seed_key: KeyPath::parse("seed").expect("a valid key"),
            q_key: KeyPath::parse("initial.q").expect("a valid key"),
        })
    }

    /// The overrides and recorded parameters of run `index`.
    pub fn draw(&self, index: u64) -> Draw {
        let c = self.campaign;
        let mut rng = ChaCha8Rng::seed_from_u64(c.seed);
        rng.set_stream(index);
        let run_seed: u64 = rng.random();
        // TOML integers are i64.
        let mut set = vec![Override::new(self.seed_key.clone(), (run_seed >> 1) as i64)];
        let mut rec = Vec::new();
        for p in &self.plans {
            set.push(p.draw(&mut rng, &mut rec));
        }
        let angle = c.attitude.as_ref().map(|a| {
            let dq = initial_attitude(&mut rng, a);
            let q0 = self.q_d0 * dq;
            let q = [q0.w, q0.v.x, q0.v.y, q0.v.z].map(toml::Value::Float);
            set.push(Override::new(self.q_key.clone(), q.to_vec()));
            dq.angle_rad().to_degrees()
        });
        if let Some(a) = angle {
            rec.push(("attitude_angle_deg".into(), a));
        }
        Draw {
            set,
            params: rec,
            attitude_angle_deg: angle,
            run_seed,
        }
    }
}

/// The overrides and recorded parameters of run `index` (see [`Sampler`], which prepares the
/// sampling once for many runs).
pub fn sample(
    c: &CampaignConfig,
    base: &toml::Table,
    q_d0: &Quat<f64>,
    index: u64,
) -> Result<Draw, ConfigError> {
    Ok(Sampler::new(c, base, q_d0)?.draw(index))
}

/// The initial attitude error `dq` relative to `q_d(0)`.
fn initial_attitude(rng: &mut ChaCha8Rng, a: &AttitudeSampling) -> Quat<f64> {
    match a {
        AttitudeSampling::UniformSo3 => unit_quat(rng),
        AttitudeSampling::WithinAngle { max_angle_deg } => loop {
            let q = unit_quat(rng);
            if q.angle_rad().to_degrees() <= *max_angle_deg {
                break q;
            }
        },
        AttitudeSampling::AngleSweep { max_angle_deg } => {
            let th = rng.random_range(0.0..=max_angle_deg.to_radians());
            let axis = loop {
                let v = Vector3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                );
                let n = v.norm();
                if n > 1e-3 && n <= 1.0 {
                    break v / n;
                }
            };
            let q = Quat::from_axis_angle(&axis, th);
            if rng.random::<bool>() {
                q.scale(-1.0)
            } else {
                q
            } // both hemispheres
        }
    }
}

/// Classifies a finished run.
pub fn classify(c: &OutcomeConfig, m: &Metrics) -> Outcome {
    if let Some(g) = &m.failure_guard {
        return Outcome::Guard(g.clone());
    }
    let [lo, hi] = m.rotor_lp_range_settled_n;
    if lo < 0.0 || hi > c.rotor_max_n {
        return Outcome::InfeasibleThrust;
    }
    let position = m.pos_err_rms_window_m.is_none_or(|e| e < c.pos_rms_max_m);
    if m.ev_norm_rms_window < c.ev_rms_max && m.ez_rms_window_m < c.ez_rms_max_m && position {
        Outcome::Tracked
    } else {
        Outcome::NotTracked
    }
}

/// The guard an invalid initial state trips, or `None`: the outcome of a run rejected before
/// t = 0.
pub fn initial_guard(e: &ConfigError) -> Option<&'static str> {
    match e {
        ConfigError::InitialState { guard, .. } => Some(guard.name()),
        _ => None,
    }
}

/// Run `index` of a campaign as the campaign draws it: its draw and its scenario (not yet built;
/// [`initial_guard`] of the build error tells a run rejected before t = 0).
pub fn scenario_of(
    c: &CampaignConfig,
    base_text: &str,
    index: u64,
) -> Result<(Draw, Scenario), ConfigError> {
    if index >= c.runs {
        return Err(ConfigError::invalid(
            "--run",
            index,
            format!(
                "out of range: campaign `{}` has runs 0 … {}",
                c.name,
                c.runs - 1
            ),
        ));
    }
    let base_table = parse_table(base_text)?;
    let q_d0 = Scenario::from_table_with(&base_table, &[])?
        .reference
        .attitude
        .q_d0();
    let d = sample(c, &base_table, &q_d0, index)?;
    let sc = Scenario::from_table_with(&base_table, &d.set)?;
    Ok((d, sc))
}

/// Progress hooks for the caller (a progress bar, a Ctrl-C flag).
pub struct Hooks<'a> {
    /// Set to stop starting new runs; the finished ones are kept.
    pub stop: &'a AtomicBool,
    /// Called after each run with (done, failed).
    pub progress: &'a (dyn Fn(u64, u64) + Sync),
}

/// Runs `indices` of a campaign (in parallel on the current rayon pool); rows come back in index
/// order, each identical whatever the thread count. Uses the lock-step engine where the runs fit.
///
/// ```
/// use std::sync::atomic::AtomicBool;
/// use quadctl_sim::campaign::{self, CampaignConfig, Hooks};
/// use quadctl_sim::ConfigError;
///
/// // Four runs of the paper's scenario, cut to 0.2 s, with the mass drawn per run.
/// let c = CampaignConfig::from_toml(
///     r#"
///     name = "doc"
///     seed = 7
///     runs = 4
///     base = "xian2015"
///     set = ["sim.t_final_s=0.2", "metrics.steady_window_s=[0.1,0.2]"]
///     [[param]]
///     key = "plant.mass_kg"
///     dist = { kind = "uniform", low = 1.8, high = 2.2 }
///     "#,
/// )?;
/// let base = c.base_text(|path| Err(ConfigError::UnknownPreset(path.into())))?;
/// let stop = AtomicBool::new(false);
/// let hooks = Hooks { stop: &stop, progress: &|_done, _failed| {} };
/// let rows = campaign::run(&c, &base, 0..c.runs, &hooks)?;
/// assert_eq!(rows.iter().map(|r| r.index).collect::<Vec<_>>(), [0, 1, 2, 3]);
/// for r in &rows {
///     assert!(r.failure.is_none() && r.steps == 2000, "{:?}", r.failure);
///     let (key, mass) = &r.params[0];
///     assert!(key == "plant.mass_kg" && (1.8..2.2).contains(mass));
/// }
/// // Run `i` draws from its own stream: run 2 alone is run 2 of the campaign.
/// let again = campaign::run(&c, &base, 2..3, &hooks)?;
/// assert_eq!(again[0].params, rows[2].params);
/// # Ok::<(), ConfigError>(())
/// ```
pub fn run(
    c: &CampaignConfig,
    base_text: &str,
    indices: std::ops::Range<u64>,
    hooks: &Hooks<'_>,
) -> Result<Vec<RunRow>, ConfigError> {
    run_with(c, base_text, indices, hooks, Engine::Batch)
}

/// A drawn run: rejected by validation before it starts (a row already), or built.
enum Prepared {
    Row(Box<RunRow>),
    Ready(Draw, Box<Scenario>, Box<crate::Simulation>),
}

/// The outcome of a run whose drawn scenario is not a valid scenario (e.g. a relative normal draw
/// that makes a mass negative): the campaign goes on, the run is counted apart.
pub const INVALID_DRAW: &str = "invalid_draw";

/// The row of run `i` whose drawn scenario is invalid: its index, the offending key and value in
/// `failure`.
fn invalid_draw(i: u64, d: Draw, e: &ConfigError) -> RunRow {
    RunRow {
        index: i,
        params: d.params,
        attitude_angle_deg: d.attitude_angle_deg,
        outcome: Outcome::Guard(INVALID_DRAW.into()),
        failure: Some(format!("run {i}: invalid draw: {e}")),
        metrics: None,
        steps: 0,
    }
}

/// Draws and builds run `i`; a run whose initial state is outside the law's domain, or whose
/// drawn scenario is invalid, is its row.
fn prepare(i: u64, sampler: &Sampler<'_>, base_table: &toml::Table) -> Prepared {
    let d = sampler.draw(i);
    let sc = match Scenario::from_table_with(base_table, &d.set) {
        Ok(sc) => sc,
        // The base is valid (checked before any run): the draw made it invalid.
        Err(e) => return Prepared::Row(Box::new(invalid_draw(i, d, &e))),
    };
    match sc.build() {
        Ok(sim) => Prepared::Ready(d, Box::new(sc), Box::new(sim)),
        Err(e) => match initial_guard(&e) {
            Some(g) => Prepared::Row(Box::new(RunRow {
                index: i,
                params: d.params,
                attitude_angle_deg: d.attitude_angle_deg,
                outcome: Outcome::Guard(g.into()),
                failure: Some(e.to_string()),
                metrics: None,
                steps: 0,
            })),
            None => Prepared::Row(Box::new(invalid_draw(i, d, &e))),
        },
    }
}

/// Flies one group of built runs (`(index, draw, run)`) together and classifies them.
fn fly(
    c: &CampaignConfig,
    group: &[(u64, &Draw, (&Scenario, crate::Simulation))],
    engine: Engine,
) -> Vec<RunRow> {
    let runs: Vec<(&Scenario, crate::Simulation)> = group.iter().map(|g| g.2.clone()).collect();
    group
        .iter()
        .zip(simulate_built(&runs, engine))
        .map(|(&(i, d, _), s)| RunRow {
            index: i,
            params: d.params.clone(),
            attitude_angle_deg: d.attitude_angle_deg,
            outcome: classify(&c.outcome, &s.metrics),
            failure: s.metrics.failure.clone(),
            steps: s.outcome.steps,
            metrics: Some(s.metrics),
        })
        .collect()
}

/// Draws, builds and flies the runs `indices` (one chunk), in lane groups of the runs that start;
/// rows in index order.
fn run_chunk(
    c: &CampaignConfig,
    sampler: &Sampler<'_>,
    base_table: &toml::Table,
    indices: std::ops::Range<u64>,
    engine: Engine,
) -> Result<Vec<RunRow>, ConfigError> {
    let mut rows = Vec::new();
    let mut built = Vec::new();
    for i in indices {
        match prepare(i, sampler, base_table) {
            Prepared::Row(r) => rows.push(*r),
            Prepared::Ready(d, sc, sim) => {
                if let Err(why) = engine.accepts(&sim) {
                    return Err(ConfigError::invalid(
                        "engine",
                        engine.name(),
                        format!(
                            "run {i} cannot run in f32: {why} (the f32 engines fly the sampled-data loop, with parameters that fit f32)"
                        ),
                    ));
                }
                built.push((i, d, sc, sim));
            }
        }
    }
    let ready: Vec<(u64, &Draw, (&Scenario, crate::Simulation))> = built
        .iter()
        .map(|(i, d, sc, sim)| (*i, d, (sc.as_ref(), (**sim).clone())))
        .collect();
    for group in ready.chunks(engine.lanes().max(1)) {
        rows.extend(fly(c, group, engine));
    }
    rows.sort_by_key(|r| r.index);
    Ok(rows)
}

/// What the streaming engine tells its caller.
pub enum Event {
    /// The rows of one finished chunk of consecutive run indices (in index order); chunks arrive
    /// in completion order.
    Rows(Vec<RunRow>),
    /// `abort` was set: the caller may write what it has and end the process at once; if it
    /// returns, the engine waits for the chunks in flight (their rows are dropped).
    Abort,
}

/// How [`run_streaming`] ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum End {
    /// Every run was done.
    Complete,
    /// `stop` was set: no chunk was started after it, the chunks in flight were finished.
    Stopped,
    /// `abort` was set: the chunks in flight were dropped.
    Aborted,
}

/// Why [`run_streaming`] stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum StreamError {
    /// A run could not be drawn or built for the engine (the campaign is not valid for it).
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The sink refused a chunk's rows (e.g. the run log could not be written): its message.
    #[error("{0}")]
    Sink(String),
}

/// Control of [`run_streaming`].
pub struct Stream<'a> {
    /// Set to start no new chunk; the chunks in flight finish and are delivered.
    pub stop: &'a AtomicBool,
    /// Set to drop the chunks in flight ([`Event::Abort`]).
    pub abort: &'a AtomicBool,
    /// Worker threads (≥ 1).
    pub threads: usize,
}

/// Runs per chunk for `engine`: a whole number of lane groups.
pub fn chunk_len(engine: Engine) -> u64 {
    8 * engine.lanes().max(1) as u64
}

/// Chunks (ranges of at most `len` consecutive indices) of the sorted, disjoint `todo` ranges,
/// produced lazily.
fn chunks(todo: Vec<std::ops::Range<u64>>, len: u64) -> impl Iterator<Item = std::ops::Range<u64>> {
    todo.into_iter().flat_map(move |r| {
        let mut s = r.start;
        std::iter::from_fn(move || {
            (s < r.end).then(|| {
                let e = s + (r.end - s).min(len);
                let c = s..e;
                s = e;
                c
            })
        })
    })
}

/// Runs the index ranges `todo` of a campaign on `ctl.threads` workers, generating runs lazily:
/// at most a bounded window of chunks (a few per worker) is drawn, built or flying at any
/// time, so memory does not grow with the number of runs. `sink` gets each finished chunk as it
/// completes. Every row is the same bits as [`run_with`] gives it (grouping, threads and chunking
/// do not change rows).
pub fn run_streaming(
    c: &CampaignConfig,
    base_text: &str,
    todo: Vec<std::ops::Range<u64>>,
    engine: Engine,
    ctl: &Stream<'_>,
    sink: &mut dyn FnMut(Event) -> Result<(), String>,
) -> Result<End, StreamError> {
    use std::sync::mpsc;
    let base_table = parse_table(base_text)?;
    let base = Scenario::from_table_with(&base_table, &[])?;
    // Keys parsed and base values read once (bad keys are config errors, not run failures).
    let sampler = Sampler::new(c, &base_table, &base.reference.attitude.q_d0())?;
    let threads = ctl.threads.max(1);
    // Chunks drawn, built or flying at once, and how far past the oldest one in flight a new one
    // may start (so that the finished runs stay close to a prefix).
    let window = 2 * threads;
    let span = 8 * threads as u64;
    let mut next = chunks(todo, chunk_len(engine)).enumerate().peekable();
    // `None`: skipped (the campaign was stopping when a worker took it).
    type Done = (usize, Result<Option<Vec<RunRow>>, ConfigError>);
    let (work_tx, work_rx) = mpsc::sync_channel::<(usize, std::ops::Range<u64>)>(window);
    let work_rx = std::sync::Mutex::new(work_rx);
    let (done_tx, done_rx) = mpsc::channel::<Done>();
    std::thread::scope(|s| {
        for _ in 0..threads {
            let (work_rx, done_tx) = (&work_rx, done_tx.clone());
            let (sampler, base_table) = (&sampler, &base_table);
            s.spawn(move || {
                loop {
                    let job = work_rx.lock().map(|rx| rx.recv());
                    let Ok(Ok((seq, range))) = job else { break };
                    if ctl.abort.load(Ordering::Relaxed) {
                        break;
                    }
                    let r = if ctl.stop.load(Ordering::Relaxed) {
                        Ok(None)
                    } else {
                        run_chunk(c, sampler, base_table, range, engine).map(Some)
                    };
                    if done_tx.send((seq, r)).is_err() {
                        break;
                    }
                }
            });
        }
        drop(done_tx);
        let mut work_tx = Some(work_tx);
        let mut inflight = std::collections::BTreeSet::new();
        let mut result: Result<End, StreamError> = Ok(End::Complete);
        let mut skipped = false;
        loop {
            if ctl.abort.load(Ordering::Relaxed) {
                work_tx = None;
                if let Err(e) = sink(Event::Abort) {
                    result = Err(StreamError::Sink(e));
                } else {
                    result = Ok(End::Aborted);
                }
                break;
            }
            let stopping = ctl.stop.load(Ordering::Relaxed) || result.is_err();
            if stopping {
                work_tx = None;
            }
            if let Some(tx) = &work_tx {
                while inflight.len() < window {
                    let oldest = inflight.first().copied();
                    match next.peek() {
                        Some((seq, _)) if oldest.is_none_or(|o| (*seq - o) as u64 <= span) => {
                            let (seq, range) = next.next().expect("peeked");
                            inflight.insert(seq);
                            if tx.send((seq, range)).is_err() {
                                break;
                            }
                        }
                        _ => break,
                    }
                }
                if next.peek().is_none() {
                    work_tx = None;
                }
            }
            if inflight.is_empty() && (work_tx.is_none() || next.peek().is_none()) {
                if stopping && result.is_ok() && (skipped || next.peek().is_some()) {
                    result = Ok(End::Stopped);
                }
                break;
            }
            match done_rx.recv_timeout(std::time::Duration::from_millis(20)) {
                Ok((seq, r)) => {
                    inflight.remove(&seq);
                    match r {
                        Ok(None) => skipped = true,
                        Ok(Some(rows)) if result.is_ok() => {
                            if let Err(e) = sink(Event::Rows(rows)) {
                                result = Err(StreamError::Sink(e));
                            }
                        }
                        Ok(Some(_)) => {}
                        Err(e) => {
                            if result.is_ok() {
                                result = Err(e.into());
                            }
                        }
                    }
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {}
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            }
        }
        drop(work_tx);
        result
    })
}

/// [`run`] with a chosen engine. The runs whose scenario builds are grouped, in index order, by
/// [`Engine::lanes`] (runs rejected before they start, e.g. an inverted initial attitude,
/// take no lane); every row is the same bits with either engine of one precision and any
/// grouping, thread count or shard. An `f32` engine refuses a run it cannot fly
/// ([`Engine::accepts`]): the campaign stops with that error.
pub fn run_with(
    c: &CampaignConfig,
    base_text: &str,
    indices: std::ops::Range<u64>,
    hooks: &Hooks<'_>,
    engine: Engine,
) -> Result<Vec<RunRow>, ConfigError> {
    let never = AtomicBool::new(false);
    let (mut rows, mut done, mut failed) = (Vec::new(), 0u64, 0u64);
    run_streaming(
        c,
        base_text,
        vec![indices],
        engine,
        &Stream {
            stop: hooks.stop,
            abort: &never,
            threads: rayon::current_num_threads(),
        },
        &mut |e| {
            if let Event::Rows(r) = e {
                for row in &r {
                    done += 1;
                    failed += u64::from(row.outcome != Outcome::Tracked);
                    (hooks.progress)(done, failed);
                }
                rows.extend(r);
            }
            Ok(())
        },
    )
    .map_err(|e| match e {
        StreamError::Config(e) => e,
        StreamError::Sink(_) => unreachable!("this sink always takes the rows"),
    })?;
    rows.sort_by_key(|r| r.index);
    Ok(rows)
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
