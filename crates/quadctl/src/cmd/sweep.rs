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
    over: &Overrides,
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
    let metrics = sweep_outputs::expand_arrays(&metrics);
    let (key, values) = sweep::parse_param(param)?;
    // On another vehicle: the base moved there (after --set, validated), each point's key set
    // on it; without, the scenario's text and --set, as written.
    let (text, set) = if over.vehicle.is_some() {
        (load_with(scenario, over)?.to_toml(), Vec::new())
    } else {
        (anchored_text(scenario, &over.set)?, over.set.clone())
    };
    let set = &set[..];
    // The points' nominal steps (a swept key may change the step or the horizon); a point that
    // does not load is reported by the sweep itself.
    let loaded: Vec<quadctl_sim::Scenario> = values
        .iter()
        .filter_map(|v| {
            let mut s = set.to_vec();
            s.push(format!("{key}={v}"));
            quadctl_sim::Scenario::from_toml_with(&text, &s).ok()
        })
        .collect();
    let planned: u64 = loaded
        .iter()
        .map(quadctl_sim::progress::nominal_steps)
        .sum();
    // The inputs: the scenario, the vehicle, and every point's trajectory file.
    let inputs: Vec<std::path::PathBuf> = loaded
        .iter()
        .flat_map(|sc| crate::common::scenario_inputs(scenario, over, sc))
        .chain(std::iter::once(Path::new(scenario).to_path_buf()))
        .collect();
    let od = crate::outdir::OutDir::begin(out, "sweep", &crate::outdir::paths(&inputs))?;
    let points = crate::ui::with_step_bar(planned, &format!("sweep of {key}"), || {
        sweep::sweep(&text, set, &key, &values)
    })
    .with_context(|| format!("sweep of `{key}` on `{scenario}`"))?;
    let of = sweep_outputs::Of {
        scenario,
        version: crate::common::VERSION,
        given: quadctl_report::output::Given {
            set: &over.set,
            vehicle: over.vehicle.as_deref(),
        },
    };
    let (md, _) = sweep_outputs::write_given(od.path(), &key, &points, &metrics, Some(of))?;
    od.commit()?;
    list_written(out);
    if crate::ui::ui().json {
        crate::ui::print_json_file(&out.join("sweep.json"))?;
    } else {
        print!("{md}");
    }
    crate::say!(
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

/// The scenario's text with a relative CSV trajectory path made absolute, read beside the
/// scenario file as `run` reads it (the sweep read it from the working directory, and flew a
/// file of the same name there); one a `--set` gives stays relative to the working directory.
fn anchored_text(scenario: &str, set: &[String]) -> Result<String> {
    let src = quadctl_sim::front::source(scenario, quadctl_sim::front::What::Scenario)?;
    let sets_path = set.iter().any(|a| {
        let k = quadctl_sim::keypath::Override::key_of(a);
        k == "reference" || k == "reference.path"
    });
    let Ok(mut table) = src.text.parse::<toml::Table>() else {
        // Not TOML: the sweep names the error.
        return Ok(src.text);
    };
    let relative = match table.get("reference").and_then(|r| r.get("path")) {
        Some(toml::Value::String(p)) if !sets_path && !Path::new(p).is_absolute() => p.clone(),
        _ => return Ok(src.text),
    };
    let abs = std::path::absolute(src.dir.join(&relative))
        .with_context(|| format!("cannot resolve `{relative}`"))?;
    if let Some(toml::Value::Table(r)) = table.get_mut("reference") {
        r.insert(
            "path".into(),
            toml::Value::String(abs.to_string_lossy().into_owned()),
        );
    }
    Ok(toml::to_string(&table)?)
}
