//! Rotor actuators: thrust limits with a saturation policy (in `quadctl_core::mixer`) and a
//! first-order motor lag per rotor.

use quadctl_core::{Command, QuadMixer, RotorLimits, SaturationPolicy};
use serde::{Deserialize, Serialize};

/// Saturation policy names in the config: the core's [`SaturationPolicy`] (`clip`,
/// `preserve-thrust-roll-pitch`).
pub type SaturationConfig = SaturationPolicy;

/// `[actuators]`. The default is the paper's: unbounded, instantaneous rotors.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorConfig {
    /// Per-rotor thrust limits `[f_min, f_max]` (N), `f_min ≥ 0`; absent = unbounded.
    #[serde(default)]
    pub thrust_limits_n: Option<[f64; 2]>,
    /// How an infeasible command is reduced (with limits).
    #[serde(default = "default_policy", deserialize_with = "policy_name")]
    pub saturation: SaturationConfig,
    /// First-order motor time constant (s); 0 = instantaneous.
    #[serde(default)]
    pub motor_time_constant_s: f64,
}

fn default_policy() -> SaturationConfig {
    SaturationConfig::PreserveThrustRollPitch
}

/// The policy from its name; anything else (a table such as `{ kind = "clip" }`) is refused
/// with the names, not serde's "wanted exactly 1 element".
fn policy_name<'de, D: serde::Deserializer<'de>>(d: D) -> Result<SaturationConfig, D::Error> {
    const NAMES: &str =
        "one of the names \"clip\", \"preserve-thrust-roll-pitch\" (a string, not a table)";
    #[derive(Deserialize)]
    #[serde(untagged)]
    enum Raw {
        Name(String),
        Other(serde::de::IgnoredAny),
    }
    match Raw::deserialize(d)? {
        Raw::Name(n) if n == "clip" => Ok(SaturationConfig::Clip),
        Raw::Name(n) if n == "preserve-thrust-roll-pitch" => {
            Ok(SaturationConfig::PreserveThrustRollPitch)
        }
        Raw::Name(n) => Err(serde::de::Error::custom(format!(
            "`{n}` is not a saturation policy: {NAMES}"
        ))),
        Raw::Other(_) => Err(serde::de::Error::custom(format!(
            "not a saturation policy: {NAMES}"
        ))),
    }
}

impl ActuatorConfig {
    /// Whether this is the paper's default (no limits, no lag), which a resolved scenario leaves out.
    pub fn is_default(&self) -> bool {
        *self == Self::default()
    }
}

impl Default for ActuatorConfig {
    fn default() -> Self {
        Self {
            thrust_limits_n: None,
            saturation: default_policy(),
            motor_time_constant_s: 0.0,
        }
    }
}

/// The actuator model of a run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Actuators {
    /// The allocation (94)/R11 from the wrench to rotor thrusts.
    pub mixer: QuadMixer<f64>,
    /// Per-rotor thrust limits (N); `None` = unbounded.
    pub limits: Option<RotorLimits<f64>>,
    /// How a command outside the limits is reduced.
    pub policy: SaturationPolicy,
    /// Motor time constant (s); 0 = none.
    pub time_constant_s: f64,
}

impl Actuators {
    /// True when the plant receives the controller's wrench unchanged (the paper).
    pub fn is_ideal(&self) -> bool {
        self.limits.is_none() && self.time_constant_s == 0.0
    }

    /// Commanded rotor thrusts (within the limits) and whether they were saturated.
    #[inline]
    pub fn command(&self, cmd: &Command<f64>) -> ([f64; 4], bool) {
        match &self.limits {
            None => (self.mixer.allocate(cmd), false),
            Some(l) => {
                let a = self.mixer.allocate_limited(cmd, l, self.policy);
                (a.rotor_n, a.saturated)
            }
        }
    }

    /// Motor lag `ḟ = (f_cmd − f)/τ_m`.
    #[inline]
    pub fn rate(&self, f: &[f64; 4], f_cmd: &[f64; 4]) -> [f64; 4] {
        core::array::from_fn(|i| (f_cmd[i] - f[i]) / self.time_constant_s)
    }
}
