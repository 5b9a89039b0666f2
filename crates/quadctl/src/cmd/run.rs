//! `quadctl run`: one scenario and its outputs.

use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Result;

use crate::common::{Overrides, execute, finish_run, load_with};

/// `quadctl run SCENARIO --out DIR [--set K=V]... [--no-figures]`.
pub(crate) fn run_cmd(
    scenario: &str,
    out: &Path,
    over: &Overrides,
    figures: bool,
) -> Result<ExitCode> {
    let start = Instant::now();
    let sc = load_with(scenario, over)?;
    let r = execute(&sc, out, figures, "")?;
    finish_run(&sc.name, &r.metrics, start, out)
}
