//! The one fixed-step RK4 loop of the joint closed loop (errata, "How to integrate"): the
//! runner of one run, the lock-step engine of up to 8 runs in SIMD lanes (every lane computes
//! what the runner computes for that run), and the observers that record a run.

pub mod batch;
pub(crate) mod lane_law;
pub mod record;
pub mod runner;
