//! The laws a scenario selects with `[controller] kind`: their config types (each the law's
//! own params type from `quadctl-core` where it has one), the table [`LAWS`] (each `kind` with
//! its summary, what it measures, its default gains and its ablations), and what the rest of the
//! configuration asks of a law (its construction, its guards, its gains on another vehicle), all
//! generated from core's registry (`quadctl_core::for_each_law!`) by the rules of each class.

use quadctl_core::baseline::AltitudePd;
use quadctl_core::baseline::geometric::GeometricParams;
use quadctl_core::baseline::pd::PdParams;
use quadctl_core::baseline::rise::{RiseGains, RiseParams};
use quadctl_core::ofb::Xian2015Params;
use quadctl_core::{ParamError, Switching};
use serde::{Deserialize, Serialize};

use super::transfer::{Similarity, scale_xian};
use super::{FilterInitConfig, PlantConfig, no_fields};
use crate::error::ConfigError;
use crate::law::{AnyLaw, Measures};

/// An ablation: an edit of the law's config.
pub type Ablate = fn(&mut LawConfig);

/// How a law's table (without `kind`) reads.
type ReadLaw = fn(toml::Value) -> Result<LawConfig, serde_path_to_error::Error<toml::de::Error>>;

/// One law quadctl flies: its `kind`, how its table reads, what it measures, its documented
/// defaults, and the ablations `quadctl compare` flies beside it.
pub struct LawSpec {
    /// The `kind` name in `[controller]`.
    pub kind: &'static str,
    /// A one-line description of the law.
    pub summary: &'static str,
    /// What the law reads.
    pub measures: Measures,
    /// The gains a comparison gives it on a plant: the `xian2015` preset's for the paper's law
    /// (moved to the plant's vehicle by the similarity rule), the documented tuning ([`tuned`])
    /// on the plant's own m and J for the baselines.
    pub defaults: fn(&PlantConfig) -> LawConfig,
    /// `quadctl compare` keeps a scenario's own gains when the scenario already flies this law.
    pub keeps_scenario_gains: bool,
    /// `(name suffix, edit)` of the ablations compared beside the law.
    pub ablations: &'static [(&'static str, Ablate)],
    /// A full-pose law: it flies a position trajectory only (an attitude law flies either, with
    /// the position loop around it on a trajectory).
    pub needs_trajectory: bool,
    pub(super) read: ReadLaw,
}

impl From<Xian2015Config> for LawConfig {
    fn from(c: Xian2015Config) -> Self {
        LawConfig::Xian2015Ofb(c)
    }
}

impl LawSpec {
    /// A full-state baseline: the documented tuning as its gains, no ablations.
    const fn baseline(
        kind: &'static str,
        summary: &'static str,
        defaults: fn(&PlantConfig) -> LawConfig,
        read: ReadLaw,
    ) -> Self {
        LawSpec {
            kind,
            summary,
            measures: Measures::FullState,
            defaults,
            keeps_scenario_gains: false,
            ablations: &[],
            needs_trajectory: false,
            read,
        }
    }

    /// A full-pose baseline: as [`LawSpec::baseline`], measuring the full pose and flying only
    /// a position trajectory.
    const fn full_pose(
        kind: &'static str,
        summary: &'static str,
        defaults: fn(&PlantConfig) -> LawConfig,
        read: ReadLaw,
    ) -> Self {
        LawSpec {
            measures: Measures::FullPose,
            needs_trajectory: true,
            ..Self::baseline(kind, summary, defaults, read)
        }
    }

    /// The law of `kind`.
    pub fn find(kind: &str) -> Option<&'static LawSpec> {
        LAWS.iter().find(|s| s.kind == kind)
    }
}

/// [`LawConfig`], [`LAWS`] and what the configuration asks of each law, from the registry's
/// entries (`quadctl_core::for_each_law!`).
macro_rules! law_config {
    (
        []
        [$(($v:ident, $kind:literal, $class:ident, $law:ident, $params:ident, $pv:ident,
            $cv:ident, [$($place:ident)?], $sum:literal)),*]
        [$(($fv:ident, $fkind:literal, $flaw:ident, $fparams:ident, $fcv:ident,
            [$fplace:ident], $fsum:literal)),*]
    ) => {
        /// The law, selected by `kind` (see [`LAWS`]).
        #[derive(Clone, Debug, PartialEq, Serialize)]
        #[serde(untagged)]
        pub enum LawConfig {
            $(
                #[doc = concat!("`kind = \"", $kind, "\"`: ", $sum, ".")]
                $cv(config_type!($class, $params)),
            )*
            $(
                #[doc = concat!("`kind = \"", $fkind, "\"`: ", $fsum, ".")]
                $fcv(quadctl_core::registry::$fparams<f64>),
            )*
        }

        /// The registry of laws, in table order (`quadctl_core::registry`'s).
        const TABLE: [LawSpec; 0 $(+ one!($kind))* $(+ one!($fkind))*] = [
            $(law_spec!($class, $kind, $sum, $cv, [$($place)?]),)*
            $(LawSpec::full_pose(
                $fkind,
                $fsum,
                |p| LawConfig::$fcv(tuned::$fplace(p.mass_kg, p.inertia_kg_m2)),
                |t| serde_path_to_error::deserialize(t).map(LawConfig::$fcv),
            ),)*
        ];

        impl LawConfig {
            /// The `kind` name.
            pub fn kind(&self) -> &'static str {
                match self {
                    $(LawConfig::$cv(_) => $kind,)*
                    $(LawConfig::$fcv(_) => $fkind,)*
                }
            }

            /// The law's registry entry.
            pub fn spec(&self) -> &'static LawSpec {
                match self {
                    $(LawConfig::$cv(_) => {
                        const I: usize = position($kind);
                        &LAWS[I]
                    })*
                    $(LawConfig::$fcv(_) => {
                        const I: usize = position($fkind);
                        &LAWS[I]
                    })*
                }
            }

            /// The law, its params validated once by its core constructor (`bad` names a failed
            /// field's config key); the paper's law's params come from `xian` (its `V̄` may be
            /// drawn from the scenario's seed).
            pub(super) fn build(
                &self,
                xian: impl FnOnce(&Xian2015Config) -> Result<Xian2015Params<f64>, ConfigError>,
                bad: impl Fn(ParamError) -> ConfigError,
            ) -> Result<AnyLaw, ConfigError> {
                Ok(match self {
                    $(LawConfig::$cv(c) => AnyLaw::$v(build!($class, $law, c, xian, bad)),)*
                    $(LawConfig::$fcv(c) => {
                        AnyLaw::$fv(quadctl_core::registry::$flaw::new(*c).map_err(bad)?)
                    })*
                })
            }

            /// The law's guards as written: the smallest `|e0|` (laws with a term singular at
            /// e0 = 0 of (8); `None` for the others) and the smallest `cos θ cos φ` of (67) (−∞
            /// for the full-pose laws, which fly only on a trajectory, where the position loop's
            /// guards apply).
            pub(super) fn guards(&self) -> (Option<f64>, f64) {
                match self {
                    $(LawConfig::$cv(c) => guards!($class, c),)*
                    $(LawConfig::$fcv(_) => (None, f64::NEG_INFINITY),)*
                }
            }

            /// The gains moved onto another vehicle by the similarity rule
            /// (`docs/vehicles.md`): torque-like gains and inertia estimates by `S`, force-like
            /// gains and mass estimates by `r` (each law's `scale_gains`; for the baselines'
            /// pole placement this is the placement on the new vehicle: `K ∝ J`, `k ∝ m`).
            pub fn scale(&mut self, k: Similarity) {
                let s = k.s3();
                match self {
                    $(LawConfig::$cv(c) => scale!($class, c, k, s),)*
                    $(LawConfig::$fcv(c) => c.scale_gains(&s, k.r),)*
                }
            }
        }
    };
}

/// `1` (a term of a count).
macro_rules! one {
    ($x:tt) => {
        1
    };
}

/// An attitude law's config type, by its class: the paper's law has its own table (its `V̄` is
/// drawn or read), the baselines read their core params type.
macro_rules! config_type {
    (ofb, $params:ident) => {
        Xian2015Config
    };
    ($class:ident, $params:ident) => {
        quadctl_core::registry::$params<f64>
    };
}

/// An attitude law's registry entry, by its class.
macro_rules! law_spec {
    (ofb, $kind:literal, $sum:literal, $cv:ident, []) => {
        LawSpec {
            kind: $kind,
            summary: $sum,
            measures: Measures::OutputOnly,
            defaults: |p| crate::presets::paper_law_for(p).into(),
            keeps_scenario_gains: true,
            ablations: &[("-nonn", |l| {
                if let LawConfig::$cv(c) = l {
                    c.nn_enabled = false;
                }
            })],
            needs_trajectory: false,
            read: |t| serde_path_to_error::deserialize(t).map(LawConfig::$cv),
        }
    };
    ($class:ident, $kind:literal, $sum:literal, $cv:ident, [$place:ident]) => {
        LawSpec::baseline(
            $kind,
            $sum,
            |p| LawConfig::$cv(tuned::$place(p.mass_kg, p.inertia_kg_m2)),
            |t| serde_path_to_error::deserialize(t).map(LawConfig::$cv),
        )
    };
}

/// An attitude law from its config, by its class.
macro_rules! build {
    (ofb, $law:ident, $c:ident, $xian:ident, $bad:ident) => {
        quadctl_core::registry::$law::new($xian($c)?).map_err($bad)?
    };
    ($class:ident, $law:ident, $c:ident, $xian:ident, $bad:ident) => {
        quadctl_core::registry::$law::new(*$c).map_err($bad)?
    };
}

/// An attitude law's guards, by its class.
macro_rules! guards {
    (stateless, $c:ident) => {
        (None, $c.guard_tilt_min)
    };
    ($class:ident, $c:ident) => {
        (Some($c.guard_e0_min), $c.guard_tilt_min)
    };
}

/// An attitude law on another vehicle, by its class.
macro_rules! scale {
    (ofb, $c:ident, $k:ident, $s:ident) => {
        scale_xian($c, $k)
    };
    ($class:ident, $c:ident, $k:ident, $s:ident) => {
        $c.scale_gains(&$s, $k.r)
    };
}

quadctl_core::for_each_law!(law_config!);

/// The registry of laws, in table order: the one place a `kind` is named.
pub static LAWS: [LawSpec; TABLE.len()] = TABLE;

/// The index of `kind` in [`LAWS`] (evaluated at compile time: a `kind` missing from the table
/// does not compile).
const fn position(kind: &str) -> usize {
    let mut i = 0;
    while i < TABLE.len() {
        let k = TABLE[i].kind.as_bytes();
        let b = kind.as_bytes();
        if k.len() == b.len() {
            let mut j = 0;
            while j < b.len() && k[j] == b[j] {
                j += 1;
            }
            if j == b.len() {
                return i;
            }
        }
        i += 1;
    }
    panic!("a kind of the registry is missing from LAWS")
}

// The baselines' tables are their core params types (`quadctl_core` feature `serde`): one type,
// read here and validated by the law's constructor. The names below are kept for the API.

/// The PD baseline's table: [`quadctl_core::baseline::pd::PdParams`].
pub type PdConfig = PdParams<f64>;
/// The SO(3) baseline's table: [`quadctl_core::baseline::geometric::GeometricParams`].
pub type GeometricConfig = GeometricParams<f64>;
/// The RISE baseline's table: [`quadctl_core::baseline::rise::RiseParams`].
pub type RiseConfig = RiseParams<f64>;
/// Gains of one RISE loop: [`quadctl_core::baseline::rise::RiseGains`].
pub type RiseGainsConfig = RiseGains<f64>;
/// The baselines' altitude loop: [`quadctl_core::baseline::AltitudePd`].
pub type AltitudePdConfig = AltitudePd<f64>;

/// Gains of the baselines ([`quadctl_core::baseline::placed`], where the C API finds them too):
/// one documented rule, pole placement on the linearised error
/// dynamics of a vehicle's own m and J (the `*_for` functions; the plain ones are the paper's
/// vehicle, J = diag(1.25, 1.25, 2.5) kg·m², m = 2 kg), never tuned on the comparison cases:
/// critically damped (ζ = 1), attitude ω_n = 10 rad/s (ten times the reference's 1 rad/s, half
/// the OFB filter's k2 = 20), altitude ω_n = 5 rad/s.
pub mod tuned {
    pub use quadctl_core::baseline::placed::*;
}

/// `V̄` of (37) (erratum R6).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum VbarConfig {
    /// The fixed matrix shipped in `presets/data/xian2015_vbar.csv` (drawn once from U[−1, 1]).
    #[serde(deserialize_with = "no_fields")]
    Xian2015,
    /// Drawn from U[−range, range] with a ChaCha8 stream seeded by the scenario's `seed`.
    Random {
        /// Half-width of the uniform distribution, positive.
        range: f64,
    },
}

/// What replaces `sgn(·)` in (39) or (79): [`Switching`] (`sign`, `saturation`, `tanh`).
pub type SwitchConfig = Switching<f64>;

fn default_switch() -> SwitchConfig {
    SwitchConfig::Sign
}

/// Gains of (93) and the options quadctl adds. See `quadctl_core::ofb::Xian2015Params`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Xian2015Config {
    /// `diag(K1)` of (39). Paper: [5, 5, 5].
    pub k1: [f64; 3],
    /// `k2` of (29), (39). Paper: 20.
    pub k2: f64,
    /// `k1z` of (79) (N). Paper: 3.
    pub k1z_n: f64,
    /// `k2z` of (70), (79). Paper: 15.
    pub k2z: f64,
    /// `diag(T)` of (38). Paper: [100, 100, 100, 50, 50, 50, 50, 50, 20, 50].
    pub nn_update_gain: [f64; 10],
    /// `ε1` of (38). Paper: 10.
    pub eps1: f64,
    /// `ε2` of (38)/R7 (1/s). Paper: 10.
    pub eps2: f64,
    /// `V̄` of (37) (R6).
    pub vbar: VbarConfig,
    /// `m̂` of the gravity feed-forward `m̂ g` added to (79) (kg); the controller uses the nominal
    /// g = 9.81 m/s². 0 = the paper (no feed-forward).
    #[serde(default)]
    pub mass_estimate_kg: f64,
    /// `S` of the similarity rule (`docs/vehicles.md`): the torque of (23) times
    /// `diag(J)/diag(J_paper)`, the paper's error dynamics on another vehicle. Default (and not
    /// written when) `[1, 1, 1]`.
    #[serde(default = "ones3", skip_serializing_if = "is_ones3")]
    pub torque_scale: [f64; 3],
    /// `r = m/m_paper` of the same rule: the feedback part of (79) times r (`m̂g` is physical).
    /// Default (and not written when) 1.
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub force_scale: f64,
    /// Initialisation of the attitude filter (29): `p-zero` (printed) or `rf-zero`.
    pub attitude_filter_init: FilterInitConfig,
    /// `false`: the NN term is removed (ablation).
    #[serde(default = "yes")]
    pub nn_enabled: bool,
    /// Switching element of (39). Default `sign`.
    #[serde(default = "default_switch")]
    pub attitude_switch: SwitchConfig,
    /// Switching element of (79). Default `sign`.
    #[serde(default = "default_switch")]
    pub altitude_switch: SwitchConfig,
    /// Smallest `|e0|` before the barrier of (29)/(39) is declared singular.
    #[serde(default = "quadctl_core::defaults::default_e0_min")]
    pub guard_e0_min: f64,
    /// Smallest `cos θ cos φ` accepted in (67).
    #[serde(default = "quadctl_core::defaults::default_tilt_min")]
    pub guard_tilt_min: f64,
}

fn yes() -> bool {
    true
}
fn one() -> f64 {
    1.0
}
fn is_one(v: &f64) -> bool {
    *v == 1.0
}
fn ones3() -> [f64; 3] {
    [1.0; 3]
}
fn is_ones3(v: &[f64; 3]) -> bool {
    *v == [1.0; 3]
}
