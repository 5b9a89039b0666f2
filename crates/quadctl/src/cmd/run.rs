//! `quadctl run`: one scenario and its outputs.

use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Result;

use crate::common::{Overrides, execute_as, finish_run, load_with};
use crate::outdir::{OutDir, paths};

/// `quadctl run SCENARIO --out DIR [--set K=V]... [--no-figures] [--format csv|parquet]`.
pub(crate) fn run_cmd(
    scenario: &str,
    out: &Path,
    over: &Overrides,
    figures: bool,
    format: quadctl_report::output::SeriesFormat,
) -> Result<ExitCode> {
    let start = Instant::now();
    let sc = load_with(scenario, over)?;
    let inputs = crate::common::scenario_inputs(scenario, over, &sc);
    let od = OutDir::begin(out, "run", &paths(&inputs))?;
    let steps = quadctl_sim::progress::nominal_steps(&sc);
    let r = crate::ui::with_step_bar(steps, &sc.name, || {
        execute_as(&sc, od.path(), figures, format)
    })?;
    od.commit()?;
    finish_run(&sc.name, &r.metrics, start, out)
}
