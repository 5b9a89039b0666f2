//! The CLI's integration tests, one binary.

mod cli;
mod habits;
mod layout;
mod tune_cli;
