//! quadctl-sim's integration tests, one binary (each file a module: one link of the engine, not 22). The library has no unit tests (`[lib] test = false`):
//! they would compile the engine a second time.

mod altitude_offset;
mod baselines;
mod batch_engine;
mod campaign;
mod common;
mod config;
mod diagnose;
mod engine_units;
mod gain_conditions;
mod guards;
mod lowpass;
mod lyapunov_altitude;
mod metric_fields;
mod paper_claims;
mod position_loop;
mod realism;
mod recorder;
mod reference_qd;
mod runner_isa;
mod sampled_data;
mod step_halving;
mod trajectories;
mod trajectory_engine;
mod tune;
mod vehicles;
mod vehicles_fly;
