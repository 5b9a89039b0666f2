//! The front end that the CLI and the Python module both adapt: where a scenario, a vehicle or a
//! campaign comes from (a preset name or a file), loading a scenario with its overrides,
//! validating it, moving it onto a vehicle and validating it again, and refusing a run whose
//! record would not fit in memory before it starts. Each failure has one message, written here.
//!
//! ```
//! use quadctl_sim::front::{self, What};
//! use quadctl_sim::transfer::VehicleScaling;
//! let src = front::source("xian2015", What::Scenario).unwrap();
//! let v = front::vehicle("crazyflie2").unwrap();
//! let sc = front::load_scenario(&src, &["sim.t_final_s=1".into()], Some(&v), VehicleScaling::Similar)
//!     .unwrap();
//! assert_eq!(sc.sim.t_final_s, 1.0);
//! let e = front::source("xian2051", What::Scenario).unwrap_err().to_string();
//! assert!(e.contains("neither a scenario preset") && e.contains("did you mean `xian2015`?"), "{e}");
//! ```

use std::path::{Path, PathBuf};

use crate::config::Scenario;
use crate::record::size;
use crate::transfer::VehicleScaling;
use crate::vehicle::VehicleConfig;
use crate::{ConfigError, Simulation};
use quadctl_engine::text::read_bounded;

/// What a source holds (its presets, and its name in messages).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum What {
    /// A scenario (`presets::PRESETS`).
    Scenario,
    /// A vehicle (`vehicle::VEHICLES`).
    Vehicle,
    /// A campaign (`presets::CAMPAIGNS`).
    Campaign,
}

impl What {
    /// Its name in messages.
    pub fn name(self) -> &'static str {
        match self {
            What::Scenario => "scenario",
            What::Vehicle => "vehicle",
            What::Campaign => "campaign",
        }
    }

    /// Its built-in presets: `(name, description)`.
    pub fn presets(self) -> &'static [(&'static str, &'static str)] {
        match self {
            What::Scenario => crate::presets::PRESETS,
            What::Vehicle => crate::vehicle::VEHICLES,
            What::Campaign => crate::presets::CAMPAIGNS,
        }
    }

    fn preset_text(self, name: &str) -> Option<&'static str> {
        match self {
            What::Scenario => crate::presets::text(name),
            What::Vehicle => crate::vehicle::vehicle_text(name),
            What::Campaign => crate::presets::campaign_text(name),
        }
    }
}

/// A source's TOML text, the directory its relative paths are read from (a file's; else the
/// working directory, empty), and its name in messages.
#[derive(Clone, Debug)]
pub struct Source {
    /// The TOML text.
    pub text: String,
    /// The directory relative paths inside it are read from.
    pub dir: PathBuf,
    /// How messages name it: the preset name or the path as given.
    pub label: String,
}

/// Why the front end refused.
#[derive(Debug, thiserror::Error)]
pub enum FrontError {
    /// A file that cannot be read.
    #[error("cannot read {} file `{path}`: {source}", .what.name())]
    Read {
        /// What it was to hold.
        what: What,
        /// The path as given.
        path: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// Neither a preset nor a file.
    #[error("`{spec}` is neither a {w} preset ({names}) nor a {w} file{hint}", w = .what.name())]
    Unknown {
        /// What it was to name.
        what: What,
        /// The name as given.
        spec: String,
        /// The presets, comma-separated.
        names: String,
        /// `; did you mean `x`?`, or nothing.
        hint: String,
    },
    /// A name that is a preset and also a file in the working directory.
    #[error("`{spec}` is a {w} preset and also a file here: give `./{spec}` for the file, or rename it (the preset is not chosen silently)", w = .what.name())]
    Ambiguous {
        /// What it was to name.
        what: What,
        /// The name as given.
        spec: String,
    },
    /// The source's text does not parse into a valid config.
    #[error("in {} `{label}`: {source}", .what.name())]
    In {
        /// What it holds.
        what: What,
        /// The source's label.
        label: String,
        /// What is wrong, naming the key.
        source: ConfigError,
    },
    /// The scenario cannot be moved onto the vehicle.
    #[error("moving `{scenario}` onto vehicle `{vehicle}`: {source}")]
    Moving {
        /// The scenario's name.
        scenario: String,
        /// The vehicle's name.
        vehicle: String,
        /// Why.
        source: ConfigError,
    },
    /// A scenario that fails validation.
    #[error(transparent)]
    Invalid(#[from] ConfigError),
    /// A run whose time series the system refuses to allocate (within the limit).
    #[error(
        "the time series of `{name}` needs ≈ {} of memory, which the system refuses (a ulimit, or too little memory); shorten sim.t_final_s or lower sim.record_rate_hz",
        size(*.need)
    )]
    RecordRefused {
        /// The scenario's name.
        name: String,
        /// Bytes it needs.
        need: u64,
    },
    /// A run whose time series would need more memory than the limit.
    #[error(
        "the time series of `{name}` would need ≈ {} of memory ({rows} rows × {cols} columns × 8 bytes: sim.t_final_s = {t_final_s} s recorded at {rate_hz} Hz), over the limit of {}; {}",
        size(*.need), size(*.limit), crate::record::REMEDY
    )]
    RecordMemory {
        /// The scenario's name.
        name: String,
        /// Rows of the record.
        rows: u64,
        /// Columns of the record.
        cols: u64,
        /// Bytes it needs.
        need: u64,
        /// The limit (bytes).
        limit: u64,
        /// `sim.t_final_s`.
        t_final_s: f64,
        /// `sim.record_rate_hz`.
        rate_hz: f64,
    },
}

/// `; did you mean `x`?` for the nearest of `names` to `given`, or nothing.
pub fn did_you_mean<'a>(given: &str, names: impl IntoIterator<Item = &'a str>) -> String {
    crate::config::diagnose::suggest(given, names)
        .map(|s| format!("; did you mean `{s}`?"))
        .unwrap_or_default()
}

/// Most bytes a scenario, campaign or vehicle file may have, checked before it is read (a
/// device such as `/dev/zero` is read no further): the largest scenario quadctl flies, a
/// 10,000-segment min-snap, is about 0.6 MB.
pub const MAX_CONFIG_BYTES: u64 = 4_000_000;

/// The source `spec` names: a preset of `what`, else a file (a path ending in `.toml` or one
/// that exists).
pub fn source(spec: &str, what: What) -> Result<Source, FrontError> {
    if let Some(t) = what.preset_text(spec) {
        if Path::new(spec).is_file() {
            return Err(FrontError::Ambiguous {
                what,
                spec: spec.to_string(),
            });
        }
        return Ok(Source {
            text: t.to_string(),
            dir: PathBuf::new(),
            label: spec.to_string(),
        });
    }
    let p = Path::new(spec);
    if spec.ends_with(".toml") || p.exists() {
        let text = read_bounded(p, MAX_CONFIG_BYTES).map_err(|source| FrontError::Read {
            what,
            path: spec.to_string(),
            source,
        })?;
        return Ok(Source {
            text,
            dir: p.parent().map(Path::to_path_buf).unwrap_or_default(),
            label: spec.to_string(),
        });
    }
    let names: Vec<&str> = what.presets().iter().map(|(n, _)| *n).collect();
    Err(FrontError::Unknown {
        what,
        spec: spec.to_string(),
        names: names.join(", "),
        hint: did_you_mean(spec, names.iter().copied()),
    })
}

/// The vehicle of `src` (a [`What::Vehicle`] source).
pub fn vehicle_from(src: &Source) -> Result<VehicleConfig, FrontError> {
    VehicleConfig::from_toml(&src.text).map_err(|source| FrontError::In {
        what: What::Vehicle,
        label: src.label.clone(),
        source,
    })
}

/// The vehicle `spec` names: a built-in vehicle or a vehicle file.
pub fn vehicle(spec: &str) -> Result<VehicleConfig, FrontError> {
    vehicle_from(&source(spec, What::Vehicle)?)
}

/// The scenario of `src` with the overrides `set` (`KEY=VALUE`, as `--set`), validated, then moved
/// onto `vehicle` (if any) by `scaling` and validated again.
pub fn load_scenario(
    src: &Source,
    set: &[String],
    vehicle: Option<&VehicleConfig>,
    scaling: VehicleScaling,
) -> Result<Scenario, FrontError> {
    let mut sc = Scenario::from_toml_with(&src.text, set).map_err(|source| {
        // A new `kind` keeps the table's other keys, the old law's gains: say so.
        let kind_set = set
            .iter()
            .any(|a| crate::keypath::Override::key_of(a) == "controller.kind");
        let source = match source {
            ConfigError::Parse(m) if kind_set && m.contains("at `controller.") => ConfigError::Parse(format!(
                "{m}; `--set controller.kind` keeps the other [controller] keys, the gains of the scenario's law: fly another law with `quadctl compare --controllers KIND`, or write its gains (`quadctl show controller:KIND`)"
            )),
            e => e,
        };
        FrontError::In {
            what: What::Scenario,
            label: src.label.clone(),
            source,
        }
    })?;
    anchor_csv(&mut sc, &src.dir, set);
    // A --set the vehicle replaces is refused as such first: validated against the scenario's
    // own vehicle it would be blamed for the wrong reason (a thrust limit for its 2 kg).
    if let Some(v) = vehicle {
        check_set_survives(set, v)?;
    }
    sc.validate()?;
    match vehicle {
        None => Ok(sc),
        Some(v) => on_vehicle(sc, v, scaling),
    }
}

/// A CSV trajectory's relative path made absolute: one written in the scenario file is read from
/// the file's directory `dir` (as a campaign's base is), one given by a `--set` of `reference`
/// from the working directory; so resolved.toml flies the same file from anywhere.
pub(crate) fn anchor_csv(sc: &mut Scenario, dir: &Path, set: &[String]) {
    let Some(crate::trajectory::TrajectoryRef::Csv { path, .. }) = sc.reference.trajectory.as_mut()
    else {
        return;
    };
    if Path::new(path.as_str()).is_absolute() {
        return;
    }
    let from_set = sets_csv_path(set);
    let p = if from_set {
        PathBuf::from(path.as_str())
    } else {
        dir.join(path.as_str())
    };
    if let Ok(abs) = std::path::absolute(&p) {
        *path = abs.to_string_lossy().into_owned();
    }
}

/// Whether the assignments `set` give a CSV trajectory's path (`reference = {…}` or
/// `reference.path`): such a path is read from the working directory, not beside the file.
pub(crate) fn sets_csv_path(set: &[String]) -> bool {
    set.iter().any(|a| {
        let key = crate::keypath::Override::key_of(a);
        key == "reference" || key == "reference.path"
    })
}

/// Refuses a `--set` of a key the vehicle then replaces (`plant.mass_kg` beside `--vehicle`):
/// it would change nothing.
pub(crate) fn check_set_survives(set: &[String], v: &VehicleConfig) -> Result<(), ConfigError> {
    for a in set {
        let key = crate::keypath::Override::key_of(a);
        let replaced = v.table_defaults().into_iter().find(|(t, k, val)| {
            val.is_some()
                && key
                    .strip_prefix(*t)
                    .and_then(|r| r.strip_prefix('.'))
                    .is_some_and(|r| r == *k || r.starts_with(&format!("{k}[")))
        });
        if let Some((t, k, _)) = replaced {
            return Err(ConfigError::Flag {
                flag: "--set",
                value: crate::text::quoted_at(a, 300),
                reason: format!(
                    "`{t}.{k}` is replaced by the vehicle `{}` (--vehicle applies after --set), so it would change nothing; give it in a vehicle file, or leave out --vehicle",
                    v.name
                ),
            });
        }
    }
    Ok(())
}

/// The campaign of `src` (a [`What::Campaign`] source) with `runs` (as `--runs`) over its own
/// count, validated, and its base scenario's text (a base file read from the campaign's
/// directory).
pub fn load_campaign(
    src: &Source,
    runs: Option<u64>,
) -> Result<(crate::campaign::CampaignConfig, String), FrontError> {
    let mut cfg =
        crate::campaign::CampaignConfig::from_toml(&src.text).map_err(|source| FrontError::In {
            what: What::Campaign,
            label: src.label.clone(),
            source,
        })?;
    if let Some(r) = runs {
        if r == 0 {
            return Err(ConfigError::Flag {
                flag: "--runs",
                value: "0".into(),
                reason: "must be at least 1".into(),
            }
            .into());
        }
        cfg.runs = r;
        cfg.validate()?;
    }
    let base = cfg.base_text_near(&src.dir)?;
    Ok((cfg, base))
}

/// `sc` moved onto `v` by `scaling`, validated.
pub fn on_vehicle(
    sc: Scenario,
    v: &VehicleConfig,
    scaling: VehicleScaling,
) -> Result<Scenario, FrontError> {
    let moving = |source| FrontError::Moving {
        scenario: sc.name.clone(),
        vehicle: v.name.clone(),
        source,
    };
    let moved = sc.on_vehicle(v, scaling).map_err(moving)?;
    // A value the vehicle brought (an inertia of 1e308) fails here, under its plant key: the
    // message says it came with the vehicle.
    moved.validate().map_err(moving)?;
    Ok(moved)
}

/// Refuses, before it starts, a run whose time series (held in memory, then written) would need
/// more than [`crate::record::record_limit_bytes`] (estimate: [`crate::record::record_need`];
/// `sim` is `sc.build()`).
pub fn check_record_memory(sc: &Scenario, sim: &Simulation) -> Result<(), FrontError> {
    let (rows, cols, need) = crate::record::record_need(sc, sim);
    let limit = crate::record::record_limit()?;
    if need > limit {
        return Err(FrontError::RecordMemory {
            name: sc.name.clone(),
            rows,
            cols,
            need,
            limit,
            t_final_s: sc.sim.t_final_s,
            rate_hz: sc.sim.record_rate_hz,
        });
    }
    // Within the limit, the memory may still be refused (a ulimit, a small machine): asked for
    // once here, where it is an error, not an abort of the allocation later.
    if usize::try_from(need)
        .ok()
        .is_none_or(|n| Vec::<u8>::new().try_reserve_exact(n).is_err())
    {
        return Err(FrontError::RecordRefused {
            name: sc.name.clone(),
            need,
        });
    }
    Ok(())
}
