//! The one fixed-step RK4 loop of the joint closed loop (errata, "How to integrate"): the
//! lock-step engine of up to 8 runs in SIMD lanes (`batch`; a run alone, `Simulation::run`, is
//! its width 1, so every lane computes what its run computes alone), what a run is and shows its
//! observers (`runner`), and the observers that record a run (`record`). What is compiled
//! for which lane type and instruction set: [`batch::EngineLane`].

pub mod batch;
pub(crate) mod lane_law;
pub mod progress;
pub mod record;
pub mod runner;
