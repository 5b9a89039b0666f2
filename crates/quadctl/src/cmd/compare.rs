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
    /// The paper's scenario and four variations of it.
    Standard,
    /// Every trajectory preset (hover-gust, step, circle, figure8, figure8-fast, waypoints).
    Trajectories,
}

#[allow(clippy::too_many_arguments)]
pub(crate) fn compare_cmd(
    scenario: &str,
    controllers: Vec<String>,
    suite: Option<Suite>,
    out: &Path,
    over: &Overrides,
    figures: bool,
    timeseries: bool,
) -> Result<ExitCode> {
    let start = Instant::now();
    // The plant the contenders' default gains are placed on: the base's before the standard
    // suite's edits (its mass and inertia cases are then a mismatch for every law).
    let mut nominal = None;
    let (cases, title) = match suite {
        Some(Suite::Trajectories) => (
            compare::trajectory_suite(&over.set)?
                .into_iter()
                .map(|(n, sc)| Ok((n, over.on_vehicle(sc)?)))
                .collect::<Result<Vec<_>>>()?,
            "trajectories",
        ),
        _ => {
            let base = load_with(scenario, over)?;
            nominal = Some(base.plant.clone());
            let edits = match suite {
                Some(Suite::Standard) => compare::standard_suite(),
                _ => vec![("paper".to_string(), Vec::new())],
            };
            let cases = edits
                .into_iter()
                .map(|(name, edits)| {
                    let mut case = base.clone();
                    for e in &edits {
                        e.apply(&mut case);
                    }
                    (name, case)
                })
                .collect();
            (cases, scenario)
        }
    };
    let controllers: Vec<String> = if controllers.is_empty() {
        compare::default_controllers(&cases[0].1)
    } else {
        controllers
    };
    if let Some(i) = controllers.iter().position(|c| c.trim().is_empty()) {
        anyhow::bail!(
            "--controllers: name {} is empty (a stray comma?): list controller names separated by commas (`quadctl presets` lists them)",
            i + 1
        );
    }
    // One name is one folder and one row: twice would write the same folder twice.
    if let Some((i, c)) = controllers
        .iter()
        .enumerate()
        .find(|(i, c)| controllers[..*i].contains(c))
    {
        anyhow::bail!(
            "--controllers: `{c}` is listed twice (at {} and {}): each controller is one run",
            controllers.iter().position(|x| x == c).unwrap_or(0) + 1,
            i + 1
        );
    }
    for (_, sc) in &cases {
        compare::check_set_reaches(sc, &over.set, &controllers)?;
    }
    let planned: u64 = cases
        .iter()
        .map(|(_, sc)| quadctl_sim::progress::nominal_steps(sc))
        .sum::<u64>()
        * controllers.len() as u64;
    let inputs: Vec<std::path::PathBuf> = cases
        .iter()
        .flat_map(|(_, sc)| crate::common::scenario_inputs(scenario, over, sc))
        .collect();
    let od = crate::outdir::OutDir::begin(out, "compare", &crate::outdir::paths(&inputs))?;
    let entries = crate::ui::with_step_bar(
        planned,
        &format!("{} runs", cases.len() * controllers.len()),
        || compare::run_cases_nominal(&cases, nominal.as_ref(), &controllers),
    )
    .with_context(|| format!("compare on `{title}`"))?;
    let names: Vec<String> = cases.iter().map(|(n, _)| n.clone()).collect();
    let md = compare_outputs::write_given(
        od.path(),
        title,
        (&entries, &names, &controllers),
        compare_outputs::Options {
            figures,
            timeseries,
        },
        VERSION,
        quadctl_report::output::Given {
            set: &over.set,
            vehicle: over.vehicle.as_deref(),
        },
    )?;
    od.commit()?;
    list_written(out);
    let stopped = entries.iter().filter(|e| !e.metrics().completed).count();
    if crate::ui::ui().json {
        crate::ui::print_json_file(&out.join("compare.json"))?;
    } else {
        print!(
            "{}",
            md.lines()
                .filter(|l| l.starts_with('|') || l.starts_with("## "))
                .collect::<Vec<_>>()
                .join("\n")
        );
    }
    crate::say!(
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
