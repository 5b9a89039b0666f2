//! # quadctl-sim
//!
//! The world around the controller: the plant of (1) with the damping of (87), disturbances
//! (92), references (89)–(91), the fixed-step RK4 runner of the joint closed loop (errata, "How
//! to integrate"), observers that record or summarise a run, typed scenario configuration with
//! validation, the embedded presets, and the metrics of a run. No file I/O: the report crate and
//! the CLI write files.
#![warn(missing_docs)]

// The source tree shows the design: `model` (the world: plant, references, disturbances,
// sensors, actuators, the laws flown), `config` (scenarios as typed TOML, key paths, presets),
// `engine` (the one RK4 loop, scalar and lock-step, and its observers), `study` (metrics,
// sweeps, comparisons, campaigns, checks). The modules are re-exported flat, so every path is
// one level deep (`quadctl_sim::plant`, `quadctl_sim::campaign`, ...).
pub mod config;
mod engine;
pub mod error;
mod model;
mod study;

pub use config::{keypath, presets, scenario, transfer};
pub(crate) use engine::lane_law;
pub use engine::{batch, progress, record, runner};
pub use model::{actuators, disturbance, law, plant, reference, sensors, trajectory, vehicle};
pub use study::{analysis, campaign, check, compare, metric_fields, sweep, tune};

pub use config::Scenario;
pub use error::{ConfigError, SimError, SimErrorKind};
pub use keypath::{KeyPath, Override};
pub use record::TimeSeries;
pub use runner::{RunOutcome, Simulation};
