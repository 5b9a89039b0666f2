//! The CLI's integration tests, one binary.

mod cli;
mod habits;
mod tune_cli;
