//! `quadctl compare`: several controllers on identical conditions, or the standard suite.

use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result};
use quadctl_report::compare_outputs;
use quadctl_sim::compare;

use crate::common::*;

/// The help of `compare --controllers`, from the law registry.
pub(crate) fn controllers_help() -> String {
    format!(
        "Controllers, comma separated (default: all of {})",
        compare::controllers().join(", ")
    )
}

/// Scenario suites of `quadctl compare`.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub(crate) enum Suite {
    Standard,
}

#[allow(clippy::too_many_arguments)]
pub(crate) fn compare_cmd(
    scenario: &str,
    controllers: Vec<String>,
    suite: Option<Suite>,
    out: &Path,
    set: &[String],
    figures: bool,
    timeseries: bool,
) -> Result<ExitCode> {
    let start = Instant::now();
    let controllers: Vec<String> = if controllers.is_empty() {
        compare::controllers()
    } else {
        controllers
    };
    let base = load(scenario, set)?;
    let scenarios = match suite {
        None => vec![("paper".to_string(), Vec::new())],
        Some(Suite::Standard) => compare::standard_suite(),
    };
    let entries = compare::run(&base, &scenarios, &controllers)
        .with_context(|| format!("compare on `{scenario}`"))?;
    let names: Vec<String> = scenarios.iter().map(|(n, _)| n.clone()).collect();
    let md = compare_outputs::write(
        out,
        scenario,
        &entries,
        &names,
        &controllers,
        compare_outputs::Options {
            figures,
            timeseries,
        },
        VERSION,
    )?;
    let stopped = entries.iter().filter(|e| !e.metrics().completed).count();
    print!(
        "{}",
        md.lines()
            .filter(|l| l.starts_with('|') || l.starts_with("## "))
            .collect::<Vec<_>>()
            .join("\n")
    );
    println!(
        "\n{} runs ({} stopped by a guard) in {:.3} s; outputs in {} (compare.md, compare.csv, compare.json, compare.html)",
        entries.len(),
        stopped,
        start.elapsed().as_secs_f64(),
        out.display()
    );
    let stopped: Vec<(String, String)> = entries
        .iter()
        .filter_map(|e| stopped_run(format!("{} / {}", e.scenario, e.controller), e.metrics()))
        .collect();
    Ok(guard_exit(&stopped))
}
