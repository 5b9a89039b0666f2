//! Sweep outputs: a table (markdown, CSV, JSON) and a figure of chosen metrics vs the parameter.

use std::fmt::Write as _;
use std::fs;
use std::path::Path;

use plotters::coord::combinators::LogCoord;
use plotters::coord::ranged1d::{DefaultFormatting, Ranged};
use plotters::prelude::*;

use crate::figures::{Axis, format_plain, right_margin};
use quadctl_sim::analysis::Metrics;
use quadctl_sim::sweep::SweepPoint;

use crate::{ReportError, io_err};

/// Metrics shown by default: accuracy, chattering, actuator use.
pub const DEFAULT_METRICS: &[&str] = &[
    "ev_norm_rms_window",
    "ez_rms_window_m",
    "t_settle_ev_inf_1em2_s",
    "tau_hf_power_window_nm2",
    "time_saturated_s",
    "rotor_range_n[1]",
    "switch_rate_hz_window",
];

/// The value of metric `name` (a `summary.json` key; `key[i]` picks an element, a bare array
/// key gives the largest element; a settling time that never happened is NaN).
/// Non-finite values are NaN, as `summary.json` writes them as null.
pub fn metric(m: &Metrics, name: &str) -> Result<f64, String> {
    m.value(name)
}

/// The metric names with each bare array metric given as its elements (`rotor_range_n` →
/// `rotor_range_n[0]`, `rotor_range_n[1]`): a table keeps both ends of a range, not only its
/// largest element. Unknown names are kept (for [`check_metrics`] to name).
pub fn expand_arrays(names: &[String]) -> Vec<String> {
    let probe = quadctl_sim::analysis::Metrics::default();
    names
        .iter()
        .flat_map(|n| match probe.field(n) {
            Some(quadctl_sim::metric_fields::MetricValue::Array(a)) if !n.contains('[') => {
                (0..a.len()).map(|i| format!("{n}[{i}]")).collect()
            }
            _ => vec![n.clone()],
        })
        .collect()
}

/// Checks metric names before anything runs.
pub fn check_metrics(names: &[String]) -> Result<(), String> {
    if let Some(i) = names.iter().position(|n| n.trim().is_empty()) {
        return Err(format!(
            "--metrics: name {} is empty (a stray comma?): list metric names separated by commas",
            i + 1
        ));
    }
    // `completed` is a column of every table already.
    if let Some(i) = names.iter().position(|n| n == "completed") {
        return Err(format!(
            "--metrics: `completed` (name {}) is a column of every table already: leave it out",
            i + 1
        ));
    }
    // Twice as columns: a name, or an element of an array also listed whole.
    let columns: Vec<(usize, String)> = names
        .iter()
        .enumerate()
        .flat_map(|(i, n)| {
            expand_arrays(std::slice::from_ref(n))
                .into_iter()
                .map(move |c| (i, c))
        })
        .collect();
    if let Some((j, (i, c))) = columns
        .iter()
        .enumerate()
        .find(|(j, (_, c))| columns[..*j].iter().any(|(_, d)| d == c))
    {
        let first = columns[..j]
            .iter()
            .find(|(_, d)| d == c)
            .map_or(0, |(k, _)| *k);
        return Err(format!(
            "--metrics: `{c}` is listed twice (at {} and {}): each metric is one column",
            first + 1,
            i + 1
        ));
    }
    let probe = quadctl_sim::analysis::Metrics::default();
    names.iter().try_for_each(|n| metric(&probe, n).map(|_| ()))
}

fn fmt(v: f64) -> String {
    crate::fmt_cell(v, 4)
}

/// Writes `sweep.md`, `sweep.csv`, `sweep.json` and `sweep.png`/`sweep.svg` into `dir`; returns the
/// markdown table and the SVG text.
pub fn write(
    dir: &Path,
    key: &str,
    points: &[SweepPoint],
    metrics: &[String],
) -> Result<(String, String), ReportError> {
    write_given(dir, key, points, metrics, None)
}

/// What a sweep was of: its scenario, quadctl's version, and what was flown besides.
#[derive(Clone, Copy, Debug)]
pub struct Of<'a> {
    /// The scenario as given (a preset name or a file).
    pub scenario: &'a str,
    /// quadctl's version.
    pub version: &'a str,
    /// The `--set` overrides and `--vehicle`.
    pub given: crate::output::Given<'a>,
}

/// [`write()`], with what the sweep was of (`of`) heading sweep.md and in sweep.json (the returned
/// markdown stays the table).
pub fn write_given(
    dir: &Path,
    key: &str,
    points: &[SweepPoint],
    metrics: &[String],
    of: Option<Of<'_>>,
) -> Result<(String, String), ReportError> {
    let table: Vec<Vec<f64>> = points
        .iter()
        .map(|p| {
            metrics
                .iter()
                .map(|n| metric(&p.metrics, n).unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    let mut md = crate::md_table_header(&[&format!("`{key}`"), "completed"], metrics);
    for (p, row) in points.iter().zip(&table) {
        let _ = write!(
            md,
            "| {} | {} |",
            p.value.replace('|', "\\|"),
            if p.metrics.completed { "yes" } else { "**no**" }
        );
        for v in row {
            let _ = write!(md, " {} |", fmt(*v));
        }
        md.push('\n');
    }
    let path = dir.join("sweep.md");
    let head = of.map_or(String::new(), |o| {
        format!(
            "# quadctl sweep — `{key}` on `{}`\n\nquadctl {}.\n\n{}",
            o.scenario.replace('`', "'"),
            o.version,
            o.given.markdown()
        )
    });
    fs::write(&path, format!("{head}{md}")).map_err(io_err(&path))?;

    let mut header = vec![key.to_string(), "completed".into(), "failure".into()];
    header.extend(metrics.iter().cloned());
    let rows: Vec<Vec<String>> = points
        .iter()
        .zip(&table)
        .map(|(p, row)| {
            let mut rec = vec![
                p.value.clone(),
                p.metrics.completed.to_string(),
                p.metrics.failure.clone().unwrap_or_default(),
            ];
            rec.extend(row.iter().map(|v| v.to_string()));
            rec
        })
        .collect();
    crate::write_rows_csv(&dir.join("sweep.csv"), &header, &rows)?;

    let path = dir.join("sweep.json");
    let json: Vec<_> = points
        .iter()
        .map(|p| serde_json::json!({ "value": p.value, "metrics": p.metrics }))
        .collect();
    fs::write(
        &path,
        serde_json::to_string_pretty(&match of {
            None => serde_json::json!({ "param": key, "points": json }),
            Some(o) => serde_json::json!({
                "param": key,
                "points": json,
                "scenario": o.scenario,
                "given": o.given.json(),
                "quadctl_version": o.version,
            }),
        })
        .expect("json"),
    )
    .map_err(io_err(&path))?;

    let h = 200 * metrics.len() as u32 + 60;
    let plot = SweepPlot {
        key,
        points,
        metrics,
        table: &table,
    };
    let svg = crate::figures::write_png_svg(dir, "sweep", (900, h), &plot)?;
    Ok((md, svg))
}

/// The sweep figure: each metric against the swept value.
struct SweepPlot<'a> {
    key: &'a str,
    points: &'a [SweepPoint],
    metrics: &'a [String],
    table: &'a [Vec<f64>],
}

impl crate::figures::Paint for SweepPlot<'_> {
    fn paint<DB: DrawingBackend>(
        &self,
        root: DrawingArea<DB, plotters::coord::Shift>,
    ) -> Result<(), String> {
        plot(root, self.key, self.points, self.metrics, self.table)
    }
}

/// A value shortened for an axis label.
fn short(v: &str) -> String {
    let v = v.replace("kind=", "").replace('"', "");
    if v.chars().count() > 24 {
        v.chars().take(23).collect::<String>() + "…"
    } else {
        v
    }
}

fn plot<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    key: &str,
    points: &[SweepPoint],
    metrics: &[String],
    table: &[Vec<f64>],
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let root = root
        .titled(&format!("sweep of {key}"), ("sans-serif", 20))
        .map_err(e)?;
    // Numeric values on a log axis when they span more than a decade, else by index.
    let xs: Vec<f64> = points
        .iter()
        .enumerate()
        .map(|(i, p)| p.x.unwrap_or(i as f64))
        .collect();
    let numeric = points.iter().all(|p| p.x.is_some());
    let (lo, hi) = xs
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(*v), b.max(*v))
        });
    let log = numeric && lo > 0.0 && hi / lo > 10.0;
    let areas = root.split_evenly((metrics.len(), 1));
    for (j, (area, name)) in areas.iter().zip(metrics).enumerate() {
        let pts: Vec<(f64, f64)> = xs
            .iter()
            .zip(table)
            .map(|(x, r)| (*x, r[j]))
            .filter(|p| p.1.is_finite())
            .collect();
        let (ylo, yhi) = pts
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                (a.min(p.1), b.max(p.1))
            });
        let (ylo, yhi) = if ylo.is_finite() {
            (ylo, yhi)
        } else {
            (0.0, 1.0)
        };
        let pad = ((yhi - ylo) * 0.1).max(1e-12 + 1e-3 * yhi.abs());
        let ya = Axis::new(ylo - pad, yhi + pad, 6);
        let panel = Panel {
            ya: &ya,
            ydesc: name,
            xdesc: key,
            pts: &pts,
        };
        if log {
            let xfmt = |v: &f64| format_plain(*v);
            let x: LogCoord<f64> = (lo * 0.8..hi * 1.25).log_scale().into();
            panel.draw(area, x, &format_plain(hi * 1.25), &xfmt)?;
        } else {
            let (xl, xh) = if hi > lo {
                (lo, hi)
            } else {
                (lo - 1.0, hi + 1.0)
            };
            // Non-numeric values (tables, strings) label their own positions (by index).
            let xa = if numeric {
                let m = (xh - xl) * 0.05;
                Axis::new(xl - m, xh + m, 10)
            } else {
                let m = ((xh - xl) * 0.05).max(0.3);
                Axis::indexed(xl - m, xh + m, points.len())
            };
            let label = |x: &f64| {
                if numeric {
                    return xa.label(*x);
                }
                let i = x.round();
                if (x - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < points.len() {
                    short(&points[i as usize].value)
                } else {
                    String::new()
                }
            };
            let last = xa.last_label();
            let last = if numeric {
                last
            } else {
                points.last().map_or(String::new(), |p| short(&p.value))
            };
            panel.draw(area, xa.coord(), &last, &label)?;
        }
    }
    root.present().map_err(e)
}

/// One metric's panel of the sweep figure: its y axis, names and points.
struct Panel<'a> {
    ya: &'a Axis,
    ydesc: &'a str,
    xdesc: &'a str,
    pts: &'a [(f64, f64)],
}

impl Panel<'_> {
    /// Draws the panel on `area` over the x coordinate `x` (log or ticked), the right margin
    /// sized for `right_label`, x labels by `xfmt`.
    fn draw<DB: DrawingBackend, X>(
        &self,
        area: &DrawingArea<DB, plotters::coord::Shift>,
        x: X,
        right_label: &str,
        xfmt: &dyn Fn(&f64) -> String,
    ) -> Result<(), String>
    where
        X: Ranged<ValueType = f64, FormatOption = DefaultFormatting>,
    {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        let yfmt = |v: &f64| self.ya.label(*v);
        let color = RGBColor(31, 119, 180);
        let mut b = ChartBuilder::on(area);
        b.margin(8)
            .margin_right(right_margin(area, right_label, 12))
            .x_label_area_size(38)
            .y_label_area_size(80);
        let mut c = b.build_cartesian_2d(x, self.ya.coord()).map_err(e)?;
        c.configure_mesh()
            .y_desc(self.ydesc)
            .x_desc(self.xdesc)
            .label_style(("sans-serif", 12))
            .x_label_formatter(xfmt)
            .y_label_formatter(&yfmt)
            .draw()
            .map_err(e)?;
        c.draw_series(LineSeries::new(self.pts.to_vec(), color.stroke_width(2)))
            .map_err(e)?;
        c.draw_series(self.pts.iter().map(|p| Circle::new(*p, 4, color.filled())))
            .map_err(e)?;
        Ok(())
    }
}
