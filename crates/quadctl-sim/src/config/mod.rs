//! Scenario configuration (TOML). Every table denies unknown keys; [`Scenario::validate`] checks
//! values and names the field. Units are in the key names.
//!
//! Submodules: [`keypath`] (typed `--set` overrides), [`scenario`] (the paper's spec of the
//! laws), [`presets`] (the embedded scenarios and campaigns).

mod build;
pub mod diagnose;
pub mod keypath;
mod laws;
pub mod presets;
mod scale;
pub mod scenario;
pub mod transfer;
mod validate;

pub use laws::*;

use quadctl_core::RotorLayout;
use quadctl_core::baseline::px4::Px4Params;
use quadctl_core::baseline::se3::Se3Params;
use quadctl_core::ofb::AttitudeFilterInit;
use quadctl_core::position::OfbPositionParams;
use serde::{Deserialize, Serialize};

use crate::actuators::ActuatorConfig;
use crate::disturbance::Disturbances;
use crate::error::ConfigError;
use crate::plant::{DampingSign, PlantModel};
use crate::reference::{AltitudeRef, AttitudeRef};
use crate::sensors::SensorConfig;
use crate::trajectory::TrajectoryRef;
use crate::vehicle::VehicleRef;

/// A complete, self-describing scenario: plant, initial state, references, disturbances,
/// controller and integration settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name (presets: their file name).
    pub name: String,
    /// One paragraph: what the scenario is and how it departs from the printed paper.
    #[serde(default)]
    pub description: String,
    /// Seed of every random choice of the run (e.g. a random `V̄`). Recorded in `resolved.toml`.
    #[serde(default)]
    pub seed: u64,
    /// `vehicle = "NAME"` (a built-in, [`crate::vehicle::VEHICLES`]) or a `[vehicle]` table: the
    /// airframe the `[plant]` and `[actuators]` keys default to (a key the scenario writes
    /// itself wins). Recorded as written; absent: the plant is the `[plant]` table alone.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vehicle: Option<VehicleRef>,
    /// `[plant]`: the plant of (1), (86), (87) and the rotor geometry of (94).
    pub plant: PlantConfig,
    /// `[initial]`: the plant state at t = 0 (88).
    pub initial: InitialConfig,
    /// `[reference]`: the attitude and altitude references (89)–(91).
    pub reference: ReferenceConfig,
    /// `[disturbance]`: `τ_d` and `d_z` of (92).
    pub disturbance: Disturbances,
    /// `[controller]`: the law flown, its gains and timing.
    pub controller: ControllerConfig,
    /// What the controller measures (default: exact, as in the paper).
    #[serde(default, skip_serializing_if = "SensorConfig::is_ideal")]
    pub sensors: SensorConfig,
    /// Rotor limits and motor lag (default: ideal, as in the paper).
    #[serde(default, skip_serializing_if = "ActuatorConfig::is_default")]
    pub actuators: ActuatorConfig,
    /// `[sim]`: step, horizon, recording and the runner's guards.
    pub sim: SimConfig,
    #[serde(default)]
    /// `[metrics]`: the windows of the metrics (default: the paper's 20-s run).
    pub metrics: MetricsConfig,
}

/// The plant of (1), (86), (87) and the rotor geometry of (94).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantConfig {
    /// `m` (kg). Paper: 2.
    pub mass_kg: f64,
    /// `diag(J)` (kg·m²). Paper (86): [1.25, 1.25, 2.5].
    pub inertia_kg_m2: [f64; 3],
    /// `k_z` (N·s/m). Paper: 0.01.
    pub kz_n_s_per_m: f64,
    /// `g` (m/s²). Paper: 9.81.
    #[serde(default = "default_gravity")]
    pub gravity_m_s2: f64,
    /// `g1…g6` of (87)/R12 (`g_{2i−1}` in N·m·s/rad, `g_{2i}` in N·m·s²/rad²). Paper: 0.065.
    pub damping_g: [f64; 6],
    /// Sign of `N(ω)` in (1): `paper` (+N, R12) or `dissipative` (−N).
    #[serde(default = "default_damping_sign")]
    pub damping_sign: DampingSign,
    /// `altitude` (the paper's scope) or `six-dof` (thrust along body z also moves x, y).
    #[serde(default = "default_model")]
    pub model: PlantModel,
    /// `l` of (94) (m). Paper: 0.2.
    pub arm_m: f64,
    /// `c` of (94) (N·m/N). Paper: 0.25.
    pub yaw_coeff_m: f64,
    /// `x` (the sign rows of (94)/R11, default) or `plus` (rotors on the body axes).
    #[serde(default, skip_serializing_if = "is_x_layout")]
    pub rotor_layout: RotorLayout,
}

fn is_x_layout(l: &RotorLayout) -> bool {
    *l == RotorLayout::X
}

fn default_gravity() -> f64 {
    9.81
}
fn default_damping_sign() -> DampingSign {
    DampingSign::Paper
}
fn default_model() -> PlantModel {
    PlantModel::Altitude
}

/// Initial plant state (88), R8, R13.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialConfig {
    /// `q(0)`, scalar first; normalised before use (R13). Paper (88): [0.9486, 0.1826, 0.1826, 0.1826].
    pub q: [f64; 4],
    /// `ω(0)` (rad/s). R8: 0.
    #[serde(default)]
    pub omega_rad_s: [f64; 3],
    /// `z(0)` (m). Paper: 0.6.
    pub z_m: f64,
    /// `ż(0)` (m/s). R8: 0.
    #[serde(default)]
    pub zdot_m_s: f64,
    /// Horizontal position `[x, y]` (m) at t = 0 (6-DOF plant).
    #[serde(default)]
    pub xy_m: [f64; 2],
}

/// `[reference]`: what the controller tracks. Either the paper's attitude and altitude
/// references (`[reference.attitude]`, `[reference.altitude]`, the default) or, with a `kind`, a
/// position trajectory ([`TrajectoryRef`]: `kind = "circle"`, `radius_m = …`), which the
/// full-pose laws fly on the 6-DOF plant.
#[derive(Clone, Debug, PartialEq)]
pub struct ReferenceConfig {
    /// `[reference.attitude]`: `q_d` of (7) and its rates (a trajectory: the identity, held).
    pub attitude: AttitudeRef,
    /// `[reference.altitude]`: `z_d` of (90) (a trajectory: unused, 0).
    pub altitude: AltitudeRef,
    /// `kind = …`: the position trajectory, if the table names one.
    pub trajectory: Option<TrajectoryRef>,
}

impl ReferenceConfig {
    /// A position trajectory as the reference.
    pub fn trajectory(t: TrajectoryRef) -> Self {
        Self {
            attitude: AttitudeRef::Hold {
                q_d: [1.0, 0.0, 0.0, 0.0],
            },
            altitude: AltitudeRef::Constant { z_m: 0.0 },
            trajectory: Some(t),
        }
    }
}

impl Serialize for ReferenceConfig {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        match &self.trajectory {
            Some(t) => t.serialize(s),
            None => {
                let mut st = s.serialize_struct("ReferenceConfig", 2)?;
                st.serialize_field("attitude", &self.attitude)?;
                st.serialize_field("altitude", &self.altitude)?;
                st.end()
            }
        }
    }
}

/// The key of a trajectory table `v` (`waypoints[2]`, `ends`) that gives the error `m`, or `None`.
/// A `kind`-tagged table is read whole (serde keeps no path inside it), so each key is read
/// again alone with `kind`: the first that fails the same way is the culprit, and in an array
/// the first element that does. A missing field is no key's fault.
fn trajectory_culprit(v: &toml::Value, m: &str) -> Option<String> {
    if m.starts_with("missing field") {
        return None;
    }
    let t = v.as_table()?;
    let kind = t.get("kind")?;
    let fails_alike = |k: &str, val: toml::Value| {
        let probe =
            toml::Table::from_iter([("kind".to_string(), kind.clone()), (k.to_string(), val)]);
        TrajectoryRef::deserialize(toml::Value::Table(probe))
            .is_err_and(|e| e.message().trim() == m)
    };
    let (k, val) = t
        .iter()
        .filter(|(k, _)| *k != "kind")
        .find(|(k, val)| fails_alike(k, (*val).clone()))?;
    let element = match val {
        toml::Value::Array(a) => a
            .iter()
            .position(|e| fails_alike(k, toml::Value::Array(vec![e.clone()]))),
        _ => None,
    };
    Some(match element {
        Some(i) => format!("{k}[{i}]"),
        None => k.clone(),
    })
}

impl<'de> Deserialize<'de> for ReferenceConfig {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct Paper {
            attitude: AttitudeRef,
            altitude: AltitudeRef,
        }
        let v = toml::Value::deserialize(d)?;
        // With the inner path ("at `attitude`: …"), which the scenario's reader joins to its own.
        let err = |e: serde_path_to_error::Error<toml::de::Error>| {
            let path = e.path().to_string();
            let m = e.into_inner().message().trim().to_string();
            D::Error::custom(if path == "." {
                m
            } else {
                format!("at `{path}`: {m}")
            })
        };
        if v.get("kind").is_some() {
            return match TrajectoryRef::deserialize(v.clone()) {
                Ok(t) => Ok(Self::trajectory(t)),
                Err(e) => {
                    let m = e.message().trim().to_string();
                    Err(D::Error::custom(match trajectory_culprit(&v, &m) {
                        Some(at) => format!("at `{at}`: {m}"),
                        None => m,
                    }))
                }
            };
        }
        let p: Paper = serde_path_to_error::deserialize(v).map_err(err)?;
        Ok(Self {
            attitude: p.attitude,
            altitude: p.altitude,
            trajectory: None,
        })
    }
}

/// The controller under test: how it runs (`mode`, `rate_hz`) and which law (`kind` with its
/// gains), all in one `[controller]` table.
#[derive(Clone, Debug, PartialEq)]
pub struct ControllerConfig {
    /// `mode = "continuous"` (default, the paper) or `mode = "sampled"` with `rate_hz`.
    pub timing: Timing,
    /// The law (`kind`) and its gains, from the rest of the table.
    pub law: LawConfig,
    /// `[controller.position]`: the output-feedback position loop around an attitude law, for a
    /// trajectory reference (default: [`OfbPositionParams::paper_like`] for the paper's 2 kg).
    pub position: Option<PositionConfig>,
}

/// `[controller.position]`: [`quadctl_core::position::OfbPositionParams`].
pub type PositionConfig = OfbPositionParams<f64>;
/// `kind = "lee-se3"`: [`quadctl_core::baseline::se3::Se3Params`].
pub type Se3Config = Se3Params<f64>;
/// `kind = "px4-cascade"`: [`quadctl_core::baseline::px4::Px4Params`].
pub type Px4Config = Px4Params<f64>;

impl ControllerConfig {
    /// The position loop's gains: the table's, else [`OfbPositionParams::paper_like`] for the
    /// nominal mass `mass_kg` ([`Scenario::nominal_mass_kg`]: the named vehicle's, else the
    /// paper's; the paper's gains carried by the similarity rule).
    pub fn position_or_default(&self, mass_kg: f64) -> PositionConfig {
        self.position
            .unwrap_or_else(|| OfbPositionParams::paper_like(mass_kg))
    }
}

/// How the controller runs: `mode` and, when sampled, `rate_hz` (Hz; `sim.step_s` must divide
/// its period).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Timing {
    /// Part of the joint RK4 of the closed loop (the paper's idealised continuous-time loop).
    Continuous,
    /// A discrete-time system at `rate_hz`.
    Sampled {
        /// Controller rate (Hz); `sim.step_s` must divide its period into whole steps.
        rate_hz: f64,
    },
}

impl Timing {
    /// The controller rate of a sampled controller.
    pub fn rate_hz(&self) -> Option<f64> {
        match *self {
            Timing::Continuous => None,
            Timing::Sampled { rate_hz } => Some(rate_hz),
        }
    }
    /// The `mode` key of the table (`continuous` or `sampled`).
    pub fn mode(&self) -> ModeConfig {
        match self {
            Timing::Continuous => ModeConfig::Continuous,
            Timing::Sampled { .. } => ModeConfig::Sampled,
        }
    }
}

impl Serialize for ControllerConfig {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::Error;
        let mut t = toml::Table::try_from(&self.law).map_err(S::Error::custom)?;
        t.insert("kind".into(), toml::Value::String(self.law.kind().into()));
        if let Some(p) = &self.position {
            t.insert(
                "position".into(),
                toml::Value::try_from(p).map_err(S::Error::custom)?,
            );
        }
        if let Timing::Sampled { rate_hz } = self.timing {
            t.insert(
                "mode".into(),
                toml::Value::try_from(ModeConfig::Sampled).map_err(S::Error::custom)?,
            );
            t.insert("rate_hz".into(), toml::Value::Float(rate_hz));
        }
        t.serialize(s)
    }
}

/// Reading `[controller]` directly (outside [`Scenario::from_table_with`], which reports the key
/// path of an error inside the table) gives the error without its path.
impl<'de> Deserialize<'de> for ControllerConfig {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        ControllerConfig::from_value(toml::Value::deserialize(d)?)
            .map_err(|e| D::Error::custom(e.to_string()))
    }
}

impl ControllerConfig {
    /// Reads a `[controller]` table; an error names its full key path (`controller.k2`).
    pub fn from_value(v: toml::Value) -> Result<Self, ConfigError> {
        // The table under its key, for the paths of the messages (`controller.…`).
        let root = toml::Value::Table(toml::Table::from_iter([("controller".into(), v.clone())]));
        let at = |path: &str, msg: &str| diagnose::at(path, msg, Some(&root));
        let mut table: toml::Table = v
            .try_into()
            .map_err(|e: toml::de::Error| at("controller", e.message()))?;
        let kind = match table.remove("kind") {
            Some(toml::Value::String(k)) => k,
            Some(other) => {
                return Err(at(
                    "controller",
                    &format!("`kind` must be a string, got {other}"),
                ));
            }
            None => return Err(at("controller", "missing field `kind`")),
        };
        let mode = match table.remove("mode") {
            None => ModeConfig::Continuous,
            Some(v) => v
                .try_into()
                .map_err(|e: toml::de::Error| at("controller.mode", e.message()))?,
        };
        let rate_hz = match table.remove("rate_hz") {
            None => None,
            Some(toml::Value::Float(f)) => Some(f),
            Some(toml::Value::Integer(i)) => Some(i as f64),
            Some(other) => {
                return Err(at(
                    "controller.rate_hz",
                    &format!("expected a number, got {other}"),
                ));
            }
        };
        let position = match table.remove("position") {
            None => None,
            Some(v) => Some(serde_path_to_error::deserialize(v).map_err(|e| {
                let inner = e.path().to_string();
                let path = match inner.as_str() {
                    "." => "controller.position".to_string(),
                    _ => format!("controller.position.{inner}"),
                };
                at(&path, e.into_inner().message())
            })?),
        };
        let timing = match (mode, rate_hz) {
            (ModeConfig::Continuous, None) => Timing::Continuous,
            (ModeConfig::Continuous, Some(r)) => {
                return Err(ConfigError::invalid(
                    "controller.rate_hz",
                    r,
                    "only meaningful with controller.mode = \"sampled\"",
                ));
            }
            (ModeConfig::Sampled, Some(rate_hz)) => Timing::Sampled { rate_hz },
            (ModeConfig::Sampled, None) => {
                return Err(ConfigError::invalid(
                    "controller.rate_hz",
                    "(missing)",
                    "controller.mode = \"sampled\" needs the controller rate",
                ));
            }
        };
        let spec = LawSpec::find(&kind).ok_or_else(|| {
            let kinds: Vec<String> = LAWS.iter().map(|s| format!("`{}`", s.kind)).collect();
            at(
                "controller",
                &format!(
                    "unknown variant `{kind}`, expected one of {}",
                    kinds.join(", ")
                ),
            )
        })?;
        let law = (spec.read)(toml::Value::Table(table)).map_err(|e| {
            let inner = e.path().to_string();
            let path = if inner == "." {
                "controller".to_string()
            } else {
                format!("controller.{inner}")
            };
            at(&path, e.into_inner().message())
        })?;
        Ok(ControllerConfig {
            timing,
            law,
            position,
        })
    }
}

/// The body of a `kind` that has no fields (see the function's docs).
pub use quadctl_engine::disturbance::no_fields;

/// How the attitude filter (29) starts: [`AttitudeFilterInit`] (`p-zero` printed, `rf-zero`).
pub type FilterInitConfig = AttitudeFilterInit;

/// How the controller runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ModeConfig {
    /// Part of the joint RK4 of the closed loop (the paper's idealised continuous-time loop).
    Continuous,
    /// A discrete-time system at `rate_hz`: sampled measurement, ZOH command, its own states
    /// advanced by one RK4 step per tick with the measurement held.
    Sampled,
}

/// Integration and output settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimConfig {
    /// RK4 step `h` (s). Errata: 1e-4.
    pub step_s: f64,
    /// Horizon (s). Paper: 20.
    pub t_final_s: f64,
    /// Rate of `timeseries.csv` (Hz); must divide `1/step_s` into whole steps. Default 1000.
    #[serde(default = "default_record_rate")]
    pub record_rate_hz: f64,
    /// Cut-off of the zero-phase 2nd-order Butterworth low-pass of the `_lp` columns (Hz). Default 5.
    #[serde(default = "default_lowpass")]
    pub lowpass_hz: f64,
    /// Largest `|‖q‖ − 1|` accepted after one step.
    #[serde(default = "default_norm_tol")]
    pub norm_drift_tol: f64,
}

fn default_record_rate() -> f64 {
    1000.0
}
fn default_lowpass() -> f64 {
    5.0
}
fn default_norm_tol() -> f64 {
    1e-6
}

/// Windows of the metrics (s).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MetricsConfig {
    /// Steady-state window for RMS/max errors, total variation and switching rate. Default [10, 20].
    pub steady_window_s: [f64; 2],
    /// Controls "settle" after this time (τ, u, f ranges). Default 5.
    pub settle_after_s: f64,
    /// Second `max |ω|` taken after this time. Default 2.
    pub omega_after_s: f64,
}

impl Default for MetricsConfig {
    fn default() -> Self {
        Self {
            steady_window_s: [10.0, 20.0],
            settle_after_s: 5.0,
            omega_after_s: 2.0,
        }
    }
}
