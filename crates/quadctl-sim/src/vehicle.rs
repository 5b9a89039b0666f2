//! Vehicles as data: mass, inertia, rotor geometry, rotor coefficients and limits,
//! motor lag and drag, from which the plant of (1), the mixer of (94) and the actuator model
//! derive ([`VehicleConfig::apply`]). The built-in vehicles are `presets/vehicles/*.toml`, each
//! number with its source; a scenario names one (`vehicle = "crazyflie2"`) or writes its own
//! `[vehicle]` table, and `quadctl run … --vehicle NAME` moves a scenario onto another vehicle
//! with the similarity rule of `docs/vehicles.md` ([`crate::Scenario::on_vehicle`]).

use serde::{Deserialize, Serialize};

use crate::actuators::ActuatorConfig;
use crate::config::PlantConfig;
use crate::error::ConfigError;
use quadctl_core::RotorLayout;

/// How the rotors sit on the frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum VehicleLayout {
    /// (94) as printed: the × sign pattern with `l` = `arm_length_m` the moment arm about both
    /// body axes (the paper calls `l` the distance to the rotor axes).
    Paper,
    /// An × frame: rotors on the diagonals at `arm_length_m` from the centre, moment arm
    /// `arm_length_m/√2` about each body axis.
    X,
    /// A + frame: rotors on the body axes at `arm_length_m`.
    Plus,
}

/// `[vehicle]`: one airframe. Units are in the key names; `sources` cites every number.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleConfig {
    /// Short name (built-ins: their file name).
    pub name: String,
    /// One line: what the vehicle is.
    #[serde(default)]
    pub description: String,
    /// Where the numbers come from.
    #[serde(default)]
    pub sources: Vec<String>,
    /// `m` (kg).
    pub mass_kg: f64,
    /// `diag(J)` (kg·m²), principal axes = body axes.
    pub inertia_kg_m2: [f64; 3],
    /// `paper`, `x` or `plus`.
    pub layout: VehicleLayout,
    /// Centre of mass to each rotor axis (m).
    pub arm_length_m: f64,
    /// Rotor thrust coefficient `k_f` of `f = k_f ϖ²` (N/(rad/s)²).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thrust_coeff_n_per_rad2_s2: Option<f64>,
    /// Rotor yaw-moment coefficient `k_m` of `τ = k_m ϖ²` (N·m/(rad/s)²).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub moment_coeff_nm_per_rad2_s2: Option<f64>,
    /// `c` of (94) (N·m per N); absent: `k_m/k_f`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub yaw_coeff_m: Option<f64>,
    /// Rotor speed range `[ϖ_min, ϖ_max]` (rad/s); with `k_f` it gives the thrust limits.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotor_speed_limits_rad_s: Option<[f64; 2]>,
    /// Per-rotor thrust limits `[f_min, f_max]` (N), when given directly (not with the speeds).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotor_thrust_limits_n: Option<[f64; 2]>,
    /// First-order motor time constant (s); 0 = instantaneous.
    #[serde(default)]
    pub motor_time_constant_s: f64,
    /// `k_z` of (1): linear vertical drag (N·s/m).
    #[serde(default)]
    pub drag_z_n_s_per_m: f64,
    /// `g1…g6` of (87)/R12: rotational aerodynamic damping.
    #[serde(default)]
    pub damping_g: [f64; 6],
}

/// The built-in vehicles, `(name, TOML text)`, the paper's first.
pub const VEHICLES: &[(&str, &str)] = &[
    (
        "xian2015",
        include_str!("../presets/vehicles/xian2015.toml"),
    ),
    (
        "crazyflie2",
        include_str!("../presets/vehicles/crazyflie2.toml"),
    ),
    (
        "hummingbird",
        include_str!("../presets/vehicles/hummingbird.toml"),
    ),
];

/// The TOML text of a built-in vehicle.
pub fn vehicle_text(name: &str) -> Option<&'static str> {
    VEHICLES.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}

/// A built-in vehicle by name.
///
/// ```
/// let cf = quadctl_sim::vehicle::builtin("crazyflie2")?;
/// assert!((cf.thrust_to_weight(9.81) - 2.41).abs() < 0.01); // 4·f_max / (m g)
/// assert!(quadctl_sim::vehicle::builtin("unknown").is_err());
/// # Ok::<(), quadctl_sim::ConfigError>(())
/// ```
pub fn builtin(name: &str) -> Result<VehicleConfig, ConfigError> {
    let text = vehicle_text(name).ok_or_else(|| {
        let names: Vec<&str> = VEHICLES.iter().map(|(n, _)| *n).collect();
        ConfigError::invalid(
            "vehicle",
            name,
            format!("no such vehicle; built-in: {}", names.join(", ")),
        )
    })?;
    VehicleConfig::from_toml(text)
}

/// `vehicle = "NAME"` or an inline `[vehicle]` table in a scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum VehicleRef {
    /// A built-in vehicle.
    Named(String),
    /// A vehicle written out.
    Inline(Box<VehicleConfig>),
}

impl VehicleRef {
    /// The vehicle, validated.
    pub fn resolve(&self) -> Result<VehicleConfig, ConfigError> {
        let v = match self {
            VehicleRef::Named(n) => builtin(n)?,
            VehicleRef::Inline(v) => (**v).clone(),
        };
        v.validate()?;
        Ok(v)
    }

    /// The vehicle's name.
    pub fn name(&self) -> &str {
        match self {
            VehicleRef::Named(n) => n,
            VehicleRef::Inline(v) => &v.name,
        }
    }
}

fn positive(key: &str, v: f64) -> Result<(), ConfigError> {
    if v > 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(ConfigError::invalid(
            format!("vehicle.{key}"),
            v,
            "must be positive and finite",
        ))
    }
}

fn non_negative(key: &str, v: f64) -> Result<(), ConfigError> {
    if v >= 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(ConfigError::invalid(
            format!("vehicle.{key}"),
            v,
            "must be finite and non-negative",
        ))
    }
}

impl VehicleConfig {
    /// Reads a vehicle file: a `[vehicle]` table (the form of `presets/vehicles/*.toml`).
    pub fn from_toml(text: &str) -> Result<Self, ConfigError> {
        let mut t = crate::scenario::parse_table(text).map_err(|e| e.parsing("vehicle"))?;
        let v = t.remove("vehicle").ok_or_else(|| ConfigError::ParseOf {
            what: "vehicle",
            message: "a vehicle file holds one `[vehicle]` table".into(),
        })?;
        if let Some(k) = t.keys().next() {
            return Err(ConfigError::ParseOf {
                what: "vehicle",
                message: format!("at `{k}`: a vehicle file holds only the `[vehicle]` table"),
            });
        }
        let v: Self = serde_path_to_error::deserialize(v).map_err(|e| {
            // The table itself (a missing field) has the path `.`.
            let path = match e.path().to_string() {
                p if p == "." => "vehicle".to_string(),
                p => format!("vehicle.{p}"),
            };
            ConfigError::ParseOf {
                what: "vehicle",
                message: format!("at `{path}`: {}", e.into_inner().message().trim()),
            }
        })?;
        v.validate()?;
        Ok(v)
    }

    /// The vehicle as a `[vehicle]` file.
    pub fn to_toml(&self) -> String {
        let mut t = toml::Table::new();
        t.insert(
            "vehicle".into(),
            toml::Value::try_from(self).expect("a vehicle serialises"),
        );
        crate::text::compact_toml_floats(&toml::to_string(&t).expect("a vehicle serialises"))
    }

    /// Checks every value; the error names `vehicle.<key>`.
    pub fn validate(&self) -> Result<(), ConfigError> {
        positive("mass_kg", self.mass_kg)?;
        for (i, j) in self.inertia_kg_m2.iter().enumerate() {
            positive(&format!("inertia_kg_m2[{i}]"), *j)?;
        }
        positive("arm_length_m", self.arm_length_m)?;
        if let Some(k) = self.thrust_coeff_n_per_rad2_s2 {
            positive("thrust_coeff_n_per_rad2_s2", k)?;
        }
        if let Some(k) = self.moment_coeff_nm_per_rad2_s2 {
            positive("moment_coeff_nm_per_rad2_s2", k)?;
        }
        match (
            self.yaw_coeff_m,
            self.thrust_coeff_n_per_rad2_s2,
            self.moment_coeff_nm_per_rad2_s2,
        ) {
            // Given twice (c and k_m/k_f) they must agree: one of them would be ignored.
            (Some(c), Some(kf), Some(km)) if (km / kf - c).abs() > 1e-9 * c.abs() => {
                return Err(ConfigError::invalid(
                    "vehicle.yaw_coeff_m",
                    c,
                    format!(
                        "differs from moment_coeff_nm_per_rad2_s2 / thrust_coeff_n_per_rad2_s2 = {}: give the yaw coefficient once (yaw_coeff_m, or k_m with k_f)",
                        crate::text::num(km / kf)
                    ),
                ));
            }
            (Some(c), _, _) => positive("yaw_coeff_m", c)?,
            (None, Some(_), Some(_)) => {}
            _ => {
                return Err(ConfigError::invalid(
                    "vehicle.yaw_coeff_m",
                    "(missing)",
                    "give yaw_coeff_m, or both thrust_coeff_n_per_rad2_s2 and moment_coeff_nm_per_rad2_s2 (c = k_m/k_f)",
                ));
            }
        }
        match (self.rotor_speed_limits_rad_s, self.rotor_thrust_limits_n) {
            (Some(_), Some(_)) => {
                return Err(ConfigError::invalid(
                    "vehicle.rotor_thrust_limits_n",
                    "(both)",
                    "give the rotor limits once: rotor_speed_limits_rad_s (with k_f) or rotor_thrust_limits_n",
                ));
            }
            (Some([lo, hi]), None) => {
                if self.thrust_coeff_n_per_rad2_s2.is_none() {
                    return Err(ConfigError::invalid(
                        "vehicle.thrust_coeff_n_per_rad2_s2",
                        "(missing)",
                        "rotor_speed_limits_rad_s needs k_f to give thrust limits",
                    ));
                }
                non_negative("rotor_speed_limits_rad_s[0]", lo)?;
                if !(hi > lo && hi.is_finite()) {
                    return Err(ConfigError::invalid(
                        "vehicle.rotor_speed_limits_rad_s[1]",
                        hi,
                        "must be finite and above the minimum",
                    ));
                }
            }
            (None, Some([lo, hi])) => {
                non_negative("rotor_thrust_limits_n[0]", lo)?;
                if !(hi > lo && hi.is_finite()) {
                    return Err(ConfigError::invalid(
                        "vehicle.rotor_thrust_limits_n[1]",
                        hi,
                        "must be finite and above the minimum",
                    ));
                }
            }
            (None, None) => {}
        }
        non_negative("motor_time_constant_s", self.motor_time_constant_s)?;
        non_negative("drag_z_n_s_per_m", self.drag_z_n_s_per_m)?;
        for (i, g) in self.damping_g.iter().enumerate() {
            non_negative(&format!("damping_g[{i}]"), *g)?;
        }
        if let Some([lo, hi]) = self.thrust_limits_n() {
            let weight = self.mass_kg * 9.81;
            if 4.0 * lo >= weight || 4.0 * hi <= weight {
                // The key the file gave: speed limits are turned into thrusts by k_f ω².
                let (key, given, how) = match self.rotor_speed_limits_rad_s {
                    Some(w) if self.rotor_thrust_limits_n.is_none() => (
                        "vehicle.rotor_speed_limits_rad_s",
                        w,
                        " (k_f ω² with thrust_coeff_n_per_rad2_s2)",
                    ),
                    _ => ("vehicle.rotor_thrust_limits_n", [lo, hi], ""),
                };
                return Err(ConfigError::invalid(
                    key,
                    given,
                    format!(
                        "four rotors give {} to {} N{how}: the weight m·g = {} N must lie inside",
                        crate::text::num(4.0 * lo),
                        crate::text::num(4.0 * hi),
                        crate::text::num(weight)
                    ),
                ));
            }
        }
        Ok(())
    }

    /// `c` of (94): `yaw_coeff_m`, else `k_m/k_f` (m).
    pub fn yaw_coeff(&self) -> f64 {
        self.yaw_coeff_m.unwrap_or_else(|| {
            self.moment_coeff_nm_per_rad2_s2.unwrap_or(f64::NAN)
                / self.thrust_coeff_n_per_rad2_s2.unwrap_or(f64::NAN)
        })
    }

    /// `l` of (94): the moment arm of a rotor's thrust about the roll and pitch axes (m).
    pub fn moment_arm_m(&self) -> f64 {
        match self.layout {
            VehicleLayout::Paper | VehicleLayout::Plus => self.arm_length_m,
            VehicleLayout::X => self.arm_length_m * core::f64::consts::FRAC_1_SQRT_2,
        }
    }

    /// The mixer's sign pattern.
    pub fn rotor_layout(&self) -> RotorLayout {
        match self.layout {
            VehicleLayout::Paper | VehicleLayout::X => RotorLayout::X,
            VehicleLayout::Plus => RotorLayout::Plus,
        }
    }

    /// Per-rotor thrust limits (N): given, or `k_f ϖ²` at the speed limits; `None` = unbounded.
    pub fn thrust_limits_n(&self) -> Option<[f64; 2]> {
        self.rotor_thrust_limits_n.or_else(|| {
            let k = self.thrust_coeff_n_per_rad2_s2?;
            self.rotor_speed_limits_rad_s
                .map(|[lo, hi]| [k * lo * lo, k * hi * hi])
        })
    }

    /// Largest collective thrust over the weight `m g` (∞ without limits).
    pub fn thrust_to_weight(&self, g: f64) -> f64 {
        self.thrust_limits_n()
            .map_or(f64::INFINITY, |[_, hi]| 4.0 * hi / (self.mass_kg * g))
    }

    /// Largest roll (x) torque the rotors give about hover at full collective thrust: two rotors
    /// up by Δ, two down by Δ, `Δ = min(f_max − m g/4, m g/4 − f_min)`; `4 l Δ` on an × frame
    /// (τ1 = l(−f1 − f2 + f3 + f4)), `2 l Δ` on a + frame (τ1 = l(f2 − f4)) (N·m; ∞ without
    /// limits).
    pub fn roll_authority_nm(&self, g: f64) -> f64 {
        let pairs = match self.layout {
            VehicleLayout::Paper | VehicleLayout::X => 4.0,
            VehicleLayout::Plus => 2.0,
        };
        self.thrust_limits_n().map_or(f64::INFINITY, |[lo, hi]| {
            let hover = self.mass_kg * g / 4.0;
            pairs * self.moment_arm_m() * (hi - hover).min(hover - lo)
        })
    }

    /// Writes the vehicle into a plant and actuator config: mass, inertia, drag, damping, the
    /// mixer's arm, yaw coefficient and layout; thrust limits and motor lag where the vehicle
    /// gives them (a vehicle without rotor limits, or with no motor lag, keeps the config's, as
    /// a scenario naming it does). Gravity, the sign of the damping, the plant model and the
    /// saturation policy are the scenario's.
    pub fn apply(&self, plant: &mut PlantConfig, actuators: &mut ActuatorConfig) {
        plant.mass_kg = self.mass_kg;
        plant.inertia_kg_m2 = self.inertia_kg_m2;
        plant.kz_n_s_per_m = self.drag_z_n_s_per_m;
        plant.damping_g = self.damping_g;
        plant.arm_m = self.moment_arm_m();
        plant.yaw_coeff_m = self.yaw_coeff();
        plant.rotor_layout = self.rotor_layout();
        if let Some(l) = self.thrust_limits_n() {
            actuators.thrust_limits_n = Some(l);
        }
        if self.motor_time_constant_s > 0.0 {
            actuators.motor_time_constant_s = self.motor_time_constant_s;
        }
    }

    /// The `[plant]` and `[actuators]` keys the vehicle gives, as TOML values (what a scenario
    /// that names the vehicle gets where it does not write the key itself).
    pub(crate) fn table_defaults(&self) -> [(&'static str, &'static str, Option<toml::Value>); 9] {
        let f = |v: f64| Some(toml::Value::Float(v));
        let arr = |v: &[f64]| {
            Some(toml::Value::Array(
                v.iter().map(|x| toml::Value::Float(*x)).collect(),
            ))
        };
        let layout = match self.rotor_layout() {
            RotorLayout::X => "x",
            RotorLayout::Plus => "plus",
        };
        [
            ("plant", "mass_kg", f(self.mass_kg)),
            ("plant", "inertia_kg_m2", arr(&self.inertia_kg_m2)),
            ("plant", "kz_n_s_per_m", f(self.drag_z_n_s_per_m)),
            ("plant", "damping_g", arr(&self.damping_g)),
            ("plant", "arm_m", f(self.moment_arm_m())),
            ("plant", "yaw_coeff_m", f(self.yaw_coeff())),
            (
                "plant",
                "rotor_layout",
                Some(toml::Value::String(layout.into())),
            ),
            (
                "actuators",
                "thrust_limits_n",
                self.thrust_limits_n().and_then(|l| arr(&l)),
            ),
            (
                "actuators",
                "motor_time_constant_s",
                (self.motor_time_constant_s > 0.0)
                    .then_some(toml::Value::Float(self.motor_time_constant_s)),
            ),
        ]
    }
}
