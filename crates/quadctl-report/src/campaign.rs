//! Campaign outputs (issue #5): one row per run in CSV and Parquet, a summary (success rate with a
//! Wilson 95 % interval, counts per outcome, quantiles of each metric), plots and a report. Works
//! on a columnar [`Table`] so that `quadctl campaign merge` can rebuild everything from shards.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::fs;
use std::path::Path;
use std::sync::Arc;

use plotters::prelude::*;
use quadctl_sim::analysis::Metrics;
use quadctl_sim::campaign::{RunRow, wilson};

use crate::report::md_to_html;
use crate::{ReportError, io_err};

/// Metrics a campaign summary lists quantiles of.
pub const SUMMARY_METRICS: &[&str] = &[
    "ev_norm_rms_window",
    "ez_rms_window_m",
    "t_settle_ev_inf_1em2_s",
    "t_settle_ez_5cm_s",
    "omega_max_abs_deg_s",
    "rotor_range_n[1]",
    "time_saturated_s",
    "tau_hf_power_window_nm2",
];

/// The runs of a campaign, column by column.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Table {
    pub run: Vec<u64>,
    pub outcome: Vec<String>,
    pub failure: Vec<String>,
    /// Numeric columns: `param.<key>` for sampled parameters, then metric columns.
    pub names: Vec<String>,
    pub values: Vec<Vec<f64>>,
}

/// The numeric columns of a `Metrics` (arrays as `name[i]`, booleans as 0/1, null as NaN).
fn metric_columns(m: &Metrics) -> Vec<(String, f64)> {
    let v = serde_json::to_value(m).expect("metrics serialise");
    let mut out = Vec::new();
    for (k, x) in v.as_object().expect("an object") {
        // Wall time is the one non-deterministic metric: it stays out of the run table, whose
        // bytes must not depend on the thread count or the sharding.
        if k == "integrate_seconds" {
            continue;
        }
        match x {
            serde_json::Value::Number(n) => out.push((k.clone(), n.as_f64().unwrap_or(f64::NAN))),
            serde_json::Value::Null => out.push((k.clone(), f64::NAN)),
            serde_json::Value::Bool(b) => out.push((k.clone(), f64::from(u8::from(*b)))),
            serde_json::Value::Array(a) => {
                for (i, e) in a.iter().enumerate() {
                    out.push((format!("{k}[{i}]"), e.as_f64().unwrap_or(f64::NAN)));
                }
            }
            _ => {}
        }
    }
    out
}

impl Table {
    pub fn from_rows(rows: &[RunRow]) -> Self {
        let template = metric_columns(&Metrics::default());
        let mut names: Vec<String> = Vec::new();
        for r in rows {
            for (k, _) in &r.params {
                let n = format!("param.{k}");
                if !names.contains(&n) {
                    names.push(n);
                }
            }
        }
        names.push("steps".into());
        names.extend(template.iter().map(|(k, _)| k.clone()));
        let mut values = vec![Vec::with_capacity(rows.len()); names.len()];
        for r in rows {
            let mut row: BTreeMap<&str, f64> = BTreeMap::new();
            let params: Vec<(String, f64)> = r
                .params
                .iter()
                .map(|(k, v)| (format!("param.{k}"), *v))
                .collect();
            for (k, v) in &params {
                row.insert(k.as_str(), *v);
            }
            let steps = r.steps as f64;
            row.insert("steps", steps);
            let metrics = r.metrics.as_ref().map(metric_columns).unwrap_or_default();
            for (k, v) in &metrics {
                row.insert(k.as_str(), *v);
            }
            for (col, name) in values.iter_mut().zip(&names) {
                col.push(row.get(name.as_str()).copied().unwrap_or(f64::NAN));
            }
        }
        Table {
            run: rows.iter().map(|r| r.index).collect(),
            outcome: rows.iter().map(|r| r.outcome.name()).collect(),
            failure: rows
                .iter()
                .map(|r| r.failure.clone().unwrap_or_default())
                .collect(),
            names,
            values,
        }
    }

    pub fn len(&self) -> usize {
        self.run.len()
    }

    pub fn is_empty(&self) -> bool {
        self.run.is_empty()
    }

    pub fn col(&self, name: &str) -> Option<&[f64]> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| self.values[i].as_slice())
    }

    /// Reads `runs.csv` written by [`write`].
    pub fn read_csv(path: &Path) -> Result<Self, ReportError> {
        let cerr = |source| ReportError::Csv {
            path: path.to_path_buf(),
            source,
        };
        let mut r = csv::Reader::from_path(path).map_err(cerr)?;
        let header: Vec<String> = r
            .headers()
            .map_err(cerr)?
            .iter()
            .map(String::from)
            .collect();
        if header.len() < 3
            || header[0] != "run"
            || header[1] != "outcome"
            || header[2] != "failure"
        {
            return Err(ReportError::Io {
                path: path.to_path_buf(),
                source: std::io::Error::new(
                    std::io::ErrorKind::InvalidData,
                    "not a quadctl campaign runs.csv (expected run,outcome,failure,…)",
                ),
            });
        }
        let mut t = Table {
            names: header[3..].to_vec(),
            values: vec![Vec::new(); header.len() - 3],
            ..Default::default()
        };
        for rec in r.records() {
            let rec = rec.map_err(cerr)?;
            let bad = || ReportError::Io {
                path: path.to_path_buf(),
                source: std::io::Error::new(
                    std::io::ErrorKind::InvalidData,
                    format!("bad row {rec:?}"),
                ),
            };
            t.run
                .push(rec.get(0).and_then(|v| v.parse().ok()).ok_or_else(bad)?);
            t.outcome.push(rec.get(1).unwrap_or("").to_string());
            t.failure.push(rec.get(2).unwrap_or("").to_string());
            for (j, col) in t.values.iter_mut().enumerate() {
                col.push(
                    rec.get(j + 3)
                        .and_then(|v| v.parse().ok())
                        .unwrap_or(f64::NAN),
                );
            }
        }
        Ok(t)
    }

    /// Joins shard tables (same columns), sorted by run index; a run present twice is an error.
    pub fn merge(parts: Vec<Table>) -> Result<Self, String> {
        let mut it = parts.into_iter();
        let mut all = it.next().ok_or("nothing to merge")?;
        for p in it {
            if p.names != all.names {
                return Err("shards have different columns (not the same campaign?)".into());
            }
            all.run.extend(p.run);
            all.outcome.extend(p.outcome);
            all.failure.extend(p.failure);
            for (a, b) in all.values.iter_mut().zip(p.values) {
                a.extend(b);
            }
        }
        let mut order: Vec<usize> = (0..all.len()).collect();
        order.sort_by_key(|&i| all.run[i]);
        if let Some(w) = order.windows(2).find(|w| all.run[w[0]] == all.run[w[1]]) {
            return Err(format!("run {} appears in two shards", all.run[w[0]]));
        }
        let pick = |v: &Vec<String>| order.iter().map(|&i| v[i].clone()).collect();
        Ok(Table {
            run: order.iter().map(|&i| all.run[i]).collect(),
            outcome: pick(&all.outcome),
            failure: pick(&all.failure),
            values: all
                .values
                .iter()
                .map(|c| order.iter().map(|&i| c[i]).collect())
                .collect(),
            names: all.names,
        })
    }
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let pos = q * (sorted.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - lo as f64)
}

/// The summary of a campaign.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Summary {
    pub campaign: String,
    pub runs_planned: u64,
    pub runs_done: usize,
    pub interrupted: bool,
    pub tracked: usize,
    pub success_rate: f64,
    pub success_ci95: [f64; 2],
    pub outcomes: BTreeMap<String, usize>,
    /// Per metric: `[p5, p25, p50, p75, p95]` over the runs that report it.
    pub quantiles: BTreeMap<String, [f64; 5]>,
    pub drone_steps: f64,
    pub wall_seconds: f64,
    pub drone_steps_per_second: f64,
    /// How the runs were executed (`batch`, `scalar`; empty for merged shards). The rows do not
    /// depend on it, only the throughput does.
    pub engine: String,
}

pub fn summarise(
    t: &Table,
    name: &str,
    runs_planned: u64,
    interrupted: bool,
    wall_seconds: f64,
) -> Summary {
    let tracked = t.outcome.iter().filter(|o| *o == "tracked").count();
    let (p, lo, hi) = wilson(tracked as u64, t.len() as u64);
    let mut outcomes = BTreeMap::new();
    for o in &t.outcome {
        *outcomes.entry(o.clone()).or_insert(0) += 1;
    }
    let mut quantiles = BTreeMap::new();
    for m in SUMMARY_METRICS {
        // Array metrics are summarised by their largest element.
        let cols: Vec<&[f64]> = t
            .names
            .iter()
            .zip(&t.values)
            .filter(|(n, _)| *n == m || n.strip_prefix(*m).is_some_and(|r| r.starts_with('[')))
            .map(|(_, v)| v.as_slice())
            .collect();
        if cols.is_empty() {
            continue;
        }
        let mut v: Vec<f64> = (0..t.len())
            .map(|i| cols.iter().map(|c| c[i]).fold(f64::NAN, f64::max))
            .filter(|x| x.is_finite())
            .collect();
        v.sort_by(f64::total_cmp);
        quantiles.insert(
            m.to_string(),
            [0.05, 0.25, 0.5, 0.75, 0.95].map(|q| quantile(&v, q)),
        );
    }
    let steps: f64 = t
        .col("steps")
        .map_or(0.0, |c| c.iter().filter(|v| v.is_finite()).sum());
    Summary {
        campaign: name.into(),
        runs_planned,
        runs_done: t.len(),
        interrupted,
        tracked,
        success_rate: p,
        success_ci95: [lo, hi],
        outcomes,
        quantiles,
        drone_steps: steps,
        wall_seconds,
        drone_steps_per_second: if wall_seconds > 0.0 {
            steps / wall_seconds
        } else {
            f64::NAN
        },
        engine: String::new(),
    }
}

fn write_csv(path: &Path, t: &Table) -> Result<(), ReportError> {
    let cerr = |source| ReportError::Csv {
        path: path.to_path_buf(),
        source,
    };
    let mut w = csv::Writer::from_path(path).map_err(cerr)?;
    let mut header = vec!["run".to_string(), "outcome".into(), "failure".into()];
    header.extend(t.names.iter().cloned());
    w.write_record(&header).map_err(cerr)?;
    let mut buf = ryu::Buffer::new();
    for i in 0..t.len() {
        w.write_field(t.run[i].to_string()).map_err(cerr)?;
        w.write_field(&t.outcome[i]).map_err(cerr)?;
        w.write_field(&t.failure[i]).map_err(cerr)?;
        for c in &t.values {
            w.write_field(buf.format(c[i])).map_err(cerr)?;
        }
        w.write_record(std::iter::empty::<&[u8]>()).map_err(cerr)?;
    }
    w.flush().map_err(io_err(path))
}

fn write_parquet(path: &Path, t: &Table) -> Result<(), ReportError> {
    use arrow_array::{ArrayRef, Float64Array, RecordBatch, StringArray, UInt64Array};
    use arrow_schema::{DataType, Field, Schema};
    let perr = |e: String| ReportError::Io {
        path: path.to_path_buf(),
        source: std::io::Error::other(e),
    };
    let mut fields = vec![
        Field::new("run", DataType::UInt64, false),
        Field::new("outcome", DataType::Utf8, false),
        Field::new("failure", DataType::Utf8, false),
    ];
    fields.extend(
        t.names
            .iter()
            .map(|n| Field::new(n, DataType::Float64, true)),
    );
    let mut cols: Vec<ArrayRef> = vec![
        Arc::new(UInt64Array::from(t.run.clone())),
        Arc::new(StringArray::from(t.outcome.clone())),
        Arc::new(StringArray::from(t.failure.clone())),
    ];
    cols.extend(
        t.values
            .iter()
            .map(|c| Arc::new(Float64Array::from(c.clone())) as ArrayRef),
    );
    let schema = Arc::new(Schema::new(fields));
    let batch = RecordBatch::try_new(schema.clone(), cols).map_err(|e| perr(e.to_string()))?;
    let file = fs::File::create(path).map_err(io_err(path))?;
    let mut w = parquet::arrow::ArrowWriter::try_new(file, schema, None)
        .map_err(|e| perr(e.to_string()))?;
    w.write(&batch).map_err(|e| perr(e.to_string()))?;
    w.close().map_err(|e| perr(e.to_string()))?;
    Ok(())
}

/// One campaign figure: scatter points (or histogram bars) and an optional line.
struct Plot<'a> {
    stem: &'a str,
    title: &'a str,
    xlabel: &'a str,
    ylabel: &'a str,
    points: &'a [(f64, f64)],
    line: &'a [(f64, f64)],
    bars: bool,
}

/// Draws a [`Plot`] into PNG and SVG; returns the SVG text.
fn figure(dir: &Path, p: &Plot<'_>) -> Result<String, ReportError> {
    crate::figures::write_png_svg(dir, p.stem, (800, 450), p)
}

impl crate::figures::Paint for Plot<'_> {
    fn paint<DB: DrawingBackend>(
        &self,
        root: DrawingArea<DB, plotters::coord::Shift>,
    ) -> Result<(), String> {
        draw(
            root,
            self.title,
            self.xlabel,
            self.ylabel,
            self.points,
            self.line,
            self.bars,
        )
    }
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    xl: &str,
    yl: &str,
    pts: &[(f64, f64)],
    line: &[(f64, f64)],
    bars: bool,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let all: Vec<&(f64, f64)> = pts
        .iter()
        .chain(line)
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .collect();
    let (x0, x1) = all
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.0), b.max(p.0))
        });
    let (y0, y1) = all
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.1), b.max(p.1))
        });
    let (x0, x1) = if x0.is_finite() && x1 > x0 {
        (x0, x1)
    } else {
        (0.0, 1.0)
    };
    let (y0, y1) = if y0.is_finite() && y1 > y0 {
        (y0.min(if bars { 0.0 } else { y0 }), y1)
    } else {
        (0.0, 1.0)
    };
    let (px, py) = ((x1 - x0) * 0.05, (y1 - y0) * 0.08);
    let mut c = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(70)
        .build_cartesian_2d((x0 - px)..(x1 + px), (y0 - py)..(y1 + py))
        .map_err(e)?;
    c.configure_mesh()
        .x_desc(xl)
        .y_desc(yl)
        .label_style(("sans-serif", 12))
        .draw()
        .map_err(e)?;
    let blue = RGBColor(31, 119, 180);
    if bars {
        let w = if pts.len() > 1 {
            (pts[1].0 - pts[0].0) * 0.45
        } else {
            0.5
        };
        c.draw_series(
            pts.iter()
                .map(|p| Rectangle::new([(p.0 - w, 0.0), (p.0 + w, p.1)], blue.filled())),
        )
        .map_err(e)?;
    } else {
        c.draw_series(
            pts.iter()
                .filter(|p| p.0.is_finite() && p.1.is_finite())
                .map(|p| Circle::new(*p, 2, blue.mix(0.5).filled())),
        )
        .map_err(e)?;
    }
    if !line.is_empty() {
        let red = RGBColor(214, 39, 40);
        c.draw_series(LineSeries::new(line.to_vec(), red.stroke_width(2)))
            .map_err(e)?;
    }
    root.present().map_err(e)
}

fn histogram(v: &[f64], bins: usize) -> Vec<(f64, f64)> {
    let v: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return Vec::new();
    }
    let (lo, hi) = v
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(*x), b.max(*x))
        });
    let w = ((hi - lo) / bins as f64).max(1e-12);
    let mut c = vec![0.0; bins];
    for x in &v {
        c[(((x - lo) / w) as usize).min(bins - 1)] += 1.0;
    }
    c.iter()
        .enumerate()
        .map(|(i, n)| (lo + (i as f64 + 0.5) * w, *n))
        .collect()
}

/// Writes runs.csv, runs.parquet, summary.json, plots and campaign.md/html into `dir`; returns the
/// markdown.
pub fn write(dir: &Path, t: &Table, s: &Summary) -> Result<String, ReportError> {
    fs::create_dir_all(dir.join("figures")).map_err(io_err(dir))?;
    write_csv(&dir.join("runs.csv"), t)?;
    write_parquet(&dir.join("runs.parquet"), t)?;
    let p = dir.join("summary.json");
    fs::write(&p, serde_json::to_string_pretty(s).expect("json") + "\n").map_err(io_err(&p))?;

    let mut md = format!("# Campaign `{}`\n\n", s.campaign);
    let _ = writeln!(
        md,
        "- runs: {} of {} planned{}\n- tracked: {} — success rate **{:.1} %** (Wilson 95 % interval {:.1} … {:.1} %)\n- throughput: {:.3e} drone-steps in {:.2} s = **{:.3e} drone-steps/s**{}\n",
        s.runs_done,
        s.runs_planned,
        if s.interrupted {
            " (**interrupted**: the finished runs are kept)"
        } else {
            ""
        },
        s.tracked,
        100.0 * s.success_rate,
        100.0 * s.success_ci95[0],
        100.0 * s.success_ci95[1],
        s.drone_steps,
        s.wall_seconds,
        s.drone_steps_per_second,
        if s.engine.is_empty() {
            String::new()
        } else {
            format!(" ({} engine)", s.engine)
        }
    );
    md.push_str("| outcome | runs |\n|---|---|\n");
    for (k, v) in &s.outcomes {
        let _ = writeln!(md, "| `{k}` | {v} |");
    }
    md.push_str("\n| metric | p5 | p25 | p50 | p75 | p95 |\n|---|---|---|---|---|---|\n");
    for (k, q) in &s.quantiles {
        let _ = writeln!(
            md,
            "| `{}` | {:.3e} | {:.3e} | {:.3e} | {:.3e} | {:.3e} |",
            k.replace('|', "\\|"),
            q[0],
            q[1],
            q[2],
            q[3],
            q[4]
        );
    }
    let fdir = dir.join("figures");
    let mut svgs: Vec<(String, String)> = Vec::new();
    let mut add = |stem: &str, title: &str, svg: String, md: &mut String| {
        let rel = format!("figures/{stem}.svg");
        let _ = writeln!(md, "\n![{title}]({rel})");
        svgs.push((rel, svg));
    };
    let log10 = |v: &[f64]| {
        v.iter()
            .map(|x| if *x > 0.0 { x.log10() } else { f64::NAN })
            .collect::<Vec<_>>()
    };
    for (m, label) in [
        ("ev_norm_rms_window", "log10 RMS ‖e_v‖ (10–20 s)"),
        ("ez_rms_window_m", "log10 RMS e_z (m)"),
    ] {
        if let Some(c) = t.col(m) {
            let svg = figure(
                &fdir,
                &Plot {
                    stem: &format!("hist_{m}"),
                    title: &format!("histogram of {label}"),
                    xlabel: label,
                    ylabel: "runs",
                    points: &histogram(&log10(c), 30),
                    line: &[],
                    bars: true,
                },
            )?;
            add(
                &format!("hist_{m}"),
                &format!("histogram of {label}"),
                svg,
                &mut md,
            );
        }
    }
    let ev = t.col("ev_norm_rms_window").map(log10);
    for (name, col) in t
        .names
        .iter()
        .zip(&t.values)
        .filter(|(n, _)| n.starts_with("param."))
    {
        if let Some(ev) = &ev {
            let pts: Vec<(f64, f64)> = col.iter().copied().zip(ev.iter().copied()).collect();
            let stem = format!(
                "ev_vs_{}",
                name.trim_start_matches("param.")
                    .replace(['[', ']', '.'], "_")
            );
            let svg = figure(
                &fdir,
                &Plot {
                    stem: &stem,
                    title: &format!("RMS ‖e_v‖ vs {name}"),
                    xlabel: name,
                    ylabel: "log10 RMS ‖e_v‖",
                    points: &pts,
                    line: &[],
                    bars: false,
                },
            )?;
            add(&stem, &format!("RMS ‖e_v‖ vs {name}"), svg, &mut md);
        }
    }
    if let Some(angle) = t.col("param.attitude_angle_deg") {
        // Success map over the initial attitude error: each run (1 = tracked) and the rate per 10°.
        let pts: Vec<(f64, f64)> = angle
            .iter()
            .zip(&t.outcome)
            .map(|(a, o)| (*a, if o == "tracked" { 1.0 } else { 0.0 }))
            .collect();
        let rate: Vec<(f64, f64)> = (0..18)
            .filter_map(|b| {
                let (lo, hi) = (10.0 * b as f64, 10.0 * (b + 1) as f64);
                let inb: Vec<f64> = pts
                    .iter()
                    .filter(|p| p.0 >= lo && p.0 < hi)
                    .map(|p| p.1)
                    .collect();
                (!inb.is_empty()).then(|| (lo + 5.0, inb.iter().sum::<f64>() / inb.len() as f64))
            })
            .collect();
        let svg = figure(
            &fdir,
            &Plot {
                stem: "success_vs_attitude_angle",
                title: "tracked (1) or not (0) vs initial attitude error; line: success rate per 10°",
                xlabel: "initial attitude error (deg)",
                ylabel: "tracked",
                points: &pts,
                line: &rate,
                bars: false,
            },
        )?;
        add(
            "success_vs_attitude_angle",
            "success map over the initial attitude error",
            svg,
            &mut md,
        );
    }
    let p = dir.join("campaign.md");
    fs::write(&p, &md).map_err(io_err(&p))?;
    let refs: Vec<(&str, &str)> = svgs.iter().map(|(a, b)| (a.as_str(), b.as_str())).collect();
    let p = dir.join("campaign.html");
    fs::write(
        &p,
        md_to_html(&md, &refs, &format!("quadctl campaign {}", s.campaign)),
    )
    .map_err(io_err(&p))?;
    Ok(md)
}
