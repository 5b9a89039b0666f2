//! `quadctl reproduce`: the paper's Section 5 in three variants, the realism study and the
//! claims report.

use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result};
use quadctl_report::report::{self, PresetResult};
use quadctl_report::sweep_outputs;
use quadctl_sim::presets;
use quadctl_sim::sweep;

use crate::common::*;

/// The realism study: the realistic preset, a controller-rate sweep and a
/// switching-element sweep of it, with a reading.
pub(crate) fn realism_study(
    out: &Path,
    set: &[String],
    with_figures: bool,
) -> Result<(report::Realism, Vec<(String, String)>)> {
    use rayon::prelude::*;
    let name = presets::REALISTIC;
    let sc = load(name, set)?;
    let text = scenario_text(name)?;
    let metrics: Vec<String> = sweep_outputs::DEFAULT_METRICS
        .iter()
        .map(|s| s.to_string())
        .collect();
    let switching = "{kind=\"sign\"},{kind=\"tanh\",phi=0.001},{kind=\"tanh\",phi=0.01},{kind=\"tanh\",phi=0.03}";
    let noise_free = [
        "sensors.attitude_noise_deg=0".to_string(),
        "sensors.altitude_noise_m=0".to_string(),
    ];
    // (directory, title, swept key, values, extra overrides)
    let specs: [(&str, &str, &str, &str, &[String]); 3] = [
        (
            "sweep-rate",
            "Controller rate (realistic preset)",
            "controller.rate_hz",
            "100,250,500,1000,10000",
            &[],
        ),
        (
            "sweep-switching",
            "Attitude switching element (realistic preset)",
            "controller.attitude_switch",
            switching,
            &[],
        ),
        (
            "sweep-switching-noise-free",
            "Attitude switching element, sensor noise off",
            "controller.attitude_switch",
            switching,
            &noise_free,
        ),
    ];
    let (result, swept) = rayon::join(
        || execute(&sc, &out.join(name), with_figures, &format!("{name}/")),
        || {
            specs
                .par_iter()
                .map(|(dir, title, key, values, extra)| {
                    let (_, vals) = sweep::parse_param(&format!("{key}={values}"))?;
                    let mut base = set.to_vec();
                    base.extend(extra.iter().cloned());
                    let p = sweep::sweep(&text, &base, key, &vals)?;
                    let d = out.join(dir);
                    quadctl_report::output::create_dir_all(&d)
                        .with_context(|| format!("cannot create `{}`", d.display()))?;
                    let (md, svg) = sweep_outputs::write(&d, key, &p, &metrics)?;
                    Ok(((title.to_string(), md, format!("{dir}/sweep.svg"), svg), p))
                })
                .collect::<Result<Vec<_>>>()
        },
    );
    let (result, swept) = (result?, swept?);
    let reading = report::realism_reading(&result.metrics, &swept[0].1, &swept[1].1, &swept[2].1);
    let mut stopped: Vec<(String, String)> =
        stopped_run(name, &result.metrics).into_iter().collect();
    for ((dir, _, key, _, _), (_, points)) in specs.iter().zip(&swept) {
        stopped.extend(
            points
                .iter()
                .filter_map(|p| stopped_run(format!("{dir} {key}={}", p.value), &p.metrics)),
        );
    }
    Ok((
        report::Realism {
            result,
            sweeps: swept.into_iter().map(|(s, _)| s).collect(),
            reading,
        },
        stopped,
    ))
}

/// The nominal plant steps of everything `reproduce` runs (the presets, the realistic preset
/// and its three sweeps), for the progress bar.
fn planned_steps(scenarios: &[quadctl_sim::Scenario], set: &[String]) -> Result<u64> {
    let realistic = load(presets::REALISTIC, set)?;
    let mut n: u64 = scenarios
        .iter()
        .map(quadctl_sim::progress::nominal_steps)
        .sum();
    n += quadctl_sim::progress::nominal_steps(&realistic);
    // The rate sweep (5 points) and two switching sweeps (4 points each) keep the step and
    // horizon of the realistic preset.
    n += 13 * quadctl_sim::progress::nominal_steps(&realistic);
    Ok(n)
}

pub(crate) fn reproduce_cmd(out: &Path, set: &[String], no_figures: bool) -> Result<ExitCode> {
    let start = Instant::now();
    let scenarios = presets::REPRODUCE
        .iter()
        .map(|n| load(n, set))
        .collect::<Result<Vec<_>>>()?;
    let planned = planned_steps(&scenarios, set)?;
    let od = crate::outdir::OutDir::begin(out, "reproduce", &[])?;
    let final_out = out;
    let out = od.path();
    let (results, realism) = crate::ui::with_step_bar(planned, "reproduce", || {
        rayon::join(
            || {
                use rayon::prelude::*;
                scenarios
                    .par_iter()
                    .map(|sc| {
                        execute(
                            sc,
                            &out.join(&sc.name),
                            !no_figures,
                            &format!("{}/", sc.name),
                        )
                    })
                    .collect::<Result<Vec<PresetResult>>>()
            },
            || realism_study(out, set, !no_figures),
        )
    });
    let (results, (realism, realism_stopped)) = (results?, realism?);
    report::write_with(out, &results, Some(&realism), VERSION, set)?;
    od.commit()?;
    let out = final_out;
    list_written(out);
    if crate::ui::ui().json {
        crate::ui::print_json(&claims_json(&results, out));
    }
    if !crate::ui::ui().json {
        print!("{}", report::terminal_table(&results));
    }
    let m = &realism.result.metrics;
    crate::say!(
        "{}: RMS ‖e_v‖ {:.2e}, RMS e_z {:.3} m, rotors saturated {:.2} s, integration {:.3} s",
        realism.result.name,
        m.ev_norm_rms_window,
        m.ez_rms_window_m,
        m.time_saturated_s,
        m.integrate_seconds
    );
    let held: Vec<String> = results
        .iter()
        .map(|r| {
            let n = r.verdicts.iter().filter(|v| v.holds).count();
            format!("{} {n} of {}", r.name, r.verdicts.len())
        })
        .collect();
    crate::say!(
        "claims that hold: {}; see {} for why each holds or fails (most fail by design: the paper's printed gains and reference, docs/paper-notes.md)",
        held.join(", "),
        out.join("report.html").display()
    );
    crate::say!(
        "report: {} and {}; total {:.3} s",
        out.join("report.md").display(),
        out.join("report.html").display(),
        start.elapsed().as_secs_f64()
    );
    let mut stopped: Vec<(String, String)> = results
        .iter()
        .filter_map(|r| stopped_run(&r.name, &r.metrics))
        .collect();
    stopped.extend(realism_stopped);
    Ok(guard_exit(&stopped))
}

/// `reproduce --json`: each preset's claims and verdicts.
fn claims_json(results: &[PresetResult], out: &Path) -> serde_json::Value {
    serde_json::json!({
        "report": out.join("report.html"),
        "presets": results.iter().map(|r| serde_json::json!({
            "name": r.name,
            "claims_hold": r.verdicts.iter().filter(|v| v.holds).count(),
            "claims": r.verdicts.len(),
            "verdicts": r.verdicts.iter().map(|v| serde_json::json!({
                "claim": v.id,
                "value": v.value,
                "holds": v.holds,
                "why": v.why,
            })).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
    })
}
