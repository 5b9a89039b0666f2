//! # quadctl-sim
//!
//! The world around the controller: the plant of (1) with the damping of (87), disturbances
//! (92), references (89)–(91), the fixed-step RK4 runner of the joint closed loop (errata, "How
//! to integrate"), observers that record or summarise a run, typed scenario configuration with
//! validation, the embedded presets, and the metrics of a run. No file I/O: the report crate and
//! the CLI write files.
#![warn(missing_docs)]

// The source tree shows the design: the world and the engine are `quadctl-engine`'s (`plant`,
// references, disturbances, sensors, actuators, the laws flown; the one RK4 loop, scalar and
// lock-step, and its observers), re-exported here at the same paths; here are `config`
// (scenarios as typed TOML, key paths, presets, vehicles) and `study` (metrics, sweeps,
// comparisons, campaigns, checks). The modules are re-exported flat, so every path is one level
// deep (`quadctl_sim::plant`, `quadctl_sim::campaign`, ...).
pub mod config;
pub mod front;
mod study;
pub mod vehicle;

pub use config::{keypath, presets, scenario, transfer};
pub use quadctl_engine::{
    actuators, batch, disturbance, error, law, plant, reference, runner, sensors, text, trajectory,
};
pub use study::{analysis, campaign, check, compare, metric_fields, sweep, tune};

pub use config::Scenario;
pub use error::{ConfigError, SimError, SimErrorKind};
pub use keypath::{KeyPath, Override};
pub use record::TimeSeries;
pub use runner::{RunOutcome, Simulation};

pub mod progress {
    //! The engine's count of plant steps ([`quadctl_engine::progress`]) and the nominal steps of a
    //! scenario's run, for progress bars.
    //!
    //! ```
    //! use quadctl_sim::{presets, progress, runner::NoObserver};
    //! // A doctest is a process of its own: nothing else counts meanwhile.
    //! let sc = presets::load("xian2015", &["sim.t_final_s=0.5".into()]).unwrap();
    //! let before = progress::steps();
    //! sc.build().unwrap().run(&mut NoObserver);
    //! assert_eq!(progress::steps() - before, progress::nominal_steps(&sc)); // 5000, not a multiple of 4096
    //! // A run a guard stops early still counts its nominal steps in full.
    //! let set = ["plant.inertia_kg_m2=[0.02,0.02,0.04]".to_string()];
    //! let stopped = presets::load("xian2015-literal", &set).unwrap();
    //! let before = progress::steps();
    //! let out = stopped.build().unwrap().run(&mut NoObserver);
    //! assert!(out.error.is_some());
    //! assert_eq!(progress::steps() - before, progress::nominal_steps(&stopped));
    //! ```

    pub use quadctl_engine::progress::*;

    /// The nominal steps of a scenario's run (what [`steps`] grows by when it has run).
    pub fn nominal_steps(sc: &crate::Scenario) -> u64 {
        (sc.sim.t_final_s / sc.sim.step_s).round() as u64
    }
}

/// The engine's recorders ([`quadctl_engine::record`]) and what a scenario's record needs.
pub mod record {
    pub use quadctl_engine::record::*;

    /// What the recorded series of `sim` (built from `sc`) will hold in memory: `(rows, columns,
    /// bytes)`, the bytes rows × columns × 8 — the recorded columns, the interval means of the
    /// controls and their low-passed columns.
    pub fn record_need(sc: &crate::Scenario, sim: &crate::Simulation) -> (u64, u64, u64) {
        let rows = sim.step_count() / sc.record_every().max(1) + 2;
        let cols = (COLUMNS.len() + 2 * MEANED) as u64;
        (rows, cols, rows.saturating_mul(cols).saturating_mul(8))
    }

    /// Refuses runs whose time series, `held` of them in memory at once (all of a `compare`,
    /// one per thread of a `sweep`), would need more than [`record_limit`] together. The error
    /// names `sim.t_final_s` (the usual cause) and the largest run.
    pub fn check_held<'a>(
        runs: impl IntoIterator<Item = (&'a crate::Scenario, &'a crate::Simulation)>,
        held: usize,
    ) -> Result<(), crate::ConfigError> {
        let limit = record_limit()?;
        let (mut n, mut largest, mut name, mut t_final) = (0usize, 0u64, String::new(), 0.0);
        for (sc, sim) in runs {
            let need = record_need(sc, sim).2;
            n += 1;
            if need > largest {
                (largest, name, t_final) = (need, sc.name.clone(), sc.sim.t_final_s);
            }
        }
        let together = largest.saturating_mul(held.min(n).max(1) as u64);
        if together > limit {
            return Err(crate::ConfigError::invalid(
                "sim.t_final_s",
                t_final,
                format!(
                    "the time series of {} runs held at once (the largest, `{name}`, ≈ {}) would need ≈ {} of memory, over the limit of {}; {REMEDY}",
                    held.min(n).max(1),
                    size(largest),
                    size(together),
                    size(limit)
                ),
            ));
        }
        Ok(())
    }

    /// What a refused record tells the user to do.
    pub(crate) const REMEDY: &str = "shorten sim.t_final_s, lower sim.record_rate_hz, or raise the limit with QUADCTL_MAX_RECORD_MB";

    /// Bytes as decimal GB, or MB below 1 GB (a small limit is not "0.0 GB").
    pub(crate) fn size(bytes: u64) -> String {
        match bytes as f64 {
            b if b >= 1e9 => format!("{:.1} GB", b / 1e9),
            b => format!("{:.1} MB", b / 1e6),
        }
    }
}
