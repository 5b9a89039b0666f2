//! A process-wide count of the plant steps integrated, for progress bars: every run adds its
//! steps as it goes (every [`CHUNK`] steps) and, when it ends, the rest of its nominal
//! `round(t_final_s / step_s)` steps (a run stopped early by a guard counts in full). A caller
//! that knows the nominal steps of the runs it started reads [`steps`] before and during them.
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

use std::sync::atomic::{AtomicU64, Ordering};

/// Steps between two additions of a run (a relaxed atomic add per 4096 lane-steps: nothing
/// against the ~100 ns a lane-step takes).
pub const CHUNK: u64 = 4096;

static STEPS: AtomicU64 = AtomicU64::new(0);

/// Lane-steps counted so far by every run of this process.
pub fn steps() -> u64 {
    STEPS.load(Ordering::Relaxed)
}

/// Counts `n` steps.
pub(crate) fn add(n: u64) {
    STEPS.fetch_add(n, Ordering::Relaxed);
}

/// The nominal steps of a scenario's run (what [`steps`] grows by when it has run).
pub fn nominal_steps(sc: &crate::Scenario) -> u64 {
    (sc.sim.t_final_s / sc.sim.step_s).round() as u64
}
