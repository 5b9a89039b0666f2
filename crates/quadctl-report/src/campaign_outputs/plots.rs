//! The campaign's figures: metric histograms and scatters, and the success map over the draws.

use super::*;

/// One campaign figure: scatter points (or histogram bars) and an optional line.
pub(super) struct Plot<'a> {
    stem: &'a str,
    title: &'a str,
    xlabel: &'a str,
    ylabel: &'a str,
    points: &'a [(f64, f64)],
    line: &'a [(f64, f64)],
    bars: bool,
}

/// Draws a [`Plot`] into PNG and SVG; returns the SVG text.
pub(super) fn figure(dir: &Path, p: &Plot<'_>) -> Result<String, ReportError> {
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

pub(super) fn draw<DB: DrawingBackend>(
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
    let xa = Axis::new(x0 - px, x1 + px, 8);
    let ya = Axis::new(y0 - py, y1 + py, 6);
    let (xfmt, yfmt) = (|v: &f64| xa.label(*v), |v: &f64| ya.label(*v));
    let mut c = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 18))
        .margin(10)
        .margin_right(right_margin(&root, &xa.last_label(), 12))
        .x_label_area_size(35)
        .y_label_area_size(70)
        .build_cartesian_2d(xa.coord(), ya.coord())
        .map_err(e)?;
    c.configure_mesh()
        .x_desc(xl)
        .y_desc(yl)
        .label_style(("sans-serif", 12))
        .x_label_formatter(&xfmt)
        .y_label_formatter(&yfmt)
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

pub(super) fn histogram(v: &[f64], bins: usize) -> Vec<(f64, f64)> {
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

/// `log10` of each value; NaN for a value that is not positive.
pub(super) fn log10(v: &[f64]) -> Vec<f64> {
    v.iter()
        .map(|x| if *x > 0.0 { x.log10() } else { f64::NAN })
        .collect()
}

/// The campaign's figures, drawn into `fdir`: `(file stem, title, SVG text)` of each.
pub(super) fn campaign_figures(
    fdir: &Path,
    t: &Table,
) -> Result<Vec<(String, String, String)>, ReportError> {
    let mut figs = Vec::new();
    // A figure without a line: histogram bars, or a scatter.
    let mut plot = |stem: String,
                    title: String,
                    xlabel: &str,
                    ylabel: &str,
                    points: &[(f64, f64)],
                    bars: bool| {
        let svg = figure(
            fdir,
            &Plot {
                stem: &stem,
                title: &title,
                xlabel,
                ylabel,
                points,
                line: &[],
                bars,
            },
        )?;
        figs.push((stem, title, svg));
        Ok::<_, ReportError>(())
    };
    for (m, label) in [
        (
            "ev_norm_rms_window",
            "log10 RMS ‖e_v‖ (metrics.steady_window_s)",
        ),
        (
            "ez_rms_window_m",
            "log10 RMS e_z (m, metrics.steady_window_s)",
        ),
    ] {
        if let Some(c) = t.col(m) {
            plot(
                format!("hist_{m}"),
                format!("histogram of {label}"),
                label,
                "runs",
                &histogram(&log10(c), 30),
                true,
            )?;
        }
    }
    if let Some(ev) = t.col("ev_norm_rms_window").map(log10) {
        for (name, col) in t.floats().filter(|(n, _)| n.starts_with("param.")) {
            let pts: Vec<(f64, f64)> = col.iter().copied().zip(ev.iter().copied()).collect();
            let stem = format!(
                "ev_vs_{}",
                name.trim_start_matches("param.")
                    .replace(['[', ']', '.'], "_")
            );
            plot(
                stem,
                format!("RMS ‖e_v‖ vs {name}"),
                name,
                "log10 RMS ‖e_v‖",
                &pts,
                false,
            )?;
        }
    }
    if let Some(angle) = t.col("param.attitude_angle_deg") {
        let (title, svg) = success_map(fdir, t, angle)?;
        figs.push(("success_vs_attitude_angle".into(), title, svg));
    }
    Ok(figs)
}

/// The success map over the initial attitude error; returns its title and SVG text.
pub(super) fn success_map(
    fdir: &Path,
    t: &Table,
    angle: &[f64],
) -> Result<(String, String), ReportError> {
    // Success map over the initial attitude error: each run that started (1 = tracked) and
    // the rate per 10° among them. Runs rejected before t = 0 (outside the law's domain) are
    // not failures of the law and stay out; the title counts them.
    let started = t.started();
    let pts: Vec<(f64, f64)> = angle
        .iter()
        .zip(&t.outcome)
        .zip(&started)
        .filter(|(_, s)| **s)
        .map(|((a, o), _)| (*a, if o == "tracked" { 1.0 } else { 0.0 }))
        .collect();
    let rejected = started.iter().filter(|s| !**s).count();
    let title = "runs that started: tracked (1) or not (0) vs initial error; line: rate per 10°";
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
        fdir,
        &Plot {
            stem: "success_vs_attitude_angle",
            title,
            xlabel: "initial attitude error (deg)",
            ylabel: "tracked",
            points: &pts,
            line: &rate,
            bars: false,
        },
    )?;
    Ok((
        format!(
            "success map over the initial attitude error ({rejected} runs rejected before t = 0 left out)"
        ),
        svg,
    ))
}
