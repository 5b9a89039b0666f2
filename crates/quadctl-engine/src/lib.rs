//! # quadctl-engine
//!
//! The closed loop of quadctl: the plant of (1) with the damping of (87), the references
//! (89)–(91) and position trajectories, the disturbances (92), sensors and actuators, the laws
//! flown (over `quadctl-core`'s kernels), and the one fixed-step RK4 loop of the joint closed
//! loop (errata, "How to integrate") — a run alone and up to 8 runs in SIMD lanes, one code path
//! — with the observers that record a run.
//!
//! Its own crate so that editing configuration or a study does not compile the engine's loops
//! again (they are most of the build). `quadctl-sim` re-exports every module at the same path
//! (`quadctl_sim::plant`, `quadctl_sim::batch`, ...); use it unless you want the engine alone.
#![warn(missing_docs)]

// `model`: the world (plant, references, disturbances, sensors, actuators, the laws flown);
// `engine`: the one RK4 loop, scalar and lock-step, and its observers. The modules are
// re-exported flat, so every path is one level deep.
mod engine;
pub mod error;
mod model;
pub mod text;

pub(crate) use engine::lane_law;
pub use engine::{batch, progress, record, runner};
pub use model::{actuators, disturbance, law, plant, reference, sensors, trajectory};

pub use error::{ConfigError, SimError, SimErrorKind};
pub use record::TimeSeries;
pub use runner::{RunOutcome, Simulation};
