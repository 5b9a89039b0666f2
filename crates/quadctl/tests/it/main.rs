//! The CLI's integration tests, one binary.

mod bounds;
mod cli;
mod fuzz;
mod habits;
mod honest;
mod layout;
mod recorded;
mod tune_cli;
mod wording;
mod writers;
