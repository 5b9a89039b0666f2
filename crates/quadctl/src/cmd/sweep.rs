//! `quadctl sweep`: one scenario at several values of a key.

use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result};
use quadctl_report::sweep_outputs;
use quadctl_sim::sweep;

use crate::common::*;

pub(crate) fn sweep_cmd(
    scenario: &str,
    param: &str,
    out: &Path,
    set: &[String],
    metrics: Vec<String>,
) -> Result<ExitCode> {
    let start = Instant::now();
    let metrics: Vec<String> = if metrics.is_empty() {
        sweep_outputs::DEFAULT_METRICS
            .iter()
            .map(|s| s.to_string())
            .collect()
    } else {
        metrics
    };
    sweep_outputs::check_metrics(&metrics).map_err(anyhow::Error::msg)?;
    let (key, values) = sweep::parse_param(param)?;
    let text = scenario_text(scenario)?;
    let points = sweep::sweep(&text, set, &key, &values)
        .with_context(|| format!("sweep of `{key}` on `{scenario}`"))?;
    std::fs::create_dir_all(out)
        .with_context(|| format!("cannot create output directory `{}`", out.display()))?;
    let (md, _) = sweep_outputs::write(out, &key, &points, &metrics)?;
    print!("{md}");
    println!(
        "{} points in {:.3} s; outputs in {}",
        points.len(),
        start.elapsed().as_secs_f64(),
        out.display()
    );
    let stopped: Vec<(String, String)> = points
        .iter()
        .filter_map(|p| stopped_run(format!("{key}={}", p.value), &p.metrics))
        .collect();
    Ok(guard_exit(&stopped))
}
