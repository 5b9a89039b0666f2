//! The CLI's integration tests, one binary.

mod cli;
mod tune_cli;
