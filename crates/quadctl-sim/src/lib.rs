//! # quadctl-sim
//!
//! The world around the controller: the plant of (1) with the damping of (87), disturbances
//! (92), references (89)–(91), the fixed-step RK4 runner of the joint closed loop (errata, "How
//! to integrate"), observers that record or summarise a run, typed scenario configuration with
//! validation, the embedded presets, and the metrics of a run. No file I/O: the report crate and
//! the CLI write files.

pub mod actuators;
pub mod analysis;
pub mod batch;
pub mod campaign;
pub mod check;
pub mod compare;
pub mod config;
pub mod disturbance;
pub mod error;
pub mod keypath;
mod lane_law;
pub mod law;
pub mod metric_fields;
pub mod plant;
pub mod presets;
pub mod record;
pub mod reference;
pub mod runner;
pub mod scenario;
pub mod sensors;
pub mod sweep;

pub use config::Scenario;
pub use error::{ConfigError, SimError, SimErrorKind};
pub use keypath::{KeyPath, Override};
pub use record::TimeSeries;
pub use runner::{RunOutcome, Simulation};
