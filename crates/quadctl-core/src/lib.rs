//! # quadctl-core
//!
//! `#![no_std]`, allocation-free building blocks for quadrotor attitude and altitude control,
//! following the conventions of Xian, Diao, Zhao & Zhang, *Nonlinear robust output feedback
//! tracking control of a quadrotor UAV using quaternion representation* (Nonlinear Dyn., 2015):
//!
//! * [`quat`]: scalar-first unit quaternions, `S(·)` of (2), `R(q)` of (3) (inertial → body),
//!   `B(q)` of (5), kinematics (4), the error quaternion (8), `R̃` of (10), `ω̃` of (12), Euler
//!   angles of (68).
//! * [`controller`]: the [`Controller`] trait every control law implements
//!   (a continuous-time system with held discontinuities), and [`Sampled`],
//!   its discrete-time wrapper with a fixed cost per call.
//! * [`ofb`]: the paper's output-feedback controller (filters (29)/(70), NN (36)–(38), laws
//!   (39)/(79), torque map (23), thrust (67)).
//! * [`mixer`]: the rotor allocation (94) with erratum R11.
//! * [`defaults`]: the params' documented defaults; with the `serde` feature the params types
//!   read and write the scenario TOML's `[controller]` tables (they are the config types).
//!
//! * [`registry`]: every law, declared once ([`for_each_law!`]).
//! * [`batch`]: lock-step runs, one per SIMD lane ([`batch::tick_lanes`], [`batch::OfbBatch`]).
//!
//! Every type is fixed-size and `Copy`; nothing allocates, prints or does I/O. Each law, and the
//! quaternion ops it uses, is written once over the lane scalar [`Lane`] ([`LaneLaw`]): `f32`
//! and `f64` ([`Real`]) for one run, simba's `AutoF64x4`/`AutoF32x8` ([`scalar::F64x4`],
//! [`scalar::F32x8`]) for four or eight runs in lock step, each lane bit-identical to the scalar
//! run of the same precision.
#![no_std]
#![warn(missing_docs)]
#![forbid(unsafe_code)]

pub mod baseline;
pub mod batch;
pub mod controller;
pub mod defaults;
pub mod elementary;
mod elementary_tables;
pub mod error;
pub mod fields;
pub mod full_state;
pub mod lane_values;
pub mod measurement;
pub mod mixer;
pub mod ode;
pub mod ofb;
pub mod position;
pub mod quat;
pub mod registry;
pub mod scalar;
pub mod switching;

pub use controller::{
    Command, Controller, Eval, HeldTick, LaneLaw, LaneStage, LaneState, PerLane, RunnerGuards,
    Sampled, Tick,
};
pub use error::{AttitudeSingularity, ControlError, ParamError, Term};
pub use mixer::{Allocation, QuadMixer, RotorLayout, RotorLimits, SaturationPolicy};
pub use ode::OdeState;
pub use quat::Quat;
pub use scalar::{Lane, Real};
pub use switching::Switching;

/// Re-exported so that users name the same `nalgebra` types as the crate.
pub use nalgebra;
