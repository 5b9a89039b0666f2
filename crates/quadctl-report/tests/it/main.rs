//! quadctl-report's integration tests, one binary.

mod campaign_files;
mod claims;
