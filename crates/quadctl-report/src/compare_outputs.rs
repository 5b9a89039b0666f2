//! `quadctl compare` outputs: per-run files, a table (markdown, CSV, JSON), overlay figures and a
//! self-contained HTML page.

use std::fmt::Write as _;
use std::fs;
use std::path::Path;

use plotters::style::RGBColor;
use quadctl_sim::compare::Entry;

use crate::figures::{self, Figure, Line, Panel};
use crate::output::{self, Summary};
use crate::report::md_to_html;
use crate::sweep_outputs::metric;
use crate::{ReportError, io_err};

/// The columns of the comparison table (summary.json keys; see `sweep::metric`).
pub const METRICS: &[&str] = &[
    "t_settle_e0_0p99_s",
    "t_settle_ev_inf_1em2_s",
    "t_settle_ez_5cm_s",
    "ev_norm_rms_window",
    "ez_rms_window_m",
    "omega_max_abs_deg_s",
    "tau_energy_nm2_s",
    "u_energy_n2_s",
    "rotor_range_n[1]",
    "rotor_range_n[0]",
    "time_negative_thrust_s",
    "time_saturated_s",
    "tv_tau_per_s_window",
    "switch_rate_hz_window",
    "tau_hf_power_window_nm2",
];

/// The columns of a trajectory comparison (runs that fly a position trajectory).
pub const TRAJECTORY_METRICS: &[&str] = &[
    "pos_err_rms_window_m",
    "pos_err_max_window_m",
    "pos_err_max_m",
    "t_settle_pos_5cm_s",
    "ev_norm_rms_window",
    "tau_energy_nm2_s",
    "u_energy_n2_s",
    "rotor_range_n[1]",
    "time_saturated_s",
    "tv_tau_per_s_window",
];

/// The columns of a comparison: [`TRAJECTORY_METRICS`] when its runs fly a position
/// trajectory, else [`METRICS`].
fn columns(entries: &[Entry]) -> &'static [&'static str] {
    match entries.first().is_some_and(is_trajectory) {
        true => TRAJECTORY_METRICS,
        false => METRICS,
    }
}

fn is_trajectory(e: &Entry) -> bool {
    e.config.reference.trajectory.is_some()
}

const PALETTE: [RGBColor; 5] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
];

fn fmt(v: f64) -> String {
    crate::fmt_cell(v, 3)
}

fn measures(e: &Entry) -> &'static str {
    match e.measures {
        quadctl_sim::law::Measures::OutputOnly => match is_trajectory(e) {
            true => "p, q (output)",
            false => "q, z (output)",
        },
        quadctl_sim::law::Measures::FullState => match is_trajectory(e) {
            true => "p, q, ω, ż (position; full-state attitude)",
            false => "q, ω, z, ż (full state)",
        },
        quadctl_sim::law::Measures::FullPose => "p, v, q, ω (full pose)",
    }
}

/// Overlay figures of one scenario: ‖e_v‖, e_z, ‖τ‖ and u low-passed, the largest rotor thrust.
fn overlays(scenario: &str, entries: &[&Entry]) -> Vec<Figure> {
    figures::with_settled(overlay_figures(scenario, entries))
}

fn overlay_figures(scenario: &str, entries: &[&Entry]) -> Vec<Figure> {
    let longest = entries
        .iter()
        .max_by_key(|e| e.run.series.len())
        .map(|e| e.run.series.get("t").to_vec())
        .unwrap_or_default();
    let series = |f: &dyn Fn(&quadctl_sim::TimeSeries, usize) -> f64| -> Vec<Line> {
        entries
            .iter()
            .enumerate()
            .map(|(k, e)| {
                let ts = &e.run.series;
                Line {
                    label: e.controller.clone(),
                    y: (0..ts.len()).map(|i| f(ts, i)).collect(),
                    color: PALETTE[k % PALETTE.len()],
                    width: 2,
                }
            })
            .collect()
    };
    let norm3 = |ts: &quadctl_sim::TimeSeries, p: &str, s: &str, i: usize| {
        (1..=3)
            .map(|k| ts.get(&format!("{p}{k}{s}"))[i].powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let fig = |stem: &'static str, title: &str, ylabel: &str, lines: Vec<Line>| Figure {
        file_stem: stem.to_string(),
        title: format!("{title} — {scenario}"),
        t: longest.clone(),
        panels: vec![Panel {
            ylabel: ylabel.into(),
            lines,
        }],
    };
    let mut figs = Vec::new();
    if entries.first().is_some_and(|e| is_trajectory(e)) {
        figs.push(fig(
            "compare_position_error",
            "position error ‖p_d − p‖ (log10)",
            "log10 ‖p_d − p‖ (m)",
            series(&|ts, i| {
                let d = |a: &str, b: &str| ts.get(a)[i] - ts.get(b)[i];
                let e =
                    (d("x_d", "x").powi(2) + d("y_d", "y").powi(2) + d("z_d", "z").powi(2)).sqrt();
                e.max(1e-12).log10()
            }),
        ));
    }
    figs.extend([
        fig(
            "compare_ev_norm",
            "attitude error ‖e_v‖ (log10)",
            "log10 ‖e_v‖",
            series(&|ts, i| norm3(ts, "ev", "", i).max(1e-12).log10()),
        ),
        fig(
            "compare_ez",
            "altitude error e_z",
            "e_z (m)",
            series(&|ts, i| ts.get("e_z")[i]),
        ),
        fig(
            "compare_tau",
            "torque ‖τ‖, low-passed 5 Hz",
            "‖τ‖ (N·m)",
            series(&|ts, i| norm3(ts, "tau", "_lp", i)),
        ),
        fig(
            "compare_u",
            "thrust u, low-passed 5 Hz",
            "u (N)",
            series(&|ts, i| ts.get("u_lp")[i]),
        ),
        fig(
            "compare_rotor_max",
            "largest rotor thrust, low-passed 5 Hz",
            "max_i f_i (N)",
            series(&|ts, i| {
                (1..=4)
                    .map(|k| ts.get(&format!("f{k}_lp"))[i])
                    .fold(f64::NEG_INFINITY, f64::max)
            }),
        ),
    ]);
    figs
}

/// What `write` writes besides the tables.
#[derive(Clone, Copy, Debug)]
pub struct Options {
    /// Overlay figures.
    pub figures: bool,
    /// Every run's `timeseries.csv`.
    pub timeseries: bool,
}

/// What the scenario sections collect for the files written after them.
#[derive(Default)]
struct Collected {
    /// `(relative path, SVG text)` of the overlay figures, for the HTML page.
    svgs: Vec<(String, String)>,
    csv_rows: Vec<Vec<String>>,
    json: Vec<serde_json::Value>,
}

/// Writes everything; returns the markdown.
pub fn write(
    dir: &Path,
    base: &str,
    entries: &[Entry],
    scenarios: &[String],
    controllers: &[String],
    opts: Options,
    version: &str,
) -> Result<String, ReportError> {
    write_given(
        dir,
        base,
        (entries, scenarios, controllers),
        opts,
        version,
        crate::output::Given::default(),
    )
}

/// [`write()`], saying in compare.md and compare.json what was flown besides the scenario.
pub fn write_given(
    dir: &Path,
    base: &str,
    (entries, scenarios, controllers): (&[Entry], &[String], &[String]),
    opts: Options,
    version: &str,
    given: crate::output::Given<'_>,
) -> Result<String, ReportError> {
    let mut md = format!(
        "# quadctl compare — `{base}`\n\nquadctl {version}. Every controller flies the same plant, reference, disturbances, sensors, actuators and integration; \
only the law changes. Full-state laws read the true ω and ż; the paper's output-feedback law reads q and z only. \
Baseline gains: one documented tuning on the nominal paper plant (`quadctl_sim::config::tuned`), never on these cases.\n{}",
        match given.markdown() {
            m if m.is_empty() => m,
            m => format!("\n{}\n", m.trim_end()),
        }
    );
    let mut out = Collected::default();
    let cols = columns(entries);
    // The suite's summary table first, then a section per scenario.
    if scenarios.len() > 1 {
        summary_section(&mut md, entries, scenarios, controllers);
    }
    for s in scenarios {
        let group: Vec<&Entry> = controllers
            .iter()
            .filter_map(|c| {
                entries
                    .iter()
                    .find(|e| &e.scenario == s && &e.controller == c)
            })
            .collect();
        scenario_section(&mut md, &mut out, dir, s, &group, (opts, cols), version)?;
    }
    let p = dir.join("compare.md");
    fs::write(&p, &md).map_err(io_err(&p))?;
    let mut header = vec![
        "scenario".to_string(),
        "controller".into(),
        "measures".into(),
        "completed".into(),
        "failure".into(),
    ];
    header.extend(cols.iter().map(|m| m.to_string()));
    crate::write_rows_csv(&dir.join("compare.csv"), &header, &out.csv_rows)?;
    let p = dir.join("compare.json");
    fs::write(
        &p,
        serde_json::to_string_pretty(&serde_json::json!({
            "base": base,
            "runs": out.json,
            "given": given.json(),
            "quadctl_version": version,
        }))
        .expect("json"),
    )
    .map_err(io_err(&p))?;
    let p = dir.join("compare.html");
    let refs: Vec<(&str, &str)> = out
        .svgs
        .iter()
        .map(|(a, b)| (a.as_str(), b.as_str()))
        .collect();
    fs::write(&p, md_to_html(&md, &refs, "quadctl compare")).map_err(io_err(&p))?;
    Ok(md)
}

/// The files of one run: `summary.json`, `resolved.toml` and, with `--timeseries`, its series.
fn write_run(out: &Path, e: &Entry, opts: Options, version: &str) -> Result<(), ReportError> {
    crate::output::create_dir_all(out).map_err(io_err(out))?;
    if opts.timeseries {
        output::write_csv(&out.join("timeseries.csv"), &e.run.series)?;
    }
    output::write_summary(
        &out.join("summary.json"),
        &Summary {
            scenario: &e.config.name,
            quadctl_version: version,
            seed: e.config.seed,
            metrics: e.metrics(),
        },
    )?;
    output::write_resolved(&out.join("resolved.toml"), &e.config, version)
}

/// The section of scenario `s`: its table (one row per controller), each run's files and the
/// overlay figures.
fn scenario_section(
    md: &mut String,
    out: &mut Collected,
    dir: &Path,
    s: &str,
    group: &[&Entry],
    (opts, cols): (Options, &[&str]),
    version: &str,
) -> Result<(), ReportError> {
    let cell = |s: &str| s.replace('|', "\\|");
    // `paper` is the base scenario unedited (whatever it flies), the suites' other cases edits of it.
    let as_given = if s == "paper" {
        " (the scenario as given)"
    } else {
        ""
    };
    let _ = write!(md, "\n## Case `{s}`{as_given}\n\n");
    let names: Vec<String> = cols.iter().map(|m| cell(m)).collect();
    md.push_str(&crate::md_table_header(
        &["controller", "measures", "completed"],
        &names,
    ));
    for e in group {
        let m = e.metrics();
        write_run(
            &dir.join(crate::output::safe_dir_name(s))
                .join(&e.controller),
            e,
            opts,
            version,
        )?;
        let vals: Vec<f64> = cols
            .iter()
            .map(|k| metric(m, k).unwrap_or(f64::NAN))
            .collect();
        let _ = write!(
            md,
            "| `{}` | {} | {} |",
            e.controller,
            measures(e),
            if m.completed {
                "yes".to_string()
            } else {
                format!("**no**: {}", cell(m.failure.as_deref().unwrap_or("")))
            }
        );
        for v in &vals {
            let _ = write!(md, " {} |", fmt(*v));
        }
        md.push('\n');
        let mut row = vec![
            s.to_string(),
            e.controller.clone(),
            measures(e).to_string(),
            m.completed.to_string(),
            m.failure.clone().unwrap_or_default(),
        ];
        row.extend(vals.iter().map(|v| v.to_string()));
        out.csv_rows.push(row);
        out.json.push(serde_json::json!({ "scenario": s, "controller": e.controller, "measures": e.measures, "metrics": m }));
    }
    if opts.figures && !group.is_empty() {
        let sd = crate::output::safe_dir_name(s);
        let fdir = dir.join(&sd).join("figures");
        crate::output::create_dir_all(&fdir).map_err(io_err(&fdir))?;
        if let Some(first) = group.first().filter(|e| is_trajectory(e)) {
            let pf = crate::paths::PathFigure {
                file_stem: "compare_path".to_string(),
                title: format!("paths — {s}"),
                reference: crate::paths::PathRun::reference(&first.run.series),
                runs: group
                    .iter()
                    .map(|e| crate::paths::PathRun::flown(&e.run.series, &e.controller))
                    .collect(),
            };
            let [views, three] = pf.write(&fdir)?;
            for (stem, title, svg) in [
                (
                    "compare_path_views",
                    "paths from above and from the side",
                    views,
                ),
                ("compare_path_3d", "paths in 3-D", three),
            ] {
                let rel = format!("{sd}/figures/{stem}.svg");
                let _ = writeln!(md, "\n![{title} — {s}]({rel})");
                out.svgs.push((rel, svg));
            }
        }
        for f in overlays(s, group) {
            let svg = figures::write(&f, &fdir)?;
            let rel = format!("{sd}/figures/{}.svg", f.file_stem);
            let _ = writeln!(md, "\n![{}]({rel})", f.title);
            out.svgs.push((rel, svg));
        }
    }
    Ok(())
}

/// The summary table of a suite: RMS ‖e_v‖ / RMS e_z per controller and scenario.
fn summary_section(
    md: &mut String,
    entries: &[Entry],
    scenarios: &[String],
    controllers: &[String],
) {
    let pose = entries.first().is_some_and(is_trajectory);
    md.push_str(match pose {
        true => "\n## Summary: RMS / max ‖p_d − p‖ (m) over the steady window, controllers × scenarios\n\n",
        false => "\n## Summary: RMS ‖e_v‖ / RMS e_z (m) over the steady window, controllers × scenarios\n\n",
    });
    md.push_str(&crate::md_table_header(&["controller"], scenarios));
    for c in controllers {
        let _ = write!(md, "| `{c}` |");
        for s in scenarios {
            let cellv = entries
                .iter()
                .find(|e| &e.scenario == s && &e.controller == c)
                .map_or("—".to_string(), |e| {
                    let m = e.metrics();
                    let nan = |v: Option<f64>| v.unwrap_or(f64::NAN);
                    if m.completed && pose {
                        format!(
                            "{} / {}",
                            fmt(nan(m.pos_err_rms_window_m)),
                            fmt(nan(m.pos_err_max_window_m))
                        )
                    } else if m.completed {
                        format!("{} / {}", fmt(m.ev_norm_rms_window), fmt(m.ez_rms_window_m))
                    } else {
                        format!(
                            "**stopped** ({})",
                            m.failure_guard.as_deref().unwrap_or("?")
                        )
                    }
                });
            let _ = write!(md, " {cellv} |");
        }
        md.push('\n');
    }
}
