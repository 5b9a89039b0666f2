//! `quadctl tune` outputs: the tuned scenario, the convergence history (CSV and a figure of the
//! best cost per iteration, log scale) and the cost breakdown before and after (markdown and
//! JSON). Every file is a function of the tune's inputs only (no times, no paths): the same
//! command writes the same bytes.

use quadctl_sim::text::num;
use std::fmt::Write as _;
use std::path::Path;

use plotters::coord::combinators::LogCoord;
use plotters::coord::ranged1d::{DefaultFormatting, Ranged};
use plotters::prelude::*;
use quadctl_sim::tune::{Breakdown, TuneResult, TuneSpec};

use crate::figures::{Axis, format_plain, right_margin};
use crate::output::atomic_write_bytes;
use crate::{ReportError, fmt_cell};

/// The files [`write()`] creates in the output directory.
pub const FILES: &[&str] = &[
    "tuned.toml",
    "convergence.csv",
    "convergence.png",
    "convergence.svg",
    "tune.json",
    "summary.md",
];

/// `tuned.toml`: the full tuned scenario, loadable by `quadctl run`.
pub fn tuned_toml(r: &TuneResult, version: &str) -> String {
    format!(
        "# tuned by quadctl {version} (`quadctl tune`): cost {} -> {}; `quadctl run tuned.toml` flies it\n{}",
        r.start.total,
        r.best.total,
        r.tuned.to_toml()
    )
}

fn breakdown_json(b: &Breakdown) -> serde_json::Value {
    serde_json::to_value(b).expect("a breakdown serialises")
}

/// `tune.json`: parameters before and after, bounds, the breakdowns, the objective, the counts.
pub fn tune_json(spec: &TuneSpec, r: &TuneResult, scenario: &str, version: &str) -> String {
    let params: Vec<_> = r
        .params
        .iter()
        .zip(&r.x_best)
        .map(|(p, x)| {
            serde_json::json!({
                "key": p.key,
                "lo": p.lo,
                "hi": p.hi,
                "log": p.log,
                "multiplier_of": p.array,
                "start": p.x0,
                "tuned": x,
            })
        })
        .collect();
    let campaign = spec.objective.campaign.as_ref().map(|c| {
        serde_json::json!({
            "name": c.name,
            "seed": c.seed,
            "runs": c.runs,
            "params": c.params,
            "attitude": c.attitude,
        })
    });
    let j = serde_json::json!({
        "quadctl_version": version,
        "scenario": scenario,
        "optimiser": "nelder-mead (argmin)",
        "objective": {
            "weights": spec.objective.weights,
            "stat": spec.objective.stat,
            "campaign": campaign,
        },
        "max_iters": spec.max_iters,
        "tol_rel": spec.tol_rel,
        "params": params,
        "start": breakdown_json(&r.start),
        "tuned": breakdown_json(&r.best),
        "improvement_factor": r.start.total / r.best.total,
        "iterations": r.iterations,
        "evaluations": r.evaluations,
        "runs_simulated": r.runs,
        "stop": r.stop,
    });
    serde_json::to_string_pretty(&j).expect("json") + "\n"
}

/// `summary.md`: the parameters and the cost breakdown before and after.
pub fn summary_md(spec: &TuneSpec, r: &TuneResult, scenario: &str) -> String {
    let mut md = format!("# quadctl tune of `{scenario}`\n\n");
    let runs = match &spec.objective.campaign {
        None => "one run".to_string(),
        Some(c) => format!(
            "{} of {} draws of campaign `{}` (seed {})",
            spec.objective.stat.name(),
            c.runs,
            c.name,
            c.seed
        ),
    };
    let _ = writeln!(
        md,
        "Nelder–Mead (argmin): {} iterations, {} evaluations ({} runs), stopped: {:?}. Cost over {runs}.\n",
        r.iterations, r.evaluations, r.runs, r.stop
    );
    md.push_str("| parameter | bounds | space | start | tuned |\n|---|---|---|---|---|\n");
    for (p, x) in r.params.iter().zip(&r.x_best) {
        let what = if p.array.is_some() {
            " (multiplier)"
        } else {
            ""
        };
        let _ = writeln!(
            md,
            "| `{}`{what} | [{}, {}] | {} | {} | {} |",
            p.key,
            num(p.lo),
            num(p.hi),
            if p.log { "log" } else { "linear" },
            num(p.x0),
            num(*x)
        );
    }
    md.push_str(
        "\n| term | weight | start raw | start cost | tuned raw | tuned cost |\n|---|---|---|---|---|---|\n",
    );
    for (a, b) in r.start.terms.iter().zip(&r.best.terms) {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} |",
            a.name,
            a.weight,
            fmt_cell(a.raw, 4),
            fmt_cell(a.value, 4),
            fmt_cell(b.raw, 4),
            fmt_cell(b.value, 4)
        );
    }
    let _ = writeln!(
        md,
        "| **total** | | | **{}** | | **{}** |\n\nImprovement: ×{:.3} (start / tuned). Stopped runs: {} at the start, {} tuned.",
        fmt_cell(r.start.total, 4),
        fmt_cell(r.best.total, 4),
        r.start.total / r.best.total,
        r.start.stopped,
        r.best.stopped
    );
    if let Some(f) = &r.best.failure {
        let _ = writeln!(md, "\nTuned point, first stopped run: {f}");
    }
    md
}

/// Writes [`FILES`] into `dir` (which exists); returns `summary.md`.
pub fn write(
    dir: &Path,
    spec: &TuneSpec,
    r: &TuneResult,
    scenario: &str,
    version: &str,
) -> Result<String, ReportError> {
    atomic_write_bytes(&dir.join("tuned.toml"), tuned_toml(r, version).as_bytes())?;
    let mut header = vec!["iter".to_string(), "evaluations".into(), "best_cost".into()];
    header.extend(r.params.iter().map(|p| p.key.clone()));
    let rows: Vec<Vec<String>> = r
        .history
        .iter()
        .map(|h| {
            let mut row = vec![h.iter.to_string(), h.evaluations.to_string(), num(h.best)];
            row.extend(h.x.iter().map(|v| num(*v)));
            row
        })
        .collect();
    crate::write_rows_csv(&dir.join("convergence.csv"), &header, &rows)?;
    let pts: Vec<(f64, f64)> = r.history.iter().map(|h| (h.iter as f64, h.best)).collect();
    crate::figures::write_png_svg(
        dir,
        "convergence",
        (900, 500),
        &Convergence {
            title: format!("quadctl tune of {scenario}: best cost"),
            pts,
        },
    )?;
    atomic_write_bytes(
        &dir.join("tune.json"),
        tune_json(spec, r, scenario, version).as_bytes(),
    )?;
    let md = summary_md(spec, r, scenario);
    atomic_write_bytes(&dir.join("summary.md"), md.as_bytes())?;
    Ok(md)
}

/// The best cost against the iteration.
struct Convergence {
    title: String,
    pts: Vec<(f64, f64)>,
}

impl crate::figures::Paint for Convergence {
    fn paint<DB: DrawingBackend>(
        &self,
        root: DrawingArea<DB, plotters::coord::Shift>,
    ) -> Result<(), String> {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.fill(&WHITE).map_err(e)?;
        let root = root.titled(&self.title, ("sans-serif", 20)).map_err(e)?;
        let pts: Vec<(f64, f64)> = self
            .pts
            .iter()
            .copied()
            .filter(|p| p.1.is_finite())
            .collect();
        let (lo, hi) = pts
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                (a.min(p.1), b.max(p.1))
            });
        let last = pts.last().map_or(1.0, |p| p.0).max(1.0);
        let xa = Axis::new(0.0, last, 10);
        if lo > 0.0 && lo.is_finite() {
            let (ylo, yhi) = if hi > lo * 1.001 {
                (lo / 1.2, hi * 1.2)
            } else {
                (lo / 2.0, hi * 2.0)
            };
            let y: LogCoord<f64> = (ylo..yhi).log_scale().into();
            let ydesc = "best cost (log scale)";
            draw(
                &root,
                (xa.coord(), &xa),
                (y, ydesc),
                &|v| format_plain(*v),
                &pts,
            )
        } else {
            let (ylo, yhi) = if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) };
            let pad = ((yhi - ylo) * 0.1).max(1e-12);
            let ya = Axis::new(ylo - pad, yhi + pad, 6);
            let ydesc = "best cost";
            draw(
                &root,
                (xa.coord(), &xa),
                (ya.coord(), ydesc),
                &|v| ya.label(*v),
                &pts,
            )
        }
    }
}

fn draw<DB: DrawingBackend, X, Y>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    (x, xa): (X, &Axis),
    (y, ydesc): (Y, &str),
    yfmt: &dyn Fn(&f64) -> String,
    pts: &[(f64, f64)],
) -> Result<(), String>
where
    X: Ranged<ValueType = f64, FormatOption = DefaultFormatting>,
    Y: Ranged<ValueType = f64, FormatOption = DefaultFormatting>,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let color = RGBColor(31, 119, 180);
    let xfmt = |v: &f64| xa.label(*v);
    let mut b = ChartBuilder::on(area);
    b.margin(8)
        .margin_right(right_margin(area, &xa.last_label(), 12))
        .x_label_area_size(38)
        .y_label_area_size(80);
    let mut c = b.build_cartesian_2d(x, y).map_err(e)?;
    c.configure_mesh()
        .x_desc("iteration")
        .y_desc(ydesc)
        .label_style(("sans-serif", 12))
        .x_label_formatter(&xfmt)
        .y_label_formatter(yfmt)
        .draw()
        .map_err(e)?;
    c.draw_series(LineSeries::new(pts.to_vec(), color.stroke_width(2)))
        .map_err(e)?;
    c.draw_series(pts.iter().map(|p| Circle::new(*p, 3, color.filled())))
        .map_err(e)?;
    Ok(())
}
