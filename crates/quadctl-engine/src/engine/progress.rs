//! A process-wide count of the plant steps integrated, for progress bars: every run adds its
//! steps as it goes (every [`CHUNK`] steps) and, when it ends, the rest of its nominal
//! `round(t_final_s / step_s)` steps (a run stopped early by a guard counts in full). A caller
//! that knows the nominal steps of the runs it started reads [`steps`] before and during them.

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
